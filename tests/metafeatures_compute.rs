//! The Table 1 vector end to end: conditionals by the chain rule against a linear-Gaussian
//! system with known conditional entropies, the identities the vector promises, degenerate
//! batches, and determinism across thread counts.

use trmeta::batch::Batch;
use trmeta::metafeatures::{compute, try_compute, MetafeatureConfig, COUNT, NAMES};
use trmeta::rng::Rng;

const TAU_E: f64 = std::f64::consts::TAU * std::f64::consts::E;

/// A batch of `n` samples cut into trajectories of `traj_len`, with made-up returns.
fn batch(
    obs: Vec<f64>,
    actions: Vec<f64>,
    next_obs: Vec<f64>,
    obs_dim: usize,
    act_dim: usize,
    traj_len: usize,
) -> Batch {
    let n = actions.len().checked_div(act_dim).unwrap_or(0);
    let mut traj_starts: Vec<usize> = (0..n).step_by(traj_len.max(1)).collect();
    traj_starts.push(n);
    let trajectories = traj_starts.len() - 1;
    Batch {
        obs_dim,
        act_dim,
        horizon: traj_len,
        gamma: 0.99,
        obs,
        actions,
        next_obs,
        rewards: vec![1.0; n],
        timesteps: (0..n).map(|i| i % traj_len.max(1)).collect(),
        terminal: vec![false; n],
        traj_starts,
        returns: (0..trajectories).map(|i| (i % 7) as f64 * 0.5).collect(),
    }
}

/// One policy/dynamics of the linear-Gaussian system
/// s ~ N(μ, L Lᵀ), a = W s + σ_a ε, s' = A s + B a + σ_ν η (d_s = 2, d_a = 1).
struct LinearGaussian {
    mu: [f64; 2],
    w: [f64; 2],
    sigma_a: f64,
    sigma_nu: f64,
}

/// Shared by both steps: the state covariance factor and the dynamics.
const L: [[f64; 2]; 2] = [[1.0, 0.0], [0.5, 0.8]];
const A: [[f64; 2]; 2] = [[0.9, 0.1], [-0.2, 0.95]];
const B: [f64; 2] = [0.1, 0.3];

impl LinearGaussian {
    fn sample(&self, rng: &mut Rng, n: usize) -> Batch {
        let (mut obs, mut act, mut next) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            let z = [rng.normal(), rng.normal()];
            let s = [
                self.mu[0] + L[0][0] * z[0],
                self.mu[1] + L[1][0] * z[0] + L[1][1] * z[1],
            ];
            let a = self.w[0] * s[0] + self.w[1] * s[1] + self.sigma_a * rng.normal();
            for i in 0..2 {
                next.push(
                    A[i][0] * s[0] + A[i][1] * s[1] + B[i] * a + self.sigma_nu * rng.normal(),
                );
            }
            obs.extend_from_slice(&s);
            act.push(a);
        }
        batch(obs, act, next, 2, 1, 50)
    }

    /// Σ_s = L Lᵀ.
    fn sigma_s() -> [[f64; 2]; 2] {
        let (a, b, c) = (L[0][0], L[1][0], L[1][1]);
        [[a * a, a * b], [a * b, b * b + c * c]]
    }
}

/// The 18 distribution features of the pair (t = p, t−1 = q) in closed form.
fn closed_form(p: &LinearGaussian, q: &LinearGaussian) -> [f64; 18] {
    let ln_tau = std::f64::consts::TAU.ln();
    let sig = LinearGaussian::sigma_s();
    let det = sig[0][0] * sig[1][1] - sig[0][1] * sig[0][1];
    let inv = [
        [sig[1][1] / det, -sig[0][1] / det],
        [-sig[0][1] / det, sig[0][0] / det],
    ];
    // p(s): same covariance, shifted mean.
    let h_s = 0.5 * (2.0 * TAU_E.ln() + det.ln());
    let maha = |d: [f64; 2]| {
        d[0] * (inv[0][0] * d[0] + inv[0][1] * d[1]) + d[1] * (inv[1][0] * d[0] + inv[1][1] * d[1])
    };
    let delta = [p.mu[0] - q.mu[0], p.mu[1] - q.mu[1]];
    let c_s = h_s + 0.5 * maha(delta); // = ½(2 ln 2π + ln|Σ| + tr(I) + δᵀΣ⁻¹δ)
                                       // p(a|s): C = E_{s~x}[½ ln 2πσ_y² + (σ_x² + ((W_x − W_y)s)²) / 2σ_y²].
    let h_a = |x: &LinearGaussian| 0.5 * (TAU_E * x.sigma_a * x.sigma_a).ln();
    let c_a = |x: &LinearGaussian, y: &LinearGaussian| {
        let dw = [x.w[0] - y.w[0], x.w[1] - y.w[1]];
        let mean = dw[0] * x.mu[0] + dw[1] * x.mu[1];
        let var = dw[0] * (sig[0][0] * dw[0] + sig[0][1] * dw[1])
            + dw[1] * (sig[1][0] * dw[0] + sig[1][1] * dw[1]);
        let e_sq = var + mean * mean;
        0.5 * (ln_tau + (y.sigma_a * y.sigma_a).ln())
            + (x.sigma_a * x.sigma_a + e_sq) / (2.0 * y.sigma_a * y.sigma_a)
    };
    // p(s'|s,a): same mean function, isotropic noise.
    let h_n = |x: &LinearGaussian| 2.0 * 0.5 * (TAU_E * x.sigma_nu * x.sigma_nu).ln();
    let c_n = |x: &LinearGaussian, y: &LinearGaussian| {
        let (vx, vy) = (x.sigma_nu * x.sigma_nu, y.sigma_nu * y.sigma_nu);
        2.0 * (0.5 * (ln_tau + vy.ln()) + vx / (2.0 * vy))
    };
    let six = |ht: f64, hp: f64, ctp: f64, cpt: f64| [ht, hp, ctp, cpt, ctp - ht, cpt - hp];
    let mut out = [0.0; 18];
    out[0..6].copy_from_slice(&six(h_s, h_s, c_s, h_s + 0.5 * maha(delta)));
    out[6..12].copy_from_slice(&six(h_a(p), h_a(q), c_a(p, q), c_a(q, p)));
    out[12..18].copy_from_slice(&six(h_n(p), h_n(q), c_n(p, q), c_n(q, p)));
    out
}

fn two_steps() -> (LinearGaussian, LinearGaussian) {
    let now = LinearGaussian {
        mu: [0.0, 0.0],
        w: [0.8, -0.5],
        sigma_a: 0.5,
        sigma_nu: 0.5,
    };
    let before = LinearGaussian {
        mu: [0.2, -0.1],
        w: [0.6, -0.3],
        sigma_a: 0.6,
        sigma_nu: 0.6,
    };
    (now, before)
}

fn cfg() -> MetafeatureConfig {
    MetafeatureConfig::default()
}

#[test]
fn conditional_features_match_a_linear_gaussian_system() {
    let (now, before) = two_steps();
    let mut rng = Rng::new(41);
    let b_t = now.sample(&mut rng, 5000);
    let b_prev = before.sample(&mut rng, 5000);
    let phi = compute(&b_t, Some(&b_prev), &cfg());
    let truth = closed_form(&now, &before);
    // Joints of 2, 3 and 5 dimensions; a conditional carries the errors of two estimates.
    // The entropies converge fast. The cross terms converge slowly where the query sample is
    // the broader one: measured C(s'|s,a)_(t−1,t) error −0.16 at n = 5000 and still −0.16 at
    // n = 20 000, C(a|s)_(t−1,t) −0.12 → −0.06 (the k-NN balls of the narrower sample span
    // its thin noise directions), hence the looser bounds on C and KL of the conditionals.
    let tol = |i: usize| match (i / 6, i % 6) {
        (0, _) => 0.07,
        (1, 0 | 1) => 0.07,
        (1, _) => 0.15,
        (_, 0 | 1) => 0.10,
        _ => 0.20,
    };
    let mut report = String::new();
    for (i, (&est, &exact)) in phi[..18].iter().zip(&truth).enumerate() {
        let err = (est - exact).abs();
        if err.is_nan() || err > tol(i) {
            report += &format!("{}: estimated {est}, closed form {exact}\n", NAMES[i]);
        }
    }
    assert!(report.is_empty(), "{report}");
}

#[test]
fn kl_equals_cross_entropy_minus_entropy_bit_for_bit() {
    let (now, before) = two_steps();
    let mut rng = Rng::new(42);
    let phi = compute(
        &now.sample(&mut rng, 600),
        Some(&before.sample(&mut rng, 500)),
        &cfg(),
    );
    for base in [0, 6, 12] {
        assert_eq!(
            phi[base + 4].to_bits(),
            (phi[base + 2] - phi[base]).to_bits(),
            "{}",
            NAMES[base + 4]
        );
        assert_eq!(
            phi[base + 5].to_bits(),
            (phi[base + 3] - phi[base + 1]).to_bits(),
            "{}",
            NAMES[base + 5]
        );
    }
}

#[test]
fn first_step_copies_current_features_into_previous_ones() {
    let (now, _) = two_steps();
    let b = now.sample(&mut Rng::new(43), 400);
    let phi = compute(&b, None, &cfg());
    for base in [0, 6, 12] {
        let h = phi[base];
        assert_eq!(
            &phi[base..base + 6],
            &[h, h, h, h, 0.0, 0.0],
            "{}",
            NAMES[base]
        );
    }
    assert_eq!(phi[18], b.return_mean());
    assert_eq!(phi[19], b.return_var());
}

#[test]
fn features_are_bit_identical_for_one_two_and_three_threads(
) -> Result<(), Box<dyn std::error::Error>> {
    let (now, before) = two_steps();
    let mut rng = Rng::new(44);
    let (b_t, b_prev) = (now.sample(&mut rng, 3000), before.sample(&mut rng, 2500));
    let run = |threads: usize| -> Result<Vec<u64>, rayon::ThreadPoolBuildError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        Ok(pool
            .install(|| compute(&b_t, Some(&b_prev), &cfg()))
            .iter()
            .map(|x| x.to_bits())
            .collect())
    };
    let one = run(1)?;
    assert_eq!(one, run(2)?);
    assert_eq!(one, run(3)?);
    Ok(())
}

#[test]
fn single_state_makes_the_state_distribution_a_point_mass() {
    // Elikoeidis: obs ≡ 0, 8 one-step episodes per batch.
    let mut rng = Rng::new(45);
    let mut one = |n: usize| {
        let act: Vec<f64> = (0..n).map(|_| 0.7 * rng.normal()).collect();
        batch(vec![0.0; n], act, vec![0.0; n], 1, 1, 1)
    };
    let (b_t, b_prev) = (one(8), one(8));
    let phi = compute(&b_t, Some(&b_prev), &cfg());
    assert!(phi.iter().all(|x| x.is_finite()), "{phi:?}");
    assert_eq!(&phi[0..6], &[0.0; 6]);
    assert_eq!(&phi[12..18], &[0.0; 6]);
    // H(a|s) = H(a) for a point-mass state: check it on a large batch against ½ ln(2πe σ²).
    let big = one(5000);
    let phi = compute(&big, None, &cfg());
    let h_a = 0.5 * (TAU_E * 0.49).ln();
    assert!((phi[6] - h_a).abs() < 0.05, "{} vs {h_a}", phi[6]);
}

#[test]
fn all_duplicate_batches_are_point_masses() {
    let n = 300;
    let b = batch(
        [0.5, -1.0].repeat(n),
        vec![0.25; n],
        [2.0, 3.0].repeat(n),
        2,
        1,
        30,
    );
    let phi = compute(&b, Some(&b), &cfg());
    assert_eq!(&phi[..18], &[0.0; 18]);
    assert_eq!(phi[18], b.return_mean());
}

#[test]
fn duplicates_against_a_spread_batch_hit_the_distance_floor_but_stay_finite() {
    let (now, _) = two_steps();
    let spread = now.sample(&mut Rng::new(46), 500);
    let n = 500;
    let dup = batch(
        [0.5, -1.0].repeat(n),
        vec![0.25; n],
        [2.0, 3.0].repeat(n),
        2,
        1,
        30,
    );
    for (t, prev) in [(&dup, &spread), (&spread, &dup)] {
        let phi = compute(t, Some(prev), &cfg());
        assert!(phi.iter().all(|x| x.is_finite()), "{phi:?}");
    }
    // The all-duplicate side sits at the floor: about d·ln(1e-10 · spread) nats.
    let phi = compute(&dup, Some(&spread), &cfg());
    assert!(phi[0] < -30.0, "h_s_t = {}", phi[0]);
}

#[test]
fn clipped_actions_piling_up_on_the_bounds_give_finite_features() {
    let (now, before) = two_steps();
    let mut rng = Rng::new(47);
    let clip = |mut b: Batch| {
        b.actions.iter_mut().for_each(|a| *a = a.clamp(-0.2, 0.2));
        b
    };
    let phi = compute(
        &clip(now.sample(&mut rng, 800)),
        Some(&clip(before.sample(&mut rng, 800))),
        &cfg(),
    );
    assert!(phi.iter().all(|x| x.is_finite()), "{phi:?}");
}

#[test]
fn tiny_batches_give_finite_features() {
    let (now, before) = two_steps();
    let mut rng = Rng::new(48);
    let k = MetafeatureConfig { k: 4, ..cfg() };
    for (n_t, n_prev) in [(3, 2), (2, 9), (5, 5), (1, 10), (0, 4), (4, 0)] {
        let b_t = now.sample(&mut rng, n_t);
        let b_prev = before.sample(&mut rng, n_prev);
        let phi = try_compute(&b_t, Some(&b_prev), &k).expect("valid batches");
        assert!(
            phi.iter().all(|x| x.is_finite()),
            "n = ({n_t}, {n_prev}): {phi:?}"
        );
        if n_t < 2 {
            assert_eq!(&phi[..18], &[0.0; 18], "n_t = {n_t}");
        }
    }
}

#[test]
fn a_previous_batch_of_one_sample_counts_as_absent() {
    let (now, before) = two_steps();
    let mut rng = Rng::new(49);
    let b_t = now.sample(&mut rng, 200);
    let b_prev = before.sample(&mut rng, 1);
    assert_eq!(
        compute(&b_t, Some(&b_prev), &cfg()),
        compute(&b_t, None, &cfg())
    );
}

#[test]
fn sample_cap_keeps_evenly_spaced_samples() {
    let (now, before) = two_steps();
    let mut rng = Rng::new(50);
    let (b_t, b_prev) = (now.sample(&mut rng, 1000), before.sample(&mut rng, 700));
    let capped = MetafeatureConfig {
        sample_cap: 300,
        ..cfg()
    };
    // The same as handing over the samples ⌊j·n/300⌋ explicitly.
    let thin = |b: &Batch| {
        let rows: Vec<usize> = (0..300).map(|j| j * b.len() / 300).collect();
        let mut t = b.clone();
        t.obs = rows.iter().flat_map(|&i| b.obs_row(i).to_vec()).collect();
        t.actions = rows
            .iter()
            .flat_map(|&i| b.action_row(i).to_vec())
            .collect();
        t.next_obs = rows
            .iter()
            .flat_map(|&i| b.next_obs_row(i).to_vec())
            .collect();
        t.rewards = vec![1.0; 300];
        t
    };
    let phi = compute(&b_t, Some(&b_prev), &capped);
    let phi_thin = compute(&thin(&b_t), Some(&thin(&b_prev)), &cfg());
    assert_eq!(phi, phi_thin);
    // A cap above n changes nothing.
    let loose = MetafeatureConfig {
        sample_cap: 1000,
        ..cfg()
    };
    assert_eq!(
        compute(&b_t, Some(&b_prev), &loose),
        compute(&b_t, Some(&b_prev), &cfg())
    );
}

#[test]
fn malformed_input_is_an_error_not_a_panic() {
    let (now, before) = two_steps();
    let mut rng = Rng::new(51);
    let good = now.sample(&mut rng, 50);
    let mut ragged = good.clone();
    ragged.obs.pop();
    assert!(try_compute(&ragged, None, &cfg()).is_err());
    let mut nan = good.clone();
    nan.next_obs[7] = f64::NAN;
    assert!(try_compute(&nan, None, &cfg()).is_err());
    let mut other = before.sample(&mut rng, 50);
    other.act_dim = 2;
    other.actions = other.actions.repeat(2);
    assert!(try_compute(&good, Some(&other), &cfg()).is_err());
    for bad in [
        MetafeatureConfig { k: 0, ..cfg() },
        MetafeatureConfig {
            sample_cap: 1,
            ..cfg()
        },
        MetafeatureConfig {
            dist_floor: 0.0,
            ..cfg()
        },
    ] {
        assert!(try_compute(&good, None, &bad).is_err(), "{bad:?}");
    }
}

#[test]
fn names_are_unique_snake_case_headers_in_the_vector_layout() {
    let mut sorted = NAMES.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), COUNT, "duplicate names");
    for name in NAMES {
        assert!(
            !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'),
            "{name}"
        );
    }
    // Each block of six names one distribution in the order the vector stores it (and the
    // KL = C − H test above reads it): H_t, H_{t−1}, C_{t,t−1}, C_{t−1,t}, KL both ways.
    for base in [0, 6, 12] {
        let x = NAMES[base]
            .strip_prefix("h_")
            .and_then(|n| n.strip_suffix("_t"))
            .unwrap_or_else(|| panic!("{} does not open a block", NAMES[base]));
        let block = [
            format!("h_{x}_t"),
            format!("h_{x}_prev"),
            format!("c_{x}_t_prev"),
            format!("c_{x}_prev_t"),
            format!("kl_{x}_t_prev"),
            format!("kl_{x}_prev_t"),
        ];
        assert_eq!(&NAMES[base..base + 6], &block, "block at {base}");
    }
    assert!(NAMES[18..].iter().all(|n| n.starts_with("return_")));
}
