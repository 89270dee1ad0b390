//! The validator's machinery: the float fields' intervals ([`FLOAT_RANGES`], which the JSON
//! Schema states too), the [`Checker`] that collects problems with their key paths, and the
//! checks every section shares (sizes, finite floats, fields in their interval,
//! architectures, λ lists, repeated entries).

use super::{Problem, MAX_HIDDEN_LAYERS, MAX_HIDDEN_WIDTH, MAX_SIZE};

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

/// Collects the problems of one spec, in the order they are found.
pub(super) struct Checker {
    pub(super) problems: Vec<Problem>,
}

/// A key path from its segments.
pub(super) fn p(path: &[&str]) -> Vec<String> {
    path.iter().map(|s| s.to_string()).collect()
}

/// `path` with one more segment.
pub(super) fn with(path: &[String], seg: impl ToString) -> Vec<String> {
    let mut v = path.to_vec();
    v.push(seg.to_string());
    v
}

impl Checker {
    pub(super) fn err(&mut self, path: Vec<String>, message: impl Into<String>, expected: &str) {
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

    pub(super) fn positive_size(&mut self, path: &[&str], v: usize) {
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

    pub(super) fn finite(&mut self, path: Vec<String>, v: f64) -> bool {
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
    pub(super) fn field(&mut self, path: Vec<String>, v: f64) {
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

    pub(super) fn architecture(&mut self, path: Vec<String>, hidden: &[usize]) {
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

    pub(super) fn lambda_list(&mut self, path: Vec<String>, values: &[f64], what: &str) {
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
pub(super) fn repeats<K: std::hash::Hash + Eq>(
    keys: impl IntoIterator<Item = K>,
) -> Vec<(usize, usize)> {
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
pub(super) fn float_key(v: f64) -> u64 {
    if v == 0.0 {
        0
    } else {
        v.to_bits()
    }
}
