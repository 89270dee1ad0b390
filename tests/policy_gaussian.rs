//! The Gaussian MLP policy's maths: labels, initialisation, the analytic gradient, KL and
//! Fisher-vector product against finite differences and Monte Carlo, log-space stability,
//! chunked evaluation, and the same bits from every compiled copy of the kernels.

use trmeta::numeric::{pin_thread, Simd};
use trmeta::policy::{diag_gaussian_kl, diag_gaussian_log_prob, Activation, Architecture, Policy};
use trmeta::rng::Rng;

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
        sum += diag_gaussian_log_prob(&a, &mu_p, &ls_p) - diag_gaussian_log_prob(&a, &mu_q, &ls_q);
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

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn every_kernel_copy_gives_identical_policy_bits() {
    // 700 samples: three chunks, run on a two-thread pool whose threads are pinned to one
    // copy, so every kernel call of the policy runs that copy.
    for activation in [Activation::Tanh, Activation::Relu] {
        let p = random_policy(&[64, 64, 13], activation, 4, 2, 130);
        let n = 700;
        let obs = random_rows(n, 4, 131);
        let act = random_rows(n, 2, 132);
        let w = random_rows(n, 1, 133);
        let v = random_rows(p.num_params(), 1, 134);
        let run = |simd: Simd| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(2)
                .start_handler(move |_| pin_thread(Some(simd)))
                .build()
                .expect("a two-thread pool");
            pool.install(|| {
                (
                    bits(&p.means(&obs)),
                    bits(&p.grad_log_prob(&obs, &act, &w)),
                    bits(&p.fisher_vector_product(&obs, &v)),
                    bits(&p.means(&obs[..4 * 37])),
                )
            })
        };
        let baseline = run(Simd::Baseline);
        for simd in Simd::supported() {
            assert!(run(simd) == baseline, "{simd:?} {activation:?}");
        }
    }
}
