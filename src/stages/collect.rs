//! Stage 1, collect: the meta-dataset. Session i draws a task from the training distribution
//! p and an architecture from q, then learns with λ_t drawn from the λ range (uniform or
//! log-uniform), recording ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩ for every step (§4.2).

use crate::experiment::Experiment;
use crate::outcome::CollectRecord;
use crate::plan::{Collect, Job};
use crate::rng::Rng;
use crate::session;

use super::init_policy;

/// Runs the meta-dataset session of `job`.
pub fn session(x: &Experiment, job: &Job<Collect>) -> Result<CollectRecord, String> {
    let w = &job.work;
    let (env, task) = x.tasks.train.draw(&mut Rng::new(w.task_seed))?;
    let archs = &x.architectures.train;
    if archs.is_empty() {
        return Err("policy.train lists no architecture".to_string());
    }
    let a = x
        .architectures
        .sample_train(&mut Rng::new(w.architecture_seed));
    let arch = &archs[a.min(archs.len() - 1)].architecture;
    let policy = init_policy(&x.session, &env, arch, w.policy_seed);
    let mut chooser = x.lambda.chooser(w.lambda_seed);
    let cfg = x.session.config(x.dataset.steps, true);
    let log = session::run(&env, policy, &cfg, &mut chooser, w.rollout_seed);
    Ok(CollectRecord {
        session: w.session,
        task,
        architecture: arch.label(),
        log,
    })
}
