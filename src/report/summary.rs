//! `summary.md`: per test architecture and method, the mean and final return with their CIs
//! and the best fixed λ marks, then meta − best fixed λ paired over runs (the numbers are
//! [`crate::analysis::summary`]'s), then the replicates' section.

use std::fmt::Write as _;

use crate::analysis::summary::{summarise, BestOn};
use crate::experiment::{Criterion, Method};
use crate::outcome::queries::best_fixed_on_validation;
use crate::outcome::Outcome;

use super::error::ReportError;
use super::fmt::{ci_text, fmt_ci, fmt_f64, fmt_sig, DIGITS};
use super::replicates::replicate_section;
use super::table::{Cell, Table};
use super::tables::push;

/// `mean return`, `final return`.
pub(super) fn criterion_words(c: Criterion) -> &'static str {
    match c {
        Criterion::MeanReturn => "mean return",
        Criterion::FinalReturn => "final return",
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

    for arch in summarise(outcome)? {
        let seen = if arch.seen_in_training {
            "seen in training"
        } else {
            "unseen in training"
        };
        let _ = writeln!(o, "\n## {} ({seen})\n", arch.architecture);
        let mut t = Table::new(&[
            "method",
            "mean return",
            "final return",
            "diverged",
            "best fixed",
        ]);
        for m in &arch.methods {
            let mut marks = Vec::new();
            if m.best_on_validation {
                marks.push("validation");
            }
            if m.best_on_test {
                marks.push("test");
            }
            push(
                &mut t,
                "summary.md",
                vec![
                    Cell::from(m.method.label()),
                    Cell::Text(ci_text(m.mean_return)),
                    Cell::Text(ci_text(m.final_return)),
                    Cell::from(m.diverged),
                    Cell::Text(marks.join(", ")),
                ],
            )?;
        }
        o.push_str(&t.to_markdown());

        let Some(paired) = &arch.paired else {
            continue;
        };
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
        for row in paired {
            let (n, diff, tt, pv) = match row.diff {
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
            let on = match row.best_on {
                BestOn::Both => "validation, test",
                BestOn::Validation => "validation",
                BestOn::Test => "test",
            };
            push(
                &mut p,
                "summary.md",
                vec![
                    Cell::from(row.baseline.label().as_str()),
                    Cell::from(on),
                    Cell::from(criterion_words(row.metric)),
                    Cell::from(n),
                    Cell::Text(diff),
                    Cell::Text(tt),
                    Cell::Text(pv),
                ],
            )?;
        }
        o.push_str(&p.to_markdown());
    }
    o.push_str(&replicate_section(outcome)?);
    Ok(o)
}
