//! The mismatch report a reviewer reads: per CSV file the first differing rows with their
//! identifying cells and each differing cell side by side with its change; per text file the
//! first lines of a line diff.

use std::fmt::Write as _;

use super::{Comparison, CsvDiff, FileMismatch, LineDiff, Mismatch};

impl Comparison {
    /// A readable report of every mismatch (empty string when everything matches).
    pub fn render(&self) -> String {
        let mut out = String::new();
        for m in &self.mismatches {
            render_mismatch(&mut out, m);
        }
        if !self.mismatches.is_empty() {
            let _ = writeln!(
                out,
                "{} of {} files differ{}",
                self.mismatches.len(),
                self.files.len(),
                match self.tolerance {
                    Some(t) => format!(" (relative tolerance {t:e})"),
                    None => " (byte-exact comparison)".to_string(),
                }
            );
        }
        out
    }
}

fn fmt_change(x: Option<f64>) -> String {
    match x {
        Some(v) => format!("{v:+.3e}"),
        None => "-".to_string(),
    }
}

fn render_mismatch(out: &mut String, m: &FileMismatch) {
    let f = &m.file;
    match &m.kind {
        Mismatch::MissingActual => {
            let _ = writeln!(out, "{f}: golden file not produced by the run");
        }
        Mismatch::MissingGolden => {
            let _ = writeln!(out, "{f}: produced by the run but has no golden file (new)");
        }
        Mismatch::Stale => {
            let _ = writeln!(
                out,
                "{f}: golden file that this comparison does not expect (stale)"
            );
        }
        Mismatch::Csv(d) => render_csv(out, f, d),
        Mismatch::Text(d) if d.differing_lines == 0 && d.lines.is_empty() => {
            // Bytes differ but no line does (encoding, line endings): the note says how.
            let note = d.note.as_deref().unwrap_or("the bytes differ");
            let _ = writeln!(out, "{f}: {note}");
        }
        Mismatch::Text(d) => {
            let _ = writeln!(
                out,
                "{f}: {} lines differ (golden {} lines, actual {} lines)",
                d.differing_lines, d.golden_lines, d.actual_lines
            );
            if let Some(note) = &d.note {
                let _ = writeln!(out, "  note: {note}");
            }
            for l in &d.lines {
                match l {
                    LineDiff::Removed { line, text } => {
                        let _ = writeln!(out, "  - golden {line:>5} | {text}");
                    }
                    LineDiff::Added { line, text } => {
                        let _ = writeln!(out, "  + actual {line:>5} | {text}");
                    }
                }
            }
            if d.differing_lines > d.lines.len() {
                let _ = writeln!(out, "  … {} more", d.differing_lines - d.lines.len());
            }
        }
    }
}

fn render_csv(out: &mut String, f: &str, d: &CsvDiff) {
    let _ = writeln!(
        out,
        "{f}: {} of {} rows differ (golden {} rows, actual {} rows)",
        d.differing_rows,
        d.golden_rows.max(d.actual_rows),
        d.golden_rows,
        d.actual_rows
    );
    if let Some(note) = &d.note {
        let _ = writeln!(out, "  note: {note}");
    }
    if let Some((g, a)) = &d.header {
        let _ = writeln!(out, "  header golden: {}", g.join(","));
        let _ = writeln!(out, "  header actual: {}", a.join(","));
    }
    for r in &d.rows {
        let line = |l: Option<usize>| l.map_or("absent".to_string(), |l| format!("line {l}"));
        let ctx: Vec<String> = r.context.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let _ = writeln!(
            out,
            "  row {} (golden {}, actual {}){}{}",
            r.row,
            line(r.golden_line),
            line(r.actual_line),
            if ctx.is_empty() { "" } else { ": " },
            ctx.join(", ")
        );
        // Side by side: one line per differing cell, columns padded to align.
        let mut grid = vec![[
            "column".to_string(),
            "golden".to_string(),
            "actual".to_string(),
            "abs change".to_string(),
            "rel change".to_string(),
        ]];
        for c in &r.cells {
            grid.push([
                c.column.clone(),
                c.golden.clone().unwrap_or_else(|| "(absent)".into()),
                c.actual.clone().unwrap_or_else(|| "(absent)".into()),
                fmt_change(c.abs_change),
                fmt_change(c.rel_change),
            ]);
        }
        let mut width = [0usize; 5];
        for row in &grid {
            for (k, cell) in row.iter().enumerate() {
                width[k] = width[k].max(cell.chars().count());
            }
        }
        for row in &grid {
            let mut s = String::from("    ");
            for (k, cell) in row.iter().enumerate() {
                s.push_str(cell);
                if k + 1 < row.len() {
                    s.push_str(&" ".repeat(width[k] - cell.chars().count() + 2));
                }
            }
            let _ = writeln!(out, "{}", s.trim_end());
        }
    }
    if d.differing_rows > d.rows.len() {
        let _ = writeln!(
            out,
            "  … {} more differing rows",
            d.differing_rows - d.rows.len()
        );
    }
}
