//! The experiment's claims evaluated on the test results, and `claims.md`.
//!
//! **Each claim is a stated test on paired differences.** On every test architecture it
//! selects, the claim compares the per-run scores of its `metric` (see
//! [`crate::outcome::queries::score`]: −∞ for a diverged run) of meta and of its baseline,
//! run by run (run r of every method shares its task, initial policy and rollout noise), with
//! the two-sided Student-t interval of the mean paired difference d = meta − baseline at
//! `test.ci_level`:
//!
//! - non-inferiority (`meta_ge_*`): the interval's lower end is above −δ, δ the claim's
//!   margin in return units (or a fraction of the baseline's |mean score|);
//! - superiority (`meta_beats_*`): the lower end is above 0.
//!
//! Both need at least 2 pairs. The baseline is the best fixed λ (chosen on validation, like
//! the model, or on the architecture's own test runs), random λ, or the best schedule (on
//! test). Divergence: if meta diverged on any run of an architecture the claim fails there; a
//! baseline that diverged on some run (score −∞) while meta did not loses to meta: a
//! non-inferiority claim holds there, a superiority claim is tested on the runs where both
//! are finite. A claim holds in a replicate when it holds on every selected architecture
//! (and fails when it selects none).
//!
//! **Replicates.** The test is run per replicate (its own model and, `best_by =
//! "validation"`, its own best fixed λ) and pooled: per architecture, each replicate's mean
//! paired difference is one unit, and the same bound is tested on the t-interval over
//! replicates (δ relative to the mean of the replicates' baseline means). The claim's
//! `holds_if` decides: the pooled test (default), at least `replicate_fraction` of the
//! replicates passing, or both. With one replicate, the verdict is that replicate's test.

use std::fmt::Write as _;

use crate::experiment::{BaselineKind, BestBy, Claim, ClaimTest, HoldsIf, Method};
use crate::outcome::queries::{
    best_fixed_on_test, best_fixed_on_validation, best_schedule_on_test, method, run_scores,
};
use crate::outcome::{Outcome, ReplicateView, TestArchitecture};

use super::error::ReportError;
use super::fmt::{fmt_ci, fmt_f64, fmt_sig, DIGITS};
use super::intervals::{ci_of_finite, finite_part, paired_finite};
use super::stats::{paired, Ci, Paired};
use super::table::{Cell, Table};

/// A claim tested on one architecture in one replicate.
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
    /// δ in return units (0 for superiority).
    pub delta: f64,
    /// The paired difference meta − baseline (over the runs where both are finite).
    pub paired: Option<Paired>,
    pub holds: bool,
    /// The comparison in words, with its numbers.
    pub reason: String,
}

/// A claim in one replicate.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplicateVerdict {
    pub replicate: usize,
    /// Whether it holds on every selected architecture (false when it selects none).
    pub holds: bool,
    pub architectures: Vec<ArchVerdict>,
}

/// The pooled test of a claim on one architecture: each replicate's mean paired difference
/// one unit.
#[derive(Clone, Debug, PartialEq)]
pub struct PooledVerdict {
    pub architecture: String,
    /// The replicates' mean paired differences as pairs with 0 (n = replicates used).
    pub paired: Option<Paired>,
    /// δ in return units (0 for superiority).
    pub delta: f64,
    pub holds: bool,
    pub reason: String,
}

/// One `[[claims]]` entry evaluated.
#[derive(Clone, Debug, PartialEq)]
pub struct ClaimVerdict {
    /// 1-based position in the spec's `[[claims]]`.
    pub number: usize,
    /// The claim.
    pub claim: Claim,
    /// The verdict under the claim's `holds_if`.
    pub holds: bool,
    pub required: bool,
    /// One per replicate, replicate 0 first.
    pub replicates: Vec<ReplicateVerdict>,
    /// The pooled test per selected architecture (empty with one replicate).
    pub pooled: Vec<PooledVerdict>,
}

impl ClaimVerdict {
    /// Replicate 0's per-architecture verdicts (an unreplicated experiment's only ones).
    pub fn architectures(&self) -> &[ArchVerdict] {
        self.replicates
            .first()
            .map_or(&[][..], |r| r.architectures.as_slice())
    }

    /// Whether the pooled test holds on every selected architecture (replicate 0's verdict
    /// with one replicate).
    pub fn pooled_holds(&self) -> bool {
        if self.replicates.len() < 2 {
            return self.replicates.first().is_some_and(|r| r.holds);
        }
        !self.pooled.is_empty() && self.pooled.iter().all(|p| p.holds)
    }

    /// How many replicates pass their own test.
    pub fn replicates_passing(&self) -> usize {
        self.replicates.iter().filter(|r| r.holds).count()
    }

    /// One line for the terminal: `claim 1 meta_ge_best_fixed (required): fails on mlp(2,32)`.
    pub fn line(&self) -> String {
        let req = if self.required {
            "required"
        } else {
            "optional"
        };
        let verdict = if self.replicates.len() < 2 {
            let archs = self.architectures();
            let failing: Vec<&str> = archs
                .iter()
                .filter(|a| !a.holds)
                .map(|a| a.architecture.as_str())
                .collect();
            if self.holds {
                "holds".to_string()
            } else if archs.is_empty() {
                "fails: selects no test architecture".to_string()
            } else {
                format!("fails on {}", failing.join(", "))
            }
        } else {
            format!(
                "{} (pooled over {} replicates: {}; {} of them pass)",
                if self.holds { "holds" } else { "fails" },
                self.replicates.len(),
                if self.pooled_holds() {
                    "holds"
                } else {
                    "fails"
                },
                self.replicates_passing()
            )
        };
        format!(
            "claim {} {} ({req}): {verdict}",
            self.number,
            self.claim.kind.name()
        )
    }
}

/// One row a verdict rests on: (architecture, baseline label, paired test, δ, holds).
type BasisRow<'a> = (&'a str, Option<&'a str>, Option<&'a Paired>, f64, bool);

/// `claims.csv`: per claim, the rows its verdict rests on — replicate 0's architectures with
/// one replicate, the pooled test per architecture with several — each with meta − baseline,
/// its interval and the bound its lower end must clear. `trmeta compare` reads it.
pub fn claims_table(verdicts: &[ClaimVerdict]) -> Result<Table, ReportError> {
    let mut t = Table::new(&[
        "claim",
        "kind",
        "required",
        "claim_holds",
        "basis",
        "architecture",
        "baseline",
        "pairs",
        "meta_minus_baseline",
        "ci",
        "lower",
        "bound",
        "holds",
    ]);
    for v in verdicts {
        let pooled = v.replicates.len() >= 2;
        let rows: Vec<BasisRow<'_>> = if pooled {
            v.pooled
                .iter()
                .map(|p| {
                    (
                        p.architecture.as_str(),
                        None,
                        p.paired.as_ref(),
                        p.delta,
                        p.holds,
                    )
                })
                .collect()
        } else {
            v.architectures()
                .iter()
                .map(|a| {
                    (
                        a.architecture.as_str(),
                        a.baseline.as_deref(),
                        a.paired.as_ref(),
                        a.delta,
                        a.holds,
                    )
                })
                .collect()
        };
        let basis = if pooled {
            format!("pooled over {} replicates", v.replicates.len())
        } else {
            "replicate 0".to_string()
        };
        for (arch, baseline, paired, delta, holds) in rows {
            let baseline = match (pooled, baseline) {
                (true, _) => "per replicate".to_string(),
                (false, Some(b)) => b.to_string(),
                (false, None) => "none".to_string(),
            };
            let (pairs, diff, ci, lower) = match paired {
                Some(p) => (
                    p.n,
                    Cell::from(p.mean_diff),
                    Cell::from(p.half_width),
                    Cell::from(p.mean_diff - p.half_width),
                ),
                None => (0, empty(), empty(), empty()),
            };
            t.push(vec![
                v.number.into(),
                v.claim.kind.name().into(),
                v.required.into(),
                v.holds.into(),
                basis.as_str().into(),
                arch.into(),
                baseline.into(),
                pairs.into(),
                diff,
                ci,
                lower,
                (0.0 - delta).into(),
                holds.into(),
            ])
            .map_err(|source| ReportError::Table {
                file: "claims.csv".into(),
                source,
            })?;
        }
    }
    Ok(t)
}

fn empty() -> Cell {
    Cell::Text(String::new())
}

/// The bound a claim's test puts on the lower end of the paired interval, in words.
fn bound_text(claim: &Claim) -> String {
    match (claim.kind.test(), claim.delta) {
        (ClaimTest::Superiority, _) => "> 0".into(),
        (ClaimTest::NonInferiority, Some(crate::experiment::Delta::Relative(r))) => {
            format!("> −{}·|baseline mean|", fmt_f64(r))
        }
        (ClaimTest::NonInferiority, Some(crate::experiment::Delta::Absolute(d))) => {
            format!("> −{}", fmt_f64(d))
        }
        (ClaimTest::NonInferiority, None) => "> −0".into(),
    }
}

/// Evaluates every claim of the outcome, in spec order.
pub fn evaluate(outcome: &Outcome) -> Result<Vec<ClaimVerdict>, ReportError> {
    let views = outcome.replicate_views();
    let mut out = Vec::new();
    for (i, claim) in outcome.claims.iter().enumerate() {
        let selected: Vec<usize> = (0..outcome.test.len())
            .filter(|&a| {
                let arch = &outcome.test[a];
                claim
                    .architectures
                    .selects(&arch.architecture, arch.seen_in_training)
            })
            .collect();
        let mut replicates = Vec::new();
        for view in &views {
            let mut archs = Vec::new();
            for &a in &selected {
                archs.push(on_architecture(outcome, view, claim, a)?);
            }
            replicates.push(ReplicateVerdict {
                replicate: view.replicate,
                holds: !archs.is_empty() && archs.iter().all(|a| a.holds),
                architectures: archs,
            });
        }
        let pooled = if replicates.len() >= 2 {
            pool(outcome, claim, &selected, &replicates)?
        } else {
            Vec::new()
        };
        let mut v = ClaimVerdict {
            number: i + 1,
            claim: claim.clone(),
            holds: false,
            required: claim.required,
            replicates,
            pooled,
        };
        v.holds = if v.replicates.len() < 2 {
            v.pooled_holds()
        } else {
            let enough = v.replicates_passing() as f64
                >= claim.replicate_fraction * v.replicates.len() as f64 - 1e-9;
            match claim.holds_if {
                HoldsIf::Pooled => v.pooled_holds(),
                HoldsIf::Replicates => enough,
                HoldsIf::Both => v.pooled_holds() && enough,
            }
        };
        out.push(v);
    }
    Ok(out)
}

/// The baseline method of `claim` on test architecture `arch` in the replicate `view`.
fn baseline_of(claim: &Claim, view: &ReplicateView<'_>, arch: &TestArchitecture) -> Option<Method> {
    match claim.kind.baseline() {
        BaselineKind::Random => Some(Method::Random),
        BaselineKind::BestFixed => match claim.best_by {
            BestBy::Validation => best_fixed_on_validation(view.validation),
            BestBy::Test => best_fixed_on_test(arch, claim.metric).map(|m| m.method.clone()),
        },
        BaselineKind::BestSchedule => {
            best_schedule_on_test(arch, claim.metric).map(|m| m.method.clone())
        }
    }
}

fn on_architecture(
    outcome: &Outcome,
    view: &ReplicateView<'_>,
    claim: &Claim,
    a: usize,
) -> Result<ArchVerdict, ReportError> {
    let arch = &outcome.test[a];
    let level = outcome.ci_level;
    let baseline = baseline_of(claim, view, arch);
    let mut v = ArchVerdict {
        architecture: arch.architecture.clone(),
        seen_in_training: arch.seen_in_training,
        baseline: baseline.as_ref().map(Method::label),
        meta: None,
        base: None,
        meta_diverged: 0,
        base_diverged: 0,
        delta: 0.0,
        paired: None,
        holds: false,
        reason: String::new(),
    };
    let Some(meta) = view.meta(a) else {
        v.reason = "no meta sessions on this architecture".into();
        return Ok(v);
    };
    let Some(baseline) = baseline else {
        v.reason = match claim.kind.baseline() {
            BaselineKind::BestSchedule => "no schedule to compare with",
            _ => "no fixed-λ baseline to compare with",
        }
        .into();
        return Ok(v);
    };
    let label = baseline.label();
    let Some(base) = method(arch, &baseline) else {
        v.reason = format!("no {label} sessions on this architecture");
        return Ok(v);
    };
    let what = format!("claim on {}", arch.architecture);
    let x = run_scores(meta, claim.metric);
    let y = run_scores(base, claim.metric);
    v.meta_diverged = finite_part(&x).1;
    v.base_diverged = finite_part(&y).1;
    v.meta = ci_of_finite(&x, level, &what)?;
    v.base = ci_of_finite(&y, level, &what)?;
    v.paired = paired_finite(&x, &y, level, &what)?;
    if let (Some(d), Some(b)) = (claim.delta, v.base) {
        v.delta = d.resolve(b.mean);
    }
    if v.meta_diverged > 0 {
        v.reason = format!("meta diverged in {} of {} runs", v.meta_diverged, x.len());
        return Ok(v);
    }
    let non_inferiority = claim.kind.test() == ClaimTest::NonInferiority;
    if v.base_diverged > 0 && non_inferiority {
        v.holds = !x.is_empty();
        v.reason = format!(
            "{label} diverged in {} of {} runs (score −∞)",
            v.base_diverged,
            y.len()
        );
        return Ok(v);
    }
    let Some(p) = v.paired else {
        v.reason = "no run where both are finite".into();
        return Ok(v);
    };
    if p.n < 2 {
        v.reason = format!("{} paired run: no interval", p.n);
        return Ok(v);
    }
    let lo = p.mean_diff - p.half_width;
    let threshold = if non_inferiority { -v.delta } else { 0.0 };
    v.holds = lo > threshold;
    v.reason = format!(
        "meta − {label} = {} over {} pairs: lower end {} {} {}",
        fmt_ci(p.mean_diff, p.half_width, DIGITS),
        p.n,
        fmt_sig(lo, DIGITS),
        if v.holds { ">" } else { "≤" },
        fmt_sig(threshold, DIGITS)
    );
    Ok(v)
}

/// The pooled test per selected architecture (`selected`: indices into the outcome's test).
fn pool(
    outcome: &Outcome,
    claim: &Claim,
    selected: &[usize],
    replicates: &[ReplicateVerdict],
) -> Result<Vec<PooledVerdict>, ReportError> {
    let non_inferiority = claim.kind.test() == ClaimTest::NonInferiority;
    let mut out = Vec::new();
    for (k, &a) in selected.iter().enumerate() {
        let arch = &outcome.test[a];
        let per: Vec<&ArchVerdict> = replicates.iter().map(|r| &r.architectures[k]).collect();
        let mut v = PooledVerdict {
            architecture: arch.architecture.clone(),
            paired: None,
            delta: 0.0,
            holds: false,
            reason: String::new(),
        };
        if let Some(r) = per.iter().position(|p| p.meta_diverged > 0) {
            v.reason = format!("meta diverged in replicate {}", replicates[r].replicate);
            out.push(v);
            continue;
        }
        let diffs: Vec<f64> = per
            .iter()
            .filter_map(|p| p.paired.map(|d| d.mean_diff))
            .collect();
        if diffs.len() < per.len() {
            v.reason = format!(
                "{} of {} replicates have no paired difference",
                per.len() - diffs.len(),
                per.len()
            );
            out.push(v);
            continue;
        }
        let base_means: Vec<f64> = per.iter().filter_map(|p| p.base.map(|b| b.mean)).collect();
        if let Some(d) = claim.delta {
            let mean = base_means.iter().sum::<f64>() / base_means.len().max(1) as f64;
            v.delta = d.resolve(mean);
        }
        let zeros = vec![0.0; diffs.len()];
        let p = paired(&diffs, &zeros, outcome.ci_level).map_err(|source| ReportError::Stats {
            what: format!("pooled claim on {}", arch.architecture),
            source,
        })?;
        v.paired = Some(p);
        let lo = p.mean_diff - p.half_width;
        let threshold = if non_inferiority { -v.delta } else { 0.0 };
        v.holds = p.n >= 2 && lo > threshold;
        v.reason = format!(
            "mean over {} replicates {}: lower end {} {} {}",
            p.n,
            fmt_ci(p.mean_diff, p.half_width, DIGITS),
            fmt_sig(lo, DIGITS),
            if v.holds { ">" } else { "≤" },
            fmt_sig(threshold, DIGITS)
        );
        out.push(v);
    }
    Ok(out)
}

/// A fraction as a percentage: `90` for 0.9 (no rounding noise), else 3 significant digits.
fn percent(fraction: f64) -> String {
    let pct = 100.0 * fraction;
    if (pct - pct.round()).abs() < 1e-9 {
        format!("{}", pct.round())
    } else {
        fmt_sig(pct, 3)
    }
}

fn ci_cell(ci: Option<Ci>) -> Cell {
    Cell::Text(match ci {
        Some(c) => fmt_ci(c.mean, c.half_width, DIGITS),
        None => "—".into(),
    })
}

fn paired_cell(p: Option<Paired>) -> Cell {
    Cell::Text(match p {
        Some(p) => format!(
            "{} (p = {})",
            fmt_ci(p.mean_diff, p.half_width, DIGITS),
            fmt_sig(p.p_value, 3)
        ),
        None => "—".into(),
    })
}

fn verdict_cell(holds: bool) -> Cell {
    Cell::from(if holds { "holds" } else { "fails" })
}

/// The claim's baseline and how it is chosen, for the overview table.
fn chosen_by(c: &Claim) -> &'static str {
    match c.kind.baseline() {
        BaselineKind::Random => "—",
        _ => match c.best_by {
            BestBy::Validation => "validation",
            BestBy::Test => "test",
        },
    }
}

fn delta_text(c: &Claim) -> String {
    match c.delta {
        None => "—".into(),
        Some(crate::experiment::Delta::Absolute(d)) => fmt_f64(d),
        Some(crate::experiment::Delta::Relative(r)) => format!("{}·|baseline|", fmt_f64(r)),
    }
}

/// `claims.md`: the definition of the tests, an overview table, then per claim its note,
/// its per-architecture (and, with replicates, per-replicate and pooled) numbers.
pub fn render(outcome: &Outcome, verdicts: &[ClaimVerdict]) -> String {
    let mut o = String::new();
    let replicates = outcome.replicate_count();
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
    let level = percent(outcome.ci_level);
    let _ = writeln!(
        o,
        "\nEach claim is a test on the paired differences meta − baseline of its metric over \
         the {} test runs of each selected architecture (run r of every method shares its task, \
         initial policy and rollout noise), with the two-sided {level}% Student-t interval of \
         their mean: non-inferiority (`meta_ge_*`) holds when the interval's lower end is above \
         −δ, superiority (`meta_beats_*`) when it is above 0. Meta diverging on any run fails \
         the claim there; a baseline diverging (score −∞) where meta does not loses to it.",
        outcome.test_runs
    );
    if replicates >= 2 {
        let _ = writeln!(
            o,
            "\n{replicates} replicates (each its own meta-dataset, FQI grid, validation and \
             model; the test runs and baselines shared). The pooled test takes each \
             replicate's mean paired difference as one unit (a t-interval over the \
             replicates). Since every replicate meets the same test runs, the pooled interval \
             measures the meta-learning's own variation (meta-dataset, fit, validation) given \
             these test tasks, not the sampling of the tasks, which each replicate's own test \
             measures: a pooled verdict can hold where no single replicate's does. A claim's \
             `holds if` says whether the pooled test, the fraction of replicates passing, or \
             both decide."
        );
    }
    o.push('\n');
    let mut t = Table::new(&[
        "#",
        "kind",
        "architectures",
        "metric",
        "baseline chosen on",
        "δ",
        "holds if",
        "required",
        "verdict",
    ]);
    for v in verdicts {
        let c = &v.claim;
        let holds_if = if replicates < 2 {
            "—".to_string()
        } else {
            match c.holds_if {
                HoldsIf::Pooled => "pooled".to_string(),
                h => format!(
                    "{} (≥ {}% of replicates)",
                    h.name(),
                    percent(c.replicate_fraction)
                ),
            }
        };
        let row = vec![
            Cell::from(v.number),
            Cell::from(c.kind.name()),
            Cell::Text(c.architectures.text()),
            Cell::from(c.metric.name()),
            Cell::from(chosen_by(c)),
            Cell::Text(delta_text(c)),
            Cell::Text(holds_if),
            Cell::from(if v.required { "yes" } else { "no" }),
            verdict_cell(v.holds),
        ];
        // Every row has the header's width.
        let _ = t.push(row);
    }
    o.push_str(&t.to_markdown());
    for v in verdicts {
        render_claim(&mut o, v, replicates);
    }
    o
}

fn render_claim(o: &mut String, v: &ClaimVerdict, replicates: usize) {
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
    let _ = writeln!(
        o,
        "Test: lower end of the paired interval of meta − baseline {}.\n",
        bound_text(&v.claim)
    );
    if v.architectures().is_empty() {
        let _ = writeln!(o, "The claim selects no test architecture, so it fails.");
        return;
    }
    let mut head = vec![
        "architecture",
        "seen",
        "baseline",
        "meta",
        "baseline value",
        "diverged (meta, baseline)",
        "meta − baseline (paired)",
        "verdict",
        "why",
    ];
    if replicates >= 2 {
        head.insert(0, "replicate");
    }
    let mut t = Table::new(&head);
    for r in &v.replicates {
        for a in &r.architectures {
            let mut row = vec![
                Cell::from(a.architecture.as_str()),
                Cell::from(if a.seen_in_training { "yes" } else { "no" }),
                Cell::Text(a.baseline.clone().unwrap_or_else(|| "—".into())),
                ci_cell(a.meta),
                ci_cell(a.base),
                Cell::Text(format!("{}, {}", a.meta_diverged, a.base_diverged)),
                paired_cell(a.paired),
                verdict_cell(a.holds),
                Cell::Text(a.reason.clone()),
            ];
            if replicates >= 2 {
                row.insert(0, Cell::from(r.replicate));
            }
            let _ = t.push(row);
        }
    }
    o.push_str(&t.to_markdown());
    if replicates < 2 {
        return;
    }
    let _ = writeln!(o, "\nPooled over replicates:\n");
    let mut t = Table::new(&[
        "architecture",
        "mean paired difference over replicates",
        "δ",
        "verdict",
        "why",
    ]);
    for p in &v.pooled {
        let _ = t.push(vec![
            Cell::from(p.architecture.as_str()),
            paired_cell(p.paired),
            Cell::Text(fmt_sig(p.delta, DIGITS)),
            verdict_cell(p.holds),
            Cell::Text(p.reason.clone()),
        ]);
    }
    o.push_str(&t.to_markdown());
    let _ = writeln!(
        o,
        "\nReplicates passing: {} of {}; pooled test: {}; verdict under `holds_if = \"{}\"`: {}.",
        v.replicates_passing(),
        v.replicates.len(),
        if v.pooled_holds() { "holds" } else { "fails" },
        v.claim.holds_if.name(),
        if v.holds { "holds" } else { "fails" }
    );
}
