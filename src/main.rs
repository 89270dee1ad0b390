//! The `trmeta` command line: a thin shell over the library.
//!
//! `main` parses arguments, calls one library function per subcommand, and maps errors to
//! exit codes in one place ([`fail`]): 2 for a bad spec or usage, 1 for a failed run (engine,
//! store, report, budget), a required claim that fails, or a golden mismatch. The flows live
//! in [`trmeta::app`].

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use trmeta::app::{self, AppError, Layout};
use trmeta::engine::{self, Options};
use trmeta::experiment::{self, Experiment};
use trmeta::plan::Stage;
use trmeta::spec::{self, SpecError};

/// Declarative experiment specs for Trust Region Meta Learning (FQI-chosen TRPO trust
/// regions): validate, plan, run, and check results against golden tables.
#[derive(Parser, Debug)]
#[command(name = "trmeta", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check specs (and every profile they define) without running anything.
    Validate {
        /// Spec files.
        #[arg(required = true)]
        specs: Vec<PathBuf>,
        /// Check only this profile (deep-merged over each spec), not every one.
        #[arg(long, value_name = "NAME")]
        profile: Option<String>,
        /// Override one value before checking, as for `run` (then only the top level, or
        /// `--profile`, is checked). Repeatable.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
    },
    /// Print the JSON Schema (draft-07) of spec files (`--model`: of model files).
    Schema {
        /// The schema of environment model files (`specs/envs/*.toml`).
        #[arg(long)]
        model: bool,
    },
    /// Render the SVG figures from a results (or golden) directory's figures.csv alone (a
    /// sweep's: from its compare.csv).
    Figures {
        /// The directory holding figures.csv.
        dir: PathBuf,
        /// Where the SVGs go (default: DIR/figures/).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Put result directories side by side: the spec values that differ, each claim's key
    /// numbers (compare.md on stdout; compare.csv and compare.md into --out).
    Compare {
        /// Results directories (each with manifest.json and claims.csv).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Also write compare.csv and compare.md here.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Aggregate the test scores of several results (or golden) directories at once, one
    /// stratum per environment × test architecture (aggregates.md on stdout; aggregates.csv,
    /// aggregates.md and profile.svg into --out).
    Aggregate(AggregateArgs),
    /// Print the column dictionary of the result tables (every CSV, or one).
    Columns {
        /// One table (`runs.csv`, …).
        table: Option<String>,
        /// As the book's Markdown page.
        #[arg(long)]
        markdown: bool,
    },
    /// Run a whole experiment (collect, train, validate, test) and write its tables.
    Run(RunArgs),
    /// Print the resolved spec's stages, job counts and work estimates.
    Plan(PlanArgs),
    /// Run in a fresh store and compare every table with golden/<spec>/<profile>/.
    Check(CheckArgs),
    /// Write the golden tables of a spec and print what changed.
    Bless(BlessArgs),
    /// Roll out one policy on one task and print the returns.
    Rollout(RolloutArgs),
    /// Rewrite the result tables and figures from the cached artifacts.
    Report(ReportArgs),
    /// Write an `sbatch --array` script per stage, chained with `afterok`.
    Slurm(SlurmArgs),
}

#[derive(Args, Debug)]
struct AggregateArgs {
    /// Results or golden directories (each with scores.csv).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Also write aggregates.csv, aggregates.md and profile.svg here.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The seed the bootstrap streams derive from (a directory's master seed reproduces its
    /// own aggregates.csv).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Bootstrap resamples per interval (100 to 100000; default: the spec's default).
    #[arg(long)]
    reps: Option<usize>,
    /// Level of the percentile intervals, in (0, 1) (default: the spec's default).
    #[arg(long)]
    level: Option<f64>,
    /// The optimality gap's γ (default: 1 for fixed_range scores, none for raw).
    #[arg(long)]
    gamma: Option<f64>,
}

/// A spec and how to resolve it.
#[derive(Args, Debug, Clone)]
struct SpecArgs {
    /// The spec file (TOML).
    spec: PathBuf,
    /// Deep-merge `[profiles.NAME]` over the spec.
    #[arg(long, value_name = "NAME")]
    profile: Option<String>,
    /// Override one value, TOML syntax: `test.runs=5`, `fqi.horizon=[1,3]`,
    /// `env.task.friction={uniform=[0.1,0.15]}`. Repeatable; applied after the profile.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    sets: Vec<String>,
}

impl SpecArgs {
    /// The spec file, as messages name it.
    fn origin(&self) -> String {
        self.spec.display().to_string()
    }

    /// Loads, resolves and validates the spec, then lowers it: the only place the CLI sees a
    /// spec.
    fn load(&self) -> Result<Experiment, Failure> {
        let spec =
            spec::load(&self.spec, self.profile.as_deref(), &self.sets).map_err(Failure::Spec)?;
        Ok(experiment::lower(&spec))
    }
}

/// `--sweep`: run a set of experiments instead of one.
#[derive(Args, Debug, Clone, Default)]
struct SweepArgs {
    /// A sweep of the spec (`[sweeps.NAME]`), or an axis `path=[v1, v2, …]` (repeatable; axes
    /// multiply): every point is the spec with those overrides after the profile and `--set`.
    /// Results go to <results>/sweep-<name>/<point>/ with compare.csv and compare.md.
    #[arg(long = "sweep", value_name = "NAME|PATH=[VALUES]")]
    sweep: Vec<String>,
}

impl SweepArgs {
    /// The resolved sweep, when `--sweep` was given.
    fn load(&self, spec: &SpecArgs) -> Result<Option<trmeta::spec::Sweep>, Failure> {
        if self.sweep.is_empty() {
            return Ok(None);
        }
        trmeta::spec::load_sweep(&spec.spec, spec.profile.as_deref(), &spec.sets, &self.sweep)
            .map(Some)
            .map_err(Failure::Spec)
    }
}

#[derive(Args, Debug)]
struct RunArgs {
    #[command(flatten)]
    spec: SpecArgs,
    #[command(flatten)]
    sweep: SweepArgs,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Run only every n-th unit of uncached jobs of the ready stages (a unit is one job, or a
    /// validation run's candidates): `i/n`, 0 ≤ i < n.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
    /// Ignore cached artifacts.
    #[arg(long)]
    fresh: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// Run even when the plan exceeds the budget (1 estimated CPU-hour; `trmeta plan` shows it).
    #[arg(long)]
    yes: bool,
    /// Stop after this stage (`collect`, `train`, `validate`, `test`); used by `trmeta slurm`.
    #[arg(long, value_name = "STAGE", value_parser = app::parse_stage)]
    stage: Option<Stage>,
    /// The artifact store.
    #[arg(long, value_name = "DIR", default_value = STORE_DIR)]
    store: PathBuf,
    /// The results directory (default: results/<spec name>/<profile or default>/).
    #[arg(long, value_name = "DIR")]
    results: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct PlanArgs {
    #[command(flatten)]
    spec: SpecArgs,
    #[command(flatten)]
    sweep: SweepArgs,
    /// List every job with its key and seed.
    #[arg(long)]
    jobs: bool,
    /// Machine-readable JSON.
    #[arg(long)]
    json: bool,
    /// Per stage, how many jobs are cached and why the others are not.
    #[arg(long)]
    explain: bool,
    /// Cores the time estimate assumes (default: this machine's).
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    threads: Option<usize>,
}

/// What `check` and `bless` share: the spec, how to run it, and where its golden files live.
#[derive(Args, Debug)]
struct GoldenArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// The golden root; the spec's files are <DIR>/<spec name>/<profile or default>/.
    #[arg(long, value_name = "DIR", default_value = GOLDEN_DIR)]
    golden: PathBuf,
}

impl GoldenArgs {
    /// The resolved spec and its golden directory.
    fn resolve(&self) -> Result<(Experiment, PathBuf), Failure> {
        let x = self.spec.load()?;
        let root = app::output_dir(&self.golden, "golden root", Layout::Root)?;
        let golden = app::golden_dir(&root, &x.name, self.spec.profile.as_deref());
        let golden = app::output_dir(&golden, "golden directory", Layout::Only(app::GOLDEN_FILES))?;
        Ok((x, golden))
    }

    /// Runs the spec in a fresh temporary store (or, for `bless --store`, in `store`),
    /// printing the stage stats.
    fn run(&self, x: &Experiment, store: Option<&Path>) -> Result<app::GoldenRun, Failure> {
        let threads = self.threads.unwrap_or_else(app::machine_threads);
        app::check_memory(x, &self.spec.origin(), threads)?;
        let facts = app::gather_facts(self.spec.profile.as_deref(), &self.spec.sets, self.threads);
        let run = app::golden_run(x, self.threads, self.quiet, &facts, store)?;
        print_stats(&run.run, self.quiet);
        Ok(run)
    }
}

#[derive(Args, Debug)]
struct BlessArgs {
    #[command(flatten)]
    golden: GoldenArgs,
    /// Reuse this store's cached artifacts (e.g. of a measured paper-scale run) instead of a
    /// fresh one; `trmeta check` always computes in a fresh store.
    #[arg(long, value_name = "DIR")]
    store: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct CheckArgs {
    #[command(flatten)]
    golden: GoldenArgs,
    /// Accept numeric cells within this relative change (default: exact bytes).
    #[arg(long, value_name = "REL")]
    tolerance: Option<f64>,
}

#[derive(Args, Debug)]
struct RolloutArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Task parameters `name=value,…` (others from the spec's training distribution).
    #[arg(long, value_name = "NAME=VALUE,...")]
    task: Option<String>,
    /// Policy architecture in spec syntax, e.g. `{ hidden = [16] }`.
    #[arg(long, value_name = "TOML")]
    architecture: Option<String>,
    /// Episodes to roll out.
    #[arg(long, default_value_t = 10)]
    episodes: usize,
    /// Seed of the rollout's streams.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Args, Debug)]
struct ReportArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// The artifact store.
    #[arg(long, value_name = "DIR", default_value = STORE_DIR)]
    store: PathBuf,
    /// The results directory (default: results/<spec name>/<profile or default>/).
    #[arg(long, value_name = "DIR")]
    results: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
}

#[derive(Args, Debug)]
struct SlurmArgs {
    #[command(flatten)]
    spec: SpecArgs,
    #[command(flatten)]
    sweep: SweepArgs,
    /// Array tasks per stage.
    #[arg(long, default_value_t = 16)]
    shards: usize,
    /// CPUs per array task (`--cpus-per-task`, also the tasks' `--threads`). The default, 1,
    /// fits every node; more than a node has leaves the arrays pending.
    #[arg(long, default_value_t = 1)]
    cpus: usize,
    /// The trmeta binary the jobs run (default: this binary's absolute path).
    #[arg(long, value_name = "PATH")]
    binary: Option<PathBuf>,
    /// The directory every job logs into (default: slurm-logs/<spec name>).
    #[arg(long, value_name = "DIR")]
    logs: Option<PathBuf>,
    /// `sbatch --time` of every job (e.g. `2:00:00`).
    #[arg(long, value_name = "TIME")]
    time: Option<String>,
    /// `sbatch --mem` of every job (e.g. `4G`).
    #[arg(long, value_name = "MEM")]
    mem: Option<String>,
    /// `sbatch --partition`.
    #[arg(long, value_name = "NAME")]
    partition: Option<String>,
    /// `sbatch --account`.
    #[arg(long, value_name = "NAME")]
    account: Option<String>,
    /// `sbatch --qos`.
    #[arg(long, value_name = "NAME")]
    qos: Option<String>,
    /// Any further `#SBATCH` option of every job, as one argument (`--sbatch-arg=--gres=gpu:0`,
    /// `--sbatch-arg=--constraint=avx512`). Repeatable.
    #[arg(long = "sbatch-arg", value_name = "OPTION", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
    /// Write the script here instead of stdout.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

/// The artifact store, relative to the working directory.
const STORE_DIR: &str = "runs";

/// The golden root, relative to the working directory.
const GOLDEN_DIR: &str = "golden";

/// What `compare --out` writes.
const COMPARE_FILES: &[&str] = &["compare.csv", "compare.md"];

/// What `aggregate --out` writes.
const AGGREGATE_FILES: &[&str] = &["aggregates.csv", "aggregates.md", "profile.svg"];

/// The most worker threads a command accepts.
const MAX_THREADS: usize = 1024;

/// `--threads N`, 1 ≤ N ≤ [`MAX_THREADS`] (a bad value is a usage error, exit 2).
fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number of threads, found `{s}`"))?;
    if n == 0 || n > MAX_THREADS {
        return Err(format!("must be in 1..={MAX_THREADS}, found {n}"));
    }
    Ok(n)
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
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

/// Why a command failed; [`fail`] prints it and picks the exit code.
enum Failure {
    /// A bad spec or override (exit 2).
    Spec(SpecError),
    /// Several bad specs, already printed (exit 2).
    SpecsReported,
    /// Bad arguments other than the spec (exit 2).
    Usage(String),
    /// Anything else (store, engine): exit 1.
    Other(String),
    /// Already reported (a failed claim, a golden mismatch): exit 1.
    Reported,
}

impl From<AppError> for Failure {
    fn from(e: AppError) -> Self {
        match e {
            AppError::Spec(e) => Failure::Spec(e),
            AppError::Usage(m) => Failure::Usage(m),
            AppError::Other(m) => Failure::Other(m),
        }
    }
}

fn fail(f: Failure) -> ExitCode {
    match f {
        Failure::Spec(e) => {
            eprint!("{e}");
            ExitCode::from(2)
        }
        Failure::SpecsReported => ExitCode::from(2),
        Failure::Other(m) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
        Failure::Usage(m) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Failure::Reported => ExitCode::from(1),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => fail(f),
    }
}

fn dispatch(command: Command) -> Result<(), Failure> {
    match command {
        Command::Validate {
            specs,
            profile,
            sets,
        } => validate(&specs, profile.as_deref(), &sets),
        Command::Schema { model } => {
            if model {
                print!("{}", spec::model_json_schema());
            } else {
                print!("{}", spec::json_schema());
            }
            Ok(())
        }
        Command::Figures { dir, out } => render_figures(&dir, out.as_deref()),
        Command::Compare { dirs, out } => compare(&dirs, out.as_deref()),
        Command::Aggregate(a) => aggregate(&a),
        Command::Columns { table, markdown } => {
            use trmeta::report::columns;
            if markdown {
                print!("{}", columns::render_markdown());
                return Ok(());
            }
            match columns::render_text(table.as_deref()) {
                Some(text) => {
                    print!("{text}");
                    Ok(())
                }
                None => Err(Failure::Usage(format!(
                    "no table `{}`; the tables are {}",
                    table.unwrap_or_default(),
                    columns::TABLES
                        .iter()
                        .map(|t| t.file)
                        .collect::<Vec<_>>()
                        .join(", ")
                ))),
            }
        }
        Command::Plan(a) => {
            if let Some(sweep) = a.sweep.load(&a.spec)? {
                let xs = app::sweep_experiments(&sweep);
                print!("{}", app::render_sharing(&sweep, &app::sharing(&xs)));
                return Ok(());
            }
            let x = a.spec.load()?;
            // The estimate needs no job: the plan is built only to list or explain them.
            let threads = a.threads.unwrap_or_else(app::machine_threads);
            if a.jobs || a.explain {
                app::check_memory(&x, &a.spec.origin(), threads)?;
            }
            let plan = (a.jobs || a.explain).then(|| trmeta::plan::build(&x));
            let listed = if a.jobs { plan.as_ref() } else { None };
            print!("{}", trmeta::plan::render(&x, listed, a.json, threads));
            if let Some(plan) = plan.filter(|_| a.explain) {
                let store = trmeta::store::Store::open(Path::new(STORE_DIR))
                    .map_err(|e| Failure::Other(format!("store: {e}")))?;
                let ex = trmeta::engine::explain(&plan, &store)
                    .map_err(|e| Failure::Other(e.to_string()))?;
                print!("{}", trmeta::engine::render_explain(&ex));
            }
            Ok(())
        }
        Command::Run(a) => run(a),
        Command::Check(a) => check(a),
        Command::Bless(a) => bless(a),
        Command::Rollout(a) => {
            let x = a.spec.load()?;
            let csv = app::rollout_csv(
                &x,
                a.task.as_deref(),
                a.architecture.as_deref(),
                a.episodes,
                a.seed,
            )?;
            print!("{csv}");
            Ok(())
        }
        Command::Report(a) => report(a),
        Command::Slurm(a) => slurm(a),
    }
}

fn print_stats(run: &engine::Run, quiet: bool) {
    for c in &run.corruptions {
        eprintln!("warning: corrupt artifact recomputed: {c}");
    }
    if !quiet {
        eprint!("{}", engine::render_stats(&run.stats));
    }
}

/// `trmeta figures`: the SVGs of `dir/figures.csv`, written into `out` (default
/// `dir/figures/`), each file atomically.
fn render_figures(dir: &Path, out: Option<&Path>) -> Result<(), Failure> {
    let out = app::output_dir(
        &out.map(Path::to_path_buf)
            .unwrap_or_else(|| dir.join("figures")),
        "figures directory",
        Layout::Svgs,
    )?;
    let read = |name: &str| {
        let csv = dir.join(name);
        std::fs::read_to_string(&csv)
            .map_err(|e| Failure::Other(format!("cannot read {}: {e}", csv.display())))
    };
    // A sweep's directory (or its golden) holds compare.csv instead of figures.csv.
    let svgs: Vec<(String, String)> = if dir.join("compare.csv").is_file() {
        let plots = trmeta::report::compare::compare_plots(&read("compare.csv")?)
            .map_err(Failure::Other)?;
        plots
            .into_iter()
            .map(|(name, plot)| {
                plot.to_svg()
                    .map(|svg| (name, svg))
                    .map_err(|e| Failure::Other(e.to_string()))
            })
            .collect::<Result<_, _>>()?
    } else {
        let plots = trmeta::report::figures::plots_from_csv(&read("figures.csv")?)
            .map_err(Failure::Other)?;
        let mut svgs =
            trmeta::report::figures::render(&plots).map_err(|e| Failure::Other(e.to_string()))?;
        // The importance figure is drawn from importance.csv (absent in older directories).
        if dir.join("importance.csv").is_file() {
            use trmeta::report::importance::{importance_figure_from_csv, IMPORTANCE_FIGURE};
            if let Some(svg) =
                importance_figure_from_csv(&read("importance.csv")?).map_err(Failure::Other)?
            {
                svgs.push((IMPORTANCE_FIGURE.to_string(), svg));
            }
        }
        svgs
    };
    std::fs::create_dir_all(&out)
        .map_err(|e| Failure::Other(format!("cannot create {}: {e}", out.display())))?;
    for (file, svg) in &svgs {
        let name = Path::new(file).file_name().unwrap_or(file.as_ref());
        let path = out.join(name);
        trmeta::store::write_atomic(&path, svg.as_bytes())
            .map_err(|e| Failure::Other(format!("cannot write {}: {e}", path.display())))?;
    }
    eprintln!("wrote {} figures to {}", svgs.len(), out.display());
    Ok(())
}

/// On a terminal, asks whether to run a plan over the budget (`what` says why); off one (a
/// script, Slurm, CI) the answer is no, and the error says to pass `--yes`.
fn ask_on_terminal(what: &str) -> bool {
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

/// `trmeta run`.
/// `trmeta compare`.
fn compare(dirs: &[PathBuf], out: Option<&Path>) -> Result<(), Failure> {
    use trmeta::report::compare::{compare_markdown, compare_table, read_entry};
    let out = match out {
        Some(o) => Some(app::output_dir(o, "--out", Layout::Only(COMPARE_FILES))?),
        None => None,
    };
    let entries = dirs
        .iter()
        .map(|d| read_entry(&d.display().to_string(), d))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| Failure::Other(e.to_string()))?;
    let table = compare_table(&entries, &[]);
    let md = compare_markdown("Comparison", &table, &entries);
    print!("{md}");
    if let Some(out) = &out {
        std::fs::create_dir_all(out)
            .map_err(|e| Failure::Other(format!("cannot create {}: {e}", out.display())))?;
        for (name, bytes) in COMPARE_FILES.iter().zip([table.to_csv(), md]) {
            trmeta::store::write_atomic(&out.join(name), bytes.as_bytes())
                .map_err(|e| Failure::Other(e.to_string()))?;
        }
    }
    Ok(())
}

/// `trmeta aggregate`.
fn aggregate(a: &AggregateArgs) -> Result<(), Failure> {
    use trmeta::report::pooled::{pool, PoolSettings};
    let defaults = experiment::AggregateSettings::default();
    let reps = a.reps.unwrap_or(defaults.reps);
    if !spec::AGGREGATE_REPS.contains(&reps) {
        return Err(Failure::Usage(format!(
            "--reps must be in {}..={}, found {reps}",
            spec::AGGREGATE_REPS.start(),
            spec::AGGREGATE_REPS.end()
        )));
    }
    let level = a.level.unwrap_or(defaults.level);
    if !(level > 0.0 && level < 1.0) {
        return Err(Failure::Usage(format!(
            "--level must be in (0, 1), found {level}"
        )));
    }
    if let Some(g) = a.gamma.filter(|g| !g.is_finite()) {
        return Err(Failure::Usage(format!("--gamma must be finite, found {g}")));
    }
    let dirs: Vec<(String, &Path)> = a
        .dirs
        .iter()
        .map(|d| (d.display().to_string(), d.as_path()))
        .collect();
    let settings = PoolSettings {
        seed: a.seed,
        reps,
        level,
        gamma: a.gamma,
    };
    let out = match &a.out {
        Some(o) => Some(app::output_dir(o, "--out", Layout::Only(AGGREGATE_FILES))?),
        None => None,
    };
    let failed = |e: trmeta::report::ReportError| Failure::Other(e.to_string());
    let pooled = pool(&dirs, &settings).map_err(failed)?;
    let md = pooled.markdown().map_err(failed)?;
    print!("{md}");
    if let Some(out) = &out {
        std::fs::create_dir_all(out)
            .map_err(|e| Failure::Other(format!("cannot create {}: {e}", out.display())))?;
        let mut files = vec![
            (AGGREGATE_FILES[0], pooled.table().map_err(failed)?.to_csv()),
            (AGGREGATE_FILES[1], md),
        ];
        if let Some(svg) = pooled.profile_svg().map_err(failed)? {
            files.push((AGGREGATE_FILES[2], svg));
        }
        for (name, text) in files {
            trmeta::store::write_atomic(&out.join(name), text.as_bytes())
                .map_err(|e| Failure::Other(e.to_string()))?;
        }
    }
    Ok(())
}

impl RunArgs {
    /// The engine's options of this run (one experiment or every point of a sweep).
    fn options(&self, store: &Path) -> Options {
        let mut opts = Options::new(store);
        opts.threads = self.threads;
        opts.fresh = self.fresh;
        opts.shard = self.shard;
        opts.quiet = self.quiet;
        opts.last_stage = self.stage;
        opts
    }
}

/// `trmeta run --sweep …`.
fn run_sweep(a: &RunArgs, sweep: &trmeta::spec::Sweep) -> Result<(), Failure> {
    let xs = app::sweep_experiments(sweep);
    for x in &xs {
        app::check_budget(&trmeta::plan::estimate::counts(x), a.yes, ask_on_terminal)?;
    }
    let threads = a.threads.unwrap_or_else(app::machine_threads);
    for (p, x) in sweep.points.iter().zip(&xs) {
        app::check_memory(x, &app::point_origin(sweep, p), threads)?;
    }
    let profile = a.spec.profile.as_deref();
    let name = xs.first().map(|x| x.name.clone()).unwrap_or_default();
    let results = a
        .results
        .clone()
        .unwrap_or_else(|| app::default_results_dir(&name, profile, &a.spec.sets));
    let results = app::output_dir(&results, "results directory", Layout::Root)?;
    let dir = app::sweep_dir(&results, sweep);
    app::output_dir(&dir, "sweep directory", Layout::Sweep)?;
    for p in &sweep.points {
        app::output_dir(&dir.join(&p.label), "results directory", Layout::Results)?;
    }
    let store = app::output_dir(&a.store, "store", Layout::Store)?;
    if !a.quiet {
        eprint!("{}", app::render_sharing(sweep, &app::sharing(&xs)));
    }
    let opts = a.options(&store);
    let r = app::run_sweep(sweep, &opts, &results, profile)?;
    for (p, run) in sweep.points.iter().zip(&r.points) {
        if let Some(w) = &run.written {
            for line in w.claim_lines() {
                println!("{} {line}", p.label);
            }
        }
    }
    if r.compared {
        match std::fs::read_to_string(r.dir.join("compare.md")) {
            Ok(md) => print!("{md}"),
            Err(e) => return Err(Failure::Other(format!("cannot read back compare.md: {e}"))),
        }
        eprintln!("sweep results written to {}", r.dir.display());
    } else {
        println!("partial sweep: run it again without --shard/--stage to write the tables");
    }
    Ok(())
}

fn run(a: RunArgs) -> Result<(), Failure> {
    if let Some(sweep) = a.sweep.load(&a.spec)? {
        return run_sweep(&a, &sweep);
    }
    let x = a.spec.load()?;
    app::check_budget(&trmeta::plan::estimate::counts(&x), a.yes, ask_on_terminal)?;
    app::check_memory(
        &x,
        &a.spec.origin(),
        a.threads.unwrap_or_else(app::machine_threads),
    )?;
    let profile = a.spec.profile.as_deref();
    let results = a
        .results
        .clone()
        .unwrap_or_else(|| app::default_results_dir(&x.name, profile, &a.spec.sets));
    let results = app::output_dir(&results, "results directory", Layout::Results)?;
    let store = app::output_dir(&a.store, "store", Layout::Store)?;
    let opts = a.options(&store);
    let facts = app::gather_facts(profile, &a.spec.sets, a.threads);
    let r = app::run_and_write(&x, &opts, &results, &facts)?;
    print_stats(&r.run, a.quiet);
    let Some(w) = r.written else {
        let computed: usize = r.run.stats.iter().map(|s| s.computed).sum();
        let left: usize = r.run.stats.iter().map(|s| s.left).sum();
        let what = match (a.shard, a.stage) {
            (Some((i, n)), _) => format!("shard {i}/{n}"),
            (None, Some(st)) => format!("stopped after stage {}", st.name()),
            (None, None) => "partial run".to_string(),
        };
        println!(
            "{what}: computed {computed} jobs, {left} left to other shards; run `trmeta run` \
             without --shard/--stage to write the tables"
        );
        return Ok(());
    };
    match std::fs::read_to_string(w.dir.join("summary.md")) {
        Ok(summary) => print!("{summary}"),
        Err(e) => return Err(Failure::Other(format!("cannot read back summary.md: {e}"))),
    }
    println!();
    for line in w.claim_lines() {
        println!("{line}");
    }
    eprintln!("results written to {}", w.dir.display());
    if w.required_failed {
        eprintln!("error: a required claim fails (see claims.md)");
        return Err(Failure::Reported);
    }
    Ok(())
}

/// `trmeta check`.
fn check(a: CheckArgs) -> Result<(), Failure> {
    let (x, golden) = a.golden.resolve()?;
    let profile = a.golden.spec.profile.as_deref();
    if let Some(t) = a.tolerance.filter(|t| !(t.is_finite() && *t >= 0.0)) {
        return Err(Failure::Usage(format!(
            "--tolerance must be a finite number ≥ 0, found {t}"
        )));
    }
    let no_golden = |dir: &Path| {
        eprintln!(
            "error: no golden files in {}; run `trmeta bless {}{}` first",
            dir.display(),
            a.golden.spec.spec.display(),
            profile
                .map(|p| format!(" --profile {p}"))
                .unwrap_or_default()
        );
        Err(Failure::Reported)
    };
    if !app::has_golden(&golden)? {
        return no_golden(&golden);
    }
    let run = a.golden.run(&x, None)?;
    match app::check(&golden, &run, a.tolerance)? {
        app::CheckResult::NoGolden(dir) => no_golden(&dir),
        app::CheckResult::Compared(cmp) if cmp.is_match() => {
            println!("ok: {} files match {}", cmp.files.len(), golden.display());
            Ok(())
        }
        app::CheckResult::Compared(cmp) => {
            print!("{}", cmp.render());
            Err(Failure::Reported)
        }
    }
}

/// `trmeta bless`.
fn bless(b: BlessArgs) -> Result<(), Failure> {
    let a = &b.golden;
    let (x, golden) = a.resolve()?;
    let store = match &b.store {
        Some(s) => Some(app::output_dir(s, "store", Layout::Store)?),
        None => None,
    };
    let run = a.run(&x, store.as_deref())?;
    let diff = app::bless(&golden, &run)?;
    print!("{diff}");
    if !diff.ends_with('\n') {
        println!();
    }
    println!(
        "blessed {} files into {}",
        run.names.len(),
        golden.display()
    );
    Ok(())
}

/// `trmeta report`.
fn report(a: ReportArgs) -> Result<(), Failure> {
    let x = a.spec.load()?;
    let profile = a.spec.profile.as_deref();
    let results = a
        .results
        .clone()
        .unwrap_or_else(|| app::default_results_dir(&x.name, profile, &a.spec.sets));
    let results = app::output_dir(&results, "results directory", Layout::Results)?;
    let store = app::output_dir(&a.store, "store", Layout::Store)?;
    app::check_memory(
        &x,
        &a.spec.origin(),
        a.threads.unwrap_or_else(app::machine_threads),
    )?;
    let facts = app::gather_facts(profile, &a.spec.sets, a.threads);
    let w = app::report(&x, &store, &results, a.threads, &facts)?;
    for line in w.claim_lines() {
        println!("{line}");
    }
    println!("wrote {} files to {}", w.files.len(), w.dir.display());
    Ok(())
}

/// `trmeta slurm`.
fn slurm(a: SlurmArgs) -> Result<(), Failure> {
    let x = a.spec.load()?;
    if a.shards == 0 || a.cpus == 0 {
        return Err(Failure::Usage(
            "--shards and --cpus must be at least 1".into(),
        ));
    }
    let xs = match a.sweep.load(&a.spec)? {
        Some(sweep) => app::sweep_experiments(&sweep),
        None => vec![x.clone()],
    };
    let binary = match &a.binary {
        Some(b) => b.clone(),
        None => std::env::current_exe()
            .and_then(|p| p.canonicalize())
            .map_err(|e| Failure::Other(format!("cannot find this binary's path: {e}")))?,
    };
    let mut sbatch = Vec::new();
    for (flag, v) in [
        ("time", &a.time),
        ("mem", &a.mem),
        ("partition", &a.partition),
        ("account", &a.account),
        ("qos", &a.qos),
    ] {
        if let Some(v) = v {
            if v.is_empty()
                || v.chars()
                    .any(|c| c.is_whitespace() || c == '\'' || c == '"')
            {
                return Err(Failure::Usage(format!(
                    "--{flag}: `{v}` is not a single sbatch value"
                )));
            }
            sbatch.push(format!("--{flag}={v}"));
        }
    }
    for arg in &a.sbatch_args {
        if !arg.starts_with("--") || arg.len() < 3 || arg.chars().any(|c| c.is_control()) {
            return Err(Failure::Usage(format!(
                "--sbatch-arg: `{arg}` is not one long sbatch option (`--name=value`)"
            )));
        }
        sbatch.push(arg.clone());
    }
    let logs = a
        .logs
        .clone()
        .unwrap_or_else(|| Path::new("slurm-logs").join(&x.name));
    app::output_dir(&logs, "--logs", Layout::Root)?;
    if let Some(out) = &a.out {
        app::output_file(out, "--out")?;
    }
    let script = app::render_slurm(
        &xs,
        &app::SlurmOptions {
            binary: binary.display().to_string(),
            spec_path: a.spec.spec.display().to_string(),
            profile: a.spec.profile.clone(),
            sets: a.spec.sets.clone(),
            sweep: a.sweep.sweep.clone(),
            tasks: a.shards,
            cpus: a.cpus,
            logs: logs.display().to_string(),
            sbatch,
        },
    );
    match &a.out {
        Some(path) => {
            trmeta::store::write_atomic(path, script.as_bytes())
                .map_err(|e| Failure::Other(format!("cannot write {}: {e}", path.display())))?;
            eprintln!("wrote {}", path.display());
        }
        None => print!("{script}"),
    }
    Ok(())
}

/// `trmeta validate`: every spec under every resolution it has (or the one given); each
/// error once.
fn validate(specs: &[PathBuf], profile: Option<&str>, sets: &[String]) -> Result<(), Failure> {
    let mut bad = false;
    for path in specs {
        let v = app::validate(path, profile, sets);
        for line in &v.oks {
            println!("{line}");
        }
        eprint!("{}", v.render_errors());
        bad |= !v.errors.is_empty();
    }
    if bad {
        Err(Failure::SpecsReported)
    } else {
        Ok(())
    }
}
