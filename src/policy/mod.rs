//! Gaussian MLP policies (linear = no hidden layer): the forward pass, ∇θ log π, the analytic
//! KL between two policies and the exact Fisher-vector product that TRPO's conjugate gradient
//! needs (§2 of the paper; Schulman et al. 2015, Appendix C).
//!
//! π(a|s) = N(μ(s / obs_scale), diag(σ²)), μ an MLP with tanh (or relu) hidden layers and an
//! affine output layer, σ = exp(log_std) state-independent. The std is kept as `log_std`
//! everywhere (log-probabilities, KL, Fisher): large trust regions push σ to 1e11 and beyond,
//! and σ² or 1/σ would then overflow or underflow where their logs do not.
//!
//! **Parameter layout** (the flat vector `params()`): for each layer ℓ = 1..L in order, its
//! weights W_ℓ of shape (fan_in × fan_out) row-major (`W[i * fan_out + j]` connects input i to
//! output j, so a layer computes y = x·W + b), then its bias b_ℓ (fan_out); after the last
//! layer, `log_std` (act_dim). The weights are stored input-major so that the inner loop of
//! every matrix product runs over independent outputs (vectorisable without changing any
//! value's summation order).
//!
//! **Determinism.** Every sum over inputs runs in index order, every sum over samples runs
//! over fixed chunks of [`CHUNK`] samples whose partial sums are added in chunk order: the
//! result does not depend on the number of threads. Transcendentals come from `libm`, except
//! the hidden layers' tanh, which is [`crate::numeric::tanh`] in plain IEEE arithmetic.
//!
//! **Kernels.** The matrix products and the tanh come from [`crate::numeric`], whose one
//! runtime dispatch (baseline, AVX2, AVX-512; same bits in every copy) is documented there.
//!
//! **Files.** This file: the architecture, the parameters, and the policy's public maths;
//! `network.rs`: the mean network's forward, reverse (∇) and forward-mode (J·v) passes over
//! one chunk; `cache.rs`: [`ForwardCache`], the chunked gradient and Fisher-vector product;
//! `gaussian.rs`: the diagonal Gaussian's log-density and KL in log-std form.
//!
//! Architecture Invariant: this room knows nothing of specs, environments or TRPO; it takes
//! plain slices.

mod cache;
mod gaussian;
mod network;

pub use cache::ForwardCache;
pub use gaussian::{
    diag_gaussian_kl, diag_gaussian_log_prob, diag_gaussian_log_probs, diag_gaussian_mean_kl,
};

use crate::rng::Rng;
use rayon::prelude::*;

/// Samples per parallel work unit. Fixed (never derived from the thread count) so that the
/// chunk-ordered reductions below give the same bits on any machine.
pub const CHUNK: usize = 256;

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
        let relu = match self.activation {
            Activation::Tanh => "",
            Activation::Relu => ",relu",
        };
        match self.hidden.first() {
            None => "linear".to_string(),
            Some(&w) if self.hidden.iter().all(|&h| h == w) => {
                format!("mlp({},{}{})", self.hidden.len(), w, relu)
            }
            Some(_) => {
                let widths: Vec<String> = self.hidden.iter().map(|h| h.to_string()).collect();
                format!("mlp[{}{}]", widths.join(","), relu)
            }
        }
    }

    /// Whether `other` is the same network: the same hidden widths and, when there is a
    /// hidden layer, the same activation (a linear policy has none). "Seen in training" means
    /// this for some training architecture.
    pub fn same_network(&self, other: &Architecture) -> bool {
        self.hidden == other.hidden
            && (self.hidden.is_empty() || self.activation == other.activation)
    }
}

/// A Gaussian policy π(a|s) = N(MLP(s / obs_scale), diag(exp(log_std))²).
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    activation: Activation,
    obs_scale: Vec<f64>,
    /// Layer widths [obs_dim, hidden…, act_dim].
    sizes: Vec<usize>,
    /// Per layer ℓ, where W_ℓ and b_ℓ start in `params` (computed once: every pass over a
    /// layer reads them, so a lookup keeps the passes linear in depth).
    offsets: Vec<(usize, usize)>,
    /// The flat parameter vector (layout in the module docs).
    params: Vec<f64>,
}

/// (weights, bias) offsets of every layer of a network with widths `sizes`.
fn layer_offsets(sizes: &[usize]) -> Vec<(usize, usize)> {
    let mut off = 0;
    sizes
        .windows(2)
        .map(|w| {
            let (w_off, b_off) = (off, off + w[0] * w[1]);
            off = b_off + w[1];
            (w_off, b_off)
        })
        .collect()
}

/// Glorot & Bengio (2010) uniform limit √(6 / (fan_in + fan_out)).
fn glorot_limit(fan_in: usize, fan_out: usize) -> f64 {
    (6.0 / (fan_in + fan_out).max(1) as f64).sqrt()
}

/// The output layer starts 100× smaller than Glorot so that the initial mean is ≈ `init_mean`
/// in every state (as in rllab/baselines' small last-layer initialisation).
const OUTPUT_INIT_SCALE: f64 = 0.01;

impl Policy {
    /// A fresh policy; the output bias starts at `init_mean`, log-std at ln(`init_std`).
    ///
    /// Initialisation, drawn layer by layer in storage order from `rng`: hidden weights
    /// Glorot-uniform U(−√(6/(in+out)), +√(6/(in+out))), hidden biases 0; output weights the
    /// same Glorot draw × 0.01, output bias `init_mean`; `log_std = libm::log(init_std)`.
    /// `init_mean` / `init_std` shorter than `act_dim` repeat their last entry (0 and 1 when
    /// empty); the spec validates that stds are positive.
    pub fn init(
        arch: &Architecture,
        obs_scale: &[f64],
        act_dim: usize,
        init_mean: &[f64],
        init_std: &[f64],
        rng: &mut Rng,
    ) -> Policy {
        let mut sizes = Vec::with_capacity(arch.hidden.len() + 2);
        sizes.push(obs_scale.len());
        sizes.extend_from_slice(&arch.hidden);
        sizes.push(act_dim);
        let layers = sizes.len() - 1;
        let entry =
            |v: &[f64], j: usize, default: f64| v.get(j).or(v.last()).copied().unwrap_or(default);
        let mut params = Vec::new();
        for l in 0..layers {
            let (fan_in, fan_out) = (sizes[l], sizes[l + 1]);
            let output = l + 1 == layers;
            let limit = glorot_limit(fan_in, fan_out);
            let scale = if output { OUTPUT_INIT_SCALE } else { 1.0 };
            for _ in 0..fan_in * fan_out {
                params.push(scale * rng.uniform(-limit, limit));
            }
            for j in 0..fan_out {
                params.push(if output {
                    entry(init_mean, j, 0.0)
                } else {
                    0.0
                });
            }
        }
        for j in 0..act_dim {
            params.push(libm::log(entry(init_std, j, 1.0)));
        }
        Policy {
            activation: arch.activation,
            obs_scale: obs_scale.to_vec(),
            offsets: layer_offsets(&sizes),
            sizes,
            params,
        }
    }

    /// Observation size.
    pub fn obs_dim(&self) -> usize {
        self.sizes[0]
    }

    /// Action size.
    pub fn act_dim(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// State-independent log standard deviation per action dimension.
    pub fn log_std(&self) -> &[f64] {
        &self.params[self.params.len() - self.act_dim()..]
    }

    /// Number of parameters (length of `params()`).
    pub fn num_params(&self) -> usize {
        self.params.len()
    }

    /// The flat parameter vector (layout in the module docs).
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// The architecture this policy was built with.
    pub fn architecture(&self) -> Architecture {
        Architecture {
            hidden: self.sizes[1..self.sizes.len() - 1].to_vec(),
            activation: self.activation,
        }
    }

    /// The fixed observation scale the policy divides by.
    pub fn obs_scale(&self) -> &[f64] {
        &self.obs_scale
    }

    /// The same architecture with other parameters. `None` if the length does not match.
    pub fn with_params(&self, params: Vec<f64>) -> Option<Policy> {
        if params.len() != self.params.len() {
            return None;
        }
        Some(Policy {
            activation: self.activation,
            obs_scale: self.obs_scale.clone(),
            sizes: self.sizes.clone(),
            offsets: self.offsets.clone(),
            params,
        })
    }

    /// Number of samples in `obs` that also fit in an output of `out_len` with width `width`.
    fn samples(&self, obs_len: usize, out_len: usize, width: usize) -> usize {
        let by_out = out_len.checked_div(width).unwrap_or(0);
        match obs_len.checked_div(self.obs_dim()) {
            Some(by_obs) => by_obs.min(by_out),
            None => by_out, // obs_dim 0: the mean is the output bias
        }
    }

    /// Action means for n observations (n × obs_dim, row-major) into `out` (n × act_dim).
    /// n is the number of whole rows both slices hold.
    pub fn mean(&self, obs: &[f64], out: &mut [f64]) {
        let (d_s, d_a) = (self.obs_dim(), self.act_dim());
        let n = self.samples(obs.len(), out.len(), d_a);
        if d_a == 0 || n == 0 {
            return;
        }
        if n <= CHUNK {
            // One chunk (the rollout's per-step call): no trip through the thread pool.
            let acts = self.forward(&obs[..n * d_s], n);
            out[..n * d_a].copy_from_slice(&acts[self.layers()]);
            acts.into_iter().for_each(network::recycle);
            return;
        }
        out[..n * d_a]
            .par_chunks_mut(CHUNK * d_a)
            .enumerate()
            .for_each(|(c, out_chunk)| {
                let start = c * CHUNK;
                let m = out_chunk.len() / d_a;
                let acts = self.forward(&obs[start * d_s..(start + m) * d_s], m);
                out_chunk.copy_from_slice(&acts[self.layers()]);
                acts.into_iter().for_each(network::recycle);
            });
    }

    /// The action means of every whole observation row in `obs` (n × act_dim).
    pub fn means(&self, obs: &[f64]) -> Vec<f64> {
        let n = self.rows(obs);
        let mut out = vec![0.0; n * self.act_dim()];
        self.mean(obs, &mut out);
        out
    }

    /// log π(a_s|s_s) for each sample (obs n × obs_dim, actions n × act_dim).
    pub fn log_prob(&self, obs: &[f64], actions: &[f64]) -> Vec<f64> {
        let d_a = self.act_dim();
        let means = self.means(obs);
        let n = self.samples(obs.len(), actions.len(), d_a);
        diag_gaussian_log_probs(actions, &means, self.log_std(), n)
    }

    /// (1/n) Σ_s w_s ∇θ log π(a_s|s_s): with w = advantages this is the policy gradient of
    /// the surrogate at θ (ratio = 1), with n = 1 and w = `[1]` it is ∇θ log π of one sample.
    pub fn grad_log_prob(&self, obs: &[f64], actions: &[f64], weights: &[f64]) -> Vec<f64> {
        self.forward_cache(obs).grad_log_prob(actions, weights)
    }

    /// D_KL(self ‖ other) averaged over the observations: the analytic KL of the two diagonal
    /// Gaussians in each state, in log-std form (no σ is ever formed). 0 for no observation.
    pub fn mean_kl(&self, other: &Policy, obs: &[f64]) -> f64 {
        let d_a = self.act_dim();
        let (mu_p, mu_q) = (self.means(obs), other.means(obs));
        let n = mu_p.len().checked_div(d_a).unwrap_or(0);
        if n == 0 || other.act_dim() != d_a {
            return 0.0;
        }
        diag_gaussian_mean_kl(&mu_p, self.log_std(), &mu_q, other.log_std(), n)
    }

    /// F·v, the Fisher information of π averaged over `obs`, times v (see [`ForwardCache`]).
    pub fn fisher_vector_product(&self, obs: &[f64], v: &[f64]) -> Vec<f64> {
        self.forward_cache(obs).fisher_vector_product(v)
    }

    /// The forward pass over `obs`, kept so that repeated gradients and Fisher-vector products
    /// at this θ (the conjugate gradient's inner loop) do not recompute it.
    pub fn forward_cache(&self, obs: &[f64]) -> ForwardCache<'_> {
        ForwardCache::new(self, obs)
    }

    /// Whole observation rows in `obs` (0 when obs_dim is 0: no state, no sample).
    fn rows(&self, obs: &[f64]) -> usize {
        obs.len().checked_div(self.obs_dim()).unwrap_or(0)
    }
}

/// `f(0), f(1), …, f(chunks − 1)` in order: on the thread pool when there is more than one
/// chunk, inline otherwise (small batches skip the pool's hand-off).
fn map_chunks<T: Send>(chunks: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    if chunks <= 1 {
        (0..chunks).map(f).collect()
    } else {
        (0..chunks).into_par_iter().map(f).collect()
    }
}
