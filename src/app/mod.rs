//! What the `trmeta` subcommands do beyond parsing arguments: where results and golden files
//! live, the run budget, the machine facts of the manifest, and the `run`, `check`, `bless`,
//! `report`, `rollout` and `slurm` flows built from the library's rooms (on the lowered
//! [`Experiment`]; only `src/main.rs` loads and lowers the spec). `src/main.rs` parses, calls
//! one function here per subcommand, prints and maps [`AppError`] to exit codes.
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

mod limits;
mod paths;
mod slurm;
mod sweep;
mod validate;

pub use limits::{check_memory, memory_limit, within_bound};
pub use paths::{output_dir, output_file, Layout};
pub use validate::{validate, Validation};

pub use slurm::{render_slurm, SlurmOptions};
pub use sweep::{
    experiments as sweep_experiments, point_origin, render_sharing, run_sweep, sharing, sweep_dir,
    write_comparison, StageSharing, SweepRun,
};

use crate::coords;
use crate::engine::{self, Options, Run};
use crate::env::Env;
use crate::experiment::Experiment;
use crate::golden;
use crate::plan::estimate::{total_cpu_s, Counts};
use crate::plan::{self, Stage};
use crate::report::{self, RunFacts, Written};
use crate::rng::Rng;
use crate::rollout;
use crate::seed;
use crate::spec::{self, ArchitectureSpec, SpecError, MAX_HIDDEN_LAYERS, MAX_HIDDEN_WIDTH};
use crate::stages;
use crate::store::Store;

/// Plans estimated above this much CPU need `--yes` (see `plan/estimate.rs`).
pub use crate::plan::estimate::BUDGET_CPU_S;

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

/// Every file name `bless` writes into a golden directory: [`GOLDEN_COPY`] and each
/// [`GOLDEN_DIGEST`] as `<name>.sha256`. A golden directory holding anything else is not
/// trmeta's (bless refuses it), and bless removes only these names.
pub const GOLDEN_FILES: &[&str] = &[
    "aggregates.csv",
    "claims.md",
    "curves.csv",
    "dataset.csv.sha256",
    "figures.csv",
    "importance.csv",
    "pooled.csv",
    "replicates.csv",
    "scores.csv",
    "summary.md",
    "validation.csv",
];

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
        GOLDEN_FILES.contains(&f)
    })
    .map_err(|e| AppError::Other(format!("bless {}: {e}", golden.display())))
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

/// Parses `name=value,…` task overrides against the environment's parameter names; an unknown
/// name is a usage error with the nearest known name.
pub fn parse_task(text: &str, known: &[&str]) -> Result<Vec<(String, f64)>, AppError> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = part.split_once('=').ok_or_else(|| {
            AppError::Usage(format!("--task: expected NAME=VALUE, found `{part}`"))
        })?;
        let name = name.trim();
        if !known.contains(&name) {
            let mut m = format!(
                "--task: unknown task parameter `{name}` (known: {})",
                known.join(", ")
            );
            if let Some(n) = spec::nearest(name, known) {
                m.push_str(&format!("; did you mean `{n}`?"));
            }
            return Err(AppError::Usage(m));
        }
        let v: f64 = value.trim().parse().map_err(|_| {
            AppError::Usage(format!("--task: `{name}` needs a number, found `{value}`"))
        })?;
        if !v.is_finite() {
            return Err(AppError::Usage(format!(
                "--task: `{name}` must be finite, found `{value}`"
            )));
        }
        if out.iter().any(|(n, _)| n == name) {
            return Err(AppError::Usage(format!("--task: `{name}` given twice")));
        }
        out.push((name.to_string(), v));
    }
    Ok(out)
}

/// Parses an architecture in spec syntax, `{ hidden = [16], activation = "tanh" }`.
pub fn parse_architecture(text: &str) -> Result<ArchitectureSpec, AppError> {
    #[derive(serde::Deserialize)]
    struct Wrap {
        a: ArchitectureSpec,
    }
    let w: Wrap = toml::from_str(&format!("a = {text}")).map_err(|e| {
        AppError::Usage(format!(
            "--architecture: expected an inline table such as `{{ hidden = [16] }}`: {}",
            e.message()
        ))
    })?;
    // The spec's own bounds: a typo should not allocate gigabytes.
    if w.a.hidden.len() > MAX_HIDDEN_LAYERS {
        return Err(AppError::Usage(format!(
            "--architecture: at most {MAX_HIDDEN_LAYERS} hidden layers, found {}",
            w.a.hidden.len()
        )));
    }
    if let Some(h) =
        w.a.hidden
            .iter()
            .find(|h| **h == 0 || **h > MAX_HIDDEN_WIDTH)
    {
        return Err(AppError::Usage(format!(
            "--architecture: hidden-layer width must be in 1..={MAX_HIDDEN_WIDTH}, found {h}"
        )));
    }
    Ok(w.a)
}

/// The most episodes `trmeta rollout` rolls out: an inspection command, not a stage; 10 000
/// episodes of a 200-step Cartpole are 2 million rows of CSV.
const MAX_ROLLOUT_EPISODES: usize = 10_000;

/// `trmeta rollout`: one task drawn from the training distribution (stream
/// `derive(spec seed, [command=rollout, seed=S])`, then `[stream=task|policy|rollout]`) with
/// `task` overrides, a fresh policy of `architecture` (default: the first training one),
/// `episodes` trajectories; returns the inspection CSV.
pub fn rollout_csv(
    x: &Experiment,
    task: Option<&str>,
    architecture: Option<&str>,
    episodes: usize,
    seed: u64,
) -> Result<String, AppError> {
    if episodes == 0 || episodes > MAX_ROLLOUT_EPISODES {
        return Err(AppError::Usage(format!(
            "--episodes must be in 1..={MAX_ROLLOUT_EPISODES}, found {episodes}"
        )));
    }
    let overrides = match task {
        Some(t) => parse_task(t, &x.env.param_names())?,
        None => Vec::new(),
    };
    let arch = match architecture {
        Some(a) => parse_architecture(a)?.to_architecture(),
        None => x
            .architectures
            .train
            .first()
            .map(|w| w.architecture.clone())
            .ok_or_else(|| AppError::Usage("the spec has no training architecture".into()))?,
    };
    let base = seed::derive(x.seed, &coords![("command", "rollout"), ("seed", seed)]);
    let mut values = x
        .tasks
        .train
        .sample(&mut Rng::new(seed::stream(base, "task")));
    for (name, v) in overrides {
        match values.iter_mut().find(|(n, _)| *n == name) {
            Some(slot) => slot.1 = v,
            None => values.push((name, v)),
        }
    }
    let params: Vec<(&str, f64)> = values.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let env = Env::of(&x.env, &params).map_err(AppError::Usage)?;
    let policy = stages::init_policy(&x.session, &env, &arch, seed::stream(base, "policy"));
    let batch = rollout::rollout(
        &env,
        &policy,
        episodes,
        x.session.horizon,
        x.session.gamma,
        &mut Rng::new(seed::stream(base, "rollout")),
    );
    Ok(rollout::inspection_csv(&env, &batch))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_overrides_parse_and_unknown_names_suggest_the_nearest() {
        let known = ["friction", "putter_length"];
        let v = parse_task("friction=0.1, putter_length=0.8", &known).expect("parses");
        assert_eq!(
            v,
            vec![
                ("friction".to_string(), 0.1),
                ("putter_length".to_string(), 0.8)
            ]
        );
        let Err(AppError::Usage(m)) = parse_task("fricton=0.1", &known) else {
            panic!("expected a usage error");
        };
        assert!(m.contains("did you mean `friction`"), "{m}");
        assert!(matches!(
            parse_task("friction=abc", &known),
            Err(AppError::Usage(_))
        ));
        assert!(matches!(
            parse_task("friction=0.1,friction=0.2", &known),
            Err(AppError::Usage(_))
        ));
    }

    #[test]
    fn architectures_parse_in_spec_syntax_and_reject_zero_widths() {
        let a = parse_architecture("{ hidden = [16, 8] }").expect("parses");
        assert_eq!(a.hidden, vec![16, 8]);
        assert!(parse_architecture("{ hidden = [0] }").is_err());
        assert!(parse_architecture("{ hiden = [4] }").is_err());
        assert!(parse_architecture("[16]").is_err());
    }

    #[test]
    fn golden_files_are_the_copied_files_and_the_digests() {
        let mut expected: Vec<String> = GOLDEN_COPY.iter().map(|f| f.to_string()).collect();
        expected.extend(GOLDEN_DIGEST.iter().map(|f| format!("{f}.sha256")));
        expected.sort();
        assert_eq!(
            GOLDEN_FILES,
            expected.iter().map(String::as_str).collect::<Vec<_>>()
        );
    }

    #[test]
    fn stages_parse_by_name() {
        assert_eq!(parse_stage("train"), Ok(Stage::Train));
        assert!(parse_stage("tset").is_err());
    }
}
