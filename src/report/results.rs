//! The result directory `results/<spec>/<profile>/` of an experiment: every table, figure and
//! the manifest, rendered from an [`Outcome`] and written atomically.
//!
//! | file | what |
//! | ---- | ---- |
//! | `curves.csv` | per (architecture, method, step): runs, diverged, return mean and CI, λ mean and CI |
//! | `runs.csv` | per (architecture, method, run, step): the test values behind every mean |
//! | `validation.csv` | per candidate ((H, ψ) model or fixed λ): sessions, score mean and CI, chosen |
//! | `validation_runs.csv` | per (candidate, task, architecture, run, step): the validation sessions |
//! | `dataset.csv` | the meta-dataset ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩ with session metadata |
//! | `summary.md` | per architecture and method: mean and final return with CI, best fixed λ, paired meta − best fixed |
//! | `claims.md` | each `[[claims]]` entry evaluated (see [`super::claims`]) |
//! | `figures/<arch>-return.svg`, `figures/<arch>-lambda.svg` | return curves and λ_t per step with CI bands |
//! | `manifest.json` | resolved spec, hashes, versions, machine facts, SHA-256 of every other file |
//!
//! **Definitions.**
//! - The return curve of a session is Ĵ(B_0), …, Ĵ(B_T): step 0 is the initial batch, step
//!   t > 0 the batch after the t-th update, so `curves.csv` has `test.steps + 1` rows per
//!   (architecture, method). λ_t is chosen at steps 0..T−1 only: the λ cells of the last step
//!   (and of any step a run did not reach) are **empty**, which pandas reads as NaN.
//! - A run's value at a step is *missing* when its session stopped before that step or the
//!   value is non-finite. `runs` counts the runs with a finite value, `diverged` the others
//!   (`runs + diverged = test.runs`); means and CIs are over the finite values only, in run
//!   order (the order `runs.csv` lists them), so they can be recomputed from `runs.csv`
//!   (`sum / n`, summed left to right; when every value is the same, exactly that value). With
//!   no finite value the mean and CI cells are empty; with one, the CI half-width is 0.
//! - CI half-widths are two-sided Student t at `test.ci_level`: `t_{(1+level)/2, n−1}·s/√n`.
//! - A session's score (validation, summary, claims) is [`crate::stages::validate::score`]:
//!   the mean of its curve (`mean_return`) or its last value (`final_return`), −∞ for a
//!   session that stopped on a non-finite value. Summary CIs are over the finite scores, and
//!   the diverged ones are counted; paired differences use the runs where both methods are
//!   finite. The best fixed λ *on test* is chosen like the validation's (highest mean score,
//!   −∞ counted, ties to the smaller λ), by the validation criterion.
//!
//! **Determinism.** Every table is a pure function of (spec, outcome): rows in outcome order
//! (architectures in `policy.test` order, methods in plan order, runs in run order), columns
//! fixed, task parameters in sorted name order, floats by [`fmt_f64`] (exact) or [`fmt_sig`]
//! (Markdown). Machine facts (git commit, rustc, target, CPU features, threads) are given by
//! the caller in [`RunFacts`] and appear in `manifest.json` only.
//!
//! **Writing.** All contents are computed first; only then is each file written with
//! [`write_atomic`] (temporary file + rename), `manifest.json` last. A failure before writing
//! leaves the directory untouched; a failure while writing leaves every file either old or
//! new, never torn, and the old manifest, whose hashes then reveal the mix. Stale `*.svg` in
//! `figures/` (an architecture no longer tested) are removed after a successful write.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::{self, Write as _};
use std::fs;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::engine::{Outcome, TestArchitecture, TestMethod};
use crate::plan::Method;
use crate::session::SessionLog;
use crate::spec::{CriterionName, Spec};
use crate::stages::validate::{choose_fixed, score};
use crate::store::{sha256_hex, write_atomic, StoreError};

use super::claims::{self, ClaimVerdict};
use super::fmt::{fmt_ci, fmt_f64, fmt_sig};
use super::stats::{mean_ci, paired, Ci, Paired, StatsError};
use super::svg::{LinePlot, PlotError, Series};
use super::table::{Cell, Table, TableError};

/// Significant digits of the Markdown numbers.
pub const DIGITS: usize = 4;

/// Facts about the machine and the build that only the manifest records. The CLI gathers
/// them (git, `option_env!`, CPU-feature *detection*); the report never spawns processes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct RunFacts {
    /// The profile the spec was resolved under (`smoke`), if any.
    pub profile: Option<String>,
    /// `git rev-parse HEAD` of the checkout, when known.
    pub git_commit: Option<String>,
    /// The compiler that built trmeta (`rustc 1.83.0 (…)`), when known.
    pub rustc: Option<String>,
    /// `std::env::consts::ARCH`.
    pub target_arch: String,
    /// `std::env::consts::OS`.
    pub target_os: String,
    /// Detected CPU features (`avx2`, `fma`, …), for the record only: no code path depends
    /// on them.
    pub cpu_features: Vec<String>,
    /// Worker threads of the run, when known.
    pub threads: Option<usize>,
}

impl RunFacts {
    /// Only the compile-time target filled in; everything else unknown.
    pub fn new() -> RunFacts {
        RunFacts {
            profile: None,
            git_commit: None,
            rustc: None,
            target_arch: std::env::consts::ARCH.to_string(),
            target_os: std::env::consts::OS.to_string(),
            cpu_features: Vec::new(),
            threads: None,
        }
    }
}

impl Default for RunFacts {
    fn default() -> Self {
        RunFacts::new()
    }
}

/// Why the results could not be rendered or written.
#[derive(Debug)]
pub enum ReportError {
    /// Writing a file failed (unwritable directory, disk full); earlier files are intact.
    Io(StoreError),
    /// The outcome does not fit the spec or is internally inconsistent.
    Inconsistent(String),
    /// A statistic could not be computed.
    Stats { what: String, source: StatsError },
    /// A figure could not be drawn.
    Plot { file: String, source: PlotError },
    /// A table row of the wrong width (a bug in this module).
    Table { file: String, source: TableError },
}

impl fmt::Display for ReportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReportError::Io(e) => write!(f, "cannot write results: {e}"),
            ReportError::Inconsistent(m) => write!(f, "inconsistent outcome: {m}"),
            ReportError::Stats { what, source } => write!(f, "{what}: {source}"),
            ReportError::Plot { file, source } => write!(f, "figure {file}: {source}"),
            ReportError::Table { file, source } => write!(f, "table {file}: {source}"),
        }
    }
}

impl std::error::Error for ReportError {}

impl From<StoreError> for ReportError {
    fn from(e: StoreError) -> Self {
        ReportError::Io(e)
    }
}

/// Every file of a results directory, rendered but not yet written.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// `(relative path with '/', bytes)` in write order; `manifest.json` last.
    pub files: Vec<(String, Vec<u8>)>,
    /// The claim verdicts, in spec order.
    pub claims: Vec<ClaimVerdict>,
}

impl Rendered {
    /// The bytes of the file `name` (`"curves.csv"`, `"figures/linear-return.svg"`).
    pub fn file(&self, name: &str) -> Option<&[u8]> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, b)| b.as_slice())
    }

    /// Whether a claim with `required = true` fails.
    pub fn required_failed(&self) -> bool {
        self.claims.iter().any(|c| c.required && !c.holds)
    }
}

/// What [`write_results`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The results directory.
    pub dir: PathBuf,
    /// `(relative path, SHA-256 hex)` of every file written, in write order (manifest last).
    pub files: Vec<(String, String)>,
    /// The claim verdicts, in spec order.
    pub claims: Vec<ClaimVerdict>,
    /// Whether a required claim fails (`trmeta run` then exits 1).
    pub required_failed: bool,
}

/// Renders every file of the results directory (see the module doc) without writing.
pub fn render_results(
    spec: &Spec,
    outcome: &Outcome,
    facts: &RunFacts,
) -> Result<Rendered, ReportError> {
    check(spec, outcome)?;
    let level = outcome.ci_level;
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    let mut put = |name: &str, text: String| files.push((name.to_string(), text.into_bytes()));

    put("curves.csv", curves_table(spec, outcome)?.to_csv());
    put("runs.csv", runs_table(outcome)?.to_csv());
    put("validation.csv", validation_table(outcome, level)?.to_csv());
    put(
        "validation_runs.csv",
        validation_runs_table(outcome)?.to_csv(),
    );
    put("dataset.csv", dataset_table(outcome)?.to_csv());
    put("summary.md", summary_markdown(spec, outcome)?);
    let verdicts = claims::evaluate(spec, outcome)?;
    put("claims.md", claims::render(outcome, &verdicts));
    for (name, svg) in figures(spec, outcome)? {
        put(&name, svg);
    }
    let manifest = manifest_json(outcome, facts, &files);
    files.push(("manifest.json".to_string(), manifest.into_bytes()));
    Ok(Rendered {
        files,
        claims: verdicts,
    })
}

/// Renders the results of `outcome` and writes them into `dir` (created if needed), each file
/// atomically and only once everything is rendered; removes stale figures afterwards.
pub fn write_results(
    spec: &Spec,
    outcome: &Outcome,
    dir: &Path,
    facts: &RunFacts,
) -> Result<Written, ReportError> {
    let rendered = render_results(spec, outcome, facts)?;
    let mut written = Vec::with_capacity(rendered.files.len());
    for (name, bytes) in &rendered.files {
        write_atomic(&dir.join(name), bytes)?;
        written.push((name.clone(), sha256_hex(bytes)));
    }
    remove_stale_figures(dir, &rendered)?;
    let required_failed = rendered.required_failed();
    Ok(Written {
        dir: dir.to_path_buf(),
        files: written,
        claims: rendered.claims,
        required_failed,
    })
}

fn remove_stale_figures(dir: &Path, rendered: &Rendered) -> Result<(), ReportError> {
    let figures = dir.join("figures");
    let Ok(entries) = fs::read_dir(&figures) else {
        return Ok(());
    };
    let keep: BTreeSet<&str> = rendered.files.iter().map(|(n, _)| n.as_str()).collect();
    // Collected and sorted, so the order of removal never depends on the file system.
    let mut stale: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "svg")
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| !keep.contains(format!("figures/{n}").as_str()))
        })
        .collect();
    stale.sort();
    for p in stale {
        fs::remove_file(&p).map_err(|source| {
            ReportError::Io(StoreError::Io {
                op: "remove stale figure",
                path: p.clone(),
                source,
            })
        })?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Consistency
// ---------------------------------------------------------------------------------------

/// The outcome belongs to `spec`, and every architecture's methods share their runs.
fn check(spec: &Spec, outcome: &Outcome) -> Result<(), ReportError> {
    let hash = sha256_hex(spec.canonical_toml().as_bytes());
    if hash != outcome.spec_hash {
        return Err(ReportError::Inconsistent(format!(
            "the outcome was computed from another spec (hash {} vs {hash} of the given spec)",
            outcome.spec_hash
        )));
    }
    for arch in &outcome.test {
        let Some(first) = arch.methods.first() else {
            continue;
        };
        let runs: Vec<usize> = first.runs.iter().map(|r| r.run).collect();
        for m in &arch.methods {
            let these: Vec<usize> = m.runs.iter().map(|r| r.run).collect();
            if these != runs {
                return Err(ReportError::Inconsistent(format!(
                    "{}: method {} has runs {these:?} but {} has {runs:?}; paired comparisons need the same runs",
                    arch.architecture, m.method, first.method
                )));
            }
            if let Some(r) = m.runs.iter().find(|r| r.log.steps.len() > spec.test.steps) {
                return Err(ReportError::Inconsistent(format!(
                    "{} {} run {} has {} steps, more than test.steps = {}",
                    arch.architecture,
                    m.method,
                    r.run,
                    r.log.steps.len(),
                    spec.test.steps
                )));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Per-run values and shared statistics (also used by the claims)
// ---------------------------------------------------------------------------------------

/// Ĵ(B_step) of a session, `None` when the session did not reach `step` or it is not finite.
pub fn return_at(log: &SessionLog, step: usize) -> Option<f64> {
    let v = match step.cmp(&log.steps.len()) {
        std::cmp::Ordering::Less => log.steps[step].return_mean,
        std::cmp::Ordering::Equal => log.final_return_mean,
        std::cmp::Ordering::Greater => return None,
    };
    v.is_finite().then_some(v)
}

/// λ_step of a session, `None` at or after its last update.
pub fn lambda_at(log: &SessionLog, step: usize) -> Option<f64> {
    log.steps
        .get(step)
        .map(|s| s.lambda)
        .filter(|l| l.is_finite())
}

/// Each run's score under `criterion`, in run order (−∞ for a run that diverged).
pub fn run_scores(method: &TestMethod, criterion: CriterionName) -> Vec<f64> {
    method
        .runs
        .iter()
        .map(|r| score(&r.log, criterion))
        .collect()
}

/// The finite values of `xs` and how many were not finite.
pub fn finite_part(xs: &[f64]) -> (Vec<f64>, usize) {
    let finite: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let dropped = xs.len() - finite.len();
    (finite, dropped)
}

/// The CI of the finite values of `xs` (`None` when there are none). When they are all the
/// same value, that value exactly with half-width 0 (a fixed λ's column reads `0.1`, not the
/// rounding of `(0.1 + 0.1 + 0.1) / 3`).
pub fn ci_of_finite(xs: &[f64], level: f64, what: &str) -> Result<Option<Ci>, ReportError> {
    let (finite, _) = finite_part(xs);
    if finite.is_empty() {
        return Ok(None);
    }
    if finite.iter().all(|x| x.to_bits() == finite[0].to_bits()) {
        return Ok(Some(Ci {
            n: finite.len(),
            mean: finite[0],
            std_dev: 0.0,
            half_width: 0.0,
        }));
    }
    mean_ci(&finite, level)
        .map(Some)
        .map_err(|source| ReportError::Stats {
            what: what.to_string(),
            source,
        })
}

/// Paired `a − b` over the indices where both are finite (`None` when there are none).
pub fn paired_finite(
    a: &[f64],
    b: &[f64],
    level: f64,
    what: &str,
) -> Result<Option<Paired>, ReportError> {
    let (x, y): (Vec<f64>, Vec<f64>) = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .unzip();
    if x.is_empty() {
        return Ok(None);
    }
    paired(&x, &y, level)
        .map(Some)
        .map_err(|source| ReportError::Stats {
            what: what.to_string(),
            source,
        })
}

/// The λ of a fixed-λ method label (`fixed:0.1` → 0.1), matched against `test.fixed`.
pub fn fixed_lambda(spec: &Spec, label: &str) -> Option<f64> {
    spec.test
        .fixed
        .iter()
        .copied()
        .find(|&l| Method::Fixed(l).label() == label)
}

/// The label of the best fixed λ on validation, if the outcome has one.
pub fn best_fixed_on_validation(outcome: &Outcome) -> Option<String> {
    outcome
        .validation
        .candidates
        .iter()
        .find(|c| c.lambda.is_some() && c.chosen)
        .map(|c| c.label.clone())
}

/// The best fixed-λ method of `arch` on its own test runs under `criterion`: highest mean
/// score (a diverged run counts −∞), ties to the smaller λ.
pub fn best_fixed_on_test<'a>(
    spec: &Spec,
    arch: &'a TestArchitecture,
    criterion: CriterionName,
) -> Option<&'a TestMethod> {
    let fixed: Vec<(&TestMethod, f64)> = arch
        .methods
        .iter()
        .filter_map(|m| fixed_lambda(spec, &m.method).map(|l| (m, l)))
        .collect();
    let lambdas: Vec<f64> = fixed.iter().map(|(_, l)| *l).collect();
    let means: Vec<f64> = fixed
        .iter()
        .map(|(m, _)| {
            let s = run_scores(m, criterion);
            if s.is_empty() {
                f64::NEG_INFINITY
            } else {
                s.iter().sum::<f64>() / s.len() as f64
            }
        })
        .collect();
    choose_fixed(&lambdas, &means).map(|i| fixed[i].0)
}

/// `method` of `arch`, by label.
pub fn method<'a>(arch: &'a TestArchitecture, label: &str) -> Option<&'a TestMethod> {
    arch.methods.iter().find(|m| m.method == label)
}

fn empty() -> Cell {
    Cell::Text(String::new())
}

fn opt(x: Option<f64>) -> Cell {
    x.map(Cell::Float).unwrap_or_else(empty)
}

fn push(table: &mut Table, file: &str, row: Vec<Cell>) -> Result<(), ReportError> {
    table.push(row).map_err(|source| ReportError::Table {
        file: file.to_string(),
        source,
    })
}

// ---------------------------------------------------------------------------------------
// curves.csv
// ---------------------------------------------------------------------------------------

/// The statistics of one (architecture, method, step).
#[derive(Clone, Debug, PartialEq)]
pub struct StepStats {
    pub step: usize,
    /// Runs with a finite return at this step.
    pub runs: usize,
    /// Runs without one (stopped earlier, or non-finite).
    pub diverged: usize,
    pub ret: Option<Ci>,
    /// Over the runs that chose a λ at this step (none at the last step).
    pub lambda: Option<Ci>,
}

/// The curve statistics of one method at steps 0..=`steps`.
pub fn curve_stats(
    method: &TestMethod,
    steps: usize,
    level: f64,
) -> Result<Vec<StepStats>, ReportError> {
    let mut out = Vec::with_capacity(steps + 1);
    for step in 0..=steps {
        let rets: Vec<f64> = method
            .runs
            .iter()
            .filter_map(|r| return_at(&r.log, step))
            .collect();
        let lambdas: Vec<f64> = method
            .runs
            .iter()
            .filter_map(|r| lambda_at(&r.log, step))
            .collect();
        let what = format!("{} step {step}", method.method);
        out.push(StepStats {
            step,
            runs: rets.len(),
            diverged: method.runs.len() - rets.len(),
            ret: ci_of_finite(&rets, level, &what)?,
            lambda: ci_of_finite(&lambdas, level, &what)?,
        });
    }
    Ok(out)
}

/// The columns of `curves.csv`.
pub const CURVES_COLUMNS: [&str; 11] = [
    "environment",
    "architecture",
    "seen_in_training",
    "method",
    "step",
    "runs",
    "diverged",
    "return_mean",
    "return_ci",
    "lambda_mean",
    "lambda_ci",
];

/// `curves.csv`: one row per (architecture, method, step), steps 0..=`test.steps`.
pub fn curves_table(spec: &Spec, outcome: &Outcome) -> Result<Table, ReportError> {
    let mut t = Table::new(&CURVES_COLUMNS);
    for arch in &outcome.test {
        for m in &arch.methods {
            for s in curve_stats(m, spec.test.steps, outcome.ci_level)? {
                push(
                    &mut t,
                    "curves.csv",
                    vec![
                        Cell::from(outcome.env.as_str()),
                        Cell::from(arch.architecture.as_str()),
                        Cell::from(arch.seen_in_training),
                        Cell::from(m.method.as_str()),
                        Cell::from(s.step),
                        Cell::from(s.runs),
                        Cell::from(s.diverged),
                        opt(s.ret.map(|c| c.mean)),
                        opt(s.ret.map(|c| c.half_width)),
                        opt(s.lambda.map(|c| c.mean)),
                        opt(s.lambda.map(|c| c.half_width)),
                    ],
                )?;
            }
        }
    }
    Ok(t)
}

// ---------------------------------------------------------------------------------------
// runs.csv, validation_runs.csv
// ---------------------------------------------------------------------------------------

/// The per-step columns of the session tables (after the identifying ones).
pub const STEP_COLUMNS: [&str; 10] = [
    "step",
    "return_mean",
    "return_var",
    "lambda",
    "kl",
    "surrogate_change",
    "halvings",
    "accepted",
    "non_finite",
    "stopped",
];

/// Sorted union of the task parameter names.
fn task_names<'a>(tasks: impl Iterator<Item = &'a [(String, f64)]>) -> Vec<String> {
    let mut names = BTreeSet::new();
    for t in tasks {
        for (n, _) in t {
            names.insert(n.clone());
        }
    }
    names.into_iter().collect()
}

fn task_cells(names: &[String], task: &[(String, f64)]) -> Vec<Cell> {
    names
        .iter()
        .map(|n| opt(task.iter().find(|(k, _)| k == n).map(|(_, v)| *v)))
        .collect()
}

/// Rows `step = 0..=steps.len()` of one session: the last row is B_T (no update, so its
/// update cells are empty) and carries the stop reason, if any.
fn session_rows(prefix: &[Cell], log: &SessionLog, task: &[Cell]) -> Vec<Vec<Cell>> {
    let mut rows = Vec::with_capacity(log.steps.len() + 1);
    for s in &log.steps {
        let mut row = prefix.to_vec();
        row.extend([
            Cell::from(s.t),
            Cell::Float(s.return_mean),
            Cell::Float(s.return_var),
            Cell::Float(s.lambda),
            Cell::Float(s.kl),
            Cell::Float(s.surrogate_change),
            Cell::from(s.halvings),
            Cell::from(s.accepted),
            Cell::from(s.non_finite),
            empty(),
        ]);
        row.extend_from_slice(task);
        rows.push(row);
    }
    let mut row = prefix.to_vec();
    row.extend([
        Cell::from(log.steps.len()),
        Cell::Float(log.final_return_mean),
        Cell::Float(log.final_return_var),
        empty(),
        empty(),
        empty(),
        empty(),
        empty(),
        empty(),
        Cell::Text(
            log.stopped
                .as_ref()
                .map(|s| format!("step {}: {}", s.step, s.reason))
                .unwrap_or_default(),
        ),
    ]);
    row.extend_from_slice(task);
    rows.push(row);
    rows
}

/// `runs.csv`: every test session, one row per (architecture, method, run, step).
pub fn runs_table(outcome: &Outcome) -> Result<Table, ReportError> {
    let names = task_names(
        outcome
            .test
            .iter()
            .flat_map(|a| a.methods.iter())
            .flat_map(|m| m.runs.iter())
            .map(|r| r.task.as_slice()),
    );
    let mut t = Table::new(&session_columns(
        ["architecture", "seen_in_training", "method", "run"],
        &names,
    ));
    for arch in &outcome.test {
        for m in &arch.methods {
            for r in &m.runs {
                let prefix = [
                    Cell::from(arch.architecture.as_str()),
                    Cell::from(arch.seen_in_training),
                    Cell::from(m.method.as_str()),
                    Cell::from(r.run),
                ];
                for row in session_rows(&prefix, &r.log, &task_cells(&names, &r.task)) {
                    push(&mut t, "runs.csv", row)?;
                }
            }
        }
    }
    Ok(t)
}

/// The header of a per-session table (`runs.csv`, `validation_runs.csv`): the session's
/// coordinates, the per-step columns, then one `task_<name>` column per task parameter.
fn session_columns(coords: [&str; 4], task_names: &[String]) -> Vec<String> {
    coords
        .iter()
        .chain(STEP_COLUMNS.iter())
        .map(|s| s.to_string())
        .chain(task_names.iter().map(|n| format!("task_{n}")))
        .collect()
}

/// `validation_runs.csv`: every validation session, one row per (candidate, task,
/// architecture, run, step).
pub fn validation_runs_table(outcome: &Outcome) -> Result<Table, ReportError> {
    let names = task_names(
        outcome
            .validation_runs
            .iter()
            .map(|r| r.task_values.as_slice()),
    );
    let mut t = Table::new(&session_columns(
        ["candidate", "task", "architecture", "run"],
        &names,
    ));
    for r in &outcome.validation_runs {
        let prefix = [
            Cell::from(r.candidate.as_str()),
            Cell::from(r.task),
            Cell::from(r.architecture.as_str()),
            Cell::from(r.run),
        ];
        for row in session_rows(&prefix, &r.log, &task_cells(&names, &r.task_values)) {
            push(&mut t, "validation_runs.csv", row)?;
        }
    }
    Ok(t)
}

// ---------------------------------------------------------------------------------------
// validation.csv
// ---------------------------------------------------------------------------------------

/// `validation.csv`: per candidate, its sessions, the mean score that ranked it (−∞ when a
/// session diverged), the CI of its finite scores, and whether it was chosen (the model among
/// models, the fixed λ among fixed λ).
pub fn validation_table(outcome: &Outcome, level: f64) -> Result<Table, ReportError> {
    let mut t = Table::new(&[
        "candidate",
        "kind",
        "horizon",
        "min_split",
        "lambda",
        "criterion",
        "sessions",
        "diverged",
        "score_mean",
        "score_ci",
        "chosen",
    ]);
    let criterion = match outcome.validation.criterion {
        CriterionName::MeanReturn => "mean_return",
        CriterionName::FinalReturn => "final_return",
    };
    for c in &outcome.validation.candidates {
        let (finite, diverged) = finite_part(&c.scores);
        let ci = ci_of_finite(&finite, level, &format!("validation of {}", c.label))?;
        let kind = if c.lambda.is_some() { "fixed" } else { "model" };
        push(
            &mut t,
            "validation.csv",
            vec![
                Cell::from(c.label.as_str()),
                Cell::from(kind),
                c.horizon.map(Cell::from).unwrap_or_else(empty),
                opt(c.min_split),
                opt(c.lambda),
                Cell::from(criterion),
                Cell::from(c.scores.len()),
                Cell::from(diverged),
                Cell::Float(c.mean),
                opt(ci.map(|c| c.half_width)),
                Cell::from(c.chosen),
            ],
        )?;
    }
    Ok(t)
}

// ---------------------------------------------------------------------------------------
// dataset.csv
// ---------------------------------------------------------------------------------------

/// `dataset.csv`: the meta-dataset, one row per tuple ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩ in
/// (session, step) order, with the session's architecture and task.
pub fn dataset_table(outcome: &Outcome) -> Result<Table, ReportError> {
    let names = task_names(outcome.dataset.iter().map(|r| r.task.as_slice()));
    let phi = &outcome.metafeature_names;
    let mut columns: Vec<String> = ["session", "step", "architecture"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    columns.extend(names.iter().map(|n| format!("task_{n}")));
    columns.extend(phi.iter().cloned());
    columns.extend(["lambda".to_string(), "reward".to_string()]);
    columns.extend(phi.iter().map(|n| format!("next_{n}")));
    columns.push("last".to_string());
    let mut t = Table::new(&columns);
    for row in outcome.dataset_rows() {
        let tr = &row.transition;
        if tr.phi.len() != phi.len() || tr.next_phi.len() != phi.len() {
            return Err(ReportError::Inconsistent(format!(
                "dataset session {} step {}: φ has {} and next φ {} values, expected {}",
                row.session,
                row.step,
                tr.phi.len(),
                tr.next_phi.len(),
                phi.len()
            )));
        }
        let mut cells = vec![
            Cell::from(row.session),
            Cell::from(row.step),
            Cell::from(row.architecture),
        ];
        cells.extend(task_cells(&names, row.task));
        cells.extend(tr.phi.iter().map(|&x| Cell::Float(x)));
        cells.push(Cell::Float(tr.lambda));
        cells.push(Cell::Float(tr.reward));
        cells.extend(tr.next_phi.iter().map(|&x| Cell::Float(x)));
        cells.push(Cell::from(tr.last));
        push(&mut t, "dataset.csv", cells)?;
    }
    Ok(t)
}

// ---------------------------------------------------------------------------------------
// summary.md
// ---------------------------------------------------------------------------------------

fn criterion_words(c: CriterionName) -> &'static str {
    match c {
        CriterionName::MeanReturn => "mean return",
        CriterionName::FinalReturn => "final return",
    }
}

fn ci_text(ci: Option<Ci>) -> String {
    match ci {
        Some(c) if c.n >= 2 => fmt_ci(c.mean, c.half_width, DIGITS),
        Some(c) => format!("{} (n = 1)", fmt_sig(c.mean, DIGITS)),
        None => "—".to_string(),
    }
}

/// `summary.md` (see the module doc).
pub fn summary_markdown(spec: &Spec, outcome: &Outcome) -> Result<String, ReportError> {
    let level = outcome.ci_level;
    let criterion = outcome.validation.criterion;
    let best_val = best_fixed_on_validation(outcome);
    let mut o = String::new();
    let _ = writeln!(o, "# Summary: {}\n", outcome.name);
    let total: usize = outcome
        .test
        .iter()
        .flat_map(|a| a.methods.iter())
        .map(|m| m.runs.len())
        .sum();
    let diverged: usize = outcome
        .test
        .iter()
        .flat_map(|a| a.methods.iter())
        .flat_map(|m| m.runs.iter())
        .filter(|r| r.log.stopped.is_some())
        .count();
    let _ = writeln!(o, "- environment: {}", outcome.env);
    let _ = writeln!(
        o,
        "- test: {} runs × {} steps per architecture and method; intervals are two-sided Student t at level {}",
        spec.test.runs,
        spec.test.steps,
        fmt_f64(level)
    );
    let _ = writeln!(
        o,
        "- chosen model (validation, {}): {}",
        criterion_words(criterion),
        outcome.chosen_model.label
    );
    let _ = writeln!(
        o,
        "- best fixed λ on validation: {}",
        best_val.as_deref().unwrap_or("none")
    );
    let _ = writeln!(o, "- diverged test sessions: {diverged} of {total}");

    for arch in &outcome.test {
        let seen = if arch.seen_in_training {
            "seen in training"
        } else {
            "unseen in training"
        };
        let _ = writeln!(o, "\n## {} ({seen})\n", arch.architecture);
        let best_test = best_fixed_on_test(spec, arch, criterion).map(|m| m.method.clone());
        let mut t = Table::new(&[
            "method",
            "mean return",
            "final return",
            "diverged",
            "best fixed",
        ]);
        for m in &arch.methods {
            let what = format!("{} {}", arch.architecture, m.method);
            let mean = ci_of_finite(&run_scores(m, CriterionName::MeanReturn), level, &what)?;
            let fin = ci_of_finite(&run_scores(m, CriterionName::FinalReturn), level, &what)?;
            let div = m.runs.iter().filter(|r| r.log.stopped.is_some()).count();
            let mut marks = Vec::new();
            if best_val.as_deref() == Some(m.method.as_str()) {
                marks.push("validation");
            }
            if best_test.as_deref() == Some(m.method.as_str()) {
                marks.push("test");
            }
            push(
                &mut t,
                "summary.md",
                vec![
                    Cell::from(m.method.as_str()),
                    Cell::Text(ci_text(mean)),
                    Cell::Text(ci_text(fin)),
                    Cell::from(div),
                    Cell::Text(marks.join(", ")),
                ],
            )?;
        }
        o.push_str(&t.to_markdown());

        let Some(meta) = method(arch, "meta") else {
            continue;
        };
        let mut baselines: Vec<(String, &str)> = Vec::new();
        match (&best_val, &best_test) {
            (Some(v), Some(t)) if v == t => baselines.push((v.clone(), "validation, test")),
            (v, t) => {
                if let Some(b) = v {
                    baselines.push((b.clone(), "validation"));
                }
                if let Some(b) = t {
                    baselines.push((b.clone(), "test"));
                }
            }
        }
        if baselines.is_empty() {
            continue;
        }
        let _ = writeln!(
            o,
            "\nmeta − best fixed λ, paired over runs (common random numbers):\n"
        );
        let mut p = Table::new(&[
            "baseline",
            "best on",
            "metric",
            "pairs",
            "difference",
            "t",
            "p",
        ]);
        for (label, on) in baselines {
            let Some(base) = method(arch, &label) else {
                continue;
            };
            for metric in [CriterionName::MeanReturn, CriterionName::FinalReturn] {
                let d = paired_finite(
                    &run_scores(meta, metric),
                    &run_scores(base, metric),
                    level,
                    &format!("{} meta − {label}", arch.architecture),
                )?;
                let (n, diff, tt, pv) = match d {
                    Some(d) if d.n >= 2 => (
                        d.n,
                        fmt_ci(d.mean_diff, d.half_width, DIGITS),
                        fmt_sig(d.t, DIGITS),
                        fmt_sig(d.p_value, 3),
                    ),
                    Some(d) => (
                        d.n,
                        format!("{} (n = 1)", fmt_sig(d.mean_diff, DIGITS)),
                        "—".into(),
                        "—".into(),
                    ),
                    None => (0, "—".into(), "—".into(), "—".into()),
                };
                push(
                    &mut p,
                    "summary.md",
                    vec![
                        Cell::from(label.as_str()),
                        Cell::from(on),
                        Cell::from(criterion_words(metric)),
                        Cell::from(n),
                        Cell::Text(diff),
                        Cell::Text(tt),
                        Cell::Text(pv),
                    ],
                )?;
            }
        }
        o.push_str(&p.to_markdown());
    }
    Ok(o)
}

// ---------------------------------------------------------------------------------------
// figures/*.svg
// ---------------------------------------------------------------------------------------

/// `mlp(2,32)` → `mlp-2-32`: lowercase ASCII letters and digits, runs of anything else as
/// one `-`.
pub fn slug(label: &str) -> String {
    let mut s = String::new();
    for c in label.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    let s = s.trim_matches('-').to_string();
    if s.is_empty() {
        "architecture".to_string()
    } else {
        s
    }
}

/// The methods a figure shows, with their legend names: meta, the best fixed λ on
/// validation (and on test when it differs), random, the schedules.
fn figure_methods<'a>(
    spec: &Spec,
    outcome: &Outcome,
    arch: &'a TestArchitecture,
) -> Vec<(&'a TestMethod, String)> {
    let best_val = best_fixed_on_validation(outcome);
    let best_test = best_fixed_on_test(spec, arch, outcome.validation.criterion);
    let mut out = Vec::new();
    for m in &arch.methods {
        let is_val = best_val.as_deref() == Some(m.method.as_str());
        let is_test = best_test.is_some_and(|b| b.method == m.method);
        let name = match (is_val, is_test) {
            (true, true) => format!("{} (best on validation and test)", m.method),
            (true, false) => format!("{} (best on validation)", m.method),
            (false, true) => format!("{} (best on test)", m.method),
            _ if fixed_lambda(spec, &m.method).is_some() => continue,
            _ => m.method.clone(),
        };
        out.push((m, name));
    }
    out
}

fn series(name: &str, stats: &[StepStats], lambda: bool) -> Series {
    let mut points = Vec::new();
    let mut band = Vec::new();
    for s in stats {
        let ci = if lambda { s.lambda } else { s.ret };
        if lambda && ci.is_none() && s.step + 1 == stats.len() {
            continue; // no λ at the last step
        }
        let x = s.step as f64;
        match ci {
            Some(c) => {
                points.push((x, c.mean));
                band.push((c.lo(), c.hi()));
            }
            None => {
                points.push((x, f64::NAN));
                band.push((f64::NAN, f64::NAN));
            }
        }
    }
    Series {
        name: name.to_string(),
        points,
        band: Some(band),
    }
}

/// Every figure: `(file name, SVG)`, two per test architecture.
pub fn figures(spec: &Spec, outcome: &Outcome) -> Result<Vec<(String, String)>, ReportError> {
    let mut out = Vec::new();
    let mut used: BTreeMap<String, usize> = BTreeMap::new();
    for arch in &outcome.test {
        let base = slug(&arch.architecture);
        let n = used.entry(base.clone()).or_insert(0);
        *n += 1;
        let name = if *n == 1 { base } else { format!("{base}-{n}") };
        let seen = if arch.seen_in_training {
            "seen"
        } else {
            "unseen"
        };
        let mut ret = LinePlot {
            title: format!("{}: {} ({seen}), return", outcome.env, arch.architecture),
            x_label: "step".into(),
            y_label: format!(
                "mean return ({}% CI)",
                fmt_sig(outcome.ci_level * 100.0, DIGITS)
            ),
            series: Vec::new(),
            log_y: false,
        };
        let mut lam = LinePlot {
            title: format!(
                "{}: {} ({seen}), λ per step",
                outcome.env, arch.architecture
            ),
            x_label: "step".into(),
            y_label: "λ (mean over runs, log scale)".into(),
            series: Vec::new(),
            log_y: true,
        };
        for (m, legend) in figure_methods(spec, outcome, arch) {
            let stats = curve_stats(m, spec.test.steps, outcome.ci_level)?;
            ret.series.push(series(&legend, &stats, false));
            lam.series.push(series(&legend, &stats, true));
        }
        for (suffix, plot) in [("return", ret), ("lambda", lam)] {
            let file = format!("figures/{name}-{suffix}.svg");
            let svg = plot.to_svg().map_err(|source| ReportError::Plot {
                file: file.clone(),
                source,
            })?;
            out.push((file, svg));
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------
// manifest.json
// ---------------------------------------------------------------------------------------

#[derive(Serialize)]
struct Target<'a> {
    arch: &'a str,
    os: &'a str,
}

#[derive(Serialize)]
struct Manifest<'a> {
    spec_name: &'a str,
    profile: Option<&'a str>,
    trmeta_version: &'a str,
    spec_hash: &'a str,
    master_seed: u64,
    git_commit: Option<&'a str>,
    rustc: Option<&'a str>,
    target: Target<'a>,
    cpu_features: &'a [String],
    threads: Option<usize>,
    /// Relative path → SHA-256 hex of every other output file.
    files: BTreeMap<&'a str, String>,
    spec_toml: &'a str,
}

fn manifest_json(outcome: &Outcome, facts: &RunFacts, files: &[(String, Vec<u8>)]) -> String {
    let m = Manifest {
        spec_name: &outcome.name,
        profile: facts.profile.as_deref(),
        trmeta_version: &outcome.version,
        spec_hash: &outcome.spec_hash,
        master_seed: outcome.seed,
        git_commit: facts.git_commit.as_deref(),
        rustc: facts.rustc.as_deref(),
        target: Target {
            arch: &facts.target_arch,
            os: &facts.target_os,
        },
        cpu_features: &facts.cpu_features,
        threads: facts.threads,
        files: files
            .iter()
            .map(|(n, b)| (n.as_str(), sha256_hex(b)))
            .collect(),
        spec_toml: &outcome.spec_toml,
    };
    // Plain strings, integers and maps with string keys: serialization cannot fail.
    let mut s =
        serde_json::to_string_pretty(&m).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"));
    s.push('\n');
    s
}
