//! The intervals over the *finite* values of a sample, the one place every caller (curves,
//! the validation table, the summary, the claims, the replicates) reaches for: a CI of the
//! finite values, a paired difference over the pairs where both are finite, run-by-run
//! differences, and the crossed design over the runs finite in every replicate.
//!
//! - A value is *missing* when it is non-finite (a diverged session, a step a run did not
//!   reach): means and CIs are over the finite values only, in order (`sum / n`, summed left
//!   to right; when every value is the same, exactly that value). With no finite value there
//!   is no interval (`None`); with one, the CI half-width is 0.
//! - CI half-widths are two-sided Student t at `level`: `t_{(1+level)/2, n−1}·s/√n`
//!   ([`super::student`]); the crossed design's is [`super::crossed`]'s.
//!
//! Plain slices in, plain structs out; errors are [`StatsError`], which the callers name.

use super::crossed::{crossed, CrossedCi};
use super::student::{mean_ci, paired, Ci, Paired, StatsError};

/// The finite values of `xs` and how many were not finite.
pub fn finite_part(xs: &[f64]) -> (Vec<f64>, usize) {
    let finite: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let dropped = xs.len() - finite.len();
    (finite, dropped)
}

/// The CI of the finite values of `xs` (`None` when there are none). When they are all the
/// same value, that value exactly with half-width 0 (a fixed λ's column reads `0.1`, not the
/// rounding of `(0.1 + 0.1 + 0.1) / 3`).
pub fn ci_of_finite(xs: &[f64], level: f64) -> Result<Option<Ci>, StatsError> {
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
    mean_ci(&finite, level).map(Some)
}

/// Paired `a − b` over the indices where both are finite (`None` when there are none).
pub fn paired_finite(a: &[f64], b: &[f64], level: f64) -> Result<Option<Paired>, StatsError> {
    let (x, y): (Vec<f64>, Vec<f64>) = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .unzip();
    if x.is_empty() {
        return Ok(None);
    }
    paired(&x, &y, level).map(Some)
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
/// divergence means (see `analysis::claims`). A design without a replicate dimension — one
/// row, or rows that are bit for bit the same (a baseline shared by every replicate, meta's
/// step 0) — is the t-interval over its runs ([`CrossedCi::one_replicate`]), `replicates`
/// still counting the rows.
pub fn crossed_finite(
    rows: &[Vec<f64>],
    level: f64,
) -> Result<Option<(CrossedCi, usize)>, StatsError> {
    let runs = rows.iter().map(Vec::len).min().unwrap_or(0);
    let complete: Vec<usize> = (0..runs)
        .filter(|&j| rows.iter().all(|row| row[j].is_finite()))
        .collect();
    if complete.is_empty() {
        return Ok(None);
    }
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
        let p = paired(&design[0], &zeros, level)?;
        CrossedCi {
            replicates: rows.len(),
            ..CrossedCi::one_replicate(&p, level)
        }
    } else {
        crossed(&design, level)?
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

/// The natural logarithms of the positive values of `xs` (λ is positive; a non-positive
/// value would have no logarithm and is left out, as a non-finite one would be).
pub fn logs(xs: &[f64]) -> Vec<f64> {
    xs.iter()
        .filter(|x| **x > 0.0)
        .map(|x| libm::log(*x))
        .collect()
}
