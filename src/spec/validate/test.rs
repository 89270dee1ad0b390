//! The evaluation sections: `[validation]`'s sizes and `[test]` (runs, steps, the fixed-λ
//! baselines and the schedules, the interval level).

use super::checker::{float_key, p, repeats, with, Checker};
use crate::spec::types::Spec;

/// `[validation]`'s sizes; `[test]`: runs (≥ 2), steps, the fixed-λ grid and the schedules
/// (each once), the level.
pub(super) fn test(spec: &Spec, c: &mut Checker) {
    // [validation]
    c.positive_size(&["validation", "tasks"], spec.validation.tasks);
    c.positive_size(&["validation", "runs"], spec.validation.runs);
    c.positive_size(&["validation", "steps"], spec.validation.steps);

    // [test]
    let test = &spec.test;
    if test.runs < 2 {
        c.err(
            p(&["test", "runs"]),
            format!(
                "must be at least 2 (a confidence interval needs two runs), found {}",
                test.runs
            ),
            "runs ≥ 2",
        );
    }
    c.positive_size(&["test", "steps"], test.steps);
    let mut fixed = test.fixed.clone();
    fixed.sort_by(|a, b| a.total_cmp(b));
    if test.fixed.is_empty() {
        c.err(
            p(&["test", "fixed"]),
            "empty fixed-λ baseline grid",
            "at least one λ",
        );
    }
    for (i, v) in test.fixed.iter().enumerate() {
        c.field(p(&["test", "fixed", &i.to_string()]), *v);
    }
    for (i, _) in repeats(test.fixed.iter().map(|v| float_key(*v))) {
        c.err(
            p(&["test", "fixed", &i.to_string()]),
            format!("duplicate fixed λ {}", test.fixed[i]),
            "distinct values",
        );
    }
    for (i, s) in test.schedule.iter().enumerate() {
        let at = p(&["test", "schedule", &i.to_string()]);
        c.field(with(&at, "lambda0"), s.lambda0);
        c.field(with(&at, "kappa"), s.kappa);
    }
    for (i, j) in repeats(
        test.schedule
            .iter()
            .map(|s| (float_key(s.lambda0), float_key(s.kappa))),
    ) {
        c.err(
            p(&["test", "schedule", &i.to_string()]),
            format!("the same schedule as `test.schedule[{j}]`"),
            "distinct schedules",
        );
    }
    c.field(p(&["test", "ci_level"]), test.ci_level);
}
