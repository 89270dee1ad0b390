//! Running a sweep: every point an ordinary experiment in one shared store, its results in
//! `<results>/sweep-<name>/<point>/`, and the comparison of all points beside them.
//!
//! **Shared work.** A job's key hashes only the spec fragment it reads and its inputs, so two
//! points that agree on that fragment have the same job: the first point to need it computes
//! it, every later one finds it cached. [`sharing`] counts, per stage, the jobs of all points
//! and how many distinct keys they have. Points run in order, each stage of a point in
//! parallel; `--shard i/n --stage S` applies to every point (a job two points share may then
//! be computed by two processes at once: atomic writes of identical bytes, so only work is
//! lost).

use std::path::{Path, PathBuf};

use crate::engine::Options;
use crate::experiment::{self, Experiment};
use crate::plan::{self, Stage};
use crate::report::compare::{compare_markdown, compare_plots, compare_table};
use crate::report::read::read_entry;
use crate::spec::{describe_overrides, Sweep};
use crate::store::write_atomic;

use super::{gather_facts, run_and_write, AppError, RunResult};

/// Jobs of a stage over all points, and how many of them are distinct.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StageSharing {
    pub stage: Stage,
    pub jobs: usize,
    pub distinct: usize,
}

/// The lowered experiment of every point.
pub fn experiments(sweep: &Sweep) -> Vec<Experiment> {
    sweep
        .points
        .iter()
        .map(|p| experiment::lower(&p.spec))
        .collect()
}

/// What names point `p` of `sweep` in a message.
pub fn point_origin(sweep: &Sweep, p: &crate::spec::SweepPoint) -> String {
    format!("sweep `{}` point {}", sweep.name, p.label)
}

/// Per stage, the jobs of all points and the distinct ones among them (by artifact key).
pub fn sharing(experiments: &[Experiment]) -> Vec<StageSharing> {
    let plans: Vec<plan::Plan> = experiments.iter().map(plan::build).collect();
    Stage::ALL
        .into_iter()
        .enumerate()
        .map(|(s, stage)| {
            let mut keys: Vec<String> = plans
                .iter()
                .flat_map(|p| {
                    p.stages()[s]
                        .jobs
                        .iter()
                        .map(|id| id.key.as_str().to_string())
                        .collect::<Vec<_>>()
                })
                .collect();
            let jobs = keys.len();
            keys.sort();
            keys.dedup();
            StageSharing {
                stage,
                jobs,
                distinct: keys.len(),
            }
        })
        .collect()
}

/// The `plan` lines of a sweep: its points and what sharing saves.
pub fn render_sharing(sweep: &Sweep, shares: &[StageSharing]) -> String {
    let mut s = format!(
        "sweep `{}`: {} points over {}\n",
        sweep.name,
        sweep.points.len(),
        sweep.axes.join(", ")
    );
    for p in &sweep.points {
        s.push_str(&format!(
            "  {}  {}\n",
            p.label,
            describe_overrides(&p.overrides)
        ));
    }
    s.push_str("\nstage          jobs  distinct  shared (run once)\n");
    let (mut jobs, mut distinct) = (0, 0);
    for sh in shares {
        s.push_str(&format!(
            "{:<10} {:>8} {:>9} {:>9}\n",
            sh.stage.name(),
            sh.jobs,
            sh.distinct,
            sh.jobs - sh.distinct
        ));
        jobs += sh.jobs;
        distinct += sh.distinct;
    }
    s.push_str(&format!(
        "{:<10} {:>8} {:>9} {:>9}\n",
        "total",
        jobs,
        distinct,
        jobs - distinct
    ));
    s
}

/// `<results>/sweep-<name>/`.
pub fn sweep_dir(results: &Path, sweep: &Sweep) -> PathBuf {
    results.join(format!("sweep-{}", sweep.name))
}

/// What [`run_sweep`] did.
pub struct SweepRun {
    /// `sweep-<name>/`.
    pub dir: PathBuf,
    /// Each point's run, in point order.
    pub points: Vec<RunResult>,
    /// Whether `compare.csv` and `compare.md` were written (every point complete).
    pub compared: bool,
}

/// Runs every point of `sweep` (each like `trmeta run` with its overrides as `--set`s) in the
/// store of `opts`, then writes the comparison. `profile` and `threads` go to the manifests.
pub fn run_sweep(
    sweep: &Sweep,
    opts: &Options,
    results: &Path,
    profile: Option<&str>,
) -> Result<SweepRun, AppError> {
    let dir = sweep_dir(results, sweep);
    let mut points = Vec::with_capacity(sweep.points.len());
    for (p, x) in sweep.points.iter().zip(experiments(sweep)) {
        if !opts.quiet {
            eprintln!(
                "sweep `{}` point {} of {}: {} ({})",
                sweep.name,
                p.label,
                sweep.points.len(),
                describe_overrides(&p.overrides),
                dir.join(&p.label).display()
            );
        }
        let facts = gather_facts(profile, &p.sets, opts.threads);
        points.push(run_and_write(&x, opts, &dir.join(&p.label), &facts)?);
    }
    let compared = points.iter().all(|r| r.written.is_some());
    if compared {
        write_comparison(sweep, &dir)?;
    }
    Ok(SweepRun {
        dir,
        points,
        compared,
    })
}

/// `compare.csv` and `compare.md` of the points' results directories under `dir`.
pub fn write_comparison(sweep: &Sweep, dir: &Path) -> Result<(), AppError> {
    let entries = sweep
        .points
        .iter()
        .map(|p| read_entry(&p.label, &dir.join(&p.label)))
        .collect::<Result<Vec<_>, _>>()?;
    let table = compare_table(&entries, &sweep.axes);
    write_atomic(&dir.join("compare.csv"), table.to_csv().as_bytes())?;
    let title = format!("Sweep `{}`", sweep.name);
    write_atomic(
        &dir.join("compare.md"),
        compare_markdown(&title, &table, &entries).as_bytes(),
    )?;
    let plots = compare_plots(&table.to_csv()).map_err(AppError::Other)?;
    if !plots.is_empty() {
        std::fs::create_dir_all(dir.join("figures")).map_err(|e| {
            AppError::Other(format!("cannot create {}/figures: {e}", dir.display()))
        })?;
    }
    for (name, plot) in plots {
        let svg = plot
            .to_svg()
            .map_err(|e| AppError::Other(format!("figure {name}: {e}")))?;
        write_atomic(&dir.join(name), svg.as_bytes())?;
    }
    Ok(())
}
