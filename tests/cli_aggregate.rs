//! `trmeta aggregate`: aggregates pooled across results directories from their `scores.csv`
//! alone. Pooling one directory under its master seed reproduces its own `aggregates.csv`
//! byte for byte; pooling two environments gives the statistics of the union of their strata
//! (recomputed here from the two `scores.csv` by the published definitions); directories that
//! cannot be pooled, and bad arguments, are clear errors.

mod cli_common;

use std::fs;
use std::path::{Path, PathBuf};

use cli_common::*;

/// Runs `name`'s ci profile (with `sets`) into `dir/results/<into>` and returns the directory.
fn results(dir: &Path, name: &str, into: &str, sets: &[&str]) -> PathBuf {
    let out = dir.join("results").join(into);
    let mut args = vec![
        "run".to_string(),
        spec(name),
        "--profile".into(),
        "ci".into(),
        "--quiet".into(),
        "--results".into(),
        out.to_string_lossy().into_owned(),
    ];
    for s in sets {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    ok_in(dir, &args);
    out
}

fn master_seed(results: &Path) -> String {
    let m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(results.join("manifest.json")).unwrap()).unwrap();
    m["master_seed"].as_u64().expect("master_seed").to_string()
}

/// The rows of a CSV file as maps column → text.
fn rows(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = fs::read_to_string(path).unwrap();
    let records = trmeta::report::parse_csv(&text).expect("csv");
    let (header, body) = records.split_first().expect("header");
    body.iter()
        .map(|r| {
            header
                .fields
                .iter()
                .cloned()
                .zip(r.fields.iter().cloned())
                .collect()
        })
        .collect()
}

fn float(s: &str) -> f64 {
    match s {
        "-inf" => f64::NEG_INFINITY,
        "inf" => f64::INFINITY,
        _ => s.parse().unwrap(),
    }
}

/// Per method, its normalised scores per stratum (environment/architecture), strata in file
/// order, from several scores.csv read one after the other.
fn matrix(files: &[&Path], method: &str) -> Vec<Vec<f64>> {
    let mut strata: Vec<(String, Vec<f64>)> = Vec::new();
    for f in files {
        for r in rows(&f.join("scores.csv")) {
            if r["method"] != method {
                continue;
            }
            let key = format!("{}/{}", r["environment"], r["architecture"]);
            let x = float(&r["normalised"]);
            match strata.iter_mut().find(|(k, _)| *k == key) {
                Some((_, v)) => v.push(x),
                None => strata.push((key, vec![x])),
            }
        }
    }
    strata.into_iter().map(|(_, v)| v).collect()
}

/// The interquartile mean by its definition: sort every score, drop ⌊n/4⌋ from each end,
/// average the rest.
fn iqm(m: &[Vec<f64>]) -> f64 {
    let mut all: Vec<f64> = m.iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    let k = all.len() / 4;
    let mid = &all[k..all.len() - k];
    mid.iter().sum::<f64>() / mid.len() as f64
}

#[test]
fn one_directory_under_its_seed_reproduces_its_aggregates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let r = results(dir.path(), "minigolf", "minigolf", &[]);
    let out = dir.path().join("pooled");
    let seed = master_seed(&r);
    let o = ok_in(
        dir.path(),
        &[
            "aggregate",
            &r.to_string_lossy(),
            "--seed",
            &seed,
            "--out",
            &out.to_string_lossy(),
        ],
    );
    assert_eq!(
        fs::read(out.join("aggregates.csv")).unwrap(),
        fs::read(r.join("aggregates.csv")).unwrap(),
        "pooling one directory under its master seed is that directory's aggregates"
    );
    let md = stdout(&o);
    assert_eq!(md, fs::read_to_string(out.join("aggregates.md")).unwrap());
    assert!(
        md.contains("# Aggregates over 3 test architectures of minigolf"),
        "{md}"
    );
    assert!(md.contains(&format!("seed {seed}")), "{md}");
    let svg = fs::read_to_string(out.join("profile.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("meta"), "{svg}");
    // Another seed draws other resamples: the same point estimates, other intervals.
    let other = dir.path().join("other");
    ok_in(
        dir.path(),
        &[
            "aggregate",
            &r.to_string_lossy(),
            "--out",
            &other.to_string_lossy(),
        ],
    );
    let (a, b) = (
        rows(&out.join("aggregates.csv")),
        rows(&other.join("aggregates.csv")),
    );
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            (&x["method"], &x["iqm"], &x["mean"]),
            (&y["method"], &y["iqm"], &y["mean"])
        );
    }
    assert!(a.iter().zip(&b).any(|(x, y)| x["iqm_lo"] != y["iqm_lo"]));
}

#[test]
fn two_environments_pool_their_strata() {
    let dir = tempfile::tempdir().expect("tempdir");
    let e = results(dir.path(), "elikoeidis", "elikoeidis", &[]);
    let m = results(dir.path(), "minigolf", "minigolf", &[]);
    let out = dir.path().join("pooled");
    let o = ok_in(
        dir.path(),
        &[
            "aggregate",
            &e.to_string_lossy(),
            &m.to_string_lossy(),
            "--reps",
            "500",
            "--out",
            &out.to_string_lossy(),
        ],
    );
    let md = stdout(&o);
    assert!(md.contains("of elikoeidis, minigolf"), "{md}");
    assert!(md.contains("500 resamples, seed 0"), "{md}");
    let table = rows(&out.join("aggregates.csv"));
    let labels: Vec<&str> = table.iter().map(|r| r["method"].as_str()).collect();
    // Methods both have (by label); the λ only one grid holds are left out and named.
    let in_both = |l: &str| {
        [&e, &m]
            .iter()
            .all(|d| rows(&d.join("scores.csv")).iter().any(|r| r["method"] == l))
    };
    for l in &labels {
        assert!(in_both(l), "{l} pooled but missing somewhere");
    }
    for must in ["meta", "random", "best_fixed"] {
        assert!(labels.contains(&must), "{labels:?}");
    }
    for r in rows(&e.join("scores.csv"))
        .iter()
        .chain(&rows(&m.join("scores.csv")))
    {
        let l = r["method"].as_str();
        assert_eq!(labels.contains(&l), in_both(l), "{l}");
        if !in_both(l) {
            assert!(md.contains(l), "{l} not listed as left out:\n{md}");
        }
    }
    let dirs = [e.as_path(), m.as_path()];
    let meta = matrix(&dirs, "meta");
    assert_eq!(meta.len(), 4, "1 elikoeidis + 3 minigolf strata");
    for r in &table {
        let x = matrix(&dirs, &r["method"]);
        assert_eq!(r["strata"], "4");
        assert_eq!(
            r["scores"],
            x.iter().map(Vec::len).sum::<usize>().to_string()
        );
        let want = iqm(&x);
        let got = float(&r["iqm"]);
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1.0),
            "{}: {got} vs {want}",
            r["method"]
        );
        let (lo, hi) = (float(&r["iqm_lo"]), float(&r["iqm_hi"]));
        assert!(lo <= hi, "{r:?}");
        if r["method"] != "meta" {
            let p = improvement_by_pairs(&meta, &x);
            assert_eq!(float(&r["p_meta_better"]), p, "{}", r["method"]);
        }
    }
}

#[test]
fn directories_that_cannot_be_pooled_are_clear_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let e = results(dir.path(), "elikoeidis", "elikoeidis", &[]);
    let raw_e = results(
        dir.path(),
        "elikoeidis",
        "eli-raw",
        &["aggregates.normalise=\"raw\""],
    );
    let raw_m = results(
        dir.path(),
        "minigolf",
        "mg-raw",
        &["aggregates.normalise=\"raw\""],
    );
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let fails = |args: &[&str], code: i32, needle: &str| {
        let o = run_in(dir.path(), args);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    };
    fails(
        &["aggregate", &s(&e), &s(&raw_e)],
        1,
        "pool scores normalised one way",
    );
    fails(
        &["aggregate", &s(&raw_e), &s(&raw_m)],
        1,
        "not on one scale",
    );
    // Raw scores of one environment pool (no optimality gap without a γ).
    let o = ok_in(dir.path(), &["aggregate", &s(&raw_e), &s(&raw_e)]);
    assert!(!stdout(&o).contains("optimality gap: γ"), "{}", stdout(&o));
    let missing = dir.path().join("nothing");
    fs::create_dir_all(&missing).unwrap();
    fails(&["aggregate", &s(&missing)], 1, "trmeta report");
    let damaged = dir.path().join("damaged");
    fs::create_dir_all(&damaged).unwrap();
    let text = fs::read_to_string(e.join("scores.csv")).unwrap();
    fs::write(
        damaged.join("scores.csv"),
        text.replacen(",fixed_range", ",sideways", 1),
    )
    .unwrap();
    fails(
        &["aggregate", &s(&damaged)],
        1,
        "unknown normalisation `sideways`",
    );
    fails(
        &["aggregate", &s(&e), "--reps", "5"],
        2,
        "--reps must be in 100..=100000",
    );
    fails(
        &["aggregate", &s(&e), "--level", "1.5"],
        2,
        "--level must be in (0, 1)",
    );
}
