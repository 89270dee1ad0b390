//! Every output path of every command is checked before any work: a regular file, a
//! symbolic link to a file, a path under a file and a non-empty directory trmeta did not
//! write are refused with exit 2 and the path, and nothing in the working directory is
//! renamed, created or removed.

mod cli_common;

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use cli_common::{ok_in, run_in, spec, stderr};

/// Every entry under `dir` (relative path → file bytes, or a marker for directories and
/// links), to show that a refused command changed nothing.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in fs::read_dir(dir).expect("readable") {
            let e = e.expect("entry");
            let rel = e.path().strip_prefix(root).unwrap().display().to_string();
            let t = e.file_type().expect("type");
            if t.is_symlink() {
                let target = fs::read_link(e.path()).expect("link");
                out.insert(rel, format!("-> {}", target.display()).into_bytes());
            } else if t.is_dir() {
                out.insert(rel.clone(), b"<dir>".to_vec());
                walk(root, &e.path(), out);
            } else {
                out.insert(rel, fs::read(e.path()).expect("file"));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// A working directory holding the user's things: `notes.txt` (a file), `link` (a symbolic
/// link to it) and `mine/` (a directory with a file of its own).
fn user_dir() -> tempfile::TempDir {
    let t = tempfile::tempdir().expect("tempdir");
    fs::write(t.path().join("notes.txt"), "the user's notes\n").unwrap();
    std::os::unix::fs::symlink("notes.txt", t.path().join("link")).unwrap();
    fs::create_dir(t.path().join("mine")).unwrap();
    fs::write(t.path().join("mine/thesis.tex"), "\\begin{document}\n").unwrap();
    t
}

/// The command lines that take a directory output, with `{}` where the path goes.
fn directory_flags() -> Vec<Vec<String>> {
    let s = spec("minigolf");
    let smoke = |cmd: &str, rest: &[&str]| {
        let mut v = vec![
            cmd.to_string(),
            s.clone(),
            "--profile".into(),
            "smoke".into(),
        ];
        v.extend(rest.iter().map(|r| r.to_string()));
        v
    };
    vec![
        smoke("run", &["--quiet", "--results", "{}"]),
        smoke("run", &["--quiet", "--store", "{}"]),
        smoke(
            "run",
            &["--quiet", "--sweep", "lambda-range", "--results", "{}/sub"],
        ),
        smoke("report", &["--results", "{}"]),
        smoke("report", &["--store", "{}"]),
        smoke("check", &["--quiet", "--golden", "{}/sub"]),
        smoke("bless", &["--quiet", "--golden", "{}/sub"]),
        smoke("bless", &["--quiet", "--store", "{}"]),
        smoke("slurm", &["--logs", "{}"]),
        vec!["compare".into(), ".".into(), "--out".into(), "{}".into()],
        vec!["aggregate".into(), ".".into(), "--out".into(), "{}".into()],
        vec!["figures".into(), ".".into(), "--out".into(), "{}".into()],
    ]
}

fn with_path(args: &[String], path: &str) -> Vec<String> {
    args.iter().map(|a| a.replace("{}", path)).collect()
}

/// Runs `args` in `dir`, asserting exit 2, a message naming `named` and containing `why`,
/// and an unchanged working directory.
fn refused(dir: &Path, args: &[String], named: &str, why: &str) {
    let before = snapshot(dir);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = run_in(dir, &refs);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(named) && err.contains(why), "{args:?}: {err}");
    assert_eq!(
        snapshot(dir),
        before,
        "{args:?} changed the working directory"
    );
}

#[test]
fn a_directory_output_that_is_a_regular_file_is_refused_and_kept() {
    let t = user_dir();
    for args in directory_flags() {
        // `{}/sub` flags (a root with trmeta's own subdirectory) meet the file as an ancestor.
        let args = with_path(&args, "notes.txt");
        let why = if args.iter().any(|a| a == "notes.txt") {
            "is a regular file, not a directory"
        } else {
            "lies under notes.txt, which is a regular file"
        };
        refused(t.path(), &args, "notes.txt", why);
    }
    assert_eq!(
        fs::read_to_string(t.path().join("notes.txt")).unwrap(),
        "the user's notes\n"
    );
}

#[test]
fn a_directory_output_that_is_a_symbolic_link_to_a_file_is_refused() {
    let t = user_dir();
    for args in directory_flags() {
        let args = with_path(&args, "link");
        let why = if args.iter().any(|a| a == "link") {
            "is a symbolic link to a regular file"
        } else {
            "lies under link, which is a regular file"
        };
        refused(t.path(), &args, "link", why);
    }
}

#[test]
fn a_directory_output_under_a_regular_file_is_refused() {
    let t = user_dir();
    for args in directory_flags() {
        let args = with_path(&args, "notes.txt/deeper");
        refused(
            t.path(),
            &args,
            "notes.txt/deeper",
            "lies under notes.txt, which is a regular file, not a directory",
        );
    }
}

#[test]
fn a_non_empty_directory_trmeta_did_not_write_is_refused_and_left_alone() {
    let t = user_dir();
    for args in directory_flags() {
        // Roots (`{}/sub`, `--logs`) only receive trmeta's own subdirectories: point their
        // subdirectory itself at the user's directory.
        let args: Vec<String> = with_path(&args, "mine")
            .iter()
            .map(|a| a.replace("mine/sub", "mine"))
            .collect();
        if args.iter().any(|a| a == "--logs" || a == "--golden")
            || args.contains(&"--sweep".to_string())
        {
            continue;
        }
        refused(
            t.path(),
            &args,
            "mine",
            "non-empty directory trmeta did not write",
        );
    }
    // The golden directory of a spec is golden's own layout or refused.
    let s = spec("minigolf");
    fs::create_dir_all(t.path().join("g/minigolf")).unwrap();
    std::os::unix::fs::symlink("../../mine", t.path().join("g/minigolf/smoke")).unwrap();
    let args: Vec<String> = [
        "bless",
        &s,
        "--profile",
        "smoke",
        "--quiet",
        "--golden",
        "g",
    ]
    .iter()
    .map(|a| a.to_string())
    .collect();
    refused(t.path(), &args, "g/minigolf/smoke", "holds `thesis.tex`");
    // A sweep's directory too.
    fs::create_dir_all(t.path().join("r")).unwrap();
    std::os::unix::fs::symlink("../mine", t.path().join("r/sweep-lambda-range")).unwrap();
    let args: Vec<String> = [
        "run",
        &s,
        "--profile",
        "smoke",
        "--quiet",
        "--sweep",
        "lambda-range",
        "--results",
        "r",
    ]
    .iter()
    .map(|a| a.to_string())
    .collect();
    refused(t.path(), &args, "sweep-lambda-range", "did not write");
}

#[test]
fn slurm_out_replaces_a_regular_file_but_never_a_directory_or_a_link() {
    let t = user_dir();
    let s = spec("minigolf");
    let slurm = |out: &str| -> Vec<String> {
        ["slurm", &s, "--profile", "smoke", "--out", out]
            .iter()
            .map(|a| a.to_string())
            .collect()
    };
    refused(
        t.path(),
        &slurm("mine"),
        "mine",
        "is a directory, not a regular file",
    );
    refused(
        t.path(),
        &slurm("link"),
        "link",
        "is a symbolic link, not a regular file",
    );
    refused(
        t.path(),
        &slurm("notes.txt/job.sh"),
        "notes.txt/job.sh",
        "lies under notes.txt",
    );
    fs::write(t.path().join("job.sh"), "old script\n").unwrap();
    ok_in(
        t.path(),
        &["slurm", &s, "--profile", "smoke", "--out", "job.sh"],
    );
    let script = fs::read_to_string(t.path().join("job.sh")).unwrap();
    assert!(script.starts_with("#!/usr/bin/env bash"), "{script}");
}

#[test]
fn an_empty_directory_and_a_link_to_one_take_results_and_the_link_stays() {
    let t = user_dir();
    fs::create_dir(t.path().join("empty")).unwrap();
    std::os::unix::fs::symlink("empty", t.path().join("to-empty")).unwrap();
    let s = spec("minigolf");
    ok_in(
        t.path(),
        &[
            "run",
            &s,
            "--profile",
            "smoke",
            "--quiet",
            "--results",
            "to-empty",
        ],
    );
    assert!(fs::symlink_metadata(t.path().join("to-empty"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(t.path().join("empty/manifest.json").is_file());
    // trmeta's own results directory is written again; the user's file in it is carried over.
    fs::write(t.path().join("empty/my-notes.md"), "keep\n").unwrap();
    ok_in(
        t.path(),
        &[
            "run",
            &s,
            "--profile",
            "smoke",
            "--quiet",
            "--results",
            "empty",
        ],
    );
    assert_eq!(
        fs::read_to_string(t.path().join("empty/my-notes.md")).unwrap(),
        "keep\n"
    );
}
