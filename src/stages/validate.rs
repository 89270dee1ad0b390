//! Stage 3, validate: each FQI model of the grid, and each fixed λ of the baselines, drives
//! xTRPO on validation tasks × validation architectures × runs. Every candidate of a
//! validation run (task, architecture, run) starts from the same task, initial policy and
//! rollout noise, so that the comparison is paired; the candidates of one run are computed
//! together ([`session::run_many`]: their sessions share every batch until their λ differ),
//! each with the bits of its session alone. Scoring and the choice of the model are queries
//! on the records ([`crate::outcome::queries`]).

use crate::experiment::{Candidate, Experiment};
use crate::fqi::FqiModel;
use crate::outcome::ValidationRecord;
use crate::plan::{Job, Validate};
use crate::rng::Rng;
use crate::session::{self, Chooser, Fixed, Meta};

use super::init_policy;

/// Runs the validation sessions of `jobs`, which must be candidates of one validation run
/// (the same replicate, task, architecture and run, hence the same streams), together: one
/// record per job, in order. `models[i]` must be job i's fitted model for
/// [`Candidate::Model`].
pub fn sessions(
    x: &Experiment,
    jobs: &[&Job<Validate>],
    models: &[Option<&FqiModel>],
) -> Vec<Result<ValidationRecord, String>> {
    let Some(first) = jobs.first() else {
        return Vec::new();
    };
    let w = &first.work;
    let same_run = |j: &&Job<Validate>| {
        let v = &j.work;
        (v.task_seed, v.policy_seed, v.rollout_seed, v.architecture)
            == (w.task_seed, w.policy_seed, w.rollout_seed, w.architecture)
    };
    if !jobs.iter().all(same_run) {
        let message = "validation jobs of different runs cannot run together".to_string();
        return jobs.iter().map(|_| Err(message.clone())).collect();
    }
    let all = |message: String| jobs.iter().map(|_| Err(message.clone())).collect();
    let Some(arch) = x.architectures.validation.get(w.architecture) else {
        return all(format!(
            "no validation architecture number {}",
            w.architecture
        ));
    };
    let (env, task_values) = match x.tasks.validation.draw(&mut Rng::new(w.task_seed)) {
        Ok(drawn) => drawn,
        Err(message) => return all(message),
    };
    let policy = init_policy(&x.session, &env, arch, w.policy_seed);
    let cfg = x.session.config(x.validation.steps, false);
    let inputs = (!x.fqi.sees_all()).then_some(x.fqi.inputs.as_slice());
    // The jobs that can run, with their choosers; the others fail on their own.
    let mut out: Vec<Option<Result<ValidationRecord, String>>> = Vec::with_capacity(jobs.len());
    let mut choosers: Vec<Box<dyn Chooser + '_>> = Vec::new();
    let mut running = Vec::new();
    for (i, job) in jobs.iter().enumerate() {
        match (job.work.candidate, models.get(i).copied().flatten()) {
            (Candidate::Model { .. }, Some(model)) => choosers.push(Box::new(Meta(model, inputs))),
            (Candidate::Model { index, .. }, None) => {
                out.push(Some(Err(format!(
                    "validation of model {index} needs its fitted model"
                ))));
                continue;
            }
            (Candidate::Fixed(l), _) => choosers.push(Box::new(Fixed(l))),
        }
        out.push(None);
        running.push(i);
    }
    let mut refs: Vec<&mut dyn Chooser> = choosers
        .iter_mut()
        .map(|c| c.as_mut() as &mut dyn Chooser)
        .collect();
    let logs = session::run_many(&env, policy, &cfg, &mut refs, w.rollout_seed);
    for (i, log) in running.into_iter().zip(logs) {
        let job = jobs[i];
        out[i] = Some(Ok(ValidationRecord {
            candidate: job.work.candidate,
            task: job.work.task,
            task_values: task_values.clone(),
            architecture: arch.label(),
            run: job.work.run,
            log,
        }));
    }
    out.into_iter()
        .map(|r| r.unwrap_or_else(|| Err("no session was run".to_string())))
        .collect()
}
