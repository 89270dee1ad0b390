//! The random stream type every numerical room draws from.
//!
//! `Rng` wraps PCG64 (`rand_pcg::Pcg64`, the 128-bit LCG with XSL-RR output), seeded only by
//! `seed::derive`. Its draws are defined here, bit for bit, on top of integer outputs and the
//! pure-Rust `libm`, so they are identical on every CPU: in particular the Gaussian is our own
//! Box–Muller, not `rand_distr` (which calls the platform `exp`/`ln`).

use rand_core::{RngCore, SeedableRng};
use rand_pcg::Pcg64;

/// A deterministic random stream.
#[derive(Clone, Debug)]
pub struct Rng(Pcg64);

impl Rng {
    /// The stream for a seed from [`crate::seed::derive`].
    pub fn new(seed: u64) -> Self {
        Rng(Pcg64::seed_from_u64(seed))
    }

    /// A child stream split off this one (consumes one draw). Use it to give each of several
    /// lockstep consumers its own stream in a fixed order.
    pub fn split(&mut self) -> Rng {
        Rng::new(self.next_u64())
    }

    /// The next raw 64-bit output.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform on [0, 1): the top 53 bits of one output, scaled by 2^-53.
    pub fn uniform01(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform on [a, b).
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform01()
    }

    /// Log-uniform on [a, b) (a, b > 0): exp of a uniform draw in [ln a, ln b).
    pub fn log_uniform(&mut self, a: f64, b: f64) -> f64 {
        libm::exp(self.uniform(libm::log(a), libm::log(b)))
    }

    /// Standard normal by Box–Muller (cosine branch only; two uniforms per draw).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform01(); // (0, 1]: ln is finite
        let u2 = self.uniform01();
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(std::f64::consts::TAU * u2)
    }

    /// Uniform integer in [0, n) by rejection (unbiased). `n` must be positive.
    pub fn below(&mut self, n: usize) -> usize {
        assert!(n > 0, "Rng::below(0)");
        let n = n as u64;
        let zone = u64::MAX - (u64::MAX % n);
        loop {
            let x = self.next_u64();
            if x < zone {
                return (x % n) as usize;
            }
        }
    }

    /// `k` distinct indices from [0, n) in draw order (partial Fisher–Yates). `k ≤ n`.
    pub fn choose_indices(&mut self, n: usize, k: usize) -> Vec<usize> {
        let mut pool: Vec<usize> = (0..n).collect();
        let k = k.min(n);
        for i in 0..k {
            let j = i + self.below(n - i);
            pool.swap(i, j);
        }
        pool.truncate(k);
        pool
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_pinned() {
        let mut r = Rng::new(12345);
        let raw = [r.next_u64(), r.next_u64()];
        assert_eq!(raw, PINNED_RAW);
        let mut r = Rng::new(12345);
        let z = r.normal();
        assert_eq!(z.to_bits(), PINNED_NORMAL_BITS);
    }

    const PINNED_RAW: [u64; 2] = [4242560371181940401, 12172536656654349994];
    const PINNED_NORMAL_BITS: u64 = 13824030975631755054;

    #[test]
    fn normal_has_unit_moments() {
        let mut r = Rng::new(1);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
    }

    #[test]
    fn below_and_choose_stay_in_range() {
        let mut r = Rng::new(2);
        for n in 1..50 {
            assert!(r.below(n) < n);
        }
        let mut idx = r.choose_indices(10, 10);
        idx.sort_unstable();
        assert_eq!(idx, (0..10).collect::<Vec<_>>());
    }
}
