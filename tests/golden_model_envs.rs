//! The paper's three environments as model files reproduce the golden tables: `trmeta check`
//! of each spec's `smoke` and `ci` profiles with `env.model` pointing at
//! `specs/envs/<spec>.toml` passes byte for byte (the environment's name in every table is
//! the model's, the kind's), and so does a spec that names only the model. Editing the model
//! changes the key of every job that reads the environment; moving it changes none.

mod cli_common;

use std::path::Path;

use cli_common::{ok_in, run_in, stderr, stdout};
use trmeta::experiment::lower;
use trmeta::plan::build;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_three_specs_reproduce_their_smoke_and_ci_goldens_through_the_model_files() {
    for spec in ["elikoeidis", "minigolf", "cartpole"] {
        for profile in ["smoke", "ci"] {
            let path = format!("specs/{spec}.toml");
            let set = format!("env.model=\"envs/{spec}.toml\"");
            let args = [
                "check",
                &path,
                "--profile",
                profile,
                "--quiet",
                "--set",
                &set,
            ];
            let out = ok_in(root(), &args);
            assert!(stdout(&out).contains(&format!("files match golden/{spec}/{profile}")));
        }
    }
}

#[test]
fn a_spec_naming_only_the_model_checks_against_the_golden_and_records_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let model = root().join("specs/envs/minigolf.toml");
    let text = std::fs::read_to_string(root().join("specs/minigolf.toml"))
        .unwrap()
        .replacen(
            "kind = \"minigolf\"",
            &format!("model = {:?}", model.display().to_string()),
            1,
        );
    assert!(!text.contains("kind = \"minigolf\""));
    let spec = dir.path().join("minigolf.toml");
    std::fs::write(&spec, text).unwrap();
    let golden = root().join("golden");
    let (s, g) = (spec.display().to_string(), golden.display().to_string());
    let out = ok_in(
        dir.path(),
        &["check", &s, "--profile", "smoke", "--golden", &g],
    );
    assert!(stdout(&out).contains("files match"), "{}", stderr(&out));
    let out = run_in(
        dir.path(),
        &[
            "run",
            &s,
            "--profile",
            "smoke",
            "--quiet",
            "--results",
            "r",
            "--store",
            "st",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let manifest = std::fs::read_to_string(dir.path().join("r/manifest.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    let text = std::fs::read(&model).unwrap();
    assert_eq!(m["env_model"]["path"], model.display().to_string());
    assert_eq!(m["env_model"]["sha256"], trmeta::store::sha256_hex(&text));
}

/// The plan of the Minigolf smoke spec over the model at `model` (a path).
fn keys(dir: &Path, model: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(root().join("specs/minigolf.toml"))
        .unwrap()
        .replacen(
            "kind = \"minigolf\"",
            &format!("model = {:?}", model.display().to_string()),
            1,
        );
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, text).unwrap();
    let spec = trmeta::spec::load(&spec, Some("smoke"), &[]).unwrap();
    let plan = build(&lower(&spec));
    all_keys(&plan)
}

fn all_keys(plan: &trmeta::plan::Plan) -> Vec<(String, String)> {
    plan.stages()
        .iter()
        .flat_map(|s| s.jobs.iter().map(|j| (j.describe(), j.key.to_string())))
        .collect()
}

#[test]
fn editing_the_model_changes_every_job_key_that_reads_the_environment_moving_it_none() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("specs/envs/minigolf.toml")).unwrap();
    let (a, b, c) = (
        dir.path().join("a.toml"),
        dir.path().join("b.toml"),
        dir.path().join("c.toml"),
    );
    std::fs::write(&a, &text).unwrap();
    std::fs::write(&b, &text).unwrap();
    std::fs::write(&c, text.replacen("gravity = 9.81", "gravity = 9.80665", 1)).unwrap();
    let (ka, kb, kc) = (
        keys(dir.path(), &a),
        keys(dir.path(), &b),
        keys(dir.path(), &c),
    );
    assert_eq!(ka, kb, "the same text at another path keeps every key");
    assert_eq!(ka.len(), kc.len());
    // Every stage reads the environment: collect, validate and test sessions directly, the
    // FQI fits through the meta-dataset.
    for ((ja, x), (jc, y)) in ka.iter().zip(&kc) {
        assert_eq!(ja, jc);
        assert_ne!(x, y, "{ja}");
    }
    // The built-in Minigolf's keys do not depend on any model.
    let builtin =
        trmeta::spec::load(&root().join("specs/minigolf.toml"), Some("smoke"), &[]).unwrap();
    let kk: Vec<String> = all_keys(&build(&lower(&builtin)))
        .into_iter()
        .map(|(_, k)| k)
        .collect();
    assert_eq!(kk.len(), ka.len());
    assert!(ka.iter().all(|(_, k)| !kk.contains(k)));
}
