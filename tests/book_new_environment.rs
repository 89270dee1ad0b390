//! The book's "Write your own environment" chapter walks through `specs/envs/pendulum.toml`
//! line by line: its `toml` code blocks, put together in order, are the file byte for byte,
//! so the chapter cannot drift from the model it explains (blocks marked `toml,spec` are
//! spec excerpts, checked to be lines of `specs/pendulum.toml`).

use std::path::Path;

fn read(rel: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).unwrap()
}

/// The code blocks of a Markdown page whose info string is exactly `info`.
fn blocks(page: &str, info: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current: Option<String> = None;
    for line in page.split_inclusive('\n') {
        let bare = line.trim_end();
        match &mut current {
            None if bare == format!("```{info}") => current = Some(String::new()),
            None => {}
            Some(_) if bare == "```" => out.push(current.take().unwrap()),
            Some(text) => text.push_str(line),
        }
    }
    assert!(current.is_none(), "an unclosed code block");
    out
}

#[test]
fn the_chapters_model_blocks_are_the_pendulum_model_file() {
    let page = read("book/src/new-environment.md");
    let model = read("specs/envs/pendulum.toml");
    let shown = blocks(&page, "toml").concat();
    assert!(!shown.is_empty());
    if shown != model {
        let at = shown
            .lines()
            .zip(model.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(shown.lines().count().min(model.lines().count()));
        panic!(
            "book/src/new-environment.md's toml blocks differ from specs/envs/pendulum.toml at \
             line {}: {:?} vs {:?}",
            at + 1,
            shown.lines().nth(at),
            model.lines().nth(at)
        );
    }
}

#[test]
fn the_chapters_spec_excerpt_is_in_the_pendulum_spec() {
    let page = read("book/src/new-environment.md");
    let spec = read("specs/pendulum.toml");
    let excerpts = blocks(&page, "toml,spec");
    assert!(!excerpts.is_empty());
    for line in excerpts.concat().lines().filter(|l| !l.is_empty()) {
        assert!(
            spec.lines().any(|l| l == line),
            "the chapter shows `{line}`, which specs/pendulum.toml does not hold"
        );
    }
}
