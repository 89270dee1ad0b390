//! The standard values a spec may leave out, each with its source: one function per default,
//! named by `#[serde(default = ...)]` in the types, so that the same value fills a missing
//! key, appears as the field's `default` in the JSON Schema, and is listed in the book
//! (`book/src/spec-defaults.md`, checked against the schema by `tests/spec_specs.rs`).
//!
//! A spec then writes only what its experiment chooses. Values with no standard (the
//! environment, N, the λ range, the sizes of the dataset, validation and test) stay required.

use super::types::{AlgorithmName, BaselineName, CriterionName, LambdaGrid};

/// `inner.algorithm`: xTRPO, the paper's update rule (§3.1: the line search enforces only
/// KL ≤ λ).
pub(crate) fn algorithm() -> AlgorithmName {
    AlgorithmName::Xtrpo
}

/// `inner.cg_iterations`: 10, Spinning Up's `cg_iters` (and OpenAI Baselines').
pub(crate) fn cg_iterations() -> usize {
    10
}

/// `inner.cg_damping`: 0.1, Spinning Up's `damping_coeff`.
pub(crate) fn cg_damping() -> f64 {
    0.1
}

/// `inner.cg_tolerance`: 1e-10, OpenAI Baselines' `cg(…, residual_tol=1e-10)`.
pub(crate) fn cg_tolerance() -> f64 {
    1e-10
}

/// `inner.fisher_subsample`: 1, the exact Fisher-vector product over the whole batch.
pub(crate) fn fisher_subsample() -> usize {
    1
}

/// `inner.line_search_steps`: 10, Spinning Up's `backtrack_iters`.
pub(crate) fn line_search_steps() -> usize {
    10
}

/// `inner.gae_lambda`: 1, the prototype's choice and Schulman et al. 2015's single-path
/// estimator (Monte-Carlo returns minus the baseline). Spinning Up's GAE default is 0.97.
pub(crate) fn gae_lambda() -> f64 {
    1.0
}

/// `inner.baseline`: linear, the prototype's choice (rllab's `LinearFeatureBaseline`,
/// Duan et al. 2016).
pub(crate) fn baseline() -> BaselineName {
    BaselineName::Linear
}

/// `meta.grid`: 13 values spaced over the λ range, the prototype's Λ for every environment.
pub(crate) fn lambda_grid() -> LambdaGrid {
    LambdaGrid::Count(13)
}

/// `meta.knn_k`: the metafeature room's k (4) of the k-NN estimators (Singh et al. 2003).
pub(crate) fn knn_k() -> usize {
    crate::metafeatures::MetafeatureConfig::default().k
}

/// `meta.sample_cap`: 1000 samples per metafeature estimate, trmeta's bound on the k-d
/// tree searches, the hot path of every session (N·horizon reaches 12 800 for Cartpole).
pub(crate) fn sample_cap() -> usize {
    1000
}

/// `meta.discount` (and a training architecture's `weight`): 1. The meta-discount is the
/// paper's (§4.1, footnote 1); weights 1 make q uniform over the training list.
pub(crate) fn one() -> f64 {
    1.0
}

/// `fqi.horizon`: the prototype's grid H ∈ {1, 3, 5}; it holds the paper's validated
/// Cartpole (H = 1) and Minigolf (H = 3) models.
pub(crate) fn fqi_horizon() -> Vec<usize> {
    vec![1, 3, 5]
}

/// `fqi.min_split`: the prototype's grid ψ ∈ {5e-5, 1e-3, 1e-2, 5e-2}; it holds the paper's
/// validated Cartpole (ψ = 5e-5) and Minigolf (ψ = 1e-3) models.
pub(crate) fn fqi_min_split() -> Vec<f64> {
    vec![5e-5, 1e-3, 1e-2, 5e-2]
}

/// `fqi.trees`: 50, the ensemble size of Ernst et al. 2005's tree-based FQI, and the
/// prototype's.
pub(crate) fn trees() -> usize {
    50
}

/// `validation.criterion` and a claim's `metric`: the mean return over the learning curve
/// (its area), the prototype's score.
pub(crate) fn metric() -> CriterionName {
    CriterionName::MeanReturn
}

/// `test.random` and a claim's `required`: yes. The random-λ baseline is the paper's
/// "random KL" curve (Fig. 1).
pub(crate) fn yes() -> bool {
    true
}

/// `replicates`: 1, the whole pipeline once (the paper's single meta-model per figure).
pub(crate) fn replicates() -> usize {
    1
}

/// A claim's `replicate_fraction`: 1, every replicate (used only by `holds_if =
/// "replicates"` or `"both"`).
pub(crate) fn replicate_fraction() -> f64 {
    1.0
}

/// `test.ci_level`: 0.90, the paper's intervals (Figs. 1–3: "avg ± 90% c.i.").
pub(crate) fn ci_level() -> f64 {
    0.90
}

/// `aggregates.reps`: 2000 bootstrap resamples per interval.
pub(crate) fn bootstrap_reps() -> usize {
    2000
}

/// `aggregates.level`: 0.95, rliable's percentile intervals.
pub(crate) fn aggregate_level() -> f64 {
    0.95
}

/// An aggregate claim's `above`: 0.5.
pub(crate) fn improvement_bound() -> f64 {
    0.5
}
