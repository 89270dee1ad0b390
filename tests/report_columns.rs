//! The column dictionary (`trmeta columns`, the book's "Result tables" page) against the
//! tables a run writes: every header column is documented, every documented column appears,
//! and every cell has its documented type — `int`, `bool` and `text` cells never empty, so
//! pandas gives each column one dtype whatever the data.

mod cli_common;

use std::fs;

use cli_common::*;
use trmeta::report::columns::{lookup, render_markdown, Kind, TABLES};

/// The cells of one CSV line (quoted cells may hold commas; `""` is a quote).
fn cells(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(ch) = chars.next() {
        match ch {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}

fn check_cell(file: &str, column: &str, kind: Kind, v: &str) {
    let ok = match kind {
        Kind::Int => v.parse::<i64>().is_ok(),
        Kind::Bool => v == "true" || v == "false",
        Kind::Text => !v.is_empty(),
        Kind::Float => v.is_empty() || v.parse::<f64>().is_ok(),
    };
    assert!(ok, "{file} `{column}` ({}): bad cell {v:?}", kind.name());
}

#[test]
fn every_table_matches_its_dictionary() {
    let dir = tempfile::tempdir().expect("tempdir");
    let features = trmeta::metafeatures::NAMES;
    // Minigolf (three architectures, schedules) and Elikoeidis' ci (two replicates).
    for (spec_name, profile) in [("minigolf", "ci"), ("elikoeidis", "ci")] {
        let s = spec(spec_name);
        ok_in(dir.path(), &["run", &s, "--profile", profile, "--quiet"]);
        let results = dir.path().join("results").join(spec_name).join(profile);
        for t in TABLES {
            let text = fs::read_to_string(results.join(t.file)).expect(t.file);
            let mut lines = text.lines();
            let header = cells(lines.next().expect("a header"));
            let kinds: Vec<Kind> = header
                .iter()
                .map(|h| {
                    lookup(t.file, h, &features)
                        .unwrap_or_else(|| {
                            panic!("{}: column `{h}` is not in the dictionary", t.file)
                        })
                        .kind
                })
                .collect();
            for col in t.columns {
                assert!(
                    header
                        .iter()
                        .any(|h| lookup(t.file, h, &features).is_some_and(|c| c.name == col.name)),
                    "{}: documented column `{}` not written",
                    t.file,
                    col.name
                );
            }
            let mut rows = 0;
            for line in lines {
                let row = cells(line);
                assert_eq!(row.len(), header.len(), "{}: {line}", t.file);
                for ((h, kind), v) in header.iter().zip(&kinds).zip(&row) {
                    check_cell(t.file, h, *kind, v);
                }
                rows += 1;
            }
            assert!(rows > 0, "{}: no rows", t.file);
        }
    }
}

#[test]
fn the_books_page_is_the_dictionary() {
    let page = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("book/src/columns.md");
    let committed = fs::read_to_string(&page).unwrap_or_default();
    assert!(
        committed == render_markdown(),
        "book/src/columns.md is stale: run `cargo run -- columns --markdown > book/src/columns.md`"
    );
}

#[test]
fn columns_prints_one_table_or_refuses_an_unknown_one() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = ok_in(dir.path(), &["columns", "curves.csv"]);
    let text = stdout(&out);
    assert!(
        text.starts_with("curves.csv: ") && text.contains("lambda_ci"),
        "{text}"
    );
    assert!(!text.contains("runs.csv:"), "{text}");
    let bad = run_in(dir.path(), &["columns", "nope.csv"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("curves.csv, validation.csv"),
        "{}",
        stderr(&bad)
    );
}
