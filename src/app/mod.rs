//! What the `trmeta` subcommands do beyond parsing arguments, built from the library's rooms on
//! the lowered [`Experiment`] (only `src/main.rs` loads and lowers the spec): `run`, a sweep's
//! points and `report` (`run.rs`, `sweep.rs`), `check` and `bless` (`golden.rs`), `compare`,
//! `aggregate` and `figures` (`results.rs`), `plan` and `columns` (`inspect.rs`), `rollout`
//! (`rollout.rs`), `slurm` (`slurm.rs`), `validate` (`validate.rs`); where results and golden
//! files live, the run budget and memory limits, the machine facts of the manifest.
//! `src/main.rs` parses, calls one function here per subcommand, prints what it returns and
//! maps [`AppError`] to exit codes: every flow is reachable by tests without the CLI.
//!
//! **Paths.** Results go to `results/<spec name>/<profile or "default">/`, golden files to
//! `golden/<spec name>/<profile or "default">/`, artifacts to `runs/`, all relative to the
//! working directory unless given. Nothing in a table depends on these paths.
//!
//! **Budget.** A plan estimated at more than [`BUDGET_CPU_S`] of CPU (all of its work, see
//! `plan/estimate.rs`) is refused unless `--yes`: Elikoeidis and Minigolf at paper scale stay
//! below it, Cartpole's paper run (50 minutes) asks first, a mistyped `--set dataset.sessions`
//! does not start a week-long sweep.
//!
//! **Golden view.** `check` and `bless` keep [`GOLDEN_COPY`] verbatim and a SHA-256 line of
//! [`GOLDEN_DIGEST`] (`dataset.csv.sha256`); the manifest (machine facts), `runs.csv`,
//! `validation_runs.csv` and the figures are not golden. `check` is about bytes only: a
//! failing claim does not make it fail (the claims' verdicts are compared as `claims.md`).
//!
//! **report.** The engine has no mode that computes nothing; `report` first asks
//! [`engine::explain`] whether every job is cached and refuses otherwise, then runs the engine
//! normally (which then finds every artifact cached and computes nothing).

use std::fmt;
use std::path::{Path, PathBuf};

mod golden;
mod inspect;
mod limits;
mod paths;
mod results;
mod rollout;
mod run;
mod slurm;
mod sweep;
mod validate;

pub use golden::{
    bless, bless_text, check, check_golden, golden_files, golden_run, golden_run_of, golden_target,
    has_golden, is_golden_file, CheckResult, Checked, GoldenRun, GOLDEN_COPY, GOLDEN_DIGEST,
};
pub use inspect::{columns_text, explain_text, plan_text};
pub use limits::{check_memory, memory_limit, within_bound};
pub use paths::{output_dir, output_file, Layout};
pub use results::{
    aggregate, compare, figures, Aggregated, Comparison, AGGREGATE_FILES, COMPARE_FILES,
};
pub use rollout::{parse_architecture, parse_task, rollout_csv};
pub use run::{
    read_back, rewrite, rewrite_text, run, run_points, run_text, stats_text, sweep_text, RunRequest,
};
pub use validate::{validate, Validation};

pub use slurm::{render_slurm, slurm_script, write_script, SlurmOptions, SlurmRequest};
pub use sweep::{
    experiments as sweep_experiments, point_origin, render_sharing, run_sweep, sharing, sweep_dir,
    write_comparison, StageSharing, SweepRun,
};

use crate::engine::{self, Options, Run};
use crate::experiment::Experiment;
use crate::plan::estimate::{total_cpu_s, Counts};
use crate::plan::{self, Stage};
use crate::report::{self, RunFacts, Written};
use crate::spec::SpecError;
use crate::store::Store;

/// Plans estimated above this much CPU need `--yes` (see `plan/estimate.rs`).
pub use crate::plan::estimate::BUDGET_CPU_S;

/// Why a subcommand failed.
#[derive(Debug)]
pub enum AppError {
    /// A bad spec or `--set` (exit 2).
    Spec(SpecError),
    /// A bad argument other than the spec (`--task`, `--architecture`): exit 2.
    Usage(String),
    /// Everything else (engine, store, report, golden I/O, budget): exit 1.
    Other(String),
}

impl fmt::Display for AppError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AppError::Spec(e) => write!(f, "{e}"),
            AppError::Usage(m) | AppError::Other(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for AppError {}

impl From<SpecError> for AppError {
    fn from(e: SpecError) -> Self {
        AppError::Spec(e)
    }
}

impl From<engine::EngineError> for AppError {
    fn from(e: engine::EngineError) -> Self {
        AppError::Other(e.to_string())
    }
}

impl From<report::ReportError> for AppError {
    fn from(e: report::ReportError) -> Self {
        AppError::Other(e.to_string())
    }
}

/// `<profile>` or `default`: the last component of the results and golden directories.
pub fn profile_dir_name(profile: Option<&str>) -> &str {
    profile.unwrap_or("default")
}

/// `results/<spec name>/<profile or default>/`, or `…/<profile>+<hash of the overrides>/`
/// when there are `--set` overrides.
pub fn default_results_dir(name: &str, profile: Option<&str>, sets: &[String]) -> PathBuf {
    let mut dir = profile_dir_name(profile).to_string();
    if !sets.is_empty() {
        // Overrides get their own directory, named by a hash of them (in order), so that a
        // `--set` run never writes over the profile's results; the manifest lists them.
        let hash = crate::store::sha256_hex(sets.join("\n").as_bytes());
        dir.push('+');
        dir.push_str(&hash[..8]);
    }
    Path::new("results").join(name).join(dir)
}

/// `<root>/<spec name>/<profile or default>/`.
pub fn golden_dir(root: &Path, name: &str, profile: Option<&str>) -> PathBuf {
    root.join(name).join(profile_dir_name(profile))
}

/// A stage by name (`collect`, `train`, `validate`, `test`), for `run --stage`.
pub fn parse_stage(s: &str) -> Result<Stage, String> {
    Stage::ALL
        .into_iter()
        .find(|st| st.name() == s)
        .ok_or_else(|| {
            let names: Vec<&str> = Stage::ALL.iter().map(|st| st.name()).collect();
            format!("unknown stage `{s}` (expected one of {})", names.join(", "))
        })
}

/// The most worker threads a command accepts.
pub const MAX_THREADS: usize = 1024;

/// `--threads N`, 1 ≤ N ≤ [`MAX_THREADS`] (a bad value is a usage error, exit 2).
pub fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number of threads, found `{s}`"))?;
    if n == 0 || n > MAX_THREADS {
        return Err(format!("must be in 1..={MAX_THREADS}, found {n}"));
    }
    Ok(n)
}

/// `--shard I/N`, 0 ≤ I < N (a bad value is a usage error, exit 2).
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("expected I/N, found `{s}`"))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| format!("bad shard index `{i}`"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("bad shard count `{n}`"))?;
    if n == 0 || i >= n {
        return Err(format!("need 0 ≤ I < N, found {i}/{n}"));
    }
    Ok((i, n))
}

/// On a terminal, asks whether to run a plan over the budget (`what` says why); off one (a
/// script, Slurm, CI) the answer is no, and the error says to pass `--yes`.
pub fn ask_on_terminal(what: &str) -> bool {
    use std::io::{BufRead, IsTerminal, Write};
    if !(std::io::stdin().is_terminal() && std::io::stderr().is_terminal()) {
        return false;
    }
    eprint!("{what}.\nRun it anyway? [y/N] ");
    let _ = std::io::stderr().flush();
    let mut answer = String::new();
    if std::io::stdin().lock().read_line(&mut answer).is_err() {
        return false;
    }
    matches!(answer.trim(), "y" | "Y" | "yes" | "Yes")
}

/// Refuses a plan estimated above [`BUDGET_CPU_S`] of CPU unless `yes` or `ask` (given what
/// the plan costs) says to go on. It reads the plan's [`Counts`] only, so a refusal costs
/// no job, whatever the plan's size.
pub fn check_budget(
    counts: &Counts,
    yes: bool,
    ask: impl FnOnce(&str) -> bool,
) -> Result<(), AppError> {
    let cpu = total_cpu_s(counts);
    if cpu <= BUDGET_CPU_S || yes {
        return Ok(());
    }
    let total = counts.total();
    let what = format!(
        "the plan is estimated at {:.1} CPU-hours ({} jobs, {:.3e} environment steps, {} TRPO \
         updates, {} forests), over the budget of {:.0} CPU-hour",
        cpu / 3600.0,
        counts.job_count(),
        total.env_steps as f64,
        total.trpo_updates,
        total.forests,
        BUDGET_CPU_S / 3600.0,
    );
    if ask(&what) {
        return Ok(());
    }
    Err(AppError::Other(format!(
        "{what}; check `trmeta plan` and rerun with --yes to run it anyway"
    )))
}

/// The manifest's facts: provenance fixed when trmeta was built (commit, dirty flag, rustc,
/// target features; `build.rs`), the run's own (profile, `--set` overrides, command line,
/// threads) and the detected CPU features (for the record only).
pub fn gather_facts(profile: Option<&str>, sets: &[String], threads: Option<usize>) -> RunFacts {
    let mut facts = RunFacts::new();
    facts.profile = profile.map(str::to_string);
    facts.sets = sets.to_vec();
    let known = |s: &'static str| (!s.is_empty()).then(|| s.to_string());
    facts.git_commit = known(env!("TRMETA_BUILD_COMMIT"));
    facts.git_dirty = match env!("TRMETA_BUILD_DIRTY") {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    };
    facts.rustc = known(env!("TRMETA_BUILD_RUSTC"));
    facts.target_features = env!("TRMETA_BUILD_TARGET_FEATURES")
        .split(',')
        .filter(|f| !f.is_empty())
        .map(str::to_string)
        .collect();
    facts.command_line = std::env::args().collect();
    facts.cpu_features = cpu_features();
    facts.threads = threads.or_else(|| Some(machine_threads()));
    facts
}

/// The cores this machine offers (1 when unknown): the default of `--threads`.
pub fn machine_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// CPU features detected at run time. Detection only: no code path depends on them.
fn cpu_features() -> Vec<String> {
    #[allow(unused_mut)]
    let mut v: Vec<String> = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        macro_rules! detect {
            ($($f:tt),*) => {
                $(if std::is_x86_feature_detected!($f) { v.push($f.to_string()); })*
            };
        }
        detect!(
            "sse2", "sse3", "ssse3", "sse4.1", "sse4.2", "popcnt", "avx", "avx2", "fma", "bmi1",
            "bmi2", "avx512f"
        );
    }
    v
}

/// What [`run_and_write`] did.
pub struct RunResult {
    /// The engine's run (stats, corruptions, outcome).
    pub run: Run,
    /// What was written; `None` for a sharded or stage-limited run.
    pub written: Option<Written>,
}

/// Runs the engine and, when the run produced its outcome (complete, unsharded), writes every
/// result file into `results`.
pub fn run_and_write(
    x: &Experiment,
    opts: &Options,
    results: &Path,
    facts: &RunFacts,
) -> Result<RunResult, AppError> {
    let plan = plan::build(x);
    let run = engine::run(&plan, opts)?;
    let written = match &run.outcome {
        Some(outcome) => Some(report::write_results(outcome, results, facts)?),
        None if opts.shard.is_none() && opts.last_stage.is_none() => {
            return Err(AppError::Other(
                "the run ended without an outcome (jobs left undone)".into(),
            ))
        }
        None => None,
    };
    Ok(RunResult { run, written })
}

/// `trmeta report`: refuses unless every job of the plan is cached in `store_dir`, then runs
/// the engine (computing nothing) and rewrites the results.
pub fn report(
    x: &Experiment,
    store_dir: &Path,
    results: &Path,
    threads: Option<usize>,
    facts: &RunFacts,
) -> Result<Written, AppError> {
    let plan = plan::build(x);
    let store = Store::open(store_dir)?;
    let ex = engine::explain(&plan, &store)?;
    let missing: usize = ex.iter().map(|s| s.jobs - s.cached).sum();
    if missing > 0 {
        return Err(AppError::Other(format!(
            "{missing} jobs not computed; run `trmeta run` first\n{}",
            engine::render_explain(&ex)
        )));
    }
    let mut opts = Options::new(store_dir);
    opts.threads = threads;
    opts.quiet = true;
    let r = run_and_write(x, &opts, results, facts)?;
    r.written
        .ok_or_else(|| AppError::Other("the run produced no results".into()))
}

impl From<crate::store::StoreError> for AppError {
    fn from(e: crate::store::StoreError) -> Self {
        AppError::Other(format!("store: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_parse_by_name() {
        assert_eq!(parse_stage("train"), Ok(Stage::Train));
        assert!(parse_stage("tset").is_err());
    }
}
