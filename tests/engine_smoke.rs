//! The `smoke` profile of every spec in `specs/` runs end to end (in-process) and fills every
//! part of the outcome.

use std::path::Path;

use trmeta::engine::{self, Options};

#[test]
fn every_specs_smoke_profile_runs_end_to_end() {
    run_profile("smoke");
}

/// The golden `ci` profiles (about 20 s in release; the suite runs in release).
#[test]
fn every_specs_ci_profile_runs_end_to_end() {
    run_profile("ci");
}

fn run_profile(profile: &str) {
    let mut specs: Vec<_> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("specs"))
        .expect("specs/ exists")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    specs.sort();
    assert!(!specs.is_empty());
    for path in specs {
        let spec = match trmeta::spec::load(&path, Some(profile), &[]) {
            Ok(s) => s,
            Err(e) => panic!("{}: {}", path.display(), e.message()),
        };
        let dir = tempfile::tempdir().expect("tempdir");
        let opts = Options {
            quiet: true,
            ..Options::new(dir.path())
        };
        let started = std::time::Instant::now();
        let run = match engine::run_experiment(&trmeta::experiment::lower(&spec), &opts) {
            Ok(r) => r,
            Err(e) => panic!("{}: {e}", path.display()),
        };
        eprintln!(
            "{}: {:.2?}\n{}",
            path.display(),
            started.elapsed(),
            engine::render_stats(&run.stats)
        );
        let o = run.outcome.expect("complete");
        assert_eq!(o.dataset.len(), spec.dataset.sessions);
        assert_eq!(o.test.len(), spec.policy.test.len());
        for arch in &o.test {
            for m in &arch.methods {
                assert_eq!(
                    m.runs.len(),
                    spec.test.runs,
                    "{} {:?}",
                    arch.architecture,
                    m.method
                );
            }
        }
        let stopped = o
            .test
            .iter()
            .flat_map(|a| a.methods.iter().flat_map(|m| m.runs.iter()))
            .filter(|r| r.log.stopped.is_some())
            .count();
        eprintln!("{}: {stopped} test sessions stopped early", path.display());
    }
}
