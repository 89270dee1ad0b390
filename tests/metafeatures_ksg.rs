//! The `ksg` conditional estimators: the max-norm k-d tree queries against brute force, the
//! estimator against the published KSG formula I(1) (Kraskov, Stögbauer & Grassberger 2004,
//! eq. 8) and against scikit-learn's implementation of it, and both estimator families
//! against the closed forms of conditional Gaussians (`tests/conditional_gaussian/` holds the
//! system; the full error table of the book is the `#[ignore]`d test at the end).

mod conditional_gaussian;

use conditional_gaussian::{error_table, ErrorCell, Quantity, Step};
use trmeta::metafeatures::boxcount::BoxCounter;
use trmeta::metafeatures::estimators::digamma_int;
use trmeta::metafeatures::kdtree::{KdTree, Metric};
use trmeta::metafeatures::ksg::conditional_entropy;
use trmeta::metafeatures::Estimator;
use trmeta::rng::Rng;

fn max_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// Random points, or points on a coarse grid with a block of exact duplicates (ties abound).
fn points(rng: &mut Rng, n: usize, dim: usize, tied: bool) -> Vec<f64> {
    if !tied {
        return (0..n * dim).map(|_| rng.normal()).collect();
    }
    let mut p: Vec<f64> = (0..n * dim).map(|_| rng.below(4) as f64 * 0.5).collect();
    for i in n / 3..n / 2 {
        for j in 0..dim {
            p[i * dim + j] = p[(n / 3) * dim + j];
        }
    }
    p
}

#[test]
fn max_norm_kth_distances_and_radius_counts_equal_brute_force() {
    let mut rng = Rng::new(30);
    for &dim in &[1usize, 3, 8, 13] {
        for tied in [false, true] {
            let (n, m) = (240, 170);
            let a = points(&mut rng, n, dim, tied);
            let b = points(&mut rng, m, dim, tied);
            let ta = KdTree::build_with(&a, dim, Metric::Max);
            let tb = KdTree::build_with(&b, dim, Metric::Max);
            let own = ta.map_kth_self(3, |e| e);
            let cross = tb.map_kth_cross(&ta, 3, |e| e);
            let row = |p: &[f64], i: usize| p[i * dim..(i + 1) * dim].to_vec();
            for i in 0..n {
                let q = row(&a, i);
                let mut d: Vec<f64> = (0..n)
                    .filter(|&j| j != i)
                    .map(|j| max_dist(&q, &row(&a, j)))
                    .collect();
                d.sort_by(f64::total_cmp);
                assert_eq!(own[i], d[2], "dim {dim} tied {tied} own {i}");
                let mut e: Vec<f64> = (0..m).map(|j| max_dist(&q, &row(&b, j))).collect();
                e.sort_by(f64::total_cmp);
                assert_eq!(cross[i], e[2], "dim {dim} tied {tied} cross {i}");
            }
            // Radii at, just above and just below sample distances: strict counts.
            let radii: Vec<f64> = (0..n)
                .map(|i| match i % 3 {
                    0 => own[i],
                    1 => own[i] * 1.5,
                    _ => cross[i] * 0.999,
                })
                .collect();
            let in_a = ta.count_within(&a, &radii);
            let in_b = tb.count_within(&a, &radii);
            // The rank counter, and the same counter falling back to its tree.
            let ranks = [BoxCounter::by_ranks(&a, dim), BoxCounter::by_ranks(&b, dim)];
            let trees = [BoxCounter::by_tree(&a, dim), BoxCounter::by_tree(&b, dim)];
            for c in ranks.iter().chain(&trees) {
                let got = c.count_within(&a, &radii);
                let want = if c.len() == n { &in_a } else { &in_b };
                assert_eq!(&got, want, "dim {dim} tied {tied} counter");
            }
            for i in 0..n {
                let q = row(&a, i);
                let brute = |p: &[f64], len: usize| {
                    (0..len)
                        .filter(|&j| max_dist(&q, &row(p, j)) < radii[i])
                        .count() as u32
                };
                assert_eq!(in_a[i], brute(&a, n), "dim {dim} tied {tied} count {i}");
                assert_eq!(in_b[i], brute(&b, m), "dim {dim} tied {tied} count {i}");
            }
        }
    }
}

#[test]
fn euclidean_radius_counts_compare_squared_distances() {
    let mut rng = Rng::new(31);
    let a = points(&mut rng, 300, 4, false);
    let t = KdTree::build(&a, 4);
    let radii = vec![1.0; 300]; // squared: the unit ball
    let c = t.count_within(&a, &radii);
    for (i, &got) in c.iter().enumerate() {
        let q = &a[i * 4..i * 4 + 4];
        let want = (0..300)
            .filter(|&j| {
                let p = &a[j * 4..j * 4 + 4];
                q.iter().zip(p).fold(0.0, |s, (x, y)| s + (x - y) * (x - y)) < 1.0
            })
            .count() as u32;
        assert_eq!(got, want);
    }
}

/// KSG I(1), eq. (8) of Kraskov et al. 2004, straight from the paper by brute force:
/// ψ(k) + ψ(N) − ⟨ψ(n_x + 1) + ψ(n_y + 1)⟩, ε(i) the max-norm distance to the k-th
/// neighbour in the joint space, n_x(i) the points strictly closer than ε(i) in x.
fn ksg_i1_brute(x: &[f64], y: &[f64], dx: usize, dy: usize, k: usize) -> f64 {
    let n = x.len() / dx;
    let xi = |i: usize| &x[i * dx..(i + 1) * dx];
    let yi = |i: usize| &y[i * dy..(i + 1) * dy];
    let mut sum = 0.0;
    for i in 0..n {
        let mut d: Vec<f64> = (0..n)
            .filter(|&j| j != i)
            .map(|j| max_dist(xi(i), xi(j)).max(max_dist(yi(i), yi(j))))
            .collect();
        d.sort_by(f64::total_cmp);
        let eps = d[k - 1];
        let nx = (0..n)
            .filter(|&j| j != i && max_dist(xi(i), xi(j)) < eps)
            .count();
        let ny = (0..n)
            .filter(|&j| j != i && max_dist(yi(i), yi(j)) < eps)
            .count();
        sum += digamma_int(nx + 1) + digamma_int(ny + 1);
    }
    digamma_int(k) + digamma_int(n) - sum / n as f64
}

/// I(1) from the library's estimators: Ĥ(X, Y) − Ĥ(Y|X) − Ĥ(X|Y) (module doc of `ksg`).
fn ksg_i1_library(x: &[f64], y: &[f64], dx: usize, dy: usize, k: usize) -> f64 {
    let n = x.len() / dx;
    let mut joint = Vec::with_capacity(n * (dx + dy));
    for i in 0..n {
        joint.extend_from_slice(&x[i * dx..(i + 1) * dx]);
        joint.extend_from_slice(&y[i * dy..(i + 1) * dy]);
    }
    let tj = KdTree::build_with(&joint, dx + dy, Metric::Max);
    let tx = BoxCounter::build(x, dx);
    let ty = BoxCounter::build(y, dy);
    let floor = 1e-300;
    conditional_entropy(&tj, None, k, floor)
        - conditional_entropy(&tj, Some(&tx), k, floor)
        - conditional_entropy(&tj, Some(&ty), k, floor)
}

#[test]
fn conditional_entropies_give_the_published_ksg_mutual_information() {
    let mut rng = Rng::new(32);
    for &(dx, dy, rho) in &[(1usize, 1usize, 0.6), (3, 2, 0.4), (2, 4, 0.0)] {
        let n = 400;
        let mut x = Vec::new();
        let mut y = Vec::new();
        for _ in 0..n {
            let xs: Vec<f64> = (0..dx).map(|_| rng.normal()).collect();
            for j in 0..dy {
                let shared = xs[j % dx];
                y.push(rho * shared + (1.0 - rho * rho).sqrt() * rng.normal());
            }
            x.extend(xs);
        }
        for k in [1, 4, 7] {
            let brute = ksg_i1_brute(&x, &y, dx, dy, k);
            let lib = ksg_i1_library(&x, &y, dx, dy, k);
            assert!(
                (brute - lib).abs() < 1e-11,
                "dx {dx} dy {dy} k {k}: {brute} vs {lib}"
            );
        }
    }
    // And near the truth: bivariate Gaussian, I = −½ ln(1 − ρ²), ρ = 0.6: 0.2231 nats. KSG
    // I(1) is nearly unbiased here; the mean of 8 samples of n = 1000 has a standard error
    // of about 0.006 (scikit-learn's own estimator: sd 0.0095 at n = 4000).
    let mut mean = 0.0;
    for _ in 0..8 {
        let mut x = Vec::new();
        let mut y = Vec::new();
        for _ in 0..1000 {
            let a = rng.normal();
            x.push(a);
            y.push(0.6 * a + 0.8 * rng.normal());
        }
        mean += ksg_i1_library(&x, &y, 1, 1, 4) / 8.0;
    }
    assert!((mean - 0.223_143_551).abs() < 0.02, "{mean}");
}

/// PCG's 64-bit LCG step (Knuth's MMIX constants) as 53-bit uniforms: exactly reproducible
/// in any language with 64-bit integers (the Python reference below uses it).
fn lcg_uniforms(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (s >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        })
        .collect()
}

/// scikit-learn 1.9.1's `feature_selection._mutual_info._compute_mi_cc` (its KSG I(1),
/// Chebyshev k-d trees, radius `nextafter(ε, 0)`) on x = u, y = u² + 0.3 v, (u, v) the
/// alternate uniforms of `lcg_uniforms(1000, 7)`, n = 500:
/// ```python
/// M = 2**64
/// def lcg(n, seed):
///     s, out = seed, []
///     for _ in range(n):
///         s = (6364136223846793005 * s + 1442695040888963407) % M
///         out.append((s >> 11) * 2.0**-53)
///     return np.array(out)
/// r = lcg(1000, 7); u, v = r[0::2], r[1::2]
/// _compute_mi_cc(u, u * u + 0.3 * v, k)
/// ```
const SKLEARN_MI: [(usize, f64); 3] = [
    (1, 1.238_878_421_575_214_4),
    (3, 1.213_656_542_190_060_3),
    (4, 1.238_509_407_915_994_4),
];

#[test]
fn ksg_mutual_information_matches_scikit_learn() {
    let r = lcg_uniforms(1000, 7);
    let u: Vec<f64> = r.iter().step_by(2).copied().collect();
    let y: Vec<f64> = u
        .iter()
        .zip(r.iter().skip(1).step_by(2))
        .map(|(u, v)| u * u + 0.3 * v)
        .collect();
    for (k, want) in SKLEARN_MI {
        let got = ksg_i1_library(&u, &y, 1, 1, k);
        assert!(
            (got - want).abs() < 1e-12,
            "k = {k}: {got} vs scikit-learn {want}"
        );
    }
}

/// Mean absolute error over seeds of one (estimator, quantity, d, n).
fn cell(t: &[ErrorCell], est: Estimator, q: Quantity, d: usize, n: usize) -> f64 {
    t.iter()
        .find(|c| c.estimator == est && c.quantity == q && c.d == d && c.n == n)
        .map(|c| c.mae)
        .expect("cell")
}

/// The key inequalities on a small grid (6 seeds; a few seconds in release): in 6 and 9
/// dimensions the `ksg` conditional entropy and cross-entropy are nearer their closed forms
/// than the `knn` ones (by a factor of 5 and more), and the `ksg` entropy's error shrinks
/// from n = 250 to 1000. (Its cross-entropy's does not everywhere: a residual bias of
/// about −0.06 nats remains at n = 1000 and 4000 in the book's full table.)
#[test]
fn ksg_conditionals_beat_joint_minus_marginal_in_high_dimensions() {
    let ds = [2, 6, 9];
    let ns = [250, 1000];
    let t = error_table(&ds, &ns, 6);
    for d in [6, 9] {
        for q in [Quantity::Entropy, Quantity::CrossEntropy] {
            for n in ns {
                let (k, s) = (
                    cell(&t, Estimator::Knn, q, d, n),
                    cell(&t, Estimator::Ksg, q, d, n),
                );
                assert!(5.0 * s < k, "d {d} n {n} {q:?}: ksg {s} knn {k}");
            }
        }
        let (small, large) = (
            cell(&t, Estimator::Ksg, Quantity::Entropy, d, 250),
            cell(&t, Estimator::Ksg, Quantity::Entropy, d, 1000),
        );
        assert!(large < small, "d {d}: ksg H(Y|X) {small} → {large}");
        assert!(large < 0.1, "d {d}: ksg H(Y|X) at n = 1000: {large}");
    }
    // Where joint minus marginal is fine (d = 2), ksg is as good.
    for q in [Quantity::Entropy, Quantity::CrossEntropy, Quantity::Kl] {
        let (k, s) = (
            cell(&t, Estimator::Knn, q, 2, 1000),
            cell(&t, Estimator::Ksg, q, 2, 1000),
        );
        assert!(s < 0.1 && k < 0.1, "d 2 {q:?}: ksg {s} knn {k}");
    }
}

/// The book's tables ("How good the metafeatures are", Aggregates chapter): 20 seeds ×
/// n ∈ {250, 1000, 4000} × d = 1…9, both estimators, printed as Markdown, then the `ksg`
/// errors by n. `cargo test --release --test metafeatures_ksg -- --ignored --nocapture`
/// (about a minute and a half on one core).
#[test]
#[ignore]
fn full_error_table() {
    let ds: Vec<usize> = (1..=9).collect();
    let ns = [250, 1000, 4000];
    let t = error_table(&ds, &ns, 20);
    println!("{}", conditional_gaussian::markdown(&t, &ds, &ns));
    for &d in &ds {
        for q in [Quantity::Entropy, Quantity::CrossEntropy, Quantity::Kl] {
            let e: Vec<f64> = ns
                .iter()
                .map(|&n| cell(&t, Estimator::Ksg, q, d, n))
                .collect();
            println!("ksg {q:?} d {d}: {e:?}");
        }
    }
}

/// The `ksg` vector is the same bits on 1 and 3 threads (counts are integers, sums run in
/// sample order) and on a rerun.
#[test]
fn ksg_vector_is_bit_identical_across_thread_counts() {
    let (now, before) = conditional_gaussian::Step::pair(7, &mut Rng::new(5));
    let mut rng = Rng::new(6);
    let (bt, bp) = (now.sample(&mut rng, 700), before.sample(&mut rng, 600));
    let cfg = trmeta::metafeatures::MetafeatureConfig {
        estimator: Estimator::Ksg,
        ..Default::default()
    };
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| trmeta::metafeatures::compute(&bt, Some(&bp), &cfg))
    };
    let bits = |phi: [f64; trmeta::metafeatures::COUNT]| phi.map(f64::to_bits);
    let one = bits(on(1));
    assert_eq!(one, bits(on(3)));
    assert_eq!(one, bits(on(1)));
}

/// Mean signed errors (H(Y|X), C(Y|X)) of `estimator` over `seeds` seeds from `seed0`: p a
/// conditional Gaussian of d = 4 + 4 (`conditional_gaussian`, noise scale 0.3) and q the same
/// step with its conditional mean shifted by `shift` × 0.3 in every target coordinate, n
/// samples each, against their closed forms.
fn shifted_errors(
    estimator: Estimator,
    shift: f64,
    n: usize,
    seeds: u64,
    seed0: u64,
) -> (f64, f64) {
    use trmeta::metafeatures::{compute, MetafeatureConfig, NAMES};
    let at = |name: &str| NAMES.iter().position(|&s| s == name).expect(name);
    let (ic, ih) = (at("c_a_given_s_t_prev"), at("h_a_given_s_t"));
    let (mut eh, mut ec, mut kl) = (0.0, 0.0, 0.0);
    for seed in 0..seeds {
        let mut rng = Rng::new(seed0 + seed);
        let (p, _) = Step::pair(8, &mut rng);
        let q = p.shifted(0.3 * shift);
        let cfg = MetafeatureConfig {
            estimator,
            ..MetafeatureConfig::default()
        };
        let phi = compute(&p.sample(&mut rng, n), Some(&q.sample(&mut rng, n)), &cfg);
        eh += phi[ih] - p.entropy();
        ec += phi[ic] - p.cross_entropy(&q);
        kl += p.cross_entropy(&q) - p.entropy();
    }
    let (eh, ec, kl) = (eh / seeds as f64, ec / seeds as f64, kl / seeds as f64);
    println!(
        "{estimator:?}, n {n}, q shifted by {shift:.2} × 0.3 (KL {kl:.2} nats): mean error H {eh:+.3}, C {ec:+.3}"
    );
    (eh, ec)
}

/// Where the `ksg` cross-entropy's residual bias in the book's table comes from: with q an
/// independent sample of p's own distribution (the table's conditional Gaussian, d = 4 + 4),
/// C(p, q) = H(Y|X) exactly, and `ksg` is unbiased there (n = 2000, 6 seeds: within 0.05
/// nats, where `knn` is ≈ 0.75 off); with q's conditional mean shifted by the noise scale 0.3
/// in each of its 4 coordinates (KL ≈ 2.4 nats) both families underestimate C by ≈ 0.7 nats or
/// more — the bias every k-NN cross-entropy has where p's points sit on the flank of q's
/// density (the k-th neighbour ball reaches towards q's mode, so it holds more mass than the
/// density at its centre says), shared by the two families and shrinking only as the radius
/// does (∝ n^(−1/d)).
#[test]
fn ksg_cross_entropy_is_unbiased_between_samples_of_one_distribution() {
    let (h, c) = shifted_errors(Estimator::Ksg, 0.0, 2000, 6, 500);
    assert!(h.abs() < 0.05 && c.abs() < 0.05, "ksg, p = q: H {h}, C {c}");
    let (h, c) = shifted_errors(Estimator::Knn, 0.0, 2000, 6, 500);
    assert!(h > 0.3 && c > 0.3, "knn, p = q: H {h}, C {c}");
    for estimator in [Estimator::Ksg, Estimator::Knn] {
        let (_, c) = shifted_errors(estimator, 1.0, 2000, 6, 500);
        assert!(c < -0.4, "{estimator:?}, q shifted by 0.3: C {c}");
    }
}

/// The book's n-dependence of that bias: 20 seeds, n = 1000, 4000, 16 000, shifts 0, 0.1 and
/// 0.3 (KL 0, ≈ 0.24 and ≈ 2.2 nats), both families. `cargo test --release --test
/// metafeatures_ksg mismatch_bias_by_n -- --ignored --nocapture` (40 s on an idle core); it is
/// ignored because it prints a table for the book and asserts nothing the test above does not.
#[test]
#[ignore]
fn mismatch_bias_by_n() {
    for shift in [0.0, 1.0 / 3.0, 1.0] {
        for n in [1000, 4000, 16_000] {
            for estimator in [Estimator::Knn, Estimator::Ksg] {
                shifted_errors(estimator, shift, n, 20, 100);
            }
        }
    }
}
