//! The aggregate statistics of the test scores (`[aggregates]`): `aggregates.csv`, the
//! aggregate section of `summary.md`, the performance-profile figure and the claims on the
//! probability of improvement, all from one [`Aggregates`] computed from the outcome.
//!
//! **Scores.** A run's score is its [`queries::score`] under `aggregates.metric` (a diverged run
//! scores −∞: the worst outcome, never dropped). With `normalise = "fixed_range"` every
//! score of architecture a becomes (x − w_a) / (b_a − w_a), where b_a and w_a are the
//! highest and lowest mean score, over its finite runs, of a's fixed-λ methods on the test
//! runs: the best fixed λ averages 1, the worst 0, on every architecture.
//!
//! **Matrices.** A method's score matrix has one row (stratum) per test architecture, its
//! runs the columns; meta's row holds every replicate's runs (R × N scores), a baseline's the
//! N it shares with all replicates. Two composite methods take, per architecture, the best
//! fixed λ (`best_fixed`) and the best schedule (`best_schedule`) on the test runs, as the
//! claims' `best_by = "test"` does.
//!
//! **Intervals.** Each method's mean, median, IQM, optimality gap and performance profile
//! share one stratified bootstrap of its matrix (architectures resampled within
//! themselves), and P(meta > method) one of the two matrices, with `aggregates.reps`
//! resamples and percentile intervals at `aggregates.level`; each bootstrap's stream is
//! derived from the master seed and the method's label ([`crate::seed::derive`]), so every
//! number is a pure, sequential function of the outcome: the same bits for any thread count
//! or shard layout.

use std::fmt::Write as _;

use crate::coords;
use crate::experiment::{AggregateClaim, BaselineKind, Criterion, Method, Normalisation};
use crate::outcome::queries::{self, best_fixed_on_test, best_schedule_on_test, run_scores};
use crate::outcome::{Outcome, TestArchitecture, TestMethod};
use crate::seed;

use super::aggregates::{
    interquartile_mean, mean, median, optimality_gap, performance_profile,
    probability_of_improvement, stratified_bootstrap,
};
use super::error::ReportError;
use super::figures::{method_colour, percent};
use super::fmt::{fmt_f64, fmt_sig, DIGITS};
use super::intervals::finite_part;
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

/// Points of the performance profile's τ grid.
const PROFILE_POINTS: usize = 51;

/// A point estimate with its percentile interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Estimate {
    const NONE: Estimate = Estimate {
        value: f64::NAN,
        lo: f64::NAN,
        hi: f64::NAN,
    };
}

/// One method's aggregates.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodAggregate {
    /// `meta`, `fixed:0.1`, …, or a composite `best_fixed` / `best_schedule`.
    pub label: String,
    /// The method, `None` for a composite.
    pub method: Option<Method>,
    /// Scores per stratum (architecture), normalised.
    pub scores: Vec<Vec<f64>>,
    pub mean: Estimate,
    pub median: Estimate,
    pub iqm: Estimate,
    /// `None` when no γ is set.
    pub optimality_gap: Option<Estimate>,
    /// P(meta > this method); `None` for meta itself.
    pub improvement: Option<Estimate>,
    /// The fraction of scores above each τ of [`Aggregates::taus`].
    pub profile: Vec<Estimate>,
}

/// The per-architecture scale of `fixed_range` normalisation.
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    pub architecture: String,
    /// The worst fixed λ's mean score (normalised to 0).
    pub worst: f64,
    /// The best fixed λ's mean score (normalised to 1).
    pub best: f64,
}

/// An aggregate claim's verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct AggregateVerdict {
    /// 1-based position in `aggregates.claims`.
    pub index: usize,
    pub claim: AggregateClaim,
    /// The architectures it aggregated.
    pub architectures: Vec<String>,
    /// P(meta > baseline) with its interval.
    pub improvement: Estimate,
    /// Whether the interval's lower end exceeds `above`.
    pub holds: bool,
}

/// Everything the aggregate tables, section, figure and claims show.
#[derive(Clone, Debug, PartialEq)]
pub struct Aggregates {
    /// Methods in the experiment's order, then the composites.
    pub methods: Vec<MethodAggregate>,
    /// The normalisation's scales (empty for `raw`).
    pub scales: Vec<Scale>,
    /// The performance profile's thresholds.
    pub taus: Vec<f64>,
    pub claims: Vec<AggregateVerdict>,
}

/// The mean over the finite entries (NaN for none).
fn finite_mean(xs: &[f64]) -> f64 {
    let (f, _) = finite_part(xs);
    f.iter().sum::<f64>() / f.len() as f64
}

/// The normalisation scale of one architecture: the extreme mean scores of its fixed λ.
fn scale(arch: &TestArchitecture, o: &Outcome) -> Scale {
    let means: Vec<f64> = arch
        .methods
        .iter()
        .filter(|m| m.method.fixed_lambda().is_some())
        .map(|m| finite_mean(&run_scores(m, o.aggregates.metric)))
        .filter(|x| x.is_finite())
        .collect();
    let fold = |f: fn(f64, f64) -> f64, init: f64| means.iter().copied().fold(init, f);
    Scale {
        architecture: arch.architecture.clone(),
        worst: fold(f64::min, f64::INFINITY),
        best: fold(f64::max, f64::NEG_INFINITY),
    }
}

/// Meta's scores on architecture `a`: every replicate's runs, replicate 0 first.
fn meta_scores(o: &Outcome, a: usize) -> Vec<f64> {
    o.replicate_views()
        .iter()
        .filter_map(|v| v.meta(a))
        .flat_map(|m| run_scores(m, o.aggregates.metric))
        .collect()
}

/// The seed of one bootstrap: the master seed, what is bootstrapped, and the method behind
/// each selected stratum (so a composite that picks the same method everywhere draws the
/// same resamples, and has the same intervals, as that method).
fn stream(o: &Outcome, what: &str, row: &Row, strata: &[usize]) -> u64 {
    let sources: Vec<&str> = strata.iter().map(|&s| row.sources[s].as_str()).collect();
    seed::derive(
        o.seed,
        &coords![
            ("report", "aggregates"),
            ("statistic", what),
            ("methods", sources.join(";").as_str())
        ],
    )
}

/// A method's (or a composite's) scores per architecture.
struct Row {
    label: String,
    /// `None` for a composite.
    method: Option<Method>,
    /// Per architecture, the label of the method whose runs the row holds.
    sources: Vec<String>,
    scores: Vec<Vec<f64>>,
}

/// The raw score rows of every method, then the composites.
fn score_rows(o: &Outcome) -> Vec<Row> {
    let metric = o.aggregates.metric;
    let Some(first) = o.test.first() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for m in &first.methods {
        let scores = o
            .test
            .iter()
            .enumerate()
            .map(|(a, arch)| match &m.method {
                Method::Meta => meta_scores(o, a),
                method => queries::method(arch, method)
                    .map(|x| run_scores(x, metric))
                    .unwrap_or_default(),
            })
            .collect();
        out.push(Row {
            label: m.method.label(),
            method: Some(m.method.clone()),
            sources: vec![m.method.label(); o.test.len()],
            scores,
        });
    }
    type Pick = for<'a> fn(&'a TestArchitecture, Criterion) -> Option<&'a TestMethod>;
    let composites: [(&str, Pick); 2] = [
        ("best_fixed", best_fixed_on_test),
        ("best_schedule", best_schedule_on_test),
    ];
    for (label, pick) in composites {
        let picked: Option<Vec<&TestMethod>> = o.test.iter().map(|a| pick(a, metric)).collect();
        if let Some(picked) = picked {
            out.push(Row {
                label: label.into(),
                method: None,
                sources: picked.iter().map(|m| m.method.label()).collect(),
                scores: picked.iter().map(|m| run_scores(m, metric)).collect(),
            });
        }
    }
    out
}

/// The rows of the selected strata.
fn select(rows: &[Vec<f64>], strata: &[usize]) -> Vec<Vec<f64>> {
    strata.iter().map(|&s| rows[s].clone()).collect()
}

/// P(meta > `base`) over `strata`, with its interval.
fn improvement(o: &Outcome, meta: &Row, base: &Row, strata: &[usize]) -> Estimate {
    let (x, y) = (select(&meta.scores, strata), select(&base.scores, strata));
    if x.iter().chain(&y).any(Vec::is_empty) {
        return Estimate::NONE;
    }
    let a = &o.aggregates;
    let ci = stratified_bootstrap(
        &[&x, &y],
        |s| vec![probability_of_improvement(&s[0], &s[1])],
        a.reps,
        a.level,
        stream(o, "improvement", base, strata),
    );
    Estimate {
        value: probability_of_improvement(&x, &y),
        lo: ci[0].0,
        hi: ci[0].1,
    }
}

/// The aggregates of `o` (see the module doc).
pub fn aggregates(o: &Outcome) -> Aggregates {
    let a = &o.aggregates;
    let scales: Vec<Scale> = match a.normalisation {
        Normalisation::FixedRange => o.test.iter().map(|arch| scale(arch, o)).collect(),
        Normalisation::Raw => Vec::new(),
    };
    let normalise = |rows: Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        if scales.is_empty() {
            return rows;
        }
        rows.into_iter()
            .zip(&scales)
            .map(|(r, s)| {
                r.into_iter()
                    .map(|x| (x - s.worst) / (s.best - s.worst))
                    .collect()
            })
            .collect()
    };
    let rows: Vec<Row> = score_rows(o)
        .into_iter()
        .map(|r| Row {
            scores: normalise(r.scores),
            ..r
        })
        .collect();
    let all: Vec<usize> = (0..o.test.len()).collect();
    let taus = profile_taus(rows.iter().flat_map(|r| r.scores.iter().flatten().copied()));
    let meta = rows.iter().find(|r| r.method == Some(Method::Meta));
    let gamma = a.gamma;
    let stats = |m: &[Vec<f64>]| -> Vec<f64> {
        let mut v = vec![mean(m), median(m), interquartile_mean(m)];
        v.push(gamma.map_or(f64::NAN, |g| optimality_gap(m, g)));
        v.extend(performance_profile(m, &taus));
        v
    };
    let methods = rows
        .iter()
        .map(|row| {
            let point = stats(&row.scores);
            let ci = if row.scores.is_empty() || row.scores.iter().any(Vec::is_empty) {
                vec![(f64::NAN, f64::NAN); point.len()]
            } else {
                stratified_bootstrap(
                    &[&row.scores],
                    |s| stats(&s[0]),
                    a.reps,
                    a.level,
                    stream(o, "scores", row, &all),
                )
            };
            let est = |i: usize| Estimate {
                value: point[i],
                lo: ci[i].0,
                hi: ci[i].1,
            };
            let improvement = match meta {
                Some(meta) if row.method != Some(Method::Meta) => {
                    Some(improvement(o, meta, row, &all))
                }
                _ => None,
            };
            MethodAggregate {
                label: row.label.clone(),
                method: row.method.clone(),
                scores: row.scores.clone(),
                mean: est(0),
                median: est(1),
                iqm: est(2),
                optimality_gap: gamma.map(|_| est(3)),
                improvement,
                profile: (0..taus.len()).map(|i| est(4 + i)).collect(),
            }
        })
        .collect();
    let claims = a
        .claims
        .iter()
        .enumerate()
        .map(|(i, c)| verdict(o, &rows, meta, i, c))
        .collect();
    Aggregates {
        methods,
        scales,
        taus,
        claims,
    }
}

/// One aggregate claim's verdict.
fn verdict(
    o: &Outcome,
    rows: &[Row],
    meta: Option<&Row>,
    i: usize,
    c: &AggregateClaim,
) -> AggregateVerdict {
    let strata: Vec<usize> = o
        .test
        .iter()
        .enumerate()
        .filter(|(_, a)| c.architectures.selects(&a.architecture, a.seen_in_training))
        .map(|(s, _)| s)
        .collect();
    let base = rows.iter().find(|r| match c.baseline {
        BaselineKind::Random => r.method == Some(Method::Random),
        other => r.method.is_none() && r.label == baseline_label(other),
    });
    let improvement = match (meta, base) {
        (Some(meta), Some(base)) if !strata.is_empty() => improvement(o, meta, base, &strata),
        _ => Estimate::NONE,
    };
    AggregateVerdict {
        index: i + 1,
        claim: c.clone(),
        architectures: strata
            .iter()
            .map(|&s| o.test[s].architecture.clone())
            .collect(),
        improvement,
        holds: improvement.lo > c.above,
    }
}

/// The label of an aggregate claim's baseline (a composite, or `random`).
fn baseline_label(b: BaselineKind) -> &'static str {
    match b {
        BaselineKind::BestFixed => "best_fixed",
        BaselineKind::Random => "random",
        BaselineKind::BestSchedule => "best_schedule",
    }
}

/// [`PROFILE_POINTS`] thresholds evenly from the smallest to the largest finite score.
fn profile_taus(scores: impl Iterator<Item = f64>) -> Vec<f64> {
    let (lo, hi) = scores
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    if lo > hi {
        return Vec::new();
    }
    let step = (hi - lo) / (PROFILE_POINTS - 1) as f64;
    (0..PROFILE_POINTS)
        .map(|i| {
            if i + 1 == PROFILE_POINTS {
                hi
            } else {
                lo + step * i as f64
            }
        })
        .collect()
}

/// The words of the normalisation (`aggregates.csv`'s last column, the summary).
fn normalisation_words(o: &Outcome) -> &'static str {
    match o.aggregates.normalisation {
        Normalisation::FixedRange => "fixed_range",
        Normalisation::Raw => "raw",
    }
}

/// `aggregates.csv`: one row per method and composite.
pub fn aggregates_table(o: &Outcome, agg: &Aggregates) -> Result<Table, ReportError> {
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
        let scores: usize = m.scores.iter().map(Vec::len).sum();
        let diverged = m.scores.iter().flatten().filter(|x| !x.is_finite()).count();
        let mut row = vec![
            Cell::from(m.label.as_str()),
            Cell::from(m.scores.len()),
            Cell::from(scores),
            Cell::from(diverged),
        ];
        for e in [m.mean, m.median, m.iqm] {
            row.extend([f(e.value), f(e.lo), f(e.hi)]);
        }
        row.extend(opt(m.optimality_gap));
        row.extend(opt(m.improvement));
        row.push(Cell::from(normalisation_words(o)));
        push(&mut t, "aggregates.csv", row)?;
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
    if let Some(g) = a.gamma {
        let _ = writeln!(
            s,
            "- optimality gap: γ − mean(min(x, γ)) with γ = {}",
            fmt_f64(g)
        );
    }
    s.push('\n');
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
            "summary.md",
            vec![
                Cell::from(m.label.as_str()),
                Cell::Text(interval_text(m.mean)),
                Cell::Text(interval_text(m.median)),
                Cell::Text(interval_text(m.iqm)),
                Cell::Text(m.optimality_gap.map_or("—".into(), interval_text)),
                Cell::Text(m.improvement.map_or("—".into(), interval_text)),
            ],
        )?;
    }
    s.push_str(&t.to_markdown());
    Ok(s)
}

/// The performance profile: per method, the fraction of runs whose (normalised) score is
/// above τ, with its bootstrap band.
pub fn profile_plot(o: &Outcome, agg: &Aggregates) -> Option<(String, LinePlot)> {
    if agg.taus.is_empty() {
        return None;
    }
    let methods: Vec<Method> = agg
        .methods
        .iter()
        .filter_map(|m| m.method.clone())
        .collect();
    let x_label = match o.aggregates.normalisation {
        Normalisation::FixedRange => "τ (score normalised by the worst and best fixed λ)",
        Normalisation::Raw => "τ (score)",
    };
    let series = agg
        .methods
        .iter()
        .filter_map(|m| {
            let method = m.method.as_ref()?;
            Some(Series {
                name: m.label.clone(),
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
            title: format!("{}: performance profile over the test architectures", o.env),
            x_label: x_label.into(),
            y_label: format!(
                "fraction of runs above τ ({}% bootstrap CI)",
                percent(o.aggregates.level)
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

impl AggregateVerdict {
    /// `aggregate claim 1 P(meta > best_fixed) > 0.5 on all (required): holds, P = 0.61
    /// [0.55, 0.67]`, in the manner of [`super::ClaimVerdict::line`].
    pub fn line(&self) -> String {
        format!(
            "aggregate claim {} P(meta > {}) > {} on {} ({}): {}, P = {}",
            self.index,
            baseline_label(self.claim.baseline),
            fmt_f64(self.claim.above),
            self.claim.architectures.text(),
            if self.claim.required {
                "required"
            } else {
                "optional"
            },
            if self.holds { "holds" } else { "fails" },
            interval_text(self.improvement)
        )
    }
}
