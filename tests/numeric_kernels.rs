//! The numeric room's kernels: every compiled copy this CPU runs (baseline, AVX2, AVX-512)
//! gives the bits of the naive loops on awkward shapes and extreme magnitudes, and the
//! hidden layers' tanh is accurate, odd, monotone and exact at its special values.

use trmeta::numeric::{
    affine, matmul_acc, matmul_t_acc, pin_thread, tanh, tanh_in_place, times_tanh_derivative, Simd,
};
use trmeta::rng::Rng;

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

/// n standard normals, each scaled by 2^e with e uniform in [`lo`, `hi`]: magnitudes from
/// subnormal products to 2^1000 (sums of up to a few hundred such products stay finite).
fn wild_values(n: usize, lo: i32, hi: i32, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let e = lo + (rng.uniform(0.0, 1.0) * (hi - lo + 1) as f64) as i32;
            rng.normal() * libm::ldexp(1.0, e.min(hi))
        })
        .collect()
}

fn normals(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..n).map(|_| rng.normal()).collect()
}

/// Shapes (m, k, n) around every tile and remainder path of every copy: 1 × 1, sizes that
/// are not multiples of any vector width, the policies' 64-wide layers and their first and
/// last layers, a sample count just past the gradient's sample block, wide and tall.
const SHAPES: [(usize, usize, usize); 21] = [
    (1, 1, 1),
    (61, 33, 3),
    (200, 64, 2),
    (77, 16, 1),
    (40, 40, 5),
    (9, 8, 1),
    (7, 5, 11),
    (64, 64, 64),
    (256, 64, 64),
    (33, 64, 64),
    (70, 4, 64),
    (300, 64, 1),
    (256, 1, 64),
    (13, 9, 1),
    (5, 3, 17),
    (1, 64, 8),
    (3, 100, 2),
    (1, 7, 200),
    (200, 7, 1),
    (9, 17, 33),
    (65, 13, 23),
];

/// y + x·w by the naive loop: each y_sj adds x_si·w_ij in i order.
fn naive_matmul_acc(x: &[f64], w: &[f64], y: &[f64], m: usize, k: usize, n: usize) -> Vec<f64> {
    let mut out = y.to_vec();
    for s in 0..m {
        for j in 0..n {
            let mut acc = y[s * n + j];
            for i in 0..k {
                acc += x[s * k + i] * w[i * n + j];
            }
            out[s * n + j] = acc;
        }
    }
    out
}

/// c + aᵀ·b by the naive loop: each c_ij adds a_si·b_sj in sample order.
fn naive_matmul_t_acc(a: &[f64], b: &[f64], c: &[f64], m: usize, k: usize, n: usize) -> Vec<f64> {
    let mut out = c.to_vec();
    for i in 0..k {
        for j in 0..n {
            let mut acc = c[i * n + j];
            for s in 0..m {
                acc += a[s * k + i] * b[s * n + j];
            }
            out[i * n + j] = acc;
        }
    }
    out
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn every_copy_of_the_products_gives_the_naive_loops_bits_on_awkward_shapes() {
    for simd in Simd::supported() {
        for (c, &(m, k, n)) in SHAPES.iter().enumerate() {
            for (magnitudes, (lo, hi)) in [(0, 0), (-540, 500)].into_iter().enumerate() {
                let seed = 1000 + 10 * c as u64 + 5 * magnitudes as u64;
                let x = wild_values(m * k, lo, hi, seed);
                let w = wild_values(k * n, lo, hi, seed + 1);
                let y0 = normals(m * n, seed + 2);
                let mut y = y0.clone();
                matmul_acc(simd, &x, &w, &mut y, m, k, n);
                let expected = naive_matmul_acc(&x, &w, &y0, m, k, n);
                assert_eq!(bits(&y), bits(&expected), "{simd:?} y += x·w, {m}×{k}×{n}");

                let b = wild_values(m * n, lo, hi, seed + 3);
                let c0 = normals(k * n, seed + 4);
                let mut c = c0.clone();
                matmul_t_acc(simd, &x, &b, &mut c, m, k, n);
                let expected = naive_matmul_t_acc(&x, &b, &c0, m, k, n);
                assert_eq!(bits(&c), bits(&expected), "{simd:?} c += aᵀ·b, {m}×{k}×{n}");
            }
        }
    }
}

#[test]
fn affine_gives_the_bits_of_filling_the_bias_then_accumulating_and_ignores_old_values() {
    for simd in Simd::supported() {
        for (c, &(m, k, n)) in SHAPES.iter().enumerate() {
            let seed = 2000 + 10 * c as u64;
            let x = wild_values(m * k, -540, 500, seed);
            let w = wild_values(k * n, -540, 500, seed + 1);
            let b = normals(n, seed + 2);
            let filled: Vec<f64> = (0..m).flat_map(|_| b.iter().copied()).collect();
            let mut y = vec![f64::NAN; m * n];
            affine(simd, &x, &w, Some(&b), &mut y, m, k, n);
            let expected = naive_matmul_acc(&x, &w, &filled, m, k, n);
            assert_eq!(
                bits(&y),
                bits(&expected),
                "{simd:?} y = b + x·w, {m}×{k}×{n}"
            );
            let mut y = vec![f64::NAN; m * n];
            affine(simd, &x, &w, None, &mut y, m, k, n);
            let expected = naive_matmul_acc(&x, &w, &vec![0.0; m * n], m, k, n);
            assert_eq!(bits(&y), bits(&expected), "{simd:?} y = x·w, {m}×{k}×{n}");
        }
    }
}

#[test]
fn products_leave_everything_past_their_shape_untouched() {
    // Slices may be longer than their shapes (the callers pass whole buffers).
    for simd in Simd::supported() {
        let (m, k, n) = (9, 5, 19);
        let x = normals(m * k + 3, 1);
        let w = normals(k * n + 3, 2);
        let mut y = normals(m * n + 7, 3);
        let tail = y[m * n..].to_vec();
        matmul_acc(simd, &x, &w, &mut y, m, k, n);
        assert_eq!(bits(&y[m * n..]), bits(&tail), "{simd:?}");
        let mut c = normals(k * n + 7, 4);
        let tail = c[k * n..].to_vec();
        matmul_t_acc(simd, &x, &y, &mut c, m, k, n);
        assert_eq!(bits(&c[k * n..]), bits(&tail), "{simd:?}");
    }
}

#[test]
fn every_copy_of_the_elementwise_kernels_gives_the_scalar_bits() {
    let mut z = normals(1003, 120);
    z.iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v *= 1.0 + (i % 40) as f64);
    z.extend([0.0, -0.0, 5e-324, f64::NAN, f64::INFINITY, -30.0, 0.5, -0.5]);
    let h = normals(z.len(), 121);
    for simd in Simd::supported() {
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

#[test]
fn pinning_caps_the_copy_on_this_thread_only() {
    let detected = Simd::detected();
    assert_eq!(Simd::supported().last(), Some(&detected));
    assert_eq!(Simd::current(), detected);
    pin_thread(Some(Simd::Baseline));
    assert_eq!(Simd::current(), Simd::Baseline);
    let other = std::thread::spawn(Simd::current).join().ok();
    assert_eq!(other, Some(detected));
    // A cap above what the CPU has runs what it has.
    pin_thread(Some(Simd::Avx512));
    assert_eq!(Simd::current(), detected);
    pin_thread(None);
    assert_eq!(Simd::current(), detected);
}
