//! Every malformed spec in tests/bad_specs/ is rejected with a rendered error that names the
//! file (or `--set` argument), line and column, shows the line with a caret, and says what
//! was expected. The renderings are insta snapshots; tests/bad_specs/make.py makes the files
//! (each one defect away from base.toml.in).

use std::path::Path;

use trmeta::spec::parse_str;

/// Loader arguments from `# trmeta-test: --profile NAME` / `# trmeta-test: --set P=V` lines.
fn directives(text: &str) -> (Option<String>, Vec<String>) {
    let mut profile = None;
    let mut sets = Vec::new();
    for line in text.lines() {
        let Some(rest) = line.strip_prefix("# trmeta-test: ") else {
            continue;
        };
        if let Some(p) = rest.strip_prefix("--profile ") {
            profile = Some(p.trim().to_string());
        } else if let Some(s) = rest.strip_prefix("--set ") {
            sets.push(s.trim().to_string());
        } else {
            panic!("unknown directive `{rest}`");
        }
    }
    (profile, sets)
}

fn bad_spec_names() -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_specs");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("tests/bad_specs exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter_map(|n| n.strip_suffix(".toml").map(str::to_string))
        .collect();
    names.sort();
    names
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).expect("readable")
}

#[test]
fn base_of_the_bad_specs_is_valid_under_its_profile() {
    let text = read("tests/bad_specs/base.toml.in");
    parse_str(&text, "base.toml.in", None, &[]).expect("base is valid");
    parse_str(&text, "base.toml.in", Some("smoke"), &[]).expect("base is valid under smoke");
}

#[test]
fn there_are_at_least_25_bad_specs() {
    assert!(
        bad_spec_names().len() >= 25,
        "found {}",
        bad_spec_names().len()
    );
}

#[test]
fn every_bad_spec_is_rejected_with_a_located_rendered_error() {
    for name in bad_spec_names() {
        let file = format!("tests/bad_specs/{name}.toml");
        let text = read(&file);
        let (profile, sets) = directives(&text);
        let err = match parse_str(&text, &file, profile.as_deref(), &sets) {
            Ok(_) => panic!("{file} was accepted"),
            Err(e) => e,
        };
        let rendered = err.to_string();
        assert!(rendered.contains("error: "), "{file}: {rendered}");
        // Only an unknown profile has no place in the text to point at.
        if name != "override_unknown_profile" {
            let d = &err.diagnostics[0];
            assert!(
                d.line.is_some() && d.column.is_some(),
                "{file} has no line:col: {rendered}"
            );
            assert!(rendered.contains('^'), "{file} has no caret: {rendered}");
        }
        insta::assert_snapshot!(name.as_str(), rendered);
    }
}

/// The same corpus through the real binary: `trmeta validate` (with the file's `--profile`
/// and `--set` directives) exits 2 for every one, never 101 (a panic) or 1. The slowest
/// answer is printed (the corpus is meant to answer in well under a second each; a timing
/// is not asserted, so a slow machine does not fail the test).
#[test]
fn every_bad_spec_exits_2_through_the_cli() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut slowest = (std::time::Duration::ZERO, String::new());
    for name in bad_spec_names() {
        let file = format!("tests/bad_specs/{name}.toml");
        let (profile, sets) = directives(&read(&file));
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_trmeta"));
        cmd.current_dir(root).args(["validate", file.as_str()]);
        if let Some(p) = &profile {
            cmd.args(["--profile", p]);
        }
        for s in &sets {
            cmd.args(["--set", s]);
        }
        let start = std::time::Instant::now();
        let out = cmd.output().expect("trmeta runs");
        let took = start.elapsed();
        if took > slowest.0 {
            slowest = (took, name.clone());
        }
        assert_eq!(
            out.status.code(),
            Some(2),
            "{file}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    eprintln!("slowest answer: {:?} ({})", slowest.0, slowest.1);
}
