//! The `trmeta` command line: a thin shell over the library.
//!
//! `main` parses arguments, calls one library function per subcommand, and maps errors to
//! exit codes in one place ([`fail`]): 2 for a bad spec or usage, 1 for a run whose results
//! fail a required claim or a golden check, 3 for a subcommand not yet wired.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use trmeta::spec::{self, Spec, SpecError};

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
    },
    /// Print the JSON Schema (draft-07) of spec files.
    Schema,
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
    fn load(&self) -> Result<Spec, Failure> {
        spec::load(&self.spec, self.profile.as_deref(), &self.sets).map_err(Failure::Spec)
    }
}

#[derive(Args, Debug)]
struct RunArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Run only every n-th uncached job of the ready stages: `i/n`, 0 ≤ i < n.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
    /// Ignore cached artifacts.
    #[arg(long)]
    fresh: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// Run even when the plan exceeds the sane budget.
    #[arg(long)]
    yes: bool,
}

#[derive(Args, Debug)]
struct PlanArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// List every job with its key and seed.
    #[arg(long)]
    jobs: bool,
    /// Machine-readable JSON.
    #[arg(long)]
    json: bool,
    /// Per stage, how many jobs are cached and why the others are not.
    #[arg(long)]
    explain: bool,
}

#[derive(Args, Debug)]
struct CheckArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Accept numeric cells within this relative change (default: exact bytes).
    #[arg(long, value_name = "REL")]
    tolerance: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args, Debug)]
struct BlessArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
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
}

#[derive(Args, Debug)]
struct SlurmArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Array tasks per stage.
    #[arg(long, default_value_t = 16)]
    shards: usize,
}

/// The artifact store, relative to the working directory.
const STORE_DIR: &str = "runs";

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
    /// A subcommand not wired yet (exit 3).
    NotImplemented(&'static str),
    /// Anything else (store, engine): exit 1.
    Other(String),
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
        Failure::NotImplemented(what) => {
            eprintln!("error: `trmeta {what}` is not yet implemented");
            ExitCode::from(3)
        }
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
        Command::Validate { specs } => validate(&specs),
        Command::Schema => {
            print!("{}", spec::json_schema());
            Ok(())
        }
        Command::Plan(a) => {
            let spec = a.spec.load()?;
            let plan = trmeta::plan::build(&spec);
            print!("{}", trmeta::plan::render(&plan, a.jobs, a.json));
            if a.explain {
                let store = trmeta::store::Store::open(Path::new(STORE_DIR))
                    .map_err(|e| Failure::Other(format!("store: {e}")))?;
                let ex = trmeta::engine::explain(&plan, &store)
                    .map_err(|e| Failure::Other(e.to_string()))?;
                print!("{}", trmeta::engine::render_explain(&ex));
            }
            Ok(())
        }
        Command::Run(a) => {
            a.spec.load()?;
            let _ = (a.threads, a.shard, a.fresh, a.quiet, a.yes);
            Err(Failure::NotImplemented("run"))
        }
        Command::Check(a) => {
            a.spec.load()?;
            let _ = (a.tolerance, a.threads, a.quiet);
            Err(Failure::NotImplemented("check"))
        }
        Command::Bless(a) => {
            a.spec.load()?;
            let _ = (a.threads, a.quiet);
            Err(Failure::NotImplemented("bless"))
        }
        Command::Rollout(a) => {
            a.spec.load()?;
            let _ = (a.task, a.architecture, a.episodes, a.seed);
            Err(Failure::NotImplemented("rollout"))
        }
        Command::Report(a) => {
            a.spec.load()?;
            Err(Failure::NotImplemented("report"))
        }
        Command::Slurm(a) => {
            a.spec.load()?;
            let _ = a.shards;
            Err(Failure::NotImplemented("slurm"))
        }
    }
}

/// `trmeta validate`: every spec without a profile and under each of its profiles.
fn validate(specs: &[PathBuf]) -> Result<(), Failure> {
    let mut bad = 0usize;
    for path in specs {
        bad += validate_one(path);
    }
    if bad > 0 {
        Err(Failure::SpecsReported)
    } else {
        Ok(())
    }
}

fn validate_one(path: &Path) -> usize {
    match spec::load_all_profiles(path) {
        Err(e) => {
            eprint!("{e}");
            1
        }
        Ok(results) => {
            let mut bad = 0;
            for (profile, r) in results {
                let label = match &profile {
                    Some(p) => format!("{} --profile {p}", path.display()),
                    None => path.display().to_string(),
                };
                match r {
                    Ok(_) => println!("ok {label}"),
                    Err(e) => {
                        eprint!("{e}");
                        bad += 1;
                    }
                }
            }
            bad
        }
    }
}
