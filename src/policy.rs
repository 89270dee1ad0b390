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
//! result does not depend on the number of threads. Transcendentals come from `libm`.
//!
//! Architecture Invariant: this room knows nothing of specs, environments or TRPO; it takes
//! plain slices.

use crate::rng::Rng;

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
}

/// A Gaussian policy π(a|s) = N(MLP(s / obs_scale), diag(exp(log_std))²).
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    activation: Activation,
    obs_scale: Vec<f64>,
    /// Layer widths [obs_dim, hidden…, act_dim].
    sizes: Vec<usize>,
    /// The flat parameter vector (layout in the module docs).
    params: Vec<f64>,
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
            params,
        })
    }

    /// Number of weight layers L (1 for the linear policy).
    fn layers(&self) -> usize {
        self.sizes.len() - 1
    }

    /// Offsets (weights, bias) of layer `l` in `params`.
    fn layer_offsets(&self, l: usize) -> (usize, usize) {
        let mut off = 0;
        for k in 0..l {
            off += (self.sizes[k] + 1) * self.sizes[k + 1];
        }
        (off, off + self.sizes[l] * self.sizes[l + 1])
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
        use rayon::prelude::*;
        out[..n * d_a]
            .par_chunks_mut(CHUNK * d_a)
            .enumerate()
            .for_each(|(c, out_chunk)| {
                let start = c * CHUNK;
                let m = out_chunk.len() / d_a.max(1);
                let acts = self.forward(&obs[start * d_s..(start + m) * d_s], m);
                out_chunk.copy_from_slice(&acts[self.layers()]);
            });
    }

    /// The forward pass of m samples: `acts[0]` the scaled observations, `acts[ℓ]` the
    /// post-activation outputs of hidden layer ℓ, `acts[L]` the means (each m × width).
    fn forward(&self, obs: &[f64], m: usize) -> Vec<Vec<f64>> {
        let d_s = self.obs_dim();
        let mut x = vec![0.0; m * d_s];
        for s in 0..m {
            for i in 0..d_s {
                x[s * d_s + i] = obs[s * d_s + i] / self.obs_scale[i];
            }
        }
        let mut acts = Vec::with_capacity(self.layers() + 1);
        acts.push(x);
        for l in 0..self.layers() {
            let mut y = self.affine(l, &acts[l], m);
            if l + 1 < self.layers() {
                self.activate(&mut y);
            }
            acts.push(y);
        }
        acts
    }

    /// y = x·W_ℓ + b_ℓ for m rows (sum over inputs in index order).
    fn affine(&self, l: usize, x: &[f64], m: usize) -> Vec<f64> {
        let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
        let (w_off, b_off) = self.layer_offsets(l);
        let w = &self.params[w_off..b_off];
        let b = &self.params[b_off..b_off + fan_out];
        let mut y = vec![0.0; m * fan_out];
        for s in 0..m {
            let y_row = &mut y[s * fan_out..(s + 1) * fan_out];
            y_row.copy_from_slice(b);
            let x_row = &x[s * fan_in..(s + 1) * fan_in];
            for (i, &x_i) in x_row.iter().enumerate() {
                let w_row = &w[i * fan_out..(i + 1) * fan_out];
                for (y_j, &w_ij) in y_row.iter_mut().zip(w_row) {
                    *y_j += x_i * w_ij;
                }
            }
        }
        y
    }

    /// Applies the hidden nonlinearity in place.
    fn activate(&self, z: &mut [f64]) {
        match self.activation {
            Activation::Tanh => z.iter_mut().for_each(|v| *v = libm::tanh(*v)),
            Activation::Relu => z.iter_mut().for_each(|v| *v = v.max(0.0)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arch(hidden: &[usize], activation: Activation) -> Architecture {
        Architecture {
            hidden: hidden.to_vec(),
            activation,
        }
    }

    #[test]
    fn labels_follow_the_table_convention() {
        assert_eq!(arch(&[], Activation::Tanh).label(), "linear");
        assert_eq!(arch(&[32, 32], Activation::Tanh).label(), "mlp(2,32)");
        assert_eq!(arch(&[64, 32], Activation::Tanh).label(), "mlp[64,32]");
        assert_eq!(arch(&[16], Activation::Relu).label(), "mlp(1,16,relu)");
        assert_eq!(arch(&[8, 4], Activation::Relu).label(), "mlp[8,4,relu]");
    }

    #[test]
    fn fresh_policy_has_documented_shape_and_initial_mean() {
        let mut rng = Rng::new(7);
        let p = Policy::init(
            &arch(&[3, 5], Activation::Tanh),
            &[2.0, 4.0],
            1,
            &[0.5],
            &[2.0],
            &mut rng,
        );
        assert_eq!(p.obs_dim(), 2);
        assert_eq!(p.act_dim(), 1);
        assert_eq!(p.num_params(), (2 * 3 + 3) + (3 * 5 + 5) + (5 + 1) + 1);
        assert_eq!(p.log_std(), &[libm::log(2.0)]);
        let mut out = [0.0; 2];
        p.mean(&[0.0, 0.0, 1.0, -1.0], &mut out);
        // Zero input: hidden biases 0 ⇒ hidden outputs 0 ⇒ mean = output bias exactly.
        assert_eq!(out[0], 0.5);
        // Small output layer: the mean stays near init_mean elsewhere too.
        assert!((out[1] - 0.5).abs() < 0.05, "{}", out[1]);
    }

    #[test]
    fn linear_mean_is_hand_computed_affine_map() {
        let mut rng = Rng::new(1);
        let p = Policy::init(
            &arch(&[], Activation::Tanh),
            &[2.0],
            2,
            &[0.0],
            &[1.0],
            &mut rng,
        );
        // Layout: W (1 × 2), b (2), log_std (2).
        let p = p.with_params(vec![3.0, -1.0, 0.5, 0.25, 0.0, 0.0]).unwrap();
        let mut out = [0.0; 4];
        p.mean(&[4.0, -2.0], &mut out);
        assert_eq!(out, [6.5, -1.75, -2.5, 1.25]);
    }
}
