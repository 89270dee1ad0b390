//! Replicates: independent streams per replicate, replicate 0 equal to an unreplicated run,
//! common test runs across replicates, and the same bytes across threads, shards, resumes and
//! a grown replicate count (which recomputes only the new replicates).

#[path = "tiny/mod.rs"]
mod common;

use std::collections::BTreeSet;

use trmeta::engine::Options;
use trmeta::experiment::Method;
use trmeta::plan::{self, Stage};
use trmeta::report::{render_results, RunFacts};
use trmeta::store::Store;

use common::{computed, options, outcome, run};

#[test]
fn replicate_zero_keeps_the_unreplicated_jobs_and_the_others_add_their_own() {
    let one = plan::build(&common::tiny_experiment(&[]));
    let three = plan::build(&common::tiny_experiment(&["replicates=3"]));
    // Replicate 0 is the unreplicated plan, job for job (keys, seeds, coordinates).
    for (a, b) in one.stages().iter().zip(three.stages().iter()) {
        for (x, y) in a.jobs.iter().zip(&b.jobs) {
            assert_eq!(x.key, y.key, "{}", x.describe());
            assert_eq!(x.seed, y.seed);
        }
    }
    // Collect, train and validate triple; the test stage adds only the meta jobs.
    assert_eq!(three.collect.jobs.len(), 3 * one.collect.jobs.len());
    assert_eq!(three.train.jobs.len(), 3 * one.train.jobs.len());
    assert_eq!(three.validate.jobs.len(), 3 * one.validate.jobs.len());
    let runs = one
        .test
        .jobs
        .iter()
        .filter(|j| j.work.method == Method::Meta)
        .count();
    assert_eq!(three.test.jobs.len(), one.test.jobs.len() + 2 * runs);
    // Every key and every seed of a stage is distinct across replicates.
    for s in three.stages() {
        let keys: BTreeSet<_> = s.jobs.iter().map(|j| j.key.as_str().to_string()).collect();
        assert_eq!(keys.len(), s.jobs.len(), "{:?}", s.stage);
    }
    let collect_seeds: BTreeSet<u64> = three.collect.jobs.iter().map(|j| j.id.seed).collect();
    assert_eq!(collect_seeds.len(), three.collect.jobs.len());
    let vtasks: BTreeSet<u64> = three
        .validate
        .jobs
        .iter()
        .map(|j| j.work.task_seed)
        .collect();
    assert_eq!(vtasks.len(), 3, "one validation task per replicate");
    // The further replicates' meta jobs meet the same test runs as replicate 0's methods.
    for j in three.test.jobs.iter().filter(|j| j.work.replicate > 0) {
        assert_eq!(j.work.method, Method::Meta);
        let twin = three
            .test
            .jobs
            .iter()
            .find(|k| {
                k.work.replicate == 0
                    && k.work.method == Method::Meta
                    && k.work.architecture == j.work.architecture
                    && k.work.run == j.work.run
            })
            .expect("replicate 0 has the run");
        assert_eq!(
            (j.work.task_seed, j.work.policy_seed, j.work.rollout_seed),
            (
                twin.work.task_seed,
                twin.work.policy_seed,
                twin.work.rollout_seed
            )
        );
        assert!(
            j.id.describe().contains("replicate="),
            "{}",
            j.id.describe()
        );
    }
}

#[test]
fn growing_the_replicates_recomputes_only_the_new_ones_and_keeps_replicate_zero() {
    let dir = tempfile::tempdir().expect("tempdir");
    let one = common::tiny_experiment(&[]);
    let base = outcome(run(&one, &options(dir.path(), 2)));
    let two = common::tiny_experiment(&["replicates=2"]);
    let r = run(&two, &options(dir.path(), 2));
    let p1 = plan::build(&one);
    let p2 = plan::build(&two);
    assert_eq!(
        computed(&r),
        p2.job_count() - p1.job_count(),
        "{:?}",
        r.stats
    );
    let grown = outcome(r);
    assert_eq!(grown.replicates.len(), 1);
    // Replicate 0's fields are the unreplicated outcome's.
    assert_eq!(grown.dataset, base.dataset);
    assert_eq!(grown.validation, base.validation);
    assert_eq!(grown.test, base.test);
    // Its tables are too, except those that show the replicates.
    let a = render_results(&base, &RunFacts::new()).expect("render");
    let b = render_results(&grown, &RunFacts::new()).expect("render");
    for f in ["curves.csv", "runs.csv", "validation.csv", "dataset.csv"] {
        assert_eq!(a.file(f), b.file(f), "{f}");
    }
    let reps = std::str::from_utf8(b.file("replicates.csv").expect("replicates.csv"))
        .expect("utf-8")
        .to_string();
    assert!(reps.lines().any(|l| l.starts_with("1,")), "{reps}");
    // Replicate 1 has its own meta-dataset: different sessions, so (almost surely) another
    // meta-model and other meta sessions; its baselines are replicate 0's.
    let r1 = &grown.replicates[0];
    assert_eq!(r1.meta.len(), grown.test.len());
    let meta0 = &grown.test[0].methods[0];
    assert_eq!(meta0.method, Method::Meta);
    assert_eq!(r1.meta[0].runs.len(), meta0.runs.len());
    assert_ne!(
        r1.validation, grown.validation,
        "replicate 1 validated on its own tasks"
    );
}

#[test]
fn replicated_runs_are_byte_identical_across_threads_shards_and_resumes() {
    let spec = common::tiny_experiment(&["replicates=2"]);
    let d1 = tempfile::tempdir().expect("tempdir");
    let d2 = tempfile::tempdir().expect("tempdir");
    let a = outcome(run(&spec, &options(d1.path(), 1))).to_json();
    let b = outcome(run(&spec, &options(d2.path(), 2))).to_json();
    assert_eq!(a, b, "threads");

    // Two shards, then a plain run.
    let d3 = tempfile::tempdir().expect("tempdir");
    let mut total = 0;
    for _ in 0..4 {
        for i in 0..2 {
            let r = run(
                &spec,
                &Options {
                    shard: Some((i, 2)),
                    ..options(d3.path(), 1)
                },
            );
            total += computed(&r);
        }
    }
    assert_eq!(total, plan::build(&spec).job_count(), "no job twice");
    let last = run(&spec, &options(d3.path(), 2));
    assert_eq!(computed(&last), 0);
    assert_eq!(outcome(last).to_json(), a, "shards");

    // A kill mid-test (replicate 1's meta jobs among the lost ones), then a resume.
    let p = plan::build(&spec);
    let store = Store::open(d1.path()).expect("store");
    for j in p.test.jobs.iter().skip(5) {
        store.remove(&j.id.key).expect("remove");
    }
    let resumed = run(&spec, &options(d1.path(), 2));
    assert_eq!(
        resumed.stats[Stage::Test as usize].computed,
        p.test.jobs.len() - 5
    );
    assert_eq!(outcome(resumed).to_json(), a, "resume");
}
