//! An estimate of a run's peak memory from the plan's [`Counts`] and the experiment's sizes,
//! no job built: what `trmeta validate` bounds ([`MEMORY_BOUND`]), what `trmeta plan` prints
//! and what `trmeta run` compares with the machine's limits before it allocates anything.
//!
//! It is an upper estimate, term by term, each the product of the sizes that make it and a
//! per-unit cost measured on this machine class (2-core AMD EPYC, December 2026, peak RSS by
//! `/usr/bin/time -v`) and rounded up. The Minigolf paper run (2 threads) peaked at 426 MiB;
//! its estimate is 1.3 GiB.
//!
//! | term | unit cost | measured |
//! | --- | --- | --- |
//! | the plan: every job's coordinates, seed and keys | [`JOB_BYTES`] per job | `plan --jobs` of 1 000 vs 200 000 Minigolf sessions: ≈ 530 B per job (its listing subtracted) |
//! | the meta-dataset: collect sessions' logs, tuples, training rows, `dataset.csv` | [`COLLECT_STEP_BYTES`] per session step | Minigolf `ci`, 16 vs 2 000 sessions of 5 steps: ≈ 3.4 KB per step |
//! | validation and test sessions' logs and their rows in the tables | [`SESSION_STEP_BYTES`] per session step | Minigolf `ci`, 3 vs 300 test runs: ≈ 1.6 KB per step |
//! | the FQI forests, every model of every replicate at once | [`NODE_BYTES`] per node, nodes per tree from the rows and ψ (`tree_nodes`) | a tree has at most 2·rows − 1 nodes of 16 B; Minigolf `ci` at 12 000 rows: ≈ 8 B per row and tree |
//! | each worker thread's working set | batches, activations, policy vectors, a grid block, FQI rows, k-d trees | the sizes of those buffers, × 4 |
//! | the process | [`PROCESS_BYTES`], and [`THREAD_BYTES`] per worker thread | the allocator's per-thread arena and a stack, reserved address space that `ulimit -v` counts |
//!
//! Products are computed in `f64`, so no size overflows whatever the spec asks for.

use crate::experiment::Experiment;
use crate::metafeatures;
use crate::policy::{Architecture, CHUNK};

use super::estimate::{policy_params, Counts};

/// The most estimated peak memory a spec may ask for (`trmeta validate` refuses more, naming
/// the largest term): 16 GiB, a workstation's memory; the paper runs need a few hundred MiB.
pub const MEMORY_BOUND: f64 = 16.0 * GIB;

const MIB: f64 = 1024.0 * 1024.0;
const GIB: f64 = 1024.0 * MIB;

/// Bytes per job of the plan.
pub const JOB_BYTES: f64 = 1024.0;
/// Bytes per step of a collect session, everything downstream of it included.
pub const COLLECT_STEP_BYTES: f64 = 4.0 * 1024.0;
/// Bytes per step of a validation or test session.
pub const SESSION_STEP_BYTES: f64 = 2.0 * 1024.0;
/// Bytes per tree node (feature, child index, value).
pub const NODE_BYTES: f64 = 16.0;
/// The process itself: code, the experiment, the report's buffers.
pub const PROCESS_BYTES: f64 = 64.0 * MIB;
/// Reserved per worker thread: an allocator arena and a stack.
pub const THREAD_BYTES: f64 = 72.0 * MIB;

/// The estimate, term by term.
#[derive(Clone, Debug, PartialEq)]
pub struct Memory {
    /// `(what, bytes)`, in the order of the module doc.
    pub terms: Vec<(&'static str, f64)>,
}

impl Memory {
    /// The estimated peak, in bytes.
    pub fn total(&self) -> f64 {
        self.terms.iter().map(|(_, b)| b).sum()
    }

    /// The largest term.
    pub fn largest(&self) -> (&'static str, f64) {
        self.terms
            .iter()
            .copied()
            .fold(("nothing", 0.0), |a, t| if t.1 > a.1 { t } else { a })
    }
}

/// `512 B`, `3.2 MiB`, `1.5 GiB`: a size as messages and `trmeta plan` print it.
pub fn human_bytes(b: f64) -> String {
    if b >= GIB {
        format!("{:.1} GiB", b / GIB)
    } else if b >= MIB {
        format!("{:.1} MiB", b / MIB)
    } else if b >= 1024.0 {
        format!("{:.1} KiB", b / 1024.0)
    } else {
        format!("{:.0} B", b.max(0.0))
    }
}

/// The estimated peak memory of running `x` (whose plan has `counts`) on `threads` worker
/// threads.
pub fn peak(x: &Experiment, counts: &Counts, threads: usize) -> Memory {
    let f = |v: usize| v as f64;
    let steps = |jobs: u64, steps: usize| jobs as f64 * (f(steps) + 1.0);
    let r = f(x.replicates.max(1));
    let rows = f(x.dataset.sessions) * f(x.dataset.steps);
    let trees = f(x.fqi.trees);
    let models = r * f(x.fqi.candidates.len());
    let threads = f(threads.max(1));
    let terms = vec![
        ("the plan's jobs", counts.job_count() as f64 * JOB_BYTES),
        (
            "the meta-dataset (replicates × dataset.sessions × dataset.steps)",
            steps(counts.jobs[0], x.dataset.steps) * COLLECT_STEP_BYTES,
        ),
        (
            "validation and test sessions",
            (steps(counts.jobs[2], x.validation.steps) + steps(counts.jobs[3], x.test.steps))
                * SESSION_STEP_BYTES,
        ),
        (
            "the FQI forests (models × fqi.trees × training rows)",
            r * trees
                * x.fqi
                    .candidates
                    .iter()
                    .map(|c| tree_nodes(rows, c.min_split))
                    .sum::<f64>()
                * NODE_BYTES,
        ),
        (
            "the λ grid, once per model",
            (models + 4.0) * f(x.grid.len()) * 8.0,
        ),
        (
            "worker threads' working sets (threads × batch, policy, grid block, FQI rows)",
            threads * (working_set(x, rows) + THREAD_BYTES),
        ),
        ("the process", PROCESS_BYTES),
    ];
    Memory { terms }
}

/// The nodes of one tree grown on `rows` rows at min-split fraction ψ: at most 2·rows − 1,
/// and about 8 per ψ·rows samples (a node splits only with ⌈ψ·rows⌉ of them; Minigolf `ci`
/// measured ≈ 0.5 per row at ψ = 10⁻³ and 12 000 rows), counted twice for safety.
fn tree_nodes(rows: f64, min_split: f64) -> f64 {
    let m = (min_split * rows).ceil().max(2.0);
    (2.0 * rows).min(16.0 * rows / m)
}

/// One worker's buffers at their largest: a session's batch (trajectories × horizon samples)
/// and the policy's activations over it, the policy's parameter vectors (gradient chunks,
/// conjugate-gradient vectors), one block of grid rows, the FQI training rows, the
/// metafeatures' k-d trees; × 4 for copies and growth.
fn working_set(x: &Experiment, rows: f64) -> f64 {
    let f = |v: usize| v as f64;
    let (obs, act) = (f(x.env.obs_dim()), f(x.env.act_dim()));
    let samples = f(x.session.trajectories) * f(x.session.horizon);
    let archs: Vec<&Architecture> = x
        .architectures
        .train
        .iter()
        .map(|w| &w.architecture)
        .chain(x.architectures.validation.iter())
        .chain(x.architectures.test.iter().map(|t| &t.architecture))
        .collect();
    let widest = archs
        .iter()
        .map(|a| a.hidden.iter().map(|&w| f(w)).sum::<f64>())
        .fold(0.0, f64::max);
    let params = archs
        .iter()
        .map(|a| f(policy_params(a, x.env.obs_dim(), x.env.act_dim())))
        .fold(0.0, f64::max);
    let features = f(metafeatures::COUNT + 1);
    let batch = samples * (obs + act + 8.0) * 8.0 * 2.0;
    let activations = samples * (widest + obs + act) * 8.0 * 2.0;
    let vectors = params * 8.0 * ((samples / f(CHUNK)).ceil() + 16.0);
    let grid_rows = f(crate::fqi::fitted_q::GRID_ROWS) * features * 8.0 + f(x.grid.len()) * 8.0;
    let fqi = rows * features * 8.0 * 3.0;
    let cap = f(x.session.metafeatures.sample_cap).min(samples);
    let knn = cap * (obs + act + 2.0) * 8.0 * 8.0;
    4.0 * (batch + activations + vectors + grid_rows + fqi + knn)
}
