//! The CLI shell around the spec room: `validate` and `schema` work, spec errors exit 2 with
//! the rendered error on stderr and nothing written.

use std::process::Command;

fn trmeta(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_trmeta"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("trmeta runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn validate_accepts_every_spec_and_profile_with_ok_lines() {
    let (code, stdout, stderr) = trmeta(&[
        "validate",
        "specs/cartpole.toml",
        "specs/elikoeidis.toml",
        "specs/minigolf.toml",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("ok specs/minigolf.toml --profile smoke"),
        "{stdout}"
    );
    assert!(
        stdout.contains("ok specs/elikoeidis.toml --profile extended"),
        "{stdout}"
    );
    assert!(
        stdout.contains("ok specs/minigolf.toml --sweep lambda-range (3 points)"),
        "{stdout}"
    );
    // cartpole: base + 3 profiles; elikoeidis: base + 4 profiles + the seeds sweep; minigolf:
    // base + 4 profiles + the λ-range sweep.
    assert_eq!(stdout.lines().count(), 4 + 6 + 6, "{stdout}");
}

#[test]
fn validate_rejects_a_bad_spec_with_exit_2_and_a_located_error() {
    let (code, stdout, stderr) = trmeta(&["validate", "tests/bad_specs/unknown_key_inner.toml"]);
    assert_eq!(code, 2);
    assert!(stdout.is_empty(), "{stdout}");
    assert!(
        stderr.starts_with("tests/bad_specs/unknown_key_inner.toml:22:1: error:"),
        "{stderr}"
    );
    assert!(stderr.contains("did you mean `trajectories`?"), "{stderr}");
}

#[test]
fn schema_prints_the_committed_schema() {
    let (code, stdout, _) = trmeta(&["schema"]);
    assert_eq!(code, 0);
    let committed = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/schema/trmeta.schema.json"
    ))
    .expect("committed schema");
    assert_eq!(stdout, committed);
}

#[test]
fn a_bad_override_exits_2_before_anything_runs_or_is_written() {
    let out_dir = tempfile::tempdir().expect("tempdir");
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/minigolf.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_trmeta"))
        .args(["run", spec, "--profile", "smoke", "--set", "test.runs=0"])
        .current_dir(out_dir.path())
        .output()
        .expect("trmeta runs");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.starts_with("--set[1]:1:11: error: in `test.runs`"),
        "{stderr}"
    );
    let written: Vec<_> = std::fs::read_dir(out_dir.path())
        .expect("readable")
        .collect();
    assert!(written.is_empty(), "a failed run wrote {written:?}");
}

#[test]
fn an_unknown_profile_exits_2_and_suggests_the_nearest() {
    let (code, _, stderr) = trmeta(&["plan", "specs/minigolf.toml", "--profile", "smok"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("unknown profile `smok`") && stderr.contains("did you mean `smoke`?"),
        "{stderr}"
    );
}

#[test]
fn usage_errors_exit_2() {
    let (code, _, _) = trmeta(&["run", "specs/minigolf.toml", "--shard", "3/2"]);
    assert_eq!(code, 2);
    for threads in ["0", "-1", "many", "100000"] {
        let (code, _, err) = trmeta(&["run", "specs/minigolf.toml", "--threads", threads]);
        assert_eq!(code, 2, "--threads {threads}: {err}");
        assert!(err.contains("--threads") || err.contains("-1"), "{err}");
    }
    let (code, _, _) = trmeta(&["plan", "specs/minigolf.toml", "--threads", "0"]);
    assert_eq!(code, 2);
}

#[test]
fn validate_takes_a_profile_and_overrides() {
    let (code, stdout, stderr) = trmeta(&[
        "validate",
        "specs/minigolf.toml",
        "--profile",
        "ci",
        "--set",
        "test.runs=4",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(
        stdout.trim(),
        "ok specs/minigolf.toml --profile ci --set test.runs=4"
    );
    let (code, _, stderr) = trmeta(&["validate", "specs/minigolf.toml", "--set", "test.runs=1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--set[1]:1:11"), "{stderr}");
}

#[test]
fn invalid_utf8_in_a_spec_is_located() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("latin1.toml");
    std::fs::write(
        &path,
        b"name = \"x\"\nseed = 1\ndescription = \"caf\xe9\"\n",
    )
    .expect("write");
    let p = path.to_string_lossy().into_owned();
    let (code, _, stderr) = trmeta(&["validate", p.as_str()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("latin1.toml:3:19: error: invalid UTF-8 (byte 0xe9)"),
        "{stderr}"
    );
}

#[test]
fn a_base_error_is_reported_once_naming_every_resolution_it_affects() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string("specs/minigolf.toml").expect("spec");
    // One bad base line, which no profile overrides; the smoke profile has an error of its own.
    let text = text
        .replacen("noise_scale = 0.3", "noise_scale = -0.3", 1)
        .replacen(
            "dataset = { sessions = 6, steps = 4 }",
            "dataset = { sessions = 6, steps = 4, stepz = 1 }",
            1,
        );
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).expect("write");
    let file = path.display().to_string();
    let (code, _, stderr) = trmeta(&["validate", &file]);
    assert_eq!(code, 2, "{stderr}");
    assert_eq!(
        stderr.matches("noise_scale must be in").count(),
        1,
        "{stderr}"
    );
    assert!(
        stderr.contains(&format!(
            "this error affects 5 resolutions: {file}, {file} --profile paper, {file} --profile runs120, {file} --profile ci, {file} --sweep lambda-range\n"
        )),
        "{stderr}"
    );
    // The profile's own error keeps its own report.
    assert_eq!(stderr.matches("unknown key `stepz`").count(), 1, "{stderr}");
    assert!(
        stderr.contains("this value comes from profile `smoke`"),
        "{stderr}"
    );
}
