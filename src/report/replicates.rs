//! The replicates rendered ([`crate::analysis::replicates`] computes them): `replicates.csv`
//! (every replicate × test architecture × method, with meta − that method paired over runs),
//! `pooled.csv` (the same pooled over the replicates on the crossed design replicate × test
//! run) and the replicate section of `summary.md`.

use std::fmt::Write as _;

use crate::analysis::replicates::{pooled_rows, replicate_rows, PooledRow, ReplicateRow};
use crate::experiment::Method;
use crate::outcome::queries::best_fixed_on_validation;
use crate::outcome::Outcome;
use crate::stats::CrossedCi;

use super::error::ReportError;
use super::fmt::{ci_text, fmt_ci, fmt_ci_p, fmt_sig, DIGITS};
use super::table::{Cell, Table};
use super::tables::push;

/// The columns of `replicates.csv`.
pub const REPLICATES_COLUMNS: [&str; 14] = [
    "replicate",
    "architecture",
    "seen_in_training",
    "chosen_model",
    "method",
    "baseline_of",
    "runs",
    "diverged",
    "score_mean",
    "score_ci",
    "meta_minus_method",
    "meta_minus_method_ci",
    "pairs",
    "p_value",
];

fn opt_float(x: Option<f64>) -> Cell {
    x.map(Cell::Float).unwrap_or(Cell::Text(String::new()))
}

/// `replicates.csv`: one row per (replicate, test architecture, method), scored by the
/// validation criterion; the paired columns hold meta (of that replicate) − the method over
/// the runs where both are finite (empty on meta's own row).
pub fn replicates_table(rows: &[ReplicateRow]) -> Result<Table, ReportError> {
    let mut t = Table::new(&REPLICATES_COLUMNS);
    for r in rows {
        let (ci, d) = (r.score, r.diff);
        push(
            &mut t,
            "replicates.csv",
            vec![
                Cell::from(r.replicate),
                Cell::from(r.architecture.as_str()),
                Cell::from(r.seen_in_training),
                Cell::Text(r.chosen_model.label()),
                Cell::Text(r.method.label()),
                Cell::Text(r.baseline_of.clone()),
                Cell::from(ci.map_or(0, |c| c.n)),
                Cell::from(r.diverged),
                opt_float(ci.map(|c| c.mean)),
                opt_float(ci.map(|c| c.half_width)),
                opt_float(d.map(|d| d.mean_diff)),
                opt_float(d.map(|d| d.half_width)),
                Cell::from(d.map_or(0, |d| d.n)),
                opt_float(d.filter(|d| d.n >= 2).map(|d| d.p_value)),
            ],
        )?;
    }
    Ok(t)
}

/// The columns of `pooled.csv`.
pub const POOLED_COLUMNS: [&str; 16] = [
    "architecture",
    "seen_in_training",
    "method",
    "baseline_of",
    "replicates",
    "runs",
    "dropped_runs",
    "score_mean",
    "score_ci",
    "meta_minus_method",
    "meta_minus_method_ci",
    "df",
    "p_value",
    "var_replicate",
    "var_run",
    "var_residual",
];

/// `pooled.csv`: [`pooled_rows`]' rows, the score's and the difference's interval; `df` and the
/// variance components are the difference's (the score's on meta's row), `p_value` the
/// difference's (empty on meta's row).
pub fn pooled_table(rows: &[PooledRow]) -> Result<Table, ReportError> {
    let mut t = Table::new(&POOLED_COLUMNS);
    for r in rows {
        let decides = r.diff.or(r.score);
        let p = r.diff.filter(|c| c.runs >= 2).map(|c| c.p_value);
        push(
            &mut t,
            "pooled.csv",
            vec![
                Cell::from(r.architecture.as_str()),
                Cell::from(r.seen_in_training),
                Cell::Text(r.method.clone()),
                Cell::Text(r.baseline_of.clone()),
                Cell::from(decides.map_or(0, |c| c.replicates)),
                Cell::from(decides.map_or(0, |c| c.runs)),
                Cell::from(r.dropped_runs),
                opt_float(r.score.map(|c| c.mean)),
                opt_float(r.score.map(|c| c.half_width)),
                opt_float(r.diff.map(|c| c.mean)),
                opt_float(r.diff.map(|c| c.half_width)),
                opt_float(decides.map(|c| c.df)),
                opt_float(p),
                opt_float(decides.map(|c| c.var_replicate)),
                opt_float(decides.map(|c| c.var_run)),
                opt_float(decides.map(|c| c.var_residual)),
            ],
        )?;
    }
    Ok(t)
}

/// A pooled interval in words: `m ± h` (with its p-value when `p`), `—` without one.
fn crossed_text(c: Option<CrossedCi>, p: bool) -> String {
    match c {
        Some(c) if p && c.runs >= 2 => fmt_ci_p(c.mean, c.half_width, c.p_value),
        Some(c) => fmt_ci(c.mean, c.half_width, DIGITS),
        None => "—".to_string(),
    }
}

/// The replicate section of `summary.md` (empty with one replicate): per replicate and
/// architecture, its chosen model, its best fixed λ on validation, meta's score and meta −
/// that λ paired over runs; then, per architecture, both pooled over the crossed design.
pub fn replicate_section(outcome: &Outcome) -> Result<String, ReportError> {
    let views = outcome.replicate_views();
    if views.len() < 2 {
        return Ok(String::new());
    }
    let pooled = pooled_rows(outcome)?;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "\n## Replicates\n\n{} replicates, each with its own meta-dataset, FQI grid, validation and model, \
         all tested on the same runs as the shared baselines; scores by the validation criterion.\n",
        views.len()
    );
    let mut t = Table::new(&[
        "replicate",
        "architecture",
        "chosen model",
        "best fixed (validation)",
        "meta",
        "meta − best fixed (paired)",
    ]);
    let rows = replicate_rows(outcome)?;
    for view in &views {
        let best = best_fixed_on_validation(view.validation);
        for arch in &outcome.test {
            let of = |m: &Method| {
                rows.iter().find(|r| {
                    r.replicate == view.replicate
                        && r.architecture == arch.architecture
                        && &r.method == m
                })
            };
            let Some(meta) = of(&Method::Meta) else {
                continue;
            };
            let d = best.as_ref().and_then(of).and_then(|r| r.diff);
            push(
                &mut t,
                "summary.md",
                vec![
                    Cell::from(view.replicate),
                    Cell::from(arch.architecture.as_str()),
                    Cell::Text(view.chosen_model.candidate.label()),
                    Cell::Text(best.as_ref().map_or_else(|| "—".into(), Method::label)),
                    Cell::Text(ci_text(meta.score)),
                    Cell::Text(match d {
                        Some(d) if d.n >= 2 => fmt_ci_p(d.mean_diff, d.half_width, d.p_value),
                        Some(d) => fmt_sig(d.mean_diff, DIGITS),
                        None => "—".into(),
                    }),
                ],
            )?;
        }
    }
    o.push_str(&t.to_markdown());
    let _ = writeln!(
        o,
        "\nPooled over replicates: the crossed design replicate × test run (variance components \
         of replicates, runs and their interaction, Satterthwaite df), so the intervals count the \
         test tasks' variation too (`pooled.csv` has every method):\n"
    );
    let mut p = Table::new(&[
        "architecture",
        "meta",
        "meta − best fixed (validation)",
        "meta − random",
        "σ² replicate, run, residual (meta − best fixed)",
    ]);
    for arch in &outcome.test {
        let row = |m: &str| {
            pooled
                .iter()
                .find(|r| r.architecture == arch.architecture && r.method == m)
        };
        let best = row("best_fixed_validation").and_then(|r| r.diff);
        push(
            &mut p,
            "summary.md",
            vec![
                Cell::from(arch.architecture.as_str()),
                Cell::Text(crossed_text(row("meta").and_then(|r| r.score), false)),
                Cell::Text(crossed_text(best, true)),
                Cell::Text(crossed_text(row("random").and_then(|r| r.diff), true)),
                Cell::Text(best.map_or_else(
                    || "—".into(),
                    |c| {
                        format!(
                            "{}, {}, {}",
                            fmt_sig(c.var_replicate, 3),
                            fmt_sig(c.var_run, 3),
                            fmt_sig(c.var_residual, 3)
                        )
                    },
                )),
            ],
        )?;
    }
    o.push_str(&p.to_markdown());
    Ok(o)
}
