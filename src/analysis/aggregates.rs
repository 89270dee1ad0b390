//! The aggregate statistics of the test scores (`[aggregates]`): one [`Aggregates`]
//! computed from the outcome — per method its mean, median, IQM, optimality gap, performance
//! profile and P(meta > method) with their bootstrap intervals, and the verdicts of the claims
//! on the probability of improvement. `report::aggregate_table` renders it
//! (`aggregates.csv`, `scores.csv`, the summary's section, the profile figure).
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
//! derived from the master seed and the method's label ([`crate::seed::derive`]);
//! P(improvement)'s interval is computed in one place, [`improvement`], so every
//! number is a pure, sequential function of the outcome: the same bits for any thread count
//! or shard layout.

use crate::coords;
use crate::experiment::{AggregateClaim, BaselineKind, Criterion, Method, Normalisation};
use crate::outcome::queries::{self, best_fixed_on_test, best_schedule_on_test, run_scores};
use crate::outcome::{Outcome, TestArchitecture, TestMethod};
use crate::seed;
use crate::stats::aggregates::{
    interquartile_mean, mean, median, optimality_gap, performance_profile,
    probability_of_improvement, stratified_bootstrap,
};
use crate::stats::finite_part;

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
    /// No estimate (NaN value and interval).
    pub const NONE: Estimate = Estimate {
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
pub fn baseline_label(b: BaselineKind) -> &'static str {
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
