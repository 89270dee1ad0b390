//! The mean network's passes over one chunk of samples: forward (the activations every other
//! pass reads), reverse mode (Σ_s g_sᵀ ∂μ(s)/∂θ) and forward mode (J·v), each a sequence of
//! [`crate::numeric`] matrix products in a fixed order.

use super::{Activation, Policy};
use crate::numeric::{self, matmul_acc, matmul_t_acc, tanh_in_place, times_tanh_derivative, Simd};
use std::cell::RefCell;

/// Most buffers one thread keeps for reuse.
const SPARES_PER_THREAD: usize = 16;

thread_local! {
    /// This thread's finished chunk buffers, handed out again by [`zeros`] and [`overwritten`].
    /// A chunk's hidden-layer buffer (256 × 64 f64 = 128 KiB) sits exactly at glibc's mmap
    /// threshold: allocated fresh, each cost page faults and an unmap on every chunk (about
    /// 7% of a TRPO update). Nothing carries over: a buffer is zeroed or entirely overwritten.
    static SPARES: RefCell<Vec<Vec<f64>>> = const { RefCell::new(Vec::new()) };
}

/// A buffer with room for `len` values: a spare one of this thread that has the room (the
/// smallest such), or a new one. Its contents are whatever it last held.
fn spare(len: usize) -> Vec<f64> {
    let reused = SPARES.with(|s| {
        let mut spares = s.borrow_mut();
        let fit = (0..spares.len())
            .filter(|&i| spares[i].capacity() >= len)
            .min_by_key(|&i| spares[i].capacity())?;
        Some(spares.swap_remove(fit))
    });
    reused.unwrap_or_else(|| Vec::with_capacity(len))
}

/// `len` zeros.
pub(super) fn zeros(len: usize) -> Vec<f64> {
    let mut v = spare(len);
    v.clear();
    v.resize(len, 0.0);
    v
}

/// `len` values for an output that [`numeric::affine`] overwrites entirely: only what was
/// never written before is zeroed.
fn overwritten(len: usize) -> Vec<f64> {
    let mut v = spare(len);
    v.truncate(len);
    v.resize(len, 0.0);
    v
}

/// Gives a finished buffer back for reuse on this thread; when the thread already keeps
/// [`SPARES_PER_THREAD`], the smallest of them and `v` makes way.
pub(super) fn recycle(v: Vec<f64>) {
    SPARES.with(|s| {
        let mut spares = s.borrow_mut();
        if spares.len() < SPARES_PER_THREAD {
            spares.push(v);
        } else if let Some(smallest) = (0..spares.len()).min_by_key(|&i| spares[i].capacity()) {
            if spares[smallest].capacity() < v.capacity() {
                spares[smallest] = v;
            }
        }
    });
}

impl Policy {
    /// Number of weight layers L (1 for the linear policy).
    pub(super) fn layers(&self) -> usize {
        self.sizes.len() - 1
    }

    /// Offsets (weights, bias) of layer `l` in `params`.
    pub(super) fn layer_offsets(&self, l: usize) -> (usize, usize) {
        self.offsets[l]
    }

    /// The forward pass of m samples: `acts[0]` the scaled observations, `acts[ℓ]` the
    /// post-activation outputs of hidden layer ℓ, `acts[L]` the means (each m × width).
    pub(super) fn forward(&self, obs: &[f64], m: usize) -> Vec<Vec<f64>> {
        let d_s = self.obs_dim();
        let mut x = zeros(m * d_s);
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
    pub(super) fn layer(&self, l: usize) -> (&[f64], &[f64]) {
        let (w_off, b_off) = self.layer_offsets(l);
        (
            &self.params[w_off..b_off],
            &self.params[b_off..b_off + self.sizes[l + 1]],
        )
    }

    /// y = x·W_ℓ + b_ℓ for m rows (each sum starts at b_j and adds inputs in index order).
    pub(super) fn affine(&self, l: usize, x: &[f64], m: usize) -> Vec<f64> {
        let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
        let (w, b) = self.layer(l);
        let mut y = overwritten(m * fan_out);
        numeric::affine(Simd::current(), x, w, Some(b), &mut y, m, fan_in, fan_out);
        y
    }

    /// Applies the hidden nonlinearity in place.
    pub(super) fn activate(&self, z: &mut [f64]) {
        match self.activation {
            Activation::Tanh => tanh_in_place(Simd::current(), z),
            Activation::Relu => z.iter_mut().for_each(|v| *v = v.max(0.0)),
        }
    }

    /// Multiplies `g` in place by the activation's derivative, read off its output h
    /// (tanh' = 1 − h², relu' = [h > 0]).
    pub(super) fn times_activation_derivative(&self, g: &mut [f64], h: &[f64]) {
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

    /// W_ℓᵀ (fan_out × fan_in, row-major) for every layer ℓ ≥ 1 (empty for ℓ = 0, which
    /// [`Policy::backward`] never propagates through): the backward product g·W_ℓᵀ then runs
    /// on rows like every other product. Built once per [`super::ForwardCache`], not per chunk.
    pub(super) fn transposed_weights(&self) -> Vec<Vec<f64>> {
        (0..self.layers())
            .map(|l| {
                if l == 0 {
                    return Vec::new();
                }
                let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
                let (w, _) = self.layer(l);
                let mut w_t = vec![0.0; fan_in * fan_out];
                for i in 0..fan_in {
                    for j in 0..fan_out {
                        w_t[j * fan_in + i] = w[i * fan_out + j];
                    }
                }
                w_t
            })
            .collect()
    }

    /// Reverse mode through the mean network for one chunk: adds Σ_s g_sᵀ ∂μ(s)/∂θ to the
    /// weight and bias entries of `grad` (`g` is m × act_dim, consumed; `weights_t` from
    /// [`Policy::transposed_weights`]).
    pub(super) fn backward(
        &self,
        acts: &[Vec<f64>],
        weights_t: &[Vec<f64>],
        m: usize,
        mut g: Vec<f64>,
        grad: &mut [f64],
    ) {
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
            // g ← (g·W_ℓᵀ) ⊙ act'(h_ℓ).
            let mut g_prev = overwritten(m * fan_in);
            let w_t = &weights_t[l];
            numeric::affine(
                Simd::current(),
                &g,
                w_t,
                None,
                &mut g_prev,
                m,
                fan_out,
                fan_in,
            );
            self.times_activation_derivative(&mut g_prev, &acts[l]);
            recycle(std::mem::replace(&mut g, g_prev));
        }
        recycle(g);
    }

    /// Forward mode through the mean network for one chunk: J·v, the directional derivative
    /// of the means (m × act_dim) along the weight and bias entries of `v`.
    pub(super) fn jvp(&self, acts: &[Vec<f64>], m: usize, v: &[f64]) -> Vec<f64> {
        let mut t: Vec<f64> = Vec::new(); // tangent of the layer input (none for the input)
        for l in 0..self.layers() {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let (w_off, b_off) = self.layer_offsets(l);
            let (w, _) = self.layer(l);
            let (dw, db) = (&v[w_off..b_off], &v[b_off..b_off + fan_out]);
            // ẏ = db + x·dW + ẋ·W (ẋ = 0 for the observations).
            let mut y = overwritten(m * fan_out);
            numeric::affine(
                Simd::current(),
                &acts[l],
                dw,
                Some(db),
                &mut y,
                m,
                fan_in,
                fan_out,
            );
            if l > 0 {
                matmul_acc(Simd::current(), &t, w, &mut y, m, fan_in, fan_out);
            }
            if l + 1 < self.layers() {
                self.times_activation_derivative(&mut y, &acts[l + 1]);
            }
            recycle(std::mem::replace(&mut t, y));
        }
        t
    }
}
