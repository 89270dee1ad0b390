//! Stage 1, collect: the meta-dataset. Session i draws a task from the training distribution
//! p and an architecture from q, then learns with λ_t ~ U(λ range) (uniform or log-uniform as
//! the spec says), recording ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩ for every step (§4.2).

use serde::{Deserialize, Serialize};

use crate::coords;
use crate::fqi::Transition;
use crate::rng::Rng;
use crate::seed;
use crate::session::{self, SessionLog, Uniform};
use crate::spec::Spec;

use super::{draw_task, init_policy, session_config, stream, TaskValues};

/// The artifact of one collect job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CollectRecord {
    /// Session index i.
    pub session: usize,
    /// The task drawn from `env.task`.
    pub task: TaskValues,
    /// Label of the architecture drawn from q.
    pub architecture: String,
    /// The session, φ_T included (the last tuple's next state).
    pub log: SessionLog,
}

impl CollectRecord {
    /// The session's meta-transitions in step order.
    pub fn transitions(&self) -> Vec<Transition> {
        self.log.transitions()
    }
}

/// Runs meta-dataset session `index` of `spec`.
pub fn session(spec: &Spec, index: usize) -> Result<CollectRecord, String> {
    let base = seed::derive(
        spec.seed,
        &coords![("stage", "collect"), ("session", index)],
    );
    let (env, task) = draw_task(spec, &spec.env.training_task(), stream(base, "task"))?;
    let archs = spec.policy.training_architectures();
    if archs.is_empty() {
        return Err("policy.train lists no architecture".to_string());
    }
    let a = spec
        .policy
        .sample_training_index(&mut Rng::new(stream(base, "architecture")));
    let arch = &archs[a.min(archs.len() - 1)];
    let policy = init_policy(spec, &env, arch, stream(base, "policy"));
    let mut chooser = Uniform {
        min: spec.meta.lambda_min(),
        max: spec.meta.lambda_max(),
        log: spec.meta.log_sampling(),
        rng: Rng::new(stream(base, "lambda")),
    };
    let cfg = session_config(spec, spec.dataset.steps, true);
    let log = session::run(&env, policy, &cfg, &mut chooser, stream(base, "rollout"));
    Ok(CollectRecord {
        session: index,
        task,
        architecture: arch.label(),
        log,
    })
}
