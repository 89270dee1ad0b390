//! `[meta]`: the meta-MDP: the λ range, the meta-action grid Λ, the metafeature estimators.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::rng::Rng;
use crate::spec::defaults;

/// The meta-MDP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MetaSpec {
    /// Smallest trust region λ (KL bound) sampled in the meta-dataset (> 0).
    pub lambda_min: f64,
    /// Largest trust region λ sampled in the meta-dataset (> lambda_min).
    pub lambda_max: f64,
    /// How λ_t is drawn in the meta-dataset: `uniform` or `log_uniform` on [min, max].
    pub sampling: SamplingName,
    /// The discrete meta-action grid Λ of the argmax: an explicit list `[0.01, 0.1, 1]` or
    /// `{ log_space = { min = 0.01, max = 1, count = 13 } }`. Every value must lie in
    /// [lambda_min, lambda_max].
    pub grid: LambdaGrid,
    /// k of the k-nearest-neighbour entropy and divergence estimators.
    pub knn_k: usize,
    /// At most this many samples enter each metafeature estimate (subsampled beyond).
    pub sample_cap: usize,
    /// Meta-discount γ̃ of FQI, in (0, 1] (the paper: 1).
    #[serde(default = "defaults::one")]
    pub discount: f64,
}

/// How λ_t is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SamplingName {
    /// Uniform on [min, max].
    Uniform,
    /// Uniform in log λ on [min, max].
    LogUniform,
}

impl MetaSpec {
    /// The meta-action grid Λ, ascending as written (log-space endpoints exact).
    pub fn lambda_grid(&self) -> Vec<f64> {
        self.grid.values()
    }

    /// One draw of λ_t for the meta-dataset.
    pub fn sample_lambda(&self, rng: &mut Rng) -> f64 {
        match self.sampling {
            SamplingName::Uniform => rng.uniform(self.lambda_min, self.lambda_max),
            SamplingName::LogUniform => rng.log_uniform(self.lambda_min, self.lambda_max),
        }
    }
}

/// The meta-action grid Λ.
#[derive(Clone, Debug, PartialEq)]
pub enum LambdaGrid {
    /// Explicit values.
    List(Vec<f64>),
    /// `count` values log-spaced from `min` to `max` inclusive.
    LogSpace(LogSpace),
}

/// `count` log-spaced values from `min` to `max`, both included.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LogSpace {
    /// First value (> 0).
    pub min: f64,
    /// Last value (> min).
    pub max: f64,
    /// Number of values (≥ 2).
    pub count: usize,
}

impl LogSpace {
    /// The values: min·(max/min)^(i/(count−1)), with the endpoints exact.
    pub fn values(&self) -> Vec<f64> {
        if self.count == 0 {
            return Vec::new();
        }
        if self.count == 1 {
            return vec![self.min];
        }
        let (lo, hi) = (libm::log10(self.min), libm::log10(self.max));
        let n = (self.count - 1) as f64;
        (0..self.count)
            .map(|i| {
                if i == 0 {
                    self.min
                } else if i == self.count - 1 {
                    self.max
                } else {
                    libm::pow(10.0, lo + (hi - lo) * (i as f64) / n)
                }
            })
            .collect()
    }
}

impl LambdaGrid {
    /// The grid's values.
    pub fn values(&self) -> Vec<f64> {
        match self {
            LambdaGrid::List(v) => v.clone(),
            LambdaGrid::LogSpace(l) => l.values(),
        }
    }
}
