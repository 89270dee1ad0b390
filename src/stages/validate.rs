//! Stage 3, validate: each FQI model of the grid, and each fixed λ of the baselines, drives
//! xTRPO on validation tasks × validation architectures × runs. Every candidate of a
//! validation run (task, architecture, run) starts from the same task, initial policy and
//! rollout noise, so that the comparison is paired. Scoring and the choice of the model are
//! queries on the records ([`crate::outcome::queries`]).

use crate::experiment::{Candidate, Experiment};
use crate::fqi::FqiModel;
use crate::outcome::ValidationRecord;
use crate::plan::{Job, Validate};
use crate::rng::Rng;
use crate::session::{self, Fixed, Meta};

use super::init_policy;

/// Runs the validation session of `job`. `model` must be the candidate's fitted model for
/// [`Candidate::Model`].
pub fn session(
    x: &Experiment,
    job: &Job<Validate>,
    model: Option<&FqiModel>,
) -> Result<ValidationRecord, String> {
    let w = &job.work;
    let arch = x
        .architectures
        .validation
        .get(w.architecture)
        .ok_or_else(|| format!("no validation architecture number {}", w.architecture))?;
    let (env, task_values) = x.tasks.validation.draw(&mut Rng::new(w.task_seed))?;
    let policy = init_policy(&x.session, &env, arch, w.policy_seed);
    let cfg = x.session.config(x.validation.steps, false);
    let log = match w.candidate {
        Candidate::Model { index, .. } => {
            let model = model
                .ok_or_else(|| format!("validation of model {index} needs its fitted model"))?;
            let inputs = (!x.fqi.sees_all()).then_some(x.fqi.inputs.as_slice());
            session::run(&env, policy, &cfg, &mut Meta(model, inputs), w.rollout_seed)
        }
        Candidate::Fixed(l) => session::run(&env, policy, &cfg, &mut Fixed(l), w.rollout_seed),
    };
    Ok(ValidationRecord {
        candidate: w.candidate,
        task: w.task,
        task_values,
        architecture: arch.label(),
        run: w.run,
        log,
    })
}
