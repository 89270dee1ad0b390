//! What the results are to show: `[[claims]]` (each a stated test of meta against a baseline
//! the test runs, on architectures it selects) and `[aggregates]` (the bootstrap's numbers, a
//! normalisation the fixed-λ grid can give, the claims on P(meta > baseline)).

use super::checker::{p, repeats, with, Checker};
use super::Problem;
use crate::spec::error::unknown_name_notes;
use crate::spec::types::{
    AggregateBaseline, ArchitectureSelector, BestBy, ClaimKind, Delta, Normalise, PolicySpec, Spec,
};

/// `[[claims]]`: each distinct, a margin δ exactly for non-inferiority, a baseline the test
/// runs (random λ, a schedule chosen on test), architectures it selects.
pub(super) fn claims(spec: &Spec, c: &mut Checker) {
    let (pol, test) = (&spec.policy, &spec.test);
    // [[claims]]
    for (i, j) in repeats(
        spec.claims
            .iter()
            .map(|c| serde_json::to_string(c).unwrap_or_default()),
    ) {
        c.err(
            p(&["claims", &i.to_string()]),
            format!("the same claim as `claims[{j}]`"),
            "distinct claims",
        );
    }
    for (i, claim) in spec.claims.iter().enumerate() {
        let at = p(&["claims", &i.to_string()]);
        let delta_at = with(&at, "delta");
        match (claim.kind.non_inferiority(), claim.delta) {
            (true, None) => c.err(
                with(&at, "kind"),
                format!(
                    "`{}` is a non-inferiority claim without its margin δ",
                    kind_name(claim.kind)
                ),
                "`delta = <return units>` or `delta = { relative = r }`",
            ),
            (false, Some(_)) => c.err(
                delta_at.clone(),
                format!(
                    "`{}` is a superiority claim: it has no margin δ",
                    kind_name(claim.kind)
                ),
                "no `delta` (or a `meta_ge_*` kind)",
            ),
            (_, Some(Delta::Absolute(d) | Delta::Relative(d))) => c.field(delta_at, d),
            (false, None) => {}
        }
        c.field(with(&at, "replicate_fraction"), claim.replicate_fraction);
        if claim.kind.against_random() && !test.random {
            c.err(
                with(&at, "kind"),
                "compares with random λ, but `test.random` is false",
                "`test.random = true`",
            );
        }
        if claim.kind.against_schedule() {
            if test.schedule.is_empty() {
                c.err(
                    with(&at, "kind"),
                    "compares with the best schedule, but `test.schedule` is empty",
                    "at least one `[[test.schedule]]`",
                );
            }
            if claim.best_by == BestBy::Validation {
                c.err(
                    with(&at, "best_by"),
                    "schedules are not validated, so the best schedule can only be chosen on test",
                    "`best_by = \"test\"`",
                );
            }
        }
        selector(c, pol, &with(&at, "architectures"), &claim.architectures);
    }
}

/// A claim's `architectures`: labels of test architectures, or a selector that matches one.
fn selector(c: &mut Checker, pol: &PolicySpec, at: &[String], sel: &ArchitectureSelector) {
    match sel {
        ArchitectureSelector::Labels(ls) => {
            if ls.is_empty() {
                c.err(at.to_vec(), "selects no architecture", "at least one label");
            }
            let labels: Vec<String> = pol.test.iter().map(|a| a.label()).collect();
            let refs: Vec<&str> = labels.iter().map(|s| s.as_str()).collect();
            for (j, l) in ls.iter().enumerate() {
                if !labels.contains(l) {
                    c.problems.push(Problem {
                        path: with(at, j),
                        at_key: false,
                        message: format!("`{l}` is not a test architecture"),
                        notes: unknown_name_notes(l, &refs),
                    });
                }
            }
        }
        sel => {
            if !pol.test.is_empty() && !pol.test.iter().any(|a| sel.selects(pol, a)) {
                c.err(
                    at.to_vec(),
                    "selects no test architecture",
                    "a selector matching at least one test architecture",
                );
            }
        }
    }
}

/// The bounds of the bootstrap resamples of `[aggregates]` (and of `trmeta aggregate --reps`).
pub const AGGREGATE_REPS: std::ops::RangeInclusive<usize> = 100..=100_000;

/// `[aggregates]`: its numbers, a normalisation the test grid can give, and claims whose
/// baseline the test runs.
pub(super) fn aggregates(spec: &Spec, c: &mut Checker) {
    let (agg, test) = (&spec.aggregates, &spec.test);
    if !AGGREGATE_REPS.contains(&agg.reps) {
        c.err(
            p(&["aggregates", "reps"]),
            format!(
                "must be in {}..={}, found {}",
                AGGREGATE_REPS.start(),
                AGGREGATE_REPS.end(),
                agg.reps
            ),
            "a resample count such as 2000",
        );
    }
    c.field(p(&["aggregates", "level"]), agg.level);
    if let Some(g) = agg.gamma {
        c.field(p(&["aggregates", "gamma"]), g);
    }
    if agg.normalise == Some(Normalise::FixedRange) && test.fixed.len() < 2 {
        c.err(
            p(&["aggregates", "normalise"]),
            format!(
                "`fixed_range` scales by the best and worst fixed λ, but `test.fixed` has {}",
                test.fixed.len()
            ),
            "at least two `test.fixed` values, or `normalise = \"raw\"`",
        );
    }
    for (i, j) in repeats(
        agg.claims
            .iter()
            .map(|c| serde_json::to_string(c).unwrap_or_default()),
    ) {
        c.err(
            p(&["aggregates", "claims", &i.to_string()]),
            format!("the same claim as `aggregates.claims[{j}]`"),
            "distinct claims",
        );
    }
    for (i, claim) in agg.claims.iter().enumerate() {
        let at = p(&["aggregates", "claims", &i.to_string()]);
        c.field(with(&at, "above"), claim.above);
        let missing = match claim.baseline {
            AggregateBaseline::BestFixed if test.fixed.is_empty() => Some("`test.fixed` is empty"),
            AggregateBaseline::Random if !test.random => Some("`test.random` is false"),
            AggregateBaseline::BestSchedule if test.schedule.is_empty() => {
                Some("`test.schedule` is empty")
            }
            _ => None,
        };
        if let Some(why) = missing {
            c.err(
                with(&at, "baseline"),
                format!("compares with a baseline the test does not run: {why}"),
                "a baseline of the test",
            );
        }
        selector(
            c,
            &spec.policy,
            &with(&at, "architectures"),
            &claim.architectures,
        );
    }
}

/// The spec spelling of a claim kind.
fn kind_name(k: ClaimKind) -> String {
    serde_json::to_value(k)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}
