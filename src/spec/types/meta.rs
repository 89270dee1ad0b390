//! `[meta]`: the meta-MDP: the λ range, the meta-action grid Λ, the metafeature estimators.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::spec::defaults;

/// The meta-MDP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MetaSpec {
    /// The λ range: how the trust region λ_t (a KL bound) of the meta-dataset and of the
    /// random-λ baseline is drawn, written like a task distribution:
    /// `{ log_uniform = [1e-2, 1.0] }` or `{ uniform = [a, b] }`, 0 < a < b.
    pub lambda: LambdaRange,
    /// The discrete meta-action grid Λ of the argmax: `{ count = n }`, n values spaced over
    /// the λ range as it is sampled (log-spaced for `log_uniform`, evenly for `uniform`; both
    /// ends exact), or an explicit list `[0.01, 0.1, 1]` of values within the range. Default
    /// `{ count = 13 }` (the prototype).
    #[serde(default = "defaults::lambda_grid")]
    pub grid: LambdaGrid,
    /// The estimators of the conditional metafeatures (those of p(a|s) and p(s'|s,a)):
    /// `"knn"` (the default), each conditional the difference of two separate k-NN
    /// estimates, joint minus marginal; or `"ksg"`, one k-th neighbour radius per sample
    /// found in the joint space and counts within it in the conditioning space
    /// (Kraskov–Stögbauer–Grassberger 2004, Frenzel–Pompe 2007; across batches
    /// Wang–Kulkarni–Verdú 2009), so that the two terms' biases cancel, on the pair's samples
    /// with y replaced by its standardised residual from a least-squares fit on x (an exact
    /// change of variables, corrected for). The state features are the same under both.
    #[serde(default)]
    pub estimator: EstimatorName,
    /// k of the k-nearest-neighbour entropy and divergence estimators. Default 4.
    #[serde(default = "defaults::knn_k")]
    #[schemars(range(min = 1, max = 1000000))]
    pub knn_k: usize,
    /// At most this many samples enter each metafeature estimate (subsampled beyond).
    /// Default 1000.
    #[serde(default = "defaults::sample_cap")]
    pub sample_cap: usize,
    /// Meta-discount γ̃ of FQI, in (0, 1] (the paper: 1).
    #[serde(default = "defaults::one")]
    pub discount: f64,
}

/// The family of the conditional metafeature estimators.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorName {
    /// Joint minus marginal k-NN estimates (Kozachenko–Leonenko, Leonenko–Pronzato–Savani).
    #[default]
    Knn,
    /// Shared joint-space radii, marginal counts (Kraskov–Stögbauer–Grassberger).
    Ksg,
}

/// The λ range: `[min, max]` and how λ_t is drawn on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LambdaRange {
    /// Smallest λ (> 0).
    pub min: f64,
    /// Largest λ (> min).
    pub max: f64,
    /// Uniform or log-uniform on [min, max].
    pub sampling: SamplingName,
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
    /// Smallest λ of the range.
    pub fn lambda_min(&self) -> f64 {
        self.lambda.min
    }

    /// Largest λ of the range.
    pub fn lambda_max(&self) -> f64 {
        self.lambda.max
    }

    /// How λ_t is drawn on the range.
    pub fn sampling(&self) -> SamplingName {
        self.lambda.sampling
    }

    /// Whether λ_t is drawn log-uniformly.
    pub fn log_sampling(&self) -> bool {
        self.lambda.sampling == SamplingName::LogUniform
    }

    /// The meta-action grid Λ, ascending as written (spaced grids: endpoints exact).
    pub fn lambda_grid(&self) -> Vec<f64> {
        match &self.grid {
            LambdaGrid::List(v) => v.clone(),
            LambdaGrid::Count(count) => self.lambda.spaced(*count),
        }
    }
}

impl LambdaRange {
    /// `count` values over the range, spaced as λ is sampled: log-spaced ([`LogSpace`]) for
    /// log-uniform sampling, evenly for uniform; both ends exact.
    pub fn spaced(&self, count: usize) -> Vec<f64> {
        match self.sampling {
            SamplingName::LogUniform => LogSpace {
                min: self.min,
                max: self.max,
                count,
            }
            .values(),
            SamplingName::Uniform => (0..count)
                .map(|i| {
                    if i == 0 {
                        self.min
                    } else if i == count - 1 {
                        self.max
                    } else {
                        self.min + (self.max - self.min) * (i as f64) / ((count - 1) as f64)
                    }
                })
                .collect(),
        }
    }
}

/// The meta-action grid Λ.
#[derive(Clone, Debug, PartialEq)]
pub enum LambdaGrid {
    /// `{ count = n }`: n values spaced over the λ range ([`LambdaRange::spaced`]).
    Count(usize),
    /// Explicit values.
    List(Vec<f64>),
}

/// `count` log-spaced values from `min` to `max`, both included.
#[derive(Clone, Debug, PartialEq)]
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
