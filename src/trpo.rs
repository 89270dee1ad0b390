//! TRPO and xTRPO (§2, §3.1). Owner: inner-RL issue. (Interface stub.)

use crate::batch::Batch;
use crate::policy::Policy;

/// TRPO shrinks the step until KL ≤ λ *and* the surrogate improves; xTRPO only needs KL ≤ λ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Algorithm {
    Trpo,
    Xtrpo,
}

/// The value baseline subtracted in GAE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Baseline {
    None,
    Linear,
}

/// Hyper-parameters of one update other than λ.
#[derive(Clone, Debug, PartialEq)]
pub struct TrpoConfig {
    pub algorithm: Algorithm,
    pub cg_iterations: usize,
    pub cg_damping: f64,
    pub cg_tolerance: f64,
    pub line_search_steps: usize,
    pub gae_lambda: f64,
    pub baseline: Baseline,
}

/// What one update did.
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    pub kl: f64,
    pub surrogate_change: f64,
    pub halvings: usize,
    pub accepted: bool,
    pub non_finite: bool,
}

/// One (x)TRPO update with trust region λ on `batch`.
pub fn step(
    _policy: &Policy,
    _batch: &Batch,
    _lambda: f64,
    _cfg: &TrpoConfig,
) -> (Policy, StepReport) {
    todo!()
}
