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
//! **Layout.** `exec` is the generic machinery of one stage (lookup, compute this process's
//! share in parallel, complete); `pipeline` wires the four typed stages into the one flow;
//! [`explain()`] says why jobs are not cached.
//!
//! **Determinism.** Jobs are pure functions of (experiment, job, inputs); parallel results
//! are put back in job order before any reduction, so the outcome is byte-identical for any
//! thread count, any shard split and any mix of cached and computed jobs. Nested parallelism
//! (the Extra Trees of a fit) runs on the same pool.
//!
//! **Units.** Jobs with the same [`crate::plan::JobId::unit`] (a validation run's candidates)
//! are computed by one call, whose sessions share their common prefix; each job's artifact is
//! still its own, with the bits it has computed alone (so a unit of which some jobs are
//! cached computes the others, and the same bytes come out).
//!
//! **Shards.** With `shard = Some((i, n))` a process computes only the missing jobs whose
//! unit is ≡ i (mod n) — a split fixed by the plan, not by timing, so n processes
//! sharing a store never race for the same job — goes on to the next stage only when the
//! current one is complete (its own share and, by then, everyone else's), and never builds
//! the outcome: a last plain run finds every artifact cached and builds it.
//!
//! **Job index.** Beside each artifact the engine writes a small index entry keyed by (spec
//! name, stage, coordinates) only, holding the fragment and inputs the artifact was computed
//! from. [`explain`] reads it to say why a job is not cached ("never computed", "spec changed:
//! `test.steps`", "inputs changed", "corrupt: …").

mod exec;
mod explain;
mod pipeline;
mod progress;

use std::path::PathBuf;

use serde::Serialize;

pub use explain::{explain, render_explain, StageExplanation};

use crate::outcome::Outcome;
use crate::plan::{Plan, Stage};
use crate::store::{Store, StoreError};

use exec::Engine;

/// How to run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// The artifact store directory (`runs/`).
    pub store_dir: PathBuf,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    /// Recompute every job (of this process's share), ignoring cached artifacts.
    pub fresh: bool,
    /// `Some((i, n))`: compute only the jobs whose unit is ≡ i (mod n), 0 ≤ i < n.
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
    let mut e = Engine::new(plan, &store, pool, opts);
    let outcome = pipeline::run_stages(&mut e, plan)?;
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

/// Builds the plan of `x` and runs it.
pub fn run_experiment(
    x: &crate::experiment::Experiment,
    opts: &Options,
) -> Result<Run, EngineError> {
    run(&crate::plan::build(x), opts)
}
