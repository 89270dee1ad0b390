//! How good the Table 1 estimates are where the environments live: estimated against
//! analytic values of every distribution feature on linear-Gaussian batches with each
//! environment's dimensions (d_s = 1, 1, 4 and d_a = 1), its paper-scale batch size
//! (N trajectories × horizon) and the spec's `sample_cap` (1000, the default), k = 4.
//!
//! The system (diagonal, so every closed form is a sum over coordinates):
//! s ~ N(μ, diag σ_s²), a = w·s + σ_a ε, s' = 0.9 s + b a + σ_ν η,
//! step t and step t−1 differing in μ, w, σ_a and σ_ν. The errors are pinned (the estimates
//! are deterministic: seeded batches, sequential estimators) so that a change of an estimator
//! shows up here, and the book's "Aggregates" chapter reads them beside the importances.

use trmeta::batch::Batch;
use trmeta::metafeatures::{compute, Estimator, MetafeatureConfig, NAMES};
use trmeta::rng::Rng;

const LN_TAU: f64 = 1.837_877_066_409_345_3; // ln 2π

/// One step's linear-Gaussian system of state size `mu.len()`.
struct System {
    mu: Vec<f64>,
    sigma_s: Vec<f64>,
    w: Vec<f64>,
    sigma_a: f64,
    b: Vec<f64>,
    sigma_nu: f64,
}

impl System {
    fn sample(&self, rng: &mut Rng, n: usize, horizon: usize) -> Batch {
        let d = self.mu.len();
        let (mut obs, mut act, mut next) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            let s: Vec<f64> = (0..d)
                .map(|i| self.mu[i] + self.sigma_s[i] * rng.normal())
                .collect();
            let a = s.iter().zip(&self.w).map(|(x, w)| x * w).sum::<f64>()
                + self.sigma_a * rng.normal();
            for (x, b) in s.iter().zip(&self.b) {
                next.push(0.9 * x + b * a + self.sigma_nu * rng.normal());
            }
            obs.extend_from_slice(&s);
            act.push(a);
        }
        let mut traj_starts: Vec<usize> = (0..n).step_by(horizon).collect();
        traj_starts.push(n);
        let trajectories = traj_starts.len() - 1;
        Batch {
            obs_dim: d,
            act_dim: 1,
            horizon,
            gamma: 1.0,
            obs,
            actions: act,
            next_obs: next,
            rewards: vec![0.0; n],
            timesteps: (0..n).map(|i| i % horizon).collect(),
            terminal: vec![false; n],
            traj_starts,
            returns: vec![0.0; trajectories],
        }
    }
}

/// H of N(·, σ²) per coordinate, and C(N(m_p, σ_p²), N(m_q, σ_q²)) = −E_p ln q.
fn h(sigma: f64) -> f64 {
    0.5 * (LN_TAU + 1.0 + 2.0 * sigma.ln())
}
fn c(sp: f64, sq: f64, dm2: f64) -> f64 {
    0.5 * (LN_TAU + 2.0 * sq.ln()) + (sp * sp + dm2) / (2.0 * sq * sq)
}

/// The 18 distribution features of (t = p, t−1 = q) in closed form, in Table 1's order.
fn closed_form(p: &System, q: &System) -> [f64; 18] {
    let d = p.mu.len();
    let h_s = |x: &System| (0..d).map(|i| h(x.sigma_s[i])).sum::<f64>();
    let c_s = |x: &System, y: &System| {
        (0..d)
            .map(|i| c(x.sigma_s[i], y.sigma_s[i], (x.mu[i] - y.mu[i]).powi(2)))
            .sum::<f64>()
    };
    // a | s under x against y: the mean gap (w_x − w_y)·s, squared, averaged over s ~ x.
    let c_a = |x: &System, y: &System| {
        let dw: Vec<f64> = (0..d).map(|i| x.w[i] - y.w[i]).collect();
        let m: f64 = (0..d).map(|i| dw[i] * x.mu[i]).sum();
        let v: f64 = (0..d).map(|i| (dw[i] * x.sigma_s[i]).powi(2)).sum();
        c(x.sigma_a, y.sigma_a, m * m + v)
    };
    // s' | s, a: the same mean function at both steps.
    let h_n = |x: &System| d as f64 * h(x.sigma_nu);
    let c_n = |x: &System, y: &System| d as f64 * c(x.sigma_nu, y.sigma_nu, 0.0);
    let six = |ht: f64, hp: f64, ctp: f64, cpt: f64| [ht, hp, ctp, cpt, ctp - ht, cpt - hp];
    let mut out = [0.0; 18];
    out[0..6].copy_from_slice(&six(h_s(p), h_s(q), c_s(p, q), c_s(q, p)));
    out[6..12].copy_from_slice(&six(h(p.sigma_a), h(q.sigma_a), c_a(p, q), c_a(q, p)));
    out[12..18].copy_from_slice(&six(h_n(p), h_n(q), c_n(p, q), c_n(q, p)));
    out
}

/// Steps t and t−1 of a learning policy in d_s dimensions: the policy's mean moves and its
/// noise shrinks (σ_a 0.5 → 0.4), the transition noise σ_ν is small against the state's
/// spread, as in the environments' near-deterministic dynamics.
fn pair(d: usize, sigma_nu: f64) -> (System, System) {
    let spread = [1.0, 0.5, 0.8, 0.3];
    let make = |shift: f64, gain: f64, sigma_a: f64| System {
        mu: (0..d)
            .map(|i| shift * (i as f64 + 1.0) / d as f64)
            .collect(),
        sigma_s: spread[..d].to_vec(),
        w: (0..d).map(|i| gain * (1.0 - 0.3 * i as f64)).collect(),
        sigma_a,
        b: (0..d).map(|i| 0.2 + 0.1 * i as f64).collect(),
        sigma_nu,
    };
    (make(0.1, 0.6, 0.4), make(0.0, 0.5, 0.5))
}

/// Estimated − analytic for the 18 distribution features.
fn errors(d: usize, n: usize, horizon: usize, sigma_nu: f64, seed: u64) -> [f64; 18] {
    errors_of(Estimator::Knn, d, n, horizon, sigma_nu, seed)
}

/// The same with the chosen estimator family.
fn errors_of(
    estimator: Estimator,
    d: usize,
    n: usize,
    horizon: usize,
    sigma_nu: f64,
    seed: u64,
) -> [f64; 18] {
    let (now, before) = pair(d, sigma_nu);
    let mut rng = Rng::new(seed);
    let (bt, bp) = (
        now.sample(&mut rng, n, horizon),
        before.sample(&mut rng, n, horizon),
    );
    let cfg = MetafeatureConfig {
        estimator,
        sample_cap: 1000,
        ..MetafeatureConfig::default()
    };
    let phi = compute(&bt, Some(&bp), &cfg);
    let truth = closed_form(&now, &before);
    let mut e = [0.0; 18];
    for (e, (est, exact)) in e.iter_mut().zip(phi.iter().zip(&truth)) {
        *e = est - exact;
    }
    e
}

/// The environments at paper scale: (name, d_s, N × horizon, horizon).
const ENVS: [(&str, usize, usize, usize); 3] = [
    ("elikoeidis", 1, 8, 1),
    ("minigolf", 1, 64 * 20, 20),
    ("cartpole", 4, 64 * 200, 200),
];

/// Estimated − analytic per (environment, σ_ν), in Table 1's order, as measured (seed 7).
#[rustfmt::skip]
const RECORDED: [(&str, f64, [f64; 18]); 6] = [
    ("elikoeidis", 0.3, [-0.5699, -0.5570, -0.7586, -0.7160, -0.1886, -0.1591, 0.0992, 0.2836, 0.6137, 0.2866, 0.5145, 0.0030, 0.8525, 1.0118, 0.5332, 0.5224, -0.3193, -0.4894]),
    ("elikoeidis", 0.03, [-0.5699, -0.5570, -0.7586, -0.7160, -0.1886, -0.1591, 0.0992, 0.2836, 0.6137, 0.2866, 0.5145, 0.0030, 2.7710, 3.0425, 2.7349, 2.6141, -0.0361, -0.4285]),
    ("minigolf", 0.3, [-0.0259, -0.0167, -0.0267, -0.0008, -0.0008, 0.0160, -0.0547, 0.0284, -0.0125, -0.0573, 0.0422, -0.0857, -0.0022, -0.0571, -0.0152, -0.0320, -0.0130, 0.0251]),
    ("minigolf", 0.03, [-0.0259, -0.0167, -0.0267, -0.0008, -0.0008, 0.0160, -0.0547, 0.0284, -0.0125, -0.0573, 0.0422, -0.0857, 0.5564, 0.6684, 0.6160, 0.7002, 0.0597, 0.0318]),
    ("cartpole", 0.3, [-0.0633, -0.1302, -0.0853, -0.1405, -0.0219, -0.0104, 0.0232, 0.0486, 0.1121, -0.0693, 0.0889, -0.1179, 0.9214, 0.9243, 0.9356, 0.8750, 0.0143, -0.0493]),
    ("cartpole", 0.03, [-0.0633, -0.1302, -0.0853, -0.1405, -0.0219, -0.0104, 0.0232, 0.0486, 0.1121, -0.0693, 0.0889, -0.1179, 7.7341, 7.8368, 7.8675, 7.8270, 0.1333, -0.0098]),
];

#[test]
fn the_estimates_against_their_analytic_values_are_pinned() {
    let mut report = String::new();
    for (name, sigma_nu, want) in RECORDED {
        let (_, d, n, horizon) = ENVS.iter().copied().find(|e| e.0 == name).expect("env");
        let got = errors(d, n, horizon, sigma_nu, 7);
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            if (g - w).abs() > 6e-5 {
                report += &format!(
                    "{name} σ_ν = {sigma_nu} {}: error {:.4}, recorded {:.4}\n",
                    NAMES[i], g, w
                );
            }
        }
    }
    assert!(report.is_empty(), "{report}");
}

/// What the book says of them, stated as tests.
#[test]
fn where_the_features_carry_signal_and_where_they_do_not() {
    let err = |name: &str, sigma_nu: f64| {
        let (_, d, n, horizon) = ENVS.iter().copied().find(|e| e.0 == name).expect("env");
        errors(d, n, horizon, sigma_nu, 7)
    };
    let index = |f: &str| NAMES.iter().position(|n| *n == f).expect("name");
    // Minigolf's one-dimensional state at 1000 samples: every feature within 0.09 nats.
    assert!(err("minigolf", 0.3).iter().all(|e| e.abs() < 0.09));
    // Cartpole: the t−1 → t KL of p(a|s) comes out with the wrong sign (analytic +0.096).
    let (now, before) = pair(4, 0.3);
    let truth = closed_form(&now, &before);
    let k = index("kl_a_given_s_prev_t");
    let estimate = truth[k] + err("cartpole", 0.3)[k];
    assert!(truth[k] > 0.09 && estimate < 0.0, "{} {estimate}", truth[k]);
    // Near-deterministic transitions in 4 + 1 + 4 dimensions: H(s'|s,a) several nats high.
    assert!(err("cartpole", 0.03)[index("h_next_given_sa_t")] > 7.0);
    // Eight samples (Elikoeidis' batch): the state entropy half a nat low.
    assert!(err("elikoeidis", 0.3)[index("h_s_t")] < -0.5);
}

/// The `ksg` family on the same batches (the state features are the same estimates): the
/// book's table beside the pinned `knn` one. Its H(s'|s,a) is within 0.1 nats in every
/// shape, near-deterministic Cartpole included (`knn`: +7.7).
#[test]
fn ksg_on_the_environments_shapes() {
    let index = |f: &str| NAMES.iter().position(|n| *n == f).expect("name");
    let cols = [
        "h_a_given_s_t",
        "kl_a_given_s_t_prev",
        "kl_a_given_s_prev_t",
        "h_next_given_sa_t",
        "kl_next_given_sa_t_prev",
    ];
    for (name, sigma_nu, knn) in RECORDED {
        let (_, d, n, horizon) = ENVS.iter().copied().find(|e| e.0 == name).expect("env");
        let ksg = errors_of(Estimator::Ksg, d, n, horizon, sigma_nu, 7);
        let row: Vec<String> = cols
            .iter()
            .map(|c| format!("{c} {:+.3} (knn {:+.3})", ksg[index(c)], knn[index(c)]))
            .collect();
        println!("{name} σ_ν = {sigma_nu}: {}", row.join(", "));
        for i in 0..6 {
            assert!(
                (ksg[i] - knn[i]).abs() < 6e-5,
                "{name}: state feature {i} moved"
            );
        }
        let h = ksg[index("h_next_given_sa_t")];
        assert!(
            h.abs() < 0.1,
            "{name} σ_ν = {sigma_nu}: H(s'|s,a) error {h}"
        );
    }
}
