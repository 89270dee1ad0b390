//! The learning session (§4.1 of the paper): one loop that every stage runs, with a different
//! λ chooser.
//!
//! ```text
//! B_0 ← rollout(π_0)
//! for t in 0..steps:
//!     φ_t ← metafeatures(B_t, B_{t−1})
//!     λ_t ← chooser(φ_t, t)
//!     π_{t+1} ← xtrpo_step(π_t, B_t, λ_t)
//!     B_{t+1} ← rollout(π_{t+1});  l_t ← Ĵ(B_{t+1}) − Ĵ(B_t)
//! ```
//!
//! The session owns no randomness of its own except the rollout noise, and that comes from a
//! caller-given base seed and the step index only ([`rollout_seed`]), never from the chooser:
//! two sessions with the same task, initial policy and base seed see the same B_0 bit for bit
//! whatever their choosers (the common random numbers of the test stage).
//!
//! **Architecture Invariant:** this module knows nothing of specs, stages, stores or files; it
//! takes plain structs. Its logs derive serde with the [`json_f64`] float encoding so that the engine
//! can store them and read back the same bits (NaN and infinities included).

use serde::{Deserialize, Serialize};

use crate::batch::Batch;
use crate::coords;
use crate::env::Env;
use crate::fqi::{FqiModel, Transition};
use crate::json_f64;
use crate::metafeatures::{self, Features, MetafeatureConfig};
use crate::policy::Policy;
use crate::rng::Rng;
use crate::rollout::rollout;
use crate::seed;
use crate::trpo::{self, TrpoConfig};

/// Everything about a session except the task, the initial policy, the chooser and the seed.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionConfig {
    /// Learning steps (xTRPO updates) of the session.
    pub steps: usize,
    /// Trajectories per batch N.
    pub trajectories: usize,
    /// Episode horizon T.
    pub horizon: usize,
    /// Discount γ of the inner returns.
    pub gamma: f64,
    /// The inner update's settings other than λ.
    pub trpo: TrpoConfig,
    /// The metafeature estimators' settings.
    pub metafeatures: MetafeatureConfig,
    /// Record φ_t at every step and φ_{steps} = φ(B_steps, B_{steps−1}) after the last update:
    /// the meta-dataset needs them (the tuples and the last tuple's next φ). Otherwise φ_t is
    /// computed only for a chooser that reads it ([`Chooser::reads_features`]), and not at all
    /// for the fixed, random and schedule baselines: metafeatures are the hot path of small
    /// policies.
    pub record_features: bool,
}

/// Picks the trust region λ_t from the metafeatures φ_t at step t.
pub trait Chooser {
    /// λ_t for the state φ_t at step `t` (0-based). Must be positive and finite; anything else
    /// stops the session cleanly.
    fn choose(&mut self, phi: &Features, t: usize) -> f64;

    /// Whether [`Chooser::choose`] reads φ_t. When it does not (and the session does not record
    /// features), the session skips the metafeatures and passes [`UNREAD`].
    fn reads_features(&self) -> bool {
        true
    }
}

/// The φ_t given to a chooser that does not read it: all NaN, so that a chooser that wrongly
/// claims not to read φ cannot silently use a stale or zero state.
pub const UNREAD: Features = [f64::NAN; crate::metafeatures::COUNT];

/// λ_t ~ U(min, max), or log-uniform on [min, max) when `log` (the meta-dataset's exploration).
/// The chooser draws from its own stream, so it never disturbs the rollout noise.
#[derive(Clone, Debug)]
pub struct Uniform {
    pub min: f64,
    pub max: f64,
    pub log: bool,
    pub rng: Rng,
}

impl Chooser for Uniform {
    fn choose(&mut self, _phi: &Features, _t: usize) -> f64 {
        if self.log {
            self.rng.log_uniform(self.min, self.max)
        } else {
            self.rng.uniform(self.min, self.max)
        }
    }

    fn reads_features(&self) -> bool {
        false
    }
}

/// A constant λ (the fixed-λ baselines).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixed(pub f64);

impl Chooser for Fixed {
    fn choose(&mut self, _phi: &Features, _t: usize) -> f64 {
        self.0
    }

    fn reads_features(&self) -> bool {
        false
    }
}

/// The decaying schedule λ_t = λ0·κ^t (an extra baseline beside the paper's fixed λ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule {
    pub lambda0: f64,
    pub kappa: f64,
}

impl Chooser for Schedule {
    fn choose(&mut self, _phi: &Features, t: usize) -> f64 {
        self.lambda0 * libm::pow(self.kappa, t as f64)
    }

    fn reads_features(&self) -> bool {
        false
    }
}

/// Any greedy policy over the meta-state, e.g. `|phi| model.greedy(phi)` for a fitted FQI
/// model (λ̂_t = argmax_{λ∈Λ} Q̂(φ_t, λ), §4.2).
pub struct Greedy<F: FnMut(&Features) -> f64>(pub F);

impl<F: FnMut(&Features) -> f64> Chooser for Greedy<F> {
    fn choose(&mut self, phi: &Features, _t: usize) -> f64 {
        (self.0)(phi)
    }
}

/// The meta-model's greedy choice λ̂_t = argmax_{λ∈Λ} Q̂(φ_t, λ) (§4.2), ties to the smallest λ.
/// The model sees φ_t whole, or (`Some(inputs)`) only those components, in that order (an
/// ablation). A φ the model cannot take (wrong length) yields NaN, which stops the session
/// cleanly.
pub struct Meta<'a>(pub &'a FqiModel, pub Option<&'a [usize]>);

impl Chooser for Meta<'_> {
    fn choose(&mut self, phi: &Features, _t: usize) -> f64 {
        let chosen = match self.1 {
            None => self.0.try_greedy(phi),
            Some(inputs) => {
                let seen: Vec<f64> = inputs
                    .iter()
                    .map(|&i| phi.get(i).copied().unwrap_or(f64::NAN))
                    .collect();
                self.0.try_greedy(&seen)
            }
        };
        chosen.unwrap_or(f64::NAN)
    }
}

/// What one step t of a session did and saw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepLog {
    /// Step index t (0-based).
    pub t: usize,
    /// Ĵ(B_t): mean trajectory return of the batch the update learned from.
    #[serde(with = "json_f64")]
    pub return_mean: f64,
    /// Unbiased variance of the trajectory returns of B_t.
    #[serde(with = "json_f64")]
    pub return_var: f64,
    /// λ_t, the trust region the chooser picked.
    #[serde(with = "json_f64")]
    pub lambda: f64,
    /// Mean KL(π_t ‖ π_{t+1}) the update reached on B_t.
    #[serde(with = "json_f64")]
    pub kl: f64,
    /// Change of the surrogate objective by the update.
    #[serde(with = "json_f64")]
    pub surrogate_change: f64,
    /// Line-search halvings used.
    pub halvings: usize,
    /// Whether the update was accepted (otherwise π_{t+1} = π_t).
    pub accepted: bool,
    /// Whether the update met a NaN or an infinity (and was rejected for it).
    pub non_finite: bool,
    /// φ_t, in the order of [`metafeatures::NAMES`]; empty when the session neither records
    /// features nor has a chooser that reads them.
    #[serde(with = "json_f64::vec")]
    pub phi: Vec<f64>,
    /// l_t = Ĵ(B_{t+1}) − Ĵ(B_t), the meta-reward.
    #[serde(with = "json_f64")]
    pub reward: f64,
}

/// Why a session ended before its last step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stopped {
    /// The step at which it stopped (its log entry, if any, is not in `steps`).
    pub step: usize,
    /// What went non-finite or out of range.
    pub reason: String,
}

/// The whole record of one learning session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SessionLog {
    /// One entry per completed step, in order.
    pub steps: Vec<StepLog>,
    /// Ĵ(B_T) of the batch after the last completed update (T = `steps.len()`).
    #[serde(with = "json_f64")]
    pub final_return_mean: f64,
    /// Variance of the trajectory returns of B_T.
    #[serde(with = "json_f64")]
    pub final_return_var: f64,
    /// φ_T (empty unless [`SessionConfig::record_features`]).
    #[serde(with = "json_f64::vec")]
    pub final_phi: Vec<f64>,
    /// Set when the session ended early on a non-finite value (never a panic).
    pub stopped: Option<Stopped>,
}

impl SessionLog {
    /// The learning curve Ĵ(B_0), …, Ĵ(B_T): one value more than there are steps.
    pub fn curve(&self) -> Vec<f64> {
        let mut c: Vec<f64> = self.steps.iter().map(|s| s.return_mean).collect();
        c.push(self.final_return_mean);
        c
    }

    /// λ_0, …, λ_{T−1}.
    pub fn lambdas(&self) -> Vec<f64> {
        self.steps.iter().map(|s| s.lambda).collect()
    }

    /// Steps whose update met a non-finite value.
    pub fn non_finite_steps(&self) -> usize {
        self.steps.iter().filter(|s| s.non_finite).count()
    }

    /// The meta-transitions ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩ of the session, in step order.
    ///
    /// The next φ of the last step is `final_phi`; when that is missing (not computed, or the
    /// session stopped) the last step has no next state and is dropped, and the tuple before it
    /// becomes the last.
    pub fn transitions(&self) -> Vec<Transition> {
        let n = self.steps.len();
        let mut out = Vec::with_capacity(n);
        for (i, s) in self.steps.iter().enumerate() {
            let next_phi = if i + 1 < n {
                self.steps[i + 1].phi.clone()
            } else if self.stopped.is_none() && !self.final_phi.is_empty() {
                self.final_phi.clone()
            } else {
                break;
            };
            out.push(Transition {
                phi: s.phi.clone(),
                lambda: s.lambda,
                reward: s.reward,
                next_phi,
                last: false,
            });
        }
        if let Some(last) = out.last_mut() {
            last.last = true;
        }
        out
    }
}

/// The seed of the rollout noise at step t (B_t) of a session with base seed `base`.
///
/// It depends only on the base and t: methods sharing a base share their rollout noise.
pub fn rollout_seed(base: u64, t: usize) -> u64 {
    seed::derive(base, &coords![("step", t)])
}

fn all_finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Runs one learning session of `cfg.steps` updates from `policy` in the task `env`.
///
/// `rollout_base` seeds the rollout noise of every batch (see [`rollout_seed`]). A non-finite
/// return, metafeature or λ ends the session early with [`SessionLog::stopped`] set; an update
/// that meets a non-finite value is rejected by the inner learner, logged, and the session goes
/// on. Never panics on numerical trouble. [`run_many`] with this one chooser.
pub fn run(
    env: &Env,
    policy: Policy,
    cfg: &SessionConfig,
    chooser: &mut dyn Chooser,
    rollout_base: u64,
) -> SessionLog {
    let mut logs = run_many(env, policy, cfg, &mut [chooser], rollout_base);
    logs.pop().unwrap_or_else(|| SessionLog {
        steps: Vec::new(),
        final_return_mean: f64::NAN,
        final_return_var: f64::NAN,
        final_phi: Vec::new(),
        stopped: None,
    })
}

/// One session per chooser, all from the same task, initial policy, settings and rollout
/// base: their logs in chooser order, each exactly the one [`run`] gives that chooser alone.
///
/// Such sessions see the same batches until their choosers first pick different λ: B_t is a
/// function of the initial policy, the rollout noise of step t (the base and t only) and the
/// λ chosen before t. So they run as a tree, depth first: every distinct prefix
/// λ_0, …, λ_{t−1} of the sessions is one node, whose batch B_t, φ_t (when a chooser there
/// reads it) and update direction ([`trpo::Direction`], the same for every λ) are computed
/// once; each distinct λ_t chosen there is one line search, one B_{t+1} and one child.
/// Every value a session logs comes from the same operations on the same inputs as alone.
pub fn run_many(
    env: &Env,
    policy: Policy,
    cfg: &SessionConfig,
    choosers: &mut [&mut dyn Chooser],
    rollout_base: u64,
) -> Vec<SessionLog> {
    let tree = Tree {
        env,
        cfg,
        rollout_base,
    };
    let members: Vec<Member<'_, '_>> = choosers
        .iter_mut()
        .enumerate()
        .map(|(index, chooser)| Member {
            index,
            reads: cfg.record_features || chooser.reads_features(),
            chooser: &mut **chooser,
            steps: Vec::with_capacity(cfg.steps),
        })
        .collect();
    let mut logs: Vec<Option<SessionLog>> = (0..members.len()).map(|_| None).collect();
    let b_0 = tree.sample(&policy, 0);
    tree.grow(0, &policy, &b_0, None, members, &mut logs);
    logs.into_iter().flatten().collect()
}

/// What [`run_many`]'s nodes share: the task, the settings and the rollout base.
struct Tree<'e> {
    env: &'e Env,
    cfg: &'e SessionConfig,
    rollout_base: u64,
}

/// One session of [`run_many`] on its way down the tree.
struct Member<'c, 'd> {
    /// Its position among the choosers (and the logs).
    index: usize,
    chooser: &'c mut (dyn Chooser + 'd),
    /// Whether it computes φ_t: it records features or its chooser reads them.
    reads: bool,
    steps: Vec<StepLog>,
}

impl Tree<'_> {
    /// B_t of `policy`.
    fn sample(&self, policy: &Policy, t: usize) -> Batch {
        let mut rng = Rng::new(rollout_seed(self.rollout_base, t));
        let cfg = self.cfg;
        rollout(
            self.env,
            policy,
            cfg.trajectories,
            cfg.horizon,
            cfg.gamma,
            &mut rng,
        )
    }

    /// The node of the `members`' common prefix λ_0, …, λ_{t−1}: policy π_t, batch B_t
    /// (`current`) and B_{t−1} (`previous`). Each member's log goes to `logs` when its session
    /// ends, here or below.
    fn grow(
        &self,
        t: usize,
        policy: &Policy,
        current: &Batch,
        previous: Option<&Batch>,
        members: Vec<Member<'_, '_>>,
        logs: &mut [Option<SessionLog>],
    ) {
        let cfg = self.cfg;
        if t == cfg.steps {
            let final_phi = (cfg.record_features && final_stats_finite(current))
                .then(|| features(current, previous, &cfg.metafeatures, cfg.steps));
            for m in members {
                let (phi, stopped) = match &final_phi {
                    Some(Ok(phi)) => (phi.to_vec(), None),
                    Some(Err(reason)) => (
                        Vec::new(),
                        Some(Stopped {
                            step: cfg.steps,
                            reason: reason.clone(),
                        }),
                    ),
                    None => (Vec::new(), None),
                };
                self.end(m, current, phi, stopped, logs);
            }
            return;
        }
        let j_t = current.return_mean();
        let var_t = current.return_var();
        if !j_t.is_finite() || !var_t.is_finite() {
            for m in members {
                let reason =
                    format!("non-finite return statistics of B_{t}: mean {j_t}, var {var_t}");
                self.end(
                    m,
                    current,
                    Vec::new(),
                    Some(Stopped { step: t, reason }),
                    logs,
                );
            }
            return;
        }
        let phi = members
            .iter()
            .any(|m| m.reads)
            .then(|| features(current, previous, &cfg.metafeatures, t));
        // The members that go on, grouped by λ_t (bit for bit), in order of first choice.
        let mut groups: Vec<(f64, Vec<Member<'_, '_>>)> = Vec::new();
        for mut m in members {
            let seen = match (&phi, m.reads) {
                (Some(Ok(phi)), true) => Some(phi),
                (Some(Err(reason)), true) => {
                    let stopped = Stopped {
                        step: t,
                        reason: reason.clone(),
                    };
                    self.end(m, current, Vec::new(), Some(stopped), logs);
                    continue;
                }
                _ => None,
            };
            let lambda = m.chooser.choose(seen.unwrap_or(&UNREAD), t);
            if !(lambda.is_finite() && lambda > 0.0) {
                let stopped = Stopped {
                    step: t,
                    reason: format!("chooser returned lambda {lambda} at step {t}"),
                };
                self.end(m, current, Vec::new(), Some(stopped), logs);
                continue;
            }
            m.steps.push(StepLog {
                t,
                return_mean: j_t,
                return_var: var_t,
                lambda,
                kl: 0.0,
                surrogate_change: 0.0,
                halvings: 0,
                accepted: false,
                non_finite: false,
                phi: seen.map(|p| p.to_vec()).unwrap_or_default(),
                reward: 0.0,
            });
            match groups
                .iter_mut()
                .find(|(l, _)| l.to_bits() == lambda.to_bits())
            {
                Some((_, group)) => group.push(m),
                None => groups.push((lambda, vec![m])),
            }
        }
        if groups.is_empty() {
            return;
        }
        let direction = trpo::Direction::new(policy, current, &cfg.trpo);
        for (lambda, mut group) in groups {
            let (next_policy, report) = match &direction {
                Ok(d) => d.step(lambda),
                Err(report) => (policy.clone(), report.clone()),
            };
            let next = self.sample(&next_policy, t + 1);
            let reward = next.return_mean() - j_t;
            for m in &mut group {
                if let Some(s) = m.steps.last_mut() {
                    s.kl = report.kl;
                    s.surrogate_change = report.surrogate_change;
                    s.halvings = report.halvings;
                    s.accepted = report.accepted;
                    s.non_finite = report.non_finite;
                    s.reward = reward;
                }
            }
            self.grow(t + 1, &next_policy, &next, Some(current), group, logs);
        }
    }

    /// Ends `m`'s session on B_T = `last` (the batch of the step it stopped at, or of the last
    /// step), with φ_T and why it stopped, if it did.
    fn end(
        &self,
        m: Member<'_, '_>,
        last: &Batch,
        final_phi: Vec<f64>,
        stopped: Option<Stopped>,
        logs: &mut [Option<SessionLog>],
    ) {
        let steps = self.cfg.steps;
        let final_return_mean = last.return_mean();
        let final_return_var = last.return_var();
        let stopped = stopped.or_else(|| {
            (!(final_return_mean.is_finite() && final_return_var.is_finite())).then(|| Stopped {
                step: steps,
                reason: format!(
                    "non-finite return statistics of B_{steps}: mean {final_return_mean}, var {final_return_var}"
                ),
            })
        });
        logs[m.index] = Some(SessionLog {
            steps: m.steps,
            final_return_mean,
            final_return_var,
            final_phi,
            stopped,
        });
    }
}

/// Whether B_T's return statistics are finite (otherwise the session stops there and φ_T is
/// not computed).
fn final_stats_finite(b: &Batch) -> bool {
    b.return_mean().is_finite() && b.return_var().is_finite()
}

/// φ_t of `current` against `previous`, or why the session must stop: the estimator refused
/// the batches (malformed input) or produced a non-finite feature.
fn features(
    current: &Batch,
    previous: Option<&Batch>,
    cfg: &MetafeatureConfig,
    t: usize,
) -> Result<Features, String> {
    let phi = metafeatures::try_compute(current, previous, cfg)
        .map_err(|e| format!("metafeatures of B_{t}: {e}"))?;
    if all_finite(&phi) {
        Ok(phi)
    } else {
        Err(format!("non-finite metafeature in phi_{t}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_decays_geometrically() {
        let mut s = Schedule {
            lambda0: 0.5,
            kappa: 0.5,
        };
        let phi = [0.0; metafeatures::COUNT];
        assert_eq!(s.choose(&phi, 0), 0.5);
        assert_eq!(s.choose(&phi, 3), 0.0625);
    }

    fn log_with(steps: usize, final_phi: bool, stopped: bool) -> SessionLog {
        SessionLog {
            steps: (0..steps)
                .map(|t| StepLog {
                    t,
                    return_mean: t as f64,
                    return_var: 0.0,
                    lambda: 0.1,
                    kl: 0.0,
                    surrogate_change: 0.0,
                    halvings: 0,
                    accepted: true,
                    non_finite: false,
                    phi: vec![t as f64],
                    reward: 1.0,
                })
                .collect(),
            final_return_mean: steps as f64,
            final_return_var: 0.0,
            final_phi: if final_phi {
                vec![steps as f64]
            } else {
                vec![]
            },
            stopped: stopped.then(|| Stopped {
                step: steps,
                reason: "test".into(),
            }),
        }
    }

    #[test]
    fn transitions_chain_next_phi_and_mark_only_the_last() {
        let tr = log_with(3, true, false).transitions();
        assert_eq!(tr.len(), 3);
        assert_eq!(tr[0].next_phi, vec![1.0]);
        assert_eq!(tr[2].next_phi, vec![3.0]);
        assert_eq!(
            tr.iter().map(|x| x.last).collect::<Vec<_>>(),
            [false, false, true]
        );
        // Without φ_T the last step has no next state: it is dropped.
        let tr = log_with(3, false, false).transitions();
        assert_eq!(tr.len(), 2);
        assert!(tr[1].last);
        let tr = log_with(3, true, true).transitions();
        assert_eq!(tr.len(), 2);
        assert_eq!(log_with(3, true, false).curve(), vec![0.0, 1.0, 2.0, 3.0]);
    }
}
