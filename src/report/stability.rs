//! How stable the verdicts are across master seeds: the section `compare.md` gains when its
//! entries differ in the spec's `seed` alone (a sweep over the master seed, each point the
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

use std::fmt::Write as _;

use super::compare::Entry;
use super::fmt::{fmt_sig, DIGITS};
use super::table::{Cell, Table};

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
        let mean = est.iter().map(|e| e.0).sum::<f64>() / n;
        let sd = if est.len() >= 2 {
            (est.iter().map(|e| (e.0 - mean) * (e.0 - mean)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            f64::NAN
        };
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

/// The section of `compare.md` (empty unless the entries differ in `seed` alone and there
/// are at least two).
pub fn section(entries: &[Entry]) -> String {
    if entries.len() < 2 || !seeds_only(entries) {
        return String::new();
    }
    let rows = stability(entries);
    if rows.is_empty() {
        return String::new();
    }
    let mut o = String::new();
    let _ = writeln!(
        o,
        "\n## Across the seeds\n\n{} points differing in the master seed alone: per claim, how often \
         it holds (refuted / undecided where the points say), the spread of its estimate meta − \
         baseline on the binding row, the mean half-width of its intervals, and in how many points \
         the interval covers the mean of the estimates over the seeds (a calibrated interval at \
         level ℓ covers it in about ℓ of them):\n",
        entries.len()
    );
    let mut t = Table::new(&[
        "claim",
        "holds",
        "refuted",
        "undecided",
        "estimate: mean",
        "sd",
        "range",
        "mean half-width",
        "covers the mean",
    ]);
    let of = |x: usize, n: usize| format!("{x} of {n}");
    let num = |x: f64| fmt_sig(x, DIGITS);
    for r in rows {
        let opt = |x: Option<usize>| x.map_or_else(|| "—".into(), |x| of(x, r.points));
        // Every row has the header's width.
        let _ = t.push(vec![
            Cell::from(r.claim),
            Cell::Text(of(r.holds, r.points)),
            Cell::Text(opt(r.refuted)),
            Cell::Text(opt(r.undecided)),
            Cell::Text(num(r.mean)),
            Cell::Text(num(r.sd)),
            Cell::Text(format!("[{}, {}]", num(r.min), num(r.max))),
            Cell::Text(num(r.mean_half_width)),
            Cell::Text(r.covering.map_or_else(
                || "— (binding architecture varies)".into(),
                |c| of(c, r.estimates),
            )),
        ]);
    }
    o.push_str(&t.to_markdown());
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::compare::ClaimKey;
    use std::collections::BTreeMap;

    fn entry(seed: u64, other: &str, diff: f64, ci: f64, holds: bool) -> Entry {
        let mut spec = BTreeMap::new();
        spec.insert("seed".to_string(), seed.to_string());
        spec.insert("name".to_string(), other.to_string());
        let mut claims = BTreeMap::new();
        claims.insert(
            1,
            ClaimKey {
                holds,
                architecture: "linear".into(),
                diff: Some(diff),
                ci: Some(ci),
                margin: Some(diff - ci),
                decision: Some(if holds { "holds" } else { "undecided" }.into()),
            },
        );
        Entry {
            label: format!("p{seed}"),
            spec,
            claims,
            headline: Vec::new(),
        }
    }

    #[test]
    fn counts_spread_and_coverage_by_hand() {
        // Estimates 1, 2, 6 (mean 3, sd √7), half-widths 1, 1.5, 2: the intervals [0, 2],
        // [0.5, 3.5], [4, 8]; the second alone covers 3.
        let e = [
            entry(1, "x", 1.0, 1.0, false),
            entry(2, "x", 2.0, 1.5, true),
            entry(3, "x", 6.0, 2.0, true),
        ];
        assert!(seeds_only(&e));
        let s = &stability(&e)[0];
        assert_eq!(
            (s.points, s.holds, s.undecided, s.refuted),
            (3, 2, Some(1), Some(0))
        );
        assert_eq!(
            (s.mean, s.min, s.max, s.mean_half_width),
            (3.0, 1.0, 6.0, 1.5)
        );
        assert!((s.sd - 7f64.sqrt()).abs() < 1e-15);
        assert_eq!(s.covering, Some(1));
        let md = section(&e);
        assert!(
            md.contains("## Across the seeds") && md.contains("1 of 3"),
            "{md}"
        );
        // Points that differ in more than the seed are not replicates: no section.
        let mixed = [entry(1, "x", 1.0, 1.0, true), entry(2, "y", 2.0, 1.0, true)];
        assert!(!seeds_only(&mixed) && section(&mixed).is_empty());
    }
}
