//! The plan's cache keys depend on exactly the spec fragment each job reads.

#[path = "tiny/mod.rs"]
mod common;

use std::collections::BTreeSet;

use trmeta::experiment::{Candidate, Method};
use trmeta::plan::{self, Plan, Stage};

fn keys(p: &Plan, s: Stage) -> Vec<String> {
    p.stages()[s as usize]
        .jobs
        .iter()
        .map(|j| j.key.to_string())
        .collect()
}

fn jobs(p: &Plan, s: Stage) -> usize {
    p.stages()[s as usize].jobs.len()
}

/// The counts computed without jobs (what the budget, `plan` and the memory bound read) are
/// the built plan's: its job counts and work exactly, the CPU estimate as the sum of every
/// job's cost (to rounding: the counts add kinds of job, the plan each job).
fn the_counts_are_the_plans(p: &Plan) {
    use trmeta::plan::estimate::{counts, JobCost};
    let c = counts(&p.experiment);
    let x = &p.experiment;
    fn sum<W: JobCost>(x: &trmeta::experiment::Experiment, jobs: &[plan::Job<W>]) -> f64 {
        jobs.iter().map(|j| j.work.cost_s(x)).sum()
    }
    let per_job = [
        sum(x, &p.collect.jobs),
        sum(x, &p.train.jobs),
        sum(x, &p.validate.jobs),
        sum(x, &p.test.jobs),
    ];
    for (s, view) in p.stages().iter().enumerate() {
        assert_eq!(c.jobs[s], view.jobs.len() as u64, "{}: stage {s}", x.name);
        assert_eq!(c.work[s], view.estimate, "{}: stage {s}", x.name);
        let close = (c.cpu_s[s] - per_job[s]).abs() <= 1e-9 * per_job[s].abs().max(1e-300);
        assert!(
            close,
            "{}: stage {s}: {} vs {}",
            x.name, c.cpu_s[s], per_job[s]
        );
    }
    assert_eq!(c.job_count(), p.job_count() as u64);
    assert_eq!(c.total(), p.total());
}

#[test]
fn the_counts_of_the_tiny_plan_and_its_replicates_are_its_jobs() {
    for sets in [
        &[][..],
        &["replicates=3"],
        &["replicates=2", "test.random=false"],
    ] {
        the_counts_are_the_plans(&common::tiny_plan(sets));
    }
}

#[test]
fn job_counts_follow_the_spec() {
    let p = common::tiny_plan(&[]);
    assert_eq!(jobs(&p, Stage::Collect), 4);
    assert_eq!(jobs(&p, Stage::Train), 4);
    // (4 models + 2 fixed λ) × 1 task × 2 validation architectures × 1 run
    assert_eq!(jobs(&p, Stage::Validate), 12);
    // 2 architectures × 2 runs × (meta + 2 fixed + random + 1 schedule)
    assert_eq!(jobs(&p, Stage::Test), 20);
    // Collect: 4 sessions × (3 + 1) batches × 6 trajectories × 6 steps.
    assert_eq!(p.collect.estimate.env_steps, 4 * 4 * 6 * 6);
    assert_eq!(p.collect.estimate.trpo_updates, 12);
    assert_eq!(p.train.estimate.forests, 1 + 1 + 2 + 2);
    let all: BTreeSet<String> = Stage::ALL.iter().flat_map(|&s| keys(&p, s)).collect();
    assert_eq!(all.len(), p.job_count(), "keys are unique");
}

#[test]
fn changing_test_runs_keeps_every_existing_key() {
    let a = common::tiny_plan(&[]);
    let b = common::tiny_plan(&["test.runs=3"]);
    for s in [Stage::Collect, Stage::Train, Stage::Validate] {
        assert_eq!(keys(&a, s), keys(&b, s), "{s:?}");
    }
    // The runs that existed keep their keys; only the new run's jobs are new.
    let old: BTreeSet<String> = keys(&a, Stage::Test).into_iter().collect();
    let new: BTreeSet<String> = keys(&b, Stage::Test).into_iter().collect();
    assert!(old.is_subset(&new));
    assert_eq!(new.len() - old.len(), 2 * 5);
}

#[test]
fn changing_fqi_trees_changes_only_what_reads_the_models() {
    let a = common::tiny_plan(&[]);
    let b = common::tiny_plan(&["fqi.trees=4"]);
    assert_eq!(keys(&a, Stage::Collect), keys(&b, Stage::Collect));
    let ta = keys(&a, Stage::Train);
    let tb = keys(&b, Stage::Train);
    assert!(
        ta.iter().zip(&tb).all(|(x, y)| x != y),
        "every model changes"
    );
    for (ja, jb) in a.validate.jobs.iter().zip(&b.validate.jobs) {
        assert_eq!(ja.work, jb.work);
        let model = matches!(ja.work.candidate, Candidate::Model { .. });
        assert_eq!(ja.id.key != jb.id.key, model, "{}", ja.id.describe());
    }
    for (ja, jb) in a.test.jobs.iter().zip(&b.test.jobs) {
        assert_eq!(ja.work, jb.work);
        let meta = ja.work.method == Method::Meta;
        assert_eq!(ja.id.key != jb.id.key, meta, "{}", ja.id.describe());
    }
}

#[test]
fn changing_dataset_sessions_keeps_existing_sessions() {
    let a = common::tiny_plan(&[]);
    let b = common::tiny_plan(&["dataset.sessions=5"]);
    let ca = keys(&a, Stage::Collect);
    assert_eq!(ca[..], keys(&b, Stage::Collect)[..4]);
    assert_ne!(keys(&a, Stage::Train), keys(&b, Stage::Train));
}

#[test]
fn changing_an_inner_setting_changes_every_session_job() {
    let a = common::tiny_plan(&[]);
    let b = common::tiny_plan(&["inner.cg_iterations=5"]);
    for s in Stage::ALL {
        for (x, y) in keys(&a, s).iter().zip(keys(&b, s)) {
            assert_ne!(*x, y, "{s:?}");
        }
    }
}

#[test]
fn validation_criterion_reaches_only_the_meta_tests() {
    let a = common::tiny_plan(&[]);
    let b = common::tiny_plan(&["validation.criterion=\"final_return\""]);
    for s in [Stage::Collect, Stage::Train, Stage::Validate] {
        assert_eq!(keys(&a, s), keys(&b, s));
    }
    for (ja, jb) in a.test.jobs.iter().zip(&b.test.jobs) {
        let meta = ja.work.method == Method::Meta;
        assert_eq!(ja.id.key != jb.id.key, meta, "{}", ja.id.describe());
    }
}

#[test]
fn seeds_are_derived_from_named_coordinates() {
    let p = common::tiny_plan(&[]);
    let j = &p.collect.jobs[2];
    assert_eq!(
        j.id.seed,
        trmeta::seed::derive(
            7,
            &trmeta::coords![("stage", "collect"), ("session", 2usize)]
        )
    );
    assert_eq!(
        j.work.task_seed,
        trmeta::seed::stream(j.id.seed, "task"),
        "a session's streams are named sub-streams of its job seed"
    );
    let t = &p.test.jobs[1];
    assert_eq!(
        t.id.describe(),
        "stage=test architecture=linear run=0 method=fixed:0.1"
    );
    assert_eq!(t.work.method_seed, t.id.seed);
    // The run's streams are common to every method of the run.
    let meta = &p.test.jobs[0];
    assert_eq!(meta.work.method, Method::Meta);
    assert_eq!(
        (
            meta.work.task_seed,
            meta.work.policy_seed,
            meta.work.rollout_seed
        ),
        (t.work.task_seed, t.work.policy_seed, t.work.rollout_seed)
    );
    assert_ne!(meta.id.seed, t.id.seed);
    assert_eq!(
        t.id.seed,
        trmeta::seed::derive(
            7,
            &trmeta::coords![
                ("stage", "test"),
                ("architecture", "linear"),
                ("run", 0usize),
                ("method", "fixed:0.1")
            ]
        )
    );
}

#[test]
fn render_lists_stages_and_jobs_as_text_and_json() {
    let p = common::tiny_plan(&[]);
    let text = plan::render(&p.experiment, None, false, 2);
    assert!(text.contains("collect"), "{text}");
    assert!(
        text.lines()
            .any(|l| l.starts_with("test") && l.contains(" 20 ")),
        "{text}"
    );
    let with_jobs = plan::render(&p.experiment, Some(&p), false, 2);
    let k = p.train.jobs[0].id.key.to_string();
    assert!(with_jobs.contains(&k));
    let json: serde_json::Value =
        serde_json::from_str(&plan::render(&p.experiment, Some(&p), true, 2)).expect("valid JSON");
    assert_eq!(json["stages"][3]["job_count"], 20);
    assert_eq!(
        json["stages"][1]["jobs"][0]["key"],
        serde_json::Value::String(k)
    );
    assert_eq!(json["total"]["job_count"], p.job_count());
}

#[test]
fn slurm_script_chains_one_array_per_stage_with_afterok() {
    let p = common::tiny_plan(&[]);
    let script = trmeta::app::render_slurm(
        std::slice::from_ref(&p.experiment),
        &trmeta::app::SlurmOptions {
            binary: "trmeta".into(),
            spec_path: "specs/it's tiny.toml".into(),
            profile: Some("smoke".into()),
            sets: vec!["test.runs=2".into()],
            sweep: Vec::new(),
            tasks: 3,
            cpus: 2,
            logs: "logs dir".into(),
            sbatch: vec!["--time=1:00:00".into(), "--partition=short".into()],
        },
    );
    // Run it against a fake sbatch that logs its arguments and script and prints a job id.
    let dir = tempfile::tempdir().expect("tempdir");
    let fake = dir.path().join("sbatch");
    std::fs::write(
        &fake,
        "#!/usr/bin/env bash\nn=$(( $(cat \"$LOG\".n 2>/dev/null || echo 0) + 1 ))\necho $n > \"$LOG\".n\n{ echo \"ARGS $*\"; echo \"JOBS ${TRMETA_JOBS:-}\"; cat; echo END; } >> \"$LOG\"\necho 10$n\n",
    )
    .expect("write fake sbatch");
    std::process::Command::new("chmod")
        .arg("+x")
        .arg(&fake)
        .status()
        .expect("chmod");
    let script_path = dir.path().join("submit.sh");
    std::fs::write(&script_path, &script).expect("write script");
    let log = dir.path().join("log");
    let path = format!(
        "{}:{}",
        dir.path().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let status = std::process::Command::new("bash")
        .arg(&script_path)
        .current_dir(dir.path())
        .env("PATH", path)
        .env("LOG", &log)
        .status()
        .expect("bash runs");
    assert!(status.success(), "{script}");
    let log = std::fs::read_to_string(&log).expect("log");
    let args: Vec<&str> = log.lines().filter(|l| l.starts_with("ARGS")).collect();
    assert_eq!(args.len(), 6, "{log}");
    assert!(args[0].contains("--array=0-2") && !args[0].contains("dependency"));
    assert!(args[1].contains("--array=0-2") && args[1].contains("--dependency=afterok:101"));
    assert!(args[2].contains("--dependency=afterok:102"));
    assert!(args[3].contains("--dependency=afterok:103"));
    assert!(args[4].contains("--dependency=afterok:104") && !args[4].contains("--array"));
    // A failed shard cancels what depends on it instead of leaving it pending forever.
    for a in &args[1..] {
        assert!(a.contains("--kill-on-invalid-dep=yes"), "{a}");
    }
    // The check runs only if some job failed, and names the tasks of every job that did not
    // complete (sacct, or scontrol without accounting).
    assert!(
        args[5].contains(
            "--dependency=afternotok:101?afternotok:102?afternotok:103?afternotok:104?afternotok:105"
        ),
        "{}",
        args[5]
    );
    assert!(log.contains("JOBS 101 102 103 104 105"), "{log}");
    assert!(
        log.contains("sacct -X -n -j \"$id\"") && log.contains("scontrol -o show job \"$id\""),
        "{log}"
    );
    // Every job logs into one directory, which the script creates.
    assert!(
        args[0].contains("--output=logs dir/%x-%A_%a.out"),
        "{}",
        args[0]
    );
    assert!(dir.path().join("logs dir").is_dir());
    assert!(log.contains("#SBATCH --time=1:00:00") && log.contains("#SBATCH --partition=short"));
    assert!(log.contains("#SBATCH --cpus-per-task=2"));
    assert!(log.contains(
        "exec 'trmeta' run 'specs/it'\\''s tiny.toml' --profile 'smoke' --set 'test.runs=2' --threads 2 --yes --shard \"$SLURM_ARRAY_TASK_ID/3\" --stage collect"
    ), "{log}");
}

#[test]
fn every_spec_and_profile_plans_with_consistent_counts() {
    for path in common::spec_files() {
        let all = trmeta::spec::load_all_profiles(&path).expect("readable");
        for (profile, spec) in all {
            let spec = spec.unwrap_or_else(|e| panic!("{}: {}", path.display(), e.message()));
            let p = plan::build(&trmeta::experiment::lower(&spec));
            let models = spec.fqi.horizon.len() * spec.fqi.min_split.len();
            let methods = 1
                + spec.test.fixed.len()
                + usize::from(spec.test.random)
                + spec.test.schedule.len();
            let r = spec.replicates;
            assert_eq!(jobs(&p, Stage::Collect), r * spec.dataset.sessions);
            assert_eq!(jobs(&p, Stage::Train), r * models);
            assert_eq!(
                jobs(&p, Stage::Validate),
                r * (models + spec.test.fixed.len())
                    * spec.validation.tasks
                    * spec.policy.validation_architectures().len()
                    * spec.validation.runs
            );
            // Every replicate adds its meta sessions on the shared test runs.
            assert_eq!(
                jobs(&p, Stage::Test),
                spec.policy.test.len() * spec.test.runs * (methods + r - 1)
            );
            eprintln!(
                "{} --profile {}\n{}",
                path.display(),
                profile.as_deref().unwrap_or("(none)"),
                plan::render(&p.experiment, None, false, 2)
            );
            the_counts_are_the_plans(&p);
        }
    }
}
