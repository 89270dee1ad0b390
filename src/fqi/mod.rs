//! The meta-learner of the paper (§2.1 FQI, §4.2): an Extra Trees regressor with
//! scikit-learn's `ExtraTreesRegressor` semantics ([`extra_trees`]) and Fitted-Q Iteration over
//! a discrete grid Λ of trust-region sizes ([`fitted_q`]), and what a fitted model relies on
//! ([`importance`]: impurity and permutation importances).
//!
//! **Architecture Invariant:** this room knows nothing of specs, stages or files. It takes
//! plain slices and [`Transition`]s and returns immutable, serde-serialisable models; storing
//! them is the caller's business. Every random draw comes from [`crate::rng::Rng`] streams
//! derived with [`crate::seed::derive`], and every parallel result is collected and reduced in
//! job order, so fits and predictions are bit-identical for any thread count.

pub mod extra_trees;
pub mod fitted_q;
pub mod importance;

pub use extra_trees::{ExtraTrees, ExtraTreesConfig, Node, Tree};
pub use fitted_q::{targets, FqiConfig, FqiModel, Traced};
pub use importance::{importances, Importances};

use std::fmt;

/// One meta-transition ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub phi: Vec<f64>,
    pub lambda: f64,
    pub reward: f64,
    pub next_phi: Vec<f64>,
    pub last: bool,
}

/// Why a fit (or a checked prediction) was refused. The message names the offending value.
#[derive(Clone, Debug, PartialEq)]
pub enum FitError {
    /// No samples, no transitions, or an empty grid.
    Empty(String),
    /// Lengths that must agree do not (x vs y, ragged φ, row width).
    Shape(String),
    /// NaN or ±∞ in an input.
    NonFinite(String),
    /// A hyper-parameter out of its range.
    Config(String),
    /// A bad λ: non-positive, non-finite, or a duplicate in the grid.
    Lambda(String),
    /// A deserialised model whose structure is inconsistent.
    Corrupt(String),
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitError::Empty(m) => write!(f, "empty input: {m}"),
            FitError::Shape(m) => write!(f, "shape mismatch: {m}"),
            FitError::NonFinite(m) => write!(f, "non-finite input: {m}"),
            FitError::Config(m) => write!(f, "invalid configuration: {m}"),
            FitError::Lambda(m) => write!(f, "invalid trust-region size: {m}"),
            FitError::Corrupt(m) => write!(f, "corrupt model: {m}"),
        }
    }
}

impl std::error::Error for FitError {}
