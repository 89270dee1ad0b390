//! The results directory: every file is written, the tables are consistent with each other
//! and with hand computations (Student-t half-widths, means of the per-run values), claims are
//! evaluated, and the bytes depend only on the outcome.
//!
//! Most tests use an outcome built by hand (exact, known values, 30 runs like the paper); one
//! runs a tiny spec through the engine end to end.

use std::fs;
use std::path::Path;

mod cli_common;
use cli_common::{improvement_by_pairs, tree};
use trmeta::analysis::decide::Decision;
use trmeta::engine;
use trmeta::experiment::{
    self, BestBy, Candidate, Claim, ClaimKind, Criterion, Delta, Experiment, FqiCandidate, HoldsIf,
    Method, Selector,
};
use trmeta::metafeatures::NAMES;
use trmeta::outcome::{
    CandidateScore, ChosenModel, CollectRecord, Outcome, ReplicateOutcome, TestArchitecture,
    TestMethod, TestRecord, ValidationRecord, ValidationSummary,
};
use trmeta::report::table::parse_csv;
use trmeta::report::{render_results, write_results, ReportError, RunFacts};
use trmeta::session::{SessionLog, StepLog, Stopped};
use trmeta::spec::parse_str;
use trmeta::store::sha256_hex;

/// A tiny Minigolf experiment with claims: one that fails and is required (meta beats the
/// best fixed λ, which the hand-built outcome makes false), one that holds.
const SPEC: &str = r#"
name = "tiny-report"
seed = 11
[env]
kind = "minigolf"
horizon = 5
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
sessions = 3
steps = 2
[fqi]
horizon = [1]
min_split = [0.1, 0.3]
trees = 3
[validation]
tasks = 1
runs = 1
steps = 2
criterion = "mean_return"
[test]
runs = 30
steps = 3
fixed = [0.1, 1.0]
random = true

[[claims]]
kind = "meta_beats_best_fixed"
architectures = "all"
required = true
note = "Fails by construction: meta is one unit below the best fixed λ."

[[claims]]
kind = "meta_ge_random"
architectures = "unseen"
delta = 0.5
required = false
"#;

fn spec(sets: &[&str]) -> Experiment {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    match parse_str(SPEC, "tiny-report.toml", None, &sets) {
        Ok(s) => experiment::lower(&s),
        Err(e) => panic!("spec does not load: {}", e.message()),
    }
}

/// The hand-built return of method `k` on run `r` at step `s`: a method offset, a trend,
/// and a run effect shared by all methods (common random numbers).
fn ret(k: usize, r: usize, s: usize) -> f64 {
    let offset = [0.0, 1.0, -2.0, -5.0][k];
    offset + s as f64 + ((r * 7) % 11) as f64 * 0.5 + (k * r % 3) as f64 * 0.25
}

fn phi(x: f64) -> Vec<f64> {
    (0..NAMES.len()).map(|i| x + i as f64 / 8.0).collect()
}

/// A session of `steps` updates with the returns `ret(k, r, ·)` and λ_t = `lambda(t)`.
fn log(k: usize, r: usize, steps: usize, lambda: impl Fn(usize) -> f64) -> SessionLog {
    SessionLog {
        steps: (0..steps)
            .map(|t| StepLog {
                t,
                return_mean: ret(k, r, t),
                return_var: 0.5 + t as f64,
                lambda: lambda(t),
                kl: lambda(t) * 0.9,
                surrogate_change: 0.01,
                halvings: t % 2,
                accepted: true,
                non_finite: false,
                phi: phi(t as f64),
                reward: ret(k, r, t + 1) - ret(k, r, t),
            })
            .collect(),
        final_return_mean: ret(k, r, steps),
        final_return_var: 0.25,
        final_phi: phi(steps as f64),
        stopped: None,
    }
}

/// An outcome for [`spec`] with `runs` runs and `steps` steps, methods meta, fixed:0.1,
/// fixed:1, random; random's run 3 on the unseen architecture diverges after step 0.
fn outcome(spec: &Experiment) -> Outcome {
    let runs = spec.test.runs;
    let steps = spec.test.steps;
    let methods = [
        Method::Meta,
        Method::Fixed(0.1),
        Method::Fixed(1.0),
        Method::Random,
    ];
    let test = [("linear", true), ("mlp(2,3)", false)]
        .iter()
        .map(|&(arch, seen)| TestArchitecture {
            architecture: arch.to_string(),
            seen_in_training: seen,
            methods: methods
                .iter()
                .enumerate()
                .map(|(k, m)| TestMethod {
                    method: m.clone(),
                    runs: (0..runs)
                        .map(|r| {
                            let mut l = log(k, r, steps, |t| match k {
                                0 => 0.5 / (1 + t) as f64,
                                1 => 0.1,
                                2 => 1.0,
                                _ => 0.01 + (r * 13 + t * 5) as f64 % 10.0 / 10.0,
                            });
                            if !seen && *m == Method::Random && r == 3 {
                                l.steps.truncate(1);
                                l.final_return_mean = f64::NAN;
                                l.final_return_var = f64::NAN;
                                l.final_phi.clear();
                                l.stopped = Some(Stopped {
                                    step: 1,
                                    reason: "non-finite return statistics of B_1".into(),
                                });
                            }
                            TestRecord {
                                architecture: arch.to_string(),
                                run: r,
                                method: m.clone(),
                                task: vec![
                                    ("friction".into(), 0.1 + r as f64 / 1000.0),
                                    ("putter_length".into(), 0.8),
                                ],
                                log: l,
                            }
                        })
                        .collect(),
                })
                .collect(),
        })
        .collect();
    let spec_toml = spec.spec_toml.clone();
    let fqi = |min_split| FqiCandidate {
        horizon: 1,
        min_split,
    };
    let model = |i: usize, psi: f64, mean: f64, chosen| CandidateScore {
        candidate: Candidate::Model {
            index: i,
            fqi: fqi(psi),
        },
        scores: vec![mean - 0.5, mean + 0.5, mean + i as f64],
        mean: mean + i as f64 / 3.0,
        chosen,
    };
    let fixed = |l: f64, scores: Vec<f64>, chosen| CandidateScore {
        candidate: Candidate::Fixed(l),
        mean: scores.iter().sum::<f64>() / scores.len() as f64,
        scores,
        chosen,
    };
    Outcome {
        name: spec.name.clone(),
        seed: spec.seed,
        version: env!("CARGO_PKG_VERSION").to_string(),
        spec_hash: sha256_hex(spec_toml.as_bytes()),
        spec_toml,
        env: "minigolf".into(),
        env_model: None,
        metafeature_names: NAMES.iter().map(|s| s.to_string()).collect(),
        lambda_grid: spec.grid.clone(),
        ci_level: spec.test.ci_level,
        test_runs: spec.test.runs,
        test_steps: spec.test.steps,
        claims: spec.claims.clone(),
        aggregates: spec.aggregates.clone(),
        dataset: (0..2)
            .map(|i| CollectRecord {
                session: i,
                task: vec![
                    ("friction".into(), 0.07 + i as f64 / 100.0),
                    ("putter_length".into(), 0.9),
                ],
                architecture: if i == 0 { "linear" } else { "mlp(1,4)" }.into(),
                log: log(0, i, 2, |t| 0.02 * (t + 1) as f64),
            })
            .collect(),
        validation_runs: vec![ValidationRecord {
            candidate: Candidate::Model {
                index: 0,
                fqi: fqi(0.1),
            },
            task: 0,
            task_values: vec![("friction".into(), 0.1), ("putter_length".into(), 0.75)],
            architecture: "linear".into(),
            run: 0,
            log: log(0, 0, 2, |_| 0.1),
        }],
        validation: ValidationSummary {
            criterion: Criterion::MeanReturn,
            candidates: vec![
                model(0, 0.1, 3.0, true),
                model(1, 0.3, 2.0, false),
                fixed(0.1, vec![4.0, 5.0, 6.0], true),
                fixed(1.0, vec![1.0, f64::NEG_INFINITY, 2.0], false),
            ],
            chosen_model: 0,
            best_fixed: Some(0),
        },
        chosen_model: ChosenModel {
            index: 0,
            candidate: fqi(0.1),
        },
        test,
        replicates: Vec::new(),
        importance: None,
    }
}

fn read(dir: &Path, name: &str) -> String {
    fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// CSV as (header, rows of fields).
fn csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut recs = parse_csv(text).expect("valid CSV").into_iter();
    let header = recs.next().expect("a header").fields;
    (header, recs.map(|r| r.fields).collect())
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

const FILES: [&str; 20] = [
    "aggregates.csv",
    "scores.csv",
    "importance.csv",
    "curves.csv",
    "runs.csv",
    "validation.csv",
    "validation_runs.csv",
    "dataset.csv",
    "replicates.csv",
    "pooled.csv",
    "summary.md",
    "claims.md",
    "claims.csv",
    "manifest.json",
    "figures.csv",
    "figures/linear-return.svg",
    "figures/linear-lambda.svg",
    "figures/mlp-2-3-return.svg",
    "figures/mlp-2-3-lambda.svg",
    "figures/profile.svg",
];

#[test]
fn every_file_is_written_and_the_manifest_hashes_them() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let dir = tempfile::tempdir().unwrap();
    let w = write_results(&out, dir.path(), &RunFacts::new()).unwrap();
    let files = tree(dir.path());
    let names: Vec<&str> = files.keys().map(|s| s.as_str()).collect();
    let mut expected = FILES.to_vec();
    expected.sort();
    assert_eq!(names, expected);
    assert_eq!(w.files.len(), FILES.len());
    let manifest: serde_json::Value =
        serde_json::from_str(&read(dir.path(), "manifest.json")).unwrap();
    let hashes = manifest["files"].as_object().unwrap();
    assert_eq!(hashes.len(), FILES.len() - 1, "every file but the manifest");
    for (name, h) in hashes {
        assert_eq!(h.as_str().unwrap(), sha256_hex(&files[name]), "{name}");
    }
    assert_eq!(manifest["spec_hash"], out.spec_hash.as_str());
    assert_eq!(manifest["master_seed"], 11);
    assert_eq!(manifest["spec_toml"], out.spec_toml.as_str());
    assert_eq!(manifest["target"]["arch"], std::env::consts::ARCH);
    assert!(manifest["git_commit"].is_null());
}

#[test]
fn curves_have_one_row_per_architecture_method_and_step() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    let (header, rows) = csv(std::str::from_utf8(r.file("curves.csv").unwrap()).unwrap());
    assert_eq!(
        header,
        [
            "environment",
            "architecture",
            "seen_in_training",
            "method",
            "step",
            "runs",
            "diverged",
            "return_mean",
            "return_ci",
            "lambda_mean",
            "lambda_ci"
        ]
    );
    assert_eq!(rows.len(), 2 * 4 * (spec.test.steps + 1));
    // λ is chosen at steps 0..T−1 only: the last step's λ cells are empty.
    for row in &rows {
        let last = row[4] == spec.test.steps.to_string();
        assert_eq!(row[9].is_empty(), last, "{row:?}");
        assert_eq!(row[10].is_empty(), last, "{row:?}");
    }
}

#[test]
fn curve_means_are_the_means_of_the_per_run_values() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    let (ch, curves) = csv(std::str::from_utf8(r.file("curves.csv").unwrap()).unwrap());
    let (rh, runs) = csv(std::str::from_utf8(r.file("runs.csv").unwrap()).unwrap());
    let (a, m, s, v) = (
        col(&rh, "architecture"),
        col(&rh, "method"),
        col(&rh, "step"),
        col(&rh, "return_mean"),
    );
    let mut checked = 0;
    for row in &curves {
        // Recompute from runs.csv: the finite values in run order, summed left to right.
        let values: Vec<f64> = runs
            .iter()
            .filter(|x| x[a] == row[1] && x[m] == row[3] && x[s] == row[4])
            .map(|x| x[v].parse::<f64>().unwrap())
            .filter(|x| x.is_finite())
            .collect();
        assert_eq!(row[col(&ch, "runs")], values.len().to_string());
        // The documented rule: sum / n, or the value itself when all are the same.
        let mean = if values.iter().all(|x| *x == values[0]) {
            values[0]
        } else {
            values.iter().sum::<f64>() / values.len() as f64
        };
        let written: f64 = row[col(&ch, "return_mean")].parse().unwrap();
        assert_eq!(written.to_bits(), mean.to_bits(), "{row:?}");
        checked += 1;
    }
    assert_eq!(checked, curves.len());
    // The diverged run: random on mlp(2,3), run 3 stopped after step 0.
    let random_unseen: Vec<&Vec<String>> = curves
        .iter()
        .filter(|r| r[1] == "mlp(2,3)" && r[3] == "random")
        .collect();
    let diverged: Vec<&str> = random_unseen.iter().map(|r| r[6].as_str()).collect();
    assert_eq!(diverged, ["0", "1", "1", "1"]);
    assert_eq!(random_unseen[1][5], "29");
}

#[test]
fn ci_half_width_is_the_student_t_quantile_times_the_standard_error() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    let (_, curves) = csv(std::str::from_utf8(r.file("curves.csv").unwrap()).unwrap());
    // linear, meta, step 0: the 30 values ret(0, r, 0).
    let row = curves
        .iter()
        .find(|r| r[1] == "linear" && r[3] == "meta" && r[4] == "0")
        .unwrap();
    let xs: Vec<f64> = (0..30).map(|r| ret(0, r, 0)).collect();
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let sd = (xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0)).sqrt();
    // t_{0.95, 29}, the 90% two-sided quantile for 30 runs (tables: 1.6991).
    let t = 1.699_127_026_533_497_3;
    let expected = t * sd / n.sqrt();
    let written: f64 = row[8].parse().unwrap();
    assert!(
        (written - expected).abs() <= 1e-12 * expected,
        "{written} vs {expected}"
    );
    assert!((written / (sd / n.sqrt()) - 1.6991).abs() < 1e-4);
}

#[test]
fn a_failing_required_claim_is_reported() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let dir = tempfile::tempdir().unwrap();
    let w = write_results(&out, dir.path(), &RunFacts::new()).unwrap();
    assert!(w.required_failed);
    assert_eq!(w.claims.len(), 2);
    let beats = &w.claims[0];
    assert!(beats.required && !beats.holds);
    assert_eq!(beats.architectures().len(), 2);
    for a in beats.architectures() {
        assert_eq!(a.baseline.as_deref(), Some("fixed:0.1"));
        let p = a.paired.unwrap();
        assert!(p.mean_diff < 0.0, "{p:?}");
        assert!(!a.holds);
    }
    // meta − random on the unseen architecture: meta is 5 above; random diverged once, so
    // the claim holds (random's mean is −∞) and the paired difference uses 29 runs.
    let random = &w.claims[1];
    assert!(random.holds && !random.required);
    assert_eq!(random.architectures().len(), 1);
    assert_eq!(random.architectures()[0].base_diverged, 1);
    assert_eq!(random.architectures()[0].paired.unwrap().n, 29);
    let claims = read(dir.path(), "claims.md");
    assert!(claims.contains("required claims failing: 1"), "{claims}");
    assert!(claims.contains("## Claim 1: meta_beats_best_fixed (required) — fails"));
    assert!(claims.contains("Fails by construction"));

    // Without the failing claim nothing required fails.
    let mut out2 = out.clone();
    out2.claims = spec_with_claims(&spec, 1..2).claims;
    let r = render_results(&out2, &RunFacts::new()).unwrap();
    assert!(!r.required_failed());
}

fn spec_with_claims(spec: &Experiment, keep: std::ops::Range<usize>) -> Experiment {
    let mut s = spec.clone();
    s.claims = s.claims[keep].to_vec();
    s
}

#[test]
fn summary_marks_best_fixed_and_reports_paired_differences_and_divergence() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    let s = std::str::from_utf8(r.file("summary.md").unwrap()).unwrap();
    assert!(s.contains("## linear (seen in training)"), "{s}");
    assert!(s.contains("## mlp(2,3) (unseen in training)"), "{s}");
    assert!(s.contains("- diverged test sessions: 1 of 240"), "{s}");
    assert!(s.contains("| validation, test |"), "{s}");
    // The best fixed λ on validation is also the best on test: one pair of rows, not two.
    assert!(s.contains("meta − best fixed λ, paired over runs"), "{s}");
    assert_eq!(
        s.matches("| fixed:0.1 | validation, test | mean return  |    30 |")
            .count(),
        2,
        "{s}"
    );
    assert!(!s.contains("| fixed:0.1 | test "), "{s}");
    // meta − fixed:0.1 = −1 − 0.25·(r mod 3) per run: mean −1.25 over 30 runs.
    assert!(s.contains("-1.250 ±"), "{s}");
}

#[test]
fn validation_table_lists_every_candidate_with_its_scores() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    let (h, rows) = csv(std::str::from_utf8(r.file("validation.csv").unwrap()).unwrap());
    let labels: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(labels, ["fqi(1,0.1)", "fqi(1,0.3)", "fixed:0.1", "fixed:1"]);
    let chosen: Vec<&str> = rows.iter().map(|r| r[col(&h, "chosen")].as_str()).collect();
    assert_eq!(chosen, ["true", "false", "true", "false"]);
    // fixed:1 had a diverged session: its ranking mean is −∞, the CI is of the finite two.
    let f1 = &rows[3];
    assert_eq!(f1[col(&h, "diverged")], "1");
    assert_eq!(f1[col(&h, "score_mean")], "-inf");
    // fixed:0.1: scores 4, 5, 6 → mean 5, s = 1, t_{0.95,2} = 2.919986 → 1.685854.
    let ci: f64 = rows[2][col(&h, "score_ci")].parse().unwrap();
    assert!(
        (ci - 2.919_985_580_353_725 / 3f64.sqrt()).abs() < 1e-12,
        "{ci}"
    );
}

#[test]
fn dataset_csv_has_named_metafeature_columns_for_pandas() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    let (h, rows) = csv(std::str::from_utf8(r.file("dataset.csv").unwrap()).unwrap());
    assert_eq!(h.len(), 3 + 2 + 20 + 2 + 20 + 1);
    assert_eq!(
        &h[..5],
        [
            "session",
            "step",
            "architecture",
            "task_friction",
            "task_putter_length"
        ]
    );
    assert_eq!(h[5], NAMES[0]);
    assert_eq!(h[25], "lambda");
    assert_eq!(h[26], "reward");
    assert_eq!(h[27], format!("next_{}", NAMES[0]));
    assert_eq!(h[47], "last");
    assert_eq!(rows.len(), 4, "2 sessions × 2 tuples");
    let last: Vec<&str> = rows.iter().map(|r| r[47].as_str()).collect();
    assert_eq!(last, ["false", "true", "false", "true"]);
    // The next φ of a tuple is the φ of the next one.
    assert_eq!(rows[0][27..47], rows[1][5..25]);
}

#[test]
fn output_is_byte_identical_when_written_twice_and_from_the_outcome_json() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let facts = RunFacts {
        profile: Some("smoke".into()),
        git_commit: Some("0123abc".into()),
        rustc: Some("rustc 1.0.0".into()),
        cpu_features: vec!["sse2".into()],
        threads: Some(2),
        ..RunFacts::new()
    };
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    write_results(&out, a.path(), &facts).unwrap();
    write_results(&out, b.path(), &facts).unwrap();
    let back: Outcome = serde_json::from_str(&out.to_json()).unwrap();
    write_results(&back, c.path(), &facts).unwrap();
    // Rewriting into the same directory changes nothing either.
    write_results(&out, a.path(), &facts).unwrap();
    let (ta, tb, tc) = (tree(a.path()), tree(b.path()), tree(c.path()));
    assert_eq!(ta, tb);
    assert_eq!(ta, tc);
    // Machine facts appear in the manifest only.
    for (name, bytes) in &ta {
        let text = String::from_utf8_lossy(bytes);
        let in_manifest = name == "manifest.json";
        assert_eq!(text.contains("0123abc"), in_manifest, "{name}");
        assert_eq!(text.contains("sse2"), in_manifest, "{name}");
        assert!(!text.contains(&*a.path().to_string_lossy()), "{name}");
    }
}

#[test]
fn an_inconsistent_outcome_is_refused_and_nothing_is_written() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let dir = tempfile::tempdir().unwrap();
    write_results(&out, dir.path(), &RunFacts::new()).unwrap();
    let before = tree(dir.path());
    // A method that lost a run can no longer be paired with the others.
    let mut unpaired = out.clone();
    unpaired.test[0].methods[1].runs.pop();
    match write_results(&unpaired, dir.path(), &RunFacts::new()) {
        Err(ReportError::Inconsistent(m)) => assert!(m.contains("paired"), "{m}"),
        other => panic!("expected an inconsistency, got {other:?}"),
    }
    // A session longer than planned.
    let mut long = out.clone();
    long.test_steps -= 1;
    match write_results(&long, dir.path(), &RunFacts::new()) {
        Err(ReportError::Inconsistent(m)) => assert!(m.contains("more than test.steps"), "{m}"),
        other => panic!("expected an inconsistency, got {other:?}"),
    }
    assert_eq!(tree(dir.path()), before);
}

#[test]
fn an_unwritable_directory_is_a_clear_error() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let dir = tempfile::tempdir().unwrap();
    let blocked = dir.path().join("not-a-dir");
    fs::write(&blocked, b"a file where the results directory should be").unwrap();
    let err = write_results(&out, &blocked, &RunFacts::new()).unwrap_err();
    assert!(matches!(err, ReportError::Io(_)), "{err:?}");
    assert!(err.to_string().contains("not-a-dir"), "{err}");
}

#[test]
fn stale_figures_are_removed() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let dir = tempfile::tempdir().unwrap();
    fs::create_dir_all(dir.path().join("figures")).unwrap();
    fs::write(dir.path().join("figures/gone-return.svg"), b"<svg/>").unwrap();
    fs::write(dir.path().join("figures/notes.txt"), b"kept").unwrap();
    write_results(&out, dir.path(), &RunFacts::new()).unwrap();
    assert!(!dir.path().join("figures/gone-return.svg").exists());
    assert!(dir.path().join("figures/notes.txt").exists());
}

#[test]
fn small_curves_csv_snapshot() {
    let spec = spec(&["test.runs=3", "test.steps=2"]);
    let mut out = outcome(&spec);
    out.test.truncate(1);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    let text = String::from_utf8(r.file("curves.csv").unwrap().to_vec()).unwrap();
    insta::assert_snapshot!("curves_small", text);
}

/// The whole pipeline: a tiny spec through the engine, then the results directory.
#[test]
fn engine_outcome_writes_consistent_results() {
    let spec = spec(&["test.runs=2", "test.steps=2"]);
    let store = tempfile::tempdir().unwrap();
    let mut opts = engine::Options::new(store.path());
    opts.quiet = true;
    opts.threads = Some(2);
    let run = engine::run_experiment(&spec, &opts).expect("the tiny spec runs");
    let out = run.outcome.expect("an unsharded run has an outcome");
    let dir = tempfile::tempdir().unwrap();
    let w = write_results(&out, dir.path(), &RunFacts::new()).unwrap();
    assert_eq!(w.claims.len(), 2);
    let files = tree(dir.path());
    for f in FILES {
        assert!(files.contains_key(f), "{f} missing");
    }
    let (_, curves) = csv(&read(dir.path(), "curves.csv"));
    let methods = spec.test.methods.len();
    assert_eq!(
        curves.len(),
        spec.architectures.test.len() * methods * (spec.test.steps + 1)
    );
    let (dh, dataset) = csv(&read(dir.path(), "dataset.csv"));
    assert_eq!(dh.len(), 3 + 2 + 20 + 2 + 20 + 1);
    assert_eq!(dataset.len(), out.dataset_rows().len());
    let back: Outcome = serde_json::from_str(&out.to_json()).unwrap();
    let again = tempfile::tempdir().unwrap();
    write_results(&back, again.path(), &RunFacts::new()).unwrap();
    assert_eq!(tree(again.path()), files);
}

/// `out` with the claims of `spec` (same results, other claims).
fn rekey(out: &Outcome, spec: &Experiment) -> Outcome {
    let mut o = out.clone();
    o.claims = spec.claims.clone();
    o
}

fn claim(kind: ClaimKind, delta: Option<Delta>, best_by: BestBy) -> Claim {
    Claim {
        kind,
        architectures: Selector::Seen,
        metric: Criterion::MeanReturn,
        delta,
        best_by,
        holds_if: HoldsIf::Pooled,
        replicate_fraction: 1.0,
        required: true,
        note: String::new(),
    }
}

/// The first claim of `spec` evaluated on `out`.
fn first_verdict(out: &Outcome, spec: &Experiment) -> trmeta::analysis::ClaimVerdict {
    let r = render_results(&rekey(out, spec), &RunFacts::new()).unwrap();
    r.claims[0].clone()
}

#[test]
fn non_inferiority_tests_the_paired_lower_bound_against_minus_delta() {
    // On linear, meta − fixed:0.1 = −1 − 0.25·(r mod 3) per run (hand-built): a known loss
    // of 1.25 on average, with a small spread, so the paired 90% interval is about
    // −1.25 ± 0.06 (lower end ≈ −1.31).
    let base = spec(&[]);
    let out = outcome(&base);
    let verdict = |delta: f64| {
        let mut s = base.clone();
        s.claims = vec![claim(
            ClaimKind::MetaGeBestFixed,
            Some(Delta::Absolute(delta)),
            BestBy::Test,
        )];
        first_verdict(&out, &s)
    };
    // The loss fails non-inferiority at any δ below it: no unpaired slack rescues it.
    assert!(!verdict(0.0).holds);
    assert!(!verdict(1.2).holds);
    // δ above the interval's lower end makes it hold.
    assert!(verdict(1.4).holds);
    let v = verdict(1.2);
    let a = &v.architectures()[0];
    assert_eq!(a.architecture, "linear");
    assert_eq!(a.delta, 1.2);
    let p = a.paired.unwrap();
    assert!((p.mean_diff + 1.25).abs() < 1e-12, "{p:?}");
    assert_eq!(p.n, 30);
    // The lower end is computed from the paired differences, hand-checked here: the
    // differences −1, −1.25, −1.5 repeat (r mod 3), so s = 0.2085 (n = 30) and
    // t_{0.95, 29} = 1.6991.
    let d: Vec<f64> = (0..30).map(|r| -1.0 - 0.25 * (r % 3) as f64).collect();
    let mean = d.iter().sum::<f64>() / 30.0;
    let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / 29.0;
    let hw = 1.699_127 * (var / 30.0).sqrt();
    assert!((p.half_width - hw).abs() < 1e-5, "{} vs {hw}", p.half_width);
    let why = trmeta::report::claims::arch_reason(&a.reason);
    assert!(why.contains("lower end"), "{why}");
    // A relative δ is a fraction of the baseline's |mean score|.
    let mut s = base.clone();
    s.claims = vec![claim(
        ClaimKind::MetaGeBestFixed,
        Some(Delta::Relative(0.5)),
        BestBy::Test,
    )];
    let v = first_verdict(&out, &s);
    let a = &v.architectures()[0];
    assert!((a.delta - 0.5 * a.base.unwrap().mean.abs()).abs() < 1e-12);
}

#[test]
fn superiority_passes_on_a_significant_paired_win() {
    // meta − random on linear: +5 − 0.25·((0 − k·r) mod 3) …: a large, significant win.
    let base = spec(&[]);
    let out = outcome(&base);
    let mut s = base.clone();
    s.claims = vec![claim(ClaimKind::MetaBeatsRandom, None, BestBy::Test)];
    let v = first_verdict(&out, &s);
    assert!(v.holds, "{:?}", v.architectures());
    let p = v.architectures()[0].paired.unwrap();
    assert!(
        p.mean_diff - p.half_width > 0.0 && p.p_value < 1e-6,
        "{p:?}"
    );
    // And superiority over the best fixed λ, which meta loses to, fails.
    s.claims = vec![claim(ClaimKind::MetaBeatsBestFixed, None, BestBy::Test)];
    assert!(!first_verdict(&out, &s).holds);
}

/// `out` with `extra` further replicates whose meta runs are meta's shifted by `shift[i]`.
fn with_replicates(out: &Outcome, shifts: &[f64]) -> Outcome {
    let mut o = out.clone();
    o.replicates = shifts
        .iter()
        .enumerate()
        .map(|(i, &shift)| ReplicateOutcome {
            replicate: i + 1,
            validation: out.validation.clone(),
            chosen_model: out.chosen_model.clone(),
            meta: out
                .test
                .iter()
                .map(|a| {
                    let mut m = a.methods[0].clone();
                    assert_eq!(m.method, Method::Meta);
                    for r in &mut m.runs {
                        for st in &mut r.log.steps {
                            st.return_mean += shift;
                        }
                        r.log.final_return_mean += shift;
                    }
                    m
                })
                .collect(),
        })
        .collect();
    o
}

#[test]
fn replicates_that_disagree_follow_the_stated_rule() {
    // Replicate 0 loses to fixed:0.1 by 1.25; replicates 1–3 are meta shifted by +1.5, +1.6
    // and +1.7: three wins of 0.25–0.45 and one loss. Superiority over the best fixed λ:
    let base = spec(&[]);
    let out = with_replicates(&outcome(&base), &[1.5, 1.6, 1.7]);
    let verdict = |holds_if: HoldsIf, fraction: f64| {
        let mut s = base.clone();
        let mut c = claim(ClaimKind::MetaBeatsBestFixed, None, BestBy::Validation);
        c.holds_if = holds_if;
        c.replicate_fraction = fraction;
        s.claims = vec![c];
        first_verdict(&out, &s)
    };
    let v = verdict(HoldsIf::Pooled, 1.0);
    assert_eq!(v.replicates.len(), 4);
    let passing: Vec<bool> = v.replicates.iter().map(|r| r.holds).collect();
    assert_eq!(passing, [false, true, true, true]);
    // Pooled: the crossed design of 4 replicates × the runs, its replicate means −1.25, 0.25,
    // 0.35, 0.45 (grand mean −0.05): an interval around −0.05 that the replicates' spread
    // alone keeps wide: the pooled test fails.
    let p = v.pooled[0].crossed.unwrap();
    assert_eq!((p.replicates, v.pooled[0].dropped_runs), (4, 0));
    assert!((p.mean + 0.05).abs() < 1e-9, "{p:?}");
    assert!(p.var_replicate > 0.0 && p.lo() < 0.0, "{p:?}");
    assert!(!v.pooled_holds() && !v.holds);
    // 3 of 4 replicates pass: enough for a fraction of 0.75, not for 1.
    assert!(verdict(HoldsIf::Replicates, 0.75).holds);
    assert!(!verdict(HoldsIf::Replicates, 1.0).holds);
    // Both: the pooled test still fails.
    assert!(!verdict(HoldsIf::Both, 0.75).holds);
    // claims.md shows every replicate and the pooled row, replicates.csv every replicate.
    let r = render_results(&rekey(&out, &spec(&[])), &RunFacts::new()).unwrap();
    let md = std::str::from_utf8(r.file("claims.md").unwrap()).unwrap();
    assert!(md.contains("4 replicates"), "{md}");
    assert!(md.contains("Pooled over replicates"), "{md}");
    let (h, rows) = csv(std::str::from_utf8(r.file("replicates.csv").unwrap()).unwrap());
    let rep = col(&h, "replicate");
    assert_eq!(
        rows.iter().filter(|row| row[rep] == "3").count(),
        2 * 4,
        "every architecture × method of replicate 3"
    );
    let summary = std::str::from_utf8(r.file("summary.md").unwrap()).unwrap();
    assert!(summary.contains("## Replicates"), "{summary}");
    let svg = std::str::from_utf8(r.file("figures/linear-return.svg").unwrap()).unwrap();
    assert!(svg.contains("meta (pooled over 4 replicates)"), "{svg}");
}

#[test]
fn a_claim_fails_where_meta_diverged() {
    let base = spec(&[]);
    let mut s = base.clone();
    s.claims = vec![claim(
        ClaimKind::MetaGeRandom,
        Some(Delta::Absolute(100.0)),
        BestBy::Validation,
    )];
    let mut out = rekey(&outcome(&base), &s);
    let meta = &mut out.test[0].methods[0];
    assert_eq!(meta.method, Method::Meta);
    meta.runs[5].log.stopped = Some(Stopped {
        step: 2,
        reason: "chooser returned lambda NaN at step 2".into(),
    });
    meta.runs[5].log.steps.truncate(2);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    assert!(!r.claims[0].holds);
    assert!(r.required_failed());
    assert_eq!(r.claims[0].architectures()[0].meta_diverged, 1);
    let runs = String::from_utf8(r.file("runs.csv").unwrap().to_vec()).unwrap();
    assert!(runs.contains("step 2: chooser returned lambda NaN at step 2"));
}

#[test]
fn figures_show_meta_the_best_fixed_and_random_but_not_other_fixed() {
    let spec = spec(&[]);
    let out = outcome(&spec);
    let r = render_results(&out, &RunFacts::new()).unwrap();
    let svg = String::from_utf8(r.file("figures/linear-return.svg").unwrap().to_vec()).unwrap();
    assert!(svg.starts_with("<svg"), "{svg}");
    assert!(svg.contains("fixed:0.1 (best on validation and test)"));
    assert!(svg.contains(">meta<") && svg.contains(">random<"), "{svg}");
    assert!(!svg.contains("fixed:1"));
}

/// The aggregates of the hand-built outcome against values derived here from its runs:
/// the fixed-range scales, the normalised rows, P(meta > method) as the pairwise Mann–Whitney
/// sum on the raw scores (normalisation is increasing per architecture, so it cannot move
/// it), the composite best fixed λ, and the aggregate claim.
#[test]
fn aggregates_follow_from_the_runs() {
    use trmeta::analysis::aggregates::aggregates;
    use trmeta::outcome::queries::run_scores;
    let spec = spec(&[
        "aggregates.claims=[{ baseline = \"best_fixed\", required = false }, { baseline = \"random\", architectures = [\"linear\"], above = 0.0 }]",
    ]);
    let out = outcome(&spec);
    let agg = aggregates(&out);
    let metric = Criterion::MeanReturn;
    let scores = |a: usize, m: &Method| {
        let arch = &out.test[a];
        run_scores(
            arch.methods.iter().find(|x| &x.method == m).unwrap(),
            metric,
        )
    };
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
    let (best, worst) = (Method::Fixed(0.1), Method::Fixed(1.0));
    for (a, s) in agg.scales.iter().enumerate() {
        assert_eq!(
            s.best,
            mean(&scores(a, &best)),
            "fixed:0.1 is best by construction"
        );
        assert_eq!(s.worst, mean(&scores(a, &worst)));
    }
    let labels: Vec<&str> = agg.methods.iter().map(|m| m.row.label.as_str()).collect();
    assert_eq!(
        labels,
        ["meta", "fixed:0.1", "fixed:1", "random", "best_fixed"]
    );
    let row = |l: &str| agg.methods.iter().find(|m| m.row.label == l).unwrap();
    // Normalised: the best fixed λ averages 1 and the worst 0 on every architecture.
    assert!((row("fixed:0.1").mean.value - 1.0).abs() < 1e-12);
    assert!(row("fixed:1").mean.value.abs() < 1e-12);
    for (a, s) in agg.scales.iter().enumerate() {
        let want: Vec<f64> = scores(a, &Method::Meta)
            .iter()
            .map(|x| (x - s.worst) / (s.best - s.worst))
            .collect();
        assert_eq!(row("meta").row.scores[a], want);
    }
    // The composite picks fixed:0.1 on both architectures: the same row, intervals included.
    let (b, f) = (row("best_fixed"), row("fixed:0.1"));
    assert_eq!(
        (b.row.scores.clone(), b.mean, b.iqm, b.improvement),
        (f.row.scores.clone(), f.mean, f.iqm, f.improvement)
    );
    // Random's run 3 diverges on the unseen architecture: −∞, the worst score.
    assert_eq!(row("random").mean.value, f64::NEG_INFINITY);
    // rliable's median is of the two strata's means, one of them −∞: their mean, −∞.
    assert_eq!(row("random").median.value, f64::NEG_INFINITY);
    // P(meta > method) from its definition, on the raw scores.
    for label in ["fixed:0.1", "fixed:1", "random"] {
        let m = out.test[0]
            .methods
            .iter()
            .find(|x| x.method.label() == label)
            .unwrap()
            .method
            .clone();
        let meta: Vec<Vec<f64>> = (0..2).map(|a| scores(a, &Method::Meta)).collect();
        let base: Vec<Vec<f64>> = (0..2).map(|a| scores(a, &m)).collect();
        let e = row(label).improvement.unwrap();
        assert_eq!(e.value, improvement_by_pairs(&meta, &base), "{label}");
        assert!(e.lo <= e.value && e.value <= e.hi, "{label}: {e:?}");
    }
    assert_eq!(row("meta").improvement, None);
    // Meta is 1 below fixed:0.1 and above fixed:1 and random by construction.
    assert!(row("fixed:0.1").improvement.unwrap().hi < 0.5);
    assert!(row("fixed:1").improvement.unwrap().lo > 0.5);
    // The claims: over all architectures the claim's estimate is the best_fixed row's; on
    // one architecture its own.
    let (c1, c2) = (&agg.claims[0], &agg.claims[1]);
    assert_eq!(Some(c1.improvement), row("best_fixed").improvement);
    assert!(!c1.holds);
    assert_eq!(c2.architectures, ["linear"]);
    assert!(c2.holds && c2.improvement.lo > 0.0);
    // The profile starts at every run above the lowest τ but the lowest and falls.
    for m in &agg.methods {
        let ys: Vec<f64> = m.profile.iter().map(|e| e.value).collect();
        assert!(
            ys.windows(2).all(|w| w[0] >= w[1]),
            "{}: {ys:?}",
            m.row.label
        );
    }
    // Written: aggregates.csv one row per method, the summary's section, the profile figure,
    // the claims in claims.md; the optional failing claim does not fail the run, the
    // required one (claim 1 of [[claims]]) still does.
    let dir = tempfile::tempdir().unwrap();
    let w = write_results(&out, dir.path(), &RunFacts::new()).unwrap();
    let (header, rows) = csv(&read(dir.path(), "aggregates.csv"));
    assert_eq!(rows.len(), 5);
    let p = col(&header, "p_meta_better");
    assert_eq!(rows[0][p], "", "meta against itself");
    assert_eq!(
        rows[1][p].parse::<f64>().unwrap(),
        row("fixed:0.1").improvement.unwrap().value
    );
    // scores.csv: every score the aggregates read, raw and normalised, and where it came from.
    let (header, rows) = csv(&read(dir.path(), "scores.csv"));
    let c = |n: &str| col(&header, n);
    let total: usize = agg
        .methods
        .iter()
        .map(|m| m.row.scores.iter().map(Vec::len).sum::<usize>())
        .sum();
    assert_eq!(rows.len(), total);
    let num = |t: &str| t.parse::<f64>().unwrap();
    for (a, arch) in out.test.iter().enumerate() {
        let of = |label: &str| -> Vec<&Vec<String>> {
            rows.iter()
                .filter(|r| r[c("method")] == label && r[c("architecture")] == arch.architecture)
                .collect()
        };
        let meta = of("meta");
        let raw: Vec<f64> = meta.iter().map(|r| num(&r[c("score")])).collect();
        assert_eq!(raw, scores(a, &Method::Meta));
        let s = &agg.scales[a];
        for r in &meta {
            assert_eq!(
                (r[c("replicate")].as_str(), r[c("source")].as_str()),
                ("0", "meta")
            );
            let x = num(&r[c("score")]);
            assert_eq!(num(&r[c("normalised")]), (x - s.worst) / (s.best - s.worst));
        }
        let best = of("best_fixed");
        assert!(best
            .iter()
            .all(|r| r[c("source")] == "fixed:0.1" && r[c("replicate")] == "all"));
        let runs: Vec<String> = best.iter().map(|r| r[c("run")].clone()).collect();
        let want: Vec<String> = arch.methods[0]
            .runs
            .iter()
            .map(|r| r.run.to_string())
            .collect();
        assert_eq!(runs, want);
    }
    assert!(rows
        .iter()
        .any(|r| r[c("method")] == "random" && r[c("score")] == "-inf"));
    assert!(read(dir.path(), "summary.md").contains("## Aggregates over the test architectures"));
    assert!(read(dir.path(), "figures.csv").contains("figures/profile.svg"));
    let claims = read(dir.path(), "claims.md");
    assert!(claims.contains("## Aggregate claims"), "{claims}");
    assert!(
        claims.contains("P(meta > best_fixed) > 0.5 on all"),
        "{claims}"
    );
    let lines = w.claim_lines();
    assert!(
        lines.iter().any(|l| l
            .starts_with("aggregate claim 2 P(meta > random) > 0.0 on linear (required): holds")),
        "{lines:?}"
    );
}

/// importance.csv and the summary's section from the outcome's importances: ranks by
/// decreasing value (ties to the earlier input), nothing without importances.
#[test]
fn importances_are_written_with_their_ranks() {
    use trmeta::outcome::ModelImportance;
    let spec = spec(&[]);
    let mut out = outcome(&spec);
    let dir = tempfile::tempdir().unwrap();
    write_results(&out, dir.path(), &RunFacts::new()).unwrap();
    let (_, rows) = csv(&read(dir.path(), "importance.csv"));
    assert!(rows.is_empty());
    assert!(!read(dir.path(), "summary.md").contains("relies on"));
    out.importance = Some(ModelImportance {
        model: "fqi(1,0.1)".into(),
        inputs: vec!["return_mean".into(), "h_s_t".into(), "log10_lambda".into()],
        impurity: vec![0.25, 0.25, 0.5],
        permutation: vec![0.0, 2.0, -0.5],
        base_mse: 1.5,
        train_tuples: 6,
        held_out_tuples: 4,
        repeats: 5,
    });
    write_results(&out, dir.path(), &RunFacts::new()).unwrap();
    let (header, rows) = csv(&read(dir.path(), "importance.csv"));
    let ranks = |name: &str| -> Vec<String> {
        rows.iter().map(|r| r[col(&header, name)].clone()).collect()
    };
    assert_eq!(ranks("input"), ["return_mean", "h_s_t", "log10_lambda"]);
    assert_eq!(ranks("impurity_rank"), ["2", "3", "1"]);
    assert_eq!(ranks("permutation_rank"), ["2", "1", "3"]);
    let summary = read(dir.path(), "summary.md");
    assert!(
        summary.contains("## What the meta-model relies on"),
        "{summary}"
    );
    assert!(summary.contains("4 transitions"), "{summary}");
}

#[test]
fn a_diverged_run_in_the_crossed_design_follows_the_stated_rule() {
    // Three replicates (meta shifted by 0, +0.5, +0.7); random's run 3 on the unseen
    // architecture diverged, in every replicate alike (the baselines are shared).
    let base = spec(&[]);
    let out = with_replicates(&outcome(&base), &[0.5, 0.7]);
    let verdict = |kind: ClaimKind, delta: Option<Delta>| {
        let mut s = base.clone();
        let mut c = claim(kind, delta, BestBy::Validation);
        c.architectures = Selector::Unseen;
        s.claims = vec![c];
        first_verdict(&out, &s)
    };
    // Superiority: tested on the 29 runs finite in every replicate, the run left out counted.
    let beats = verdict(ClaimKind::MetaBeatsRandom, None);
    let p = &beats.pooled[0];
    let c = p.crossed.expect("an interval over the complete runs");
    assert_eq!((c.replicates, c.runs, p.dropped_runs), (3, 29, 1));
    let why = trmeta::report::claims::pooled_reason(&p.reason);
    assert!(why.contains("1 left out"), "{why}");
    // Non-inferiority: the baseline's −∞ makes the expected difference +∞: holds by rule.
    let ge = verdict(ClaimKind::MetaGeRandom, Some(Delta::Absolute(0.1)));
    let p = &ge.pooled[0];
    assert!(p.holds && p.crossed.is_none(), "{p:?}");
    assert_eq!(p.decided.decision, Decision::Holds);
    // Meta diverging on one run of one replicate fails the pooled test, refuted by rule.
    let mut bad = out.clone();
    let meta = &mut bad.replicates[1].meta[1];
    meta.runs[4].log.stopped = Some(Stopped {
        step: 2,
        reason: "chooser returned lambda NaN at step 2".into(),
    });
    meta.runs[4].log.steps.truncate(2);
    let mut s = base.clone();
    let mut c = claim(
        ClaimKind::MetaGeRandom,
        Some(Delta::Absolute(100.0)),
        BestBy::Validation,
    );
    c.architectures = Selector::Unseen;
    s.claims = vec![c];
    let v = first_verdict(&bad, &s);
    let p = &v.pooled[0];
    assert!(!p.holds && !v.holds, "{p:?}");
    assert_eq!(p.decided.decision, Decision::Refuted);
    let why = trmeta::report::claims::pooled_reason(&p.reason);
    assert!(why.contains("meta diverged in replicate 2"), "{why}");
}

#[test]
fn pooled_csv_differs_by_baseline_and_counts_the_test_runs_variance() {
    // Meta shifted by constants across replicates: the differences to any baseline share the
    // run effect of that baseline, so the pooled half-widths differ by baseline, and none is
    // below the one-replicate paired interval's run variance alone.
    let base = spec(&[]);
    let out = with_replicates(&outcome(&base), &[0.2, -0.1, 0.4]);
    let r = render_results(&rekey(&out, &base), &RunFacts::new()).unwrap();
    let (h, rows) = csv(std::str::from_utf8(r.file("pooled.csv").unwrap()).unwrap());
    let (arch, method, reps, runs, ci) = (
        col(&h, "architecture"),
        col(&h, "method"),
        col(&h, "replicates"),
        col(&h, "runs"),
        col(&h, "meta_minus_method_ci"),
    );
    let linear: Vec<&Vec<String>> = rows.iter().filter(|r| r[arch] == "linear").collect();
    let half = |m: &str| -> f64 {
        linear.iter().find(|r| r[method] == m).unwrap()[ci]
            .parse()
            .unwrap()
    };
    assert!(linear.iter().all(|r| r[reps] == "4" && r[runs] == "30"));
    assert_ne!(half("fixed:0.1"), half("random"));
    // Each replicate's own paired half-width against fixed:0.1 (replicates.csv).
    let (h2, rows2) = csv(std::str::from_utf8(r.file("replicates.csv").unwrap()).unwrap());
    let own: Vec<f64> = rows2
        .iter()
        .filter(|r| r[col(&h2, "architecture")] == "linear" && r[col(&h2, "method")] == "fixed:0.1")
        .map(|r| r[col(&h2, "meta_minus_method_ci")].parse().unwrap())
        .collect();
    assert_eq!(own.len(), 4);
    // Additive shifts leave the interaction of replicate 0 in every replicate: the pooled
    // interval keeps the run variance, so it is no narrower than a replicate's paired one
    // (up to the t quantile's df).
    assert!(
        half("fixed:0.1") >= 0.9 * own[0],
        "{} vs {}",
        half("fixed:0.1"),
        own[0]
    );
}
