//! The statistics of sessions over their steps: per (architecture, method, step) the CI of
//! the returns and of λ over the runs, meta's curve pooled over the replicates, and the
//! interval of a validation candidate's scores. (A session's values at a step, its score and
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
//!   no finite value the mean and CI cells are empty; with one, the CI half-width is 0
//!   ([`crate::stats::finite`]).
//! - CI half-widths are two-sided Student t at `test.ci_level`: `t_{(1+level)/2, n−1}·s/√n`.
//! - A session's score (validation, summary, claims) is [`crate::outcome::queries::score`]:
//!   the mean of its curve (`mean_return`) or its last value (`final_return`), −∞ for a
//!   session that stopped on a non-finite value. Summary CIs are over the finite scores, and
//!   the diverged ones are counted; paired differences use the runs where both methods are
//!   finite. The best fixed λ *on test* is chosen like the validation's (highest mean score,
//!   −∞ counted, ties to the smaller λ), by the validation criterion.
//! - Meta's pooled curve (with replicates) is, at each step, the crossed design of meta's
//!   returns (and of ln λ, for the λ band) over replicates × runs, the runs finite in every
//!   replicate ([`crate::stats::crossed_finite`]).

use crate::outcome::queries::{lambda_at, return_at};
use crate::outcome::{CandidateScore, Outcome, TestMethod};
use crate::stats::finite::{ci_of_finite, crossed_as_ci, crossed_finite, finite_part, logs};
use crate::stats::Ci;

use super::error::{stats, AnalysisError};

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

/// The curve statistics of one method at steps 0..=`steps`.
pub fn curve_stats(
    method: &TestMethod,
    steps: usize,
    level: f64,
) -> Result<Vec<StepStats>, AnalysisError> {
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
            ret: ci_of_finite(&rets, level).map_err(stats(&what))?,
            lambda: ci_of_finite(&lambdas, level).map_err(stats(&what))?,
            log_lambda: ci_of_finite(&logs(&lambdas), level).map_err(stats(&what))?,
        });
    }
    Ok(out)
}

/// Meta's curve on test architecture `a` pooled over replicates: at each step, the crossed
/// design of meta's returns (and of ln λ, for the λ band) over replicates × runs, the runs
/// finite in every replicate (`runs` counts them, `diverged` the others). `None` with one
/// replicate.
pub fn pooled_meta_curve(
    outcome: &Outcome,
    a: usize,
) -> Result<Option<Vec<StepStats>>, AnalysisError> {
    let views = outcome.replicate_views();
    if views.len() < 2 {
        return Ok(None);
    }
    let level = outcome.ci_level;
    let metas: Vec<&TestMethod> = views.iter().filter_map(|v| v.meta(a)).collect();
    let at = |f: &dyn Fn(&TestMethod) -> Vec<f64>| -> Vec<Vec<f64>> {
        metas.iter().map(|m| f(m)).collect()
    };
    let total = metas.iter().map(|m| m.runs.len()).min().unwrap_or(0);
    let mut out = Vec::with_capacity(outcome.test_steps + 1);
    for step in 0..=outcome.test_steps {
        let what = format!("pooled meta step {step}");
        let rets = at(&|m| {
            m.runs
                .iter()
                .map(|r| return_at(&r.log, step).unwrap_or(f64::NAN))
                .collect()
        });
        // Each run's ln λ (NaN without a positive λ): the pooled geometric mean and its band.
        let lambdas = at(&|m| {
            m.runs
                .iter()
                .map(|r| lambda_at(&r.log, step).unwrap_or(f64::NAN))
                .collect()
        });
        let logs: Vec<Vec<f64>> = lambdas
            .iter()
            .map(|row| {
                row.iter()
                    .map(|&x| if x > 0.0 { libm::log(x) } else { f64::NAN })
                    .collect()
            })
            .collect();
        let ret = crossed_finite(&rets, level).map_err(stats(&what))?;
        let lambda = crossed_finite(&lambdas, level).map_err(stats(&what))?;
        let log_lambda = crossed_finite(&logs, level).map_err(stats(&what))?;
        let runs = ret.map_or(0, |(c, _)| c.runs);
        out.push(StepStats {
            step,
            runs,
            diverged: total - runs,
            ret: ret.map(|(c, _)| crossed_as_ci(&c)),
            lambda: lambda.map(|(c, _)| crossed_as_ci(&c)),
            log_lambda: log_lambda.map(|(c, _)| crossed_as_ci(&c)),
        });
    }
    Ok(Some(out))
}

/// A validation candidate's sessions: how many diverged, and the CI of its finite scores.
pub fn candidate_ci(c: &CandidateScore, level: f64) -> Result<(usize, Option<Ci>), AnalysisError> {
    let (finite, diverged) = finite_part(&c.scores);
    let what = format!("validation of {}", c.candidate.label());
    let ci = ci_of_finite(&finite, level).map_err(stats(&what))?;
    Ok((diverged, ci))
}
