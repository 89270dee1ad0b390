//! N trajectories of a policy in a task → a [`Batch`]. Owner: inner-RL issue. (Stub.)

use crate::batch::Batch;
use crate::env::Env;
use crate::policy::Policy;
use crate::rng::Rng;

/// Runs `trajectories` episodes of at most `horizon` steps in lockstep.
pub fn rollout(
    _env: &Env,
    _policy: &Policy,
    _trajectories: usize,
    _horizon: usize,
    _gamma: f64,
    _rng: &mut Rng,
) -> Batch {
    todo!()
}
