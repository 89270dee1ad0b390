//! The intervals every writer and the claims share: CIs and paired differences over the finite
//! values, and the curve statistics of a method. (A session's values at a step, its score and
//! the best fixed λ are queries on the outcome: [`crate::outcome::queries`].)
//!
//! **Definitions.**
//! - The return curve of a session is Ĵ(B_0), …, Ĵ(B_T): step 0 is the initial batch, step
//!   t > 0 the batch after the t-th update, so `curves.csv` has `test.steps + 1` rows per
//!   (architecture, method). λ_t is chosen at steps 0..T−1 only: the λ cells of the last step
//!   (and of any step a run did not reach) are **empty**, which pandas reads as NaN.
//! - A run's value at a step is *missing* when its session stopped before that step or the
//!   value is non-finite. `runs` counts the runs with a finite value, `diverged` the others
//!   (`runs + diverged = test.runs`); means and CIs are over the finite values only, in run
//!   order (the order `runs.csv` lists them), so they can be recomputed from `runs.csv`
//!   (`sum / n`, summed left to right; when every value is the same, exactly that value). With
//!   no finite value the mean and CI cells are empty; with one, the CI half-width is 0.
//! - CI half-widths are two-sided Student t at `test.ci_level`: `t_{(1+level)/2, n−1}·s/√n`.
//! - A session's score (validation, summary, claims) is [`crate::outcome::queries::score`]:
//!   the mean of its curve (`mean_return`) or its last value (`final_return`), −∞ for a
//!   session that stopped on a non-finite value. Summary CIs are over the finite scores, and
//!   the diverged ones are counted; paired differences use the runs where both methods are
//!   finite. The best fixed λ *on test* is chosen like the validation's (highest mean score,
//!   −∞ counted, ties to the smaller λ), by the validation criterion.

use crate::outcome::queries::{lambda_at, return_at};
use crate::outcome::TestMethod;

use super::crossed::{crossed, CrossedCi};
use super::error::ReportError;
use super::stats::{mean_ci, paired, Ci, Paired};

/// The finite values of `xs` and how many were not finite.
pub fn finite_part(xs: &[f64]) -> (Vec<f64>, usize) {
    let finite: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let dropped = xs.len() - finite.len();
    (finite, dropped)
}

/// The CI of the finite values of `xs` (`None` when there are none). When they are all the
/// same value, that value exactly with half-width 0 (a fixed λ's column reads `0.1`, not the
/// rounding of `(0.1 + 0.1 + 0.1) / 3`).
pub fn ci_of_finite(xs: &[f64], level: f64, what: &str) -> Result<Option<Ci>, ReportError> {
    let (finite, _) = finite_part(xs);
    if finite.is_empty() {
        return Ok(None);
    }
    if finite.iter().all(|x| x.to_bits() == finite[0].to_bits()) {
        return Ok(Some(Ci {
            n: finite.len(),
            mean: finite[0],
            std_dev: 0.0,
            half_width: 0.0,
        }));
    }
    mean_ci(&finite, level)
        .map(Some)
        .map_err(|source| ReportError::Stats {
            what: what.to_string(),
            source,
        })
}

/// Paired `a − b` over the indices where both are finite (`None` when there are none).
pub fn paired_finite(
    a: &[f64],
    b: &[f64],
    level: f64,
    what: &str,
) -> Result<Option<Paired>, ReportError> {
    let (x, y): (Vec<f64>, Vec<f64>) = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .unzip();
    if x.is_empty() {
        return Ok(None);
    }
    paired(&x, &y, level)
        .map(Some)
        .map_err(|source| ReportError::Stats {
            what: what.to_string(),
            source,
        })
}

/// `a − b` run by run, NaN where either is not finite (a diverged run has no difference: the
/// callers' divergence rules decide what it means).
pub fn differences(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            if x.is_finite() && y.is_finite() {
                x - y
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// The pooled interval of the crossed design `rows` (one row per replicate, run j of every
/// row the same test run) over the **complete runs**, those finite in every replicate, and
/// how many runs were left out. `None` without a row or a complete run.
///
/// Leaving out a run in every replicate keeps the design balanced (what the ANOVA needs) and
/// pairs stay pairs; the callers count the runs left out and apply their own rule for what a
/// divergence means (see `claims`). A design without a replicate dimension — one row, or rows
/// that are bit for bit the same (a baseline shared by every replicate, meta's step 0) — is
/// the t-interval over its runs ([`CrossedCi::one_replicate`]), `replicates` still counting
/// the rows.
pub fn crossed_finite(
    rows: &[Vec<f64>],
    level: f64,
    what: &str,
) -> Result<Option<(CrossedCi, usize)>, ReportError> {
    let runs = rows.iter().map(Vec::len).min().unwrap_or(0);
    let complete: Vec<usize> = (0..runs)
        .filter(|&j| rows.iter().all(|row| row[j].is_finite()))
        .collect();
    if complete.is_empty() {
        return Ok(None);
    }
    let stats = |source| ReportError::Stats {
        what: what.to_string(),
        source,
    };
    let design: Vec<Vec<f64>> = rows
        .iter()
        .map(|row| complete.iter().map(|&j| row[j]).collect())
        .collect();
    let same = design.iter().all(|row| {
        row.iter()
            .zip(&design[0])
            .all(|(x, y)| x.to_bits() == y.to_bits())
    });
    let ci = if same {
        let zeros = vec![0.0; design[0].len()];
        let p = paired(&design[0], &zeros, level).map_err(stats)?;
        CrossedCi {
            replicates: rows.len(),
            ..CrossedCi::one_replicate(&p, level)
        }
    } else {
        crossed(&design, level).map_err(stats)?
    };
    Ok(Some((ci, runs - complete.len())))
}

/// A [`CrossedCi`] as a [`Ci`] over its runs, for the curve writers: `n` the runs, the mean
/// and half-width the design's, `std_dev` the `se·√n` that gives the design's standard error
/// as `s/√n`.
pub fn crossed_as_ci(c: &CrossedCi) -> Ci {
    Ci {
        n: c.runs,
        mean: c.mean,
        std_dev: c.se * (c.runs as f64).sqrt(),
        half_width: c.half_width,
    }
}

/// The statistics of one (architecture, method, step).
#[derive(Clone, Debug, PartialEq)]
pub struct StepStats {
    pub step: usize,
    /// Runs with a finite return at this step.
    pub runs: usize,
    /// Runs without one (stopped earlier, or non-finite).
    pub diverged: usize,
    pub ret: Option<Ci>,
    /// Over the runs that chose a λ at this step (none at the last step).
    pub lambda: Option<Ci>,
    /// The same runs' ln λ: exp of its mean is the geometric mean of λ, exp of its interval
    /// a band that respects λ's log scale (the figures draw these; the tables keep λ's own
    /// mean).
    pub log_lambda: Option<Ci>,
}

/// The natural logarithms of the positive values of `xs` (λ is positive; a non-positive
/// value would have no logarithm and is left out, as a non-finite one would be).
pub fn logs(xs: &[f64]) -> Vec<f64> {
    xs.iter()
        .filter(|x| **x > 0.0)
        .map(|x| libm::log(*x))
        .collect()
}

/// The curve statistics of one method at steps 0..=`steps`.
pub fn curve_stats(
    method: &TestMethod,
    steps: usize,
    level: f64,
) -> Result<Vec<StepStats>, ReportError> {
    let mut out = Vec::with_capacity(steps + 1);
    for step in 0..=steps {
        let rets: Vec<f64> = method
            .runs
            .iter()
            .filter_map(|r| return_at(&r.log, step))
            .collect();
        let lambdas: Vec<f64> = method
            .runs
            .iter()
            .filter_map(|r| lambda_at(&r.log, step))
            .collect();
        let what = format!("{} step {step}", method.method.label());
        out.push(StepStats {
            step,
            runs: rets.len(),
            diverged: method.runs.len() - rets.len(),
            ret: ci_of_finite(&rets, level, &what)?,
            lambda: ci_of_finite(&lambdas, level, &what)?,
            log_lambda: ci_of_finite(&logs(&lambdas), level, &what)?,
        });
    }
    Ok(out)
}
