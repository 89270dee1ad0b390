//! Result directories side by side (`trmeta compare`, and every sweep's comparison): what
//! each directory contributes ([`Entry`]: its resolved spec's leaves, its claims' key numbers,
//! its headline per architecture), chosen from the typed rows `report::read` reads back from
//! `manifest.json`, `claims.csv` and `pooled.csv` (or `replicates.csv`).
//!
//! **A claim's key numbers.** Per claim number k: its verdict (`holds` or `fails`), the
//! decision of its binding row (`holds`, `refuted` or `undecided`; `None` from a directory
//! written before decisions), and the row its verdict is closest to losing on, the *binding*
//! architecture: the one whose interval's lower end clears its bound by the least, with meta −
//! baseline there, the interval's half-width and the margin lower − bound (negative where the
//! claim fails). A row without a paired test (no pairs) binds first.

use std::collections::BTreeMap;

/// What one results directory contributes.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The row's name (a sweep point's label, or the directory).
    pub label: String,
    /// Every leaf of the resolved spec: dotted path (array entries as `[i]`) → TOML text.
    pub spec: BTreeMap<String, String>,
    /// Per claim number, its verdict and its binding row.
    pub claims: BTreeMap<usize, ClaimKey>,
    /// Meta − best fixed λ and meta − best schedule (both chosen on test) per test
    /// architecture, pooled over the replicates (`pooled.csv`; replicate 0 of `replicates.csv`
    /// in a directory without it), in its order.
    pub headline: Vec<Headline>,
}

/// Meta against the best baselines on one architecture (pooled over the replicates).
#[derive(Clone, Debug, PartialEq)]
pub struct Headline {
    pub architecture: String,
    /// meta − best fixed λ on test: (mean difference, CI half-width).
    pub vs_best_fixed: (Option<f64>, Option<f64>),
    /// meta − best schedule on test, when the spec has schedules.
    pub vs_best_schedule: (Option<f64>, Option<f64>),
}

/// A claim's key numbers in one directory.
#[derive(Clone, Debug, PartialEq)]
pub struct ClaimKey {
    pub holds: bool,
    pub architecture: String,
    pub diff: Option<f64>,
    pub ci: Option<f64>,
    pub margin: Option<f64>,
    /// `holds`, `refuted` or `undecided` (`None` in a directory written before decisions).
    pub decision: Option<String>,
}

/// One row of `claims.csv`, as read back.
#[derive(Clone, Debug, PartialEq)]
pub struct ClaimRow {
    pub claim: usize,
    pub claim_holds: bool,
    pub architecture: String,
    pub diff: Option<f64>,
    pub ci: Option<f64>,
    pub lower: Option<f64>,
    pub bound: Option<f64>,
    /// `None` in a directory written before decisions.
    pub decision: Option<String>,
}

/// One row of `pooled.csv` (or replicate 0's of `replicates.csv`), as read back: meta − the
/// method on an architecture and the claim baselines the method is.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadlineRow {
    pub architecture: String,
    /// `;`-separated roles (`best_fixed_test;random`).
    pub roles: String,
    pub diff: Option<f64>,
    pub ci: Option<f64>,
}

/// Per claim, its verdict and binding row.
pub fn claim_keys(rows: &[ClaimRow]) -> BTreeMap<usize, ClaimKey> {
    let mut out: BTreeMap<usize, ClaimKey> = BTreeMap::new();
    for r in rows {
        let margin = match (r.lower, r.bound) {
            (Some(l), Some(b)) => Some(l - b),
            _ => None,
        };
        let key = ClaimKey {
            holds: r.claim_holds,
            architecture: r.architecture.clone(),
            diff: r.diff,
            ci: r.ci,
            margin,
            decision: r.decision.clone(),
        };
        // The binding row: no test at all first, then the smallest margin (first on ties).
        let binds_more = |old: &ClaimKey| match (key.margin, old.margin) {
            (None, Some(_)) => true,
            (Some(m), Some(o)) => m < o,
            _ => false,
        };
        match out.get(&r.claim) {
            Some(old) if !binds_more(old) => {}
            _ => {
                out.insert(r.claim, key);
            }
        }
    }
    out
}

/// Per architecture (in the rows' order), meta − best fixed and meta − best schedule on test.
pub fn headlines(rows: &[HeadlineRow]) -> Vec<Headline> {
    let mut out: Vec<Headline> = Vec::new();
    for r in rows {
        if !out.iter().any(|h| h.architecture == r.architecture) {
            out.push(Headline {
                architecture: r.architecture.clone(),
                vs_best_fixed: (None, None),
                vs_best_schedule: (None, None),
            });
        }
        let value = (r.diff, r.ci);
        if let Some(h) = out.iter_mut().find(|h| h.architecture == r.architecture) {
            for role in r.roles.split(';') {
                match role {
                    "best_fixed_test" => h.vs_best_fixed = value,
                    "best_schedule_test" => h.vs_best_schedule = value,
                    _ => {}
                }
            }
        }
    }
    out
}
