//! Spec → plan: the stages of an experiment, their jobs, each job's seed and cache key, and
//! an estimate of the work.
//!
//! **Jobs.** Every job is one learning session or one model fit:
//!
//! | stage      | one job per                                              | coordinates |
//! | ---------- | -------------------------------------------------------- | ----------- |
//! | `collect`  | meta-dataset session i                                   | `stage, session` |
//! | `train`    | (H, ψ) of the FQI grid                                   | `stage, horizon, min_split` |
//! | `validate` | (candidate, validation task, architecture, run); candidates are every FQI model and every fixed λ of `test.fixed` (so the best fixed λ "on validation" is chosen like the model) | `stage, method, task, architecture, run` |
//! | `test`     | (test architecture, run, method)                          | `stage, architecture, run, method` |
//!
//! One session per job keeps jobs small and evenly sized (good for `--shard` and resume) and
//! lets a new method or a new run add jobs without touching the others.
//!
//! **Seeds.** A job's seed is `seed::derive(spec.seed, coordinates)`. The streams that must be
//! *common* to several jobs (the task, initial policy and rollout noise of a test run, shared by
//! all its methods) are derived from the coordinates without the method; see
//! [`crate::stages`].
//!
//! **Keys.** `store::Key::of("job", [stage, coordinates JSON, fragment JSON, inputs])`, which
//! also hashes the trmeta version. The *fragment* is exactly the part of the resolved spec the
//! job reads (serialized by serde_json from fixed structs, so canonical); *inputs* is the
//! SHA-256 of the keys of the artifacts it consumes. Hence, e.g.: `test.runs` enters no key
//! (a run's job does not depend on how many runs there are, so adding runs adds jobs);
//! `fqi.trees` enters the train keys and, through them, the keys of the model validations and
//! of the `meta` test jobs, but no collect key and no fixed-λ key; `dataset.sessions` enters no
//! collect key, only the train keys through their inputs.

use serde::Serialize;

use crate::coords;
use crate::seed::{self, Coord};
use crate::spec::{
    ArchitectureSpec, CriterionName, InnerSpec, ParamDist, SamplingName, Spec, WeightedArchitecture,
};
use crate::store::{sha256_hex, Key};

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

/// How a test session chooses λ_t.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// argmax over Λ of the chosen FQI model.
    Meta,
    /// A constant λ.
    Fixed(f64),
    /// λ_t drawn as in the meta-dataset.
    Random,
    /// λ_t = λ0·κ^t.
    Schedule { lambda0: f64, kappa: f64 },
}

impl Method {
    /// Table name: `meta`, `fixed:0.01`, `random`, `schedule:1x0.9` (floats in Rust's shortest
    /// round-trip form).
    pub fn label(&self) -> String {
        match self {
            Method::Meta => "meta".to_string(),
            Method::Fixed(l) => format!("fixed:{l}"),
            Method::Random => "random".to_string(),
            Method::Schedule { lambda0, kappa } => format!("schedule:{lambda0}x{kappa}"),
        }
    }
}

/// What a validation session is driven by.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Candidate {
    /// FQI model number `i` of [`Spec`]'s `fqi.grid()` order.
    Model(usize),
    /// A fixed λ of `test.fixed`.
    Fixed(f64),
}

/// The label of FQI model (H, ψ): `fqi(3,0.001)`.
pub fn model_label(horizon: usize, min_split: f64) -> String {
    format!("fqi({horizon},{min_split})")
}

/// What a job computes.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Work {
    /// Meta-dataset session `session`.
    Collect { session: usize },
    /// FQI model number `model` = (H, ψ).
    Train {
        model: usize,
        horizon: usize,
        min_split: f64,
    },
    /// One validation session; `architecture` indexes `policy.validation_architectures()`.
    Validate {
        candidate: Candidate,
        task: usize,
        architecture: usize,
        run: usize,
    },
    /// One test session; `architecture` indexes `policy.test`.
    Test {
        architecture: usize,
        run: usize,
        method: Method,
    },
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

/// One job: where it sits, its seed and cache key, and what it computes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Job {
    pub stage: Stage,
    /// Position within its stage (results are collected in this order; `--shard i/n` takes
    /// the jobs with `index % n == i`).
    pub index: usize,
    /// Named coordinates, the path of its seed.
    pub coords: Vec<(String, CoordValue)>,
    /// `seed::derive(spec.seed, coords)`.
    pub seed: u64,
    /// The artifact key.
    #[serde(serialize_with = "key_as_str")]
    pub key: Key,
    /// Canonical JSON of the spec fragment the job reads.
    #[serde(skip)]
    pub fragment: String,
    /// SHA-256 hex of the keys of its inputs (empty when it has none).
    #[serde(skip)]
    pub inputs: String,
    /// What it computes.
    pub work: Work,
}

fn key_as_str<S: serde::Serializer>(k: &Key, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(k.as_str())
}

impl Job {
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

/// One stage's jobs and estimated work.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StagePlan {
    pub stage: Stage,
    pub jobs: Vec<Job>,
    /// Upper bound on environment steps (every episode running to the horizon).
    pub env_steps: u64,
    /// (x)TRPO updates.
    pub trpo_updates: u64,
    /// Extra Trees forests grown (train only): Σ over models of H.
    pub forests: u64,
}

/// A resolved spec compiled into jobs.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The resolved spec the plan was built from.
    pub spec: Spec,
    /// The stages in order: collect, train, validate, test.
    pub stages: Vec<StagePlan>,
}

impl Plan {
    /// The plan of stage `s`.
    pub fn stage(&self, s: Stage) -> &StagePlan {
        // `stages` always holds the four stages in `Stage::ALL` order.
        &self.stages[s as usize]
    }

    /// Total jobs.
    pub fn job_count(&self) -> usize {
        self.stages.iter().map(|s| s.jobs.len()).sum()
    }

    /// Total estimated environment steps.
    pub fn env_steps(&self) -> u64 {
        self.stages.iter().map(|s| s.env_steps).sum()
    }

    /// Total (x)TRPO updates.
    pub fn trpo_updates(&self) -> u64 {
        self.stages.iter().map(|s| s.trpo_updates).sum()
    }
}

// --- spec fragments: exactly what each kind of job reads -------------------------------

/// What every learning session reads, whatever its stage.
#[derive(Serialize)]
struct SessionFragment<'a> {
    env: &'a str,
    horizon: usize,
    gamma: f64,
    init_mean: f64,
    init_std: f64,
    inner: &'a InnerSpec,
    knn_k: usize,
    sample_cap: usize,
}

fn session_fragment(spec: &Spec) -> SessionFragment<'_> {
    SessionFragment {
        env: spec.env.kind.as_str(),
        horizon: spec.env.horizon,
        gamma: spec.env.gamma,
        init_mean: spec.policy.init_mean,
        init_std: spec.policy.init_std,
        inner: &spec.inner,
        knn_k: spec.meta.knn_k,
        sample_cap: spec.meta.sample_cap,
    }
}

#[derive(Serialize)]
struct LambdaRange {
    min: f64,
    max: f64,
    sampling: SamplingName,
}

fn lambda_range(spec: &Spec) -> LambdaRange {
    LambdaRange {
        min: spec.meta.lambda_min(),
        max: spec.meta.lambda_max(),
        sampling: spec.meta.sampling(),
    }
}

#[derive(Serialize)]
struct CollectFragment<'a> {
    seed: u64,
    session: SessionFragment<'a>,
    task: Vec<(String, ParamDist)>,
    architectures: &'a [WeightedArchitecture],
    lambda: LambdaRange,
    steps: usize,
}

#[derive(Serialize)]
struct TrainFragment {
    seed: u64,
    horizon: usize,
    min_split: f64,
    trees: usize,
    max_features: usize,
    grid: Vec<f64>,
    discount: f64,
}

#[derive(Serialize)]
struct EvalFragment<'a> {
    seed: u64,
    session: SessionFragment<'a>,
    task: Vec<(String, ParamDist)>,
    architecture: &'a ArchitectureSpec,
    steps: usize,
    /// Random-λ tests read the λ range.
    #[serde(skip_serializing_if = "Option::is_none")]
    lambda: Option<LambdaRange>,
    /// Meta tests read the validation criterion (through the choice of the model).
    #[serde(skip_serializing_if = "Option::is_none")]
    criterion: Option<CriterionName>,
}

fn to_json<T: Serialize>(v: &T) -> String {
    // Plain structs of numbers, strings, vectors and BTreeMaps: serialization cannot fail.
    serde_json::to_string(v).unwrap_or_else(|e| format!("<unserializable fragment: {e}>"))
}

/// SHA-256 hex of a list of keys (one per line); empty for no inputs.
fn digest_keys<'a>(keys: impl IntoIterator<Item = &'a Key>) -> String {
    let mut text = String::new();
    for k in keys {
        text.push_str(k.as_str());
        text.push('\n');
    }
    if text.is_empty() {
        String::new()
    } else {
        sha256_hex(text.as_bytes())
    }
}

fn make_job(
    spec: &Spec,
    stage: Stage,
    index: usize,
    coords: Vec<(String, CoordValue)>,
    fragment: String,
    inputs: String,
    work: Work,
) -> Job {
    let borrowed: Vec<(&str, Coord<'_>)> = coords
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_coord()))
        .collect();
    let seed = seed::derive(spec.seed, &borrowed);
    let coords_json = to_json(&coords);
    let key = Key::of(
        "job",
        &[
            stage.name().as_bytes(),
            coords_json.as_bytes(),
            fragment.as_bytes(),
            inputs.as_bytes(),
        ],
    );
    Job {
        stage,
        index,
        coords,
        seed,
        key,
        fragment,
        inputs,
        work,
    }
}

fn text(name: &str, v: impl Into<String>) -> (String, CoordValue) {
    (name.to_string(), CoordValue::Text(v.into()))
}

fn int(name: &str, v: usize) -> (String, CoordValue) {
    (name.to_string(), CoordValue::Int(v as u64))
}

/// Episode steps of one session, at most: (steps + 1) batches of N trajectories of T steps.
fn session_env_steps(spec: &Spec, steps: usize) -> u64 {
    (steps as u64 + 1) * spec.inner.trajectories as u64 * spec.env.horizon as u64
}

/// The seed shared by every job of validation run (task, architecture, run), whatever drives
/// it: the initial policy and rollout noise (common random numbers across candidates).
pub fn validation_run_seed(spec: &Spec, task: usize, architecture: &str, run: usize) -> u64 {
    seed::derive(
        spec.seed,
        &coords![
            ("stage", "validate"),
            ("task", task),
            ("architecture", architecture),
            ("run", run)
        ],
    )
}

/// The seed of validation task `task` (the same task for every architecture and run).
pub fn validation_task_seed(spec: &Spec, task: usize) -> u64 {
    seed::derive(spec.seed, &coords![("stage", "validate"), ("task", task)])
}

/// The seed shared by every method of test run (architecture, run): its task, initial policy
/// and rollout noise (common random numbers).
pub fn test_run_seed(spec: &Spec, architecture: &str, run: usize) -> u64 {
    seed::derive(
        spec.seed,
        &coords![
            ("stage", "test"),
            ("architecture", architecture),
            ("run", run)
        ],
    )
}

/// Compiles a resolved, validated spec into its plan.
pub fn build(spec: &Spec) -> Plan {
    let session = || session_fragment(spec);

    // collect
    let collect_fragment = to_json(&CollectFragment {
        seed: spec.seed,
        session: session(),
        task: spec.env.training_task(),
        architectures: &spec.policy.train,
        lambda: lambda_range(spec),
        steps: spec.dataset.steps,
    });
    let collect_jobs: Vec<Job> = (0..spec.dataset.sessions)
        .map(|i| {
            make_job(
                spec,
                Stage::Collect,
                i,
                vec![text("stage", "collect"), int("session", i)],
                collect_fragment.clone(),
                String::new(),
                Work::Collect { session: i },
            )
        })
        .collect();
    let collect_digest = digest_keys(collect_jobs.iter().map(|j| &j.key));

    // train
    let grid = spec.fqi.grid();
    let lambda_grid = spec.meta.lambda_grid();
    let max_features = spec
        .fqi
        .max_features
        .resolve(crate::metafeatures::COUNT + 1);
    let train_jobs: Vec<Job> = grid
        .iter()
        .enumerate()
        .map(|(m, &(h, psi))| {
            let fragment = to_json(&TrainFragment {
                seed: spec.seed,
                horizon: h,
                min_split: psi,
                trees: spec.fqi.trees,
                max_features,
                grid: lambda_grid.clone(),
                discount: spec.meta.discount,
            });
            make_job(
                spec,
                Stage::Train,
                m,
                vec![
                    text("stage", "train"),
                    int("horizon", h),
                    text("min_split", format!("{psi}")),
                ],
                fragment,
                collect_digest.clone(),
                Work::Train {
                    model: m,
                    horizon: h,
                    min_split: psi,
                },
            )
        })
        .collect();

    // validate
    let validation_archs = spec.policy.validation_architectures();
    let mut candidates: Vec<(Candidate, String, String)> = train_jobs
        .iter()
        .zip(&grid)
        .enumerate()
        .map(|(m, (job, &(h, psi)))| {
            (
                Candidate::Model(m),
                model_label(h, psi),
                digest_keys([&job.key]),
            )
        })
        .collect();
    for &l in &spec.test.fixed {
        candidates.push((Candidate::Fixed(l), Method::Fixed(l).label(), String::new()));
    }
    let mut validate_jobs = Vec::new();
    for (candidate, label, inputs) in &candidates {
        for task in 0..spec.validation.tasks {
            for (a, arch) in validation_archs.iter().enumerate() {
                let fragment = to_json(&EvalFragment {
                    seed: spec.seed,
                    session: session(),
                    task: spec.env.validation_task(),
                    architecture: arch,
                    steps: spec.validation.steps,
                    lambda: None,
                    criterion: None,
                });
                for run in 0..spec.validation.runs {
                    let index = validate_jobs.len();
                    validate_jobs.push(make_job(
                        spec,
                        Stage::Validate,
                        index,
                        vec![
                            text("stage", "validate"),
                            text("method", label.clone()),
                            int("task", task),
                            text("architecture", arch.label()),
                            int("run", run),
                        ],
                        fragment.clone(),
                        inputs.clone(),
                        Work::Validate {
                            candidate: candidate.clone(),
                            task,
                            architecture: a,
                            run,
                        },
                    ));
                }
            }
        }
    }
    let choice_digest = digest_keys(
        train_jobs.iter().map(|j| &j.key).chain(
            validate_jobs
                .iter()
                .filter(|j| {
                    matches!(
                        j.work,
                        Work::Validate {
                            candidate: Candidate::Model(_),
                            ..
                        }
                    )
                })
                .map(|j| &j.key),
        ),
    );

    // test
    let mut methods = vec![Method::Meta];
    methods.extend(spec.test.fixed.iter().map(|&l| Method::Fixed(l)));
    if spec.test.random {
        methods.push(Method::Random);
    }
    methods.extend(spec.test.schedule.iter().map(|s| Method::Schedule {
        lambda0: s.lambda0,
        kappa: s.kappa,
    }));
    let mut test_jobs = Vec::new();
    for (a, arch) in spec.policy.test.iter().enumerate() {
        for run in 0..spec.test.runs {
            for method in &methods {
                let fragment = to_json(&EvalFragment {
                    seed: spec.seed,
                    session: session(),
                    task: spec.env.test_task(),
                    architecture: arch,
                    steps: spec.test.steps,
                    lambda: (*method == Method::Random).then(|| lambda_range(spec)),
                    criterion: (*method == Method::Meta).then_some(spec.validation.criterion),
                });
                let inputs = if *method == Method::Meta {
                    choice_digest.clone()
                } else {
                    String::new()
                };
                let index = test_jobs.len();
                test_jobs.push(make_job(
                    spec,
                    Stage::Test,
                    index,
                    vec![
                        text("stage", "test"),
                        text("architecture", arch.label()),
                        int("run", run),
                        text("method", method.label()),
                    ],
                    fragment,
                    inputs,
                    Work::Test {
                        architecture: a,
                        run,
                        method: method.clone(),
                    },
                ));
            }
        }
    }

    let sessions = |jobs: &[Job], steps: usize| -> (u64, u64) {
        let n = jobs.len() as u64;
        (n * session_env_steps(spec, steps), n * steps as u64)
    };
    let (ce, ct) = sessions(&collect_jobs, spec.dataset.steps);
    let (ve, vt) = sessions(&validate_jobs, spec.validation.steps);
    let (te, tt) = sessions(&test_jobs, spec.test.steps);
    let forests = grid.iter().map(|&(h, _)| h as u64).sum();
    Plan {
        spec: spec.clone(),
        stages: vec![
            StagePlan {
                stage: Stage::Collect,
                jobs: collect_jobs,
                env_steps: ce,
                trpo_updates: ct,
                forests: 0,
            },
            StagePlan {
                stage: Stage::Train,
                jobs: train_jobs,
                env_steps: 0,
                trpo_updates: 0,
                forests,
            },
            StagePlan {
                stage: Stage::Validate,
                jobs: validate_jobs,
                env_steps: ve,
                trpo_updates: vt,
                forests: 0,
            },
            StagePlan {
                stage: Stage::Test,
                jobs: test_jobs,
                env_steps: te,
                trpo_updates: tt,
                forests: 0,
            },
        ],
    }
}

#[derive(Serialize)]
struct PlanJson<'a> {
    name: &'a str,
    seed: u64,
    version: &'a str,
    stages: Vec<StageJson<'a>>,
    total: Totals,
}

#[derive(Serialize)]
struct StageJson<'a> {
    stage: Stage,
    job_count: usize,
    env_steps: u64,
    trpo_updates: u64,
    forests: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    jobs: Option<&'a [Job]>,
}

#[derive(Serialize)]
struct Totals {
    job_count: usize,
    env_steps: u64,
    trpo_updates: u64,
}

/// Groups digits by thousands: 1234567 → `1_234_567`.
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push('_');
        }
        out.push(c);
    }
    out
}

/// The `trmeta plan` output: stages, job counts and estimates; with `jobs`, every job's key,
/// seed and coordinates; with `json`, the same as pretty JSON (a trailing newline either way).
pub fn render(plan: &Plan, jobs: bool, json: bool) -> String {
    if json {
        let doc = PlanJson {
            name: &plan.spec.name,
            seed: plan.spec.seed,
            version: VERSION,
            stages: plan
                .stages
                .iter()
                .map(|s| StageJson {
                    stage: s.stage,
                    job_count: s.jobs.len(),
                    env_steps: s.env_steps,
                    trpo_updates: s.trpo_updates,
                    forests: s.forests,
                    jobs: jobs.then_some(s.jobs.as_slice()),
                })
                .collect(),
            total: Totals {
                job_count: plan.job_count(),
                env_steps: plan.env_steps(),
                trpo_updates: plan.trpo_updates(),
            },
        };
        let mut s = serde_json::to_string_pretty(&doc)
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        return s;
    }
    let mut out = format!(
        "plan of `{}` (seed {}, trmeta {})\n\n",
        plan.spec.name, plan.spec.seed, VERSION
    );
    out.push_str(&format!(
        "{:<10} {:>8} {:>18} {:>14} {:>8}\n",
        "stage", "jobs", "env steps (max)", "trpo updates", "forests"
    ));
    for s in &plan.stages {
        out.push_str(&format!(
            "{:<10} {:>8} {:>18} {:>14} {:>8}\n",
            s.stage.name(),
            s.jobs.len(),
            grouped(s.env_steps),
            grouped(s.trpo_updates),
            s.forests
        ));
    }
    out.push_str(&format!(
        "{:<10} {:>8} {:>18} {:>14} {:>8}\n",
        "total",
        plan.job_count(),
        grouped(plan.env_steps()),
        grouped(plan.trpo_updates()),
        plan.stage(Stage::Train).forests
    ));
    if jobs {
        for s in &plan.stages {
            out.push_str(&format!("\n[{}]\n", s.stage.name()));
            for j in &s.jobs {
                out.push_str(&format!(
                    "{:>6} {} {:>20} {}\n",
                    j.index,
                    j.key,
                    j.seed,
                    j.describe()
                ));
            }
        }
    }
    out
}

/// What `trmeta slurm` needs besides the plan: how the command line reproduces the spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlurmOptions {
    /// The trmeta binary to call (`trmeta`, or a path).
    pub binary: String,
    /// The spec file as given on the command line.
    pub spec_path: String,
    /// `--profile`, if any.
    pub profile: Option<String>,
    /// The `--set` overrides, in order.
    pub sets: Vec<String>,
    /// Array tasks per stage (capped at the stage's job count).
    pub tasks: usize,
    /// CPUs per array task (`--cpus-per-task`, also `--threads`).
    pub cpus: usize,
}

/// Single-quotes `s` for a POSIX shell.
fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// A bash script that submits one `sbatch --array` job per stage, each depending on the one
/// before it (`afterok`), then a last plain `trmeta run` that finds everything cached and
/// writes the tables. Array task i of a stage with n tasks runs `--shard i/n --stage S`.
pub fn render_slurm(plan: &Plan, o: &SlurmOptions) -> String {
    let mut base = format!("{} run {}", sh_quote(&o.binary), sh_quote(&o.spec_path));
    if let Some(p) = &o.profile {
        base.push_str(&format!(" --profile {}", sh_quote(p)));
    }
    for s in &o.sets {
        base.push_str(&format!(" --set {}", sh_quote(s)));
    }
    let cpus = o.cpus.max(1);
    base.push_str(&format!(" --threads {cpus} --quiet"));
    let name = &plan.spec.name;
    let mut out = format!(
        "#!/usr/bin/env bash\n\
         # Generated by `trmeta slurm` for `{name}` (trmeta {VERSION}): one job array per stage,\n\
         # chained with afterok, then a plain run that writes the result tables.\n\
         # Submit from the directory that holds the spec and runs/: bash <this file>\n\
         set -euo pipefail\n"
    );
    let mut prev: Option<&str> = None;
    for sp in &plan.stages {
        let stage = sp.stage.name();
        let n = o.tasks.min(sp.jobs.len()).max(1);
        let dep = prev
            .map(|p| format!(" --dependency=afterok:\"${p}\""))
            .unwrap_or_default();
        out.push_str(&format!(
            "\n# {stage}: {} jobs in {n} array tasks\n\
             {stage}=$(sbatch --parsable --job-name={} --array=0-{}{dep} <<'SBATCH'\n\
             #!/usr/bin/env bash\n\
             #SBATCH --cpus-per-task={cpus}\n\
             exec {base} --shard \"$SLURM_ARRAY_TASK_ID/{n}\" --stage {stage}\n\
             SBATCH\n\
             )\n",
            sp.jobs.len(),
            sh_quote(&format!("trmeta-{name}-{stage}")),
            n - 1,
        ));
        prev = Some(stage);
    }
    let dep = prev
        .map(|p| format!(" --dependency=afterok:\"${p}\""))
        .unwrap_or_default();
    out.push_str(&format!(
        "\n# report: every artifact is cached by now; this run writes the tables\n\
         sbatch --parsable --job-name={}{dep} <<'SBATCH'\n\
         #!/usr/bin/env bash\n\
         #SBATCH --cpus-per-task={cpus}\n\
         exec {base}\n\
         SBATCH\n",
        sh_quote(&format!("trmeta-{name}-report")),
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_labels_are_stable() {
        assert_eq!(Method::Meta.label(), "meta");
        assert_eq!(Method::Fixed(0.01).label(), "fixed:0.01");
        assert_eq!(Method::Fixed(3.0).label(), "fixed:3");
        assert_eq!(Method::Random.label(), "random");
        assert_eq!(
            Method::Schedule {
                lambda0: 1.0,
                kappa: 0.9
            }
            .label(),
            "schedule:1x0.9"
        );
        assert_eq!(model_label(3, 1e-3), "fqi(3,0.001)");
    }

    #[test]
    fn shell_quoting_survives_single_quotes() {
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's"), "'it'\\''s'");
    }

    #[test]
    fn thousands_are_grouped() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(1000), "1_000");
        assert_eq!(grouped(1234567), "1_234_567");
    }
}
