//! The pooled aggregates of several experiments rendered (`trmeta aggregate`; the pool is
//! [`crate::analysis::pooled`]'s): `aggregates.csv` (an experiment's columns), `aggregates.md`
//! (its strata, how it was computed, the table) and `profile.svg`.

use std::fmt::Write as _;

use crate::analysis::pooled::Pooled;
use crate::experiment::{Method, Normalisation};

use super::aggregate_table::{aggregates_table, gap_line, methods_markdown, profile_figure};
use super::error::ReportError;
use super::figures::percent;
use super::table::Table;
use super::tables::push;

/// `aggregates.csv` of the pool (the columns of an experiment's).
pub fn pooled_table(p: &Pooled) -> Result<Table, ReportError> {
    aggregates_table(p.normalisation, &p.aggregates)
}

/// The pool's `aggregates.md`: its strata, how it was computed, the table.
pub fn pooled_markdown(p: &Pooled) -> Result<String, ReportError> {
    let b = &p.bootstrap;
    let envs = p.environments();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Aggregates over {} test architectures of {}\n",
        p.strata.len(),
        envs.join(", ")
    );
    let mut t = Table::new(&[
        "stratum",
        "directory",
        "environment",
        "architecture",
        "seen in training",
        "meta's runs",
    ]);
    let meta = p
        .aggregates
        .methods
        .iter()
        .find(|m| m.row.method == Some(Method::Meta));
    for (i, st) in p.strata.iter().enumerate() {
        push(
            &mut t,
            "aggregates.md",
            vec![
                (i + 1).into(),
                st.dir.as_str().into(),
                st.environment.as_str().into(),
                st.architecture.as_str().into(),
                st.seen_in_training.into(),
                meta.map_or(0, |m| m.row.scores[i].len()).into(),
            ],
        )?;
    }
    s.push_str(&t.to_markdown());
    s.push('\n');
    let _ = writeln!(
        s,
        "- scores: as each directory's scores.csv holds them ({}); a diverged run scores −∞",
        match p.normalisation {
            Normalisation::FixedRange =>
                "normalised per architecture by its worst and best fixed λ's mean test score",
            Normalisation::Raw => "not normalised",
        }
    );
    let _ = writeln!(
        s,
        "- methods: those every directory has; best_fixed and best_schedule take each stratum's best on test{}",
        if p.left_out.is_empty() {
            String::new()
        } else {
            format!(" (left out: {})", p.left_out.join(", "))
        }
    );
    let _ = writeln!(
        s,
        "- weights: mean and IQM pool every score (meta's strata hold every replicate's runs); the median (of the strata's means) and P(meta > method) weigh the strata alike"
    );
    let _ = writeln!(
        s,
        "- intervals: {}% stratified bootstrap percentile intervals (strata resampled within themselves), {} resamples, seed {}",
        percent(b.level),
        b.reps,
        b.seed
    );
    s.push_str(&gap_line(b.gamma));
    s.push('\n');
    s.push_str(&methods_markdown(&p.aggregates, "aggregates.md")?);
    Ok(s)
}

/// The pool's performance profile (`profile.svg`), when it has finite scores.
pub fn pooled_profile_svg(p: &Pooled) -> Result<Option<String>, ReportError> {
    let title = format!(
        "{}: performance profile over {} test architectures",
        p.environments().join(", "),
        p.strata.len()
    );
    match profile_figure(&title, p.normalisation, p.bootstrap.level, &p.aggregates) {
        Some((_, plot)) => plot.to_svg().map(Some).map_err(|source| ReportError::Plot {
            file: "profile.svg".into(),
            source,
        }),
        None => Ok(None),
    }
}
