//! [`ForwardCache`]: the forward pass of a policy over a fixed batch, in chunks of [`CHUNK`]
//! samples, and what TRPO computes from it at that θ: the weighted ∇θ log π and the exact
//! Fisher-vector product, each reduced over chunks in chunk order.

use super::network::{recycle, zeros};
use super::{map_chunks, Policy, CHUNK};

/// The forward pass of a policy over a fixed set of observations, in chunks of [`CHUNK`].
pub struct ForwardCache<'a> {
    policy: &'a Policy,
    n: usize,
    /// Per chunk, the activations of [`Policy::forward`].
    chunks: Vec<Vec<Vec<f64>>>,
    /// [`Policy::transposed_weights`], shared by every backward pass at this θ.
    weights_t: Vec<Vec<f64>>,
}

impl<'a> ForwardCache<'a> {
    /// The forward pass of `policy` over every whole observation row of `obs`, chunk by chunk
    /// (on the thread pool when there is more than one chunk).
    pub(super) fn new(policy: &'a Policy, obs: &[f64]) -> ForwardCache<'a> {
        let d_s = policy.obs_dim();
        let n = policy.rows(obs);
        let chunks = map_chunks(n.div_ceil(CHUNK), |c| {
            let start = c * CHUNK;
            let m = CHUNK.min(n - start);
            policy.forward(&obs[start * d_s..(start + m) * d_s], m)
        });
        ForwardCache {
            policy,
            n,
            chunks,
            weights_t: policy.transposed_weights(),
        }
    }
}

impl ForwardCache<'_> {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The means (n × act_dim).
    pub fn means(&self) -> Vec<f64> {
        let last = self.policy.layers();
        self.chunks
            .iter()
            .flat_map(|acts| acts[last].iter().copied())
            .collect()
    }

    /// (1/n) Σ_s w_s ∇θ log π(a_s|s_s) (see [`Policy::grad_log_prob`]); actions n × act_dim.
    /// A missing weight or action counts as a NaN, so a short input shows as non-finite.
    ///
    /// With z = (a − μ)/σ: ∂ log π/∂μ = (a − μ)·exp(−2 log σ), ∂ log π/∂log σ = z² − 1.
    pub fn grad_log_prob(&self, actions: &[f64], weights: &[f64]) -> Vec<f64> {
        let p = self.policy;
        let d_a = p.act_dim();
        // e^{−log σ_j} and e^{−2 log σ_j} once per dimension (the same values every sample's
        // expression used when it computed them itself).
        let inv_std: Vec<f64> = p.log_std().iter().map(|&ls| libm::exp(-ls)).collect();
        let precision: Vec<f64> = p.log_std().iter().map(|&ls| libm::exp(-2.0 * ls)).collect();
        let partials: Vec<(Vec<f64>, Vec<f64>)> = map_chunks(self.chunks.len(), |c| {
            let acts = &self.chunks[c];
            let start = c * CHUNK;
            let mu = &acts[p.layers()];
            let m = mu.len() / d_a.max(1);
            let mut g = vec![0.0; m * d_a];
            let mut grad_log_std = vec![0.0; d_a];
            for s in 0..m {
                let w_s = weights.get(start + s).copied().unwrap_or(f64::NAN);
                for j in 0..d_a {
                    let a = actions
                        .get((start + s) * d_a + j)
                        .copied()
                        .unwrap_or(f64::NAN);
                    let diff = a - mu[s * d_a + j];
                    let z = diff * inv_std[j];
                    g[s * d_a + j] = w_s * diff * precision[j];
                    grad_log_std[j] += w_s * (z * z - 1.0);
                }
            }
            let mut grad = zeros(p.num_params());
            p.backward(acts, &self.weights_t, m, g, &mut grad);
            (grad, grad_log_std)
        });
        self.reduce(partials)
    }

    /// F·v: the Fisher information of π averaged over the samples, times v (Gauss–Newton
    /// form, exact for a Gaussian): for the mean network (1/n) Σ_s J_sᵀ diag(exp(−2 log σ)) J_s
    /// v (J_s = ∂μ(s)/∂θ; a Jacobian-vector product, then a vector-Jacobian product); for the
    /// log-std block 2·v, since the Fisher of a Gaussian in log σ is 2 and the mean and log σ
    /// blocks are orthogonal.
    pub fn fisher_vector_product(&self, v: &[f64]) -> Vec<f64> {
        let p = self.policy;
        let d_a = p.act_dim();
        let k = p.num_params();
        if v.len() != k {
            return vec![f64::NAN; k];
        }
        let precision: Vec<f64> = p.log_std().iter().map(|&ls| libm::exp(-2.0 * ls)).collect();
        let partials: Vec<(Vec<f64>, Vec<f64>)> = map_chunks(self.chunks.len(), |c| {
            let acts = &self.chunks[c];
            let m = acts[p.layers()].len() / d_a.max(1);
            let mut jv = p.jvp(acts, m, v);
            for row in jv.chunks_mut(d_a.max(1)) {
                for (u_j, &prec_j) in row.iter_mut().zip(&precision) {
                    *u_j *= prec_j;
                }
            }
            let mut grad = zeros(k);
            p.backward(acts, &self.weights_t, m, jv, &mut grad);
            (grad, Vec::new())
        });
        let mut fv = self.reduce(partials);
        for j in 0..d_a {
            fv[k - d_a + j] = 2.0 * v[k - d_a + j];
        }
        fv
    }

    /// Adds the per-chunk partial sums in chunk order and divides by n; the second part of
    /// each partial, when present, is the log-std block.
    fn reduce(&self, partials: Vec<(Vec<f64>, Vec<f64>)>) -> Vec<f64> {
        let p = self.policy;
        let (k, d_a) = (p.num_params(), p.act_dim());
        let mut total = vec![0.0; k];
        for (grad, grad_log_std) in partials {
            for (t, g) in total.iter_mut().zip(&grad) {
                *t += g;
            }
            recycle(grad);
            for (t, g) in total[k - d_a..].iter_mut().zip(&grad_log_std) {
                *t += g;
            }
        }
        if self.n > 0 {
            let inv_n = 1.0 / self.n as f64;
            total.iter_mut().for_each(|t| *t *= inv_n);
        }
        total
    }
}
