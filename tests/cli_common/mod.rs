//! Helpers of the process-level CLI tests: run the real `trmeta` binary in a working directory
//! and read the result tables back.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The result files whose bytes must not depend on threads, shards, resumes or the machine
/// (everything but `manifest.json`, which records machine facts).
pub const TABLES: &[&str] = &[
    "aggregates.csv",
    "claims.md",
    "curves.csv",
    "dataset.csv",
    "importance.csv",
    "runs.csv",
    "scores.csv",
    "summary.md",
    "validation.csv",
    "validation_runs.csv",
];

pub fn spec(name: &str) -> String {
    format!("{}/specs/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

pub fn trmeta(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trmeta"));
    c.current_dir(dir);
    c
}

/// Runs `trmeta args…` in `dir` and returns its output.
pub fn run_in(dir: &Path, args: &[&str]) -> Output {
    trmeta(dir).args(args).output().expect("trmeta starts")
}

/// Like [`run_in`] but asserts exit 0 and shows stderr otherwise.
pub fn ok_in(dir: &Path, args: &[&str]) -> Output {
    let out = run_in(dir, args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "trmeta {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The smoke results directory of minigolf under `dir`.
pub fn smoke_results(dir: &Path) -> PathBuf {
    dir.join("results/minigolf/smoke")
}

/// The bytes of every table (plus the figures) of a results directory, in a fixed order.
pub fn table_bytes(results: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = TABLES
        .iter()
        .map(|f| {
            let p = results.join(f);
            let b = fs::read(&p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()));
            (f.to_string(), b)
        })
        .collect();
    let mut figs: Vec<PathBuf> = fs::read_dir(results.join("figures"))
        .expect("figures/ exists")
        .map(|e| e.expect("entry").path())
        .collect();
    figs.sort();
    for p in figs {
        let name = format!("figures/{}", p.file_name().unwrap().to_string_lossy());
        out.push((name, fs::read(&p).expect("figure readable")));
    }
    out
}

/// Asserts two results directories hold byte-identical tables, naming the first that differs.
pub fn assert_same_tables(a: &Path, b: &Path) {
    let ta = table_bytes(a);
    let tb = table_bytes(b);
    let names_a: Vec<&String> = ta.iter().map(|(n, _)| n).collect();
    let names_b: Vec<&String> = tb.iter().map(|(n, _)| n).collect();
    assert_eq!(names_a, names_b, "different result files");
    for ((n, x), (_, y)) in ta.iter().zip(&tb) {
        assert!(
            x == y,
            "{n} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// Regular files under `dir`, recursively, sorted.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.is_file() {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// `(computed, cached)` of `stage` from the stats lines `trmeta run` prints on stderr.
pub fn stage_counts(stderr: &str, stage: &str) -> (usize, usize) {
    let line = stderr
        .lines()
        .find(|l| l.starts_with(&format!("{stage}: ")))
        .unwrap_or_else(|| panic!("no `{stage}:` stats line in\n{stderr}"));
    let num = |what: &str| -> usize {
        line.split(", ")
            .find_map(|p| p.strip_suffix(what).map(|n| n.trim().to_string()))
            .unwrap_or_else(|| panic!("no `{what}` in `{line}`"))
            .parse()
            .expect("a count")
    };
    (num(" computed"), num(" cached"))
}

/// Every file under `dir` (relative path with `/` → bytes).
pub fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).expect("readable") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).expect("under dir");
                out.insert(
                    rel.to_string_lossy().replace('\\', "/"),
                    fs::read(&p).expect("readable"),
                );
            }
        }
    }
    out
}

/// [`tree`] without the manifests (`manifest.json` at any depth), which record machine facts.
pub fn tree_without_manifests(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut t = tree(dir);
    t.retain(|name, _| name != "manifest.json" && !name.ends_with("/manifest.json"));
    t
}

/// The words of the row of `stage` in a `trmeta plan --sweep` table.
pub fn plan_row(plan: &str, stage: &str) -> Vec<String> {
    plan.lines()
        .find(|l| l.split_whitespace().next() == Some(stage))
        .unwrap_or_else(|| panic!("no `{stage}` row in:\n{plan}"))
        .split_whitespace()
        .map(str::to_string)
        .collect()
}

/// `a` and `b` hold the same files with the same bytes (`what` names the comparison).
pub fn assert_same_files(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>, what: &str) {
    let (na, nb): (Vec<&String>, Vec<&String>) = (a.keys().collect(), b.keys().collect());
    assert_eq!(na, nb, "{what}: the same files");
    for (name, bytes) in a {
        assert!(b[name] == *bytes, "{what}: {name} differs");
    }
}

/// P(X > Y) from its definition, independently of trmeta's counting form: per stratum the
/// sum over every pair (xᵢ, yⱼ) of 1 if xᵢ > yⱼ, ½ if equal, 0 otherwise, over n·m, then the
/// mean over strata (Agarwal et al. 2021).
pub fn improvement_by_pairs(x: &[Vec<f64>], y: &[Vec<f64>]) -> f64 {
    let per: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(xs, ys)| {
            let mut s = 0.0;
            for &a in xs {
                for &b in ys {
                    s += if a > b {
                        1.0
                    } else if a == b {
                        0.5
                    } else {
                        0.0
                    };
                }
            }
            s / (xs.len() * ys.len()) as f64
        })
        .collect();
    per.iter().sum::<f64>() / per.len() as f64
}
