//! `[env] model = "…"`: a model file's errors are found before anything runs and rendered
//! as a spec's are (`file:line:col: error:`, the line, a caret under the offending text);
//! hostile models (100 000 names, an expression nested 10 000 deep, a 10 MB file) get a clear
//! error in bounded time; the spec's task distributions are checked against the model's own
//! parameters.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use trmeta::spec::load;

/// Minigolf's model file, one edit away (`from` → `to`, which must occur).
fn minigolf_with(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(repo("specs/envs/minigolf.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The Minigolf spec with `model = "m.toml"` instead of its kind, and the model `m.toml`
/// (`bytes`), in a fresh directory; the spec's `--profile smoke` load error, rendered.
fn load_error(bytes: &[u8], sets: &[&str]) -> (String, PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let spec = std::fs::read_to_string(repo("specs/minigolf.toml"))
        .unwrap()
        .replacen("kind = \"minigolf\"", "model = \"m.toml\"", 1);
    let spec_path = dir.path().join("minigolf.toml");
    std::fs::write(&spec_path, spec).unwrap();
    std::fs::write(dir.path().join("m.toml"), bytes).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let err = match load(&spec_path, Some("smoke"), &sets) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    (err, dir.path().join("m.toml"), dir)
}

/// Asserts the rendering names the model file at `line:col`, shows `shown` with the caret
/// under `caret`, and says `needle`.
fn assert_located(err: &str, model: &Path, line: usize, needle: &str, shown: &str, caret: &str) {
    let head = format!("{}:{line}:", model.display());
    assert!(err.starts_with(&head), "{err}");
    assert!(err.contains(needle), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    let src = lines[2].split_once(" | ").map(|x| x.1).unwrap_or("");
    assert_eq!(src, shown, "{err}");
    let marks = lines[3].split_once(" | ").map(|x| x.1).unwrap_or("");
    let col: usize = lines[0][head.len()..]
        .split(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let start = src.char_indices().nth(col - 1).map(|(i, _)| i).unwrap();
    assert!(
        src[start..].starts_with(caret),
        "caret at {col} of {src:?}: {err}"
    );
    assert_eq!(
        marks.trim_start(),
        "^".repeat(caret.chars().count()),
        "{err}"
    );
    assert_eq!(marks.len() - marks.trim_start().len(), col - 1, "{err}");
}

#[test]
fn model_errors_name_the_model_file_line_and_column_with_a_caret() {
    type Case = (
        &'static str,
        &'static str,
        usize,
        &'static str,
        &'static str,
    );
    let line =
        |text: &str, needle: &str| text.lines().position(|l| l.contains(needle)).unwrap() + 1;
    let cases: [Case; 8] = [
        // (from, to, needle, caret text, the line's marker)
        (
            "\"lip = 2 * hole_size",
            "\"lip = 2 * hole_sise",
            0,
            "unknown name 'hole_sise'",
            "hole_sise",
        ),
        (
            "sqrt(10 / 7",
            "atan2(10 / 7",
            0,
            "'atan2' takes 2 arguments, got 1",
            "atan2(10 / 7 * friction * gravity * distance)",
        ),
        (
            "(1 + eps)",
            "(1 + deceleration)",
            0,
            "'deceleration' is used before it is assigned",
            "deceleration",
        ),
        (
            "\"lip = 2 * hole_size",
            "\"lip = 2 * v_max",
            0,
            "cycle: v_max → lip → v_max",
            "v_max",
        ),
        (
            "\"short = u < v_min\"",
            "\"friction = u < v_min\"",
            0,
            "cannot assign to 'friction', a task parameter",
            "friction",
        ),
        (
            "default = 0.3\n",
            "default = 11\n",
            0,
            "the default 11 is not allowed",
            "11",
        ),
        (
            "low = [1e-5]\n",
            "low = [1e-5, 0]\n",
            0,
            "action.low has 2 entries but action.dim is 1",
            "[1e-5, 0]",
        ),
        (
            "reward = \"if short",
            "reward = \"if u",
            0,
            "expected a truth value, found a number",
            "u",
        ),
    ];
    for (from, to, _, needle, caret) in cases {
        let text = minigolf_with(from, to);
        let (err, model, _dir) = load_error(text.as_bytes(), &[]);
        let first = to.split('\n').next().unwrap();
        let n = line(&text, first.trim_start_matches('"'));
        let shown = text.lines().nth(n - 1).unwrap();
        assert_located(&err, &model, n, needle, shown, caret);
    }
    // An observation may not be assigned; the observation section reads the state.
    let with_obs = minigolf_with(
        "[action]",
        "[[observation]]\nname = \"d\"\nvalue = \"distance / 2\"\nscale = 10\n\n[action]",
    )
    .replacen("\"short = u < v_min\"", "\"d = u\"", 1);
    let (err, model, _dir) = load_error(with_obs.as_bytes(), &[]);
    let n = with_obs
        .lines()
        .position(|l| l.contains("\"d = u\""))
        .unwrap()
        + 1;
    let shown = with_obs.lines().nth(n - 1).unwrap();
    assert_located(
        &err,
        &model,
        n,
        "cannot assign to 'd', an observation",
        shown,
        "d",
    );
}

#[test]
fn a_missing_or_non_utf8_model_file_is_an_error_before_anything_runs() {
    let (err, _, _dir) = load_error(b"", &["env.model=\"missing.toml\""]);
    assert!(err.contains("--set[1]:1:"), "{err}");
    assert!(
        err.contains("cannot read model file") && err.contains("missing.toml"),
        "{err}"
    );
    let mut bytes = minigolf_with("Putt a ball", "Putt a b\u{e4}ll").into_bytes();
    let at = bytes
        .windows(2)
        .position(|w| w == "\u{e4}".as_bytes())
        .unwrap();
    bytes[at] = 0xff;
    let (err, model, _dir) = load_error(&bytes, &[]);
    assert!(err.starts_with(&format!("{}:", model.display())), "{err}");
    assert!(err.contains("invalid UTF-8 (byte 0xff)"), "{err}");
    assert!(err.contains("a model file is UTF-8 text"), "{err}");
}

#[test]
fn the_spec_is_checked_against_the_models_parameters_and_name() {
    let text = minigolf_with("name = \"friction\"", "name = \"rolling\"")
        .replace("* friction *", "* rolling *");
    let (err, _, dir) = load_error(text.as_bytes(), &[]);
    let spec = dir.path().join("minigolf.toml");
    assert!(err.starts_with(&format!("{}:", spec.display())), "{err}");
    assert!(
        err.contains("unknown task parameter `friction` for `minigolf`"),
        "{err}"
    );
    let text = minigolf_with("allowed = [\"[0, 10]\"]", "allowed = [\"[0, 0.2]\"]").replacen(
        "default = 0.3\n",
        "default = 0.1\n",
        1,
    );
    let (err, _, _dir) = load_error(text.as_bytes(), &["env.task.noise_scale=0.3"]);
    assert!(
        err.contains("noise_scale") && err.contains("found 0.3"),
        "{err}"
    );
    let text = minigolf_with("name = \"minigolf\"", "name = \"golf\"");
    let (err, _, _dir) = load_error(text.as_bytes(), &["env.kind=\"minigolf\""]);
    assert!(
        err.contains("the model's name is `golf`, but `env.kind` is `minigolf`"),
        "{err}"
    );
}

#[test]
fn hostile_models_get_a_clear_error_in_bounded_time() {
    // 100 000 constants in under 1 MiB: `x` and four base-36 digits each.
    let b36 = |i: usize| -> String {
        let d = b"0123456789abcdefghijklmnopqrstuvwxyz";
        (0..4)
            .rev()
            .map(|k| d[i / 36usize.pow(k) % 36] as char)
            .collect()
    };
    let names: Vec<String> = (0..100_000)
        .map(|i| format!("\"x{}=1\",", b36(i)))
        .collect();
    let many = minigolf_with("constants = [", &format!("constants = [{}", names.join("")));
    let deep = minigolf_with(
        "\"u = a * putter_length * (1 + eps)\"",
        &format!("\"u = {}a{}\"", "(".repeat(10_000), ")".repeat(10_000)),
    );
    let mut huge = minigolf_with("", "");
    huge.push_str(&format!("# {}\n", "x".repeat(10 << 20)));
    let nested_toml = format!("x = {}1{}\n", "[".repeat(10_000), "]".repeat(10_000));
    let cases: [(&str, &str); 4] = [
        (&many, "names; at most 1000"),
        (&deep, "nested more than 200 deep"),
        (&huge, "larger than 1048576 bytes"),
        (&nested_toml, "m.toml:1:"),
    ];
    for (text, needle) in cases {
        let started = Instant::now();
        let (err, _, _dir) = load_error(text.as_bytes(), &[]);
        assert!(
            err.contains(needle),
            "{needle}: {}",
            &err[..err.len().min(400)]
        );
        assert!(err.len() < 2000, "a bounded message: {} bytes", err.len());
        assert!(started.elapsed() < Duration::from_secs(10), "{needle}");
    }
}
