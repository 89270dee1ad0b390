//! What the replicates show: `replicates.csv` (every replicate × test architecture × method,
//! with meta − that method paired over runs), `pooled.csv` (the same pooled over the
//! replicates), the replicate section of `summary.md`, and the pooled meta curve of the
//! figures.
//!
//! Every replicate has its own meta-dataset, FQI grid, validation and model; the test runs
//! and the baselines' sessions are shared (common random numbers), so a baseline's row is the
//! same in every replicate except for which baseline is the best fixed λ on validation.
//!
//! **Pooling** is over the crossed design replicate × test run ([`super::crossed`]): meta's
//! score on run j in replicate r, or meta − a method there, one cell each; the interval of
//! the grand mean counts the replicates' variation, the test tasks' and their interaction, so
//! it estimates the expectation over the meta-learning *and* the task distribution. Runs that
//! are not finite in every replicate are left out of the design (`dropped_runs` counts them);
//! a design whose rows are all the same (one replicate, a shared baseline) is the t-interval
//! over its runs. The pooled curve does the same step by step: the design of meta's returns
//! (and ln λ) at that step.

use std::fmt::Write as _;

use crate::experiment::{Criterion, Method};
use crate::outcome::queries::{
    best_fixed_on_test, best_fixed_on_validation, best_schedule_on_test, run_scores,
};
use crate::outcome::{Outcome, ReplicateView, TestArchitecture, TestMethod};

use super::crossed::CrossedCi;
use super::error::ReportError;
use super::fmt::{fmt_ci, fmt_sig, DIGITS};
use super::intervals::{
    ci_of_finite, crossed_as_ci, crossed_finite, differences, finite_part, paired_finite, StepStats,
};
use super::stats::{Ci, Paired};
use super::table::{Cell, Table};
use super::tables::push;
use crate::outcome::queries::{lambda_at, method, return_at};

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

/// The claim baselines of one replicate on one architecture, chosen once per table block.
struct Baselines {
    fixed_validation: Option<Method>,
    fixed_test: Option<Method>,
    schedule_test: Option<Method>,
}

impl Baselines {
    fn of(view: &ReplicateView<'_>, arch: &TestArchitecture, criterion: Criterion) -> Baselines {
        Baselines {
            fixed_validation: best_fixed_on_validation(view.validation),
            fixed_test: best_fixed_on_test(arch, criterion).map(|b| b.method.clone()),
            schedule_test: best_schedule_on_test(arch, criterion).map(|b| b.method.clone()),
        }
    }

    /// The claim baselines `m` is, `;`-separated (`best_fixed_validation;best_fixed_test`),
    /// `meta` for meta's own row, `none` when it is no baseline (text cells are never empty).
    fn roles(&self, m: &Method) -> String {
        if *m == Method::Meta {
            return "meta".into();
        }
        let mut r = Vec::new();
        if self.fixed_validation.as_ref() == Some(m) {
            r.push("best_fixed_validation");
        }
        if self.fixed_test.as_ref() == Some(m) {
            r.push("best_fixed_test");
        }
        if *m == Method::Random {
            r.push("random");
        }
        if self.schedule_test.as_ref() == Some(m) {
            r.push("best_schedule_test");
        }
        if r.is_empty() {
            return "none".into();
        }
        r.join(";")
    }
}

fn opt_float(x: Option<f64>) -> Cell {
    x.map(Cell::Float).unwrap_or(Cell::Text(String::new()))
}

/// `replicates.csv`: one row per (replicate, test architecture, method), scored by the
/// validation criterion; the paired columns hold meta (of that replicate) − the method over
/// the runs where both are finite (empty on meta's own row).
pub fn replicates_table(outcome: &Outcome) -> Result<Table, ReportError> {
    let level = outcome.ci_level;
    let criterion = outcome.validation.criterion;
    let mut t = Table::new(&REPLICATES_COLUMNS);
    for view in outcome.replicate_views() {
        for (a, arch) in outcome.test.iter().enumerate() {
            let meta = view.meta(a);
            let meta_scores = meta.map(|m| run_scores(m, criterion));
            let baselines = Baselines::of(&view, arch, criterion);
            for m in &arch.methods {
                let sessions: &TestMethod = if m.method == Method::Meta {
                    match meta {
                        Some(s) => s,
                        None => continue,
                    }
                } else {
                    m
                };
                let scores = run_scores(sessions, criterion);
                let what = format!(
                    "replicate {} {} {}",
                    view.replicate,
                    arch.architecture,
                    m.method.label()
                );
                let ci = ci_of_finite(&scores, level, &what)?;
                let d: Option<Paired> = match (&meta_scores, m.method == Method::Meta) {
                    (Some(ms), false) => paired_finite(ms, &scores, level, &what)?,
                    _ => None,
                };
                push(
                    &mut t,
                    "replicates.csv",
                    vec![
                        Cell::from(view.replicate),
                        Cell::from(arch.architecture.as_str()),
                        Cell::from(arch.seen_in_training),
                        Cell::Text(view.chosen_model.candidate.label()),
                        Cell::Text(m.method.label()),
                        Cell::Text(baselines.roles(&m.method)),
                        Cell::from(ci.map_or(0, |c| c.n)),
                        Cell::from(finite_part(&scores).1),
                        opt_float(ci.map(|c| c.mean)),
                        opt_float(ci.map(|c| c.half_width)),
                        opt_float(d.map(|d| d.mean_diff)),
                        opt_float(d.map(|d| d.half_width)),
                        Cell::from(d.map_or(0, |d| d.n)),
                        opt_float(d.filter(|d| d.n >= 2).map(|d| d.p_value)),
                    ],
                )?;
            }
        }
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

/// One method on one architecture pooled over the replicates.
#[derive(Clone, Debug, PartialEq)]
pub struct PooledRow {
    pub architecture: String,
    pub seen_in_training: bool,
    /// A method's label, or `best_fixed_validation` for each replicate's best fixed λ on validation.
    pub method: String,
    /// The claim baselines it is (`;`-separated), `meta`, or `none`.
    pub baseline_of: String,
    /// The design of the method's scores (replicates × runs; the same row in every replicate
    /// for a shared baseline).
    pub score: Option<CrossedCi>,
    /// The design of meta − the method (`None` on meta's own row).
    pub diff: Option<CrossedCi>,
    /// Runs left out of the design that decides the row (the difference's, else the score's).
    pub dropped_runs: usize,
}

/// Each replicate's scores of a method (`None` in a replicate without them).
type ScoreRows = Vec<Option<Vec<f64>>>;

/// The scores of `m` in every replicate (`None` in a replicate without them).
fn score_rows(
    views: &[ReplicateView<'_>],
    a: usize,
    arch: &TestArchitecture,
    criterion: Criterion,
    m: impl Fn(&ReplicateView<'_>) -> Option<Method>,
) -> ScoreRows {
    views
        .iter()
        .map(|view| {
            let sessions = match m(view)? {
                Method::Meta => view.meta(a)?,
                other => method(arch, &other)?,
            };
            Some(run_scores(sessions, criterion))
        })
        .collect()
}

/// Every (architecture, method) pooled over the replicates: meta, then each method of the
/// architecture, then `best_fixed_validation` (each replicate's best fixed λ on validation).
pub fn pooled_rows(outcome: &Outcome) -> Result<Vec<PooledRow>, ReportError> {
    let level = outcome.ci_level;
    let criterion = outcome.validation.criterion;
    let views = outcome.replicate_views();
    let mut out = Vec::new();
    for (a, arch) in outcome.test.iter().enumerate() {
        let meta = score_rows(&views, a, arch, criterion, |_| Some(Method::Meta));
        let meta: Vec<Vec<f64>> = meta.into_iter().flatten().collect();
        let fixed_test = best_fixed_on_test(arch, criterion).map(|b| b.method.clone());
        let schedule_test = best_schedule_on_test(arch, criterion).map(|b| b.method.clone());
        // (label, roles, each replicate's scores)
        let mut entries: Vec<(String, String, ScoreRows)> = Vec::new();
        for m in &arch.methods {
            let roles = if m.method == Method::Meta {
                "meta".to_string()
            } else {
                let mut r = Vec::new();
                if fixed_test.as_ref() == Some(&m.method) {
                    r.push("best_fixed_test");
                }
                if m.method == Method::Random {
                    r.push("random");
                }
                if schedule_test.as_ref() == Some(&m.method) {
                    r.push("best_schedule_test");
                }
                if r.is_empty() {
                    "none".to_string()
                } else {
                    r.join(";")
                }
            };
            let rows = score_rows(&views, a, arch, criterion, |_| Some(m.method.clone()));
            entries.push((m.method.label(), roles, rows));
        }
        let best = score_rows(&views, a, arch, criterion, |v| {
            best_fixed_on_validation(v.validation)
        });
        entries.push((
            "best_fixed_validation".into(),
            "best_fixed_validation".into(),
            best,
        ));
        for (label, roles, rows) in entries {
            let what = format!("pooled {} {label}", arch.architecture);
            let rows: Vec<Vec<f64>> = rows.into_iter().flatten().collect();
            if rows.is_empty() {
                continue;
            }
            let score = crossed_finite(&rows, level, &what)?;
            let diff = if roles == "meta" || meta.len() != rows.len() {
                None
            } else {
                let d: Vec<Vec<f64>> = meta
                    .iter()
                    .zip(&rows)
                    .map(|(m, b)| differences(m, b))
                    .collect();
                crossed_finite(&d, level, &what)?
            };
            let dropped = diff.or(score).map_or(0, |(_, k)| k);
            out.push(PooledRow {
                architecture: arch.architecture.clone(),
                seen_in_training: arch.seen_in_training,
                method: label,
                baseline_of: roles,
                score: score.map(|(c, _)| c),
                diff: diff.map(|(c, _)| c),
                dropped_runs: dropped,
            });
        }
    }
    Ok(out)
}

/// `pooled.csv`: [`pooled_rows`], the score's and the difference's interval; `df` and the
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

fn ci_text(ci: Option<Ci>) -> String {
    match ci {
        Some(c) if c.n >= 2 => fmt_ci(c.mean, c.half_width, DIGITS),
        Some(c) => format!("{} (n = 1)", fmt_sig(c.mean, DIGITS)),
        None => "—".to_string(),
    }
}

/// A pooled interval in words: `m ± h` (with its p-value when `p`), `—` without one.
fn crossed_text(c: Option<CrossedCi>, p: bool) -> String {
    match c {
        Some(c) if p && c.runs >= 2 => format!(
            "{} (p = {})",
            fmt_ci(c.mean, c.half_width, DIGITS),
            fmt_sig(c.p_value, 3)
        ),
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
    let level = outcome.ci_level;
    let criterion = outcome.validation.criterion;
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
    for view in &views {
        let best = best_fixed_on_validation(view.validation);
        for (a, arch) in outcome.test.iter().enumerate() {
            let Some(meta) = view.meta(a) else {
                continue;
            };
            let what = format!("replicate {} {}", view.replicate, arch.architecture);
            let ms = run_scores(meta, criterion);
            let ci = ci_of_finite(&ms, level, &what)?;
            let base = best
                .as_ref()
                .and_then(|b| arch.methods.iter().find(|m| &m.method == b));
            let d = match base {
                Some(b) => paired_finite(&ms, &run_scores(b, criterion), level, &what)?,
                None => None,
            };
            push(
                &mut t,
                "summary.md",
                vec![
                    Cell::from(view.replicate),
                    Cell::from(arch.architecture.as_str()),
                    Cell::Text(view.chosen_model.candidate.label()),
                    Cell::Text(best.as_ref().map_or_else(|| "—".into(), Method::label)),
                    Cell::Text(ci_text(ci)),
                    Cell::Text(match d {
                        Some(d) if d.n >= 2 => format!(
                            "{} (p = {})",
                            fmt_ci(d.mean_diff, d.half_width, DIGITS),
                            fmt_sig(d.p_value, 3)
                        ),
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

/// Meta's curve on test architecture `a` pooled over replicates: at each step, the crossed
/// design of meta's returns (and of ln λ, for the λ band) over replicates × runs, the runs
/// finite in every replicate (`runs` counts them, `diverged` the others). `None` with one
/// replicate.
pub fn pooled_meta_curve(
    outcome: &Outcome,
    a: usize,
) -> Result<Option<Vec<StepStats>>, ReportError> {
    let views = outcome.replicate_views();
    if views.len() < 2 {
        return Ok(None);
    }
    let level = outcome.ci_level;
    let metas: Vec<&TestMethod> = views.iter().filter_map(|v| v.meta(a)).collect();
    let at = |f: &dyn Fn(&TestMethod) -> Vec<f64>| -> Vec<Vec<f64>> {
        metas.iter().map(|m| f(m)).collect()
    };
    let total = metas.iter().map(|m| m.runs.len()).min().unwrap_or(0);
    let mut out = Vec::with_capacity(outcome.test_steps + 1);
    for step in 0..=outcome.test_steps {
        let what = format!("pooled meta step {step}");
        let rets = at(&|m| {
            m.runs
                .iter()
                .map(|r| return_at(&r.log, step).unwrap_or(f64::NAN))
                .collect()
        });
        // Each run's ln λ (NaN without a positive λ): the pooled geometric mean and its band.
        let lambdas = at(&|m| {
            m.runs
                .iter()
                .map(|r| lambda_at(&r.log, step).unwrap_or(f64::NAN))
                .collect()
        });
        let logs: Vec<Vec<f64>> = lambdas
            .iter()
            .map(|row| {
                row.iter()
                    .map(|&x| if x > 0.0 { libm::log(x) } else { f64::NAN })
                    .collect()
            })
            .collect();
        let ret = crossed_finite(&rets, level, &what)?;
        let lambda = crossed_finite(&lambdas, level, &what)?;
        let log_lambda = crossed_finite(&logs, level, &what)?;
        let runs = ret.map_or(0, |(c, _)| c.runs);
        out.push(StepStats {
            step,
            runs,
            diverged: total - runs,
            ret: ret.map(|(c, _)| crossed_as_ci(&c)),
            lambda: lambda.map(|(c, _)| crossed_as_ci(&c)),
            log_lambda: log_lambda.map(|(c, _)| crossed_as_ci(&c)),
        });
    }
    Ok(Some(out))
}
