//! The inner learner really learns: with a fixed trust region λ, xTRPO raises the mean return
//! of linear and MLP(1,16) policies on each environment within a few iterations (issue 3).
//! Deterministic seeds; returns are judged on large evaluation batches so that the assertion
//! is about the policy, not about one noisy batch.

use trmeta::env::{Env, EnvKind};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::rollout::rollout;
use trmeta::trpo::{step, Algorithm, Baseline, TrpoConfig};

/// The spec's settings per env (specs/*.toml): γ, N, initial mean and std.
struct Setting {
    kind: EnvKind,
    gamma: f64,
    trajectories: usize,
    init_mean: f64,
    init_std: f64,
    lambda: f64,
    gae_lambda: f64,
}

const SETTINGS: [Setting; 3] = [
    Setting {
        kind: EnvKind::Elikoeidis,
        gamma: 1.0,
        trajectories: 32,
        init_mean: 0.0,
        init_std: 0.5,
        lambda: 0.05,
        gae_lambda: 1.0,
    },
    Setting {
        kind: EnvKind::Minigolf,
        gamma: 1.0,
        trajectories: 64,
        init_mean: 2.5,
        init_std: 1.0,
        lambda: 0.05,
        gae_lambda: 1.0,
    },
    Setting {
        kind: EnvKind::Cartpole,
        gamma: 0.99,
        trajectories: 64,
        init_mean: 0.0,
        init_std: 1.0,
        lambda: 0.05,
        gae_lambda: 0.97,
    },
];

/// Mean discounted return of `policy` over a large evaluation batch with a fixed stream.
fn evaluate(env: &Env, policy: &Policy, s: &Setting, seed: u64) -> f64 {
    let horizon = s.kind.default_horizon();
    rollout(env, policy, 500, horizon, s.gamma, &mut Rng::new(seed)).return_mean()
}

/// Mean evaluation return before and after `iterations` xTRPO updates with fixed λ.
fn learn(s: &Setting, hidden: &[usize], iterations: usize, seed: u64) -> (f64, f64) {
    let env = Env::default_task(s.kind);
    let arch = Architecture {
        hidden: hidden.to_vec(),
        activation: Activation::Tanh,
    };
    let mut rng = Rng::new(seed);
    let mut policy = Policy::init(
        &arch,
        &env.obs_scale(),
        env.act_dim(),
        &[s.init_mean],
        &[s.init_std],
        &mut rng,
    );
    let cfg = TrpoConfig {
        algorithm: Algorithm::Xtrpo,
        cg_iterations: 10,
        cg_damping: 0.1,
        cg_tolerance: 1e-10,
        line_search_steps: 10,
        gae_lambda: s.gae_lambda,
        baseline: Baseline::Linear,
        fisher_subsample: 1,
    };
    let before = evaluate(&env, &policy, s, seed + 1);
    let horizon = s.kind.default_horizon();
    for t in 0..iterations {
        let batch = rollout(&env, &policy, s.trajectories, horizon, s.gamma, &mut rng);
        let (next, report) = step(&policy, &batch, s.lambda, &cfg);
        assert!(!report.non_finite, "{} step {t}: {report:?}", s.kind.name());
        policy = next;
    }
    (before, evaluate(&env, &policy, s, seed + 1))
}

fn assert_learns(hidden: &[usize]) {
    for (k, s) in SETTINGS.iter().enumerate() {
        let (before, after) = learn(s, hidden, 8, 1000 + k as u64);
        // Clearly, not by noise: at least a quarter of |J(π₀)| better (seen: 0.15 → 0.88
        // Elikoeidis, −29 → −10 Minigolf, 22 → 86 Cartpole).
        assert!(
            after > before + 0.25 * before.abs(),
            "{} {hidden:?}: mean return {before} → {after}",
            s.kind.name()
        );
    }
}

#[test]
fn xtrpo_raises_the_mean_return_of_linear_policies_on_every_env() {
    assert_learns(&[]);
}

#[test]
fn xtrpo_raises_the_mean_return_of_mlp_1_16_policies_on_every_env() {
    assert_learns(&[16]);
}
