//! The experiment's claims evaluated on the test results, and `claims.md`.
//!
//! A claim is checked on each test architecture it selects, with the per-run scores of its
//! `metric` (see [`crate::outcome::queries::score`]: −∞ for a diverged run):
//!
//! - `meta_ge_best_fixed`: mean(meta) ≥ mean(best fixed λ) − margin;
//! - `meta_ge_random`: mean(meta) ≥ mean(random) − margin;
//! - `meta_beats_best_fixed`: the paired difference meta − best fixed has its CI entirely
//!   above 0 (`mean_diff − half_width > 0`, at least 2 pairs); the margin is unused.
//!
//! The margin is the compared baseline's CI half-width (`"ci_half_width"`) or a number. The
//! best fixed λ is the one chosen on validation, or (`best_by = "test"`) the best on the
//! architecture's own test runs by the claim's metric. If meta diverged on any run of an
//! architecture, the claim fails there; a baseline that diverged on some run has mean −∞, so a
//! `≥` claim holds there (the means of the finite runs are still shown). A claim holds when it
//! holds on every selected architecture, and fails when it selects none.

use std::fmt::Write as _;

use crate::experiment::{BestBy, Claim, ClaimKind, Margin, Method};
use crate::outcome::queries::{best_fixed_on_test, best_fixed_on_validation, method, run_scores};
use crate::outcome::{Outcome, TestArchitecture};

use super::error::ReportError;
use super::fmt::{fmt_ci, fmt_f64, fmt_sig, DIGITS};
use super::intervals::{ci_of_finite, finite_part, paired_finite};
use super::stats::{Ci, Paired};
use super::table::{Cell, Table};

/// A claim on one architecture.
#[derive(Clone, Debug, PartialEq)]
pub struct ArchVerdict {
    pub architecture: String,
    pub seen_in_training: bool,
    /// The compared method's label (`fixed:0.3`, `random`), if there is one.
    pub baseline: Option<String>,
    /// CI of meta's finite scores.
    pub meta: Option<Ci>,
    /// CI of the baseline's finite scores.
    pub base: Option<Ci>,
    /// Runs where meta / the baseline diverged.
    pub meta_diverged: usize,
    pub base_diverged: usize,
    /// The slack granted (0 for `meta_beats_best_fixed`).
    pub margin: f64,
    /// The paired difference meta − baseline (over the runs where both are finite).
    pub paired: Option<Paired>,
    pub holds: bool,
    /// The comparison in words, with its numbers.
    pub reason: String,
}

/// One `[[claims]]` entry evaluated.
#[derive(Clone, Debug, PartialEq)]
pub struct ClaimVerdict {
    /// 1-based position in the spec's `[[claims]]`.
    pub number: usize,
    /// The claim.
    pub claim: Claim,
    /// Whether it holds on every selected architecture (false when it selects none).
    pub holds: bool,
    pub required: bool,
    pub architectures: Vec<ArchVerdict>,
}

impl ClaimVerdict {
    /// One line for the terminal: `claim 1 meta_ge_best_fixed (required): fails on mlp(2,32)`.
    pub fn line(&self) -> String {
        let req = if self.required {
            "required"
        } else {
            "optional"
        };
        let failing: Vec<&str> = self
            .architectures
            .iter()
            .filter(|a| !a.holds)
            .map(|a| a.architecture.as_str())
            .collect();
        let verdict = if self.holds {
            "holds".to_string()
        } else if self.architectures.is_empty() {
            "fails: selects no test architecture".to_string()
        } else {
            format!("fails on {}", failing.join(", "))
        };
        format!(
            "claim {} {} ({req}): {verdict}",
            self.number,
            self.claim.kind.name()
        )
    }
}

fn margin_text(m: Margin) -> String {
    match m {
        Margin::CiHalfWidth => "ci_half_width".into(),
        Margin::Absolute(v) => fmt_f64(v),
    }
}

/// Evaluates every claim of the outcome, in spec order.
pub fn evaluate(outcome: &Outcome) -> Result<Vec<ClaimVerdict>, ReportError> {
    let mut out = Vec::new();
    for (i, claim) in outcome.claims.iter().enumerate() {
        let mut archs = Vec::new();
        for arch in outcome.test.iter().filter(|a| {
            claim
                .architectures
                .selects(&a.architecture, a.seen_in_training)
        }) {
            archs.push(on_architecture(outcome, claim, arch)?);
        }
        let holds = !archs.is_empty() && archs.iter().all(|a| a.holds);
        out.push(ClaimVerdict {
            number: i + 1,
            claim: claim.clone(),
            holds,
            required: claim.required,
            architectures: archs,
        });
    }
    Ok(out)
}

fn on_architecture(
    outcome: &Outcome,
    claim: &Claim,
    arch: &TestArchitecture,
) -> Result<ArchVerdict, ReportError> {
    let level = outcome.ci_level;
    let baseline = match claim.kind {
        ClaimKind::MetaGeRandom => Some(Method::Random),
        ClaimKind::MetaGeBestFixed | ClaimKind::MetaBeatsBestFixed => match claim.best_by {
            BestBy::Validation => best_fixed_on_validation(outcome),
            BestBy::Test => best_fixed_on_test(arch, claim.metric).map(|m| m.method.clone()),
        },
    };
    let mut v = ArchVerdict {
        architecture: arch.architecture.clone(),
        seen_in_training: arch.seen_in_training,
        baseline: baseline.as_ref().map(Method::label),
        meta: None,
        base: None,
        meta_diverged: 0,
        base_diverged: 0,
        margin: 0.0,
        paired: None,
        holds: false,
        reason: String::new(),
    };
    let Some(meta) = method(arch, &Method::Meta) else {
        v.reason = "no meta sessions on this architecture".into();
        return Ok(v);
    };
    let Some(baseline) = baseline else {
        v.reason = "no fixed-λ baseline to compare with".into();
        return Ok(v);
    };
    let label = baseline.label();
    let Some(base) = method(arch, &baseline) else {
        v.reason = format!("no {label} sessions on this architecture");
        return Ok(v);
    };
    let what = format!("claim on {}", arch.architecture);
    let a = run_scores(meta, claim.metric);
    let b = run_scores(base, claim.metric);
    v.meta_diverged = finite_part(&a).1;
    v.base_diverged = finite_part(&b).1;
    v.meta = ci_of_finite(&a, level, &what)?;
    v.base = ci_of_finite(&b, level, &what)?;
    v.paired = paired_finite(&a, &b, level, &what)?;
    if v.meta_diverged > 0 {
        v.reason = format!("meta diverged in {} of {} runs", v.meta_diverged, a.len());
        return Ok(v);
    }
    let (Some(m), Some(p)) = (v.meta, v.paired) else {
        // Meta is finite everywhere, so the baseline diverged on every run (or there are none).
        v.holds = !a.is_empty();
        v.reason = if v.holds {
            format!("{label} diverged in every run (mean −∞)")
        } else {
            "no runs".into()
        };
        return Ok(v);
    };
    match claim.kind {
        ClaimKind::MetaGeBestFixed | ClaimKind::MetaGeRandom => {
            if v.base_diverged > 0 {
                v.holds = true;
                v.reason = format!(
                    "{label} diverged in {} of {} runs (mean −∞)",
                    v.base_diverged,
                    b.len()
                );
                return Ok(v);
            }
            // Both finite everywhere, so `base` is present.
            let c = v.base.unwrap_or(m);
            v.margin = match claim.margin {
                Margin::CiHalfWidth => c.half_width,
                Margin::Absolute(x) => x,
            };
            v.holds = m.mean >= c.mean - v.margin;
            v.reason = format!(
                "meta {} {} {label} {} − margin {}",
                fmt_sig(m.mean, DIGITS),
                if v.holds { "≥" } else { "<" },
                fmt_sig(c.mean, DIGITS),
                fmt_sig(v.margin, DIGITS)
            );
        }
        ClaimKind::MetaBeatsBestFixed => {
            let lo = p.mean_diff - p.half_width;
            v.holds = p.n >= 2 && lo > 0.0;
            v.reason = if p.n < 2 {
                format!("{} paired run: no interval", p.n)
            } else {
                format!(
                    "meta − {label} = {} over {} pairs: lower end {} {} 0 (p = {})",
                    fmt_ci(p.mean_diff, p.half_width, DIGITS),
                    p.n,
                    fmt_sig(lo, DIGITS),
                    if v.holds { ">" } else { "≤" },
                    fmt_sig(p.p_value, 3)
                )
            };
        }
    }
    Ok(v)
}

fn ci_cell(ci: Option<Ci>) -> Cell {
    Cell::Text(match ci {
        Some(c) => fmt_ci(c.mean, c.half_width, DIGITS),
        None => "—".into(),
    })
}

/// `claims.md`: an overview table, then per claim its note and per-architecture numbers.
pub fn render(outcome: &Outcome, verdicts: &[ClaimVerdict]) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# Claims: {}\n", outcome.name);
    let required = verdicts.iter().filter(|v| v.required).count();
    let failing = verdicts.iter().filter(|v| v.required && !v.holds).count();
    let _ = writeln!(
        o,
        "{} claims, {required} required; required claims failing: {failing}.",
        verdicts.len()
    );
    if verdicts.is_empty() {
        return o;
    }
    o.push('\n');
    let mut t = Table::new(&[
        "#",
        "kind",
        "architectures",
        "metric",
        "best fixed by",
        "margin",
        "required",
        "verdict",
    ]);
    for v in verdicts {
        let c = &v.claim;
        let row = vec![
            Cell::from(v.number),
            Cell::from(c.kind.name()),
            Cell::Text(c.architectures.text()),
            Cell::from(c.metric.name()),
            Cell::from(match c.kind {
                ClaimKind::MetaGeRandom => "—",
                _ => match c.best_by {
                    BestBy::Validation => "validation",
                    BestBy::Test => "test",
                },
            }),
            Cell::Text(match c.kind {
                ClaimKind::MetaBeatsBestFixed => "—".into(),
                _ => margin_text(c.margin),
            }),
            Cell::from(if v.required { "yes" } else { "no" }),
            Cell::from(if v.holds { "holds" } else { "fails" }),
        ];
        // Every row has the header's width.
        let _ = t.push(row);
    }
    o.push_str(&t.to_markdown());
    for v in verdicts {
        let _ = writeln!(
            o,
            "\n## Claim {}: {} ({}) — {}\n",
            v.number,
            v.claim.kind.name(),
            if v.required { "required" } else { "optional" },
            if v.holds { "holds" } else { "fails" }
        );
        if !v.claim.note.is_empty() {
            let _ = writeln!(o, "> {}\n", v.claim.note.replace('\n', " "));
        }
        if v.architectures.is_empty() {
            let _ = writeln!(o, "The claim selects no test architecture, so it fails.");
            continue;
        }
        let mut t = Table::new(&[
            "architecture",
            "seen",
            "baseline",
            "meta",
            "baseline value",
            "diverged (meta, baseline)",
            "meta − baseline (paired)",
            "verdict",
            "why",
        ]);
        for a in &v.architectures {
            let row = vec![
                Cell::from(a.architecture.as_str()),
                Cell::from(if a.seen_in_training { "yes" } else { "no" }),
                Cell::Text(a.baseline.clone().unwrap_or_else(|| "—".into())),
                ci_cell(a.meta),
                ci_cell(a.base),
                Cell::Text(format!("{}, {}", a.meta_diverged, a.base_diverged)),
                Cell::Text(match a.paired {
                    Some(p) => format!(
                        "{} (p = {})",
                        fmt_ci(p.mean_diff, p.half_width, DIGITS),
                        fmt_sig(p.p_value, 3)
                    ),
                    None => "—".into(),
                }),
                Cell::from(if a.holds { "holds" } else { "fails" }),
                Cell::Text(a.reason.clone()),
            ];
            let _ = t.push(row);
        }
        o.push_str(&t.to_markdown());
    }
    o
}
