//! Exit codes and messages of the subcommands around the run: a bad spec exits 2 on every
//! subcommand (before anything is written), `report` needs a computed store, `rollout`
//! prints its documented CSV and rejects unknown task parameters with a suggestion, `slurm`
//! writes its script.

mod cli_common;

use std::fs;

use cli_common::*;

#[test]
fn a_bad_spec_exits_2_on_every_subcommand_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bad = dir.path().join("bad.toml");
    fs::write(&bad, "name = 3\n").expect("write");
    let bad = bad.to_string_lossy().into_owned();
    for cmd in [
        "run", "plan", "check", "bless", "rollout", "report", "slurm", "validate",
    ] {
        let out = run_in(dir.path(), &[cmd, bad.as_str()]);
        assert_eq!(out.status.code(), Some(2), "{cmd}: {}", stderr(&out));
        assert!(stderr(&out).contains("bad.toml"), "{cmd}: {}", stderr(&out));
    }
    let left: Vec<_> = fs::read_dir(dir.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(left, ["bad.toml"], "a failed command wrote files");
}

#[test]
fn report_refuses_an_uncomputed_store_and_rewrites_results_from_a_computed_one() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let out = run_in(dir.path(), &["report", s.as_str(), "--profile", "smoke"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("jobs not computed; run `trmeta run` first"),
        "{}",
        stderr(&out)
    );
    ok_in(
        dir.path(),
        &["run", s.as_str(), "--profile", "smoke", "--quiet"],
    );
    let r = smoke_results(dir.path());
    let before = table_bytes(&r);
    fs::remove_file(r.join("curves.csv")).expect("rm");
    ok_in(dir.path(), &["report", s.as_str(), "--profile", "smoke"]);
    assert_eq!(table_bytes(&r), before);
}

#[test]
fn rollout_prints_the_documented_csv_for_a_given_task_and_architecture() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let args = [
        "rollout",
        s.as_str(),
        "--task",
        "friction=0.1,putter_length=0.8",
        "--architecture",
        "{ hidden = [4] }",
        "--episodes",
        "3",
        "--seed",
        "7",
    ];
    let out = ok_in(dir.path(), &args);
    let text = stdout(&out);
    let mut lines = text.lines();
    let task = lines.next().expect("task line");
    assert!(task.starts_with("# task: kind=minigolf"), "{task}");
    assert!(
        task.contains("putter_length=0.8") && task.contains("friction=0.1"),
        "{task}"
    );
    assert_eq!(
        lines.next(),
        Some("episode,t,distance,action,applied_action,reward,next_distance,done")
    );
    let episodes: std::collections::BTreeSet<&str> =
        lines.map(|l| l.split(',').next().unwrap_or("")).collect();
    assert_eq!(episodes.into_iter().collect::<Vec<_>>(), ["0", "1", "2"]);
    // Seeded: the same command prints the same bytes.
    assert_eq!(ok_in(dir.path(), &args).stdout, out.stdout);
}

#[test]
fn rollout_rejects_unknown_task_parameters_and_bad_architectures_with_exit_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let out = run_in(
        dir.path(),
        &["rollout", s.as_str(), "--task", "fricton=0.1"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("did you mean `friction`"),
        "{}",
        stderr(&out)
    );
    let out = run_in(
        dir.path(),
        &["rollout", s.as_str(), "--architecture", "{ hiden = [4] }"],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

#[test]
fn slurm_writes_one_chained_array_per_stage() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    ok_in(
        dir.path(),
        &[
            "slurm",
            s.as_str(),
            "--profile",
            "smoke",
            "--shards",
            "2",
            "--out",
            "submit.sh",
        ],
    );
    let script = fs::read_to_string(dir.path().join("submit.sh")).expect("script");
    for stage in ["collect", "train", "validate", "test"] {
        assert!(script.contains(&format!("--stage {stage}")), "{script}");
    }
    assert_eq!(
        script.matches("--dependency=afterok").count(),
        4,
        "{script}"
    );
}
