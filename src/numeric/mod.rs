//! Numeric kernels that know nothing of policies: the two register-tiled matrix products of a
//! dense layer (`y += x·w`, `c += aᵀ·b`), the hidden layers' tanh, and its two elementwise
//! kernels; plus the one runtime CPU-feature dispatch of the crate.
//!
//! **Wider vectors, same bits.** Each kernel is written once, as an `#[inline(always)]` body
//! generic over its vector type (`lanes.rs`) and register tile, and compiled three times by
//! `simd_kernel!`: for the baseline target (x86-64: SSE2, 2 lanes), inside
//! `#[target_feature(enable = "avx2")]` (4 lanes) and inside
//! `#[target_feature(enable = "avx512f")]` (8 lanes). The widest copy the CPU has
//! (`is_x86_feature_detected!`) runs: AVX-512 > AVX2 > baseline. This cannot change a bit:
//! 1. the products use only lane-wise IEEE `+` and `×` (`_mm*_add_pd`, `_mm*_mul_pd`), and the
//!    elementwise bodies only `+ − × ÷`, comparisons, selects and bit operations: each is
//!    exactly rounded per lane in every width (same default rounding mode, no flush-to-zero);
//! 2. no fused multiply-add: the products call `mul` then `add`, and Rust never contracts
//!    `a * b + c` into an FMA on its own (rustc emits no contraction flags, LLVM fuses only
//!    with them), although "avx512f" implies "fma" in the compiler's feature table;
//! 3. vectors and register tiles only run across independent outputs: each output has its
//!    own accumulator and adds its terms in the order of the naive loop, so the lane width
//!    and the tile shape, which differ per copy, change no value.
//!
//! `tests/numeric_kernels.rs` runs every copy the CPU supports against the naive loops, bit
//! for bit, on awkward shapes and on values of large and tiny magnitude, and
//! `tests/policy_gaussian.rs` compares whole policies (means, gradients, Fisher-vector
//! products) across the copies. On a CPU without AVX (`qemu-x86_64 -cpu Nehalem`,
//! `.ci/determinism.sh`) only the baseline copy ever runs.
//!
//! Architecture Invariant: this room knows nothing of policies, specs or environments; it
//! takes plain slices and shapes.

mod kernels;
mod lanes;
mod tanh;

use std::cell::Cell;

pub use tanh::tanh;

#[cfg(not(target_arch = "x86_64"))]
type BaselineLanes = f64;
#[cfg(target_arch = "x86_64")]
type BaselineLanes = lanes::Sse2;
#[cfg(target_arch = "x86_64")]
use lanes::{Avx2, Avx512};

/// Which compiled copy of the kernels runs, narrowest first (the module docs say why every
/// copy gives the same bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Simd {
    /// The crate's target (x86-64: SSE2, 2 doubles per vector).
    Baseline,
    /// The same bodies compiled with AVX2 enabled (4 doubles per vector), never FMA.
    Avx2,
    /// The same bodies compiled with AVX-512F enabled (8 doubles per vector), never FMA.
    Avx512,
}

thread_local! {
    /// A cap on the copy this thread runs ([`pin_thread`]); none by default.
    static PINNED: Cell<Option<Simd>> = const { Cell::new(None) };
}

/// Caps the kernels' copy on the calling thread (`None` lifts the cap). For tests and
/// benches that compare the copies: a cap can change the speed, never a result. Threads of a
/// pool are pinned by calling this from the pool's start handler.
pub fn pin_thread(simd: Option<Simd>) {
    PINNED.with(|p| p.set(simd));
}

impl Simd {
    /// The widest copy this CPU runs (std caches the feature query).
    pub fn detected() -> Simd {
        if avx512_detected() {
            Simd::Avx512
        } else if avx2_detected() {
            Simd::Avx2
        } else {
            Simd::Baseline
        }
    }

    /// The copy the kernels run on this thread: [`Simd::detected`], capped by [`pin_thread`].
    pub fn current() -> Simd {
        let detected = Simd::detected();
        PINNED
            .with(|p| p.get())
            .map_or(detected, |pin| pin.min(detected))
    }

    /// Every copy this CPU runs, narrowest first.
    pub fn supported() -> Vec<Simd> {
        [Simd::Baseline, Simd::Avx2, Simd::Avx512]
            .into_iter()
            .filter(|&s| s <= Simd::detected())
            .collect()
    }

    /// Lower-case name (`baseline`, `avx2`, `avx512`).
    pub fn name(self) -> &'static str {
        match self {
            Simd::Baseline => "baseline",
            Simd::Avx2 => "avx2",
            Simd::Avx512 => "avx512",
        }
    }
}

/// Whether the CPU has AVX2.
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

/// Whether the CPU has AVX-512F.
fn avx512_detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `pub fn $name(simd: Simd, args…)` running `$body` (an `#[inline(always)]` generic kernel)
/// with the generic arguments listed for the copy `simd` asks for, when the CPU has it
/// (checked here, at every call, with `is_x86_feature_detected!`), else the next narrower
/// one. The body is written once; only the instruction set it is compiled for, its vector
/// type and its register tile differ.
macro_rules! simd_kernel {
    (
        $(#[$doc:meta])*
        pub fn $name:ident($($arg:ident: $ty:ty),* $(,)?) = $($body:ident)::+ {
            baseline: [$($base:tt)*], avx2: [$($avx2:tt)*], avx512: [$($avx512:tt)*] $(,)?
        }
    ) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        pub fn $name(simd: Simd, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                if simd >= Simd::Avx512 && avx512_detected() {
                    #[target_feature(enable = "avx512f")]
                    #[allow(clippy::too_many_arguments)]
                    unsafe fn avx512($($arg: $ty),*) {
                        #[allow(unused_unsafe)]
                        unsafe { $($body)::+::<$($avx512)*>($($arg),*) }
                    }
                    // SAFETY: the CPU has AVX-512F (checked just above), the one requirement
                    // of a `#[target_feature(enable = "avx512f")]` function and of its lanes.
                    unsafe { avx512($($arg),*) };
                    return;
                }
                if simd >= Simd::Avx2 && avx2_detected() {
                    #[target_feature(enable = "avx2")]
                    #[allow(clippy::too_many_arguments)]
                    unsafe fn avx2($($arg: $ty),*) {
                        #[allow(unused_unsafe)]
                        unsafe { $($body)::+::<$($avx2)*>($($arg),*) }
                    }
                    // SAFETY: the CPU has AVX2 (checked just above), the one requirement of a
                    // `#[target_feature(enable = "avx2")]` function and of its lanes.
                    unsafe { avx2($($arg),*) };
                    return;
                }
            }
            let _ = simd;
            // SAFETY: the baseline lanes use only the target's own instructions.
            #[allow(unused_unsafe)]
            unsafe { $($body)::+::<$($base)*>($($arg),*) }
        }
    };
}

simd_kernel! {
    /// y += x·w for x (m × k), w (k × n), y (m × n), all row-major: every y_sj adds its k
    /// terms x_si·w_ij in i order onto its old value, in every copy. Register tiles (rows ×
    /// vectors): 2 × 4 baseline, 4 × 2 AVX2, 6 × 4 AVX-512.
    pub fn matmul_acc(x: &[f64], w: &[f64], y: &mut [f64], m: usize, k: usize, n: usize)
        = kernels::matmul_acc_body {
            baseline: [BaselineLanes, 2, 4], avx2: [Avx2, 4, 2], avx512: [Avx512, 6, 4]
        }
}

simd_kernel! {
    /// y = b + x·w for x (m × k), w (k × n), y (m × n), b one row of n added to every row
    /// (zeros when `None`): every y_sj starts at b_j (or 0) and adds its k terms x_si·w_ij in
    /// i order; y's old values are never read. The same bits as filling y with the rows of b
    /// and then [`matmul_acc`], without that pass. Tiles as in [`matmul_acc`].
    pub fn affine(x: &[f64], w: &[f64], b: Option<&[f64]>, y: &mut [f64], m: usize, k: usize, n: usize)
        = kernels::affine_body {
            baseline: [BaselineLanes, 2, 4], avx2: [Avx2, 4, 2], avx512: [Avx512, 6, 4]
        }
}

simd_kernel! {
    /// c += aᵀ·b for a (m × k), b (m × n), c (k × n): every c_ij adds a_si·b_sj in sample
    /// order s onto its old value, in every copy. Register tiles (values of i × vectors):
    /// 2 × 4 baseline, 6 × 2 AVX2, 8 × 3 AVX-512.
    pub fn matmul_t_acc(a: &[f64], b: &[f64], c: &mut [f64], m: usize, k: usize, n: usize)
        = kernels::matmul_t_acc_body {
            baseline: [BaselineLanes, 2, 4], avx2: [Avx2, 6, 2], avx512: [Avx512, 8, 3]
        }
}

simd_kernel! {
    /// z ← tanh z elementwise ([`tanh`]).
    pub fn tanh_in_place(z: &mut [f64]) = tanh::tanh_in_place_body {
        baseline: [], avx2: [], avx512: []
    }
}

simd_kernel! {
    /// g ← g ⊙ (1 − h²): tanh' read off its output h = tanh z.
    pub fn times_tanh_derivative(g: &mut [f64], h: &[f64]) = tanh::times_tanh_derivative_body {
        baseline: [], avx2: [], avx512: []
    }
}
