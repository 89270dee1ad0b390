//! How decided a claim's test is, and how many test runs would decide it.
//!
//! A claim's test compares the interval of meta − baseline with a bound (−δ for
//! non-inferiority, 0 for superiority). The verdict is `holds` when the lower end is above the
//! bound; otherwise it fails, and there are two ways to fail:
//!
//! - **refuted**: the whole interval is below the bound (upper end < bound): the runs made
//!   show meta short of it;
//! - **undecided**: the interval straddles the bound: the runs made cannot tell.
//!
//! For an undecided test, the estimated variance components project the half-width to a
//! larger design ([`crate::stats::crossed::CrossedCi::half_width_at`]) and give the smallest one found
//! whose half-width would fall below |estimate − bound|, *if the estimate stayed where it is*
//! — a planning figure, not a promise: first more test runs at the same replicates
//! ([`crate::stats::crossed::runs_to_decide`]); when the replicate variance alone keeps the
//! half-width above the gap, more replicates at the same runs; when neither alone closes it,
//! both scaled by the same factor ([`crate::stats::crossed::scale_to_decide`]). With one replicate
//! the replicate variance is not seen, so the figure assumes there is none.

use crate::stats::crossed::{replicates_to_decide, runs_to_decide, scale_to_decide, CrossedCi};
use crate::stats::StatsError;

/// Where an interval stands against a claim's bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    Holds,
    Refuted,
    Undecided,
}

impl Decision {
    /// `holds`, `refuted`, `undecided`.
    pub fn name(self) -> &'static str {
        match self {
            Decision::Holds => "holds",
            Decision::Refuted => "refuted",
            Decision::Undecided => "undecided",
        }
    }
}

/// A test's decision and, when undecided, what would decide it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decisiveness {
    pub decision: Decision,
    /// The design it was decided on.
    pub replicates: usize,
    pub runs: usize,
    /// The half-width achieved.
    pub half_width: f64,
    /// Undecided only: the design found to decide it (see the module doc), its test runs
    /// and its replicates; `None` when no design up to [`crate::stats::crossed::MAX_RUNS`] runs does.
    pub runs_to_decide: Option<usize>,
    pub replicates_to_decide: Option<usize>,
}

/// The decision of `ci` against `bound`, with the runs (or replicates) that would decide an
/// undecided one.
pub fn decisiveness(ci: &CrossedCi, bound: f64) -> Result<Decisiveness, StatsError> {
    let decision = if ci.lo() > bound {
        Decision::Holds
    } else if ci.hi() < bound {
        Decision::Refuted
    } else {
        Decision::Undecided
    };
    let mut d = Decisiveness {
        decision,
        replicates: ci.replicates,
        runs: ci.runs,
        half_width: ci.half_width,
        runs_to_decide: None,
        replicates_to_decide: None,
    };
    if decision == Decision::Undecided {
        let gap = (ci.mean - bound).abs();
        let (r, n) = (ci.replicates, ci.runs);
        let design = if let Some(n2) = runs_to_decide(ci, r, gap)? {
            Some((r, n2))
        } else if r < 2 {
            None
        } else if let Some(r2) = replicates_to_decide(ci, n, gap)? {
            Some((r2, n))
        } else {
            scale_to_decide(ci, gap)?.map(|k| (r * k, n * k))
        };
        d.replicates_to_decide = design.map(|(r, _)| r);
        d.runs_to_decide = design.map(|(_, n)| n);
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::paired;

    #[test]
    fn one_replicate_runs_to_decide_match_the_paired_t_interval() {
        // Differences with mean 0.1 and s = 1 over 10 runs: undecided against 0; the fewest n
        // with t_{n−1}·1/√n < 0.1 is the answer (t ≈ 1.645 for large n: n ≈ 271).
        let a: Vec<f64> = (0..10)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let b: Vec<f64> = a.iter().map(|_| 0.0).collect();
        let p = paired(&a, &b, 0.9).unwrap();
        let mut ci = CrossedCi::one_replicate(&p, 0.9);
        ci.mean = 0.1;
        let d = decisiveness(&ci, 0.0).unwrap();
        assert_eq!(d.decision, Decision::Undecided);
        let n = d.runs_to_decide.unwrap();
        let s = p.std_dev;
        let half = |n: usize| {
            crate::stats::t_quantile(0.95, (n - 1) as f64).unwrap() * s / (n as f64).sqrt()
        };
        assert!(half(n) < 0.1 && half(n - 1) >= 0.1, "n = {n}");
        // Decided ones carry no count.
        ci.mean = 5.0;
        assert_eq!(decisiveness(&ci, 0.0).unwrap().decision, Decision::Holds);
        ci.mean = -5.0;
        let r = decisiveness(&ci, 0.0).unwrap();
        assert_eq!((r.decision, r.runs_to_decide), (Decision::Refuted, None));
    }
}
