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
//! the hidden layers' tanh, which is this module's own [`tanh`] in plain IEEE arithmetic.
//!
//! **Wider vectors, same bits.** The matrix products and elementwise kernels are each written
//! once as an `#[inline(always)]` generic body and compiled twice: for the baseline target
//! (x86-64: SSE2) and inside `#[target_feature(enable = "avx2")]`, the latter chosen at run
//! time when the CPU has AVX2 (`simd_kernel!`). This runtime dispatch cannot change a bit:
//! 1. the bodies only use `+ − × ÷`, comparisons, selects and bit operations, each exactly
//!    rounded IEEE-754 in every vector width (SSE2 and AVX2 round the same way per lane, with
//!    the same default rounding mode and no flush-to-zero);
//! 2. no fused multiply-add: only "avx2" is enabled, not "fma", and Rust never contracts
//!    `a * b + c` into one on its own;
//! 3. vectors only run across independent outputs: every sum keeps its written order
//!    (LLVM does not reassociate floating-point adds without fast-math, which Rust never
//!    enables), so the register tile shape, which differs per copy, changes no value.
//!
//! Tests run both copies on the same inputs (kernels on awkward sizes, and a whole policy's
//! means, gradients and Fisher-vector products) and compare the bits.
//!
//! Architecture Invariant: this room knows nothing of specs, environments or TRPO; it takes
//! plain slices.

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
        if d_a == 0 || n == 0 {
            return;
        }
        if n <= CHUNK {
            // One chunk (the rollout's per-step call): no trip through the thread pool.
            let acts = self.forward(&obs[..n * d_s], n);
            out[..n * d_a].copy_from_slice(&acts[self.layers()]);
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
        (0..n)
            .map(|s| {
                let row = s * d_a..(s + 1) * d_a;
                diag_gaussian_log_prob(&actions[row.clone()], &means[row], self.log_std())
            })
            .collect()
    }

    /// (1/n) Σ_s w_s ∇θ log π(a_s|s_s): with w = advantages this is the policy gradient of
    /// the surrogate at θ (ratio = 1), with n = 1 and w = [1] it is ∇θ log π of one sample.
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
        let mut sum = 0.0;
        for s in 0..n {
            let row = s * d_a..(s + 1) * d_a;
            sum += diag_gaussian_kl(
                &mu_p[row.clone()],
                self.log_std(),
                &mu_q[row],
                other.log_std(),
            );
        }
        sum / n as f64
    }

    /// F·v, the Fisher information of π averaged over `obs`, times v (see [`ForwardCache`]).
    pub fn fisher_vector_product(&self, obs: &[f64], v: &[f64]) -> Vec<f64> {
        self.forward_cache(obs).fisher_vector_product(v)
    }

    /// The forward pass over `obs`, kept so that repeated gradients and Fisher-vector products
    /// at this θ (the conjugate gradient's inner loop) do not recompute it.
    pub fn forward_cache(&self, obs: &[f64]) -> ForwardCache<'_> {
        let d_s = self.obs_dim();
        let n = self.rows(obs);
        let chunks = map_chunks(n.div_ceil(CHUNK), |c| {
            let start = c * CHUNK;
            let m = CHUNK.min(n - start);
            self.forward(&obs[start * d_s..(start + m) * d_s], m)
        });
        ForwardCache {
            policy: self,
            n,
            chunks,
        }
    }

    /// Whole observation rows in `obs` (0 when obs_dim is 0: no state, no sample).
    fn rows(&self, obs: &[f64]) -> usize {
        obs.len().checked_div(self.obs_dim()).unwrap_or(0)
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

    /// (W_ℓ, b_ℓ) of layer ℓ as slices of `params`.
    fn layer(&self, l: usize) -> (&[f64], &[f64]) {
        let (w_off, b_off) = self.layer_offsets(l);
        (
            &self.params[w_off..b_off],
            &self.params[b_off..b_off + self.sizes[l + 1]],
        )
    }

    /// y = x·W_ℓ + b_ℓ for m rows (each sum starts at b_j and adds inputs in index order).
    fn affine(&self, l: usize, x: &[f64], m: usize) -> Vec<f64> {
        let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
        let (w, b) = self.layer(l);
        let mut y = Vec::with_capacity(m * fan_out);
        for _ in 0..m {
            y.extend_from_slice(b);
        }
        matmul_acc(Simd::current(), x, w, &mut y, m, fan_in, fan_out);
        y
    }

    /// Applies the hidden nonlinearity in place.
    fn activate(&self, z: &mut [f64]) {
        match self.activation {
            Activation::Tanh => tanh_in_place(Simd::current(), z),
            Activation::Relu => z.iter_mut().for_each(|v| *v = v.max(0.0)),
        }
    }

    /// Multiplies `g` in place by the activation's derivative, read off its output h
    /// (tanh' = 1 − h², relu' = [h > 0]).
    fn times_activation_derivative(&self, g: &mut [f64], h: &[f64]) {
        match self.activation {
            Activation::Tanh => times_tanh_derivative(Simd::current(), g, h),
            Activation::Relu => {
                for (g_k, &h_k) in g.iter_mut().zip(h) {
                    if h_k <= 0.0 {
                        *g_k = 0.0;
                    }
                }
            }
        }
    }

    /// Reverse mode through the mean network for one chunk: adds Σ_s g_sᵀ ∂μ(s)/∂θ to the
    /// weight and bias entries of `grad` (`g` is m × act_dim, consumed).
    fn backward(&self, acts: &[Vec<f64>], m: usize, mut g: Vec<f64>, grad: &mut [f64]) {
        for l in (0..self.layers()).rev() {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let (w_off, b_off) = self.layer_offsets(l);
            let (grad_w, grad_rest) = grad[w_off..].split_at_mut(b_off - w_off);
            // ∂/∂W_ij = Σ_s x_si g_sj and ∂/∂b_j = Σ_s g_sj, samples in order.
            matmul_t_acc(Simd::current(), &acts[l], &g, grad_w, m, fan_in, fan_out);
            for g_row in g.chunks_exact(fan_out) {
                for (b_j, &g_j) in grad_rest[..fan_out].iter_mut().zip(g_row) {
                    *b_j += g_j;
                }
            }
            if l == 0 {
                break;
            }
            // g ← (g·W_ℓᵀ) ⊙ act'(h_ℓ), with Wᵀ copied so the product runs on rows.
            let (w, _) = self.layer(l);
            let mut w_t = vec![0.0; fan_in * fan_out];
            for i in 0..fan_in {
                for j in 0..fan_out {
                    w_t[j * fan_in + i] = w[i * fan_out + j];
                }
            }
            let mut g_prev = vec![0.0; m * fan_in];
            matmul_acc(Simd::current(), &g, &w_t, &mut g_prev, m, fan_out, fan_in);
            self.times_activation_derivative(&mut g_prev, &acts[l]);
            g = g_prev;
        }
    }

    /// Forward mode through the mean network for one chunk: J·v, the directional derivative
    /// of the means (m × act_dim) along the weight and bias entries of `v`.
    fn jvp(&self, acts: &[Vec<f64>], m: usize, v: &[f64]) -> Vec<f64> {
        let mut t: Vec<f64> = Vec::new(); // tangent of the layer input (none for the input)
        for l in 0..self.layers() {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let (w_off, b_off) = self.layer_offsets(l);
            let (w, _) = self.layer(l);
            let (dw, db) = (&v[w_off..b_off], &v[b_off..b_off + fan_out]);
            // ẏ = db + x·dW + ẋ·W (ẋ = 0 for the observations).
            let mut y = Vec::with_capacity(m * fan_out);
            for _ in 0..m {
                y.extend_from_slice(db);
            }
            matmul_acc(Simd::current(), &acts[l], dw, &mut y, m, fan_in, fan_out);
            if l > 0 {
                matmul_acc(Simd::current(), &t, w, &mut y, m, fan_in, fan_out);
            }
            if l + 1 < self.layers() {
                self.times_activation_derivative(&mut y, &acts[l + 1]);
            }
            t = y;
        }
        t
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

// ---------------------------------------------------------------------------------------
// Kernels: one generic body each, compiled for baseline x86-64 and again for AVX2
// ---------------------------------------------------------------------------------------

/// Which compiled copy of the kernels runs (the module docs, "Wider vectors", say why both
/// give the same bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Simd {
    /// The crate's target (x86-64: SSE2, 2 doubles per vector).
    Baseline,
    /// The same bodies compiled with AVX2 enabled (4 doubles per vector), never FMA.
    Avx2,
}

impl Simd {
    /// The widest copy this CPU runs (tests can pin the baseline on their own thread).
    fn current() -> Simd {
        #[cfg(test)]
        if tests::BASELINE_ONLY.with(|b| b.get()) {
            return Simd::Baseline;
        }
        if avx2_detected() {
            Simd::Avx2
        } else {
            Simd::Baseline
        }
    }
}

/// Whether the CPU has AVX2 (cached by std after the first query).
fn avx2_detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `fn $name(simd: Simd, args…)` running `$body` (an `#[inline(always)]` generic kernel) with
/// the baseline tile shape, or inside `#[target_feature(enable = "avx2")]` with the AVX2 tile
/// shape when `simd` is `Avx2` and the CPU has AVX2. The body is written once; only the
/// instruction set it is compiled for (and its register tiling) differ.
macro_rules! simd_kernel {
    (
        $(#[$doc:meta])*
        fn $name:ident($($arg:ident: $ty:ty),* $(,)?) = $body:ident
            { baseline: [$($base:tt)*], avx2: [$($wide:tt)*] }
    ) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        fn $name(simd: Simd, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            if simd == Simd::Avx2 && avx2_detected() {
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn wide($($arg: $ty),*) {
                    $body::<$($wide)*>($($arg),*)
                }
                // SAFETY: the CPU supports AVX2 (checked just above), the one requirement of
                // calling a `#[target_feature(enable = "avx2")]` function.
                unsafe { wide($($arg),*) };
                return;
            }
            let _ = simd;
            $body::<$($base)*>($($arg),*)
        }
    };
}

simd_kernel! {
    /// y += x·w for x (m × k), w (k × n), y (m × n), all row-major. Every y_sj adds its k
    /// terms x_si·w_ij in i order onto its old value, whatever the tiling and the vector
    /// width: only independent outputs share a vector register.
    fn matmul_acc(x: &[f64], w: &[f64], y: &mut [f64], m: usize, k: usize, n: usize)
        = matmul_acc_body { baseline: [2, 8], avx2: [4, 8] }
}

simd_kernel! {
    /// c += aᵀ·b for a (m × k), b (m × n), c (k × n): every c_ij adds a_si·b_sj in sample
    /// order s onto its old value, whatever the tiling and the vector width.
    fn matmul_t_acc(a: &[f64], b: &[f64], c: &mut [f64], m: usize, k: usize, n: usize)
        = matmul_t_acc_body { baseline: [2, 8], avx2: [4, 8] }
}

simd_kernel! {
    /// z ← tanh z elementwise ([`tanh`]).
    fn tanh_in_place(z: &mut [f64]) = tanh_in_place_body { baseline: [], avx2: [] }
}

simd_kernel! {
    /// g ← g ⊙ (1 − h²), tanh' read off its output h.
    fn times_tanh_derivative(g: &mut [f64], h: &[f64])
        = times_tanh_derivative_body { baseline: [], avx2: [] }
}

#[inline(always)]
fn tanh_in_place_body(z: &mut [f64]) {
    for v in z.iter_mut() {
        *v = tanh(*v);
    }
}

#[inline(always)]
fn times_tanh_derivative_body(g: &mut [f64], h: &[f64]) {
    for (g_k, &h_k) in g.iter_mut().zip(h) {
        *g_k *= 1.0 - h_k * h_k;
    }
}

/// Rows of one output block in the kernels' remainder columns (vectorised across rows).
const REMAINDER_ROWS: usize = 8;

/// [`matmul_acc`] with R × C register tiles: R rows at a time (then single rows), their x
/// values packed input-major so the tile's inner loop reads R consecutive values per input;
/// for each, column panels of C outputs kept in registers across the whole k loop; the last
/// n mod C columns in blocks of [`REMAINDER_ROWS`] rows, one column at a time.
#[inline(always)]
fn matmul_acc_body<const R: usize, const C: usize>(
    x: &[f64],
    w: &[f64],
    y: &mut [f64],
    m: usize,
    k: usize,
    n: usize,
) {
    if k == 0 || n == 0 {
        return;
    }
    let full_cols = n - n % C;
    if full_cols > 0 {
        let mut x_packed = vec![[0.0; R]; k];
        let mut x_single = vec![[0.0; 1]; k];
        let mut s0 = 0;
        while s0 < m {
            if s0 + R <= m {
                pack_rows(x, s0, k, &mut x_packed);
                for j0 in (0..full_cols).step_by(C) {
                    matmul_acc_tile::<R, C>(&x_packed, w, y, s0, j0, n);
                }
                s0 += R;
            } else {
                pack_rows(x, s0, k, &mut x_single);
                for j0 in (0..full_cols).step_by(C) {
                    matmul_acc_tile::<1, C>(&x_single, w, y, s0, j0, n);
                }
                s0 += 1;
            }
        }
    }
    for j in full_cols..n {
        let mut s0 = 0;
        while s0 < m {
            let rows = REMAINDER_ROWS.min(m - s0);
            let mut acc = [0.0; REMAINDER_ROWS];
            for r in 0..rows {
                acc[r] = y[(s0 + r) * n + j];
            }
            for i in 0..k {
                let w_ij = w[i * n + j];
                for r in 0..rows {
                    acc[r] += x[(s0 + r) * k + i] * w_ij;
                }
            }
            for r in 0..rows {
                y[(s0 + r) * n + j] = acc[r];
            }
            s0 += rows;
        }
    }
}

/// `packed[i][r] = x[(s0 + r)·k + i]`: rows s0..s0 + R of x, input-major.
#[inline(always)]
fn pack_rows<const R: usize>(x: &[f64], s0: usize, k: usize, packed: &mut [[f64; R]]) {
    for (r, row) in x[s0 * k..(s0 + R) * k].chunks_exact(k).enumerate() {
        for (p_i, &x_i) in packed.iter_mut().zip(row) {
            p_i[r] = x_i;
        }
    }
}

/// One R × C tile of [`matmul_acc_body`]: rows s0.. (packed), columns j0...
#[inline(always)]
fn matmul_acc_tile<const R: usize, const C: usize>(
    x_packed: &[[f64; R]],
    w: &[f64],
    y: &mut [f64],
    s0: usize,
    j0: usize,
    n: usize,
) {
    let mut acc = [[0.0; C]; R];
    for (r, acc_r) in acc.iter_mut().enumerate() {
        acc_r.copy_from_slice(&y[(s0 + r) * n + j0..(s0 + r) * n + j0 + C]);
    }
    for (x_i, w_row) in x_packed.iter().zip(w.chunks_exact(n)) {
        let w_i: &[f64; C] = w_row[j0..j0 + C].try_into().unwrap_or(&[0.0; C]);
        for (acc_r, &x_ri) in acc.iter_mut().zip(x_i) {
            for c in 0..C {
                acc_r[c] += x_ri * w_i[c];
            }
        }
    }
    for (r, acc_r) in acc.iter().enumerate() {
        y[(s0 + r) * n + j0..(s0 + r) * n + j0 + C].copy_from_slice(acc_r);
    }
}

/// [`matmul_t_acc`] with R × C register tiles over (i, j), each kept in registers across the
/// whole sample loop; the last n mod C columns in blocks of [`REMAINDER_ROWS`] values of i
/// (contiguous in a's rows), one column at a time.
#[inline(always)]
fn matmul_t_acc_body<const R: usize, const C: usize>(
    a: &[f64],
    b: &[f64],
    c: &mut [f64],
    m: usize,
    k: usize,
    n: usize,
) {
    if k == 0 || n == 0 {
        return;
    }
    let mut j0 = 0;
    while j0 + C <= n {
        let mut i0 = 0;
        while i0 + R <= k {
            matmul_t_acc_tile::<R, C>(a, b, c, i0, j0, m, k, n);
            i0 += R;
        }
        while i0 < k {
            matmul_t_acc_tile::<1, C>(a, b, c, i0, j0, m, k, n);
            i0 += 1;
        }
        j0 += C;
    }
    for j in j0..n {
        let mut i0 = 0;
        while i0 < k {
            let rows = REMAINDER_ROWS.min(k - i0);
            let mut acc = [0.0; REMAINDER_ROWS];
            for r in 0..rows {
                acc[r] = c[(i0 + r) * n + j];
            }
            for s in 0..m {
                let b_sj = b[s * n + j];
                for r in 0..rows {
                    acc[r] += a[s * k + i0 + r] * b_sj;
                }
            }
            for r in 0..rows {
                c[(i0 + r) * n + j] = acc[r];
            }
            i0 += rows;
        }
    }
}

/// One R × C tile of [`matmul_t_acc_body`]: rows i0.. of c, columns j0...
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn matmul_t_acc_tile<const R: usize, const C: usize>(
    a: &[f64],
    b: &[f64],
    c: &mut [f64],
    i0: usize,
    j0: usize,
    m: usize,
    k: usize,
    n: usize,
) {
    let mut acc = [[0.0; C]; R];
    for (r, acc_r) in acc.iter_mut().enumerate() {
        acc_r.copy_from_slice(&c[(i0 + r) * n + j0..(i0 + r) * n + j0 + C]);
    }
    for (a_row, b_row) in a.chunks_exact(k).zip(b.chunks_exact(n)).take(m) {
        let b_s: &[f64; C] = b_row[j0..j0 + C].try_into().unwrap_or(&[0.0; C]);
        let a_s: &[f64; R] = a_row[i0..i0 + R].try_into().unwrap_or(&[0.0; R]);
        for (r, acc_r) in acc.iter_mut().enumerate() {
            let a_sr = a_s[r];
            for col in 0..C {
                acc_r[col] += a_sr * b_s[col];
            }
        }
    }
    for (r, acc_r) in acc.iter().enumerate() {
        c[(i0 + r) * n + j0..(i0 + r) * n + j0 + C].copy_from_slice(acc_r);
    }
}

/// The forward pass of a policy over a fixed set of observations, in chunks of [`CHUNK`].
pub struct ForwardCache<'a> {
    policy: &'a Policy,
    n: usize,
    /// Per chunk, the activations of [`Policy::forward`].
    chunks: Vec<Vec<Vec<f64>>>,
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
        let log_std = p.log_std();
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
                    let z = diff * libm::exp(-log_std[j]);
                    g[s * d_a + j] = w_s * diff * libm::exp(-2.0 * log_std[j]);
                    grad_log_std[j] += w_s * (z * z - 1.0);
                }
            }
            let mut grad = vec![0.0; p.num_params()];
            p.backward(acts, m, g, &mut grad);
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
            let mut grad = vec![0.0; k];
            p.backward(acts, m, jv, &mut grad);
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

// ---------------------------------------------------------------------------------------
// tanh
// ---------------------------------------------------------------------------------------

/// ln 2 in two parts for the Cody–Waite reduction (fdlibm's `ln2_hi`, `ln2_lo`): `ln2_hi` has
/// 21 trailing zero bits, so k·LN2_HI is exact for every k this function forms (k ≤ 73).
const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// 1 / ln 2.
const INV_LN2: f64 = std::f64::consts::LOG2_E;
/// 1.5·2⁵²: adding it rounds a float of magnitude < 2⁵¹ to the nearest integer (ties to
/// even) and leaves that integer in the low bits of the sum, without a float-to-int
/// conversion (which would not vectorise).
const ROUND_SHIFTER: f64 = 6_755_399_441_055_744.0;
/// 2|x| is capped here: e^50 − 1 ≈ 5·10²¹ is so large that e/(e + 2) rounds to exactly 1, and
/// 2^k stays far from overflow.
const TANH_TWO_X_CAP: f64 = 50.0;
/// 1/n! for n = 2..=13: expm1(r) = r + r²·Σ_n r^(n−2)/n! on |r| ≤ ln2/2; the first omitted
/// term r¹⁴/14! is below 1e-17 relative to expm1(r) there.
const EXPM1_TAYLOR: [f64; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// tanh x for the hidden layers, in plain IEEE arithmetic (`+ − × ÷`, bit operations; no
/// library call, no table, no fused multiply-add), so it gives the same bits on every CPU and
/// vectorises inside the layer loop (every branch is a per-lane select).
///
/// tanh|x| = e / (e + 2) = 1 − 2/(e + 2) with e = expm1(2|x|) = 2^k·(expm1(r) + 1) − 1,
/// 2|x| = k·ln 2 + r, |r| ≤ ln2/2, expm1(r) by its Taylor polynomial to r¹³. For small |x|
/// (k = 0) e is expm1(r) itself, so there is no cancellation and the relative error stays a
/// few ulp down to subnormals; for 2|x| ≥ 50 the result is exactly 1. The sign is copied back
/// (tanh is odd, −0 stays −0); NaN gives NaN. Not correctly rounded (a few ulp, tested against
/// `libm::tanh` below ~1e-15 relative); its own bits are what the results depend on.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let two_x = 2.0 * x.abs();
    // NaN also takes the cap here; it is restored at the end.
    let y = if two_x < TANH_TWO_X_CAP {
        two_x
    } else {
        TANH_TWO_X_CAP
    };
    let shifted = y * INV_LN2 + ROUND_SHIFTER;
    let k = shifted - ROUND_SHIFTER; // round(y / ln 2), 0 ≤ k ≤ 73
    let r = (y - k * LN2_HI) - k * LN2_LO;
    let mut q = EXPM1_TAYLOR[11];
    for &c in EXPM1_TAYLOR[..11].iter().rev() {
        q = c + r * q;
    }
    let expm1_r = r + (r * r) * q;
    // 2^k from the integer in the low bits of `shifted`: exponent field k + 1023.
    let two_k = f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52);
    let e = two_k * expm1_r + (two_k - 1.0);
    // tanh = e/(e + 2) = 1 − 2/(e + 2). The first is free of cancellation for small |x|; the
    // second is monotone where tanh rounds towards 1 (there e/(e + 2) wobbles by an ulp as
    // e + 2 rounds up or down), and loses nothing for 2|x| ≥ 1 (tanh ≥ 0.46).
    let inv = 1.0 / (e + 2.0);
    let t = if y < 1.0 { e * inv } else { 1.0 - 2.0 * inv };
    let t = t.copysign(x);
    if x.is_nan() {
        x
    } else {
        t
    }
}

/// log N(a; μ, diag(exp(log_std))²) = Σ_j −½ z_j² − log σ_j − ½ ln 2π, z_j = (a_j − μ_j)·e^{−log σ_j}.
pub fn diag_gaussian_log_prob(action: &[f64], mean: &[f64], log_std: &[f64]) -> f64 {
    let mut lp = 0.0;
    for ((&a, &mu), &ls) in action.iter().zip(mean).zip(log_std) {
        let z = (a - mu) * libm::exp(-ls);
        lp += -0.5 * z * z - ls - HALF_LN_TWO_PI;
    }
    lp
}

/// ½ ln 2π.
const HALF_LN_TWO_PI: f64 = 0.918_938_533_204_672_8;

/// D_KL(N(μ_p, σ_p²) ‖ N(μ_q, σ_q²)) for diagonal Gaussians, in log-std form:
/// Σ_j (log σ_q − log σ_p) + ½ e^{2(log σ_p − log σ_q)} + ½ ((μ_p − μ_q) e^{−log σ_q})² − ½
/// (Σ_j log σ_q/σ_p + (σ_p² + (μ_p − μ_q)²)/(2σ_q²) − ½ with every σ kept in log space).
pub fn diag_gaussian_kl(mu_p: &[f64], log_std_p: &[f64], mu_q: &[f64], log_std_q: &[f64]) -> f64 {
    let mut kl = 0.0;
    for j in 0..mu_p.len().min(mu_q.len()) {
        let d_ls = log_std_p[j] - log_std_q[j];
        let z = (mu_p[j] - mu_q[j]) * libm::exp(-log_std_q[j]);
        // ½(e^{2d} − 1) − d by expm1: no cancellation of O(1) terms for small d.
        kl += 0.5 * libm::expm1(2.0 * d_ls) - d_ls + 0.5 * z * z;
    }
    kl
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

    /// Relative error of our tanh against `libm::tanh` (absolute below 1e-300).
    fn tanh_rel_err(x: f64) -> f64 {
        let (ours, reference) = (tanh(x), libm::tanh(x));
        (ours - reference).abs() / reference.abs().max(1e-300)
    }

    #[test]
    fn tanh_matches_libm_to_1e_15_on_a_dense_grid() {
        let mut worst = (0.0, 0.0);
        // Uniform grid over the whole non-saturated range, and a log grid towards 0.
        let uniform = (-400_000..=400_000).map(|i| i as f64 * 5e-5);
        let log = (0..6_000).map(|i| libm::pow(10.0, -300.0 + i as f64 * 0.05));
        for x in uniform.chain(log.flat_map(|x| [x, -x])) {
            let e = tanh_rel_err(x);
            if e > worst.0 {
                worst = (e, x);
            }
        }
        assert!(
            worst.0 < 1e-15,
            "relative error {} at x = {}",
            worst.0,
            worst.1
        );
    }

    #[test]
    fn tanh_is_odd_and_monotone_and_saturates_exactly() {
        let grid: Vec<f64> = (-300_000..=300_000).map(|i| i as f64 * 1e-4).collect();
        for w in grid.windows(2) {
            assert!(tanh(w[0]) <= tanh(w[1]), "not monotone at {}", w[0]);
        }
        for &x in &grid {
            assert_eq!(tanh(-x).to_bits(), (-tanh(x)).to_bits(), "not odd at {x}");
        }
        for x in [25.0, 30.0, 1e3, 1e300, f64::MAX, f64::INFINITY] {
            assert_eq!(tanh(x), 1.0, "{x}");
            assert_eq!(tanh(-x), -1.0, "{x}");
        }
    }

    #[test]
    fn tanh_special_values() {
        assert_eq!(tanh(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
        // tanh x = x to double precision for |x| < 1e-9 (the next term is x³/3), subnormals
        // included.
        for x in [5e-324, 1e-310, 1e-200, 1e-20, 1e-10] {
            assert_eq!(tanh(x), x, "{x}");
            assert_eq!(tanh(-x), -x, "{x}");
        }
        assert!(tanh(f64::NAN).is_nan());
        assert!(tanh(-f64::NAN).is_nan());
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

    /// A policy with well-scaled random parameters (weights ~ N(0, 0.5²), log-std in ±0.5).
    fn random_policy(
        hidden: &[usize],
        activation: Activation,
        d_s: usize,
        d_a: usize,
        seed: u64,
    ) -> Policy {
        let mut rng = Rng::new(seed);
        let scale: Vec<f64> = (0..d_s).map(|i| 1.0 + i as f64).collect();
        let p = Policy::init(
            &arch(hidden, activation),
            &scale,
            d_a,
            &[0.0],
            &[1.0],
            &mut rng,
        );
        let k = p.num_params();
        let mut theta: Vec<f64> = (0..k).map(|_| 0.5 * rng.normal()).collect();
        for j in 0..d_a {
            theta[k - d_a + j] = rng.uniform(-0.5, 0.5);
        }
        p.with_params(theta).unwrap()
    }

    fn random_rows(n: usize, d: usize, seed: u64) -> Vec<f64> {
        let mut rng = Rng::new(seed);
        (0..n * d).map(|_| rng.normal()).collect()
    }

    fn perturbed(p: &Policy, k: usize, h: f64) -> Policy {
        let mut theta = p.params().to_vec();
        theta[k] += h;
        p.with_params(theta).unwrap()
    }

    /// max_k |a_k − b_k| / max_k |b_k|.
    fn rel_err(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let err = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        err / scale
    }

    const ARCHS: [&[usize]; 3] = [&[], &[16], &[8, 8, 8]];

    #[test]
    fn grad_log_prob_matches_central_differences() {
        for (c, hidden) in ARCHS.iter().enumerate() {
            for activation in [Activation::Tanh, Activation::Relu] {
                let (d_s, d_a) = (3, 2);
                let p = random_policy(hidden, activation, d_s, d_a, 10 + c as u64);
                let obs = random_rows(1, d_s, 20 + c as u64);
                let act = random_rows(1, d_a, 30 + c as u64);
                let g = p.grad_log_prob(&obs, &act, &[1.0]);
                let h = 1e-5;
                let fd: Vec<f64> = (0..p.num_params())
                    .map(|k| {
                        let up = perturbed(&p, k, h).log_prob(&obs, &act)[0];
                        let down = perturbed(&p, k, -h).log_prob(&obs, &act)[0];
                        (up - down) / (2.0 * h)
                    })
                    .collect();
                let e = rel_err(&g, &fd);
                assert!(e < 1e-6, "{hidden:?} {activation:?}: relative error {e}");
            }
        }
    }

    #[test]
    fn weighted_gradient_over_chunks_matches_central_differences() {
        // 600 samples: three chunks, so the chunk-ordered reduction is exercised.
        for (c, hidden) in ARCHS.iter().enumerate() {
            let (d_s, d_a, n) = (4, 1, 600);
            let p = random_policy(hidden, Activation::Tanh, d_s, d_a, 40 + c as u64);
            let obs = random_rows(n, d_s, 50);
            let act = random_rows(n, d_a, 51);
            let w = random_rows(n, 1, 52);
            let objective = |q: &Policy| {
                let lp = q.log_prob(&obs, &act);
                lp.iter().zip(&w).map(|(l, w)| l * w).sum::<f64>() / n as f64
            };
            let g = p.grad_log_prob(&obs, &act, &w);
            let h = 1e-5;
            let fd: Vec<f64> = (0..p.num_params())
                .map(|k| {
                    (objective(&perturbed(&p, k, h)) - objective(&perturbed(&p, k, -h))) / (2.0 * h)
                })
                .collect();
            let e = rel_err(&g, &fd);
            assert!(e < 1e-6, "{hidden:?}: relative error {e}");
        }
    }

    /// F assembled explicitly: (1/n) Σ_s J_sᵀ diag(σ⁻²) J_s from central-difference Jacobians
    /// of the means, plus 2·I on the log-std block.
    fn assembled_fisher(p: &Policy, obs: &[f64]) -> Vec<Vec<f64>> {
        let (k, d_a) = (p.num_params(), p.act_dim());
        let n = obs.len() / p.obs_dim();
        let h = 1e-6;
        let jac: Vec<Vec<f64>> = (0..k)
            .map(|c| {
                let up = perturbed(p, c, h).means(obs);
                let down = perturbed(p, c, -h).means(obs);
                up.iter()
                    .zip(&down)
                    .map(|(u, d)| (u - d) / (2.0 * h))
                    .collect()
            })
            .collect(); // jac[c][s * d_a + j] = ∂μ_sj/∂θ_c
        let mut f = vec![vec![0.0; k]; k];
        for a in 0..k {
            for b in 0..k {
                let mut sum = 0.0;
                for s in 0..n {
                    for j in 0..d_a {
                        let prec = libm::exp(-2.0 * p.log_std()[j]);
                        sum += jac[a][s * d_a + j] * prec * jac[b][s * d_a + j];
                    }
                }
                f[a][b] = sum / n as f64;
            }
        }
        for j in 0..d_a {
            f[k - d_a + j][k - d_a + j] = 2.0;
        }
        f
    }

    #[test]
    fn fisher_vector_product_matches_assembled_fisher() {
        for (c, hidden) in [&[][..], &[5][..], &[4, 3][..]].iter().enumerate() {
            for activation in [Activation::Tanh, Activation::Relu] {
                let (d_s, d_a, n) = (2, 2, 7);
                let p = random_policy(hidden, activation, d_s, d_a, 60 + c as u64);
                let obs = random_rows(n, d_s, 61);
                let v = random_rows(p.num_params(), 1, 62);
                let f = assembled_fisher(&p, &obs);
                let expected: Vec<f64> = f
                    .iter()
                    .map(|row| row.iter().zip(&v).map(|(a, b)| a * b).sum())
                    .collect();
                let fv = p.fisher_vector_product(&obs, &v);
                let e = rel_err(&fv, &expected);
                assert!(e < 1e-6, "{hidden:?} {activation:?}: relative error {e}");
            }
        }
    }

    #[test]
    fn fisher_is_the_hessian_of_the_kl() {
        // d²/dε² KL(π_θ ‖ π_{θ+εv}) at ε = 0 equals vᵀFv (independent of the Gauss–Newton form).
        let p = random_policy(&[6], Activation::Tanh, 3, 2, 70);
        let obs = random_rows(50, 3, 71);
        let v = random_rows(p.num_params(), 1, 72);
        let shifted = |eps: f64| {
            let theta: Vec<f64> = p
                .params()
                .iter()
                .zip(&v)
                .map(|(t, d)| t + eps * d)
                .collect();
            p.mean_kl(&p.with_params(theta).unwrap(), &obs)
        };
        let h = 1e-4;
        let hessian = (shifted(h) - 2.0 * shifted(0.0) + shifted(-h)) / (h * h);
        let fv = p.fisher_vector_product(&obs, &v);
        let vfv: f64 = v.iter().zip(&fv).map(|(a, b)| a * b).sum();
        assert!(
            (hessian - vfv).abs() < 1e-5 * vfv.abs(),
            "{hessian} vs {vfv}"
        );
    }

    #[test]
    fn analytic_kl_matches_monte_carlo() {
        let (mu_p, ls_p) = ([0.3, -1.0], [0.2, -0.4]);
        let (mu_q, ls_q) = ([1.0, -0.5], [-0.1, 0.3]);
        let kl = diag_gaussian_kl(&mu_p, &ls_p, &mu_q, &ls_q);
        let mut rng = Rng::new(80);
        let m = 400_000;
        let mut sum = 0.0;
        for _ in 0..m {
            let a: Vec<f64> = (0..2)
                .map(|j| mu_p[j] + libm::exp(ls_p[j]) * rng.normal())
                .collect();
            sum +=
                diag_gaussian_log_prob(&a, &mu_p, &ls_p) - diag_gaussian_log_prob(&a, &mu_q, &ls_q);
        }
        let mc = sum / m as f64;
        assert!((kl - mc).abs() < 0.01, "analytic {kl} vs Monte Carlo {mc}");
        assert_eq!(diag_gaussian_kl(&mu_p, &ls_p, &mu_p, &ls_p), 0.0);
    }

    #[test]
    fn huge_std_stays_finite_in_log_space() {
        // σ = e^30 ≈ 1e13 and e^300: log-probabilities, KL, gradients and F·v stay finite.
        let base = random_policy(&[4], Activation::Tanh, 2, 1, 90);
        let obs = random_rows(5, 2, 91);
        let act = random_rows(5, 1, 92);
        for ls in [30.0, 300.0, -30.0] {
            let mut theta = base.params().to_vec();
            *theta.last_mut().unwrap() = ls;
            let p = base.with_params(theta).unwrap();
            assert!(p.log_prob(&obs, &act).iter().all(|l| l.is_finite()));
            assert!(p.mean_kl(&base, &obs).is_finite() && base.mean_kl(&p, &obs).is_finite());
            let g = p.grad_log_prob(&obs, &act, &[1.0; 5]);
            assert!(g.iter().all(|x| x.is_finite()));
            let fv = p.fisher_vector_product(&obs, &vec![1.0; p.num_params()]);
            assert!(fv.iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn chunked_means_equal_per_sample_means() {
        let p = random_policy(&[8, 8], Activation::Tanh, 3, 2, 100);
        let obs = random_rows(700, 3, 101);
        let all = p.means(&obs);
        for s in [0, 255, 256, 699] {
            let one = p.means(&obs[s * 3..(s + 1) * 3]);
            assert_eq!(&all[s * 2..(s + 1) * 2], &one[..]);
        }
    }

    /// Both compiled copies of the kernels this CPU can run: the baseline, and AVX2 when the
    /// CPU has it (on a CPU without AVX2 the comparisons below are baseline against itself).
    fn simd_copies() -> Vec<Simd> {
        let mut copies = vec![Simd::Baseline];
        if avx2_detected() {
            copies.push(Simd::Avx2);
        }
        copies
    }

    #[test]
    fn tiled_products_equal_naive_loops_bit_for_bit_on_every_instruction_set() {
        // Sizes around the tiles (2 × 8 baseline, 4 × 8 AVX2) exercise every remainder path;
        // the order of every sum must be the naive one.
        for simd in simd_copies() {
            for (c, &(m, k, n)) in [(7, 5, 11), (64, 64, 64), (13, 9, 1), (5, 3, 17), (1, 64, 8)]
                .iter()
                .enumerate()
            {
                let seed = 110 + 10 * c as u64;
                let x = random_rows(m, k, seed);
                let w = random_rows(k, n, seed + 1);
                let y0 = random_rows(m, n, seed + 2);
                let mut y = y0.clone();
                matmul_acc(simd, &x, &w, &mut y, m, k, n);
                let b = random_rows(m, n, seed + 3);
                let mut c = w.iter().map(|v| 0.5 * v).collect::<Vec<_>>();
                let c0 = c.clone();
                matmul_t_acc(simd, &x, &b, &mut c, m, k, n);
                for s in 0..m {
                    for j in 0..n {
                        let mut acc = y0[s * n + j];
                        for i in 0..k {
                            acc += x[s * k + i] * w[i * n + j];
                        }
                        assert_eq!(
                            acc.to_bits(),
                            y[s * n + j].to_bits(),
                            "{simd:?} {m}x{k}x{n}"
                        );
                    }
                }
                for i in 0..k {
                    for j in 0..n {
                        let mut acc = c0[i * n + j];
                        for s in 0..m {
                            acc += x[s * k + i] * b[s * n + j];
                        }
                        assert_eq!(
                            acc.to_bits(),
                            c[i * n + j].to_bits(),
                            "{simd:?} {m}x{k}x{n}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn elementwise_kernels_equal_scalar_code_bit_for_bit_on_every_instruction_set() {
        let mut z = random_rows(1003, 1, 120);
        z.iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v *= 1.0 + (i % 40) as f64);
        z.extend([0.0, -0.0, 5e-324, f64::NAN, f64::INFINITY, -30.0, 0.5, -0.5]);
        let h = random_rows(z.len(), 1, 121);
        for simd in simd_copies() {
            let mut t = z.clone();
            tanh_in_place(simd, &mut t);
            let mut g = z.clone();
            times_tanh_derivative(simd, &mut g, &h);
            for i in 0..z.len() {
                assert_eq!(
                    t[i].to_bits(),
                    tanh(z[i]).to_bits(),
                    "{simd:?} tanh({})",
                    z[i]
                );
                let expected = z[i] * (1.0 - h[i] * h[i]);
                assert_eq!(g[i].to_bits(), expected.to_bits(), "{simd:?}");
            }
        }
    }

    thread_local! {
        /// Pins [`Simd::current`] to the baseline kernels on this test thread.
        pub(super) static BASELINE_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }

    #[test]
    fn baseline_and_avx2_policies_give_identical_bits() {
        // One chunk (≤ CHUNK samples) runs on this thread, so the pin applies to every kernel.
        for activation in [Activation::Tanh, Activation::Relu] {
            let p = random_policy(&[64, 64, 13], activation, 4, 2, 130);
            let n = 203;
            let obs = random_rows(n, 4, 131);
            let act = random_rows(n, 2, 132);
            let w = random_rows(n, 1, 133);
            let v = random_rows(p.num_params(), 1, 134);
            let run = |baseline_only: bool| {
                BASELINE_ONLY.with(|b| b.set(baseline_only));
                let out = (
                    bits(&p.means(&obs)),
                    bits(&p.grad_log_prob(&obs, &act, &w)),
                    bits(&p.fisher_vector_product(&obs, &v)),
                );
                BASELINE_ONLY.with(|b| b.set(false));
                out
            };
            assert_eq!(run(true), run(false), "{activation:?}");
        }
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }
}
