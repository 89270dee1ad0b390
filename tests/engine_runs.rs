//! The engine end to end on a tiny spec: determinism across reruns, threads and shards,
//! common random numbers, corrupt artifacts, and the cache.

#[path = "tiny/mod.rs"]
mod common;

use std::path::Path;

use trmeta::engine::{self, Options};
use trmeta::experiment::Method;
use trmeta::plan::{self, Stage};
use trmeta::store::Store;

use common::{computed, options, outcome, run};

#[test]
fn a_rerun_is_all_cached_and_gives_the_same_bytes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = common::tiny_experiment(&[]);
    let first = run(&spec, &options(dir.path(), 2));
    let p = plan::build(&spec);
    assert_eq!(computed(&first), p.job_count());
    let a = outcome(first).to_json();
    let second = run(&spec, &options(dir.path(), 2));
    assert_eq!(computed(&second), 0, "{:?}", second.stats);
    assert_eq!(outcome(second).to_json(), a);
    // --fresh recomputes everything, to the same bytes.
    let fresh = run(
        &spec,
        &Options {
            fresh: true,
            ..options(dir.path(), 2)
        },
    );
    assert_eq!(computed(&fresh), p.job_count());
    assert_eq!(outcome(fresh).to_json(), a);
}

#[test]
fn one_and_two_threads_give_the_same_bytes() {
    let spec = common::tiny_experiment(&[]);
    let d1 = tempfile::tempdir().expect("tempdir");
    let d2 = tempfile::tempdir().expect("tempdir");
    let a = outcome(run(&spec, &options(d1.path(), 1))).to_json();
    let b = outcome(run(&spec, &options(d2.path(), 2))).to_json();
    assert_eq!(a, b);
}

#[test]
fn outcome_is_complete_and_methods_share_their_runs_random_numbers() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = common::tiny_experiment(&[]);
    let o = outcome(run(&spec, &options(dir.path(), 2)));
    assert_eq!(o.dataset.len(), 4);
    assert_eq!(o.dataset_rows().len(), 4 * 3);
    assert_eq!(o.validation.candidates.len(), 4 + 2);
    assert_eq!(
        o.validation.candidates.iter().filter(|c| c.chosen).count(),
        2
    );
    assert!(o.validation.candidates[o.chosen_model.index].chosen);
    assert_eq!(o.test.len(), 2);
    assert!(o.test[0].seen_in_training && !o.test[1].seen_in_training);
    let labels: Vec<String> = o.test[0].methods.iter().map(|m| m.method.label()).collect();
    assert_eq!(
        labels,
        ["meta", "fixed:0.1", "fixed:1", "random", "schedule:1x0.5"]
    );
    for arch in &o.test {
        let first = &arch.methods[0];
        for m in &arch.methods {
            assert_eq!(m.runs.len(), 2);
            for (r, rec) in m.runs.iter().enumerate() {
                assert_eq!(rec.run, r);
                assert_eq!(
                    rec.log.steps.len(),
                    3,
                    "{} {:?}",
                    arch.architecture,
                    m.method
                );
                let base = &first.runs[r];
                // Same task, same initial policy, same rollout noise: the same B_0, bit for bit.
                assert_eq!(rec.task, base.task);
                let (s, b) = (&rec.log.steps[0], &base.log.steps[0]);
                assert_eq!(s.return_mean.to_bits(), b.return_mean.to_bits());
                assert_eq!(s.return_var.to_bits(), b.return_var.to_bits());
                // φ is computed only where it is read (meta) or recorded; where two sessions
                // both have it, it is the same.
                if !s.phi.is_empty() && !b.phi.is_empty() {
                    assert_eq!(s.phi, b.phi);
                }
                assert_eq!(
                    s.phi.is_empty(),
                    m.method != Method::Meta,
                    "{} {:?}",
                    arch.architecture,
                    m.method
                );
            }
        }
        // Different runs are different draws.
        assert_ne!(first.runs[0].task, first.runs[1].task);
        // The methods do choose differently.
        let fixed: Vec<f64> = arch.methods[1].runs[0].log.lambdas();
        assert_eq!(fixed, vec![0.1; 3]);
        let sched = arch.methods[4].runs[0].log.lambdas();
        assert_eq!(sched, vec![1.0, 0.5, 0.25]);
        let grid = &o.lambda_grid;
        assert!(arch.methods[0].runs[0]
            .log
            .lambdas()
            .iter()
            .all(|l| grid.contains(l)));
    }
}

fn artifact_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for sub in std::fs::read_dir(dir).expect("store dir") {
        let sub = sub.expect("entry").path();
        if sub.is_dir() {
            for f in std::fs::read_dir(&sub).expect("subdir") {
                files.push(f.expect("entry").path());
            }
        }
    }
    files.sort();
    files
}

#[test]
fn a_corrupt_artifact_is_detected_and_recomputed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = common::tiny_experiment(&[]);
    let clean = outcome(run(&spec, &options(dir.path(), 2))).to_json();
    // Flip one payload byte of the first collect artifact.
    let p = plan::build(&spec);
    let store = Store::open(dir.path()).expect("store");
    let key = &p.collect.jobs[0].id.key;
    let path = store.path_of(key);
    let mut bytes = std::fs::read(&path).expect("artifact exists");
    let last = bytes.len() - 2;
    bytes[last] ^= 0x01;
    std::fs::write(&path, &bytes).expect("write");
    let ex = engine::explain(&p, &store).expect("explain");
    assert_eq!(ex[0].cached, 3);
    assert!(
        ex[0].reasons.keys().any(|r| r.starts_with("corrupt")),
        "{ex:?}"
    );
    let again = run(&spec, &options(dir.path(), 2));
    assert_eq!(again.stats[0].corrupt, 1);
    assert_eq!(again.stats[0].computed, 1);
    assert_eq!(
        computed(&again),
        1,
        "nothing downstream changes: {:?}",
        again.stats
    );
    assert_eq!(again.corruptions.len(), 1);
    assert_eq!(outcome(again).to_json(), clean);
    assert!(artifact_files(dir.path()).len() >= p.job_count());
}

#[test]
fn two_shards_then_a_plain_run_give_the_unsharded_bytes() {
    let spec = common::tiny_experiment(&[]);
    let plain_dir = tempfile::tempdir().expect("tempdir");
    let plain = outcome(run(&spec, &options(plain_dir.path(), 2))).to_json();
    let dir = tempfile::tempdir().expect("tempdir");
    let shard = |i| Options {
        shard: Some((i, 2)),
        ..options(dir.path(), 1)
    };
    let mut total = 0;
    // Each pass of the two shards completes at least one stage.
    for _ in 0..4 {
        for i in 0..2 {
            let r = run(&spec, &shard(i));
            assert!(
                r.outcome.is_none(),
                "a sharded run never builds the outcome"
            );
            total += computed(&r);
        }
    }
    assert_eq!(
        total,
        plan::build(&spec).job_count(),
        "no job computed twice"
    );
    let last = run(&spec, &options(dir.path(), 2));
    assert_eq!(computed(&last), 0);
    assert_eq!(outcome(last).to_json(), plain);
}

#[test]
fn explain_says_why_jobs_are_not_cached() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = common::tiny_experiment(&[]);
    let store = Store::open(dir.path()).expect("store");
    let p = plan::build(&spec);
    let ex = engine::explain(&p, &store).expect("explain");
    assert!(ex.iter().all(|s| s.cached == 0));
    assert_eq!(ex[3].reasons.get("never computed"), Some(&20));
    run(&spec, &options(dir.path(), 2));
    let changed = common::tiny_experiment(&["test.steps=4"]);
    let p2 = plan::build(&changed);
    let ex = engine::explain(&p2, &store).expect("explain");
    assert_eq!(ex[0].cached, 4);
    assert_eq!(ex[2].cached, ex[2].jobs);
    assert_eq!(ex[3].cached, 0);
    assert_eq!(
        ex[3].reasons.get("spec changed: steps"),
        Some(&20),
        "{ex:?}"
    );
    let text = engine::render_explain(&ex);
    assert!(text.contains("spec changed: steps"), "{text}");
}

#[test]
fn bad_options_are_errors_not_panics() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = common::tiny_experiment(&[]);
    for opts in [
        Options {
            shard: Some((2, 2)),
            ..options(dir.path(), 1)
        },
        Options {
            shard: Some((0, 0)),
            ..options(dir.path(), 1)
        },
        Options {
            threads: Some(0),
            ..options(dir.path(), 1)
        },
    ] {
        assert!(engine::run_experiment(&spec, &opts).is_err());
    }
}

#[test]
fn last_stage_stops_after_that_stage() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = common::tiny_experiment(&[]);
    let r = run(
        &spec,
        &Options {
            last_stage: Some(Stage::Train),
            ..options(dir.path(), 2)
        },
    );
    assert!(r.outcome.is_none());
    assert_eq!(r.stats[0].computed, 4);
    assert_eq!(r.stats[1].computed, 4);
    assert!(!r.stats[2].reached && !r.stats[3].reached);
    let rest = run(&spec, &options(dir.path(), 2));
    assert_eq!(rest.stats[0].cached + rest.stats[1].cached, 8);
    assert!(rest.outcome.is_some());
}

#[test]
fn a_run_interrupted_mid_stage_resumes_to_the_same_bytes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = common::tiny_experiment(&[]);
    let clean = outcome(run(&spec, &options(dir.path(), 2))).to_json();
    // A kill during the test stage leaves some of its artifacts unwritten.
    let p = plan::build(&spec);
    let store = Store::open(dir.path()).expect("store");
    let test_jobs = &p.test.jobs;
    for j in test_jobs.iter().skip(7) {
        store.remove(&j.id.key).expect("remove");
    }
    let resumed = run(&spec, &options(dir.path(), 1));
    assert_eq!(resumed.stats[3].cached, 7);
    assert_eq!(computed(&resumed), test_jobs.len() - 7);
    assert_eq!(outcome(resumed).to_json(), clean);
}
