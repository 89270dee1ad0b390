//! The meta-learning sections: `[meta]` (the λ range, 0 < min < max, and the grid Λ within it;
//! the metafeature estimators' k and sample cap; the discount), `[dataset]`'s sizes and
//! `[fqi]` (the (H, ψ) grid, each value once; the forest; the excluded Table 1 metafeatures).

use super::checker::{float_key, p, repeats, Checker};
use super::{Problem, MAX_SIZE};
use crate::spec::error::unknown_name_notes;
use crate::spec::types::{LambdaGrid, MaxFeatures, SamplingName, Spec};

/// `[meta]`: the λ range (0 < min < max), the grid Λ within it, the estimators' k and sample
/// cap; `[dataset]`'s sizes; `[fqi]`: the (H, ψ) grid, the forest and the excluded
/// metafeatures.
pub(super) fn meta(spec: &Spec, c: &mut Checker) {
    // [meta]
    let meta = &spec.meta;
    let range = meta.lambda;
    let which = match range.sampling {
        SamplingName::Uniform => "uniform",
        SamplingName::LogUniform => "log_uniform",
    };
    let at = p(&["meta", "lambda", which]);
    let range_ok = if !(range.min.is_finite() && range.max.is_finite()) {
        c.err(
            at,
            format!(
                "bounds must be finite, found [{}, {}]",
                range.min, range.max
            ),
            "finite bounds",
        );
        false
    } else if range.min <= 0.0 {
        c.err(
            at,
            format!(
                "λ is a KL bound: min must be > 0, found [{}, {}]",
                range.min, range.max
            ),
            "0 < min < max",
        );
        false
    } else if range.min >= range.max {
        c.err(
            at,
            format!("min must be < max, found [{}, {}]", range.min, range.max),
            "`[min, max]` with min < max",
        );
        false
    } else {
        true
    };
    match &meta.grid {
        LambdaGrid::List(vs) => {
            c.lambda_list(p(&["meta", "grid"]), vs, "λ grid");
            if range_ok {
                for (i, v) in vs.iter().enumerate() {
                    if v.is_finite() && (*v < range.min || *v > range.max) {
                        c.err(
                            p(&["meta", "grid", &i.to_string()]),
                            format!(
                                "λ = {v} lies outside the λ range [{}, {}]",
                                range.min, range.max
                            ),
                            "grid values within the λ range `meta.lambda`",
                        );
                    }
                }
            }
        }
        LambdaGrid::Count(count) => {
            if *count < 2 {
                c.err(
                    p(&["meta", "grid", "count"]),
                    format!("must be at least 2 (both ends of the λ range), found {count}"),
                    "count ≥ 2",
                );
            } else if *count > MAX_SIZE {
                c.err(
                    p(&["meta", "grid", "count"]),
                    format!("must be at most {MAX_SIZE}, found {count}"),
                    "a size a plan can hold",
                );
            }
        }
    }
    c.positive_size(&["meta", "knn_k"], meta.knn_k);
    if meta.sample_cap <= meta.knn_k {
        c.err(
            p(&["meta", "sample_cap"]),
            format!(
                "must exceed knn_k = {}, found {}",
                meta.knn_k, meta.sample_cap
            ),
            "more samples than neighbours",
        );
    }
    c.field(p(&["meta", "discount"]), meta.discount);

    // [dataset]
    c.positive_size(&["dataset", "sessions"], spec.dataset.sessions);
    c.positive_size(&["dataset", "steps"], spec.dataset.steps);

    // [fqi]
    let fqi = &spec.fqi;
    if fqi.horizon.is_empty() {
        c.err(
            p(&["fqi", "horizon"]),
            "empty FQI horizon grid",
            "at least one horizon H ≥ 1",
        );
    }
    for (i, h) in fqi.horizon.iter().enumerate() {
        if *h == 0 {
            c.err(
                p(&["fqi", "horizon", &i.to_string()]),
                "FQI horizon must be at least 1, found 0",
                "H ≥ 1",
            );
        }
    }
    for (i, _) in repeats(fqi.horizon.iter().copied()) {
        c.err(
            p(&["fqi", "horizon", &i.to_string()]),
            format!("duplicate horizon {}", fqi.horizon[i]),
            "distinct values",
        );
    }
    if fqi.min_split.is_empty() {
        c.err(
            p(&["fqi", "min_split"]),
            "empty FQI min-split grid",
            "at least one ψ in (0, 1]",
        );
    }
    for (i, m) in fqi.min_split.iter().enumerate() {
        c.field(p(&["fqi", "min_split", &i.to_string()]), *m);
    }
    for (i, _) in repeats(fqi.min_split.iter().map(|m| float_key(*m))) {
        c.err(
            p(&["fqi", "min_split", &i.to_string()]),
            format!("duplicate min_split {}", fqi.min_split[i]),
            "distinct values",
        );
    }
    c.positive_size(&["fqi", "trees"], fqi.trees);
    if fqi.max_features == MaxFeatures::Count(0) {
        c.err(
            p(&["fqi", "max_features"]),
            "must be at least 1, found 0",
            "\"all\", \"sqrt\" or a positive integer",
        );
    }

    let names = &crate::metafeatures::NAMES;
    for (i, name) in fqi.exclude_features.iter().enumerate() {
        let at = p(&["fqi", "exclude_features", &i.to_string()]);
        if !names.contains(&name.as_str()) {
            c.problems.push(Problem {
                path: at,
                at_key: false,
                message: format!("`{name}` is not a Table 1 metafeature"),
                notes: unknown_name_notes(name, names),
            });
        } else if fqi.exclude_features[..i].contains(name) {
            c.err(at, format!("`{name}` is excluded twice"), "each name once");
        }
    }
    if fqi.exclude_features.len() >= names.len()
        && names
            .iter()
            .all(|n| fqi.exclude_features.iter().any(|e| e == n))
    {
        c.err(
            p(&["fqi", "exclude_features"]),
            "excludes every metafeature: the meta-model would see only λ",
            "at most 19 of the 20 names",
        );
    }
}
