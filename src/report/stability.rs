//! `compare.md`'s section on how stable the verdicts are across master seeds (the numbers are
//! [`crate::analysis::stability`]'s): shown when the entries differ in the spec's `seed` alone.

use std::fmt::Write as _;

use crate::analysis::compare::Entry;
use crate::analysis::stability::{seeds_only, stability};

use super::fmt::{fmt_sig, DIGITS};
use super::table::{Cell, Table};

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
    use crate::analysis::compare::{ClaimKey, Entry};
    use crate::analysis::stability::{seeds_only, stability};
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
