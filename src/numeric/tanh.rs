//! The hidden layers' tanh in plain IEEE arithmetic, and the two elementwise kernels built on
//! it (tanh in place, and the product with its derivative read off the output). The bodies
//! are scalar loops that the compiler vectorises; every operation in them is an exactly
//! rounded IEEE operation, a comparison, a select or a bit operation, so each lane's result
//! is the scalar result in every vector width.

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
/// (tanh is odd, −0 stays −0); NaN gives NaN. Not correctly rounded (a few ulp: within 1e-15 relative of
/// `libm::tanh`, `tests/numeric_kernels.rs`); its own bits are what the results depend on.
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

/// z ← tanh z elementwise.
#[inline(always)]
pub(super) fn tanh_in_place_body(z: &mut [f64]) {
    for v in z.iter_mut() {
        *v = tanh(*v);
    }
}

/// g ← g ⊙ (1 − h²): tanh' read off its output h.
#[inline(always)]
pub(super) fn times_tanh_derivative_body(g: &mut [f64], h: &[f64]) {
    for (g_k, &h_k) in g.iter_mut().zip(h) {
        *g_k *= 1.0 - h_k * h_k;
    }
}
