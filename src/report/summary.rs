//! `summary.md`: per test architecture and method, the mean and final return with their CIs
//! and the best fixed λ marks, then meta − best fixed λ paired over runs.

use std::fmt::Write as _;

use crate::experiment::{Criterion, Method};
use crate::outcome::queries::{best_fixed_on_test, best_fixed_on_validation, method, run_scores};
use crate::outcome::Outcome;

use super::error::ReportError;
use super::fmt::{fmt_ci, fmt_f64, fmt_sig, DIGITS};
use super::intervals::{ci_of_finite, paired_finite};
use super::replicates::replicate_section;
use super::stats::Ci;
use super::table::{Cell, Table};
use super::tables::push;

/// `mean return`, `final return`.
pub(super) fn criterion_words(c: Criterion) -> &'static str {
    match c {
        Criterion::MeanReturn => "mean return",
        Criterion::FinalReturn => "final return",
    }
}

fn ci_text(ci: Option<Ci>) -> String {
    match ci {
        Some(c) if c.n >= 2 => fmt_ci(c.mean, c.half_width, DIGITS),
        Some(c) => format!("{} (n = 1)", fmt_sig(c.mean, DIGITS)),
        None => "—".to_string(),
    }
}

/// `summary.md` (see the module doc).
pub fn summary_markdown(outcome: &Outcome) -> Result<String, ReportError> {
    let level = outcome.ci_level;
    let criterion = outcome.validation.criterion;
    let best_val = best_fixed_on_validation(&outcome.validation);
    let mut o = String::new();
    let _ = writeln!(o, "# Summary: {}\n", outcome.name);
    let total: usize = outcome
        .test
        .iter()
        .flat_map(|a| a.methods.iter())
        .map(|m| m.runs.len())
        .sum();
    let diverged: usize = outcome
        .test
        .iter()
        .flat_map(|a| a.methods.iter())
        .flat_map(|m| m.runs.iter())
        .filter(|r| r.log.stopped.is_some())
        .count();
    let _ = writeln!(o, "- environment: {}", outcome.env);
    let _ = writeln!(
        o,
        "- test: {} runs × {} steps per architecture and method; intervals are two-sided Student t at level {}",
        outcome.test_runs,
        outcome.test_steps,
        fmt_f64(level)
    );
    let _ = writeln!(
        o,
        "- chosen model (validation, {}): {}",
        criterion_words(criterion),
        outcome.chosen_model.candidate.label()
    );
    let _ = writeln!(
        o,
        "- best fixed λ on validation: {}",
        best_val
            .as_ref()
            .map_or_else(|| "none".to_string(), Method::label)
    );
    let _ = writeln!(o, "- diverged test sessions: {diverged} of {total}");

    for arch in &outcome.test {
        let seen = if arch.seen_in_training {
            "seen in training"
        } else {
            "unseen in training"
        };
        let _ = writeln!(o, "\n## {} ({seen})\n", arch.architecture);
        let best_test = best_fixed_on_test(arch, criterion).map(|m| m.method.clone());
        let mut t = Table::new(&[
            "method",
            "mean return",
            "final return",
            "diverged",
            "best fixed",
        ]);
        for m in &arch.methods {
            let what = format!("{} {}", arch.architecture, m.method.label());
            let mean = ci_of_finite(&run_scores(m, Criterion::MeanReturn), level, &what)?;
            let fin = ci_of_finite(&run_scores(m, Criterion::FinalReturn), level, &what)?;
            let div = m.runs.iter().filter(|r| r.log.stopped.is_some()).count();
            let mut marks = Vec::new();
            if best_val.as_ref() == Some(&m.method) {
                marks.push("validation");
            }
            if best_test.as_ref() == Some(&m.method) {
                marks.push("test");
            }
            push(
                &mut t,
                "summary.md",
                vec![
                    Cell::from(m.method.label()),
                    Cell::Text(ci_text(mean)),
                    Cell::Text(ci_text(fin)),
                    Cell::from(div),
                    Cell::Text(marks.join(", ")),
                ],
            )?;
        }
        o.push_str(&t.to_markdown());

        let Some(meta) = method(arch, &Method::Meta) else {
            continue;
        };
        let mut baselines: Vec<(Method, &str)> = Vec::new();
        match (&best_val, &best_test) {
            (Some(v), Some(t)) if v == t => baselines.push((v.clone(), "validation, test")),
            (v, t) => {
                if let Some(b) = v {
                    baselines.push((b.clone(), "validation"));
                }
                if let Some(b) = t {
                    baselines.push((b.clone(), "test"));
                }
            }
        }
        if baselines.is_empty() {
            continue;
        }
        let _ = writeln!(
            o,
            "\nmeta − best fixed λ, paired over runs (common random numbers):\n"
        );
        let mut p = Table::new(&[
            "baseline",
            "best on",
            "metric",
            "pairs",
            "difference",
            "t",
            "p",
        ]);
        for (baseline, on) in baselines {
            let Some(base) = method(arch, &baseline) else {
                continue;
            };
            let label = baseline.label();
            for metric in [Criterion::MeanReturn, Criterion::FinalReturn] {
                let d = paired_finite(
                    &run_scores(meta, metric),
                    &run_scores(base, metric),
                    level,
                    &format!("{} meta − {label}", arch.architecture),
                )?;
                let (n, diff, tt, pv) = match d {
                    Some(d) if d.n >= 2 => (
                        d.n,
                        fmt_ci(d.mean_diff, d.half_width, DIGITS),
                        fmt_sig(d.t, DIGITS),
                        fmt_sig(d.p_value, 3),
                    ),
                    Some(d) => (
                        d.n,
                        format!("{} (n = 1)", fmt_sig(d.mean_diff, DIGITS)),
                        "—".into(),
                        "—".into(),
                    ),
                    None => (0, "—".into(), "—".into(), "—".into()),
                };
                push(
                    &mut p,
                    "summary.md",
                    vec![
                        Cell::from(label.as_str()),
                        Cell::from(on),
                        Cell::from(criterion_words(metric)),
                        Cell::from(n),
                        Cell::Text(diff),
                        Cell::Text(tt),
                        Cell::Text(pv),
                    ],
                )?;
            }
        }
        o.push_str(&p.to_markdown());
    }
    o.push_str(&replicate_section(outcome)?);
    Ok(o)
}
