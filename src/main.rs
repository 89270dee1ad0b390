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
use trmeta::experiment::{self, Experiment};
use trmeta::plan::Stage;
use trmeta::spec::{self, SpecError, Sweep};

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
        let spec = spec::load(&self.spec, self.profile.as_deref(), &self.sets)?;
        Ok(experiment::lower(&spec))
    }

    /// A run of this spec as the library takes it (the rest of its settings default).
    fn request(&self) -> app::RunRequest {
        app::RunRequest {
            origin: self.origin(),
            profile: self.profile.clone(),
            sets: self.sets.clone(),
            ..app::RunRequest::default()
        }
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
    fn load(&self, spec: &SpecArgs) -> Result<Option<Sweep>, SpecError> {
        if self.sweep.is_empty() {
            return Ok(None);
        }
        spec::load_sweep(&spec.spec, spec.profile.as_deref(), &spec.sets, &self.sweep).map(Some)
    }
}

#[derive(Args, Debug)]
struct RunArgs {
    #[command(flatten)]
    spec: SpecArgs,
    #[command(flatten)]
    sweep: SweepArgs,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = app::parse_threads)]
    threads: Option<usize>,
    /// Run only every n-th unit of uncached jobs of the ready stages (a unit is one job, or a
    /// validation run's candidates): `i/n`, 0 ≤ i < n.
    #[arg(long, value_name = "I/N", value_parser = app::parse_shard)]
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
    #[arg(long, value_name = "N", value_parser = app::parse_threads)]
    threads: Option<usize>,
}

/// What `check` and `bless` share: the spec, how to run it, and where its golden files live.
#[derive(Args, Debug)]
struct GoldenArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = app::parse_threads)]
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
        let golden = app::golden_target(&self.golden, &x.name, self.spec.profile.as_deref())?;
        Ok((x, golden))
    }

    /// Runs the spec in a fresh temporary store (or, for `bless --store`, in `store`),
    /// printing the stage stats.
    fn run(&self, x: &Experiment, store: Option<&Path>) -> Result<app::GoldenRun, AppError> {
        let req = app::RunRequest {
            threads: self.threads,
            quiet: self.quiet,
            ..self.spec.request()
        };
        let run = app::golden_run_of(x, &req, store)?;
        eprint!("{}", app::stats_text(&run.run, self.quiet));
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
    #[arg(long, value_parser = app::parse_threads)]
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

/// Why a command failed; [`fail`] prints it and picks the exit code.
enum Failure {
    /// A bad spec or override, bad arguments (exit 2), anything else (exit 1).
    App(AppError),
    /// Several bad specs, already printed (exit 2).
    SpecsReported,
    /// Already reported (a failed claim, a golden mismatch): exit 1.
    Reported,
}

impl<E: Into<AppError>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::App(e.into())
    }
}

fn fail(f: Failure) -> ExitCode {
    match &f {
        Failure::App(AppError::Spec(e)) => eprint!("{e}"),
        Failure::App(AppError::Usage(m) | AppError::Other(m)) => eprintln!("error: {m}"),
        Failure::SpecsReported | Failure::Reported => {}
    }
    ExitCode::from(match f {
        Failure::App(AppError::Spec(_) | AppError::Usage(_)) | Failure::SpecsReported => 2,
        _ => 1,
    })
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
            let schema = if model {
                spec::model_json_schema()
            } else {
                spec::json_schema()
            };
            print!("{schema}");
            Ok(())
        }
        Command::Figures { dir, out } => {
            let (n, out) = app::figures(&dir, out.as_deref())?;
            eprintln!("wrote {n} figures to {}", out.display());
            Ok(())
        }
        Command::Compare { dirs, out } => {
            let c = app::compare(&dirs, out.as_deref())?;
            print!("{}", c.markdown);
            Ok(c.write()?)
        }
        Command::Aggregate(a) => {
            let r = app::aggregate(&a.dirs, a.out.as_deref(), a.seed, a.reps, a.level, a.gamma)?;
            print!("{}", r.markdown);
            Ok(r.write()?)
        }
        Command::Columns { table, markdown } => {
            print!("{}", app::columns_text(table.as_deref(), markdown)?);
            Ok(())
        }
        Command::Plan(a) => {
            if let Some(sweep) = a.sweep.load(&a.spec)? {
                let xs = app::sweep_experiments(&sweep);
                print!("{}", app::render_sharing(&sweep, &app::sharing(&xs)));
                return Ok(());
            }
            let x = a.spec.load()?;
            let threads = a.threads.unwrap_or_else(app::machine_threads);
            let (text, plan) =
                app::plan_text(&x, &a.spec.origin(), a.jobs, a.json, a.explain, threads)?;
            print!("{text}");
            if let Some(plan) = plan {
                print!("{}", app::explain_text(&plan, Path::new(STORE_DIR))?);
            }
            Ok(())
        }
        Command::Run(a) => run(a),
        Command::Check(a) => check(a),
        Command::Bless(a) => bless(a),
        Command::Rollout(a) => {
            let x = a.spec.load()?;
            let arch = a.architecture.as_deref();
            let csv = app::rollout_csv(&x, a.task.as_deref(), arch, a.episodes, a.seed)?;
            print!("{csv}");
            Ok(())
        }
        Command::Report(a) => {
            let x = a.spec.load()?;
            let req = app::RunRequest {
                threads: a.threads,
                store: a.store,
                results: a.results,
                ..a.spec.request()
            };
            print!("{}", app::rewrite_text(&app::rewrite(&x, &req)?));
            Ok(())
        }
        Command::Slurm(a) => {
            let x = a.spec.load()?;
            let req = app::SlurmRequest {
                spec_path: a.spec.spec.display().to_string(),
                profile: a.spec.profile.clone(),
                sets: a.spec.sets.clone(),
                sweep: a.sweep.sweep.clone(),
                shards: a.shards,
                cpus: a.cpus,
                binary: a.binary,
                logs: a.logs,
                values: vec![
                    ("time", a.time),
                    ("mem", a.mem),
                    ("partition", a.partition),
                    ("account", a.account),
                    ("qos", a.qos),
                ],
                sbatch_args: a.sbatch_args,
                out: a.out.clone(),
            };
            let script = app::slurm_script(&x, &req, || Ok(a.sweep.load(&a.spec)?))?;
            match &a.out {
                Some(path) => {
                    app::write_script(path, &script)?;
                    eprintln!("wrote {}", path.display());
                }
                None => print!("{script}"),
            }
            Ok(())
        }
    }
}

/// `trmeta run` (one experiment, or every point of `--sweep`).
fn run(a: RunArgs) -> Result<(), Failure> {
    let req = app::RunRequest {
        threads: a.threads,
        shard: a.shard,
        fresh: a.fresh,
        quiet: a.quiet,
        yes: a.yes,
        stage: a.stage,
        store: a.store.clone(),
        results: a.results.clone(),
        ..a.spec.request()
    };
    if let Some(sweep) = a.sweep.load(&a.spec)? {
        let r = app::run_points(&sweep, &req, app::ask_on_terminal)?;
        print!("{}", app::sweep_text(&sweep, &r)?);
        if r.compared {
            eprintln!("sweep results written to {}", r.dir.display());
        }
        return Ok(());
    }
    let x = a.spec.load()?;
    let r = app::run(&x, &req, app::ask_on_terminal)?;
    eprint!("{}", app::stats_text(&r.run, a.quiet));
    let Some(w) = r.written else {
        println!("{}", req.partial_message(&r.run));
        return Ok(());
    };
    print!("{}", app::run_text(&w)?);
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
    let spec = a.golden.spec.spec.display().to_string();
    let profile = a.golden.spec.profile.as_deref();
    let run = || a.golden.run(&x, None);
    match app::check_golden(&golden, &spec, profile, a.tolerance, run)? {
        app::Checked::Match(n) => {
            println!("ok: {n} files match {}", golden.display());
            return Ok(());
        }
        app::Checked::Mismatch(report) => print!("{report}"),
        app::Checked::NoGolden(message) => eprintln!("error: {message}"),
    }
    Err(Failure::Reported)
}

/// `trmeta bless`.
fn bless(b: BlessArgs) -> Result<(), Failure> {
    let (x, golden) = b.golden.resolve()?;
    let store = match &b.store {
        Some(s) => Some(app::output_dir(s, "store", Layout::Store)?),
        None => None,
    };
    let run = b.golden.run(&x, store.as_deref())?;
    print!("{}", app::bless_text(&golden, &run)?);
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
