//! What an experiment claims and how its results are aggregated: the claims' vocabulary (which
//! test architectures, the kind of test, the baseline and where it is chosen, the margin δ,
//! what the verdict needs with replicates) and the `[aggregates]` settings with their claims
//! on P(meta > baseline). The analysis decides them; nothing here computes.

use serde::{Deserialize, Serialize};

use super::Criterion;

/// Which test architectures a claim is about.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selector {
    All,
    Seen,
    Unseen,
    /// These labels (`linear`, `mlp(2,32)`, …).
    Labels(Vec<String>),
}

impl Selector {
    /// Whether it selects the test architecture `label` (seen in training or not).
    pub fn selects(&self, label: &str, seen_in_training: bool) -> bool {
        match self {
            Selector::All => true,
            Selector::Seen => seen_in_training,
            Selector::Unseen => !seen_in_training,
            Selector::Labels(ls) => ls.iter().any(|l| l == label),
        }
    }

    /// The spec spelling (`all`, or the labels joined by `, `).
    pub fn text(&self) -> String {
        match self {
            Selector::All => "all".into(),
            Selector::Seen => "seen".into(),
            Selector::Unseen => "unseen".into(),
            Selector::Labels(ls) => ls.join(", "),
        }
    }
}

/// What a claim states: a test on the paired differences meta − baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    /// Non-inferiority against the best fixed λ.
    MetaGeBestFixed,
    /// Non-inferiority against random λ.
    MetaGeRandom,
    /// Non-inferiority against the best schedule.
    MetaGeBestSchedule,
    /// Superiority over the best fixed λ.
    MetaBeatsBestFixed,
    /// Superiority over random λ.
    MetaBeatsRandom,
    /// Superiority over the best schedule.
    MetaBeatsBestSchedule,
}

/// The two tests a claim can state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClaimTest {
    /// The lower end of the paired CI of meta − baseline is above −δ.
    NonInferiority,
    /// The lower end is above 0.
    Superiority,
}

/// The baseline a claim compares meta with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BaselineKind {
    /// The best fixed λ (chosen on validation or on test).
    BestFixed,
    /// Random λ.
    Random,
    /// The best decaying schedule (chosen on test).
    BestSchedule,
}

impl ClaimKind {
    /// The spec spelling (`meta_ge_best_fixed`).
    pub fn name(self) -> &'static str {
        match self {
            ClaimKind::MetaGeBestFixed => "meta_ge_best_fixed",
            ClaimKind::MetaGeRandom => "meta_ge_random",
            ClaimKind::MetaGeBestSchedule => "meta_ge_best_schedule",
            ClaimKind::MetaBeatsBestFixed => "meta_beats_best_fixed",
            ClaimKind::MetaBeatsRandom => "meta_beats_random",
            ClaimKind::MetaBeatsBestSchedule => "meta_beats_best_schedule",
        }
    }

    /// Non-inferiority (`meta_ge_*`) or superiority (`meta_beats_*`).
    pub fn test(self) -> ClaimTest {
        match self {
            ClaimKind::MetaGeBestFixed
            | ClaimKind::MetaGeRandom
            | ClaimKind::MetaGeBestSchedule => ClaimTest::NonInferiority,
            _ => ClaimTest::Superiority,
        }
    }

    /// What meta is compared with.
    pub fn baseline(self) -> BaselineKind {
        match self {
            ClaimKind::MetaGeBestFixed | ClaimKind::MetaBeatsBestFixed => BaselineKind::BestFixed,
            ClaimKind::MetaGeRandom | ClaimKind::MetaBeatsRandom => BaselineKind::Random,
            ClaimKind::MetaGeBestSchedule | ClaimKind::MetaBeatsBestSchedule => {
                BaselineKind::BestSchedule
            }
        }
    }
}

/// Where the best fixed λ (or schedule) of a claim is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BestBy {
    /// On validation, like the model.
    Validation,
    /// On the test runs themselves (the stricter reading).
    Test,
}

/// The non-inferiority margin δ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Delta {
    /// In return units.
    Absolute(f64),
    /// This fraction of the baseline's |mean score|.
    Relative(f64),
}

impl Delta {
    /// δ in return units against a baseline of mean score `baseline_mean`.
    pub fn resolve(self, baseline_mean: f64) -> f64 {
        match self {
            Delta::Absolute(d) => d,
            Delta::Relative(r) => r * baseline_mean.abs(),
        }
    }
}

/// What a claim's verdict requires with replicates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldsIf {
    /// The pooled test over replicates.
    Pooled,
    /// At least `replicate_fraction` of the replicates pass.
    Replicates,
    /// Both.
    Both,
}

impl HoldsIf {
    /// The spec spelling.
    pub fn name(self) -> &'static str {
        match self {
            HoldsIf::Pooled => "pooled",
            HoldsIf::Replicates => "replicates",
            HoldsIf::Both => "both",
        }
    }
}

/// One claim of the spec.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    pub kind: ClaimKind,
    pub architectures: Selector,
    pub metric: Criterion,
    /// δ of a non-inferiority claim (`None` for superiority).
    pub delta: Option<Delta>,
    pub best_by: BestBy,
    pub holds_if: HoldsIf,
    /// The fraction of replicates that must pass under [`HoldsIf::Replicates`] or `Both`.
    pub replicate_fraction: f64,
    /// A failing required claim makes `trmeta run` exit 1.
    pub required: bool,
    pub note: String,
}

/// How test scores are normalised per architecture before they are aggregated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalisation {
    /// (x − worst) / (best − worst) of the fixed-λ methods' mean test scores.
    FixedRange,
    /// The scores themselves.
    Raw,
}

impl Normalisation {
    /// The spec's word: `fixed_range` or `raw`.
    pub fn word(self) -> &'static str {
        match self {
            Normalisation::FixedRange => "fixed_range",
            Normalisation::Raw => "raw",
        }
    }

    /// The word back ([`Normalisation::word`]'s inverse).
    pub fn from_word(w: &str) -> Option<Normalisation> {
        [Normalisation::FixedRange, Normalisation::Raw]
            .into_iter()
            .find(|n| n.word() == w)
    }
}

/// The aggregate statistics of the report (`[aggregates]`): what is aggregated and how its
/// intervals are drawn. No job reads it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AggregateSettings {
    pub normalisation: Normalisation,
    /// A run's score.
    pub metric: Criterion,
    /// Bootstrap resamples per interval.
    pub reps: usize,
    /// Level of the percentile intervals.
    pub level: f64,
    /// The optimality gap's threshold (`None`: no gap reported).
    pub gamma: Option<f64>,
    /// Claims on the probability of improvement, in spec order.
    pub claims: Vec<AggregateClaim>,
}

impl Default for AggregateSettings {
    /// The spec's defaults: fixed-range normalisation, mean return, 2000 resamples at 0.95,
    /// γ = 1, no claims.
    fn default() -> Self {
        AggregateSettings {
            normalisation: Normalisation::FixedRange,
            metric: Criterion::MeanReturn,
            reps: 2000,
            level: 0.95,
            gamma: Some(1.0),
            claims: Vec::new(),
        }
    }
}

/// "P(meta > baseline) > above" on the lower end of its stratified bootstrap interval.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AggregateClaim {
    pub baseline: BaselineKind,
    pub architectures: Selector,
    pub above: f64,
    pub required: bool,
    pub note: String,
}
