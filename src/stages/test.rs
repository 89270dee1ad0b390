//! Stage 4, test: for each test architecture (seen in training or not) and each run, the
//! chosen meta-model, every fixed λ, random λ and every schedule learn from the same task,
//! initial policy and rollout noise (common random numbers: those streams are derived from
//! (architecture, run), never from the method), so that per-run differences are the methods'.

use serde::{Deserialize, Serialize};

use crate::fqi::FqiModel;
use crate::plan::{self, Method};
use crate::rng::Rng;
use crate::session::{self, Chooser, Fixed, Meta, Schedule, SessionLog, Uniform};
use crate::spec::Spec;

use super::{draw_task, init_policy, session_config, stream, TaskValues};

/// The artifact of one test job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestRecord {
    /// Architecture label.
    pub architecture: String,
    /// Run index.
    pub run: usize,
    /// Method label (`meta`, `fixed:0.01`, `random`, `schedule:1x0.9`).
    pub method: String,
    /// The run's task.
    pub task: TaskValues,
    /// The session.
    pub log: SessionLog,
}

/// Runs test method `method` on run `run` of test architecture number `architecture`.
/// `model` (the chosen FQI model) is needed for [`Method::Meta`] only.
pub fn session(
    spec: &Spec,
    architecture: usize,
    run: usize,
    method: &Method,
    model: Option<&FqiModel>,
) -> Result<TestRecord, String> {
    let arch = spec
        .policy
        .test
        .get(architecture)
        .ok_or_else(|| format!("no test architecture number {architecture}"))?;
    let label = arch.label();
    let run_seed = plan::test_run_seed(spec, &label, run);
    let (env, task) = draw_task(spec, &spec.env.test_task(), stream(run_seed, "task"))?;
    let policy = init_policy(spec, &env, arch, stream(run_seed, "policy"));
    let method_seed = crate::seed::derive(
        spec.seed,
        &crate::coords![
            ("stage", "test"),
            ("architecture", label.as_str()),
            ("run", run),
            ("method", method.label().as_str())
        ],
    );
    let mut meta_chooser;
    let mut fixed;
    let mut random;
    let mut schedule;
    let chooser: &mut dyn Chooser = match method {
        Method::Meta => {
            let m = model.ok_or("the meta method needs the chosen FQI model")?;
            meta_chooser = Meta(m);
            &mut meta_chooser
        }
        Method::Fixed(l) => {
            fixed = Fixed(*l);
            &mut fixed
        }
        Method::Random => {
            random = Uniform {
                min: spec.meta.lambda_min(),
                max: spec.meta.lambda_max(),
                log: spec.meta.log_sampling(),
                rng: Rng::new(method_seed),
            };
            &mut random
        }
        Method::Schedule { lambda0, kappa } => {
            schedule = Schedule {
                lambda0: *lambda0,
                kappa: *kappa,
            };
            &mut schedule
        }
    };
    let cfg = session_config(spec, spec.test.steps, false);
    let log = session::run(&env, policy, &cfg, chooser, stream(run_seed, "rollout"));
    Ok(TestRecord {
        architecture: label,
        run,
        method: method.label(),
        task,
        log,
    })
}
