//! `trmeta check` and `trmeta bless` as processes: a just-blessed golden directory checks
//! clean, a perturbed number is a mismatch naming the file, row and column, and a missing
//! golden directory is a mismatch that says how to create it.

mod cli_common;

use std::fs;

use cli_common::*;

#[test]
fn check_passes_after_bless_and_names_file_row_and_column_of_a_perturbed_number() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let check = ["check", s.as_str(), "--profile", "smoke", "--quiet"];

    let out = run_in(dir.path(), &check);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no golden files"), "{}", stderr(&out));
    assert!(stderr(&out).contains("trmeta bless"), "{}", stderr(&out));

    let out = ok_in(
        dir.path(),
        &["bless", s.as_str(), "--profile", "smoke", "--quiet"],
    );
    assert!(
        stdout(&out).contains("blessed 11 files"),
        "{}",
        stdout(&out)
    );
    let golden = dir.path().join("golden/minigolf/smoke");
    let mut names: Vec<String> = fs::read_dir(&golden)
        .expect("golden dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "aggregates.csv",
            "claims.md",
            "curves.csv",
            "dataset.csv.sha256",
            "figures.csv",
            "importance.csv",
            "pooled.csv",
            "replicates.csv",
            "scores.csv",
            "summary.md",
            "validation.csv"
        ]
    );

    let out = ok_in(dir.path(), &check);
    assert!(
        stdout(&out).starts_with("ok: 11 files match"),
        "{}",
        stdout(&out)
    );

    // Perturb the return_mean of the second data row (line 3) of curves.csv.
    let curves = golden.join("curves.csv");
    let text = fs::read_to_string(&curves).expect("curves");
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let col = header
        .iter()
        .position(|c| *c == "return_mean")
        .expect("return_mean column");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    let v: f64 = cells[col].parse().expect("a number");
    cells[col] = format!("{}", v + 1.0);
    lines[2] = cells.join(",");
    fs::write(&curves, lines.join("\n") + "\n").expect("write");

    let out = run_in(dir.path(), &check);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let diff = stdout(&out);
    assert!(diff.contains("curves.csv"), "{diff}");
    assert!(diff.contains("row 2"), "{diff}");
    assert!(diff.contains("golden line 3"), "{diff}");
    assert!(diff.contains("return_mean"), "{diff}");
    assert!(diff.contains("1 of 11 files differ"), "{diff}");

    // A tolerance wide enough accepts the perturbation.
    ok_in(dir.path(), &[&check[..], &["--tolerance", "1.0"]].concat());

    // Bless shows what changed and restores the golden file.
    let out = ok_in(
        dir.path(),
        &["bless", s.as_str(), "--profile", "smoke", "--quiet"],
    );
    assert!(stdout(&out).contains("return_mean"), "{}", stdout(&out));
    ok_in(dir.path(), &check);
}
