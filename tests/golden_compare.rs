//! Golden comparison and bless: exact by default, readable diffs, deterministic listing.

use std::fs;
use std::path::Path;

use trmeta::golden::{bless, compare_dirs, digest_file, list_files, write_digest, Mismatch};

const CURVES: &str = "\
environment,architecture,method,step,runs,return_mean,return_ci
minigolf,linear,meta,0,10,-12.5,1.25
minigolf,linear,meta,1,10,-11.75,1.5
minigolf,linear,fixed:0.01,0,10,-13.0,2.0
minigolf,linear,fixed:0.01,1,10,-12.0,2.5
";

const SUMMARY: &str = "\
# minigolf / smoke

| method | final return |
| --- | ---: |
| meta | -11.75 ± 1.5 |
| fixed:0.01 | -12.0 ± 2.5 |
";

fn write(dir: &Path, name: &str, text: &str) {
    let p = dir.join(name);
    fs::create_dir_all(p.parent().unwrap()).unwrap();
    fs::write(p, text).unwrap();
}

fn pair() -> (tempfile::TempDir, tempfile::TempDir) {
    let g = tempfile::tempdir().unwrap();
    let a = tempfile::tempdir().unwrap();
    for d in [g.path(), a.path()] {
        write(d, "curves.csv", CURVES);
        write(d, "summary.md", SUMMARY);
    }
    (g, a)
}

#[test]
fn identical_directories_match() {
    let (g, a) = pair();
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    assert!(c.is_match(), "{}", c.render());
    assert_eq!(c.files, vec!["curves.csv", "summary.md"]);
    assert_eq!(c.render(), "");
}

#[test]
fn perturbed_csv_cell_names_file_row_column_and_changes() {
    let (g, a) = pair();
    write(
        a.path(),
        "curves.csv",
        &CURVES.replace("meta,1,10,-11.75,1.5", "meta,1,10,-11.5,1.5"),
    );
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    assert!(!c.is_match());
    assert_eq!(c.mismatches.len(), 1);
    let m = &c.mismatches[0];
    assert_eq!(m.file, "curves.csv");
    let Mismatch::Csv(d) = &m.kind else {
        panic!("expected a CSV diff, got {:?}", m.kind)
    };
    assert_eq!(d.differing_rows, 1);
    assert_eq!(d.rows[0].row, 2);
    assert_eq!(d.rows[0].golden_line, Some(3));
    let cell = &d.rows[0].cells[0];
    assert_eq!(cell.column, "return_mean");
    assert_eq!(cell.golden.as_deref(), Some("-11.75"));
    assert_eq!(cell.actual.as_deref(), Some("-11.5"));
    assert_eq!(cell.abs_change, Some(0.25));
    assert_eq!(cell.rel_change, Some(0.25 / 11.75));
    // The identifying cells of the row are shown, floats are not.
    assert!(d.rows[0]
        .context
        .contains(&("method".to_string(), "meta".to_string())));
    assert!(d.rows[0]
        .context
        .contains(&("step".to_string(), "1".to_string())));
    assert!(!d.rows[0].context.iter().any(|(k, _)| k == "return_ci"));

    let text = c.render();
    assert!(text.contains("curves.csv: 1 of 4 rows differ"), "{text}");
    assert!(
        text.contains("row 2 (golden line 3, actual line 3)"),
        "{text}"
    );
    assert!(text.contains("method=meta"), "{text}");
    assert!(text.contains("return_mean"), "{text}");
    assert!(text.contains("+2.500e-1"), "abs change shown: {text}");
    assert!(text.contains("+2.128e-2"), "rel change shown: {text}");
}

#[test]
fn many_differing_rows_are_counted_and_the_first_ten_shown() {
    let g = tempfile::tempdir().unwrap();
    let a = tempfile::tempdir().unwrap();
    let mut gold = String::from("step,x\n");
    let mut act = String::from("step,x\n");
    for i in 0..25 {
        gold.push_str(&format!("{i},1.5\n"));
        act.push_str(&format!(
            "{i},{}\n",
            if i % 2 == 0 { "1.5" } else { "1.625" }
        ));
    }
    act.push_str("25,9.0\n");
    write(g.path(), "t.csv", &gold);
    write(a.path(), "t.csv", &act);
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    let Mismatch::Csv(d) = &c.mismatches[0].kind else {
        panic!()
    };
    assert_eq!(d.differing_rows, 13); // 12 odd rows + 1 extra row
    assert_eq!(d.rows.len(), 10);
    assert_eq!((d.golden_rows, d.actual_rows), (25, 26));
    assert!(c.render().contains("3 more differing rows"));
}

#[test]
fn extra_row_and_changed_header_are_reported() {
    let (g, a) = pair();
    let changed =
        CURVES.replace("return_ci", "return_hw") + "minigolf,linear,random,0,10,-14.0,3.0\n";
    write(a.path(), "curves.csv", &changed);
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    let Mismatch::Csv(d) = &c.mismatches[0].kind else {
        panic!()
    };
    assert!(d.header.is_some());
    assert_eq!(d.differing_rows, 1);
    assert_eq!(d.rows[0].golden_line, None);
    let text = c.render();
    assert!(
        text.contains("header golden:") && text.contains("(absent)"),
        "{text}"
    );
}

#[test]
fn missing_and_extra_files_are_mismatches() {
    let (g, a) = pair();
    fs::remove_file(a.path().join("summary.md")).unwrap();
    write(a.path(), "claims.md", "all hold\n");
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    let kinds: Vec<(&str, &Mismatch)> = c
        .mismatches
        .iter()
        .map(|m| (m.file.as_str(), &m.kind))
        .collect();
    assert_eq!(
        kinds,
        vec![
            ("claims.md", &Mismatch::MissingGolden),
            ("summary.md", &Mismatch::MissingActual)
        ]
    );
    let text = c.render();
    assert!(text.contains("summary.md: golden file not produced by the run"));
    assert!(text.contains("claims.md: produced by the run but has no golden file"));
}

#[test]
fn file_list_limits_the_comparison_and_flags_stale_golden_files() {
    let (g, a) = pair();
    write(a.path(), "runs.csv", "not compared\n");
    write(g.path(), "old.csv", "a\n1\n");
    let c = compare_dirs(
        g.path(),
        a.path(),
        Some(&["summary.md", "curves.csv"]),
        None,
    )
    .unwrap();
    assert_eq!(c.mismatches.len(), 1);
    assert_eq!(c.mismatches[0].file, "old.csv");
    assert_eq!(c.mismatches[0].kind, Mismatch::Stale);
    let c = compare_dirs(
        g.path(),
        a.path(),
        Some(&["curves.csv", "claims.md", "summary.md"]),
        None,
    )
    .unwrap();
    assert!(c
        .mismatches
        .iter()
        .any(|m| m.file == "claims.md" && m.kind == Mismatch::MissingActual));
}

#[test]
fn markdown_change_gives_a_line_diff() {
    let (g, a) = pair();
    write(
        a.path(),
        "summary.md",
        &SUMMARY.replace("| meta | -11.75 ± 1.5 |", "| meta | -11.5 ± 1.5 |"),
    );
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    let Mismatch::Text(d) = &c.mismatches[0].kind else {
        panic!()
    };
    assert_eq!(d.differing_lines, 2);
    let text = c.render();
    assert!(text.contains("summary.md: 2 lines differ"), "{text}");
    assert!(
        text.contains("- golden     5 | | meta | -11.75 ± 1.5 |"),
        "{text}"
    );
    assert!(
        text.contains("+ actual     5 | | meta | -11.5 ± 1.5 |"),
        "{text}"
    );
    let minus = text.find("- golden").unwrap();
    let plus = text.find("+ actual").unwrap();
    assert!(minus < plus, "removed line first");
}

#[test]
fn tolerance_accepts_1e_12_relative_and_rejects_1e_3() {
    let (g, a) = pair();
    let tiny = -11.75 * (1.0 + 1e-12);
    let big = -11.75 * (1.0 + 1e-3);
    for (value, accepted) in [(tiny, true), (big, false)] {
        let csv = CURVES.replace("-11.75", &trmeta::report::fmt_f64(value));
        write(a.path(), "curves.csv", &csv);
        let md = SUMMARY.replace("-11.75", &trmeta::report::fmt_f64(value));
        write(a.path(), "summary.md", &md);
        // Exact comparison always rejects.
        assert!(!compare_dirs(g.path(), a.path(), None, None)
            .unwrap()
            .is_match());
        let c = compare_dirs(g.path(), a.path(), None, Some(1e-9)).unwrap();
        assert_eq!(c.is_match(), accepted, "{value}: {}", c.render());
        if !accepted {
            assert_eq!(c.mismatches.len(), 2, "CSV and Markdown both flagged");
        }
    }
    assert!(compare_dirs(g.path(), a.path(), None, Some(f64::NAN)).is_err());
}

#[test]
fn same_cells_different_bytes_is_a_mismatch_when_exact() {
    let (g, a) = pair();
    write(a.path(), "curves.csv", &CURVES.replace('\n', "\r\n"));
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    let Mismatch::Text(d) = &c.mismatches[0].kind else {
        panic!("{:?}", c.mismatches[0].kind)
    };
    assert_eq!(d.differing_lines, 0);
    assert!(
        d.note
            .as_deref()
            .is_some_and(|n| n.contains("line endings")),
        "{d:?}"
    );
    assert!(compare_dirs(g.path(), a.path(), None, Some(0.0))
        .unwrap()
        .is_match());
}

#[test]
fn bless_then_compare_matches_and_reports_what_changed() {
    let (g, a) = pair();
    write(
        a.path(),
        "curves.csv",
        &CURVES.replace("fixed:0.01,1,10,-12.0", "fixed:0.01,1,10,-12.5"),
    );
    write(a.path(), "sub/extra.md", "new\n");
    write(g.path(), "stale.md", "old\n");
    let changed = bless(g.path(), a.path(), None, |_| true).unwrap();
    assert!(
        changed.contains("curves.csv: 1 of 4 rows differ"),
        "{changed}"
    );
    assert!(changed.contains("sub/extra.md"), "{changed}");
    assert!(changed.contains("stale.md"), "{changed}");
    assert!(!g.path().join("stale.md").exists());
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    assert!(c.is_match(), "{}", c.render());
    assert_eq!(
        bless(g.path(), a.path(), None, |_| true).unwrap(),
        "unchanged"
    );
}

#[test]
fn bless_never_removes_a_file_it_does_not_own() {
    let (g, a) = pair();
    write(g.path(), "notes.txt", "the user's\n");
    write(g.path(), "stale.md", "old\n");
    bless(g.path(), a.path(), None, |f| f == "stale.md").unwrap();
    assert!(
        !g.path().join("stale.md").exists(),
        "an owned stale file goes"
    );
    assert_eq!(
        std::fs::read_to_string(g.path().join("notes.txt")).unwrap(),
        "the user's\n",
        "a file bless did not write stays"
    );
}

#[test]
fn bless_with_a_file_list_copies_only_those_and_refuses_missing_ones() {
    let (g, a) = pair();
    write(a.path(), "runs.csv", "kept out of golden\n");
    let out = bless(
        g.path(),
        a.path(),
        Some(&["curves.csv", "summary.md"]),
        |_| true,
    )
    .unwrap();
    assert_eq!(out, "unchanged");
    assert!(!g.path().join("runs.csv").exists());
    let before = list_files(g.path()).unwrap();
    let err = bless(
        g.path(),
        a.path(),
        Some(&["curves.csv", "claims.md"]),
        |_| true,
    )
    .unwrap_err();
    assert!(err.to_string().contains("claims.md"), "{err}");
    assert_eq!(list_files(g.path()).unwrap(), before, "nothing written");
}

#[test]
fn listing_is_sorted_recursive_and_skips_temporary_files() {
    let d = tempfile::tempdir().unwrap();
    for name in [
        "zeta.csv",
        "alpha.md",
        "figures/b.svg",
        "figures/a.svg",
        ".tmp-abc",
    ] {
        write(d.path(), name, "x");
    }
    assert_eq!(
        list_files(d.path()).unwrap(),
        vec!["alpha.md", "figures/a.svg", "figures/b.svg", "zeta.csv"]
    );
    assert!(list_files(&d.path().join("absent")).unwrap().is_empty());
}

#[test]
fn digest_is_sha256_and_written_in_sha256sum_format() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "dataset.csv", "abc");
    // FIPS 180-2 B.1.
    let hex = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
    assert_eq!(digest_file(&d.path().join("dataset.csv")).unwrap(), hex);
    let dst = d.path().join("golden/dataset.csv.sha256");
    write_digest(&d.path().join("dataset.csv"), &dst).unwrap();
    assert_eq!(
        fs::read_to_string(dst).unwrap(),
        format!("{hex}  dataset.csv\n")
    );
    assert!(digest_file(&d.path().join("absent.csv")).is_err());
}

#[test]
fn golden_view_copies_tables_and_digests_the_dataset() {
    let results = tempfile::tempdir().unwrap();
    let view = tempfile::tempdir().unwrap();
    let golden = tempfile::tempdir().unwrap();
    write(results.path(), "curves.csv", CURVES);
    write(results.path(), "dataset.csv", "abc");
    write(results.path(), "manifest.json", "{}");
    let files = trmeta::golden::golden_view(
        results.path(),
        view.path(),
        &["curves.csv", "claims.md"],
        &["dataset.csv"],
    )
    .unwrap();
    assert_eq!(files, vec!["claims.md", "curves.csv", "dataset.csv.sha256"]);
    assert_eq!(
        list_files(view.path()).unwrap(),
        vec!["curves.csv", "dataset.csv.sha256"]
    );
    let names: Vec<&str> = files.iter().map(String::as_str).collect();
    let c = compare_dirs(golden.path(), view.path(), Some(&names), None).unwrap();
    assert!(c
        .mismatches
        .iter()
        .any(|m| m.file == "claims.md" && m.kind == Mismatch::MissingActual));
    // Once blessed (without the missing file), a rerun with the same dataset matches, and a
    // changed dataset moves the digest.
    bless(
        golden.path(),
        view.path(),
        Some(&["curves.csv", "dataset.csv.sha256"]),
        |_| true,
    )
    .unwrap();
    let ok = ["curves.csv", "dataset.csv.sha256"];
    assert!(compare_dirs(golden.path(), view.path(), Some(&ok), None)
        .unwrap()
        .is_match());
    write(results.path(), "dataset.csv", "abd");
    trmeta::golden::golden_view(
        results.path(),
        view.path(),
        &["curves.csv"],
        &["dataset.csv"],
    )
    .unwrap();
    let c = compare_dirs(golden.path(), view.path(), Some(&ok), None).unwrap();
    assert_eq!(c.mismatches.len(), 1);
    assert!(
        c.render().contains("dataset.csv.sha256: 2 lines differ"),
        "{}",
        c.render()
    );
}

#[test]
fn line_endings_byte_order_marks_and_encodings_are_named_not_counted_as_rows() {
    let (g, a) = pair();
    // Golden converted to CRLF (git core.autocrlf, a Windows editor).
    write(g.path(), "curves.csv", &CURVES.replace('\n', "\r\n"));
    // Golden summary saved with a byte-order mark.
    write(g.path(), "summary.md", &format!("\u{feff}{SUMMARY}"));
    let c = compare_dirs(g.path(), a.path(), None, None).unwrap();
    assert!(!c.is_match());
    let r = c.render();
    assert!(
        r.contains("curves.csv: no value differs, only the line endings (golden has CRLF, the run writes LF)"),
        "{r}"
    );
    assert!(
        r.contains("summary.md: no value differs, only a byte-order mark"),
        "{r}"
    );
    assert!(
        !r.contains("0 rows differ") && !r.contains("0 lines differ"),
        "{r}"
    );
    // A golden file that is not UTF-8 says where.
    fs::write(g.path().join("summary.md"), b"# caf\xe9\n").unwrap();
    let r = compare_dirs(g.path(), a.path(), None, None)
        .unwrap()
        .render();
    assert!(
        r.contains("the golden file is not UTF-8 (byte 0xe9 on line 1)"),
        "{r}"
    );
}
