//! Golden runs: a complete run in a fresh temporary store, its golden view (what golden
//! keeps of a results directory: [`GOLDEN_COPY`] verbatim, [`GOLDEN_DIGEST`] as digest
//! lines), and `trmeta check` / `trmeta bless` against a golden directory.

use std::path::{Path, PathBuf};

use crate::engine::{Options, Run};
use crate::experiment::Experiment;
use crate::golden;
use crate::report::RunFacts;

use super::{
    check_memory, gather_facts, golden_dir, machine_threads, output_dir, run_and_write, AppError,
    Layout, RunRequest,
};

/// Result files golden keeps verbatim.
pub const GOLDEN_COPY: &[&str] = &[
    "aggregates.csv",
    "claims.md",
    "curves.csv",
    "figures.csv",
    "importance.csv",
    "pooled.csv",
    "replicates.csv",
    "scores.csv",
    "summary.md",
    "validation.csv",
];

/// Result files golden keeps as a `<name>.sha256` digest line.
pub const GOLDEN_DIGEST: &[&str] = &["dataset.csv"];

/// Every file name `bless` writes into a golden directory, sorted: [`GOLDEN_COPY`] and each
/// [`GOLDEN_DIGEST`] as `<name>.sha256`. A golden directory holding anything else is not
/// trmeta's (bless refuses it), and bless removes only these names.
pub fn golden_files() -> Vec<String> {
    let mut names: Vec<String> = GOLDEN_COPY.iter().map(|f| f.to_string()).collect();
    names.extend(GOLDEN_DIGEST.iter().map(|f| format!("{f}.sha256")));
    names.sort();
    names
}

/// Whether `bless` writes a file of this name ([`golden_files`]).
pub fn is_golden_file(name: &str) -> bool {
    GOLDEN_COPY.contains(&name)
        || GOLDEN_DIGEST
            .iter()
            .any(|f| name.strip_suffix(".sha256") == Some(f))
}

/// A complete run in a fresh temporary store, its results and its golden view (in temporary
/// directories dropped with the value).
pub struct GoldenRun {
    /// Kept so the temporary directories live as long as the view is read.
    _store: tempfile::TempDir,
    _results: tempfile::TempDir,
    view: tempfile::TempDir,
    /// The files golden holds, sorted (see [`GOLDEN_COPY`], [`GOLDEN_DIGEST`]).
    pub names: Vec<String>,
    /// The engine's stats of the run.
    pub run: Run,
}

impl GoldenRun {
    /// The directory holding the golden view of the run.
    pub fn view(&self) -> &Path {
        self.view.path()
    }

    fn name_refs(&self) -> Vec<&str> {
        self.names.iter().map(String::as_str).collect()
    }
}

fn temp_dir(what: &str) -> Result<tempfile::TempDir, AppError> {
    tempfile::TempDir::new()
        .map_err(|e| AppError::Other(format!("cannot create a temporary {what} directory: {e}")))
}

/// Runs `spec` in a fresh temporary store (or in `reuse`, a store whose artifacts it may
/// reuse) and builds its golden view.
pub fn golden_run(
    x: &Experiment,
    threads: Option<usize>,
    quiet: bool,
    facts: &RunFacts,
    reuse: Option<&Path>,
) -> Result<GoldenRun, AppError> {
    let store = temp_dir("store")?;
    let results = temp_dir("results")?;
    let view = temp_dir("golden view")?;
    let mut opts = Options::new(reuse.unwrap_or(store.path()));
    opts.threads = threads;
    opts.quiet = quiet;
    let r = run_and_write(x, &opts, results.path(), facts)?;
    let names = golden::golden_view(results.path(), view.path(), GOLDEN_COPY, GOLDEN_DIGEST)
        .map_err(|e| AppError::Other(format!("golden view: {e}")))?;
    Ok(GoldenRun {
        _store: store,
        _results: results,
        view,
        names,
        run: r.run,
    })
}

/// [`golden_run`] of a request (`bless --store`: `reuse`), after its memory check, with the
/// manifest's facts of the request.
pub fn golden_run_of(
    x: &Experiment,
    req: &RunRequest,
    reuse: Option<&Path>,
) -> Result<GoldenRun, AppError> {
    check_memory(x, &req.origin, req.threads.unwrap_or_else(machine_threads))?;
    let facts = gather_facts(req.profile.as_deref(), &req.sets, req.threads);
    golden_run(x, req.threads, req.quiet, &facts, reuse)
}

/// [`bless`], in words: what changed (or `unchanged`), then how many files went where.
pub fn bless_text(golden: &Path, run: &GoldenRun) -> Result<String, AppError> {
    let mut s = bless(golden, run)?;
    if !s.ends_with('\n') {
        s.push('\n');
    }
    s.push_str(&format!(
        "blessed {} files into {}\n",
        run.names.len(),
        golden.display()
    ));
    Ok(s)
}

/// `<root>/<spec name>/<profile or default>/` checked as a golden directory (the root may
/// hold anything; the directory only golden files).
pub fn golden_target(root: &Path, name: &str, profile: Option<&str>) -> Result<PathBuf, AppError> {
    let root = output_dir(root, "golden root", Layout::Root)?;
    let golden = golden_dir(&root, name, profile);
    output_dir(&golden, "golden directory", Layout::Golden)
}

/// What `trmeta check` found.
pub enum Checked {
    /// Every file matches (how many).
    Match(usize),
    /// The mismatch report a reviewer reads.
    Mismatch(String),
    /// No golden files for the spec: what to run first.
    NoGolden(String),
}

/// `trmeta check` of the spec given as `spec` (with `profile`) against `golden`: the
/// tolerance checked (a finite number ≥ 0, else a usage error), then, when `golden` holds
/// files, a fresh run (`run`) compared with them.
pub fn check_golden(
    golden: &Path,
    spec: &str,
    profile: Option<&str>,
    tolerance: Option<f64>,
    run: impl FnOnce() -> Result<GoldenRun, AppError>,
) -> Result<Checked, AppError> {
    if let Some(t) = tolerance.filter(|t| !(t.is_finite() && *t >= 0.0)) {
        return Err(AppError::Usage(format!(
            "--tolerance must be a finite number ≥ 0, found {t}"
        )));
    }
    let no_golden = |dir: &Path| {
        Checked::NoGolden(format!(
            "no golden files in {}; run `trmeta bless {spec}{}` first",
            dir.display(),
            profile
                .map(|p| format!(" --profile {p}"))
                .unwrap_or_default()
        ))
    };
    if !has_golden(golden)? {
        return Ok(no_golden(golden));
    }
    let run = run()?;
    Ok(match check(golden, &run, tolerance)? {
        CheckResult::NoGolden(dir) => no_golden(&dir),
        CheckResult::Compared(cmp) if cmp.is_match() => Checked::Match(cmp.files.len()),
        CheckResult::Compared(cmp) => Checked::Mismatch(cmp.render()),
    })
}

/// Whether `golden` holds any file (`check` says so before spending a run on it).
pub fn has_golden(golden: &Path) -> Result<bool, AppError> {
    golden::list_files(golden)
        .map(|f| !f.is_empty())
        .map_err(|e| AppError::Other(format!("golden files: {e}")))
}

/// What `trmeta check` found.
pub enum CheckResult {
    /// No golden directory (or no file in it) for this spec and profile.
    NoGolden(PathBuf),
    /// The comparison; `is_match()` decides the exit status.
    Compared(golden::Comparison),
}

/// Compares a fresh run's golden view with `golden` (byte-exact unless `tolerance`).
pub fn check(
    golden: &Path,
    run: &GoldenRun,
    tolerance: Option<f64>,
) -> Result<CheckResult, AppError> {
    let existing =
        golden::list_files(golden).map_err(|e| AppError::Other(format!("golden files: {e}")))?;
    if existing.is_empty() {
        return Ok(CheckResult::NoGolden(golden.to_path_buf()));
    }
    let cmp = golden::compare_dirs(golden, run.view(), Some(&run.name_refs()), tolerance)
        .map_err(|e| AppError::Other(format!("golden comparison: {e}")))?;
    Ok(CheckResult::Compared(cmp))
}

/// Writes the run's golden view into `golden`; returns the diff of what changed or
/// `"unchanged"`.
pub fn bless(golden: &Path, run: &GoldenRun) -> Result<String, AppError> {
    golden::bless(golden, run.view(), Some(&run.name_refs()), |f| {
        is_golden_file(f)
    })
    .map_err(|e| AppError::Other(format!("bless {}: {e}", golden.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_files_are_the_copied_files_and_the_digests() {
        let names = golden_files();
        assert!(names.windows(2).all(|w| w[0] < w[1]), "sorted: {names:?}");
        assert_eq!(names.len(), GOLDEN_COPY.len() + GOLDEN_DIGEST.len());
        assert!(names.iter().all(|n| is_golden_file(n)));
        assert!(is_golden_file("dataset.csv.sha256") && is_golden_file("summary.md"));
        // The digested file itself, the manifest and the figures are not golden.
        for n in [
            "dataset.csv",
            "manifest.json",
            "runs.csv",
            "figures",
            "x.sha256",
        ] {
            assert!(!is_golden_file(n), "{n}");
        }
    }
}
