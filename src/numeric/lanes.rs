//! One vector register of f64 lanes per instruction set, with the only operations the matrix
//! products use: load, store, broadcast, gather and scatter, and the exactly rounded IEEE
//! operations `+` and `×` applied lane by lane. There is deliberately no fused
//! multiply-add here: a product's bits are fixed by the order of its adds, and each add rounds
//! once.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// A vector of `WIDTH` independent f64 lanes.
///
/// # Safety
///
/// Every method is unsafe for two reasons: pointers must be valid for `WIDTH` values (no
/// alignment needed), and the instruction set of the implementing type must be enabled in the
/// calling function (the kernels run these only inside a `#[target_feature]` copy chosen after
/// `is_x86_feature_detected!`).
pub(super) trait Lanes: Copy {
    /// Number of f64 lanes.
    const WIDTH: usize;
    /// `WIDTH` consecutive values from `p`.
    unsafe fn load(p: *const f64) -> Self;
    /// Writes the lanes to `WIDTH` consecutive values at `p`.
    unsafe fn store(self, p: *mut f64);
    /// `x` in every lane.
    unsafe fn splat(x: f64) -> Self;
    /// Lane-wise `self + other`, one IEEE rounding per lane.
    unsafe fn add(self, other: Self) -> Self;
    /// Lane-wise `self × other`, one IEEE rounding per lane.
    unsafe fn mul(self, other: Self) -> Self;
    /// Lane l from `p + l·stride` (the values of one column in consecutive rows).
    unsafe fn gather(p: *const f64, stride: usize) -> Self;
    /// Writes lane l to `p + l·stride`.
    #[inline(always)]
    unsafe fn scatter(self, p: *mut f64, stride: usize) {
        let mut lanes = [0.0f64; 8];
        self.store(lanes.as_mut_ptr());
        for (l, &v) in lanes[..Self::WIDTH].iter().enumerate() {
            *p.add(l * stride) = v;
        }
    }
}

/// One lane: the remainder columns and rows that no vector covers.
impl Lanes for f64 {
    const WIDTH: usize = 1;
    #[inline(always)]
    unsafe fn load(p: *const f64) -> Self {
        *p
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f64) {
        *p = self;
    }
    #[inline(always)]
    unsafe fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    unsafe fn add(self, other: Self) -> Self {
        self + other
    }
    #[inline(always)]
    unsafe fn mul(self, other: Self) -> Self {
        self * other
    }
    #[inline(always)]
    unsafe fn gather(p: *const f64, _stride: usize) -> Self {
        *p
    }
}

/// Implements [`Lanes`] for a wrapper of one x86-64 vector type with its intrinsics.
macro_rules! x86_lanes {
    ($(#[$doc:meta])* $name:ident($vec:ty, $width:expr) {
        load: $load:ident, store: $store:ident, splat: $splat:ident, add: $add:ident, mul: $mul:ident, gather: $gather:ident
    }) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        #[derive(Clone, Copy)]
        pub(super) struct $name($vec);

        #[cfg(target_arch = "x86_64")]
        impl Lanes for $name {
            const WIDTH: usize = $width;
            #[inline(always)]
            unsafe fn load(p: *const f64) -> Self {
                $name($load(p))
            }
            #[inline(always)]
            unsafe fn store(self, p: *mut f64) {
                $store(p, self.0)
            }
            #[inline(always)]
            unsafe fn splat(x: f64) -> Self {
                $name($splat(x))
            }
            #[inline(always)]
            unsafe fn add(self, other: Self) -> Self {
                $name($add(self.0, other.0))
            }
            #[inline(always)]
            unsafe fn mul(self, other: Self) -> Self {
                $name($mul(self.0, other.0))
            }
            #[inline(always)]
            unsafe fn gather(p: *const f64, stride: usize) -> Self {
                $name($gather(p, stride))
            }
        }
    };
}

x86_lanes! {
    /// SSE2 (part of every x86-64 CPU): 2 lanes.
    Sse2(__m128d, 2) {
        load: _mm_loadu_pd, store: _mm_storeu_pd, splat: _mm_set1_pd, add: _mm_add_pd, mul: _mm_mul_pd, gather: sse2_gather
    }
}

x86_lanes! {
    /// AVX2 (here only AVX instructions are used, and never FMA): 4 lanes.
    Avx2(__m256d, 4) {
        load: _mm256_loadu_pd, store: _mm256_storeu_pd, splat: _mm256_set1_pd,
        add: _mm256_add_pd, mul: _mm256_mul_pd,
        gather: avx2_gather
    }
}

x86_lanes! {
    /// AVX-512F: 8 lanes.
    Avx512(__m512d, 8) {
        load: _mm512_loadu_pd, store: _mm512_storeu_pd, splat: _mm512_set1_pd,
        add: _mm512_add_pd, mul: _mm512_mul_pd,
        gather: avx512_gather
    }
}

/// SSE2 has no gather: two loads.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn sse2_gather(p: *const f64, stride: usize) -> __m128d {
    _mm_set_pd(*p.add(stride), *p)
}

/// `vgatherqpd` over four rows `stride` apart (an AVX2 instruction; the copy that uses these
/// lanes enables AVX2).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn avx2_gather(p: *const f64, stride: usize) -> __m256d {
    let s = stride as i64;
    _mm256_i64gather_pd::<8>(p, _mm256_set_epi64x(3 * s, 2 * s, s, 0))
}

/// `vgatherqpd` over eight rows `stride` apart.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn avx512_gather(p: *const f64, stride: usize) -> __m512d {
    let s = stride as i64;
    let offsets = _mm512_set_epi64(7 * s, 6 * s, 5 * s, 4 * s, 3 * s, 2 * s, s, 0);
    _mm512_i64gather_pd::<8>(offsets, p)
}
