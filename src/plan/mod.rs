//! Experiment → plan: the stages, their typed jobs, each job's seeds and cache key, and an
//! estimate of the work.
//!
//! **Jobs.** Every job is one learning session or one model fit:
//!
//! | stage      | one job per                                              | coordinates |
//! | ---------- | -------------------------------------------------------- | ----------- |
//! | `collect`  | meta-dataset session i                                   | `stage, session` |
//! | `train`    | (H, ψ) of the FQI grid                                   | `stage, horizon, min_split` |
//! | `validate` | (candidate, validation task, architecture, run); candidates are every FQI model and every fixed λ of the test's baselines (so the best fixed λ "on validation" is chosen like the model) | `stage, method, task, architecture, run` |
//! | `test`     | (test architecture, run, method)                          | `stage, architecture, run, method` |
//!
//! **Replicates.** With `replicates = R`, collect, train and validate repeat R times, and the
//! test stage adds each further replicate's `meta` sessions: replicate r > 0 inserts
//! `replicate=r` after `stage` in every coordinate list (and in the validation task and run
//! seeds), so its streams are its own; replicate 0 keeps the coordinates of an unreplicated
//! run, so its seeds, identities and artifacts are the same (adding replicates recomputes
//! nothing). The test runs' streams carry no replicate: every replicate's meta-model meets the
//! same tasks, initial policies and rollout noise as the baselines (common random numbers),
//! and the baselines' sessions, which do not depend on any model, run once for all.
//!
//! One session per job keeps jobs small and evenly sized (good for resume) and lets a new
//! method or a new run add jobs without touching the others. The candidates of one
//! validation run form one *unit* ([`JobId::unit`]): they are computed together, as a tree of
//! their λ prefixes ([`crate::session::run_many`]), and `--shard` splits a stage by units;
//! every other job is a unit of its own. A job's artifact and key do not depend on its unit.
//!
//! **Seeds.** A job's seed is `seed::derive(master, coordinates)`. Every stream a stage draws
//! from is computed here and carried by the job's work ([`Collect`], [`Validate`], [`Test`]):
//! stages never derive seeds. The streams that must be *common* to several jobs (the task,
//! initial policy and rollout noise of a test run, shared by all its methods; a validation
//! run's, shared by all its candidates) are derived from the coordinates without the method:
//!
//! | stream | seed |
//! | ------ | ---- |
//! | collect session i | job seed `derive(master, [stage=collect, session=i])`, then `[stream=task|architecture|policy|rollout|lambda]` |
//! | train model (H, ψ) | job seed `derive(master, [stage=train, horizon=H, min_split=ψ])` |
//! | validation task t | `derive(master, [stage=validate, task=t])` |
//! | validation run (policy, rollout) | `derive(master, [stage=validate, task, architecture, run])`, then `[stream=policy|rollout]` |
//! | test run (task, policy, rollout) | `derive(master, [stage=test, architecture, run])`, then `[stream=task|policy|rollout]` |
//! | a test method's own draws (random λ) | job seed `derive(master, [stage=test, architecture, run, method])` |
//!
//! **Identities and keys.** See `keys.rs`: a job's identity hashes the stage, the coordinates,
//! exactly the fragment of the experiment the job reads, and the identities of its inputs; its
//! cache key is the identity under this trmeta version.

pub mod estimate;
mod keys;
pub mod memory;
mod render;

use std::sync::Arc;

use serde::Serialize;

pub use render::render;

use crate::experiment::{Candidate, Experiment, FqiCandidate, Method};
use crate::seed::{self, stream, Coord};
use crate::store::Key;

/// trmeta's version: part of every cache key.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The four stages, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    Collect,
    Train,
    Validate,
    Test,
}

impl Stage {
    /// All stages in order.
    pub const ALL: [Stage; 4] = [Stage::Collect, Stage::Train, Stage::Validate, Stage::Test];

    /// The stage's name (`"collect"`), also its seed coordinate.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Collect => "collect",
            Stage::Train => "train",
            Stage::Validate => "validate",
            Stage::Test => "test",
        }
    }
}

/// An owned coordinate value.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum CoordValue {
    Text(String),
    Int(u64),
}

impl CoordValue {
    fn as_coord(&self) -> Coord<'_> {
        match self {
            CoordValue::Text(s) => Coord::Text(s),
            CoordValue::Int(v) => Coord::Int(*v),
        }
    }
}

/// Where a job sits and how it is cached, whatever it computes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JobId {
    pub stage: Stage,
    /// Position within its stage (results are collected in this order).
    pub index: usize,
    /// The jobs of a stage with the same unit are computed together, by one process
    /// (`--shard i/n` takes the units with `unit % n == i`): a validation run's candidates,
    /// whose sessions share their batches until their λ differ ([`crate::session::run_many`]).
    /// Every other job is a unit of its own (`unit == index`).
    #[serde(skip)]
    pub unit: usize,
    /// Named coordinates, the path of its seed.
    pub coords: Vec<(String, CoordValue)>,
    /// `seed::derive(master, coords)`.
    pub seed: u64,
    /// What the job is, independent of trmeta's version (see `plan/keys.rs`).
    #[serde(serialize_with = "key_as_str")]
    pub identity: Key,
    /// The artifact key: the identity under this trmeta version.
    #[serde(serialize_with = "key_as_str")]
    pub key: Key,
    /// Canonical JSON of the fragment of the experiment the job reads.
    #[serde(skip)]
    pub fragment: Arc<str>,
    /// SHA-256 hex of the identities of its inputs (empty when it has none).
    #[serde(skip)]
    pub inputs: Arc<str>,
}

fn key_as_str<S: serde::Serializer>(k: &Key, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(k.as_str())
}

impl JobId {
    /// `stage=collect session=3`: the coordinates for messages.
    pub fn describe(&self) -> String {
        self.coords
            .iter()
            .map(|(n, v)| match v {
                CoordValue::Text(t) => format!("{n}={t}"),
                CoordValue::Int(i) => format!("{n}={i}"),
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// One job: its identity and what it computes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Job<W> {
    #[serde(flatten)]
    pub id: JobId,
    pub work: W,
}

/// A meta-dataset session and its streams.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Collect {
    pub replicate: usize,
    pub session: usize,
    pub task_seed: u64,
    pub architecture_seed: u64,
    pub policy_seed: u64,
    pub rollout_seed: u64,
    pub lambda_seed: u64,
}

/// An FQI fit: model number `model` of the grid in replicate `replicate`; its seed is the
/// job's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Train {
    pub replicate: usize,
    /// Index into the FQI grid.
    pub model: usize,
    pub candidate: FqiCandidate,
}

/// A validation session; `architecture` indexes the validation architectures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Validate {
    pub replicate: usize,
    pub candidate: Candidate,
    pub task: usize,
    pub architecture: usize,
    pub run: usize,
    /// The validation task (the same for every architecture and run).
    pub task_seed: u64,
    /// Initial policy and rollout noise, common to every candidate of the run.
    pub policy_seed: u64,
    pub rollout_seed: u64,
}

/// A test session; `architecture` indexes the test architectures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Test {
    /// The replicate whose model a `meta` session uses (0 for the baselines, which every
    /// replicate shares).
    pub replicate: usize,
    pub architecture: usize,
    pub run: usize,
    pub method: Method,
    /// Task, initial policy and rollout noise, common to every method of the run.
    pub task_seed: u64,
    pub policy_seed: u64,
    pub rollout_seed: u64,
    /// The method's own draws (random λ): the job's seed.
    pub method_seed: u64,
}

/// Estimated work of one stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Estimate {
    /// Upper bound on environment steps (every episode running to the horizon).
    pub env_steps: u64,
    /// (x)TRPO updates.
    pub trpo_updates: u64,
    /// Extra Trees forests grown (train only): Σ over models of H.
    pub forests: u64,
}

/// One stage's jobs and estimated work.
#[derive(Clone, Debug, PartialEq)]
pub struct StagePlan<W> {
    pub jobs: Vec<Job<W>>,
    pub estimate: Estimate,
}

/// Any stage, seen without its work: for rendering, sharding scripts and explanations.
#[derive(Clone, Debug)]
pub struct StageView<'a> {
    pub stage: Stage,
    pub jobs: Vec<&'a JobId>,
    pub estimate: Estimate,
}

/// An experiment compiled into jobs.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The experiment the plan was built from.
    pub experiment: Experiment,
    pub collect: StagePlan<Collect>,
    pub train: StagePlan<Train>,
    pub validate: StagePlan<Validate>,
    pub test: StagePlan<Test>,
}

impl Plan {
    /// The four stages in order, without their work.
    pub fn stages(&self) -> [StageView<'_>; 4] {
        fn view<W>(stage: Stage, s: &StagePlan<W>) -> StageView<'_> {
            StageView {
                stage,
                jobs: s.jobs.iter().map(|j| &j.id).collect(),
                estimate: s.estimate,
            }
        }
        [
            view(Stage::Collect, &self.collect),
            view(Stage::Train, &self.train),
            view(Stage::Validate, &self.validate),
            view(Stage::Test, &self.test),
        ]
    }

    /// Total jobs.
    pub fn job_count(&self) -> usize {
        self.collect.jobs.len()
            + self.train.jobs.len()
            + self.validate.jobs.len()
            + self.test.jobs.len()
    }

    /// The estimates of every stage added up.
    pub fn total(&self) -> Estimate {
        let mut t = Estimate::default();
        for s in self.stages() {
            t.env_steps += s.estimate.env_steps;
            t.trpo_updates += s.estimate.trpo_updates;
            t.forests += s.estimate.forests;
        }
        t
    }
}

fn text(name: &str, v: impl Into<String>) -> (String, CoordValue) {
    (name.to_string(), CoordValue::Text(v.into()))
}

fn int(name: &str, v: usize) -> (String, CoordValue) {
    (name.to_string(), CoordValue::Int(v as u64))
}

/// `derive(master, coords)` for owned coordinates.
fn derive(master: u64, coords: &[(String, CoordValue)]) -> u64 {
    let borrowed: Vec<(&str, Coord<'_>)> = coords
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_coord()))
        .collect();
    seed::derive(master, &borrowed)
}

fn job_id(
    x: &Experiment,
    stage: Stage,
    index: usize,
    coords: Vec<(String, CoordValue)>,
    fragment: Arc<str>,
    inputs: Arc<str>,
) -> JobId {
    let seed = derive(x.seed, &coords);
    let identity = keys::job_identity(stage, &coords, &fragment, &inputs);
    let key = keys::job_key(&identity);
    JobId {
        stage,
        index,
        unit: index,
        coords,
        seed,
        identity,
        key,
        fragment,
        inputs,
    }
}

/// `coords` with the replicate coordinate after the stage for replicate r > 0. Replicate 0
/// keeps the coordinates, hence the seeds and identities, of an unreplicated run.
fn replicated(mut coords: Vec<(String, CoordValue)>, r: usize) -> Vec<(String, CoordValue)> {
    if r > 0 {
        coords.insert(1, int("replicate", r));
    }
    coords
}

/// Compiles an experiment into its plan. Each stage lists its jobs replicate by replicate
/// (replicate 0 first, in the order of an unreplicated run); the test stage's baselines
/// serve every replicate, so replicates r > 0 add only their `meta` test jobs.
pub fn build(x: &Experiment) -> Plan {
    let replicates = x.replicates.max(1);
    // collect
    // Jobs share their fragment and inputs (one allocation each, not one per job).
    let none: Arc<str> = Arc::from("");
    let collect_fragment: Arc<str> = keys::collect_fragment(x).into();
    let mut collect_jobs: Vec<Job<Collect>> = Vec::new();
    let mut collect_digests = Vec::new();
    for r in 0..replicates {
        let first = collect_jobs.len();
        for i in 0..x.dataset.sessions {
            let id = job_id(
                x,
                Stage::Collect,
                collect_jobs.len(),
                replicated(vec![text("stage", "collect"), int("session", i)], r),
                collect_fragment.clone(),
                none.clone(),
            );
            let base = id.seed;
            collect_jobs.push(Job {
                id,
                work: Collect {
                    replicate: r,
                    session: i,
                    task_seed: stream(base, "task"),
                    architecture_seed: stream(base, "architecture"),
                    policy_seed: stream(base, "policy"),
                    rollout_seed: stream(base, "rollout"),
                    lambda_seed: stream(base, "lambda"),
                },
            });
        }
        collect_digests.push(Arc::<str>::from(keys::digest(
            collect_jobs[first..].iter().map(|j| &j.id.identity),
        )));
    }

    // train
    let mut train_jobs: Vec<Job<Train>> = Vec::new();
    for (r, collect_digest) in collect_digests.iter().enumerate() {
        for (m, &c) in x.fqi.candidates.iter().enumerate() {
            train_jobs.push(Job {
                id: job_id(
                    x,
                    Stage::Train,
                    train_jobs.len(),
                    replicated(
                        vec![
                            text("stage", "train"),
                            int("horizon", c.horizon),
                            text("min_split", format!("{}", c.min_split)),
                        ],
                        r,
                    ),
                    keys::train_fragment(x, &c).into(),
                    collect_digest.clone(),
                ),
                work: Train {
                    replicate: r,
                    model: m,
                    candidate: c,
                },
            });
        }
    }

    // validate: per replicate, every model, then every fixed λ
    let models = x.fqi.candidates.len();
    let mut validate_jobs = Vec::new();
    let mut choice_digests = Vec::new();
    for r in 0..replicates {
        let first = validate_jobs.len();
        let mut candidates: Vec<(Candidate, Arc<str>)> = train_jobs[r * models..(r + 1) * models]
            .iter()
            .map(|j| {
                (
                    Candidate::Model {
                        index: j.work.model,
                        fqi: j.work.candidate,
                    },
                    keys::digest([&j.id.identity]).into(),
                )
            })
            .collect();
        candidates.extend(
            x.test
                .fixed
                .iter()
                .map(|&l| (Candidate::Fixed(l), none.clone())),
        );
        for (candidate, inputs) in &candidates {
            for task in 0..x.validation.tasks {
                let task_seed = derive(
                    x.seed,
                    &replicated(vec![text("stage", "validate"), int("task", task)], r),
                );
                for (a, arch) in x.architectures.validation.iter().enumerate() {
                    let label = arch.label();
                    let fragment: Arc<str> = keys::validate_fragment(x, arch).into();
                    for run in 0..x.validation.runs {
                        let run_seed = derive(
                            x.seed,
                            &replicated(
                                vec![
                                    text("stage", "validate"),
                                    int("task", task),
                                    text("architecture", label.clone()),
                                    int("run", run),
                                ],
                                r,
                            ),
                        );
                        let index = validate_jobs.len();
                        let mut id = job_id(
                            x,
                            Stage::Validate,
                            index,
                            replicated(
                                vec![
                                    text("stage", "validate"),
                                    text("method", candidate.label()),
                                    int("task", task),
                                    text("architecture", label.clone()),
                                    int("run", run),
                                ],
                                r,
                            ),
                            fragment.clone(),
                            inputs.clone(),
                        );
                        // The validation run (replicate, task, architecture, run), numbered
                        // across replicates: its candidates form one unit.
                        let runs_per_replicate = x.validation.tasks
                            * x.architectures.validation.len()
                            * x.validation.runs;
                        id.unit = r * runs_per_replicate
                            + (task * x.architectures.validation.len() + a) * x.validation.runs
                            + run;
                        validate_jobs.push(Job {
                            id,
                            work: Validate {
                                replicate: r,
                                candidate: *candidate,
                                task,
                                architecture: a,
                                run,
                                task_seed,
                                policy_seed: stream(run_seed, "policy"),
                                rollout_seed: stream(run_seed, "rollout"),
                            },
                        });
                    }
                }
            }
        }
        // The meta test jobs of replicate r depend on its every model and every model
        // validation (the choice).
        let choice: Arc<str> = keys::digest(
            train_jobs[r * models..(r + 1) * models]
                .iter()
                .map(|j| &j.id.identity)
                .chain(
                    validate_jobs[first..]
                        .iter()
                        .filter(|j| matches!(j.work.candidate, Candidate::Model { .. }))
                        .map(|j| &j.id.identity),
                ),
        )
        .into();
        choice_digests.push(choice);
    }

    // test: replicate 0 with every method, then each further replicate's meta sessions on
    // the same runs (their task, policy and rollout streams carry no replicate).
    let mut test_jobs = Vec::new();
    for (r, choice_digest) in choice_digests.iter().enumerate() {
        for (a, arch) in x.architectures.test.iter().enumerate() {
            let label = arch.architecture.label();
            for run in 0..x.test.runs {
                let run_seed = seed::derive(
                    x.seed,
                    &crate::coords![
                        ("stage", "test"),
                        ("architecture", label.as_str()),
                        ("run", run)
                    ],
                );
                for method in &x.test.methods {
                    let meta = *method == Method::Meta;
                    if r > 0 && !meta {
                        continue;
                    }
                    let inputs = if meta {
                        choice_digest.clone()
                    } else {
                        none.clone()
                    };
                    let index = test_jobs.len();
                    let id = job_id(
                        x,
                        Stage::Test,
                        index,
                        replicated(
                            vec![
                                text("stage", "test"),
                                text("architecture", label.clone()),
                                int("run", run),
                                text("method", method.label()),
                            ],
                            r,
                        ),
                        keys::test_fragment(x, &arch.architecture, method).into(),
                        inputs,
                    );
                    let method_seed = id.seed;
                    test_jobs.push(Job {
                        id,
                        work: Test {
                            replicate: r,
                            architecture: a,
                            run,
                            method: method.clone(),
                            task_seed: stream(run_seed, "task"),
                            policy_seed: stream(run_seed, "policy"),
                            rollout_seed: stream(run_seed, "rollout"),
                            method_seed,
                        },
                    });
                }
            }
        }
    }

    let counts = estimate::counts(x);
    Plan {
        experiment: x.clone(),
        collect: StagePlan {
            estimate: counts.work[0],
            jobs: collect_jobs,
        },
        train: StagePlan {
            estimate: counts.work[1],
            jobs: train_jobs,
        },
        validate: StagePlan {
            estimate: counts.work[2],
            jobs: validate_jobs,
        },
        test: StagePlan {
            estimate: counts.work[3],
            jobs: test_jobs,
        },
    }
}
