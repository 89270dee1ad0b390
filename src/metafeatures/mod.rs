//! Table 1 metafeatures from k-NN entropy, cross-entropy and KL estimators. Owner:
//! metafeatures/FQI issue. (Interface stub.)

use crate::batch::Batch;

/// Number of metafeatures.
pub const COUNT: usize = 20;

/// The metafeature vector φ, in the order of [`NAMES`].
pub type Features = [f64; COUNT];

/// Stable snake_case names (CSV headers), in vector order.
pub const NAMES: [&str; COUNT] = [""; COUNT];

/// Estimator settings.
#[derive(Clone, Debug, PartialEq)]
pub struct MetafeatureConfig {
    /// k of the k-NN estimators.
    pub k: usize,
    /// At most this many samples per distribution (deterministic subsample).
    pub sample_cap: usize,
}

/// φ(B_t, B_{t−1}); `previous = None` at the first step.
pub fn compute(_current: &Batch, _previous: Option<&Batch>, _cfg: &MetafeatureConfig) -> Features {
    todo!()
}
