//! `trmeta run` (one experiment, or every point of a sweep) and `trmeta report`, from the
//! lowered experiment: the budget and memory checks, every output path checked before any
//! work, the engine's options, the run and the results written. The CLI prints what they
//! return.

use std::path::{Path, PathBuf};

use crate::engine::{self, Options, Run};
use crate::experiment::Experiment;
use crate::plan::estimate::counts;
use crate::plan::Stage;
use crate::report::Written;
use crate::spec::Sweep;

use super::sweep::{
    experiments as sweep_experiments, point_origin, render_sharing, run_sweep, sharing, sweep_dir,
    SweepRun,
};
use super::{
    check_budget, check_memory, default_results_dir, gather_facts, machine_threads, output_dir,
    report, run_and_write, AppError, Layout, RunResult,
};

/// What `trmeta run` was asked besides the spec: how to resolve it again (for the manifest and
/// the default results directory), the engine's settings, and where to write.
#[derive(Clone, Debug, Default)]
pub struct RunRequest {
    /// The spec file, as messages name it.
    pub origin: String,
    pub profile: Option<String>,
    pub sets: Vec<String>,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// `--shard i/n`.
    pub shard: Option<(usize, usize)>,
    pub fresh: bool,
    pub quiet: bool,
    /// Run even over the budget.
    pub yes: bool,
    /// Stop after this stage.
    pub stage: Option<Stage>,
    pub store: PathBuf,
    /// The results directory (`None`: `results/<spec name>/<profile or default>/`).
    pub results: Option<PathBuf>,
}

impl RunRequest {
    /// The engine's options of this run (one experiment or every point of a sweep).
    pub fn options(&self, store: &Path) -> Options {
        let mut opts = Options::new(store);
        opts.threads = self.threads;
        opts.fresh = self.fresh;
        opts.shard = self.shard;
        opts.quiet = self.quiet;
        opts.last_stage = self.stage;
        opts
    }

    /// The results directory of an experiment called `name`.
    fn results_dir(&self, name: &str) -> PathBuf {
        self.results
            .clone()
            .unwrap_or_else(|| default_results_dir(name, self.profile.as_deref(), &self.sets))
    }

    /// What a run that wrote no tables says it did (a shard, a stage-limited run).
    pub fn partial_message(&self, run: &Run) -> String {
        let computed: usize = run.stats.iter().map(|s| s.computed).sum();
        let left: usize = run.stats.iter().map(|s| s.left).sum();
        let what = match (self.shard, self.stage) {
            (Some((i, n)), _) => format!("shard {i}/{n}"),
            (None, Some(st)) => format!("stopped after stage {}", st.name()),
            (None, None) => "partial run".to_string(),
        };
        format!(
            "{what}: computed {computed} jobs, {left} left to other shards; run `trmeta run` \
             without --shard/--stage to write the tables"
        )
    }
}

/// `trmeta run` of one experiment: the budget (`ask` decides over it unless `--yes`), the
/// memory bound, the results and store paths, then the run and its results.
pub fn run(
    x: &Experiment,
    req: &RunRequest,
    ask: impl FnOnce(&str) -> bool,
) -> Result<RunResult, AppError> {
    check_budget(&counts(x), req.yes, ask)?;
    check_memory(x, &req.origin, req.threads.unwrap_or_else(machine_threads))?;
    let results = output_dir(
        &req.results_dir(&x.name),
        "results directory",
        Layout::Results,
    )?;
    let store = output_dir(&req.store, "store", Layout::Store)?;
    let opts = req.options(&store);
    let facts = gather_facts(req.profile.as_deref(), &req.sets, req.threads);
    run_and_write(x, &opts, &results, &facts)
}

/// `trmeta run --sweep`: every point's budget (`ask` decides over it) and memory bound, the
/// sweep's paths, then every point in one store and their comparison. The jobs the points share
/// are announced on stderr unless quiet.
pub fn run_points(
    sweep: &Sweep,
    req: &RunRequest,
    mut ask: impl FnMut(&str) -> bool,
) -> Result<SweepRun, AppError> {
    let xs = sweep_experiments(sweep);
    for x in &xs {
        check_budget(&counts(x), req.yes, &mut ask)?;
    }
    let threads = req.threads.unwrap_or_else(machine_threads);
    for (p, x) in sweep.points.iter().zip(&xs) {
        check_memory(x, &point_origin(sweep, p), threads)?;
    }
    let name = xs.first().map(|x| x.name.clone()).unwrap_or_default();
    let results = output_dir(&req.results_dir(&name), "results directory", Layout::Root)?;
    let dir = sweep_dir(&results, sweep);
    output_dir(&dir, "sweep directory", Layout::Sweep)?;
    for p in &sweep.points {
        output_dir(&dir.join(&p.label), "results directory", Layout::Results)?;
    }
    let store = output_dir(&req.store, "store", Layout::Store)?;
    if !req.quiet {
        eprint!("{}", render_sharing(sweep, &sharing(&xs)));
    }
    let opts = req.options(&store);
    run_sweep(sweep, &opts, &results, req.profile.as_deref())
}

/// `trmeta report`: the results of an experiment whose every job is cached, rewritten.
pub fn rewrite(x: &Experiment, req: &RunRequest) -> Result<Written, AppError> {
    let results = output_dir(
        &req.results_dir(&x.name),
        "results directory",
        Layout::Results,
    )?;
    let store = output_dir(&req.store, "store", Layout::Store)?;
    check_memory(x, &req.origin, req.threads.unwrap_or_else(machine_threads))?;
    let facts = gather_facts(req.profile.as_deref(), &req.sets, req.threads);
    report(x, &store, &results, req.threads, &facts)
}

/// What `trmeta run` prints of a written run: `summary.md` (read back), a blank line, one
/// line per claim.
pub fn run_text(w: &Written) -> Result<String, AppError> {
    let mut s = read_back(&w.dir, "summary.md")?;
    s.push('\n');
    for line in w.claim_lines() {
        s.push_str(&line);
        s.push('\n');
    }
    Ok(s)
}

/// What `trmeta run --sweep` prints: each point's claim lines (`<point> <line>`), then
/// `compare.md` (read back) or, for a partial sweep, what to do next.
pub fn sweep_text(sweep: &Sweep, r: &SweepRun) -> Result<String, AppError> {
    let mut s = String::new();
    for (p, run) in sweep.points.iter().zip(&r.points) {
        for line in run.written.iter().flat_map(|w| w.claim_lines()) {
            s.push_str(&format!("{} {line}\n", p.label));
        }
    }
    if r.compared {
        s.push_str(&read_back(&r.dir, "compare.md")?);
    } else {
        s.push_str("partial sweep: run it again without --shard/--stage to write the tables\n");
    }
    Ok(s)
}

/// The stage stats of a run for stderr: every corrupt artifact recomputed, then (unless
/// `quiet`) the table of computed and cached jobs per stage.
pub fn stats_text(run: &Run, quiet: bool) -> String {
    let mut s = String::new();
    for c in &run.corruptions {
        s.push_str(&format!("warning: corrupt artifact recomputed: {c}\n"));
    }
    if !quiet {
        s.push_str(&engine::render_stats(&run.stats));
    }
    s
}

/// What `trmeta report` prints: one line per claim, then what it wrote.
pub fn rewrite_text(w: &Written) -> String {
    let mut s = String::new();
    for line in w.claim_lines() {
        s.push_str(&line);
        s.push('\n');
    }
    s.push_str(&format!(
        "wrote {} files to {}\n",
        w.files.len(),
        w.dir.display()
    ));
    s
}

/// A file of a directory just written, read back for printing.
pub fn read_back(dir: &Path, name: &str) -> Result<String, AppError> {
    std::fs::read_to_string(dir.join(name))
        .map_err(|e| AppError::Other(format!("cannot read back {name}: {e}")))
}
