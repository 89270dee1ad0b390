//! Sweeps (`--sweep`) and `trmeta compare`: the issue's 3 × 2 sweep of Minigolf's `ci`
//! profile gives, point by point, the same bytes as the six points run one by one with
//! `--set` in stores of their own; `plan` counts the jobs the points share; the comparison
//! names the swept values and each claim's numbers; bad sweeps are clear errors (exit 2),
//! before anything runs.

mod cli_common;

use std::fs;

use cli_common::*;

const LAMBDA: &str = "meta.lambda.log_uniform=[[1e-2, 0.3], [1e-2, 1.0], [1e-2, 3.0]]";
const SESSIONS: &str = "dataset.sessions=[8, 16]";

#[test]
fn sweep_points_equal_their_set_runs_and_share_jobs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let s = spec("minigolf");
    let plan = stdout(&ok_in(
        d,
        &[
            "plan",
            &s,
            "--profile",
            "ci",
            "--sweep",
            LAMBDA,
            "--sweep",
            SESSIONS,
        ],
    ));
    assert!(plan.contains("6 points"), "{plan}");
    // The sessions axis shares the 8 first sessions of each λ range; the baselines' test
    // sessions do not depend on the λ range or the meta-dataset at all.
    let cols: Vec<usize> = plan_row(&plan, "total")[1..]
        .iter()
        .map(|c| c.parse().expect("number"))
        .collect();
    assert_eq!(cols.len(), 3, "{plan}");
    assert!(cols[2] > 0 && cols[0] == cols[1] + cols[2], "{plan}");
    assert_eq!(
        plan_row(&plan, "collect"),
        ["collect", "72", "48", "24"],
        "{plan}"
    );

    ok_in(
        d,
        &[
            "run",
            &s,
            "--profile",
            "ci",
            "--sweep",
            LAMBDA,
            "--sweep",
            SESSIONS,
            "--store",
            "sweep-store",
            "--results",
            "sw",
            "--quiet",
        ],
    );
    let root = d.join("sw/sweep-cli");
    let ranges = ["[1e-2, 0.3]", "[1e-2, 1.0]", "[1e-2, 3.0]"];
    let mut i = 0;
    for range in ranges {
        for sessions in ["8", "16"] {
            let label = format!("p{i:02}");
            let alone = d.join(format!("alone-{label}"));
            ok_in(
                d,
                &[
                    "run",
                    &s,
                    "--profile",
                    "ci",
                    "--set",
                    &format!("meta.lambda.log_uniform={range}"),
                    "--set",
                    &format!("dataset.sessions={sessions}"),
                    "--store",
                    &format!("store-{label}"),
                    "--results",
                    &alone.to_string_lossy(),
                    "--quiet",
                ],
            );
            let point = root.join(&label);
            let files = tree_without_manifests(&point);
            assert!(
                files.contains_key("claims.csv") && files.len() >= 10,
                "{:?}",
                files.keys()
            );
            assert_same_files(
                &files,
                &tree_without_manifests(&alone),
                &format!("{label} against its --set run"),
            );
            // The point's overrides are in its manifest.
            let manifest = fs::read_to_string(point.join("manifest.json")).expect("manifest");
            assert!(
                manifest.contains(&format!("dataset.sessions={sessions}")),
                "{label}"
            );
            i += 1;
        }
    }
    let csv = fs::read_to_string(root.join("compare.csv")).expect("compare.csv");
    let rows = parse_rows(&csv);
    assert_eq!(rows.len(), 7, "header + 6 points:\n{csv}");
    assert_eq!(
        rows[0][..3],
        ["point", "meta.lambda.log_uniform", "dataset.sessions"]
    );
    assert_eq!(rows[1][..3], ["p00", "[0.01, 0.3]", "8"]);
    assert_eq!(rows[6][..3], ["p05", "[0.01, 3.0]", "16"]);
    // The claim columns agree with the point's own claims.csv: p03 is the ci profile itself.
    let claims = fs::read_to_string(root.join("p03/claims.csv")).expect("claims.csv");
    let verdict = rows[0]
        .iter()
        .position(|c| c == "claim1_verdict")
        .expect("claim1");
    let holds = parse_rows(&claims)[1][3].clone();
    assert_eq!(
        rows[4][verdict],
        if holds == "true" { "holds" } else { "fails" }
    );
    for f in [
        "compare.md",
        "figures/dataset.sessions.svg",
        "figures/meta.lambda.log_uniform_1_.svg",
    ] {
        assert!(root.join(f).is_file(), "{f}");
    }

    // The figures again from compare.csv alone (as the book renders a committed one).
    ok_in(d, &["figures", &root.to_string_lossy(), "--out", "refig"]);
    for f in ["dataset.sessions.svg", "meta.lambda.log_uniform_1_.svg"] {
        assert!(
            fs::read(root.join("figures").join(f)).unwrap()
                == fs::read(d.join("refig").join(f)).unwrap(),
            "{f} differs when rendered from compare.csv"
        );
    }

    // `trmeta compare` on two of the points (not made by one sweep as far as it knows).
    let out = stdout(&ok_in(
        d,
        &[
            "compare",
            &root.join("p00").to_string_lossy(),
            &root.join("p03").to_string_lossy(),
            "--out",
            "cmp",
        ],
    ));
    assert!(
        out.contains("meta.lambda.log_uniform") && out.contains("dataset.sessions"),
        "{out}"
    );
    let two = parse_rows(&fs::read_to_string(d.join("cmp/compare.csv")).expect("csv"));
    assert_eq!(two.len(), 3);
    assert_eq!(
        two[0][1..3],
        ["dataset.sessions", "meta.lambda.log_uniform"],
        "differing values, path order"
    );
}

fn parse_rows(csv: &str) -> Vec<Vec<String>> {
    trmeta::report::parse_csv(csv)
        .expect("csv")
        .into_iter()
        .map(|r| r.fields)
        .collect()
}

#[test]
fn a_named_sweep_runs_from_the_spec() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = stdout(&ok_in(
        dir.path(),
        &[
            "plan",
            &spec("minigolf"),
            "--profile",
            "ci",
            "--sweep",
            "lambda-range",
        ],
    ));
    assert!(out.contains("sweep `lambda-range`: 3 points"), "{out}");
    assert!(
        out.contains("p02  meta.lambda.log_uniform = [0.01, 3.0]"),
        "{out}"
    );
}

#[test]
fn bad_sweeps_are_clear_errors_before_anything_runs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let cases: [(&[&str], &str); 6] = [
        (&["--sweep", "lambda-rnge"], "unknown sweep `lambda-rnge`"),
        (&["--sweep", "dataset.sessions=8"], "must be an array"),
        (&["--sweep", "dataset.sessions=[]"], "empty"),
        (&["--sweep", "dataset.sessions=[8, 8]"], "repeated"),
        (&["--sweep", "dataset.sessions=[8, 0]"], "point p01"),
        (
            &["--sweep", "lambda-range", "--sweep", "lambda-range"],
            "only one named sweep",
        ),
    ];
    for (args, expected) in cases {
        let mut a = vec!["run", s.as_str(), "--profile", "ci", "--quiet"];
        a.extend_from_slice(args);
        let out = run_in(dir.path(), &a);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains(expected),
            "{args:?}: {}",
            stderr(&out)
        );
    }
    assert!(!dir.path().join("results").exists(), "nothing ran");
    assert!(!dir.path().join("runs").exists(), "nothing ran");
}

#[test]
fn compare_reports_a_missing_or_damaged_directory() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = run_in(dir.path(), &["compare", "nowhere", "nowhere-else"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("manifest.json"), "{}", stderr(&out));
}

#[test]
fn an_ablation_sweep_shares_the_meta_dataset_and_moves_only_what_the_model_sees() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let s = spec("minigolf");
    let axis = r#"fqi.exclude_features=[[], ["h_s_t"], ["return_mean", "return_var"]]"#;
    let plan = stdout(&ok_in(d, &["plan", &s, "--profile", "ci", "--sweep", axis]));
    let line = |stage: &str| plan_row(&plan, stage);
    // One meta-dataset for the three points; three sets of models.
    let collect = line("collect");
    assert_eq!(
        collect[2].parse::<usize>().unwrap() * 3,
        collect[1].parse::<usize>().unwrap(),
        "{plan}"
    );
    let train = line("train");
    assert_eq!(train[1], train[2], "no model is shared: {plan}");
    ok_in(
        d,
        &[
            "run",
            &s,
            "--profile",
            "ci",
            "--sweep",
            axis,
            "--results",
            "ab",
            "--quiet",
        ],
    );
    let root = d.join("ab/sweep-cli");
    // The point without exclusions is the ci profile itself.
    ok_in(
        d,
        &["run", &s, "--profile", "ci", "--results", "base", "--quiet"],
    );
    for f in ["curves.csv", "validation.csv", "dataset.csv", "claims.csv"] {
        assert!(
            fs::read(root.join("p00").join(f)).unwrap()
                == fs::read(d.join("base").join(f)).unwrap(),
            "p00/{f}"
        );
    }
    // The meta-dataset is the same for all; the models' validation is not.
    let data = fs::read(root.join("p00/dataset.csv")).unwrap();
    for p in ["p01", "p02"] {
        assert!(
            fs::read(root.join(p).join("dataset.csv")).unwrap() == data,
            "{p} dataset"
        );
        assert!(
            fs::read(root.join(p).join("validation.csv")).unwrap()
                != fs::read(root.join("p00/validation.csv")).unwrap(),
            "{p}: the models see fewer metafeatures, so they score differently"
        );
    }
    let bad = run_in(
        d,
        &[
            "run",
            &s,
            "--profile",
            "ci",
            "--set",
            r#"fqi.exclude_features=["h_s"]"#,
            "--quiet",
        ],
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("not a Table 1 metafeature")
            && stderr(&bad).contains("expected one of `h_s_t`"),
        "{}",
        stderr(&bad)
    );
}

#[test]
fn a_sharded_sweep_stage_by_stage_ends_with_the_same_bytes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let s = spec("minigolf");
    let base = [
        "run",
        s.as_str(),
        "--profile",
        "ci",
        "--sweep",
        "lambda-range",
        "--quiet",
    ];
    let mut whole = base.to_vec();
    whole.extend(["--store", "s1", "--results", "whole"]);
    ok_in(d, &whole);
    // As the Slurm script does it: every stage in two shards, each shard over every point.
    for stage in ["collect", "train", "validate", "test"] {
        for shard in ["0/2", "1/2"] {
            let mut a = base.to_vec();
            a.extend([
                "--store",
                "s2",
                "--results",
                "sharded",
                "--shard",
                shard,
                "--stage",
                stage,
            ]);
            let out = stdout(&ok_in(d, &a));
            assert!(out.contains("partial sweep"), "{out}");
        }
    }
    let mut last = base.to_vec();
    last.extend(["--store", "s2", "--results", "sharded"]);
    ok_in(d, &last);
    let (a, b) = (
        d.join("whole/sweep-lambda-range"),
        d.join("sharded/sweep-lambda-range"),
    );
    assert_same_files(
        &tree_without_manifests(&a),
        &tree_without_manifests(&b),
        "sharded against whole sweep",
    );
}
