//! What the replicates show: `replicates.csv` (every replicate × test architecture × method,
//! with meta − that method paired over runs), the replicate section of `summary.md`, and the
//! pooled meta curve of the figures (mean over replicates, with a t-interval over them).
//!
//! Every replicate has its own meta-dataset, FQI grid, validation and model; the test runs
//! and the baselines' sessions are shared (common random numbers), so a baseline's row is the
//! same in every replicate except for which baseline is the best fixed λ on validation.

use std::fmt::Write as _;

use crate::experiment::{Criterion, Method};
use crate::outcome::queries::{
    best_fixed_on_test, best_fixed_on_validation, best_schedule_on_test, run_scores,
};
use crate::outcome::{Outcome, ReplicateView, TestArchitecture, TestMethod};

use super::error::ReportError;
use super::fmt::{fmt_ci, fmt_sig, DIGITS};
use super::intervals::{ci_of_finite, curve_stats, finite_part, paired_finite, StepStats};
use super::stats::{Ci, Paired};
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

fn ci_text(ci: Option<Ci>) -> String {
    match ci {
        Some(c) if c.n >= 2 => fmt_ci(c.mean, c.half_width, DIGITS),
        Some(c) => format!("{} (n = 1)", fmt_sig(c.mean, DIGITS)),
        None => "—".to_string(),
    }
}

/// The replicate section of `summary.md` (empty with one replicate): per replicate and
/// architecture, its chosen model, its best fixed λ on validation, meta's score and meta −
/// that λ paired over runs; then, per architecture, both pooled over replicates.
pub fn replicate_section(outcome: &Outcome) -> Result<String, ReportError> {
    let views = outcome.replicate_views();
    if views.len() < 2 {
        return Ok(String::new());
    }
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
    // Per architecture: each replicate's meta mean and mean paired difference.
    let mut pooled: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); outcome.test.len()];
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
            if let Some(c) = ci {
                pooled[a].0.push(c.mean);
            }
            if let Some(d) = d {
                pooled[a].1.push(d.mean_diff);
            }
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
        "\nPooled over replicates (each replicate's mean one unit; t-intervals over replicates):\n"
    );
    let mut p = Table::new(&["architecture", "meta", "meta − best fixed (validation)"]);
    for (arch, (means, diffs)) in outcome.test.iter().zip(&pooled) {
        let what = format!("pooled {}", arch.architecture);
        push(
            &mut p,
            "summary.md",
            vec![
                Cell::from(arch.architecture.as_str()),
                Cell::Text(ci_text(ci_of_finite(means, level, &what)?)),
                Cell::Text(ci_text(ci_of_finite(diffs, level, &what)?)),
            ],
        )?;
    }
    o.push_str(&p.to_markdown());
    Ok(o)
}

/// Meta's curve on test architecture `a` pooled over replicates: at each step, the mean over
/// replicates of each replicate's mean over runs, with the t-interval over replicates (`runs`
/// counts the replicates with a value, `diverged` those without). `None` with one replicate.
pub fn pooled_meta_curve(
    outcome: &Outcome,
    a: usize,
) -> Result<Option<Vec<StepStats>>, ReportError> {
    let views = outcome.replicate_views();
    if views.len() < 2 {
        return Ok(None);
    }
    let level = outcome.ci_level;
    let mut per: Vec<Vec<StepStats>> = Vec::new();
    for view in &views {
        if let Some(m) = view.meta(a) {
            per.push(curve_stats(m, outcome.test_steps, level)?);
        }
    }
    let mut out = Vec::with_capacity(outcome.test_steps + 1);
    for step in 0..=outcome.test_steps {
        let rets: Vec<f64> = per
            .iter()
            .filter_map(|s| s.get(step).and_then(|s| s.ret).map(|c| c.mean))
            .collect();
        let lambdas: Vec<f64> = per
            .iter()
            .filter_map(|s| s.get(step).and_then(|s| s.lambda).map(|c| c.mean))
            .collect();
        // Each replicate's mean ln λ: the pooled geometric mean and its band.
        let log_lambdas: Vec<f64> = per
            .iter()
            .filter_map(|s| s.get(step).and_then(|s| s.log_lambda).map(|c| c.mean))
            .collect();
        let what = format!("pooled meta step {step}");
        out.push(StepStats {
            step,
            runs: rets.len(),
            diverged: per.len() - rets.len(),
            ret: ci_of_finite(&rets, level, &what)?,
            lambda: ci_of_finite(&lambdas, level, &what)?,
            log_lambda: ci_of_finite(&log_lambdas, level, &what)?,
        });
    }
    Ok(Some(out))
}
