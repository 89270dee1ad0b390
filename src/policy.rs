//! Gaussian MLP policies (linear = no hidden layer): forward pass, ∇ log π, KL and exact
//! Fisher-vector products. Owner: inner-RL issue. (Interface stub; bodies to be written.)

use crate::rng::Rng;

/// Hidden-layer nonlinearity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    Tanh,
    Relu,
}

/// A policy architecture: hidden layer widths (empty = linear/affine policy) and activation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Architecture {
    pub hidden: Vec<usize>,
    pub activation: Activation,
}

impl Architecture {
    /// Stable display name used in tables: `linear`, `mlp(2,32)` (uniform widths),
    /// `mlp[64,32]` (mixed widths); `,relu` appended inside the brackets for relu.
    pub fn label(&self) -> String {
        todo!()
    }
}

/// A Gaussian policy π(a|s) = N(MLP(s / obs_scale), diag(exp(log_std))²).
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {}

impl Policy {
    /// A fresh policy; the output bias starts at `init_mean`, log-std at ln(`init_std`).
    pub fn init(
        _arch: &Architecture,
        _obs_scale: &[f64],
        _act_dim: usize,
        _init_mean: &[f64],
        _init_std: &[f64],
        _rng: &mut Rng,
    ) -> Policy {
        todo!()
    }

    /// Observation size.
    pub fn obs_dim(&self) -> usize {
        todo!()
    }

    /// Action size.
    pub fn act_dim(&self) -> usize {
        todo!()
    }

    /// Action means for n observations (n × obs_dim, row-major) into `out` (n × act_dim).
    pub fn mean(&self, _obs: &[f64], _out: &mut [f64]) {
        todo!()
    }

    /// State-independent log standard deviation per action dimension.
    pub fn log_std(&self) -> &[f64] {
        todo!()
    }
}
