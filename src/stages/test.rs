//! Stage 4, test: for each test architecture (seen in training or not) and each run, the
//! chosen meta-model, every fixed λ, random λ and every schedule learn from the same task,
//! initial policy and rollout noise (common random numbers: those streams are derived from
//! (architecture, run), never from the method), so that per-run differences are the methods'.

use crate::experiment::{Experiment, Method};
use crate::fqi::FqiModel;
use crate::outcome::TestRecord;
use crate::plan::{Job, Test};
use crate::rng::Rng;
use crate::session::{self, Chooser, Fixed, Meta, Schedule};

use super::init_policy;

/// Runs the test session of `job`. `model` (the chosen FQI model) is needed for
/// [`Method::Meta`] only.
pub fn session(
    x: &Experiment,
    job: &Job<Test>,
    model: Option<&FqiModel>,
) -> Result<TestRecord, String> {
    let w = &job.work;
    let arch = x
        .architectures
        .test
        .get(w.architecture)
        .ok_or_else(|| format!("no test architecture number {}", w.architecture))?;
    let arch = &arch.architecture;
    let (env, task) = x.tasks.test.draw(&mut Rng::new(w.task_seed))?;
    let policy = init_policy(&x.session, &env, arch, w.policy_seed);
    let mut meta;
    let mut fixed;
    let mut random;
    let mut schedule;
    let chooser: &mut dyn Chooser = match &w.method {
        Method::Meta => {
            let inputs = (!x.fqi.sees_all()).then_some(x.fqi.inputs.as_slice());
            meta = Meta(
                model.ok_or("the meta method needs the chosen FQI model")?,
                inputs,
            );
            &mut meta
        }
        Method::Fixed(l) => {
            fixed = Fixed(*l);
            &mut fixed
        }
        Method::Random => {
            random = x.lambda.chooser(w.method_seed);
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
    let cfg = x.session.config(x.test.steps, false);
    let log = session::run(&env, policy, &cfg, chooser, w.rollout_seed);
    Ok(TestRecord {
        architecture: arch.label(),
        run: w.run,
        method: w.method.clone(),
        task,
        log,
    })
}
