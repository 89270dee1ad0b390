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
    pub tasks: usize,
    /// Learning sessions per (validation task, validation architecture) and model.
    pub runs: usize,
    /// xTRPO updates per validation session.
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
    pub runs: usize,
    /// xTRPO updates per test session (Cartpole: 45, beyond the 15 of the dataset).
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

/// A statement the test results must satisfy, per selected architecture.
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
    /// Slack granted to meta: `"ci_half_width"` (the compared baseline's CI half-width) or
    /// a non-negative number in return units.
    #[serde(default)]
    pub margin: Margin,
    /// Which fixed λ is "best": chosen on `validation` or, stricter, on `test`.
    #[serde(default)]
    pub best_by: BestBy,
    /// A failing required claim makes `trmeta run` exit 1 (after writing everything).
    #[serde(default = "defaults::yes")]
    pub required: bool,
    /// Why the claim is made (shown in claims.md).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

/// The comparisons a claim can make.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    /// meta ≥ best fixed λ − margin.
    MetaGeBestFixed,
    /// meta ≥ random λ − margin.
    MetaGeRandom,
    /// The paired difference meta − best fixed has its CI entirely above 0 (margin unused).
    MetaBeatsBestFixed,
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

/// Slack granted to meta in a claim.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Margin {
    /// The compared baseline's CI half-width.
    #[default]
    CiHalfWidth,
    /// A fixed amount in return units.
    Absolute(f64),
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
