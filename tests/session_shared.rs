//! Sessions run together as a tree (`session::run_many`, the validate stage's candidates of
//! one validation run) against each session replayed alone by the loop of §4.1 written out
//! with the lower rooms: the same logs, bit for bit, whatever the other sessions are.

use trmeta::batch::Batch;
use trmeta::env::{Env, EnvKind};
use trmeta::metafeatures::{self, Features, MetafeatureConfig};
use trmeta::policy::{Activation, Architecture, Policy};
use trmeta::rng::Rng;
use trmeta::rollout::rollout;
use trmeta::session::{
    self, Chooser, Fixed, Schedule, SessionConfig, SessionLog, StepLog, Stopped, Uniform, UNREAD,
};
use trmeta::trpo::{self, Algorithm, Baseline, TrpoConfig};

fn config(steps: usize, record_features: bool) -> SessionConfig {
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
        record_features,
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

/// A greedy chooser over a 3-point grid reading φ: the grid point a hash of φ_t's bits and
/// `salt` picks, so that two salts agree on some states and not on others (as two FQI models
/// do).
struct Hashed(u64);

impl Chooser for Hashed {
    fn choose(&mut self, phi: &Features, _t: usize) -> f64 {
        let h = phi
            .iter()
            .fold(self.0, |h, x| h.rotate_left(7) ^ x.to_bits())
            .wrapping_mul(0x9e37_79b9_7f4a_7c15);
        [0.01, 0.1, 1.0][(h >> 62) as usize % 3]
    }
}

/// A chooser that returns NaN at step `at` (and 0.1 before).
struct FailsAt(usize);

impl Chooser for FailsAt {
    fn choose(&mut self, _phi: &Features, t: usize) -> f64 {
        if t == self.0 {
            f64::NAN
        } else {
            0.1
        }
    }

    fn reads_features(&self) -> bool {
        false
    }
}

/// Every kind of chooser, twice over where two of them should share a prefix.
fn choosers() -> Vec<Box<dyn Chooser>> {
    vec![
        Box::new(Fixed(0.1)),
        Box::new(Hashed(1)),
        Box::new(Schedule {
            lambda0: 0.1,
            kappa: 0.5,
        }),
        Box::new(Fixed(0.1)),
        Box::new(Hashed(2)),
        Box::new(FailsAt(2)),
        Box::new(Uniform {
            min: 0.01,
            max: 1.0,
            log: true,
            rng: Rng::new(77),
        }),
        Box::new(Hashed(1)),
        Box::new(Fixed(1.0)),
        Box::new(Hashed(3)),
    ]
}

/// The session of §4.1 for one chooser, written out step by step with the lower rooms (the
/// loop `session::run` had before sessions shared a tree).
fn alone(
    env: &Env,
    policy: Policy,
    cfg: &SessionConfig,
    chooser: &mut dyn Chooser,
    base: u64,
) -> SessionLog {
    let sample = |p: &Policy, t: usize| -> Batch {
        let mut rng = Rng::new(session::rollout_seed(base, t));
        rollout(env, p, cfg.trajectories, cfg.horizon, cfg.gamma, &mut rng)
    };
    let features = |b: &Batch, prev: Option<&Batch>, t: usize| -> Result<Features, String> {
        let phi = metafeatures::try_compute(b, prev, &cfg.metafeatures)
            .map_err(|e| format!("metafeatures of B_{t}: {e}"))?;
        if phi.iter().all(|x| x.is_finite()) {
            Ok(phi)
        } else {
            Err(format!("non-finite metafeature in phi_{t}"))
        }
    };
    let mut pi = policy;
    let mut steps = Vec::new();
    let mut previous: Option<Batch> = None;
    let mut current = sample(&pi, 0);
    let mut stopped = None;
    let compute_phi = cfg.record_features || chooser.reads_features();
    for t in 0..cfg.steps {
        let (j_t, var_t) = (current.return_mean(), current.return_var());
        if !j_t.is_finite() || !var_t.is_finite() {
            stopped = Some(Stopped {
                step: t,
                reason: format!("non-finite return statistics of B_{t}: mean {j_t}, var {var_t}"),
            });
            break;
        }
        let phi = if compute_phi {
            match features(&current, previous.as_ref(), t) {
                Ok(phi) => Some(phi),
                Err(reason) => {
                    stopped = Some(Stopped { step: t, reason });
                    break;
                }
            }
        } else {
            None
        };
        let lambda = chooser.choose(phi.as_ref().unwrap_or(&UNREAD), t);
        if !(lambda.is_finite() && lambda > 0.0) {
            stopped = Some(Stopped {
                step: t,
                reason: format!("chooser returned lambda {lambda} at step {t}"),
            });
            break;
        }
        let (next_pi, report) = trpo::step(&pi, &current, lambda, &cfg.trpo);
        pi = next_pi;
        let next = sample(&pi, t + 1);
        steps.push(StepLog {
            t,
            return_mean: j_t,
            return_var: var_t,
            lambda,
            kl: report.kl,
            surrogate_change: report.surrogate_change,
            halvings: report.halvings,
            accepted: report.accepted,
            non_finite: report.non_finite,
            phi: phi.map(|p| p.to_vec()).unwrap_or_default(),
            reward: next.return_mean() - j_t,
        });
        previous = Some(std::mem::replace(&mut current, next));
    }
    let (final_return_mean, final_return_var) = (current.return_mean(), current.return_var());
    let mut final_phi = Vec::new();
    if stopped.is_none() && cfg.record_features {
        match features(&current, previous.as_ref(), cfg.steps) {
            Ok(phi) => final_phi = phi.to_vec(),
            Err(reason) => {
                stopped = Some(Stopped {
                    step: cfg.steps,
                    reason,
                })
            }
        }
    }
    SessionLog {
        steps,
        final_return_mean,
        final_return_var,
        final_phi,
        stopped,
    }
}

/// The logs' JSON (the artifact encoding, every float exact): equal strings, equal bits.
fn json(log: &SessionLog) -> String {
    serde_json::to_string(log).expect("serializes")
}

fn together(cfg: &SessionConfig, keep: impl Fn(usize) -> bool) -> Vec<(usize, SessionLog)> {
    let (env, policy) = task_and_policy();
    let mut owned: Vec<(usize, Box<dyn Chooser>)> = choosers()
        .into_iter()
        .enumerate()
        .filter(|(i, _)| keep(*i))
        .collect();
    let mut refs: Vec<&mut dyn Chooser> = owned
        .iter_mut()
        .map(|(_, c)| c.as_mut() as &mut dyn Chooser)
        .collect();
    let logs = session::run_many(&env, policy, cfg, &mut refs, 31);
    owned.iter().map(|(i, _)| *i).zip(logs).collect()
}

#[test]
fn sessions_run_together_equal_each_session_run_alone_bit_for_bit() {
    let (env, policy) = task_and_policy();
    for record in [true, false] {
        let cfg = config(4, record);
        let logs = together(&cfg, |_| true);
        assert_eq!(logs.len(), choosers().len());
        for ((i, log), mut chooser) in logs.iter().zip(choosers()) {
            let reference = alone(&env, policy.clone(), &cfg, chooser.as_mut(), 31);
            assert_eq!(json(log), json(&reference), "chooser {i}, record {record}");
        }
        // The test means something: some sessions share a prefix, some part, one stops.
        let lambdas: Vec<Vec<f64>> = logs.iter().map(|(_, l)| l.lambdas()).collect();
        assert_eq!(json(&logs[0].1), json(&logs[3].1), "two Fixed(0.1)");
        assert_eq!(lambdas[0][0], lambdas[2][0]);
        assert_ne!(lambdas[0][1], lambdas[2][1]);
        assert_eq!(logs[5].1.stopped.as_ref().map(|s| s.step), Some(2));
        assert_eq!(logs[5].1.steps.len(), 2);
        assert_ne!(json(&logs[1].1), json(&logs[4].1));
    }
}

#[test]
fn a_session_run_together_does_not_depend_on_the_others() {
    let cfg = config(3, false);
    let all = together(&cfg, |_| true);
    for keep in [
        |i: usize| i.is_multiple_of(2),
        |i: usize| i >= 4,
        |i: usize| i == 7,
    ] {
        for (i, log) in together(&cfg, keep) {
            assert_eq!(json(&log), json(&all[i].1), "chooser {i}");
        }
    }
    let (env, policy) = task_and_policy();
    assert!(session::run_many(&env, policy, &cfg, &mut [], 31).is_empty());
}

#[test]
fn a_direction_shared_by_several_lambdas_gives_the_bits_of_separate_steps() {
    let (env, policy) = task_and_policy();
    let cfg = config(1, false);
    let b = rollout(&env, &policy, 16, 6, 1.0, &mut Rng::new(3));
    let direction = trpo::Direction::new(&policy, &b, &cfg.trpo).expect("a direction");
    for lambda in [1e-4, 0.01, 0.1, 1.0, 10.0] {
        let (p_shared, r_shared) = direction.step(lambda);
        let (p_alone, r_alone) = trpo::step(&policy, &b, lambda, &cfg.trpo);
        assert_eq!(r_shared, r_alone, "λ {lambda}");
        let bits = |p: &Policy| p.params().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&p_shared), bits(&p_alone), "λ {lambda}");
    }
}
