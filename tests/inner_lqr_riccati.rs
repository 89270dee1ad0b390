//! The LQR family (specs/envs/lqr.toml) against its closed-form optimum: the whole chain —
//! model file, rollout, GAE, xTRPO — brings a linear policy's mean within 5% of the optimal
//! discounted return that the discrete Riccati equation gives.
//!
//! The setting: the model's default task (ρ = 1.05, ω = 0.3, b1 = 1, b2 = 0.5, c = 0.2,
//! r = 0.1, σ = 0.1), its 50-step horizon and the spec's γ = 0.9, x₀ ~ U(−1, 1)². The
//! finite-horizon optimum comes from the backward Riccati recursion with noise (exact for a
//! linear-Gaussian system: the optimal policy is linear and time-varying); a stationary
//! affine policy u = K x + k is scored exactly by propagating the state's mean and covariance.
//! Both are checked against something independent first: one noise-free step of the model is
//! A x + B u by hand, the stationary Riccati gain scores within 0.5% of the time-varying
//! optimum (γ^50 ≈ 0.005), and the exact score of a policy matches a Monte-Carlo rollout of
//! the model. Clipping is inactive there: the learned mean action stays inside the ±5 action
//! box by a wide margin over the state distribution of every step (checked).

use std::sync::Arc;

use trmeta::env::model::Model;
use trmeta::env::{Env, EnvDef};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::rollout::{rollout, rollout_with_mean};
use trmeta::trpo::{step, Algorithm, Baseline, TrpoConfig};

type M = [[f64; 2]; 2];

const HORIZON: usize = 50;
const GAMMA: f64 = 0.9;
/// Var of U(−1, 1).
const VAR0: f64 = 1.0 / 3.0;

/// The default task's A, B, r and σ, as the model's comments define them.
struct Lqr {
    a: M,
    b: M,
    r: f64,
    sigma: f64,
}

fn lqr() -> Lqr {
    let (rho, omega) = (1.05_f64, 0.3_f64);
    Lqr {
        a: [
            [rho * omega.cos(), -rho * omega.sin()],
            [rho * omega.sin(), rho * omega.cos()],
        ],
        b: [[1.0, 0.2], [0.0, 0.5]],
        r: 0.1,
        sigma: 0.1,
    }
}

fn mul(x: &M, y: &M) -> M {
    let mut z = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            z[i][j] = x[i][0] * y[0][j] + x[i][1] * y[1][j];
        }
    }
    z
}

fn t(x: &M) -> M {
    [[x[0][0], x[1][0]], [x[0][1], x[1][1]]]
}

fn add(x: &M, y: &M, s: f64) -> M {
    [
        [x[0][0] + s * y[0][0], x[0][1] + s * y[0][1]],
        [x[1][0] + s * y[1][0], x[1][1] + s * y[1][1]],
    ]
}

fn inv(x: &M) -> M {
    let det = x[0][0] * x[1][1] - x[0][1] * x[1][0];
    [
        [x[1][1] / det, -x[0][1] / det],
        [-x[1][0] / det, x[0][0] / det],
    ]
}

fn mv(x: &M, v: [f64; 2]) -> [f64; 2] {
    [
        x[0][0] * v[0] + x[0][1] * v[1],
        x[1][0] * v[0] + x[1][1] * v[1],
    ]
}

fn trace(x: &M) -> f64 {
    x[0][0] + x[1][1]
}

const I: M = [[1.0, 0.0], [0.0, 1.0]];

/// One Riccati step for the cost-to-go xᵀ P x + c: (P_t, K_t) from P_{t+1}, with
/// u = K x optimal: K = −γ (R + γ BᵀPB)⁻¹ BᵀPA, P = Q + Kᵀ R K + γ (A + BK)ᵀ P (A + BK)
/// (Joseph form: symmetric by construction).
fn riccati_step(s: &Lqr, p: &M) -> (M, M) {
    let bt = t(&s.b);
    let btp = mul(&bt, p);
    let gain = inv(&add(&[[s.r, 0.0], [0.0, s.r]], &mul(&btp, &s.b), GAMMA));
    let k = mul(&gain, &mul(&btp, &s.a));
    let k = [
        [-GAMMA * k[0][0], -GAMMA * k[0][1]],
        [-GAMMA * k[1][0], -GAMMA * k[1][1]],
    ];
    let cl = add(&s.a, &mul(&s.b, &k), 1.0);
    let p_new = add(
        &add(&I, &mul(&t(&k), &k), s.r),
        &mul(&t(&cl), &mul(p, &cl)),
        GAMMA,
    );
    (p_new, k)
}

/// The optimal expected discounted return over the horizon (the negated cost-to-go at t = 0,
/// averaged over x₀): V_t(x) = xᵀ P_t x + c_t, c_t = γ (σ² tr P_{t+1} + c_{t+1}), V_H = 0.
fn optimal_return(s: &Lqr) -> f64 {
    let (mut p, mut c) = ([[0.0; 2]; 2], 0.0);
    for _ in 0..HORIZON {
        c = GAMMA * (s.sigma * s.sigma * trace(&p) + c);
        p = riccati_step(s, &p).0;
    }
    -(VAR0 * trace(&p) + c)
}

/// The stationary (infinite-horizon) Riccati gain, by iterating the recursion to its fixed
/// point.
fn stationary_gain(s: &Lqr) -> M {
    let mut p = [[0.0; 2]; 2];
    let mut k = [[0.0; 2]; 2];
    for _ in 0..10_000 {
        let (p_new, k_new) = riccati_step(s, &p);
        let change = (0..2)
            .flat_map(|i| (0..2).map(move |j| (i, j)))
            .map(|(i, j)| (p_new[i][j] - p[i][j]).abs())
            .fold(0.0, f64::max);
        (p, k) = (p_new, k_new);
        if change < 1e-14 {
            break;
        }
    }
    k
}

/// Exact expected discounted return of the stationary affine policy u = K x + k over the
/// horizon, from the state's mean m_t and covariance S_t (m₀ = 0, S₀ = VAR0·I), and the largest
/// |mean| + 4 sd of any action component over the steps (the clipping margin).
fn affine_return(s: &Lqr, gain: &M, offset: [f64; 2]) -> (f64, f64) {
    let cl = add(&s.a, &mul(&s.b, gain), 1.0);
    let drift = mv(&s.b, offset);
    let (mut m, mut cov) = ([0.0; 2], [[VAR0, 0.0], [0.0, VAR0]]);
    let (mut total, mut discount, mut widest) = (0.0, 1.0, 0.0_f64);
    for _ in 0..HORIZON {
        let u_mean = [mv(gain, m)[0] + offset[0], mv(gain, m)[1] + offset[1]];
        let u_cov = mul(gain, &mul(&cov, &t(gain)));
        for i in 0..2 {
            widest = widest.max(u_mean[i].abs() + 4.0 * u_cov[i][i].sqrt());
        }
        let state_cost = trace(&cov) + m[0] * m[0] + m[1] * m[1];
        let action_cost = trace(&u_cov) + u_mean[0] * u_mean[0] + u_mean[1] * u_mean[1];
        total += discount * (state_cost + s.r * action_cost);
        discount *= GAMMA;
        let next = mv(&cl, m);
        m = [next[0] + drift[0], next[1] + drift[1]];
        cov = add(&mul(&cl, &mul(&cov, &t(&cl))), &I, s.sigma * s.sigma);
    }
    (-total, widest)
}

fn model_env(params: &[(&str, f64)]) -> Env {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/specs/envs/lqr.toml")).unwrap();
    let model = Model::compile(&text).unwrap();
    Env::of(&EnvDef::Model(Arc::new(model)), params).unwrap()
}

/// The linear policy's mean as u = K x + k (obs = state, scale 1), read off at 0 and e_i.
fn affine_of(policy: &Policy) -> (M, [f64; 2]) {
    let at = |x: [f64; 2]| {
        let mut out = [0.0; 2];
        policy.mean(&x, &mut out);
        out
    };
    let k0 = at([0.0, 0.0]);
    let (c1, c2) = (at([1.0, 0.0]), at([0.0, 1.0]));
    (
        [
            [c1[0] - k0[0], c2[0] - k0[0]],
            [c1[1] - k0[1], c2[1] - k0[1]],
        ],
        k0,
    )
}

#[test]
fn the_model_steps_as_a_x_plus_b_u_by_hand() {
    let s = lqr();
    let env = model_env(&[("noise", 0.0)]);
    let mut rng = Rng::new(7);
    let x = [0.3, -0.7];
    let u = [0.4, -1.2];
    let (next, reward, done) = env.step(&x, &u, &mut rng);
    let ax = mv(&s.a, x);
    let bu = mv(&s.b, u);
    for i in 0..2 {
        assert!((next[i] - (ax[i] + bu[i])).abs() < 1e-15, "{next:?}");
    }
    let cost = x[0] * x[0] + x[1] * x[1] + s.r * (u[0] * u[0] + u[1] * u[1]);
    assert!((reward + cost).abs() < 1e-15 && !done);
    // A raw action beyond the box is clipped to ±5 before the step reads it.
    let (clipped, _, _) = env.step(&x, &[9.0, -9.0], &mut rng);
    let bu = mv(&s.b, [5.0, -5.0]);
    assert!((clipped[0] - (ax[0] + bu[0])).abs() < 1e-15);
}

#[test]
fn the_stationary_riccati_gain_is_nearly_optimal_and_the_exact_score_matches_monte_carlo() {
    let s = lqr();
    let optimum = optimal_return(&s);
    let k = stationary_gain(&s);
    let (stationary, widest) = affine_return(&s, &k, [0.0, 0.0]);
    assert!(stationary <= optimum + 1e-12, "{stationary} > {optimum}");
    assert!(
        (stationary - optimum).abs() < 0.005 * optimum.abs(),
        "{stationary} vs {optimum}"
    );
    // The optimal actions stay well inside the box: clipping is inactive at the optimum.
    assert!(widest < 5.0, "optimal action reaches {widest}");
    // The open loop (u = 0) is far worse: the problem is not trivial.
    let (open, _) = affine_return(&s, &[[0.0; 2]; 2], [0.0, 0.0]);
    assert!(
        open < 2.0 * optimum,
        "open loop {open} vs optimum {optimum}"
    );
    // The exact score against a Monte-Carlo rollout of the model file with the optimal gain.
    let env = model_env(&[]);
    let offset = [0.05, -0.1];
    let batch = rollout_with_mean(
        &env,
        |obs, out| {
            for (o, u) in obs.chunks(2).zip(out.chunks_mut(2)) {
                let v = mv(&k, [o[0], o[1]]);
                u[0] = v[0] + offset[0];
                u[1] = v[1] + offset[1];
            }
        },
        &[f64::NEG_INFINITY, f64::NEG_INFINITY],
        20_000,
        HORIZON,
        GAMMA,
        &mut Rng::new(11),
    );
    let (exact, _) = affine_return(&s, &k, offset);
    let returns = &batch.returns;
    let n = returns.len() as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let sd = (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(
        (mean - exact).abs() < 4.0 * sd / n.sqrt(),
        "Monte Carlo {mean} ± {} vs exact {exact}",
        sd / n.sqrt()
    );
}

#[test]
fn a_long_xtrpo_run_brings_the_linear_policys_mean_within_5_percent_of_the_riccati_optimum() {
    let s = lqr();
    let env = model_env(&[]);
    let arch = Architecture {
        hidden: vec![],
        activation: Activation::Tanh,
    };
    let mut rng = Rng::new(2026);
    // The spec's initial policy: mean 0, std 1.
    let mut policy = Policy::init(
        &arch,
        &env.obs_scale(),
        env.act_dim(),
        &[0.0, 0.0],
        &[1.0, 1.0],
        &mut rng,
    );
    let cfg = TrpoConfig {
        algorithm: Algorithm::Xtrpo,
        cg_iterations: 10,
        cg_damping: 0.1,
        cg_tolerance: 1e-10,
        line_search_steps: 10,
        gae_lambda: 1.0,
        baseline: Baseline::Linear,
        fisher_subsample: 1,
    };
    let optimum = optimal_return(&s);
    let (start, _) = {
        let (g, o) = affine_of(&policy);
        affine_return(&s, &g, o)
    };
    let mut first = None;
    for iteration in 0..ITERATIONS {
        let batch = rollout(&env, &policy, 64, HORIZON, GAMMA, &mut rng);
        let (next, report) = step(&policy, &batch, 0.05, &cfg);
        assert!(!report.non_finite, "iteration {iteration}: {report:?}");
        policy = next;
        let (g, o) = affine_of(&policy);
        let (score, _) = affine_return(&s, &g, o);
        if first.is_none() && (score - optimum).abs() <= 0.05 * optimum.abs() {
            first = Some(iteration + 1);
        }
    }
    // Judged at the end of the long run, not at a lucky iteration: the policy must get there
    // and stay there.
    let (g, o) = affine_of(&policy);
    let (score, widest) = affine_return(&s, &g, o);
    eprintln!(
        "LQR: optimum {optimum:.4}, start {start:.4}, first within 5% after {first:?} updates, \
         after {ITERATIONS}: {score:.4} ({:.2}% off), the mean action's widest reach {widest:.2}",
        100.0 * (optimum - score) / optimum.abs()
    );
    assert!(
        (score - optimum).abs() <= 0.05 * optimum.abs(),
        "after {ITERATIONS} xTRPO updates the mean's return is {score} (start {start}), the \
         optimum {optimum}"
    );
    assert!(
        widest < 5.0,
        "clipping active: the mean action reaches {widest}"
    );
}

/// Most xTRPO updates the long run may take (λ = 0.05, 64 trajectories of 50 steps).
const ITERATIONS: usize = 150;
