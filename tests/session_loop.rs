//! The learning-session loop against an independent step-by-step replay of §4.1.

#[path = "tiny/mod.rs"]
mod common;

use trmeta::env::{Env, EnvKind};
use trmeta::metafeatures::{self, MetafeatureConfig};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::rollout::rollout;
use trmeta::session::{self, Fixed, Schedule, SessionConfig, Uniform};
use trmeta::trpo::{self, Algorithm, Baseline, TrpoConfig};

fn config(steps: usize) -> SessionConfig {
    SessionConfig {
        steps,
        trajectories: 8,
        horizon: 6,
        gamma: 1.0,
        trpo: TrpoConfig {
            algorithm: Algorithm::Xtrpo,
            cg_iterations: 5,
            cg_damping: 0.1,
            cg_tolerance: 1e-10,
            line_search_steps: 6,
            gae_lambda: 1.0,
            baseline: Baseline::Linear,
            fisher_subsample: 1,
        },
        metafeatures: MetafeatureConfig {
            k: 3,
            sample_cap: 100,
            ..MetafeatureConfig::default()
        },
        record_features: true,
    }
}

fn task_and_policy() -> (Env, Policy) {
    let env = Env::new(
        EnvKind::Minigolf,
        &[("putter_length", 0.9), ("friction", 0.1)],
    )
    .expect("valid task");
    let arch = Architecture {
        hidden: vec![4],
        activation: Activation::Tanh,
    };
    let policy = Policy::init(
        &arch,
        &env.obs_scale(),
        env.act_dim(),
        &[2.5],
        &[1.0],
        &mut Rng::new(11),
    );
    (env, policy)
}

#[test]
fn meta_reward_is_the_return_difference_of_consecutive_batches() {
    let (env, policy) = task_and_policy();
    let cfg = config(4);
    let log = session::run(&env, policy, &cfg, &mut Fixed(0.1), 99);
    assert!(log.stopped.is_none(), "{:?}", log.stopped);
    assert_eq!(log.steps.len(), 4);
    let curve = log.curve();
    for (t, s) in log.steps.iter().enumerate() {
        assert_eq!(s.t, t);
        assert_eq!(
            s.reward.to_bits(),
            (curve[t + 1] - curve[t]).to_bits(),
            "l_{t}"
        );
        assert_eq!(s.phi.len(), metafeatures::COUNT);
    }
    assert_eq!(log.final_phi.len(), metafeatures::COUNT);
    let tr = log.transitions();
    assert_eq!(tr.len(), 4);
    assert!(tr[3].last && !tr[2].last);
    assert_eq!(tr[1].next_phi, log.steps[2].phi);
    assert_eq!(tr[3].next_phi, log.final_phi);
}

#[test]
fn session_replays_by_hand_step_for_step() {
    // The loop of §4.1 written out with the lower rooms directly.
    let (env, policy) = task_and_policy();
    let cfg = config(3);
    let lambdas = [0.5, 0.25, 0.125];
    let log = session::run(
        &env,
        policy.clone(),
        &cfg,
        &mut Schedule {
            lambda0: 0.5,
            kappa: 0.5,
        },
        1234,
    );
    let sample = |p: &Policy, t: usize| {
        rollout(
            &env,
            p,
            cfg.trajectories,
            cfg.horizon,
            cfg.gamma,
            &mut Rng::new(session::rollout_seed(1234, t)),
        )
    };
    let mut pi = policy;
    let mut prev = None;
    let mut b = sample(&pi, 0);
    for (t, lambda) in lambdas.iter().enumerate() {
        let phi = metafeatures::compute(&b, prev.as_ref(), &cfg.metafeatures);
        let s = &log.steps[t];
        assert_eq!(s.lambda, *lambda);
        assert_eq!(
            s.return_mean.to_bits(),
            b.return_mean().to_bits(),
            "J(B_{t})"
        );
        assert_eq!(s.return_var.to_bits(), b.return_var().to_bits());
        assert_eq!(s.phi, phi.to_vec(), "phi_{t}");
        let (next_pi, report) = trpo::step(&pi, &b, *lambda, &cfg.trpo);
        assert_eq!(s.kl.to_bits(), report.kl.to_bits());
        assert_eq!(s.accepted, report.accepted);
        assert_eq!(s.halvings, report.halvings);
        pi = next_pi;
        let next = sample(&pi, t + 1);
        assert_eq!(
            s.reward.to_bits(),
            (next.return_mean() - b.return_mean()).to_bits()
        );
        prev = Some(std::mem::replace(&mut b, next));
    }
    assert_eq!(log.final_return_mean.to_bits(), b.return_mean().to_bits());
    let phi_t = metafeatures::compute(&b, prev.as_ref(), &cfg.metafeatures);
    assert_eq!(log.final_phi, phi_t.to_vec());
}

#[test]
fn the_rollout_noise_does_not_depend_on_the_chooser() {
    let (env, policy) = task_and_policy();
    let cfg = config(2);
    let a = session::run(&env, policy.clone(), &cfg, &mut Fixed(0.01), 5);
    let b = session::run(
        &env,
        policy.clone(),
        &cfg,
        &mut Uniform {
            min: 0.01,
            max: 1.0,
            log: true,
            rng: Rng::new(77),
        },
        5,
    );
    assert_eq!(
        a.steps[0].return_mean.to_bits(),
        b.steps[0].return_mean.to_bits()
    );
    assert_eq!(a.steps[0].phi, b.steps[0].phi);
    // Another base seed is other noise.
    let c = session::run(&env, policy, &cfg, &mut Fixed(0.01), 6);
    assert_ne!(a.steps[0].phi, c.steps[0].phi);
}

#[test]
fn a_non_positive_lambda_stops_the_session_cleanly() {
    let (env, policy) = task_and_policy();
    let cfg = config(3);
    let log = session::run(&env, policy, &cfg, &mut Fixed(f64::NAN), 5);
    let stop = log.stopped.as_ref().expect("stopped");
    assert_eq!(stop.step, 0);
    assert!(log.steps.is_empty());
    assert!(log.transitions().is_empty());
    // The record survives the artifact encoding, NaN-free and exact.
    let json = serde_json::to_string(&log).expect("serializes");
    let back: session::SessionLog = serde_json::from_str(&json).expect("deserializes");
    assert_eq!(back, log);
}

#[test]
fn session_logs_round_trip_non_finite_floats_exactly() {
    let (env, policy) = task_and_policy();
    let mut log = session::run(&env, policy, &config(2), &mut Fixed(0.1), 5);
    log.steps[0].kl = f64::NAN;
    log.steps[1].surrogate_change = f64::NEG_INFINITY;
    log.steps[1].phi[3] = f64::INFINITY;
    let json = serde_json::to_string(&log).expect("serializes");
    assert!(
        !json.replace("\"stopped\":null", "").contains("null"),
        "{json}"
    );
    let back: session::SessionLog = serde_json::from_str(&json).expect("deserializes");
    assert!(back.steps[0].kl.is_nan());
    assert_eq!(back.steps[1].surrogate_change, f64::NEG_INFINITY);
    assert_eq!(back.steps[1].phi[3], f64::INFINITY);
    assert_eq!(serde_json::to_string(&back).expect("serializes"), json);
}

/// A chooser that reads φ and remembers what it was given.
struct Reader(Vec<[f64; metafeatures::COUNT]>);

impl session::Chooser for Reader {
    fn choose(&mut self, phi: &metafeatures::Features, _t: usize) -> f64 {
        self.0.push(*phi);
        0.1
    }
}

#[test]
fn features_are_computed_only_where_read_or_recorded_and_nothing_else_moves() {
    let (env, policy) = task_and_policy();
    let recorded = config(3);
    let unrecorded = SessionConfig {
        record_features: false,
        ..config(3)
    };
    // A baseline that does not read φ skips the metafeatures when they are not recorded...
    let full = session::run(&env, policy.clone(), &recorded, &mut Fixed(0.1), 5);
    let lean = session::run(&env, policy.clone(), &unrecorded, &mut Fixed(0.1), 5);
    assert!(lean.steps.iter().all(|s| s.phi.is_empty()) && lean.final_phi.is_empty());
    assert!(full
        .steps
        .iter()
        .all(|s| s.phi.len() == metafeatures::COUNT));
    // ... and everything else of the session is the same, bit for bit.
    for (a, b) in full.steps.iter().zip(&lean.steps) {
        assert_eq!(a.return_mean.to_bits(), b.return_mean.to_bits());
        assert_eq!(a.kl.to_bits(), b.kl.to_bits());
        assert_eq!(a.reward.to_bits(), b.reward.to_bits());
    }
    assert_eq!(
        full.final_return_mean.to_bits(),
        lean.final_return_mean.to_bits()
    );
    // A chooser that reads φ gets the real φ_t even when features are not recorded.
    let mut reader = Reader(Vec::new());
    let read = session::run(&env, policy, &unrecorded, &mut reader, 5);
    assert_eq!(reader.0.len(), 3);
    for (seen, s) in reader.0.iter().zip(&full.steps) {
        assert!(seen.iter().all(|x| x.is_finite()));
        assert_eq!(seen.to_vec(), s.phi);
    }
    assert_eq!(read.steps[0].phi, full.steps[0].phi);
    assert!(read.final_phi.is_empty());
}
