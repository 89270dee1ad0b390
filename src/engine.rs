//! Runs a [`Plan`]: each stage's jobs in parallel on a local rayon pool, every job's artifact
//! cached in the content-addressed [`Store`], results collected in job order, and the
//! [`Outcome`] the report is written from.
//!
//! **Flow.** collect → train → validate → (choice of the model) → test. A stage starts only
//! when every job of the stage before it has an artifact. A job whose verified artifact exists
//! is not recomputed (unless `fresh`); a corrupt one is reported and recomputed. Every
//! computed artifact is written (atomically, by the store) as soon as its job ends, so a
//! killed run resumes where it stopped and ends with the same bytes as an uninterrupted one.
//!
//! **Determinism.** Jobs are pure functions of (spec, coordinates, inputs); parallel results
//! are put back in job order before any reduction, so the outcome is byte-identical for any
//! thread count, any shard split and any mix of cached and computed jobs. Nested parallelism
//! (the Extra Trees of a fit) runs on the same pool.
//!
//! **Shards.** With `shard = Some((i, n))` a process computes only the missing jobs whose
//! stage index is ≡ i (mod n) — a split fixed by the plan, not by timing, so n processes
//! sharing a store never race for the same job — goes on to the next stage only when the
//! current one is complete (its own share and, by then, everyone else's), and never builds
//! the outcome: a last plain run finds every artifact cached and builds it.
//!
//! **Job index.** Beside each artifact the engine writes a small index entry keyed by (spec
//! name, stage, coordinates) only, holding the fragment and inputs the artifact was computed
//! from. [`explain`] reads it to say why a job is not cached ("never computed", "spec changed:
//! `test.steps`", "inputs changed", "corrupt: …").

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::fqi::FqiModel;
use crate::plan::{self, Candidate, Job, Plan, Stage, Work};
use crate::spec::Spec;
use crate::stages::collect::{self, CollectRecord};
use crate::stages::test::{self, TestRecord};
use crate::stages::train;
use crate::stages::validate::{self, ValidationRecord, ValidationSummary};
use crate::store::{sha256_hex, Key, Lookup, Store, StoreError};

/// How to run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// The artifact store directory (`runs/`).
    pub store_dir: PathBuf,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    /// Recompute every job (of this process's share), ignoring cached artifacts.
    pub fresh: bool,
    /// `Some((i, n))`: compute only the jobs with index ≡ i (mod n), 0 ≤ i < n.
    pub shard: Option<(usize, usize)>,
    /// No progress bars.
    pub quiet: bool,
    /// Stop after this stage (the stages before it are still looked up and completed): one
    /// Slurm job array per stage runs `--shard i/n --stage S`.
    pub last_stage: Option<Stage>,
}

impl Options {
    /// Defaults: all cores, cached, unsharded, progress bars when stderr is a terminal.
    pub fn new(store_dir: impl Into<PathBuf>) -> Options {
        Options {
            store_dir: store_dir.into(),
            threads: None,
            fresh: false,
            shard: None,
            quiet: false,
            last_stage: None,
        }
    }
}

/// Why a run failed.
#[derive(Debug)]
pub enum EngineError {
    /// The store could not be opened, read or written.
    Store(StoreError),
    /// A job failed (a spec that cannot be realised, an FQI fit on an empty dataset, …).
    Job {
        stage: Stage,
        job: String,
        message: String,
    },
    /// Bad options (`--shard 3/2`, a thread pool that cannot start).
    Options(String),
}

impl std::fmt::Display for EngineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EngineError::Store(e) => write!(f, "store: {e}"),
            EngineError::Job {
                stage,
                job,
                message,
            } => write!(f, "{} job ({job}) failed: {message}", stage.name()),
            EngineError::Options(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for EngineError {}

impl From<StoreError> for EngineError {
    fn from(e: StoreError) -> Self {
        EngineError::Store(e)
    }
}

/// What happened to one stage's jobs in a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StageStats {
    pub stage: Option<Stage>,
    /// Jobs in the stage.
    pub jobs: usize,
    /// Found cached and verified.
    pub cached: usize,
    /// Computed by this process (corrupt ones included).
    pub computed: usize,
    /// Found corrupt (then recomputed, if in this process's share).
    pub corrupt: usize,
    /// Missing and left to other shards.
    pub left: usize,
    /// Whether this stage was reached.
    pub reached: bool,
    /// Wall-clock seconds spent in the stage (lookups included). Varies between runs: never
    /// part of the outcome.
    pub seconds: f64,
}

/// The result of [`run`]: the outcome when every stage is complete (and the run neither
/// sharded nor stopped early by `last_stage`),
/// with per-stage statistics (these vary between runs; the outcome does not).
#[derive(Debug)]
pub struct Run {
    /// `None` for a sharded run or when jobs are left to other shards.
    pub outcome: Option<Outcome>,
    /// One entry per stage, in order.
    pub stats: Vec<StageStats>,
    /// Every corrupt artifact met: "stage job: reason", sorted.
    pub corruptions: Vec<String>,
}

/// The FQI model the validation chose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChosenModel {
    /// Index into `fqi.grid()`.
    pub index: usize,
    /// `fqi(3,0.001)`.
    pub label: String,
    /// H.
    pub horizon: usize,
    /// ψ.
    pub min_split: f64,
}

/// One method's test sessions on one architecture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestMethod {
    /// `meta`, `fixed:0.01`, `random`, `schedule:1x0.9`.
    pub method: String,
    /// One record per run, in run order; run r of every method shares its task, initial
    /// policy and rollout noise.
    pub runs: Vec<TestRecord>,
}

/// All test sessions of one test architecture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestArchitecture {
    /// `linear`, `mlp(2,32)`.
    pub architecture: String,
    /// Whether it is in the training list (else "unseen").
    pub seen_in_training: bool,
    /// Methods in plan order: meta, fixed λ (spec order), random (if enabled), schedules.
    pub methods: Vec<TestMethod>,
}

/// Everything the report needs, a pure function of the resolved spec and trmeta's version.
///
/// Serializes deterministically (serde_json; non-finite floats as `"NaN"`/`"inf"`/`"-inf"`),
/// so two outcomes can be compared by their bytes.
///
/// Every session is a [`crate::session::SessionLog`]: per step t, Ĵ(B_t), its variance, λ_t,
/// the KL reached, halvings, accepted, non_finite, φ_t and l_t; then Ĵ(B_T). A session that
/// met a non-finite value has `stopped` set and fewer steps than planned (its curve is
/// shorter): the report must count such sessions rather than assume full curves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// `spec.name`.
    pub name: String,
    /// The master seed.
    pub seed: u64,
    /// trmeta's version.
    pub version: String,
    /// The resolved spec as canonical TOML.
    pub spec_toml: String,
    /// SHA-256 hex of `spec_toml`.
    pub spec_hash: String,
    /// `elikoeidis`, `minigolf` or `cartpole`.
    pub env: String,
    /// The metafeature names (φ's columns).
    pub metafeature_names: Vec<String>,
    /// The meta-action grid Λ.
    pub lambda_grid: Vec<f64>,
    /// Confidence level of the report's intervals (`test.ci_level`).
    pub ci_level: f64,
    /// The meta-dataset: one record per session in index order; its tuples are
    /// `dataset[i].transitions()` (see [`Outcome::dataset_rows`]).
    pub dataset: Vec<CollectRecord>,
    /// Every validation session, in plan order (candidate, task, architecture, run).
    pub validation_runs: Vec<ValidationRecord>,
    /// The per-candidate scores, the chosen model, the best fixed λ on validation.
    pub validation: ValidationSummary,
    /// The chosen model.
    pub chosen_model: ChosenModel,
    /// Test sessions per architecture (in `policy.test` order) and method.
    pub test: Vec<TestArchitecture>,
}

/// One meta-dataset tuple with its session's metadata (a row of `dataset.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetRow<'a> {
    pub session: usize,
    pub step: usize,
    pub task: &'a [(String, f64)],
    pub architecture: &'a str,
    pub transition: crate::fqi::Transition,
}

impl Outcome {
    /// The meta-dataset's tuples in order (session, step), with their metadata.
    pub fn dataset_rows(&self) -> Vec<DatasetRow<'_>> {
        let mut rows = Vec::new();
        for r in &self.dataset {
            for (step, t) in r.transitions().into_iter().enumerate() {
                rows.push(DatasetRow {
                    session: r.session,
                    step,
                    task: &r.task,
                    architecture: &r.architecture,
                    transition: t,
                });
            }
        }
        rows
    }

    /// Deterministic JSON of the whole outcome.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}

/// The index entry written beside each artifact (see the module doc).
#[derive(Serialize, Deserialize)]
struct IndexEntry {
    version: String,
    key: String,
    fragment: String,
    inputs: String,
}

fn index_key(spec: &Spec, job: &Job) -> Key {
    let coords = serde_json::to_string(&job.coords).unwrap_or_default();
    // Version-independent on purpose: explain can then say "trmeta version changed".
    Key::of_version(
        "-",
        "job-index",
        &[
            spec.name.as_bytes(),
            job.stage.name().as_bytes(),
            coords.as_bytes(),
        ],
    )
}

struct Engine<'a> {
    spec: &'a Spec,
    store: &'a Store,
    pool: rayon::ThreadPool,
    opts: &'a Options,
    stats: Vec<StageStats>,
    corruptions: Vec<String>,
    clock: Option<(usize, std::time::Instant)>,
}

/// Per-job state after lookups.
enum Slot<A> {
    Have(A),
    Missing,
}

impl<A> Slot<A> {
    fn is_missing(&self) -> bool {
        matches!(self, Slot::Missing)
    }
}

impl<'a> Engine<'a> {
    fn mine(&self, job: &Job) -> bool {
        match self.opts.shard {
            Some((i, n)) => job.index % n == i,
            None => true,
        }
    }

    fn progress(&self, stage: Stage, len: usize) -> ProgressBar {
        if self.opts.quiet || len == 0 || !std::io::stderr().is_terminal() {
            return ProgressBar::hidden();
        }
        let pb = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix:>9} [{bar:40}] {pos}/{len} jobs, {elapsed} elapsed, eta {eta}",
        ) {
            pb.set_style(style.progress_chars("=> "));
        }
        pb.set_prefix(stage.name());
        pb
    }

    /// Looks every job up (all `Missing` when fresh), counting hits and corruptions.
    fn lookup<A: DeserializeOwned + Send>(
        &mut self,
        stage: Stage,
        jobs: &[Job],
        fresh: bool,
    ) -> Result<Vec<Slot<A>>, EngineError> {
        let store = self.store;
        if fresh {
            return Ok(jobs.iter().map(|_| Slot::Missing).collect());
        }
        let found: Vec<Result<Lookup<A>, StoreError>> = self.pool.install(|| {
            jobs.par_iter()
                .map(|j| store.lookup_json::<A>(&j.key))
                .collect()
        });
        let mut out = Vec::with_capacity(jobs.len());
        let st = &mut self.stats[stage as usize];
        for (job, r) in jobs.iter().zip(found) {
            match r? {
                Lookup::Hit(a) => {
                    st.cached += 1;
                    out.push(Slot::Have(a));
                }
                Lookup::Missing => out.push(Slot::Missing),
                Lookup::Corrupt(c) => {
                    st.corrupt += 1;
                    self.corruptions.push(format!(
                        "{} ({}): {}",
                        stage.name(),
                        job.describe(),
                        c.reason
                    ));
                    out.push(Slot::Missing);
                }
            }
        }
        Ok(out)
    }

    /// The jobs of this process's share whose slot is missing.
    fn todo<A>(&self, jobs: &[Job], slots: &[Slot<A>]) -> Vec<usize> {
        (0..jobs.len())
            .filter(|&i| slots[i].is_missing() && self.mine(&jobs[i]))
            .collect()
    }

    /// Computes the jobs `todo` in parallel, storing each artifact as soon as it is computed;
    /// results in `todo` order. An error is reported for the first failing job in job order.
    fn compute<A, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job],
        todo: &[usize],
        f: F,
    ) -> Result<Vec<(usize, A)>, EngineError>
    where
        A: Serialize + Send,
        F: Fn(&Job) -> Result<A, String> + Sync,
    {
        let pb = self.progress(stage, todo.len());
        let (spec, store) = (self.spec, self.store);
        let results: Vec<Result<A, EngineError>> = self.pool.install(|| {
            todo.par_iter()
                .map(|&i| {
                    let job = &jobs[i];
                    let a = f(job).map_err(|message| EngineError::Job {
                        stage,
                        job: job.describe(),
                        message,
                    })?;
                    store.put_json(&job.key, &a)?;
                    let entry = IndexEntry {
                        version: plan::VERSION.to_string(),
                        key: job.key.as_str().to_string(),
                        fragment: job.fragment.clone(),
                        inputs: job.inputs.clone(),
                    };
                    store.put_json(&index_key(spec, job), &entry)?;
                    pb.inc(1);
                    Ok(a)
                })
                .collect()
        });
        pb.finish_and_clear();
        let mut out = Vec::with_capacity(todo.len());
        for (&i, r) in todo.iter().zip(results) {
            out.push((i, r?));
            self.stats[stage as usize].computed += 1;
        }
        Ok(out)
    }

    /// [`Engine::compute`] into slots.
    fn fill<A, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job],
        slots: &mut [Slot<A>],
        f: F,
    ) -> Result<(), EngineError>
    where
        A: Serialize + Send,
        F: Fn(&Job) -> Result<A, String> + Sync,
    {
        let todo = self.todo(jobs, slots);
        for (i, a) in self.compute(stage, jobs, &todo, f)? {
            slots[i] = Slot::Have(a);
        }
        Ok(())
    }

    /// After computing: fills the slots other shards may have completed meanwhile, and says
    /// whether the stage is complete.
    fn complete<A: DeserializeOwned + Send>(
        &mut self,
        stage: Stage,
        jobs: &[Job],
        slots: &mut [Slot<A>],
    ) -> Result<bool, EngineError> {
        let missing: Vec<usize> = (0..jobs.len()).filter(|&i| slots[i].is_missing()).collect();
        if missing.is_empty() {
            return Ok(true);
        }
        let store = self.store;
        let found: Vec<Result<Option<A>, StoreError>> = self.pool.install(|| {
            missing
                .par_iter()
                .map(|&i| store.lookup_json::<A>(&jobs[i].key).map(Lookup::hit))
                .collect()
        });
        let mut left = 0;
        for (&i, r) in missing.iter().zip(found) {
            match r? {
                Some(a) => slots[i] = Slot::Have(a),
                None => left += 1,
            }
        }
        self.stats[stage as usize].left = left;
        Ok(left == 0)
    }

    /// Stops the clock of the running stage.
    fn tick(&mut self) {
        if let Some((i, t)) = self.clock.take() {
            self.stats[i].seconds = t.elapsed().as_secs_f64();
        }
    }

    fn begin(&mut self, stage: Stage, jobs: usize) {
        self.tick();
        self.clock = Some((stage as usize, std::time::Instant::now()));
        let st = &mut self.stats[stage as usize];
        st.reached = true;
        st.jobs = jobs;
    }

    /// Runs a stage whose artifacts are all kept in memory; `None` when it is incomplete.
    fn stage<A, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job],
        f: F,
    ) -> Result<Option<Vec<A>>, EngineError>
    where
        A: Serialize + DeserializeOwned + Send,
        F: Fn(&Job) -> Result<A, String> + Sync,
    {
        self.begin(stage, jobs.len());
        let mut slots = self.lookup::<A>(stage, jobs, self.opts.fresh)?;
        self.fill(stage, jobs, &mut slots, f)?;
        if !self.complete(stage, jobs, &mut slots)? {
            return Ok(None);
        }
        Ok(Some(
            slots
                .into_iter()
                .filter_map(|s| match s {
                    Slot::Have(a) => Some(a),
                    Slot::Missing => None,
                })
                .collect(),
        ))
    }
}

/// The FQI models, loaded on demand (they can be large): computed ones stay in memory.
struct Models {
    keys: Vec<Key>,
    loaded: Vec<Option<Arc<FqiModel>>>,
}

impl Models {
    fn get(&mut self, store: &Store, m: usize) -> Result<Option<Arc<FqiModel>>, EngineError> {
        if self.loaded[m].is_none() {
            self.loaded[m] = store.get_json::<FqiModel>(&self.keys[m])?.map(Arc::new);
        }
        Ok(self.loaded[m].clone())
    }
}

/// Runs `plan` against the store at `opts.store_dir`.
pub fn run(plan: &Plan, opts: &Options) -> Result<Run, EngineError> {
    if let Some((i, n)) = opts.shard {
        if n == 0 || i >= n {
            return Err(EngineError::Options(format!(
                "bad shard {i}/{n}: expected i/n with 0 ≤ i < n"
            )));
        }
    }
    if opts.threads == Some(0) {
        return Err(EngineError::Options("--threads must be at least 1".into()));
    }
    let store = Store::open(&opts.store_dir)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| EngineError::Options(format!("cannot start the thread pool: {e}")))?;
    let spec = &plan.spec;
    let mut e = Engine {
        spec,
        store: &store,
        pool,
        opts,
        stats: Stage::ALL
            .iter()
            .map(|&s| StageStats {
                stage: Some(s),
                ..StageStats::default()
            })
            .collect(),
        corruptions: Vec::new(),
        clock: None,
    };
    let outcome = run_stages(&mut e, plan)?;
    e.tick();
    let _ = store.take_corruptions();
    let mut corruptions = std::mem::take(&mut e.corruptions);
    corruptions.sort();
    let outcome = if opts.shard.is_some() { None } else { outcome };
    Ok(Run {
        outcome,
        stats: e.stats,
        corruptions,
    })
}

fn run_stages(e: &mut Engine<'_>, plan: &Plan) -> Result<Option<Outcome>, EngineError> {
    let spec = &plan.spec;

    // 1. collect
    let collect_jobs = &plan.stage(Stage::Collect).jobs;
    let Some(dataset) = e.stage(Stage::Collect, collect_jobs, |job| match job.work {
        Work::Collect { session } => collect::session(spec, session),
        _ => Err("not a collect job".into()),
    })?
    else {
        return Ok(None);
    };

    if e.opts.last_stage == Some(Stage::Collect) {
        return Ok(None);
    }

    // 2. train: artifacts are checked, not decoded, unless a later job needs the model.
    let train_jobs = &plan.stage(Stage::Train).jobs;
    e.begin(Stage::Train, train_jobs.len());
    let mut present = Vec::with_capacity(train_jobs.len());
    if e.opts.fresh {
        present.resize(train_jobs.len(), false);
    } else {
        let store = e.store;
        let found: Vec<Result<Lookup<Vec<u8>>, StoreError>> = e.pool.install(|| {
            train_jobs
                .par_iter()
                .map(|j| store.lookup(&j.key))
                .collect()
        });
        for (job, r) in train_jobs.iter().zip(found) {
            match r? {
                Lookup::Hit(_) => {
                    e.stats[Stage::Train as usize].cached += 1;
                    present.push(true);
                }
                Lookup::Missing => present.push(false),
                Lookup::Corrupt(c) => {
                    e.stats[Stage::Train as usize].corrupt += 1;
                    e.corruptions
                        .push(format!("train ({}): {}", job.describe(), c.reason));
                    present.push(false);
                }
            }
        }
    }
    let data = train::dataset(&dataset);
    let todo: Vec<usize> = (0..train_jobs.len())
        .filter(|&m| !present[m] && e.mine(&train_jobs[m]))
        .collect();
    let fitted = e.compute(Stage::Train, train_jobs, &todo, |job| match job.work {
        Work::Train {
            horizon, min_split, ..
        } => train::fit(spec, &data, horizon, min_split),
        _ => Err("not a train job".into()),
    })?;
    let mut models = Models {
        keys: train_jobs.iter().map(|j| j.key.clone()).collect(),
        loaded: vec![None; train_jobs.len()],
    };
    for (m, model) in fitted {
        present[m] = true;
        models.loaded[m] = Some(Arc::new(model));
    }
    let mut left = 0;
    for (m, job) in train_jobs.iter().enumerate() {
        // Completed meanwhile by another shard?
        if !present[m] && !e.store.contains(&job.key)? {
            left += 1;
        }
    }
    e.stats[Stage::Train as usize].left = left;
    if left > 0 {
        return Ok(None);
    }

    if e.opts.last_stage == Some(Stage::Train) {
        return Ok(None);
    }

    // 3. validate
    let validate_jobs = &plan.stage(Stage::Validate).jobs;
    e.begin(Stage::Validate, validate_jobs.len());
    let mut vslots = e.lookup::<ValidationRecord>(Stage::Validate, validate_jobs, e.opts.fresh)?;
    let mut needed: Vec<usize> = Vec::new();
    for (job, s) in validate_jobs.iter().zip(&vslots) {
        if let (
            true,
            Work::Validate {
                candidate: Candidate::Model(m),
                ..
            },
        ) = (s.is_missing() && e.mine(job), &job.work)
        {
            if !needed.contains(m) {
                needed.push(*m);
            }
        }
    }
    needed.sort_unstable();
    let mut loaded: BTreeMap<usize, Arc<FqiModel>> = BTreeMap::new();
    for m in needed {
        loaded.insert(
            m,
            load_or_refit(e, &mut models, spec, &data, train_jobs, m)?,
        );
    }
    e.fill(
        Stage::Validate,
        validate_jobs,
        &mut vslots,
        |job| match &job.work {
            Work::Validate {
                candidate,
                task,
                architecture,
                run,
            } => {
                let model = match candidate {
                    Candidate::Model(m) => loaded.get(m).map(|a| a.as_ref()),
                    Candidate::Fixed(_) => None,
                };
                validate::session(spec, candidate, model, *task, *architecture, *run)
            }
            _ => Err("not a validate job".into()),
        },
    )?;
    if !e.complete(Stage::Validate, validate_jobs, &mut vslots)? {
        return Ok(None);
    }
    let validation_runs: Vec<ValidationRecord> = vslots
        .into_iter()
        .filter_map(|s| match s {
            Slot::Have(a) => Some(a),
            Slot::Missing => None,
        })
        .collect();
    let pairs: Vec<(Candidate, &ValidationRecord)> = validate_jobs
        .iter()
        .zip(&validation_runs)
        .filter_map(|(j, r)| match &j.work {
            Work::Validate { candidate, .. } => Some((candidate.clone(), r)),
            _ => None,
        })
        .collect();
    let summary = validate::summarize(spec, &pairs).map_err(|message| EngineError::Job {
        stage: Stage::Validate,
        job: "choice of the model".into(),
        message,
    })?;
    let grid = spec.fqi.grid();
    let (h, psi) = grid[summary.chosen_model];
    let chosen = ChosenModel {
        index: summary.chosen_model,
        label: plan::model_label(h, psi),
        horizon: h,
        min_split: psi,
    };

    if e.opts.last_stage == Some(Stage::Validate) {
        return Ok(None);
    }

    // 4. test
    let test_jobs = &plan.stage(Stage::Test).jobs;
    e.begin(Stage::Test, test_jobs.len());
    let mut tslots = e.lookup::<TestRecord>(Stage::Test, test_jobs, e.opts.fresh)?;
    let meta_needed = test_jobs.iter().zip(&tslots).any(|(j, s)| {
        s.is_missing()
            && e.mine(j)
            && matches!(
                j.work,
                Work::Test {
                    method: plan::Method::Meta,
                    ..
                }
            )
    });
    let chosen_model = if meta_needed {
        Some(load_or_refit(
            e,
            &mut models,
            spec,
            &data,
            train_jobs,
            chosen.index,
        )?)
    } else {
        None
    };
    e.fill(Stage::Test, test_jobs, &mut tslots, |job| match &job.work {
        Work::Test {
            architecture,
            run,
            method,
        } => test::session(spec, *architecture, *run, method, chosen_model.as_deref()),
        _ => Err("not a test job".into()),
    })?;
    if !e.complete(Stage::Test, test_jobs, &mut tslots)? {
        return Ok(None);
    }

    // Group the test records by architecture and method (plan order: architecture, run,
    // method).
    let mut test: Vec<TestArchitecture> = spec
        .policy
        .test
        .iter()
        .map(|a| TestArchitecture {
            architecture: a.label(),
            seen_in_training: spec.policy.spec_seen_in_training(a),
            methods: Vec::new(),
        })
        .collect();
    for (job, slot) in test_jobs.iter().zip(tslots) {
        let (
            Work::Test {
                architecture,
                method,
                ..
            },
            Slot::Have(rec),
        ) = (&job.work, slot)
        else {
            continue;
        };
        let arch = &mut test[*architecture];
        let label = method.label();
        match arch.methods.iter_mut().find(|m| m.method == label) {
            Some(m) => m.runs.push(rec),
            None => arch.methods.push(TestMethod {
                method: label,
                runs: vec![rec],
            }),
        }
    }

    let spec_toml = spec.canonical_toml();
    Ok(Some(Outcome {
        name: spec.name.clone(),
        seed: spec.seed,
        version: plan::VERSION.to_string(),
        spec_hash: sha256_hex(spec_toml.as_bytes()),
        spec_toml,
        env: spec.env.kind.as_str().to_string(),
        metafeature_names: crate::metafeatures::NAMES
            .iter()
            .map(|s| s.to_string())
            .collect(),
        lambda_grid: spec.meta.lambda_grid(),
        ci_level: spec.test.ci_level,
        dataset,
        validation_runs,
        validation: summary,
        chosen_model: chosen,
        test,
    }))
}

/// Model m from memory or the store; refits it when its artifact went bad in the meantime.
fn load_or_refit(
    e: &mut Engine<'_>,
    models: &mut Models,
    spec: &Spec,
    data: &[crate::fqi::Transition],
    train_jobs: &[Job],
    m: usize,
) -> Result<Arc<FqiModel>, EngineError> {
    if let Some(a) = models.get(e.store, m)? {
        return Ok(a);
    }
    let job = &train_jobs[m];
    let Work::Train {
        horizon, min_split, ..
    } = job.work
    else {
        return Err(EngineError::Job {
            stage: Stage::Train,
            job: job.describe(),
            message: "not a train job".into(),
        });
    };
    let model = train::fit(spec, data, horizon, min_split).map_err(|message| EngineError::Job {
        stage: Stage::Train,
        job: job.describe(),
        message,
    })?;
    e.store.put_json(&job.key, &model)?;
    e.stats[Stage::Train as usize].computed += 1;
    let a = Arc::new(model);
    models.loaded[m] = Some(a.clone());
    Ok(a)
}

/// One line per reached stage for the CLI's stderr: `collect: 6 jobs, 4 cached, 2 computed`
/// (plus corrupt ones recomputed and jobs left to other shards, when any).
pub fn render_stats(stats: &[StageStats]) -> String {
    let mut s = String::new();
    for st in stats.iter().filter(|st| st.reached) {
        let name = st.stage.map(Stage::name).unwrap_or("?");
        s.push_str(&format!(
            "{name}: {} jobs, {} cached, {} computed, {:.1} s",
            st.jobs, st.cached, st.computed, st.seconds
        ));
        if st.corrupt > 0 {
            s.push_str(&format!(", {} corrupt (recomputed)", st.corrupt));
        }
        if st.left > 0 {
            s.push_str(&format!(", {} left to other shards", st.left));
        }
        s.push('\n');
    }
    s
}

/// Builds the plan of `spec` and runs it: the CLI's `trmeta run`.
pub fn run_experiment(spec: &Spec, opts: &Options) -> Result<Run, EngineError> {
    run(&plan::build(spec), opts)
}

/// Why the jobs of one stage are or are not cached.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct StageExplanation {
    pub stage: Stage,
    pub jobs: usize,
    pub cached: usize,
    /// Reason → number of jobs not cached for it, sorted by reason.
    pub reasons: BTreeMap<String, usize>,
}

/// Per stage: how many jobs are cached, and why the others are not.
pub fn explain(plan: &Plan, store: &Store) -> Result<Vec<StageExplanation>, EngineError> {
    let mut out = Vec::new();
    for sp in &plan.stages {
        let mut ex = StageExplanation {
            stage: sp.stage,
            jobs: sp.jobs.len(),
            cached: 0,
            reasons: BTreeMap::new(),
        };
        for job in &sp.jobs {
            let reason = match store.lookup(&job.key)? {
                Lookup::Hit(_) => {
                    ex.cached += 1;
                    continue;
                }
                Lookup::Corrupt(c) => format!("corrupt artifact ({})", c.reason),
                Lookup::Missing => why_missing(&plan.spec, store, job)?,
            };
            *ex.reasons.entry(reason).or_insert(0) += 1;
        }
        out.push(ex);
    }
    let _ = store.take_corruptions();
    Ok(out)
}

fn why_missing(spec: &Spec, store: &Store, job: &Job) -> Result<String, EngineError> {
    let Some(prev) = store.get_json::<IndexEntry>(&index_key(spec, job))? else {
        return Ok("never computed".to_string());
    };
    if prev.version != plan::VERSION {
        return Ok(format!(
            "trmeta version changed ({} → {})",
            prev.version,
            plan::VERSION
        ));
    }
    if prev.fragment != job.fragment {
        let a: serde_json::Value = serde_json::from_str(&prev.fragment).unwrap_or_default();
        let b: serde_json::Value = serde_json::from_str(&job.fragment).unwrap_or_default();
        let mut paths = Vec::new();
        diff_paths(&a, &b, String::new(), &mut paths);
        return Ok(format!("spec changed: {}", paths.join(", ")));
    }
    if prev.inputs != job.inputs {
        return Ok("inputs changed (an upstream job changed)".to_string());
    }
    Ok("artifact removed".to_string())
}

/// Paths (`inner.cg_iterations`) at which two JSON values differ, at most 5.
fn diff_paths(a: &serde_json::Value, b: &serde_json::Value, at: String, out: &mut Vec<String>) {
    use serde_json::Value;
    if out.len() >= 5 || a == b {
        return;
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                diff_paths(
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    p,
                    out,
                );
            }
        }
        _ => out.push(if at.is_empty() {
            "(fragment)".into()
        } else {
            at
        }),
    }
}

/// Text of [`explain`] for `trmeta plan --explain`.
pub fn render_explain(ex: &[StageExplanation]) -> String {
    let mut s = String::new();
    for st in ex {
        s.push_str(&format!(
            "{:<9} {:>6} jobs: {:>6} cached, {:>6} to run\n",
            st.stage.name(),
            st.jobs,
            st.cached,
            st.jobs - st.cached
        ));
        for (reason, n) in &st.reasons {
            s.push_str(&format!("{:>16} {n:>6}  {reason}\n", ""));
        }
    }
    s
}
