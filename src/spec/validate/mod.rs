//! Checks a deserialized spec beyond types: sizes, ranges, grids, task parameter names and
//! claims. Each problem carries the key path of the value at fault, so the caller can point
//! at the text that supplied it. The task distributions' checks, against the environments'
//! own parameter rules, are in [`task`].

mod task;

use super::error::unknown_name_notes;
use super::types::*;

/// One semantic problem.
pub(crate) struct Problem {
    /// Key path (array indices as numbers).
    pub path: Vec<String>,
    /// Point at the key itself rather than its value (unknown names).
    pub at_key: bool,
    pub message: String,
    pub notes: Vec<String>,
}

/// An interval of real numbers a float field must lie in (besides being finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Interval {
    pub lo: f64,
    /// Whether `lo` itself is excluded.
    pub lo_open: bool,
    /// `f64::INFINITY` when unbounded above.
    pub hi: f64,
    pub hi_open: bool,
    /// What the error's note calls a valid value.
    pub expected: &'static str,
}

impl Interval {
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        above && below
    }

    /// `> 0`, `≥ 0`, `in (0, 1]`: how the error message states the interval.
    fn describe(&self) -> String {
        if self.hi.is_infinite() {
            format!("{} {}", if self.lo_open { ">" } else { "≥" }, self.lo)
        } else {
            format!(
                "in {}{}, {}{}",
                if self.lo_open { "(" } else { "[" },
                self.lo,
                self.hi,
                if self.hi_open { ")" } else { "]" }
            )
        }
    }
}

const POSITIVE: Interval = Interval {
    lo: 0.0,
    lo_open: true,
    hi: f64::INFINITY,
    hi_open: true,
    expected: "a positive number",
};
const NON_NEGATIVE: Interval = Interval {
    lo_open: false,
    expected: "a non-negative number",
    ..POSITIVE
};
const UNIT_OPEN_CLOSED: Interval = Interval {
    lo: 0.0,
    lo_open: true,
    hi: 1.0,
    hi_open: false,
    expected: "a number in (0, 1]",
};

/// The interval of every float field with one, by its path (`[]` for any list index). The
/// validator checks these fields through this table ([`Checker::field`]) and the JSON Schema
/// states the same bounds (`minimum`, `exclusiveMinimum`, …), so an editor and `trmeta
/// validate` agree. Fields not here are checked only for finiteness (task parameters have
/// per-environment rules, `meta.lambda` a cross-field one).
pub(crate) const FLOAT_RANGES: &[(&str, Interval)] = &[
    ("env.gamma", UNIT_OPEN_CLOSED),
    ("policy.init_std", POSITIVE),
    ("policy.train[].weight", POSITIVE),
    ("inner.cg_damping", NON_NEGATIVE),
    ("inner.cg_tolerance", NON_NEGATIVE),
    (
        "inner.gae_lambda",
        Interval {
            lo_open: false,
            expected: "a number in [0, 1]",
            ..UNIT_OPEN_CLOSED
        },
    ),
    ("meta.discount", UNIT_OPEN_CLOSED),
    // Implied by the λ range's own check (0 < min < max), not checked through this table.
    ("meta.lambda.uniform[]", POSITIVE),
    ("meta.lambda.log_uniform[]", POSITIVE),
    ("meta.grid[]", POSITIVE),
    ("fqi.min_split[]", UNIT_OPEN_CLOSED),
    ("test.fixed[]", POSITIVE),
    ("test.schedule[].lambda0", POSITIVE),
    ("test.schedule[].kappa", UNIT_OPEN_CLOSED),
    (
        "test.ci_level",
        Interval {
            hi_open: true,
            expected: "a level such as 0.90",
            ..UNIT_OPEN_CLOSED
        },
    ),
    (
        "aggregates.level",
        Interval {
            hi_open: true,
            expected: "a level such as 0.95",
            ..UNIT_OPEN_CLOSED
        },
    ),
    (
        "aggregates.claims[].above",
        Interval {
            lo_open: false,
            hi_open: true,
            expected: "a probability in [0, 1) such as 0.5",
            ..UNIT_OPEN_CLOSED
        },
    ),
    (
        "claims[].delta",
        Interval {
            expected: "a non-negative margin",
            ..NON_NEGATIVE
        },
    ),
    (
        "claims[].replicate_fraction",
        Interval {
            expected: "a fraction such as 0.8",
            ..UNIT_OPEN_CLOSED
        },
    ),
];

/// `["test", "fixed", "2"]` → `test.fixed[]`: the [`FLOAT_RANGES`] key of a path.
fn range_key(path: &[String]) -> String {
    let mut key = String::new();
    for seg in path {
        if seg.parse::<usize>().is_ok() {
            key.push_str("[]");
        } else {
            if !key.is_empty() {
                key.push('.');
            }
            key.push_str(seg);
        }
    }
    key
}

struct Checker {
    problems: Vec<Problem>,
}

fn p(path: &[&str]) -> Vec<String> {
    path.iter().map(|s| s.to_string()).collect()
}

fn with(path: &[String], seg: impl ToString) -> Vec<String> {
    let mut v = path.to_vec();
    v.push(seg.to_string());
    v
}

impl Checker {
    fn err(&mut self, path: Vec<String>, message: impl Into<String>, expected: &str) {
        let notes = if expected.is_empty() {
            vec![]
        } else {
            vec![format!("expected {expected}")]
        };
        self.problems.push(Problem {
            path,
            at_key: false,
            message: message.into(),
            notes,
        });
    }

    fn positive_size(&mut self, path: &[&str], v: usize) {
        if v == 0 {
            self.err(p(path), "must be at least 1, found 0", "a positive integer");
        } else if v > MAX_SIZE {
            self.err(
                p(path),
                format!("must be at most {MAX_SIZE}, found {v}"),
                "a size a plan can hold",
            );
        }
    }

    fn finite(&mut self, path: Vec<String>, v: f64) -> bool {
        if !v.is_finite() {
            self.err(
                path,
                format!("must be a finite number, found {v}"),
                "a finite number",
            );
            return false;
        }
        true
    }

    /// A float field: finite, and inside its [`FLOAT_RANGES`] interval when it has one.
    fn field(&mut self, path: Vec<String>, v: f64) {
        if !self.finite(path.clone(), v) {
            return;
        }
        let key = range_key(&path);
        if let Some((_, range)) = FLOAT_RANGES.iter().find(|(k, _)| *k == key) {
            if !range.contains(v) {
                self.err(
                    path,
                    format!("must be {}, found {v}", range.describe()),
                    range.expected,
                );
            }
        }
    }

    fn architecture(&mut self, path: Vec<String>, hidden: &[usize]) {
        if hidden.len() > MAX_HIDDEN_LAYERS {
            self.err(
                with(&path, "hidden"),
                format!(
                    "at most {MAX_HIDDEN_LAYERS} hidden layers, found {}",
                    hidden.len()
                ),
                "a policy network a session can train",
            );
        }
        for (i, h) in hidden.iter().enumerate() {
            if *h == 0 || *h > MAX_HIDDEN_WIDTH {
                self.err(
                    with(&with(&path, "hidden"), i),
                    format!("hidden-layer width must be in 1..={MAX_HIDDEN_WIDTH}, found {h}"),
                    "a positive width a session can allocate",
                );
            }
        }
    }

    fn lambda_list(&mut self, path: Vec<String>, values: &[f64], what: &str) {
        if values.is_empty() {
            self.err(path, format!("empty {what}"), "at least one value");
            return;
        }
        for (i, v) in values.iter().enumerate() {
            self.field(with(&path, i), *v);
        }
        for (i, j) in repeats(values.iter().map(|v| float_key(*v))) {
            self.err(
                with(&path, i),
                format!(
                    "duplicate value {} in {what} (also at index {j})",
                    values[i]
                ),
                "distinct values",
            );
        }
    }
}

/// The indices of the items equal (by `key`) to an earlier one, with that earlier index: one
/// pass with a hash set, so a list of a million values is checked in linear time.
fn repeats<K: std::hash::Hash + Eq>(keys: impl IntoIterator<Item = K>) -> Vec<(usize, usize)> {
    let mut first: std::collections::HashMap<K, usize> = std::collections::HashMap::new();
    let mut out = Vec::new();
    for (i, k) in keys.into_iter().enumerate() {
        match first.entry(k) {
            std::collections::hash_map::Entry::Occupied(e) => out.push((i, *e.get())),
            std::collections::hash_map::Entry::Vacant(e) => {
                e.insert(i);
            }
        }
    }
    out
}

/// A float as a set key: its bits, with −0 read as 0 (the two compare equal).
fn float_key(v: f64) -> u64 {
    if v == 0.0 {
        0
    } else {
        v.to_bits()
    }
}

/// All semantic problems of `spec` (empty when valid).
pub(crate) fn validate(spec: &Spec) -> Vec<Problem> {
    let mut c = Checker {
        problems: Vec::new(),
    };

    if spec.name.is_empty()
        || !spec
            .name
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
    {
        c.err(
            p(&["name"]),
            format!("`{}` is not a valid name", spec.name),
            "letters, digits, `_` or `-` (it names a directory)",
        );
    }

    // Top-level `[sweeps]` are taken out before this point: one here came from a profile or
    // a `--set`, where it would silently do nothing.
    if !spec.sweeps.is_empty() {
        c.err(
            p(&["sweeps"]),
            "sweeps belong at the top level of the spec file, not in a profile or a --set",
            "a `[sweeps.NAME]` table beside `[profiles]`, run with `--sweep NAME`",
        );
    }

    if spec.replicates == 0 {
        c.err(
            p(&["replicates"]),
            "must be at least 1, found 0",
            "a positive integer",
        );
    } else if spec.replicates > MAX_REPLICATES {
        c.err(
            p(&["replicates"]),
            format!(
                "must be at most {MAX_REPLICATES}, found {}",
                spec.replicates
            ),
            "a few replicates (each repeats the whole pipeline)",
        );
    }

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
        selector(
            &mut c,
            pol,
            &with(&at, "architectures"),
            &claim.architectures,
        );
    }

    aggregates(spec, &mut c);
    job_count_fits(spec, &mut c);
    c.problems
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
fn aggregates(spec: &Spec, c: &mut Checker) {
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

/// The widest hidden layer a spec (or `--architecture`) may ask for: 4096 units, a 4096×4096
/// layer is already 128 MiB of f64 weights per copy, far beyond any policy of the paper.
pub const MAX_HIDDEN_WIDTH: usize = 4096;

/// The deepest network: 16 hidden layers (the paper's deepest is 3).
pub const MAX_HIDDEN_LAYERS: usize = 16;

/// The most conjugate-gradient iterations per update: each costs a Fisher-vector product
/// (the work estimate assumes the customary 10), and CG has converged long before.
pub const MAX_CG_ITERATIONS: usize = 1000;

/// The largest `inner.fisher_subsample` stride.
pub const MAX_FISHER_SUBSAMPLE: usize = 1000;

/// The most halvings of a line search: past 2⁻⁶⁰ a step no longer changes any parameter.
pub const MAX_LINE_SEARCH_STEPS: usize = 60;

/// The most replicates a spec may ask for.
const MAX_REPLICATES: usize = 1000;

/// The spec spelling of a claim kind.
fn kind_name(k: ClaimKind) -> String {
    serde_json::to_value(k)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// The largest size any one count of a spec may have.
const MAX_SIZE: usize = 1_000_000;

/// The most jobs a plan may hold: building a plan materialises every job (key, seed,
/// coordinates), so an absurd spec must be refused here, before `trmeta run` could ask for
/// `--yes` on its work estimate.
const MAX_JOBS: u128 = 10_000_000;

/// Refuses specs whose plan would have more than [`MAX_JOBS`] jobs, pointing at the count
/// that contributes most.
fn job_count_fits(spec: &Spec, c: &mut Checker) {
    let n = |v: usize| v as u128;
    let models = n(spec.fqi.horizon.len()) * n(spec.fqi.min_split.len());
    let collect = n(spec.dataset.sessions);
    let validate = (models + n(spec.test.fixed.len()))
        * n(spec.validation.tasks)
        * n(spec.policy.validation_architectures().len())
        * n(spec.validation.runs);
    let methods = 1 + n(spec.test.fixed.len()) + n(spec.test.schedule.len()) + 1;
    let runs = n(spec.policy.test.len()) * n(spec.test.runs);
    let replicates = n(spec.replicates);
    let (collect, validate) = (collect * replicates, validate * replicates);
    let test = runs * methods + runs * replicates.saturating_sub(1);
    let total = collect + models * replicates + validate + test;
    if total > MAX_JOBS {
        let at = if validate >= collect.max(test) {
            p(&["validation", "tasks"])
        } else if test >= collect {
            p(&["test", "runs"])
        } else {
            p(&["dataset", "sessions"])
        };
        c.err(
            at,
            format!("the plan would hold {total} jobs, more than {MAX_JOBS}"),
            "fewer sessions, validation tasks × runs, or test runs",
        );
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// The `--set`s that put `v` into the field of `key` of the Minigolf spec (every list
    /// replaced by a one-element list; a claim by a full one).
    fn sets_for(key: &str, v: f64) -> Vec<String> {
        let claim = |field: &str| {
            format!(
                "claims=[{{ kind = \"meta_ge_best_fixed\", best_by = \"test\", delta = 0.1, {field} }}]"
            )
        };
        let one = match key {
            "policy.train[].weight" => format!("policy.train=[{{ hidden = [], weight = {v:?} }}]"),
            "meta.grid[]" => {
                return vec![
                    "meta.lambda={ log_uniform = [1e-9, 1e9] }".into(),
                    format!("meta.grid=[{v:?}]"),
                ]
            }
            "meta.lambda.uniform[]" => format!("meta.lambda={{ uniform = [{v:?}, 1e9] }}"),
            "meta.lambda.log_uniform[]" => format!("meta.lambda={{ log_uniform = [{v:?}, 1e9] }}"),
            "fqi.min_split[]" => format!("fqi.min_split=[{v:?}]"),
            "test.fixed[]" => format!("test.fixed=[{v:?}]"),
            "test.schedule[].lambda0" => {
                format!("test.schedule=[{{ lambda0 = {v:?}, kappa = 0.9 }}]")
            }
            "test.schedule[].kappa" => {
                format!("test.schedule=[{{ lambda0 = 1.0, kappa = {v:?} }}]")
            }
            "claims[].delta" => {
                format!("claims=[{{ kind = \"meta_ge_best_fixed\", best_by = \"test\", delta = {v:?} }}]")
            }
            "claims[].replicate_fraction" => claim(&format!("replicate_fraction = {v:?}")),
            "aggregates.claims[].above" => {
                format!("aggregates.claims=[{{ baseline = \"best_fixed\", above = {v:?} }}]")
            }
            plain if !plain.contains("[]") => format!("{plain}={v:?}"),
            other => panic!("no --set for {other}: add it here"),
        };
        vec![one]
    }

    /// The schema states each bound of [`FLOAT_RANGES`]; here the validator is shown to
    /// enforce exactly it: a value at an open end or just outside a closed one is refused, a
    /// value just inside (and the closed end itself) is accepted.
    #[test]
    fn the_validator_enforces_every_bound_the_schema_states() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/minigolf.toml");
        let verdict = |key: &str, v: f64| -> Option<String> {
            crate::spec::load(&path, None, &sets_for(key, v))
                .err()
                .map(|e| e.to_string())
        };
        for (key, r) in super::FLOAT_RANGES {
            let out_lo = if r.lo_open { r.lo } else { r.lo - 1e-3 };
            let e = verdict(key, out_lo).unwrap_or_else(|| panic!("{key} = {out_lo} accepted"));
            assert!(
                e.contains("must be") || e.contains("min must"),
                "{key} = {out_lo}: {e}"
            );
            let in_lo = if r.lo_open { r.lo + 1e-3 } else { r.lo };
            assert_eq!(verdict(key, in_lo), None, "{key} = {in_lo} refused");
            if r.hi.is_finite() {
                let out_hi = if r.hi_open { r.hi } else { r.hi + 1e-3 };
                let e = verdict(key, out_hi).unwrap_or_else(|| panic!("{key} = {out_hi} accepted"));
                assert!(e.contains("must be"), "{key} = {out_hi}: {e}");
                let in_hi = if r.hi_open { r.hi - 1e-3 } else { r.hi };
                assert_eq!(verdict(key, in_hi), None, "{key} = {in_hi} refused");
            }
        }
    }

    fn error_of(sets: &[&str]) -> String {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/minigolf.toml");
        match crate::spec::load(&path, None, &sets) {
            Ok(_) => panic!("{sets:?} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn absurd_sizes_are_refused_before_a_plan_is_built() {
        let e = error_of(&["dataset.sessions=100000000"]);
        assert!(e.contains("must be at most 1000000"), "{e}");
        let e = error_of(&[
            "replicates=1",
            "validation.tasks=100000",
            "validation.runs=1000",
        ]);
        assert!(e.contains("the plan would hold 11400001469 jobs"), "{e}");
        // Replicates multiply all but the shared test baselines.
        let e = error_of(&[
            "replicates=2",
            "validation.tasks=100000",
            "validation.runs=1000",
        ]);
        assert!(e.contains("`validation.tasks`"), "{e}");
        assert!(e.contains("`validation.tasks`"), "{e}");
    }
}
