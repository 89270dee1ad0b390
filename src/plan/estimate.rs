//! An *estimate* of each stage's CPU and wall time on this machine class, from per-unit costs
//! measured on it (one thread, 2-core AVX-512 machine, December 2026):
//!
//! | unit | cost | measured by |
//! | --- | --- | --- |
//! | one sample × one policy parameter, rollout + xTRPO update (10 CG iterations) | [`SAMPLE_PARAM_S`] | `cargo bench --bench session`: Cartpole step, MLP(3,64) (8 706 parameters), 12 800 samples, 184 ms CPU |
//! | one sample, whatever the policy (environment step, returns, GAE, baseline fit), per environment | [`UnitCosts::sample_s`] | Minigolf: the session bench without φ (MLP(1,16), 15 steps × 1 280 samples, ≈ 10 ms CPU); Cartpole: the paper run's collect stage (1 000 sessions, 509 s CPU) less its φ and parameter terms |
//! | one metafeature vector φ_t at a sample cap of 1 000, per environment | [`UnitCosts::phi_s`] | the session bench: Minigolf 1.6 ms (with φ 34 ms, without ≈ 10 ms), Cartpole 11.5 ms |
//! | one tree × row × log₂(rows) of an Extra Trees fit | [`TREE_ROW_S`] | `cargo bench --bench extra_trees`: 15 000 × 21, 50 trees, 418 ms |
//!
//! Sessions are costed at the plan's bound of full episodes (every trajectory runs to the
//! horizon); the per-sample costs are *effective* costs at that bound (Cartpole's were fitted
//! on its paper run, whose early episodes end well before the horizon). Wall time assumes the
//! stage's jobs spread over `threads` cores without loss. It is an estimate: the book's
//! paper-scale chapter compares it with measured runs.

use crate::env::{EnvDef, EnvKind};
use crate::experiment::{Candidate, Experiment, Method};
use crate::policy::Architecture;

use super::{Collect, Job, Plan, Test, Train, Validate};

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
        unit.phi_s * (cap * cap.log2()) / (1000.0 * 1000f64.log2())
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
pub fn total_cpu_s(plan: &Plan) -> f64 {
    stage_times(plan, 1).iter().map(|t| t.cpu_s).sum()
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

impl JobCost for Collect {
    /// A meta-dataset session with φ at every step, costed at q's expected policy size (the
    /// architecture is drawn when the job runs).
    fn cost_s(&self, x: &Experiment) -> f64 {
        let train = &x.architectures.train;
        let total_w: f64 = train.iter().map(|w| w.weight).sum();
        let mean_params: f64 = train
            .iter()
            .map(|w| w.weight / total_w * params_of(x, &w.architecture) as f64)
            .sum();
        session_s(x, mean_params.round() as usize, x.dataset.steps, true)
    }
}

impl JobCost for Train {
    /// H forests of the candidate's trees on the replicate's tuples.
    fn cost_s(&self, x: &Experiment) -> f64 {
        let rows = (x.dataset.sessions * x.dataset.steps).max(2) as f64;
        self.candidate.horizon as f64 * x.fqi.trees as f64 * rows * rows.log2() * TREE_ROW_S
    }
}

impl JobCost for Validate {
    /// A validation session: φ for a model candidate, none for a fixed λ.
    fn cost_s(&self, x: &Experiment) -> f64 {
        let a = &x.architectures.validation[self.architecture];
        let phi = matches!(self.candidate, Candidate::Model { .. });
        session_s(x, params_of(x, a), x.validation.steps, phi)
    }
}

impl JobCost for Test {
    /// A test session: φ only for the meta-model.
    fn cost_s(&self, x: &Experiment) -> f64 {
        let a = &x.architectures.test[self.architecture].architecture;
        session_s(
            x,
            params_of(x, a),
            x.test.steps,
            self.method == Method::Meta,
        )
    }
}

/// The estimated CPU seconds of `jobs`.
fn jobs_cpu_s<W: JobCost>(x: &Experiment, jobs: &[Job<W>]) -> f64 {
    jobs.iter().map(|j| j.work.cost_s(x)).sum()
}

/// The estimated CPU and wall time of each stage of `plan` (collect, train, validate, test):
/// the sum of its jobs' [`JobCost`]s.
pub fn stage_times(plan: &Plan, threads: usize) -> [StageTime; 4] {
    let x = &plan.experiment;
    let cpu = [
        jobs_cpu_s(x, &plan.collect.jobs),
        jobs_cpu_s(x, &plan.train.jobs),
        jobs_cpu_s(x, &plan.validate.jobs),
        jobs_cpu_s(x, &plan.test.jobs),
    ];
    let threads = threads.max(1) as f64;
    cpu.map(|cpu_s| StageTime {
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
