//! Result directories side by side rendered (`trmeta compare`, and every sweep's `compare.csv`
//! / `compare.md`): one row per directory ([`crate::analysis::compare::Entry`], read back by
//! [`super::read::read_entry`]), a column for every spec value that differs between them, and
//! each claim's key numbers; the figures of a comparison from `compare.csv` alone.
//!
//! **Columns.** Per claim number k: its verdict (`claim<k>_verdict`, `holds` or `fails`), the
//! decision of its binding row (`claim<k>_decision`: `holds`, `refuted` or `undecided`; empty
//! from a directory written before decisions), the binding architecture
//! (`claim<k>_architecture`, the one whose interval's lower end clears its bound by the least),
//! meta − baseline there (`claim<k>_diff`), the interval's half-width (`claim<k>_ci`) and the
//! margin lower − bound (`claim<k>_margin`, negative where the claim fails). Cells of a claim a
//! directory does not have are empty.

use crate::analysis::compare::Entry;

use super::fmt::DIGITS;
use super::svg::{LinePlot, Series};
use super::table::{header_and_rows, Cell, Table};

/// The comparison table of `entries`: `point`, then the spec values that differ (`first`
/// paths in that order, then the others in path order), then every claim's key numbers.
pub fn compare_table(entries: &[Entry], first: &[String]) -> Table {
    let mut paths: Vec<String> = Vec::new();
    let all: std::collections::BTreeSet<&String> =
        entries.iter().flat_map(|e| e.spec.keys()).collect();
    let differs = |p: &String| {
        let v0 = entries.first().and_then(|e| e.spec.get(p));
        entries.iter().any(|e| e.spec.get(p) != v0)
    };
    for p in first {
        if !paths.contains(p) && (differs(p) || entries.len() < 2) {
            paths.push(p.clone());
        }
    }
    for p in all {
        if !paths.contains(p) && differs(p) && !first.iter().any(|f| covers(f, p)) {
            paths.push(p.clone());
        }
    }
    let claims: std::collections::BTreeSet<usize> = entries
        .iter()
        .flat_map(|e| e.claims.keys().copied())
        .collect();
    let mut columns: Vec<String> = vec!["point".into()];
    columns.extend(paths.iter().cloned());
    let mut archs: Vec<&str> = Vec::new();
    for h in entries.iter().flat_map(|e| &e.headline) {
        if !archs.contains(&h.architecture.as_str()) {
            archs.push(&h.architecture);
        }
    }
    let schedules = entries
        .iter()
        .flat_map(|e| &e.headline)
        .any(|h| h.vs_best_schedule.0.is_some());
    for a in &archs {
        columns.push(format!("{a}_vs_best_fixed"));
        columns.push(format!("{a}_vs_best_fixed_ci"));
        if schedules {
            columns.push(format!("{a}_vs_best_schedule"));
            columns.push(format!("{a}_vs_best_schedule_ci"));
        }
    }
    for k in &claims {
        for part in [
            "verdict",
            "decision",
            "architecture",
            "diff",
            "ci",
            "margin",
        ] {
            columns.push(format!("claim{k}_{part}"));
        }
    }
    let mut t = Table::new(&columns);
    let opt = |x: Option<f64>| {
        x.map(|v| Cell::Rounded(v, DIGITS))
            .unwrap_or(Cell::Text(String::new()))
    };
    for e in entries {
        let mut row: Vec<Cell> = vec![e.label.as_str().into()];
        for p in &paths {
            row.push(e.spec.get(p).cloned().unwrap_or_default().into());
        }
        for a in &archs {
            let h = e.headline.iter().find(|h| h.architecture == *a);
            let fixed = h.map_or((None, None), |h| h.vs_best_fixed);
            row.push(opt(fixed.0));
            row.push(opt(fixed.1));
            if schedules {
                let sched = h.map_or((None, None), |h| h.vs_best_schedule);
                row.push(opt(sched.0));
                row.push(opt(sched.1));
            }
        }
        for k in &claims {
            match e.claims.get(k) {
                Some(c) => {
                    row.push(if c.holds { "holds" } else { "fails" }.into());
                    row.push(c.decision.as_deref().unwrap_or("").into());
                    row.push(c.architecture.as_str().into());
                    row.push(opt(c.diff));
                    row.push(opt(c.ci));
                    row.push(opt(c.margin));
                }
                None => row.extend((0..6).map(|_| Cell::Text(String::new()))),
            }
        }
        // Every row has the header's width by construction.
        let _ = t.push(row);
    }
    t
}

/// Whether the swept path `axis` is `leaf` or a table above it (sweeping `meta.lambda`
/// moves `meta.lambda.log_uniform`: the axis column says it already).
fn covers(axis: &str, leaf: &str) -> bool {
    leaf == axis || leaf.starts_with(&format!("{axis}.")) || leaf.starts_with(&format!("{axis}["))
}

/// `compare.md`: a title, what the columns mean, the table, and — when the entries differ
/// in the master seed alone — how stable the verdicts are across them
/// ([`super::stability`]).
pub fn compare_markdown(title: &str, table: &Table, entries: &[Entry]) -> String {
    let body = format!(
        "# {title}\n\nOne row per results directory: the spec values that differ between them, then per \
         claim k its verdict and the architecture it is closest to failing on (the smallest margin = \
         lower end of the interval of meta − baseline less the claim's bound; pooled over \
         replicates on the crossed design replicate × test run), whether that row is decided \
         (`holds`, `refuted`, `undecided`), meta − baseline there, the interval's half-width and \
         the margin. `*_vs_best_fixed` is meta − the best fixed λ on test, pooled the same way.\n\n{}",
        table.to_markdown()
    );
    body + &super::stability::section(entries)
}

/// The x value of every row for a spec-value column: its number, or, when every value is an
/// array of numbers of one length that differ in exactly one position, that position's number
/// (a λ range swept at its upper end plots against the upper end). `None` when the column is
/// not numeric. Returns the axis label with it.
fn numeric_axis(name: &str, texts: &[&str]) -> Option<(String, Vec<f64>)> {
    if let Ok(xs) = texts
        .iter()
        .map(|t| t.parse::<f64>())
        .collect::<Result<Vec<_>, _>>()
    {
        return Some((name.to_string(), xs));
    }
    let arrays: Vec<Vec<f64>> = texts
        .iter()
        .map(|t| {
            let v: toml::Value = format!("v = {t}")
                .parse::<toml::Table>()
                .ok()?
                .remove("v")?;
            v.as_array()?
                .iter()
                .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
                .collect()
        })
        .collect::<Option<_>>()?;
    let len = arrays.first()?.len();
    if arrays.iter().any(|a| a.len() != len) {
        return None;
    }
    let moving: Vec<usize> = (0..len)
        .filter(|&i| arrays.iter().any(|a| a[i] != arrays[0][i]))
        .collect();
    match moving.as_slice() {
        [i] => Some((
            format!("{name}[{i}]"),
            arrays.iter().map(|a| a[*i]).collect(),
        )),
        _ => None,
    }
}

/// The figures of a comparison, from `compare.csv` alone (so `trmeta figures` renders them
/// from a committed table): one per numeric spec-value column (those between `point` and the
/// first `<arch>_vs_best_fixed`), meta − best fixed λ on test (pooled over the replicates, the mean
/// difference over the test runs with its interval as a band) against it, one series per
/// test architecture and combination of the other spec values. `(file name, plot)` pairs.
pub fn compare_plots(csv: &str) -> Result<Vec<(String, LinePlot)>, String> {
    let (header, rows) = header_and_rows(csv)?;
    let cols = &header.fields;
    let first_arch = cols
        .iter()
        .position(|c| c.ends_with("_vs_best_fixed"))
        .unwrap_or(cols.len());
    let values: Vec<usize> = (1..first_arch).collect();
    let archs: Vec<(String, usize, Option<usize>)> = cols
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let a = c.strip_suffix("_vs_best_fixed")?;
            let ci = header.column(&format!("{c}_ci")).ok();
            Some((a.to_string(), i, ci))
        })
        .collect();
    let mut out = Vec::new();
    for &v in &values {
        let texts: Vec<&str> = rows.iter().map(|r| r.text(v)).collect();
        let Some((label, xs)) = numeric_axis(&cols[v], &texts) else {
            continue;
        };
        let mut series: Vec<Series> = Vec::new();
        for (r, &x) in rows.iter().zip(&xs) {
            let rest: Vec<String> = values
                .iter()
                .filter(|&&o| o != v)
                .map(|&o| format!("{} = {}", cols[o], r.text(o)))
                .collect();
            for (arch, c, ci) in &archs {
                let Some(d) = r.number(*c)? else {
                    continue;
                };
                let h = match ci {
                    Some(ci) => r.number(*ci)?.unwrap_or(0.0),
                    None => 0.0,
                };
                let mut key = arch.clone();
                if !rest.is_empty() {
                    key.push_str(&format!(" ({})", rest.join(", ")));
                }
                let i = match series.iter().position(|s| s.name == key) {
                    Some(i) => i,
                    None => {
                        series.push(Series {
                            name: key,
                            points: Vec::new(),
                            band: Some(Vec::new()),
                            colour: None,
                        });
                        series.len() - 1
                    }
                };
                series[i].points.push((x, d));
                if let Some(b) = series[i].band.as_mut() {
                    b.push((d - h, d + h));
                }
            }
        }
        for s in &mut series {
            // Points in x order, bands with them.
            let mut idx: Vec<usize> = (0..s.points.len()).collect();
            idx.sort_by(|&a, &b| s.points[a].0.total_cmp(&s.points[b].0));
            s.points = idx.iter().map(|&i| s.points[i]).collect();
            if let Some(b) = &s.band {
                s.band = Some(idx.iter().map(|&i| b[i]).collect());
            }
        }
        if series.is_empty() {
            continue;
        }
        let file: String = label
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        out.push((
            format!("figures/{file}.svg"),
            LinePlot {
                title: format!("meta − best fixed λ against {label}"),
                x_label: label.clone(),
                y_label: "meta − best fixed λ on test (paired mean, t-interval)".into(),
                series,
                log_y: false,
            },
        ));
    }
    Ok(out)
}
