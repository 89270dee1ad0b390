//! The four stages of an experiment, each a pure function of (experiment, job, inputs):
//! [`collect`] (the meta-dataset), [`train`] (one FQI model per (H, ψ)), [`validate`] (each
//! model, and each fixed λ, drives xTRPO on validation tasks) and [`test`](mod@test) (the
//! chosen model against the baselines). The choice of the model from the validation scores is
//! a query on the records ([`crate::outcome::queries::summarize`]).
//!
//! Every stage runs the same [`crate::session`] loop; only the task distribution, the
//! architecture and the λ chooser differ. Every random stream comes with the job: the plan
//! derives them (see [`crate::plan`]), stages never do.
//!
//! **Architecture Invariant:** stages know the experiment, the plan's job types and the lower
//! rooms, never the spec, the store or the file system; the engine feeds them inputs and
//! stores what they return.

pub mod collect;
pub mod test;
pub mod train;
pub mod validate;

use crate::env::Env;
use crate::experiment::SessionSettings;
use crate::policy::{Architecture, Policy};
use crate::rng::Rng;

/// A fresh policy of `arch` for `env`, drawn from the stream `seed`.
pub fn init_policy(s: &SessionSettings, env: &Env, arch: &Architecture, seed: u64) -> Policy {
    let mut rng = Rng::new(seed);
    let act_dim = env.act_dim();
    Policy::init(
        arch,
        &env.obs_scale(),
        act_dim,
        &vec![s.init_mean; act_dim],
        &vec![s.init_std; act_dim],
        &mut rng,
    )
}
