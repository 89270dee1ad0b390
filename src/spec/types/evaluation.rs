//! `[validation]`, `[test]` and `[[claims]]`: how models and baselines are scored.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{ArchitectureSpec, PolicySpec};
use crate::spec::defaults;

/// Meta-validation of the FQI grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ValidationSpec {
    /// Validation tasks drawn from `env.validation_task`.
    #[schemars(range(min = 1, max = 1000000))]
    pub tasks: usize,
    /// Learning sessions per (validation task, validation architecture) and model.
    #[schemars(range(min = 1, max = 1000000))]
    pub runs: usize,
    /// xTRPO updates per validation session.
    #[schemars(range(min = 1, max = 1000000))]
    pub steps: usize,
    /// Score of a model: `mean_return` (mean over the learning curve, the default) or
    /// `final_return`.
    #[serde(default = "defaults::metric")]
    pub criterion: CriterionName,
}

/// How a learning curve is scored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CriterionName {
    /// Mean of the returns over all steps of the curve (area under it).
    MeanReturn,
    /// Return after the last update.
    FinalReturn,
}

/// Meta-test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TestSpec {
    /// Runs per test architecture (the paper: 30); run r uses the same task, initial policy
    /// and rollout noise for every method.
    #[schemars(range(min = 2, max = 1000000))]
    pub runs: usize,
    /// xTRPO updates per test session (Cartpole: 45, beyond the 15 of the dataset).
    #[schemars(range(min = 1, max = 1000000))]
    pub steps: usize,
    /// Fixed-λ baselines: one method `fixed:<λ>` per value.
    pub fixed: Vec<f64>,
    /// Whether to run the random-λ baseline (λ_t drawn as in the dataset).
    #[serde(default = "defaults::yes")]
    pub random: bool,
    /// Decaying-schedule baselines λ_t = λ0·κ^t.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub schedule: Vec<ScheduleSpec>,
    /// Confidence level of the Student-t intervals, in (0, 1) (the paper: 0.90).
    #[serde(default = "defaults::ci_level")]
    pub ci_level: f64,
}

/// One decaying schedule λ_t = λ0·κ^t.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScheduleSpec {
    /// λ at step 0 (> 0).
    pub lambda0: f64,
    /// Decay factor κ per step, in (0, 1].
    pub kappa: f64,
}

// ---------------------------------------------------------------------------------------
// [[claims]]
// ---------------------------------------------------------------------------------------

/// A statement the test results must satisfy, as a stated test on paired differences
/// meta − baseline over the test runs of each selected architecture (and, with replicates, over
/// replicates): non-inferiority (`meta_ge_*`: the lower end of the paired CI above −δ) or
/// superiority (`meta_beats_*`: above 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClaimSpec {
    /// What is compared (see `ClaimKind`).
    pub kind: ClaimKind,
    /// Which test architectures: `"all"`, `"seen"`, `"unseen"`, or a list of labels
    /// (`["linear", "mlp(2,32)"]`).
    #[serde(default)]
    pub architectures: ArchitectureSelector,
    /// The score compared: `mean_return` over the curve or `final_return`.
    #[serde(default = "defaults::metric")]
    pub metric: CriterionName,
    /// The non-inferiority margin δ of a `meta_ge_*` claim (required there, not allowed on
    /// `meta_beats_*`): a non-negative number in return units, or `{ relative = r }`, r times
    /// the baseline's |mean score|.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta: Option<Delta>,
    /// Which fixed λ (or schedule) is "best": chosen on `validation` or, stricter, on `test`.
    /// Schedules are not validated: a `*_best_schedule` claim needs `best_by = "test"`.
    #[serde(default)]
    pub best_by: BestBy,
    /// What "holds" means with replicates: `pooled` (the test on the crossed design
    /// replicate × test run of meta − baseline; the default), `replicates` (at least
    /// `replicate_fraction` of the replicates pass their own test) or `both`. With one
    /// replicate every rule is that replicate's test.
    #[serde(default)]
    pub holds_if: HoldsIf,
    /// The fraction of replicates that must pass under `holds_if = "replicates"` or `"both"`,
    /// in (0, 1].
    #[serde(default = "defaults::replicate_fraction")]
    pub replicate_fraction: f64,
    /// A failing required claim makes `trmeta run` exit 1 (after writing everything).
    #[serde(default = "defaults::yes")]
    pub required: bool,
    /// Why the claim is made (shown in claims.md).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

/// The comparisons a claim can make: a test (non-inferiority `ge`, superiority `beats`) and a
/// baseline (the best fixed λ, random λ, the best decaying schedule).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    /// Lower end of the paired CI of meta − best fixed λ above −δ.
    MetaGeBestFixed,
    /// Lower end of the paired CI of meta − random λ above −δ.
    MetaGeRandom,
    /// Lower end of the paired CI of meta − best schedule above −δ.
    MetaGeBestSchedule,
    /// Lower end of the paired CI of meta − best fixed λ above 0.
    MetaBeatsBestFixed,
    /// Lower end of the paired CI of meta − random λ above 0.
    MetaBeatsRandom,
    /// Lower end of the paired CI of meta − best schedule above 0.
    MetaBeatsBestSchedule,
}

impl ClaimKind {
    /// Whether this is a non-inferiority claim (`meta_ge_*`, which needs a δ).
    pub fn non_inferiority(self) -> bool {
        matches!(
            self,
            ClaimKind::MetaGeBestFixed | ClaimKind::MetaGeRandom | ClaimKind::MetaGeBestSchedule
        )
    }

    /// Whether the baseline is random λ.
    pub fn against_random(self) -> bool {
        matches!(self, ClaimKind::MetaGeRandom | ClaimKind::MetaBeatsRandom)
    }

    /// Whether the baseline is the best schedule.
    pub fn against_schedule(self) -> bool {
        matches!(
            self,
            ClaimKind::MetaGeBestSchedule | ClaimKind::MetaBeatsBestSchedule
        )
    }
}

/// Which fixed λ is the best baseline.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BestBy {
    /// Best on the validation tasks (a fair baseline chosen like the meta-model).
    #[default]
    Validation,
    /// Best on the test runs themselves (the paper's stricter comparison).
    Test,
}

/// What a claim's verdict requires when the experiment has replicates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum HoldsIf {
    /// The pooled test over replicates passes.
    #[default]
    Pooled,
    /// At least `replicate_fraction` of the replicates pass their own test.
    Replicates,
    /// Both.
    Both,
}

/// The non-inferiority margin δ of a claim.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Delta {
    /// In return units.
    Absolute(f64),
    /// This fraction of the baseline's |mean score|.
    Relative(f64),
}

/// A selection of test architectures.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum ArchitectureSelector {
    /// Every test architecture.
    #[default]
    All,
    /// Test architectures present in the training list.
    Seen,
    /// Test architectures absent from the training list.
    Unseen,
    /// These labels (`linear`, `mlp(2,32)`, …).
    Labels(Vec<String>),
}

impl ArchitectureSelector {
    /// Whether the test architecture `arch` is selected.
    pub fn selects(&self, policy: &PolicySpec, arch: &ArchitectureSpec) -> bool {
        match self {
            ArchitectureSelector::All => true,
            ArchitectureSelector::Seen => policy.seen_in_training(arch),
            ArchitectureSelector::Unseen => !policy.seen_in_training(arch),
            ArchitectureSelector::Labels(ls) => ls.iter().any(|l| *l == arch.label()),
        }
    }
}

// ---------------------------------------------------------------------------------------
// [aggregates]
// ---------------------------------------------------------------------------------------

/// Aggregate statistics of the test scores across runs, architectures and replicates, as
/// Agarwal et al. (NeurIPS 2021) and their `rliable` library define them: mean, median,
/// interquartile mean and optimality gap of normalised scores, the probability of
/// improvement of meta over each method, and performance profiles, each with a stratified
/// bootstrap percentile interval (strata: the test architectures). Read by the report only:
/// no job's key depends on it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AggregatesSpec {
    /// How a run's score is normalised per test architecture: `fixed_range` ((x − worst) /
    /// (best − worst) of the fixed-λ methods' mean test scores, so the best fixed λ scores 1
    /// on average and the worst 0; needs two `test.fixed` values) or `raw`. Default:
    /// `fixed_range` when `test.fixed` has two values or more, else `raw`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normalise: Option<Normalise>,
    /// The score of a run: `mean_return` over the curve (the default) or `final_return`.
    #[serde(default = "defaults::metric")]
    pub metric: CriterionName,
    /// Bootstrap resamples per interval.
    #[serde(default = "defaults::bootstrap_reps")]
    #[schemars(range(min = 100, max = 100000))]
    pub reps: usize,
    /// Level of the percentile intervals, in (0, 1) (rliable's 0.95).
    #[serde(default = "defaults::aggregate_level")]
    pub level: f64,
    /// The optimality gap's threshold γ (gap = γ − mean(min(x, γ))), in normalised units; with
    /// `normalise = "fixed_range"` it defaults to 1 (the best fixed λ's mean); with `raw`, in
    /// return units, and without it the gap is not reported.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    /// Claims on the probability of improvement: the lower end of the interval of
    /// P(meta > baseline) above `above`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub claims: Vec<AggregateClaimSpec>,
}

impl Default for AggregatesSpec {
    fn default() -> Self {
        AggregatesSpec {
            normalise: None,
            metric: defaults::metric(),
            reps: defaults::bootstrap_reps(),
            level: defaults::aggregate_level(),
            gamma: None,
            claims: Vec::new(),
        }
    }
}

/// How scores are normalised before they are aggregated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Normalise {
    /// Per architecture, (x − worst) / (best − worst) of the fixed-λ methods' mean scores.
    FixedRange,
    /// The scores as they are (return units).
    Raw,
}

/// The baseline of an aggregate claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AggregateBaseline {
    /// Per architecture, the best fixed λ on the test runs.
    BestFixed,
    /// Random λ.
    Random,
    /// Per architecture, the best decaying schedule on the test runs.
    BestSchedule,
}

/// "P(meta > baseline) > `above`": the lower end of the stratified bootstrap interval of the
/// probability of improvement, over the selected architectures (each one stratum; with
/// replicates, every replicate's meta runs in it), must exceed `above`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AggregateClaimSpec {
    /// What meta is compared with.
    pub baseline: AggregateBaseline,
    /// Which test architectures (as in `[[claims]]`).
    #[serde(default)]
    pub architectures: ArchitectureSelector,
    /// The bound the interval's lower end must exceed, in [0, 1) (0.5: meta is more likely
    /// than not to beat the baseline on a run).
    #[serde(default = "defaults::improvement_bound")]
    pub above: f64,
    /// A failing required claim makes `trmeta run` exit 1 (after writing everything).
    #[serde(default = "defaults::yes")]
    pub required: bool,
    /// Why the claim is made (shown in claims.md).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}
