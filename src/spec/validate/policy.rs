//! `[env]`'s horizon and discount, `[policy]` (the architectures of every stage: sizes within
//! what a session can allocate, weights, each listed once) and `[inner]` (the TRPO update's
//! iteration counts and coefficients). The task distributions are [`super::task`]'s.

use super::checker::{p, repeats, with, Checker};
use super::{MAX_CG_ITERATIONS, MAX_FISHER_SUBSAMPLE, MAX_LINE_SEARCH_STEPS};
use crate::spec::types::Spec;

/// `[env]`'s horizon and discount, `[policy]`'s architectures (sizes, weights, each listed
/// once) and `[inner]`'s TRPO update.
pub(super) fn policy(spec: &Spec, c: &mut Checker) {
    // [env]
    let env = &spec.env;
    c.positive_size(&["env", "horizon"], env.horizon);
    c.field(p(&["env", "gamma"]), env.gamma);
    c.env_tasks(env);

    // [policy]
    let pol = &spec.policy;
    c.finite(p(&["policy", "init_mean"]), pol.init_mean);
    c.field(p(&["policy", "init_std"]), pol.init_std);
    if pol.train.is_empty() {
        c.err(
            p(&["policy", "train"]),
            "empty training architecture list",
            "at least one architecture",
        );
    }
    for (i, w) in pol.train.iter().enumerate() {
        let at = p(&["policy", "train", &i.to_string()]);
        c.architecture(at.clone(), &w.hidden);
        c.field(with(&at, "weight"), w.weight);
    }
    for (i, j) in repeats(pol.train.iter().map(|w| w.architecture().label())) {
        c.err(
            p(&["policy", "train", &i.to_string()]),
            format!(
                "architecture `{}` is listed twice (also at index {j}); give it a weight instead",
                pol.train[i].architecture().label()
            ),
            "distinct training architectures",
        );
    }
    if let Some(v) = &pol.validation {
        if v.is_empty() {
            c.err(
                p(&["policy", "validation"]),
                "empty validation architecture list",
                "at least one architecture (or omit the key)",
            );
        }
        for (i, a) in v.iter().enumerate() {
            c.architecture(p(&["policy", "validation", &i.to_string()]), &a.hidden);
        }
        for (i, j) in repeats(v.iter().map(|a| a.label())) {
            c.err(
                p(&["policy", "validation", &i.to_string()]),
                format!(
                    "architecture `{}` is validated twice (also at index {j})",
                    v[i].label()
                ),
                "distinct validation architectures",
            );
        }
    }
    if pol.test.is_empty() {
        c.err(
            p(&["policy", "test"]),
            "empty test architecture list",
            "at least one architecture",
        );
    }
    let mut labels: Vec<String> = Vec::new();
    for (i, a) in pol.test.iter().enumerate() {
        let at = p(&["policy", "test", &i.to_string()]);
        c.architecture(at.clone(), &a.hidden);
        let l = a.label();
        if labels.contains(&l) {
            c.err(
                at,
                format!("architecture `{l}` is tested twice"),
                "distinct test architectures",
            );
        }
        labels.push(l);
    }

    // [inner]
    let inner = &spec.inner;
    c.positive_size(&["inner", "trajectories"], inner.trajectories);
    c.positive_size(&["inner", "cg_iterations"], inner.cg_iterations);
    if inner.cg_iterations > MAX_CG_ITERATIONS {
        c.err(
            p(&["inner", "cg_iterations"]),
            format!(
                "must be at most {MAX_CG_ITERATIONS}, found {}",
                inner.cg_iterations
            ),
            "a few conjugate-gradient iterations (the customary 10)",
        );
    }
    if inner.line_search_steps > MAX_LINE_SEARCH_STEPS {
        c.err(
            p(&["inner", "line_search_steps"]),
            format!(
                "must be at most {MAX_LINE_SEARCH_STEPS}, found {}",
                inner.line_search_steps
            ),
            "a few halvings (the customary 10)",
        );
    }
    if !(1..=MAX_FISHER_SUBSAMPLE).contains(&inner.fisher_subsample) {
        c.err(
            p(&["inner", "fisher_subsample"]),
            format!(
                "must be in 1..={MAX_FISHER_SUBSAMPLE}, found {}",
                inner.fisher_subsample
            ),
            "1 (every sample, the exact product) or 5 (OpenAI Baselines' every fifth)",
        );
    }
    c.field(p(&["inner", "cg_damping"]), inner.cg_damping);
    c.field(p(&["inner", "cg_tolerance"]), inner.cg_tolerance);
    c.field(p(&["inner", "gae_lambda"]), inner.gae_lambda);
}
