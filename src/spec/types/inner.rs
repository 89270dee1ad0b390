//! `[inner]`: the inner learner, one (x)TRPO update per meta-step.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::spec::defaults;

/// The inner learner: one (x)TRPO update per meta-step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InnerSpec {
    /// `xtrpo` (the paper's update rule: the line search only enforces KL ≤ λ) or `trpo`
    /// (it also requires the surrogate to improve). Default `xtrpo` (§3.1).
    #[serde(default = "defaults::algorithm")]
    pub algorithm: AlgorithmName,
    /// Trajectories per batch N (the paper: 8 for Elikoeidis, 64 otherwise).
    #[schemars(range(min = 1, max = 1000000))]
    pub trajectories: usize,
    /// Conjugate-gradient iterations for the natural-gradient direction. Default 10
    /// (Spinning Up).
    #[serde(default = "defaults::cg_iterations")]
    #[schemars(range(min = 1, max = 1000))]
    pub cg_iterations: usize,
    /// Damping added to the Fisher-vector product (F + δI) v. Default 0.1 (Spinning Up).
    #[serde(default = "defaults::cg_damping")]
    pub cg_damping: f64,
    /// CG stops early when the squared residual falls below this. Default 1e-10 (OpenAI
    /// Baselines).
    #[serde(default = "defaults::cg_tolerance")]
    pub cg_tolerance: f64,
    /// Maximum backtracking halvings of the step in the line search. Default 10 (Spinning
    /// Up).
    #[serde(default = "defaults::line_search_steps")]
    #[schemars(range(min = 0, max = 60))]
    pub line_search_steps: usize,
    /// λ of generalised advantage estimation (1 = Monte-Carlo returns), in [0, 1]. Default 1
    /// (the prototype; Spinning Up uses 0.97).
    #[serde(default = "defaults::gae_lambda")]
    pub gae_lambda: f64,
    /// Value baseline subtracted in the advantages: `none` or `linear`. Default `linear`
    /// (the prototype).
    #[serde(default = "defaults::baseline")]
    pub baseline: BaselineName,
    /// The Fisher-vector products of the conjugate gradient use every k-th sample of the
    /// batch (OpenAI Baselines' TRPO: 5), a cheaper approximation of the natural gradient;
    /// the gradient and the line search's KL still use every sample. Default 1: the exact
    /// product, as the paper profiles run.
    #[serde(default = "defaults::fisher_subsample")]
    #[schemars(range(min = 1, max = 1000))]
    pub fisher_subsample: usize,
}

/// TRPO variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AlgorithmName {
    /// Line search until KL ≤ λ and the surrogate improves.
    Trpo,
    /// Line search until KL ≤ λ only (§3.1).
    Xtrpo,
}

/// Value baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BaselineName {
    /// No baseline.
    None,
    /// A linear value function of time-augmented state features, refit per batch.
    Linear,
}
