//! Shared by the plan, engine and session tests: a tiny in-code spec that runs end to end in
//! seconds (included with `#[path = "tiny/mod.rs"] mod common;`).

#![allow(dead_code)]

use std::path::Path;

use trmeta::engine::{self, Options, Run};
use trmeta::experiment::{self, Experiment};
use trmeta::outcome::Outcome;
use trmeta::spec::{parse_str, Spec};

/// A tiny Minigolf experiment: every stage, every method kind, an unseen test architecture.
pub const TINY: &str = r#"
name = "tiny"
seed = 7
[env]
kind = "minigolf"
horizon = 6
gamma = 1.0
[env.task]
putter_length = { uniform = [0.7, 1.0] }
friction = { uniform = [0.065, 0.196] }
[policy]
init_mean = 2.5
init_std = 1.0
train = [{ hidden = [] }, { hidden = [4] }]
test = [{ hidden = [] }, { hidden = [3, 3] }]
[inner]
algorithm = "xtrpo"
trajectories = 6
cg_iterations = 4
cg_damping = 0.1
line_search_steps = 5
gae_lambda = 1.0
baseline = "linear"
[meta]
lambda = { log_uniform = [0.01, 1.0] }
grid = { count = 4 }
knn_k = 2
sample_cap = 60
[dataset]
sessions = 4
steps = 3
[fqi]
horizon = [1, 2]
min_split = [0.1, 0.3]
trees = 3
[validation]
tasks = 1
runs = 1
steps = 2
criterion = "mean_return"
[test]
runs = 2
steps = 3
fixed = [0.1, 1.0]
random = true
schedule = [{ lambda0 = 1.0, kappa = 0.5 }]
"#;

/// [`TINY`] with `--set` overrides.
pub fn tiny(sets: &[&str]) -> Spec {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    match parse_str(TINY, "tiny.toml", None, &sets) {
        Ok(s) => s,
        Err(e) => panic!("tiny spec does not load: {}", e.message()),
    }
}

/// [`tiny`] lowered.
pub fn tiny_experiment(sets: &[&str]) -> Experiment {
    experiment::lower(&tiny(sets))
}

/// The plan of [`tiny`].
pub fn tiny_plan(sets: &[&str]) -> trmeta::plan::Plan {
    trmeta::plan::build(&tiny_experiment(sets))
}

/// Every spec file of `specs/`, sorted.
pub fn spec_files() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("specs");
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .expect("specs/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    paths
}

/// Quiet engine options on `dir` with `threads` workers.
pub fn options(dir: &Path, threads: usize) -> Options {
    Options {
        threads: Some(threads),
        quiet: true,
        ..Options::new(dir)
    }
}

/// Runs `spec`, panicking with the engine's error.
pub fn run(spec: &Experiment, opts: &Options) -> Run {
    match engine::run_experiment(spec, opts) {
        Ok(r) => r,
        Err(e) => panic!("run failed: {e}"),
    }
}

/// The outcome of a complete unsharded run.
pub fn outcome(r: Run) -> Outcome {
    r.outcome.expect("a complete unsharded run has an outcome")
}

/// Jobs computed (not cached) by a run.
pub fn computed(r: &Run) -> usize {
    r.stats.iter().map(|s| s.computed).sum()
}
