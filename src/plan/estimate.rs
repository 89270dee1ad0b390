//! An *estimate* of each stage's CPU and wall time on this machine class, from per-unit costs
//! measured on it (one thread, 2-core AVX-512 machine, December 2026):
//!
//! | unit | cost | measured by |
//! | --- | --- | --- |
//! | one sample × one policy parameter, rollout + xTRPO update (10 CG iterations) | [`SAMPLE_PARAM_S`] | `cargo bench --bench session`: Cartpole step, MLP(3,64) (8 706 parameters), 12 800 samples, 184 ms CPU |
//! | one sample, whatever the policy (environment step, returns, GAE, baseline fit), per environment | [`UnitCosts::sample_s`] | Minigolf: the session bench without φ (MLP(1,16), 15 steps × 1 280 samples, ≈ 10 ms CPU); Cartpole: the paper run's collect stage (1 000 sessions, 509 s CPU) less its φ and parameter terms |
//! | one metafeature vector φ_t at a sample cap of 1 000, per environment | [`UnitCosts::phi_s`] | the session bench: Minigolf 1.6 ms (with φ 34 ms, without ≈ 10 ms), Cartpole 11.5 ms |
//! | the `ksg` family's vector against the `knn` one | [`KSG_PHI_FACTOR`] | `cargo bench --bench metafeatures`: Cartpole-shaped pair, cap 1 000, 5.6 → 11.1 ms |
//! | one tree × row × log₂(rows) of an Extra Trees fit | [`TREE_ROW_S`] | `cargo bench --bench extra_trees`: 15 000 × 21, 50 trees, 418 ms |
//!
//! Sessions are costed at the plan's bound of full episodes (every trajectory runs to the
//! horizon); the per-sample costs are *effective* costs at that bound (Cartpole's were fitted
//! on its paper run, whose early episodes end well before the horizon). Wall time assumes the
//! stage's jobs spread over `threads` cores without loss. It is an estimate: the book's
//! paper-scale chapter compares it with measured runs.

use crate::env::{EnvDef, EnvKind};
use crate::experiment::{Candidate, Experiment, FqiCandidate, Method};
use crate::metafeatures::Estimator;
use crate::policy::Architecture;

use super::{Collect, Estimate, Test, Train, Validate};

/// CPU seconds per sample and policy parameter of one session step (rollout + update).
pub const SAMPLE_PARAM_S: f64 = 1.65e-9;

/// The per-environment unit costs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitCosts {
    /// CPU seconds per sample of one session step at the full-episode bound, independent of
    /// the policy.
    pub sample_s: f64,
    /// CPU seconds of one metafeature vector at a sample cap of 1 000 (scaled by cap·log₂ cap
    /// for other caps).
    pub phi_s: f64,
}

/// The unit costs of an environment: a built-in kind's (see the module doc for where each
/// comes from); a model's are those of the built-in kind of its name (the paper's three as
/// model files), else Cartpole's, the most expensive measured, with the per-sample cost
/// times [`MODEL_SAMPLE_FACTOR`] (the interpreted step).
pub fn unit_costs(env: &EnvDef) -> UnitCosts {
    let kind = match env {
        EnvDef::Builtin(k) => *k,
        EnvDef::Model(m) => {
            let c = kind_costs(EnvKind::Cartpole);
            let twin = EnvKind::from_name(&m.name).ok();
            return UnitCosts {
                sample_s: twin.map_or(c.sample_s, |k| kind_costs(k).sample_s) * MODEL_SAMPLE_FACTOR,
                phi_s: twin.map_or(c.phi_s, |k| kind_costs(k).phi_s),
            };
        }
    };
    kind_costs(kind)
}

/// How much more a model's sample costs than its built-in twin's: `cargo bench --bench
/// env_model` (1 thread, this 2-core AMD EPYC, December 2026) adds ≈ 0.48 µs per Cartpole and
/// ≈ 0.47 µs per Minigolf sample to the rollout, against the 0.9 and 0.45 µs per sample of
/// [`UnitCosts::sample_s`] (rollout, returns, GAE, baseline): about 1.5× and 2×.
pub const MODEL_SAMPLE_FACTOR: f64 = 1.75;

fn kind_costs(kind: EnvKind) -> UnitCosts {
    match kind {
        // One-step episodes of 8 samples: Minigolf's per-sample cost, φ on a handful of points.
        EnvKind::Elikoeidis => UnitCosts {
            sample_s: 4.5e-7,
            phi_s: 1.0e-4,
        },
        EnvKind::Minigolf => UnitCosts {
            sample_s: 4.5e-7,
            phi_s: 1.6e-3,
        },
        EnvKind::Cartpole => UnitCosts {
            sample_s: 9.0e-7,
            phi_s: 1.15e-2,
        },
    }
}

/// How much a `meta.estimator = "ksg"` metafeature vector costs against the `knn` one that
/// [`UnitCosts::phi_s`] measured: `cargo bench --bench metafeatures`, the Cartpole-shaped pair at
/// the paper cap of 1 000, one thread (idle 2-core AVX-512 AMD EPYC, December 2026, after the
/// rank counts and the four-lane leaf scans, which sped both families up): knn 5.6 ms, ksg
/// 11.1 ms of CPU per vector (before them 6.4 and 13.1). Cartpole's s' | s, a joint is
/// 9-dimensional once normalised, so its searches, not the counts, set this ratio.
pub const KSG_PHI_FACTOR: f64 = 2.0;

/// CPU seconds per tree, row and log₂(rows) of an Extra Trees fit.
pub const TREE_ROW_S: f64 = 4.0e-8;

/// The estimate of one stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTime {
    /// Estimated CPU seconds.
    pub cpu_s: f64,
    /// Estimated wall seconds on `threads` cores.
    pub wall_s: f64,
}

/// Parameters of a Gaussian MLP policy of `arch`: every layer's weights and biases, plus one
/// log standard deviation per action dimension.
pub fn policy_params(arch: &Architecture, obs_dim: usize, act_dim: usize) -> usize {
    let mut n = 0;
    let mut inputs = obs_dim;
    for &width in arch.hidden.iter().chain(std::iter::once(&act_dim)) {
        n += inputs * width + width;
        inputs = width;
    }
    n + act_dim
}

/// CPU seconds of one session of `steps` updates with a policy of `params` parameters,
/// computing φ at every step when `phi`.
fn session_s(x: &Experiment, params: usize, steps: usize, phi: bool) -> f64 {
    let unit = unit_costs(&x.env);
    let samples = (x.session.trajectories * x.session.horizon) as f64;
    let step = samples * (unit.sample_s + SAMPLE_PARAM_S * params as f64);
    let cap = x
        .session
        .metafeatures
        .sample_cap
        .min(samples as usize)
        .max(2) as f64;
    let phi_step = if phi {
        let family = match x.session.metafeatures.estimator {
            Estimator::Knn => 1.0,
            Estimator::Ksg => KSG_PHI_FACTOR,
        };
        family * unit.phi_s * (cap * cap.log2()) / (1000.0 * 1000f64.log2())
    } else {
        0.0
    };
    steps as f64 * (step + phi_step) + samples * unit.sample_s
}

/// The work a run may start without `--yes`: one CPU-hour of this machine class, estimated by
/// [`stage_times`] over every kind of work (environment steps, TRPO updates, metafeatures,
/// forests × trees × rows). The Elikoeidis and Minigolf paper runs (seconds, ≈ 20 CPU-minutes)
/// stay below it; the Cartpole paper run (≈ 1.5 CPU-hours, 50 minutes on 2 cores) asks first,
/// and so does a mistyped `--set dataset.sessions=200000`.
pub const BUDGET_CPU_S: f64 = 3600.0;

/// The estimated CPU seconds of the whole plan.
pub fn total_cpu_s(counts: &Counts) -> f64 {
    counts.cpu_s.iter().sum()
}

/// The estimated CPU seconds of one job: what the plan's estimate sums and what progress
/// weighs each job by (so that an ETA counts work, not jobs).
pub trait JobCost {
    /// Estimated CPU seconds of this job of experiment `x`.
    fn cost_s(&self, x: &Experiment) -> f64;
}

/// Parameters of an architecture of experiment `x`'s environment.
fn params_of(x: &Experiment, a: &Architecture) -> usize {
    policy_params(a, x.env.obs_dim(), x.env.act_dim())
}

/// A meta-dataset session with φ at every step, costed at q's expected policy size (the
/// architecture is drawn when the job runs).
fn collect_s(x: &Experiment) -> f64 {
    let train = &x.architectures.train;
    let total_w: f64 = train.iter().map(|w| w.weight).sum();
    let mean_params: f64 = train
        .iter()
        .map(|w| w.weight / total_w * params_of(x, &w.architecture) as f64)
        .sum();
    session_s(x, mean_params.round() as usize, x.dataset.steps, true)
}

/// H forests of the candidate's trees on the replicate's tuples.
fn train_s(x: &Experiment, c: &FqiCandidate) -> f64 {
    let rows = (x.dataset.sessions * x.dataset.steps).max(2) as f64;
    c.horizon as f64 * x.fqi.trees as f64 * rows * rows.log2() * TREE_ROW_S
}

/// A validation session on validation architecture `a`: φ for a model candidate, none for a
/// fixed λ.
fn validate_s(x: &Experiment, a: usize, model: bool) -> f64 {
    let arch = &x.architectures.validation[a];
    session_s(x, params_of(x, arch), x.validation.steps, model)
}

/// A test session on test architecture `a`: φ only for the meta-model.
fn test_s(x: &Experiment, a: usize, method: &Method) -> f64 {
    let arch = &x.architectures.test[a].architecture;
    session_s(x, params_of(x, arch), x.test.steps, *method == Method::Meta)
}

impl JobCost for Collect {
    fn cost_s(&self, x: &Experiment) -> f64 {
        collect_s(x)
    }
}

impl JobCost for Train {
    fn cost_s(&self, x: &Experiment) -> f64 {
        train_s(x, &self.candidate)
    }
}

impl JobCost for Validate {
    fn cost_s(&self, x: &Experiment) -> f64 {
        validate_s(
            x,
            self.architecture,
            matches!(self.candidate, Candidate::Model { .. }),
        )
    }
}

impl JobCost for Test {
    fn cost_s(&self, x: &Experiment) -> f64 {
        test_s(x, self.architecture, &self.method)
    }
}

/// A plan's sizes without its jobs: per stage (collect, train, validate, test) the job count,
/// the work and the estimated CPU seconds, computed from the experiment's counts in time and
/// memory independent of them (so a plan of millions of jobs is costed, and refused, before
/// any job exists). [`build`](super::build) makes exactly these jobs; a test checks both
/// agree on every spec.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Counts {
    pub jobs: [u64; 4],
    pub work: [Estimate; 4],
    pub cpu_s: [f64; 4],
}

impl Counts {
    /// Total jobs.
    pub fn job_count(&self) -> u64 {
        self.jobs.iter().fold(0u64, |a, &n| a.saturating_add(n))
    }

    /// The work of every stage added up.
    pub fn total(&self) -> Estimate {
        let mut t = Estimate::default();
        for e in &self.work {
            t.env_steps = t.env_steps.saturating_add(e.env_steps);
            t.trpo_updates = t.trpo_updates.saturating_add(e.trpo_updates);
            t.forests = t.forests.saturating_add(e.forests);
        }
        t
    }
}

/// The [`Counts`] of `x`'s plan: each stage's jobs as the product of the counts that make
/// them (replicates, sessions, the FQI grid, candidates × tasks × architectures × runs,
/// test architectures × runs × methods), each kind of job costed once and multiplied.
pub fn counts(x: &Experiment) -> Counts {
    let n = |v: usize| v as u64;
    let mul = |a: u64, b: u64| a.saturating_mul(b);
    let r = n(x.replicates.max(1));
    let models = n(x.fqi.candidates.len());
    let fixed = n(x.test.fixed.len());
    let metas = n(x
        .test
        .methods
        .iter()
        .filter(|m| **m == Method::Meta)
        .count());
    let val_archs = n(x.architectures.validation.len());
    let test_archs = n(x.architectures.test.len());
    let val_runs = mul(n(x.validation.tasks), n(x.validation.runs));
    let runs = n(x.test.runs);
    let jobs = [
        mul(r, n(x.dataset.sessions)),
        mul(r, models),
        mul(mul(r, models + fixed), mul(val_runs, val_archs)),
        mul(mul(test_archs, runs), n(x.test.methods.len()))
            .saturating_add(mul(mul(r - 1, metas), mul(test_archs, runs))),
    ];
    let per_val_runs = r as f64 * val_runs as f64;
    let validate: f64 = (0..x.architectures.validation.len())
        .map(|a| models as f64 * validate_s(x, a, true) + fixed as f64 * validate_s(x, a, false))
        .sum();
    let test: f64 = (0..x.architectures.test.len())
        .map(|a| {
            let all: f64 = x.test.methods.iter().map(|m| test_s(x, a, m)).sum();
            all + (r - 1) as f64 * metas as f64 * test_s(x, a, &Method::Meta)
        })
        .sum();
    let cpu_s = [
        jobs[0] as f64 * collect_s(x),
        r as f64 * x.fqi.candidates.iter().map(|c| train_s(x, c)).sum::<f64>(),
        per_val_runs * validate,
        runs as f64 * test,
    ];
    let forests = mul(r, x.fqi.candidates.iter().map(|c| n(c.horizon)).sum());
    Counts {
        jobs,
        work: [
            session_work(x, jobs[0], x.dataset.steps),
            Estimate {
                forests,
                ..Estimate::default()
            },
            session_work(x, jobs[2], x.validation.steps),
            session_work(x, jobs[3], x.test.steps),
        ],
        cpu_s,
    }
}

/// Episode steps of `jobs` sessions, at most: (steps + 1) batches of N trajectories of T
/// steps each, and their updates.
fn session_work(x: &Experiment, jobs: u64, steps: usize) -> Estimate {
    let per = (steps as u64 + 1)
        .saturating_mul(x.session.trajectories as u64)
        .saturating_mul(x.session.horizon as u64);
    Estimate {
        env_steps: jobs.saturating_mul(per),
        trpo_updates: jobs.saturating_mul(steps as u64),
        forests: 0,
    }
}

/// The estimated CPU and wall time of each stage (collect, train, validate, test) of a plan
/// of these [`Counts`] on `threads` cores.
pub fn stage_times(counts: &Counts, threads: usize) -> [StageTime; 4] {
    let threads = threads.max(1) as f64;
    counts.cpu_s.map(|cpu_s| StageTime {
        cpu_s,
        wall_s: cpu_s / threads,
    })
}

/// `42 s`, `3.2 min`, `1 h 05 min`: a duration in seconds as the plan, the progress lines
/// and the Slurm script print it.
pub fn human_duration(s: f64) -> String {
    if s >= 3600.0 {
        let m = (s / 60.0).round() as u64;
        format!("{} h {:02} min", m / 60, m % 60)
    } else if s >= 120.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.0} s", s.max(0.0))
    }
}
