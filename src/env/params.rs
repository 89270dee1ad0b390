//! Task parameters as data: each environment's parameter names, defaults and allowed values,
//! and the one check of a value, or of a whole range of values, against them.
//!
//! This is the single definition of what a task may be. The environment checks every task it
//! builds with it ([`super::Env::new`], the `from_values` constructors); spec validation checks
//! the whole support of every task distribution with it (both ends of a uniform, every choice),
//! so that a bad distribution is refused before any job runs and never half-way through one.

use std::fmt;

/// One end of an interval of allowed values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// No bound on this side (any finite value).
    Unbounded,
    /// The bound itself is excluded.
    Open(f64),
    /// The bound itself is allowed.
    Closed(f64),
}

/// An interval of allowed values, `lo` to `hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: Bound,
    pub hi: Bound,
}

/// Any finite value.
pub const ANY: &[Interval] = &[Interval {
    lo: Bound::Unbounded,
    hi: Bound::Unbounded,
}];

/// Values > 0.
pub const POSITIVE: &[Interval] = &[Interval {
    lo: Bound::Open(0.0),
    hi: Bound::Unbounded,
}];

/// Values ≥ 0.
pub const NON_NEGATIVE: &[Interval] = &[Interval {
    lo: Bound::Closed(0.0),
    hi: Bound::Unbounded,
}];

impl Interval {
    /// Whether the finite value `v` lies in the interval.
    pub fn contains(&self, v: f64) -> bool {
        let above = match self.lo {
            Bound::Unbounded => true,
            Bound::Open(a) => v > a,
            Bound::Closed(a) => v >= a,
        };
        let below = match self.hi {
            Bound::Unbounded => true,
            Bound::Open(b) => v < b,
            Bound::Closed(b) => v <= b,
        };
        v.is_finite() && above && below
    }
}

impl fmt::Display for Interval {
    /// `> 0`, `≥ 0`, `< -1`, `in [0, 10]`, or `finite`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.lo, self.hi) {
            (Bound::Unbounded, Bound::Unbounded) => write!(f, "finite"),
            (Bound::Open(a), Bound::Unbounded) => write!(f, "> {a}"),
            (Bound::Closed(a), Bound::Unbounded) => write!(f, "≥ {a}"),
            (Bound::Unbounded, Bound::Open(b)) => write!(f, "< {b}"),
            (Bound::Unbounded, Bound::Closed(b)) => write!(f, "≤ {b}"),
            (lo, hi) => {
                let (open, a) = match lo {
                    Bound::Open(a) => ('(', a),
                    Bound::Closed(a) => ('[', a),
                    Bound::Unbounded => ('(', f64::NEG_INFINITY),
                };
                let (b, close) = match hi {
                    Bound::Open(b) => (b, ')'),
                    Bound::Closed(b) => (b, ']'),
                    Bound::Unbounded => (f64::INFINITY, ')'),
                };
                write!(f, "in {open}{a}, {b}{close}")
            }
        }
    }
}

/// One task parameter of an environment: its name, default and allowed values.
/// The built-in environments' are `'static`; a model's borrow from the compiled model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param<'a> {
    /// The flat scalar name (`friction`, `c2`).
    pub name: &'a str,
    /// The value of a task that does not name the parameter.
    pub default: f64,
    /// Allowed values: the union of these disjoint intervals, in increasing order.
    pub allowed: &'a [Interval],
    /// Why the values are restricted (shown in errors); empty when any value is allowed.
    pub why: &'a str,
}

impl Param<'_> {
    /// Whether the value is allowed (never for NaN or ±∞).
    pub fn allows(&self, v: f64) -> bool {
        self.allowed.iter().any(|i| i.contains(v))
    }

    /// The first value of [lo, hi] (lo ≤ hi) that is not allowed, or `None` when every value
    /// in it is: an end that is not allowed, else a point of a gap between two intervals.
    pub fn first_disallowed(&self, lo: f64, hi: f64) -> Option<f64> {
        if !self.allows(lo) {
            return Some(lo);
        }
        if !self.allows(hi) {
            return Some(hi);
        }
        let home = self.allowed.iter().find(|i| i.contains(lo))?;
        if home.contains(hi) {
            return None;
        }
        // Both ends are allowed but lie in different intervals: [lo, hi] crosses the gap
        // after lo's interval. An open end is itself the gap's first point; after a closed
        // end, the middle of the gap is.
        match home.hi {
            Bound::Open(b) => Some(b),
            Bound::Closed(b) => {
                let next = self.allowed.iter().find_map(|i| match i.lo {
                    Bound::Open(c) | Bound::Closed(c) if c > b => Some(c),
                    _ => None,
                });
                Some(next.map_or(b, |c| 0.5 * (b + c)))
            }
            Bound::Unbounded => None,
        }
    }

    /// The allowed values and why: `> 0 (it divides the ball's travel)`.
    pub fn allowed_text(&self) -> String {
        let allowed: Vec<String> = self.allowed.iter().map(|i| i.to_string()).collect();
        let mut s = allowed.join(" or ");
        if !self.why.is_empty() {
            s.push_str(&format!(" ({})", self.why));
        }
        s
    }

    /// `friction must be > 0 (it divides the ball's travel)`.
    pub fn rule(&self) -> String {
        format!("{} must be {}", self.name, self.allowed_text())
    }

    /// `Ok` when the value is allowed, else the error naming the environment and the rule.
    pub fn check(&self, env: &str, v: f64) -> Result<(), String> {
        if self.allows(v) {
            Ok(())
        } else {
            Err(format!("{env}: {}, got {v}", self.rule()))
        }
    }
}

/// Checks values given in the order of `params` (the `from_values` constructors' input).
pub fn check_all(env: &str, params: &[Param<'_>], values: &[f64]) -> Result<(), String> {
    if values.len() != params.len() {
        return Err(format!(
            "{env}: expected {} task parameters, got {}",
            params.len(),
            values.len()
        ));
    }
    for (p, v) in params.iter().zip(values) {
        p.check(env, *v)?;
    }
    Ok(())
}

/// The values of a task given by name, in the order of `params`: unnamed ones take their
/// defaults; an unknown or repeated name or a non-finite value is an error naming it (the
/// allowed values are checked by [`check_all`]).
pub fn resolve(env: &str, params: &[Param<'_>], given: &[(&str, f64)]) -> Result<Vec<f64>, String> {
    let mut values: Vec<f64> = params.iter().map(|p| p.default).collect();
    let mut seen = vec![false; params.len()];
    for &(name, value) in given {
        let Some(i) = params.iter().position(|p| p.name == name) else {
            let known: Vec<&str> = params.iter().map(|p| p.name).collect();
            return Err(format!(
                "{env}: unknown task parameter '{name}' (known: {})",
                known.join(", ")
            ));
        };
        if seen[i] {
            return Err(format!("{env}: task parameter '{name}' given twice"));
        }
        if !value.is_finite() {
            return Err(format!(
                "{env}: task parameter {name} must be finite, got {value}"
            ));
        }
        seen[i] = true;
        values[i] = value;
    }
    Ok(values)
}

/// The names of `params`, in order (for the `PARAM_NAMES` constants).
pub const fn names<const N: usize>(params: &[Param<'static>; N]) -> [&'static str; N] {
    let mut out = [""; N];
    let mut i = 0;
    while i < N {
        out[i] = params[i].name;
        i += 1;
    }
    out
}

/// The defaults of `params`, in order (for the `DEFAULTS` constants).
pub const fn defaults<const N: usize>(params: &[Param<'static>; N]) -> [f64; N] {
    let mut out = [0.0; N];
    let mut i = 0;
    while i < N {
        out[i] = params[i].default;
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAPPED: Param = Param {
        name: "c2",
        default: 3.0,
        allowed: &[
            Interval {
                lo: Bound::Unbounded,
                hi: Bound::Open(-1.0),
            },
            Interval {
                lo: Bound::Open(0.0),
                hi: Bound::Unbounded,
            },
        ],
        why: "why",
    };

    #[test]
    fn a_range_is_allowed_only_when_it_lies_in_one_interval() {
        assert_eq!(GAPPED.first_disallowed(0.5, 4.0), None);
        assert_eq!(GAPPED.first_disallowed(-5.0, -2.0), None);
        assert_eq!(GAPPED.first_disallowed(-0.5, 4.0), Some(-0.5));
        assert_eq!(
            GAPPED.first_disallowed(1.0, f64::INFINITY),
            Some(f64::INFINITY)
        );
        assert_eq!(GAPPED.first_disallowed(-2.0, 3.0), Some(-1.0));
        let closed = Param {
            allowed: &[
                Interval {
                    lo: Bound::Closed(0.0),
                    hi: Bound::Closed(1.0),
                },
                Interval {
                    lo: Bound::Closed(2.0),
                    hi: Bound::Closed(3.0),
                },
            ],
            ..GAPPED
        };
        assert_eq!(closed.first_disallowed(0.5, 2.5), Some(1.5));
    }

    #[test]
    fn rules_read_as_written() {
        assert_eq!(GAPPED.rule(), "c2 must be < -1 or > 0 (why)");
        let box_ = Interval {
            lo: Bound::Closed(0.0),
            hi: Bound::Closed(10.0),
        };
        assert_eq!(box_.to_string(), "in [0, 10]");
        assert!(!POSITIVE[0].contains(f64::NAN) && ANY[0].contains(-1e300));
    }
}
