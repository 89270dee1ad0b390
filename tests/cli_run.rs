//! `trmeta run` as a process: the files it writes, and that their bytes depend on neither the
//! thread count, nor sharding into separate processes, nor a kill and resume, nor a corrupted
//! artifact; a changed `test.runs` recomputes only the test stage; an unwritable results
//! directory is a clear error that leaves earlier results intact.

mod cli_common;

use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use cli_common::*;

const SMOKE: [&str; 3] = ["--profile", "smoke", "--quiet"];

fn smoke_args<'a>(spec_path: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["run", spec_path];
    v.extend(SMOKE);
    v.extend(extra);
    v
}

#[test]
fn run_writes_every_result_file_prints_the_summary_and_the_claims() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let out = ok_in(dir.path(), &smoke_args(&s, &[]));
    let r = smoke_results(dir.path());
    for f in TABLES.iter().chain(&["manifest.json"]) {
        assert!(r.join(f).is_file(), "{f} missing");
    }
    let figs = fs::read_dir(r.join("figures")).expect("figures/").count();
    assert!(figs >= 2, "expected figures, found {figs}");
    let stdout = stdout(&out);
    let summary = fs::read_to_string(r.join("summary.md")).expect("summary");
    assert!(
        stdout.starts_with(&summary),
        "stdout does not start with summary.md"
    );
    assert!(stdout.contains("claim 1 meta_ge_best_fixed"), "{stdout}");
    let manifest = fs::read_to_string(r.join("manifest.json")).expect("manifest");
    assert!(manifest.contains("\"profile\""), "{manifest}");
}

#[test]
fn tables_are_byte_identical_for_one_and_two_threads() {
    let a = tempfile::tempdir().expect("tempdir");
    let b = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    ok_in(a.path(), &smoke_args(&s, &["--threads", "1"]));
    ok_in(b.path(), &smoke_args(&s, &["--threads", "2"]));
    assert_same_tables(&smoke_results(a.path()), &smoke_results(b.path()));
}

#[test]
fn two_concurrent_shard_processes_then_a_plain_run_equal_an_unsharded_run() {
    let sharded = tempfile::tempdir().expect("tempdir");
    let plain = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let children: Vec<_> = ["0/2", "1/2"]
        .iter()
        .map(|sh| {
            trmeta(sharded.path())
                .args(smoke_args(&s, &["--shard", sh, "--threads", "1"]))
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("shard starts")
        })
        .collect();
    for c in children {
        let out = c.wait_with_output().expect("shard ends");
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert!(stdout(&out).contains("shard"), "{}", stdout(&out));
    }
    // A shard writes no tables.
    assert!(!smoke_results(sharded.path()).exists());
    ok_in(sharded.path(), &smoke_args(&s, &[]));
    ok_in(plain.path(), &smoke_args(&s, &[]));
    assert_same_tables(&smoke_results(sharded.path()), &smoke_results(plain.path()));
}

/// Artifact files in the store of `dir` (artifacts and the engine's index entries).
fn store_files(dir: &Path) -> usize {
    files_under(&dir.join("runs"))
        .iter()
        .filter(|p| {
            !p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(".tmp"))
        })
        .count()
}

#[test]
fn a_run_killed_during_the_test_stage_resumes_to_the_same_bytes() {
    // A test stage big enough to be interrupted: 2 architectures × 5 methods × 20 runs.
    // (--results: a --set run would otherwise get its own results/minigolf/smoke+<hash>/.)
    let extra = [
        "--set",
        "test.runs=20",
        "--results",
        "results/minigolf/smoke",
        "--threads",
        "1",
    ];
    let s = spec("minigolf");
    // How many store files exist once every stage before the test is done.
    let before_test = tempfile::tempdir().expect("tempdir");
    ok_in(
        before_test.path(),
        &smoke_args(&s, &[&extra[..], &["--stage", "validate"]].concat()),
    );
    let pre = store_files(before_test.path());

    let killed = tempfile::tempdir().expect("tempdir");
    let mut child = trmeta(killed.path())
        .args(smoke_args(&s, &extra))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("starts");
    let start = Instant::now();
    while store_files(killed.path()) < pre + 6 {
        assert!(
            child.try_wait().expect("waits").is_none(),
            "the run ended before the test stage could be interrupted"
        );
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no test artifacts"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill");
    child.wait().expect("reaped");
    assert!(
        !smoke_results(killed.path()).join("curves.csv").exists(),
        "the run finished before it was killed"
    );

    // Not quiet: the stats on stderr tell what was cached.
    let mut resume: Vec<&str> = vec!["run", &s, "--profile", "smoke"];
    resume.extend_from_slice(&extra[..4]);
    let out = ok_in(killed.path(), &resume);
    let (computed, cached) = stage_counts(&stderr(&out), "test");
    assert!(
        cached > 0 && computed > 0,
        "test: {cached} cached, {computed} computed"
    );
    let clean = tempfile::tempdir().expect("tempdir");
    ok_in(clean.path(), &smoke_args(&s, &extra[..4]));
    assert_same_tables(&smoke_results(killed.path()), &smoke_results(clean.path()));
}

#[test]
fn a_corrupted_artifact_is_reported_recomputed_and_the_bytes_stay_equal() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    ok_in(dir.path(), &smoke_args(&s, &[]));
    let before = table_bytes(&smoke_results(dir.path()));
    // The largest file is an artifact every run reads (a session log or a model), not an
    // index entry.
    let victim = files_under(&dir.path().join("runs"))
        .into_iter()
        .max_by_key(|p| fs::metadata(p).map(|m| m.len()).unwrap_or(0))
        .expect("an artifact");
    let mut bytes = fs::read(&victim).expect("read");
    let last = bytes.len() - 1;
    bytes[last] ^= 0x01;
    fs::write(&victim, &bytes).expect("write");

    let out = ok_in(dir.path(), &smoke_args(&s, &[]));
    let err = stderr(&out);
    assert!(err.contains("corrupt"), "corruption not reported:\n{err}");
    assert_eq!(table_bytes(&smoke_results(dir.path())), before);
    // Recomputed, hence valid again: a third run finds nothing corrupt.
    let out = ok_in(dir.path(), &smoke_args(&s, &[]));
    assert!(!stderr(&out).contains("corrupt"), "{}", stderr(&out));
}

#[test]
fn changing_test_runs_recomputes_no_collect_or_train_job() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let args = ["run", s.as_str(), "--profile", "smoke"];
    ok_in(dir.path(), &args);
    let out = ok_in(dir.path(), &[&args[..], &["--set", "test.runs=3"]].concat());
    let err = stderr(&out);
    for stage in ["collect", "train", "validate"] {
        let (computed, cached) = stage_counts(&err, stage);
        assert_eq!(computed, 0, "{stage} recomputed:\n{err}");
        assert!(cached > 0, "{err}");
    }
    let (computed, _) = stage_counts(&err, "test");
    assert!(computed > 0, "the new test runs were not computed:\n{err}");
}

#[test]
fn an_unwritable_results_dir_is_a_clear_error_and_earlier_results_stay_intact() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    ok_in(dir.path(), &smoke_args(&s, &[]));
    let before = table_bytes(&smoke_results(dir.path()));

    // A read-only parent stops writes, except for root (tests often run as root): there a
    // directory under /proc, which no one can create. (A path under a regular file is refused
    // before any work, exit 2: tests/cli_paths.rs.)
    let ro = dir.path().join("readonly");
    fs::create_dir(&ro).expect("mkdir");
    let mut perms = fs::metadata(&ro).expect("meta").permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o555);
    fs::set_permissions(&ro, perms).expect("chmod");
    let target = if fs::write(ro.join("probe"), b"x").is_err() {
        ro.join("sub")
    } else {
        Path::new("/proc/trmeta-no-such-dir/sub").to_path_buf()
    };
    let target = target.to_string_lossy().into_owned();
    let out = run_in(
        dir.path(),
        &smoke_args(&s, &["--set", "test.runs=3", "--results", &target]),
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.starts_with("error: cannot write results"), "{err}");
    assert_eq!(table_bytes(&smoke_results(dir.path())), before);
    // The artifacts are intact too: the same run into a writable directory computes nothing.
    let out = ok_in(
        dir.path(),
        &[
            "run",
            s.as_str(),
            "--profile",
            "smoke",
            "--set",
            "test.runs=3",
        ],
    );
    assert_eq!(stage_counts(&stderr(&out), "test").0, 0, "{}", stderr(&out));
}

#[test]
fn a_plan_over_the_budget_needs_yes_and_prints_the_estimate() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let out = run_in(
        dir.path(),
        &["run", s.as_str(), "--set", "dataset.sessions=200000"],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("CPU-hours") && err.contains("environment steps") && err.contains("--yes"),
        "{err}"
    );
    assert!(
        !dir.path().join("runs").exists(),
        "a refused run opened the store"
    );
}

/// Off a terminal (stderr is a pipe here, as under Slurm or nohup) a run prints plain progress
/// lines while it works, not only at the end.
/// The manifest records the commit trmeta was built from, even when the run happens outside
/// any repository (here a temporary directory, the spec copied there), with the run's own
/// overrides and command line.
#[test]
fn a_manifest_written_outside_the_repository_records_the_builds_commit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec_copy = dir.path().join("minigolf.toml");
    std::fs::copy(spec("minigolf"), &spec_copy).expect("copy");
    let p = spec_copy.to_string_lossy().into_owned();
    ok_in(
        dir.path(),
        &[
            "run",
            p.as_str(),
            "--profile",
            "smoke",
            "--quiet",
            "--set",
            "test.runs=3",
        ],
    );
    // A --set run writes to its own directory, named by a hash of the overrides.
    let results: Vec<std::path::PathBuf> = std::fs::read_dir(dir.path().join("results/minigolf"))
        .expect("results")
        .map(|e| e.expect("entry").path())
        .collect();
    assert_eq!(results.len(), 1, "{results:?}");
    let name = results[0]
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert!(
        name.starts_with("smoke+") && name.len() == "smoke+".len() + 8,
        "{name}"
    );
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(results[0].join("manifest.json")).expect("manifest"),
    )
    .expect("json");
    let head = std::process::Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    if let Some(head) = head {
        assert_eq!(manifest["git_commit"], head.as_str(), "{manifest}");
        assert!(manifest["git_dirty"].is_boolean(), "{manifest}");
    }
    assert_eq!(manifest["sets"][0], "test.runs=3");
    assert!(manifest["command_line"]
        .as_array()
        .is_some_and(|a| a.iter().any(|x| x == "--set")));
    assert!(manifest["rustc"]
        .as_str()
        .is_some_and(|r| r.starts_with("rustc ")));
}

/// Off a terminal (stderr is a pipe here, as under Slurm or nohup) a run prints plain progress
/// lines while it works, not only at the end.
#[test]
fn off_a_terminal_progress_lines_arrive_while_the_run_works() {
    use std::io::{BufRead, BufReader};
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    // A few seconds of work on one thread, most of it in the collect stage.
    let mut child = trmeta(dir.path())
        .args([
            "run",
            &s,
            "--profile",
            "ci",
            "--threads",
            "1",
            "--results",
            "out",
            "--set",
            "dataset.sessions=1500",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn trmeta");
    let mut lines = BufReader::new(child.stderr.take().expect("stderr")).lines();
    let mut seen = Vec::new();
    // The first line about jobs done in collect: the run is still at work (no results yet,
    // the process alive).
    let mut while_running = None;
    for line in lines.by_ref() {
        let line = line.expect("utf-8 line");
        if while_running.is_none()
            && line.starts_with("progress: collect: ")
            && line.contains("/1500 jobs")
        {
            while_running = Some((
                child.try_wait().expect("try_wait").is_none(),
                dir.path().join("out").exists(),
            ));
        }
        seen.push(line);
    }
    assert!(child.wait().expect("wait").success(), "{seen:?}");
    assert_eq!(while_running, Some((true, false)), "{seen:#?}");
    // Every line says where the stage and the run stand, by work, with ETAs.
    let progress: Vec<&String> = seen.iter().filter(|l| l.contains("/1500 jobs")).collect();
    assert!(progress.len() >= 5, "{seen:#?}");
    for l in &progress {
        assert!(
            l.contains("% of the stage's work") && l.contains("eta") && l.contains("run "),
            "{l}"
        );
    }
    assert!(
        seen.iter()
            .any(|l| l.starts_with("progress: collect: 1500 jobs done in")),
        "{seen:#?}"
    );
    assert!(
        seen.iter()
            .any(|l| l.starts_with("progress: test: computing")),
        "{seen:#?}"
    );
}

#[test]
fn quiet_runs_print_no_progress() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let out = ok_in(dir.path(), &smoke_args(&s, &[]));
    assert!(!stderr(&out).contains("progress:"), "{}", stderr(&out));
}
