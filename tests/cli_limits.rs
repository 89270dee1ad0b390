//! Limits of size and memory, met before anything is allocated: a plan of millions of jobs is
//! costed and refused from its counts (under an address-space limit that building it would
//! exceed), a spec over the memory bound is refused by `validate` and by `run --yes` naming
//! the bound, a run over the process's address-space limit is refused naming that limit, and
//! a spec that is accepted runs under it (never SIGABRT on a failed allocation).

mod cli_common;

use std::process::{Command, Output};

use cli_common::{spec, stderr, stdout};

/// `trmeta args…` in `dir` under `ulimit -v kib` (the address-space limit a shared login node
/// or a Slurm job sets).
fn limited(dir: &std::path::Path, kib: u64, args: &[&str]) -> Output {
    Command::new("sh")
        .current_dir(dir)
        .arg("-c")
        .arg(format!("ulimit -v {kib} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_trmeta"))
        .args(args)
        .output()
        .expect("sh starts")
}

const MIB: u64 = 1024;

/// The typo: a million Minigolf sessions (5 million jobs, 7.4 GB when the plan was
/// built to cost it).
fn million_sessions(cmd: &str) -> Vec<String> {
    vec![
        cmd.to_string(),
        spec("minigolf"),
        "--set".into(),
        "dataset.sessions=1000000".into(),
    ]
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn a_plan_of_millions_of_jobs_is_refused_and_estimated_from_its_counts() {
    let t = tempfile::tempdir().expect("tempdir");
    let run = million_sessions("run");
    let out = limited(t.path(), 256 * MIB, &strs(&run));
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("5018510 jobs") && err.contains("over the budget of 1 CPU-hour"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(t.path()).unwrap().count(),
        0,
        "nothing written"
    );
    let plan = million_sessions("plan");
    let out = limited(t.path(), 256 * MIB, &strs(&plan));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("5018510") && text.contains("this plan is over it"),
        "{text}"
    );
    assert!(
        text.contains("estimated peak memory on")
            && text.contains("this plan is over it: `trmeta validate` and `trmeta run` refuse it"),
        "{text}"
    );
}

#[test]
fn a_spec_over_the_memory_bound_is_refused_by_validate_and_by_run_yes_naming_it() {
    let t = tempfile::tempdir().expect("tempdir");
    let mut run = million_sessions("run");
    run.push("--yes".into());
    let validate = million_sessions("validate");
    for args in [run, validate] {
        let out = limited(t.path(), 256 * MIB, &strs(&args));
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("estimated peak memory")
                && err.contains("over the bound of 16.0 GiB for a spec")
                && err.contains("the largest part: the meta-dataset"),
            "{args:?}: {err}"
        );
    }
    assert_eq!(
        std::fs::read_dir(t.path()).unwrap().count(),
        0,
        "nothing written"
    );
}

#[test]
fn a_run_over_the_address_space_limit_is_refused_naming_the_limit() {
    // Within the bound of a spec and the CPU budget, but not within 1 GiB of address space.
    let t = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let args = [
        "run",
        &s,
        "--profile",
        "smoke",
        "--quiet",
        "--set",
        "dataset.sessions=100000",
    ];
    let out = limited(t.path(), 1024 * MIB, &args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("is over the address-space limit (ulimit -v) of 1.0 GiB")
            && err.contains("fewer --threads"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(t.path()).unwrap().count(),
        0,
        "nothing written"
    );
}

#[test]
fn a_grid_of_a_million_trains_under_a_4_gib_address_space() {
    // It validated, then asked for one 4.0 GB block in training and aborted with SIGABRT.
    let t = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let args = [
        "run",
        &s,
        "--profile",
        "smoke",
        "--quiet",
        "--set",
        "meta.grid={count=1000000}",
        "--stage",
        "train",
    ];
    let out = limited(t.path(), 4096 * MIB, &args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(
        stdout(&out).contains("stopped after stage train"),
        "{}",
        stdout(&out)
    );
}
