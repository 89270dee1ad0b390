//! The aggregates of an experiment's test scores rendered ([`crate::analysis::aggregates`]
//! computes them): `aggregates.csv`, `scores.csv` (every score the aggregates read), the
//! aggregate section of `summary.md`, the performance-profile figure, the aggregate claims'
//! section of `claims.md` and their terminal lines.

use std::fmt::Write as _;

use crate::analysis::aggregates::{baseline_label, AggregateVerdict, Aggregates, Estimate};
use crate::experiment::{Method, Normalisation};
use crate::outcome::Outcome;

use super::error::ReportError;
use super::figures::{method_colour, percent};
use super::fmt::{fmt_f64, fmt_sig, DIGITS};
use super::svg::{LinePlot, Series};
use super::table::{Cell, Table};
use super::tables::push;

/// The columns of `aggregates.csv`.
pub const AGGREGATE_COLUMNS: [&str; 20] = [
    "method",
    "strata",
    "scores",
    "diverged",
    "mean",
    "mean_lo",
    "mean_hi",
    "median",
    "median_lo",
    "median_hi",
    "iqm",
    "iqm_lo",
    "iqm_hi",
    "optimality_gap",
    "optimality_gap_lo",
    "optimality_gap_hi",
    "p_meta_better",
    "p_meta_better_lo",
    "p_meta_better_hi",
    "normalisation",
];

/// `aggregates.csv`: one row per method and composite.
pub fn aggregates_table(
    normalisation: Normalisation,
    agg: &Aggregates,
) -> Result<Table, ReportError> {
    let mut t = Table::new(&AGGREGATE_COLUMNS);
    let f = |v: f64| Cell::Float(v);
    let opt = |e: Option<Estimate>| -> [Cell; 3] {
        match e {
            Some(e) => [f(e.value), f(e.lo), f(e.hi)],
            None => [
                Cell::Text(String::new()),
                Cell::Text(String::new()),
                Cell::Text(String::new()),
            ],
        }
    };
    for m in &agg.methods {
        let scores = &m.row.scores;
        let count: usize = scores.iter().map(Vec::len).sum();
        let diverged = scores.iter().flatten().filter(|x| !x.is_finite()).count();
        let mut row = vec![
            Cell::from(m.row.label.as_str()),
            Cell::from(scores.len()),
            Cell::from(count),
            Cell::from(diverged),
        ];
        for e in [m.mean, m.median, m.iqm] {
            row.extend([f(e.value), f(e.lo), f(e.hi)]);
        }
        row.extend(opt(m.optimality_gap));
        row.extend(opt(m.improvement));
        row.push(Cell::from(normalisation.word()));
        push(&mut t, "aggregates.csv", row)?;
    }
    Ok(t)
}

/// The columns of `scores.csv`.
pub const SCORE_COLUMNS: [&str; 10] = [
    "environment",
    "architecture",
    "seen_in_training",
    "method",
    "source",
    "replicate",
    "run",
    "score",
    "normalised",
    "normalisation",
];

/// `scores.csv`: every score the aggregates read, one row per (method or composite,
/// architecture, replicate, run), in the order the bootstrap reads them; `trmeta aggregate`
/// pools these files across experiments.
pub fn scores_table(o: &Outcome, agg: &Aggregates) -> Result<Table, ReportError> {
    let mut t = Table::new(&SCORE_COLUMNS);
    for m in &agg.methods {
        let r = &m.row;
        for (a, arch) in o.test.iter().enumerate() {
            for ((tag, &raw), &x) in r.tags[a].iter().zip(&r.raw[a]).zip(&r.scores[a]) {
                push(
                    &mut t,
                    "scores.csv",
                    vec![
                        Cell::from(o.env.as_str()),
                        Cell::from(arch.architecture.as_str()),
                        Cell::from(arch.seen_in_training),
                        Cell::from(r.label.as_str()),
                        Cell::from(r.sources[a].as_str()),
                        tag.replicate.map_or(Cell::from("all"), Cell::from),
                        Cell::from(tag.run),
                        Cell::Float(raw),
                        Cell::Float(x),
                        Cell::from(o.aggregates.normalisation.word()),
                    ],
                )?;
            }
        }
    }
    Ok(t)
}

fn interval_text(e: Estimate) -> String {
    if e.value.is_nan() {
        return "—".into();
    }
    format!(
        "{} [{}, {}]",
        fmt_sig(e.value, DIGITS),
        fmt_sig(e.lo, DIGITS),
        fmt_sig(e.hi, DIGITS)
    )
}

/// The aggregate section of `summary.md`.
pub fn aggregate_section(o: &Outcome, agg: &Aggregates) -> Result<String, ReportError> {
    let a = &o.aggregates;
    let mut s = String::new();
    let _ = writeln!(s, "\n## Aggregates over the test architectures\n");
    let words = super::summary::criterion_words(a.metric);
    match a.normalisation {
        Normalisation::FixedRange => {
            let scales: Vec<String> = agg
                .scales
                .iter()
                .map(|x| {
                    format!(
                        "{} {} → 0, {} → 1",
                        x.architecture,
                        fmt_sig(x.worst, DIGITS),
                        fmt_sig(x.best, DIGITS)
                    )
                })
                .collect();
            let _ = writeln!(
                s,
                "- scores: each run's {words}, normalised per architecture by its worst and best fixed λ's mean test score ({})",
                scales.join("; ")
            );
        }
        Normalisation::Raw => {
            let _ = writeln!(s, "- scores: each run's {words}, not normalised");
        }
    }
    let reps = o.replicate_count();
    let plural =
        |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    let _ = writeln!(
        s,
        "- strata: {}; meta's hold the runs of {}; best_fixed and best_schedule take each architecture's best on test",
        plural(o.test.len(), "test architecture", "test architectures"),
        plural(reps, "replicate", "replicates")
    );
    let _ = writeln!(
        s,
        "- intervals: {}% stratified bootstrap percentile intervals, {} resamples; a diverged run scores −∞",
        percent(a.level),
        a.reps
    );
    s.push_str(&gap_line(a.gamma));
    s.push('\n');
    s.push_str(&methods_markdown(agg, "summary.md")?);
    Ok(s)
}

/// The bullet stating the optimality gap's γ (empty without one).
pub fn gap_line(gamma: Option<f64>) -> String {
    gamma.map_or(String::new(), |g| {
        format!(
            "- optimality gap: γ − mean(min(x, γ)) with γ = {}\n",
            fmt_f64(g)
        )
    })
}

/// The Markdown table of every method's aggregates (the summary's and `trmeta aggregate`'s).
pub fn methods_markdown(agg: &Aggregates, file: &str) -> Result<String, ReportError> {
    let mut t = Table::new(&[
        "method",
        "mean",
        "median",
        "IQM",
        "optimality gap",
        "P(meta > method)",
    ]);
    for m in &agg.methods {
        push(
            &mut t,
            file,
            vec![
                Cell::from(m.row.label.as_str()),
                Cell::Text(interval_text(m.mean)),
                Cell::Text(interval_text(m.median)),
                Cell::Text(interval_text(m.iqm)),
                Cell::Text(m.optimality_gap.map_or("—".into(), interval_text)),
                Cell::Text(m.improvement.map_or("—".into(), interval_text)),
            ],
        )?;
    }
    Ok(t.to_markdown())
}

/// The performance profile of `o`'s aggregates (see [`profile_figure`]).
pub fn profile_plot(o: &Outcome, agg: &Aggregates) -> Option<(String, LinePlot)> {
    let title = format!("{}: performance profile over the test architectures", o.env);
    profile_figure(&title, o.aggregates.normalisation, o.aggregates.level, agg)
}

/// The performance profile: per method, the fraction of runs whose (normalised) score is
/// above τ, with its bootstrap band (composites are not drawn: each is some method's runs).
pub fn profile_figure(
    title: &str,
    normalisation: Normalisation,
    level: f64,
    agg: &Aggregates,
) -> Option<(String, LinePlot)> {
    if agg.taus.is_empty() {
        return None;
    }
    let methods: Vec<Method> = agg
        .methods
        .iter()
        .filter_map(|m| m.row.method.clone())
        .collect();
    let x_label = match normalisation {
        Normalisation::FixedRange => "τ (score normalised by the worst and best fixed λ)",
        Normalisation::Raw => "τ (score)",
    };
    let series = agg
        .methods
        .iter()
        .filter_map(|m| {
            let method = m.row.method.as_ref()?;
            Some(Series {
                name: m.row.label.clone(),
                points: agg
                    .taus
                    .iter()
                    .zip(&m.profile)
                    .map(|(&t, e)| (t, e.value))
                    .collect(),
                band: Some(m.profile.iter().map(|e| (e.lo, e.hi)).collect()),
                colour: Some(method_colour(&methods, method)),
            })
        })
        .collect();
    Some((
        "figures/profile.svg".into(),
        LinePlot {
            title: title.to_string(),
            x_label: x_label.into(),
            y_label: format!(
                "fraction of runs above τ ({}% bootstrap CI)",
                percent(level)
            ),
            series,
            log_y: false,
        },
    ))
}

/// The aggregate claims' section of `claims.md` (empty without claims).
pub fn claims_section(agg: &Aggregates) -> String {
    if agg.claims.is_empty() {
        return String::new();
    }
    let mut s = String::from("\n## Aggregate claims\n\n");
    for v in &agg.claims {
        let c = &v.claim;
        let _ = writeln!(
            s,
            "{}. **{}** P(meta > {}) > {} on {} ({}; lower end of the interval): P = {}{}",
            v.index,
            if v.holds { "holds" } else { "fails" },
            baseline_label(c.baseline),
            fmt_f64(c.above),
            c.architectures.text(),
            v.architectures.join(", "),
            interval_text(v.improvement),
            if c.required { "" } else { " (not required)" }
        );
        if !c.note.is_empty() {
            let _ = writeln!(s, "   {}", c.note);
        }
    }
    s
}

/// `aggregate claim 1 P(meta > best_fixed) > 0.5 on all (required): holds, P = 0.61 [0.55,
/// 0.67]`, in the manner of [`super::claims::claim_line`].
pub fn aggregate_claim_line(v: &AggregateVerdict) -> String {
    format!(
        "aggregate claim {} P(meta > {}) > {} on {} ({}): {}, P = {}",
        v.index,
        baseline_label(v.claim.baseline),
        fmt_f64(v.claim.above),
        v.claim.architectures.text(),
        if v.claim.required {
            "required"
        } else {
            "optional"
        },
        if v.holds { "holds" } else { "fails" },
        interval_text(v.improvement)
    )
}
