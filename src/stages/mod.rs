//! The four stages of an experiment, each a pure function of (resolved spec, job
//! coordinates, inputs): [`collect`] (the meta-dataset), [`train`] (one FQI model per (H, ψ)),
//! [`validate`] (each model, and each fixed λ, drives xTRPO on validation tasks; the best
//! (H, ψ) is chosen) and [`test`](mod@test) (the chosen model against the baselines).
//!
//! Every stage runs the same [`crate::session`] loop; only the task distribution, the
//! architecture and the λ chooser differ. All randomness comes from `seed::derive` with named
//! coordinates (see [`crate::plan`] for the job coordinates):
//!
//! | stream | seed |
//! | ------ | ---- |
//! | collect session i (task, architecture, policy, rollout, λ) | `derive(master, [stage=collect, session=i])`, then `[stream=task|architecture|policy|rollout|lambda]` |
//! | train model (H, ψ) | `derive(master, [stage=train, horizon=H, min_split=ψ])` |
//! | validation task t | `derive(master, [stage=validate, task=t])` |
//! | validation run (policy, rollout) | `derive(master, [stage=validate, task, architecture, run])`, then `[stream=policy|rollout]`: common to every candidate |
//! | test run (task, policy, rollout) | `derive(master, [stage=test, architecture, run])`, then `[stream=task|policy|rollout]`: common to every method |
//! | a test method's own draws (random λ) | `derive(master, [stage=test, architecture, run, method])` |
//!
//! **Architecture Invariant:** stages know the spec and the lower rooms, never the store or
//! the file system; the engine feeds them inputs and stores what they return.

pub mod collect;
pub mod test;
pub mod train;
pub mod validate;

use crate::coords;
use crate::env::Env;
use crate::metafeatures::MetafeatureConfig;
use crate::policy::Policy;
use crate::rng::Rng;
use crate::seed;
use crate::session::SessionConfig;
use crate::spec::{ArchitectureSpec, ParamDist, Spec};

/// A task instance as named parameter values, in the distribution's (sorted) order.
pub type TaskValues = Vec<(String, f64)>;

/// The session settings of `spec` for sessions of `steps` updates.
pub fn session_config(spec: &Spec, steps: usize, final_features: bool) -> SessionConfig {
    SessionConfig {
        steps,
        trajectories: spec.inner.trajectories,
        horizon: spec.env.horizon,
        gamma: spec.env.gamma,
        trpo: spec.inner.to_trpo_config(),
        metafeatures: MetafeatureConfig {
            k: spec.meta.knn_k,
            sample_cap: spec.meta.sample_cap,
            // Not a spec field: a numerical guard of the estimators (their default).
            ..MetafeatureConfig::default()
        },
        final_features,
    }
}

/// The sub-stream `name` of a job or run seed: `derive(base, [("stream", name)])`.
pub fn stream(base: u64, name: &str) -> u64 {
    seed::derive(base, &coords![("stream", name)])
}

/// Draws a task from `dist` with the stream `seed` and builds the environment.
pub fn draw_task(
    spec: &Spec,
    dist: &[(String, ParamDist)],
    seed: u64,
) -> Result<(Env, TaskValues), String> {
    let mut rng = Rng::new(seed);
    let values = crate::spec::sample_task(dist, &mut rng);
    let params: Vec<(&str, f64)> = values.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let env = Env::new(spec.env.kind.to_env_kind(), &params)
        .map_err(|e| format!("cannot build task {}: {e}", describe_task(&values)))?;
    Ok((env, values))
}

/// `friction=0.1, putter_length=0.8` for messages.
pub fn describe_task(values: &[(String, f64)]) -> String {
    values
        .iter()
        .map(|(n, v)| format!("{n}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A fresh policy of `arch` for `env`, drawn from the stream `seed`.
pub fn init_policy(spec: &Spec, env: &Env, arch: &ArchitectureSpec, seed: u64) -> Policy {
    let mut rng = Rng::new(seed);
    let act_dim = env.act_dim();
    Policy::init(
        &arch.to_architecture(),
        &env.obs_scale(),
        act_dim,
        &vec![spec.policy.init_mean; act_dim],
        &vec![spec.policy.init_std; act_dim],
        &mut rng,
    )
}
