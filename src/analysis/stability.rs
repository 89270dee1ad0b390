//! How stable the verdicts are across master seeds, for entries that differ in the spec's
//! `seed` alone (`compare.md` gains a section of it, `report::stability`) (a sweep over the master seed, each point the
//! same experiment drawn anew: meta-datasets, fits, validation *and* test tasks).
//!
//! Per claim, over the N points: how often it holds (and, where `claims.csv` says so, is
//! refuted or undecided); the spread of its estimate (meta − baseline on the binding row:
//! mean, standard deviation, range) and the mean half-width of its intervals; and the
//! **coverage** — in how many points the interval `estimate ± half-width` contains the mean of
//! the N estimates. The mean over seeds stands in for the quantity every point estimates, so
//! a calibrated interval at level ℓ covers it in about ℓ·N points (a little more: the mean
//! over seeds is itself closer to each point than the true value is, by a factor of about
//! √((N−1)/N) in standard deviation). Coverage is counted only where every point's binding
//! row is the same architecture.

use crate::stats::student::mean_sd;

use super::compare::Entry;

/// Whether `entries` differ in the master seed and in nothing else of their specs.
pub fn seeds_only(entries: &[Entry]) -> bool {
    let Some(first) = entries.first() else {
        return false;
    };
    let keys: std::collections::BTreeSet<&String> =
        entries.iter().flat_map(|e| e.spec.keys()).collect();
    let differs = |k: &String| entries.iter().any(|e| e.spec.get(k) != first.spec.get(k));
    let moving: Vec<&String> = keys.into_iter().filter(|k| differs(k)).collect();
    moving.len() == 1 && moving[0] == "seed"
}

/// One claim's numbers across the points.
#[derive(Clone, Debug, PartialEq)]
pub struct ClaimStability {
    pub claim: usize,
    /// Points with the claim, and how many of them it holds, is refuted or undecided in
    /// (the last two `None` when some point's `claims.csv` has no decisions).
    pub points: usize,
    pub holds: usize,
    pub refuted: Option<usize>,
    pub undecided: Option<usize>,
    /// Over the points with an estimate: their mean, sample standard deviation, range and
    /// mean half-width.
    pub estimates: usize,
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    pub mean_half_width: f64,
    /// Points whose interval contains `mean` (`None` when the binding architecture varies).
    pub covering: Option<usize>,
}

/// Per claim number present in any entry, its stability over the entries.
pub fn stability(entries: &[Entry]) -> Vec<ClaimStability> {
    let claims: std::collections::BTreeSet<usize> = entries
        .iter()
        .flat_map(|e| e.claims.keys().copied())
        .collect();
    let mut out = Vec::new();
    for k in claims {
        let keys: Vec<_> = entries.iter().filter_map(|e| e.claims.get(&k)).collect();
        let count = |d: &str| -> Option<usize> {
            keys.iter()
                .map(|c| c.decision.as_deref().map(|x| usize::from(x == d)))
                .sum()
        };
        let est: Vec<(f64, f64)> = keys
            .iter()
            .filter_map(|c| Some((c.diff?, c.ci?)))
            .filter(|(d, h)| d.is_finite() && h.is_finite())
            .collect();
        let n = est.len() as f64;
        let (mean, sd) = mean_sd(&est.iter().map(|e| e.0).collect::<Vec<_>>());
        let sd = if est.len() >= 2 { sd } else { f64::NAN };
        let same_arch = keys
            .windows(2)
            .all(|w| w[0].architecture == w[1].architecture);
        out.push(ClaimStability {
            claim: k,
            points: keys.len(),
            holds: keys.iter().filter(|c| c.holds).count(),
            refuted: count("refuted"),
            undecided: count("undecided"),
            estimates: est.len(),
            mean,
            sd,
            min: est.iter().map(|e| e.0).fold(f64::INFINITY, f64::min),
            max: est.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max),
            mean_half_width: est.iter().map(|e| e.1).sum::<f64>() / n,
            covering: (same_arch && !est.is_empty()).then(|| {
                est.iter()
                    .filter(|(d, h)| d - h <= mean && mean <= d + h)
                    .count()
            }),
        });
    }
    out
}
