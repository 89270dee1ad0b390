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

/// Where one score comes from: the run, and for meta the replicate whose model drove it
/// (a baseline's runs are shared by every replicate).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunTag {
    pub replicate: Option<usize>,
    pub run: usize,
}

/// A method's (or a composite's) scores per stratum: what [`summarise`] aggregates.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreRow {
    /// `meta`, `fixed:0.1`, …, or a composite `best_fixed` / `best_schedule`.
    pub label: String,
    /// The method, `None` for a composite.
    pub method: Option<Method>,
    /// Per stratum, the label of the method whose runs the row holds.
    pub sources: Vec<String>,
    /// Per stratum, where each score comes from.
    pub tags: Vec<Vec<RunTag>>,
    /// Per stratum, the scores before normalisation.
    pub raw: Vec<Vec<f64>>,
    /// Per stratum, the normalised scores every statistic reads (equal to `raw` under
    /// `raw` normalisation).
    pub scores: Vec<Vec<f64>>,
}

/// How the intervals are drawn: the stream's seed, resamples, level, and the optimality
/// gap's γ (`None`: no gap).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bootstrap {
    pub seed: u64,
    pub reps: usize,
    pub level: f64,
    pub gamma: Option<f64>,
}

/// One method's aggregates.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodAggregate {
    /// The scores aggregated (normalised in `row.scores`).
    pub row: ScoreRow,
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
fn meta_scores(o: &Outcome, a: usize) -> (Vec<RunTag>, Vec<f64>) {
    o.replicate_views()
        .iter()
        .filter_map(|v| Some((v.replicate, v.meta(a)?)))
        .flat_map(|(replicate, m)| {
            m.runs.iter().map(move |r| {
                let tag = RunTag {
                    replicate: Some(replicate),
                    run: r.run,
                };
                (tag, queries::score(&r.log, o.aggregates.metric))
            })
        })
        .unzip()
}

/// A baseline's scores: its runs, shared by every replicate.
fn baseline_scores(m: &TestMethod, metric: Criterion) -> (Vec<RunTag>, Vec<f64>) {
    let tags = m
        .runs
        .iter()
        .map(|r| RunTag {
            replicate: None,
            run: r.run,
        })
        .collect();
    (tags, run_scores(m, metric))
}

/// The seed of one bootstrap: the master seed, what is bootstrapped, and the method behind
/// each selected stratum (so a composite that picks the same method everywhere draws the
/// same resamples, and has the same intervals, as that method).
fn stream(seed: u64, what: &str, row: &ScoreRow, strata: &[usize]) -> u64 {
    let sources: Vec<&str> = strata.iter().map(|&s| row.sources[s].as_str()).collect();
    seed::derive(
        seed,
        &coords![
            ("report", "aggregates"),
            ("statistic", what),
            ("methods", sources.join(";").as_str())
        ],
    )
}

/// The raw score rows of every method, then the composites (`scores` still raw).
fn score_rows(o: &Outcome) -> Vec<ScoreRow> {
    let metric = o.aggregates.metric;
    let Some(first) = o.test.first() else {
        return Vec::new();
    };
    let row = |label: String, method: Option<Method>, sources, parts: Vec<(Vec<RunTag>, _)>| {
        let (tags, raw): (Vec<_>, Vec<Vec<f64>>) = parts.into_iter().unzip();
        ScoreRow {
            label,
            method,
            sources,
            tags,
            scores: raw.clone(),
            raw,
        }
    };
    let mut out = Vec::new();
    for m in &first.methods {
        let parts = o
            .test
            .iter()
            .enumerate()
            .map(|(a, arch)| match &m.method {
                Method::Meta => meta_scores(o, a),
                method => queries::method(arch, method)
                    .map(|x| baseline_scores(x, metric))
                    .unwrap_or_default(),
            })
            .collect();
        let sources = vec![m.method.label(); o.test.len()];
        out.push(row(
            m.method.label(),
            Some(m.method.clone()),
            sources,
            parts,
        ));
    }
    type Pick = for<'a> fn(&'a TestArchitecture, Criterion) -> Option<&'a TestMethod>;
    let composites: [(&str, Pick); 2] = [
        ("best_fixed", best_fixed_on_test),
        ("best_schedule", best_schedule_on_test),
    ];
    for (label, pick) in composites {
        let picked: Option<Vec<&TestMethod>> = o.test.iter().map(|a| pick(a, metric)).collect();
        if let Some(picked) = picked {
            let sources = picked.iter().map(|m| m.method.label()).collect();
            let parts = picked.iter().map(|m| baseline_scores(m, metric)).collect();
            out.push(row(label.into(), None, sources, parts));
        }
    }
    out
}

/// The rows of the selected strata.
fn select(rows: &[Vec<f64>], strata: &[usize]) -> Vec<Vec<f64>> {
    strata.iter().map(|&s| rows[s].clone()).collect()
}

/// P(meta > `base`) over `strata`, with its interval.
fn improvement(b: &Bootstrap, meta: &ScoreRow, base: &ScoreRow, strata: &[usize]) -> Estimate {
    let (x, y) = (select(&meta.scores, strata), select(&base.scores, strata));
    if x.iter().chain(&y).any(Vec::is_empty) {
        return Estimate::NONE;
    }
    let ci = stratified_bootstrap(
        &[&x, &y],
        |s| vec![probability_of_improvement(&s[0], &s[1])],
        b.reps,
        b.level,
        stream(b.seed, "improvement", base, strata),
    );
    Estimate {
        value: probability_of_improvement(&x, &y),
        lo: ci[0].0,
        hi: ci[0].1,
    }
}

/// The aggregates of score rows whose strata line up (row `s` of every method is the same
/// stratum): per method its statistics with their intervals, P(meta > method) when a row is
/// meta's, and the performance profile's thresholds. Every number is a sequential function
/// of the rows and `b`.
pub fn summarise(rows: &[ScoreRow], b: &Bootstrap) -> (Vec<MethodAggregate>, Vec<f64>) {
    let strata = rows.first().map_or(0, |r| r.scores.len());
    let all: Vec<usize> = (0..strata).collect();
    let taus = profile_taus(rows.iter().flat_map(|r| r.scores.iter().flatten().copied()));
    let meta = rows.iter().find(|r| r.method == Some(Method::Meta));
    let stats = |m: &[Vec<f64>]| -> Vec<f64> {
        let mut v = vec![mean(m), median(m), interquartile_mean(m)];
        v.push(b.gamma.map_or(f64::NAN, |g| optimality_gap(m, g)));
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
                    b.reps,
                    b.level,
                    stream(b.seed, "scores", row, &all),
                )
            };
            let est = |i: usize| Estimate {
                value: point[i],
                lo: ci[i].0,
                hi: ci[i].1,
            };
            let improvement = match meta {
                Some(meta) if row.method != Some(Method::Meta) => {
                    Some(improvement(b, meta, row, &all))
                }
                _ => None,
            };
            MethodAggregate {
                row: row.clone(),
                mean: est(0),
                median: est(1),
                iqm: est(2),
                optimality_gap: b.gamma.map(|_| est(3)),
                improvement,
                profile: (0..taus.len()).map(|i| est(4 + i)).collect(),
            }
        })
        .collect();
    (methods, taus)
}

/// The aggregates of `o` (see the module doc).
pub fn aggregates(o: &Outcome) -> Aggregates {
    let a = &o.aggregates;
    let scales: Vec<Scale> = match a.normalisation {
        Normalisation::FixedRange => o.test.iter().map(|arch| scale(arch, o)).collect(),
        Normalisation::Raw => Vec::new(),
    };
    let normalise = |rows: &[Vec<f64>]| -> Vec<Vec<f64>> {
        if scales.is_empty() {
            return rows.to_vec();
        }
        rows.iter()
            .zip(&scales)
            .map(|(r, s)| {
                r.iter()
                    .map(|x| (x - s.worst) / (s.best - s.worst))
                    .collect()
            })
            .collect()
    };
    let rows: Vec<ScoreRow> = score_rows(o)
        .into_iter()
        .map(|r| ScoreRow {
            scores: normalise(&r.raw),
            ..r
        })
        .collect();
    let b = Bootstrap {
        seed: o.seed,
        reps: a.reps,
        level: a.level,
        gamma: a.gamma,
    };
    let (methods, taus) = summarise(&rows, &b);
    let meta = rows.iter().find(|r| r.method == Some(Method::Meta));
    let claims = a
        .claims
        .iter()
        .enumerate()
        .map(|(i, c)| verdict(o, &b, &rows, meta, i, c))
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
    b: &Bootstrap,
    rows: &[ScoreRow],
    meta: Option<&ScoreRow>,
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
        (Some(meta), Some(base)) if !strata.is_empty() => improvement(b, meta, base, &strata),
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
