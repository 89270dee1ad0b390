//! Comparison of a golden directory with a run's: which files to compare, then byte-exact or
//! tolerant comparison of each file, as CSV cells or as text lines.

use std::fs;
use std::io;
use std::path::Path;

use super::{
    CellDiff, Comparison, CsvDiff, FileMismatch, LineDiff, Mismatch, RowDiff, TextDiff, SHOWN,
};
use crate::report::table::parse_csv;

/// Relative paths (with `/`) of the regular files under `dir`, recursively, sorted.
/// A missing directory has no files. Temporary files of
/// [`write_atomic`](crate::store::write_atomic) are skipped.
pub fn list_files(dir: &Path) -> io::Result<Vec<String>> {
    let mut out = Vec::new();
    if !dir.exists() {
        return Ok(out);
    }
    walk(dir, "", &mut out)?;
    out.sort();
    Ok(out)
}

fn walk(dir: &Path, prefix: &str, out: &mut Vec<String>) -> io::Result<()> {
    let entries = fs::read_dir(dir).map_err(|e| with_path(e, "list", dir))?;
    for entry in entries {
        let entry = entry.map_err(|e| with_path(e, "list", dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with(".tmp-") {
            continue;
        }
        let path = entry.path();
        let rel = if prefix.is_empty() {
            name
        } else {
            format!("{prefix}/{name}")
        };
        let meta = fs::metadata(&path).map_err(|e| with_path(e, "inspect", &path))?;
        if meta.is_dir() {
            walk(&path, &rel, out)?;
        } else if meta.is_file() {
            out.push(rel);
        }
    }
    Ok(())
}

pub(super) fn with_path(e: io::Error, op: &str, path: &Path) -> io::Error {
    io::Error::new(e.kind(), format!("cannot {op} {}: {e}", path.display()))
}

pub(super) fn read(path: &Path) -> io::Result<Vec<u8>> {
    fs::read(path).map_err(|e| with_path(e, "read", path))
}

/// Compares the golden files under `golden` with the run's files under `actual`.
///
/// With `files = Some(list)`, exactly those relative paths are expected: each must exist on
/// both sides, golden files outside the list are [`Mismatch::Stale`], and other files of the
/// run (the full dataset, the manifest) are ignored. With `None`, every file on either side
/// is compared. `tolerance = Some(rel)` accepts numeric differences up to `rel` relative.
pub fn compare_dirs(
    golden: &Path,
    actual: &Path,
    files: Option<&[&str]>,
    tolerance: Option<f64>,
) -> io::Result<Comparison> {
    if let Some(t) = tolerance {
        if !(t >= 0.0 && t.is_finite()) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("tolerance {t} must be a finite number ≥ 0"),
            ));
        }
    }
    let golden_files = list_files(golden)?;
    let actual_files = list_files(actual)?;
    let (expected, stale): (Vec<String>, Vec<String>) = match files {
        Some(list) => {
            let mut e: Vec<String> = list.iter().map(|s| s.to_string()).collect();
            e.sort();
            e.dedup();
            let s = golden_files
                .iter()
                .filter(|g| !e.contains(g))
                .cloned()
                .collect();
            (e, s)
        }
        None => {
            let mut e: Vec<String> = golden_files.iter().chain(&actual_files).cloned().collect();
            e.sort();
            e.dedup();
            (e, Vec::new())
        }
    };
    let mut all: Vec<String> = expected.iter().chain(&stale).cloned().collect();
    all.sort();
    let mut mismatches = Vec::new();
    for file in &all {
        let kind = if stale.contains(file) {
            Some(Mismatch::Stale)
        } else {
            let in_golden = golden_files.contains(file);
            let in_actual = actual_files.contains(file);
            match (in_golden, in_actual) {
                // Listed but absent on both sides: the run's failure to produce it comes first.
                (_, false) => Some(Mismatch::MissingActual),
                (false, true) => Some(Mismatch::MissingGolden),
                (true, true) => {
                    let g = read(&golden.join(file))?;
                    let a = read(&actual.join(file))?;
                    compare_bytes(file, &g, &a, tolerance)
                }
            }
        };
        if let Some(kind) = kind {
            mismatches.push(FileMismatch {
                file: file.clone(),
                kind,
            });
        }
    }
    Ok(Comparison {
        files: all,
        mismatches,
        tolerance,
    })
}

/// Compares one file's golden and actual bytes; `None` when they match.
pub fn compare_bytes(
    file: &str,
    golden: &[u8],
    actual: &[u8],
    tolerance: Option<f64>,
) -> Option<Mismatch> {
    if golden == actual {
        return None;
    }
    let note_only = |note: String| {
        Some(Mismatch::Text(TextDiff {
            golden_lines: golden.split(|b| *b == b'\n').count(),
            actual_lines: actual.split(|b| *b == b'\n').count(),
            differing_lines: 0,
            lines: Vec::new(),
            note: Some(note),
        }))
    };
    let (g, a) = match (std::str::from_utf8(golden), std::str::from_utf8(actual)) {
        (Ok(g), Ok(a)) => (g, a),
        (g, a) => {
            let side = |name: &str, bytes: &[u8], r: Result<&str, std::str::Utf8Error>| match r {
                Ok(_) => None,
                Err(e) => {
                    let at = e.valid_up_to();
                    let line = bytes[..at].iter().filter(|b| **b == b'\n').count() + 1;
                    Some(format!(
                        "the {name} file is not UTF-8 (byte 0x{:02x} on line {line})",
                        bytes[at]
                    ))
                }
            };
            let notes: Vec<String> = [side("golden", golden, g), side("actual", actual, a)]
                .into_iter()
                .flatten()
                .collect();
            return note_only(notes.join("; "));
        }
    };
    // Differences a row diff would not show: line endings and a byte-order mark (exact
    // comparisons only; with a tolerance, the values decide).
    let normal = |t: &str| t.trim_start_matches('\u{feff}').replace("\r\n", "\n");
    if tolerance.is_none() && normal(g) == normal(a) {
        let mut what = Vec::new();
        if g.starts_with('\u{feff}') != a.starts_with('\u{feff}') {
            what.push("a byte-order mark at the start of one file");
        }
        if g.contains("\r\n") != a.contains("\r\n") {
            what.push(if g.contains("\r\n") {
                "the line endings (golden has CRLF, the run writes LF)"
            } else {
                "the line endings (the run writes CRLF, golden has LF)"
            });
        }
        if what.is_empty() {
            what.push("the line endings (a mix of CRLF and LF)");
        }
        return note_only(format!(
            "no value differs, only {}: was the golden file converted by an editor or by git (core.autocrlf)?",
            what.join(" and ")
        ));
    }
    if file.ends_with(".csv") {
        if let (Ok(gr), Ok(ar)) = (parse_csv(g), parse_csv(a)) {
            return csv_diff(&gr, &ar, tolerance).map(Mismatch::Csv);
        }
        let mut t = text_diff(g, a, tolerance)?;
        t.note = Some("not parsable as CSV; showing a line diff".to_string());
        return Some(Mismatch::Text(t));
    }
    text_diff(g, a, tolerance).map(Mismatch::Text)
}

fn parse_num(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok()
}

/// Whether two cells (or numeric tokens) are equal: same text, or with a tolerance, two
/// finite numbers within `rel · max(|g|, |a|)`.
fn cells_equal(g: &str, a: &str, tolerance: Option<f64>) -> bool {
    if g == a {
        return true;
    }
    match (tolerance, parse_num(g), parse_num(a)) {
        (Some(rel), Some(x), Some(y)) if x.is_finite() && y.is_finite() => {
            (y - x).abs() <= rel * x.abs().max(y.abs())
        }
        _ => false,
    }
}

/// Looks like a float (not an integer index or a name), so it is not row context.
fn is_float_text(s: &str) -> bool {
    parse_num(s).is_some() && s.contains(['.', 'e', 'E', 'N', 'n'])
}

fn csv_diff(
    golden: &[crate::report::table::Record],
    actual: &[crate::report::table::Record],
    tolerance: Option<f64>,
) -> Option<CsvDiff> {
    let empty = Vec::new();
    let gh = golden.first().map(|r| &r.fields).unwrap_or(&empty);
    let ah = actual.first().map(|r| &r.fields).unwrap_or(&empty);
    let header = (gh != ah).then(|| (gh.clone(), ah.clone()));
    let column_name = |j: usize| -> String {
        gh.get(j)
            .or_else(|| ah.get(j))
            .cloned()
            .unwrap_or_else(|| format!("#{}", j + 1))
    };
    let g_rows = golden.get(1..).unwrap_or(&[]);
    let a_rows = actual.get(1..).unwrap_or(&[]);
    let mut differing = 0usize;
    let mut rows = Vec::new();
    for i in 0..g_rows.len().max(a_rows.len()) {
        let g = g_rows.get(i);
        let a = a_rows.get(i);
        let gf = g.map(|r| r.fields.as_slice()).unwrap_or(&[]);
        let af = a.map(|r| r.fields.as_slice()).unwrap_or(&[]);
        let ncol = gf.len().max(af.len());
        let mut cells = Vec::new();
        let mut context = Vec::new();
        for j in 0..ncol {
            let gc = if g.is_some() { gf.get(j) } else { None };
            let ac = if a.is_some() { af.get(j) } else { None };
            match (gc, ac) {
                (Some(x), Some(y)) if cells_equal(x, y, tolerance) => {
                    if !is_float_text(x) && context.len() < 8 {
                        context.push((column_name(j), x.clone()));
                    }
                }
                _ => {
                    let (abs_change, rel_change) =
                        match (gc.and_then(|s| parse_num(s)), ac.and_then(|s| parse_num(s))) {
                            (Some(x), Some(y)) if x.is_finite() && y.is_finite() => {
                                (Some(y - x), (x != 0.0).then(|| (y - x) / x.abs()))
                            }
                            _ => (None, None),
                        };
                    cells.push(CellDiff {
                        column: column_name(j),
                        golden: gc.cloned(),
                        actual: ac.cloned(),
                        abs_change,
                        rel_change,
                    });
                }
            }
        }
        if !cells.is_empty() {
            differing += 1;
            if rows.len() < SHOWN {
                rows.push(RowDiff {
                    row: i + 1,
                    golden_line: g.map(|r| r.line),
                    actual_line: a.map(|r| r.line),
                    context,
                    cells,
                });
            }
        }
    }
    let header_differs = header
        .as_ref()
        .is_some_and(|(g, a)| g.len() != a.len() || g.iter().zip(a).any(|(x, y)| x != y));
    if differing == 0 && !header_differs {
        if tolerance.is_some() {
            return None;
        }
        return Some(CsvDiff {
            golden_rows: g_rows.len(),
            actual_rows: a_rows.len(),
            header: None,
            differing_rows: 0,
            rows,
            note: Some(
                "bytes differ but every cell is equal (quoting, line ends or final newline)"
                    .to_string(),
            ),
        });
    }
    Some(CsvDiff {
        golden_rows: g_rows.len(),
        actual_rows: a_rows.len(),
        header,
        differing_rows: differing,
        rows,
        note: None,
    })
}

/// Splits a line into alternating number-like and other runs, for tolerant text compare.
fn tokens(line: &str) -> Vec<&str> {
    let is_num = |c: char| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E');
    let mut out = Vec::new();
    let mut start = 0;
    let mut kind: Option<bool> = None;
    for (i, c) in line.char_indices() {
        let k = is_num(c);
        if kind.is_some_and(|p| p != k) {
            out.push(&line[start..i]);
            start = i;
        }
        kind = Some(k);
    }
    if start < line.len() {
        out.push(&line[start..]);
    }
    out
}

fn lines_equal(g: &str, a: &str, tolerance: Option<f64>) -> bool {
    if g == a {
        return true;
    }
    if tolerance.is_none() {
        return false;
    }
    let (gt, at) = (tokens(g), tokens(a));
    gt.len() == at.len()
        && gt
            .iter()
            .zip(&at)
            .all(|(x, y)| cells_equal(x, y, tolerance))
}

/// Largest LCS table computed; beyond it the diff aligns lines by position.
const LCS_CELLS: usize = 4_000_000;

fn text_diff(golden: &str, actual: &str, tolerance: Option<f64>) -> Option<TextDiff> {
    let g: Vec<&str> = golden.split('\n').collect();
    let a: Vec<&str> = actual.split('\n').collect();
    let (n, m) = (g.len(), a.len());
    let mut ops: Vec<LineDiff> = Vec::new();
    if (n + 1).saturating_mul(m + 1) <= LCS_CELLS {
        // lcs[i][j] = LCS length of g[i..] and a[j..].
        let w = m + 1;
        let mut lcs = vec![0u32; (n + 1) * w];
        for i in (0..n).rev() {
            for j in (0..m).rev() {
                lcs[i * w + j] = if lines_equal(g[i], a[j], tolerance) {
                    lcs[(i + 1) * w + j + 1] + 1
                } else {
                    lcs[(i + 1) * w + j].max(lcs[i * w + j + 1])
                };
            }
        }
        let (mut i, mut j) = (0, 0);
        while i < n || j < m {
            if i < n && j < m && lines_equal(g[i], a[j], tolerance) {
                i += 1;
                j += 1;
            } else if i < n && (j == m || lcs[(i + 1) * w + j] >= lcs[i * w + j + 1]) {
                // On ties remove first, so a changed line reads as "- old" then "+ new".
                ops.push(LineDiff::Removed {
                    line: i + 1,
                    text: g[i].to_string(),
                });
                i += 1;
            } else {
                ops.push(LineDiff::Added {
                    line: j + 1,
                    text: a[j].to_string(),
                });
                j += 1;
            }
        }
    } else {
        for k in 0..n.max(m) {
            match (g.get(k), a.get(k)) {
                (Some(x), Some(y)) if lines_equal(x, y, tolerance) => {}
                (x, y) => {
                    if let Some(x) = x {
                        ops.push(LineDiff::Removed {
                            line: k + 1,
                            text: x.to_string(),
                        });
                    }
                    if let Some(y) = y {
                        ops.push(LineDiff::Added {
                            line: k + 1,
                            text: y.to_string(),
                        });
                    }
                }
            }
        }
    }
    let mut ordered = ops;
    // Count lines without the final empty piece after a trailing newline.
    let count = |v: &[&str]| v.len() - usize::from(v.last() == Some(&""));
    let differing = ordered.len();
    if differing == 0 {
        return if tolerance.is_some() {
            None
        } else {
            Some(TextDiff {
                golden_lines: count(&g),
                actual_lines: count(&a),
                differing_lines: 0,
                lines: Vec::new(),
                note: Some("bytes differ but no line does (line ends?)".to_string()),
            })
        };
    }
    ordered.truncate(SHOWN);
    Some(TextDiff {
        golden_lines: count(&g),
        actual_lines: count(&a),
        differing_lines: differing,
        lines: ordered,
        note: None,
    })
}
