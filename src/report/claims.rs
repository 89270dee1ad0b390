//! `claims.csv` and the claims' words: the rows each verdict rests on as a table, why a
//! verdict came out as it did (the typed reasons of [`crate::analysis::claims`] in words),
//! a decision in words, and the terminal's line per claim. `claims.md` is
//! [`super::claims_md`].

use crate::analysis::claims::{ArchReason, ClaimVerdict, PooledReason};
use crate::analysis::decide::{Decision, Decisiveness};
use crate::experiment::BaselineKind;

use super::error::ReportError;
use super::fmt::{fmt_ci, fmt_sig, DIGITS};
use super::table::{Cell, Table};

/// `claims.csv`: per claim, the rows its verdict rests on — replicate 0's architectures with
/// one replicate, the pooled test per architecture with several — each with meta − baseline,
/// its interval, the bound its lower end must clear, the decision and the runs that would
/// decide an undecided one. `trmeta compare` reads it.
pub fn claims_table(verdicts: &[ClaimVerdict], level: f64) -> Result<Table, ReportError> {
    let mut t = Table::new(&[
        "claim",
        "kind",
        "required",
        "claim_holds",
        "basis",
        "architecture",
        "baseline",
        "replicates",
        "pairs",
        "meta_minus_baseline",
        "ci",
        "lower",
        "upper",
        "bound",
        "holds",
        "decision",
        "runs_to_decide",
        "replicates_to_decide",
    ]);
    for v in verdicts {
        let pooled = v.replicates.len() >= 2;
        let basis = if pooled {
            format!("pooled over {} replicates", v.replicates.len())
        } else {
            "replicate 0".to_string()
        };
        for row in v.basis(level) {
            let baseline = match (pooled, row.baseline) {
                (true, _) => "per replicate".to_string(),
                (false, Some(b)) => b.to_string(),
                (false, None) => "none".to_string(),
            };
            let (replicates, pairs, diff, ci, lower, upper) = match row.interval {
                Some(c) => (
                    c.replicates,
                    c.runs,
                    Cell::from(c.mean),
                    Cell::from(c.half_width),
                    Cell::from(c.lo()),
                    Cell::from(c.hi()),
                ),
                None => (0, 0, empty(), empty(), empty(), empty()),
            };
            let count = |n: Option<usize>| Cell::from(n.unwrap_or(0));
            t.push(vec![
                v.number.into(),
                v.claim.kind.name().into(),
                v.required.into(),
                v.holds.into(),
                basis.as_str().into(),
                row.architecture.into(),
                baseline.into(),
                replicates.into(),
                pairs.into(),
                diff,
                ci,
                lower,
                upper,
                (0.0 - row.delta).into(),
                row.holds.into(),
                row.decided.decision.name().into(),
                count(row.decided.runs_to_decide),
                count(row.decided.replicates_to_decide),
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

/// Why a per-architecture test came out as it did, in words with its numbers.
pub fn arch_reason(r: &ArchReason) -> String {
    match r {
        ArchReason::NoMeta => "no meta sessions on this architecture".into(),
        ArchReason::NoBaseline(kind) => match kind {
            BaselineKind::BestSchedule => "no schedule to compare with",
            _ => "no fixed-λ baseline to compare with",
        }
        .into(),
        ArchReason::NoBaselineSessions { label } => {
            format!("no {label} sessions on this architecture")
        }
        ArchReason::MetaDiverged { diverged, runs } => {
            format!("meta diverged in {diverged} of {runs} runs")
        }
        ArchReason::BaselineDiverged {
            label,
            diverged,
            runs,
        } => format!("{label} diverged in {diverged} of {runs} runs (score −∞)"),
        ArchReason::NoFinitePair => "no run where both are finite".into(),
        ArchReason::TooFewPairs { pairs } => format!("{pairs} paired run: no interval"),
        ArchReason::Tested {
            label,
            paired: p,
            lower,
            bound,
        } => format!(
            "meta − {label} = {} over {} pairs: lower end {} {} {}",
            fmt_ci(p.mean_diff, p.half_width, DIGITS),
            p.n,
            fmt_sig(*lower, DIGITS),
            if lower > bound { ">" } else { "≤" },
            fmt_sig(*bound, DIGITS)
        ),
    }
}

/// Why a pooled test came out as it did, in words with its numbers.
pub fn pooled_reason(r: &PooledReason) -> String {
    match r {
        PooledReason::MetaDiverged { replicate } => {
            format!("meta diverged in replicate {replicate}")
        }
        PooledReason::MissingSessions {
            missing,
            replicates,
        } => format!("{missing} of {replicates} replicates have no meta or baseline sessions"),
        PooledReason::BaselineDiverged { runs } => {
            format!("the baseline diverged in {runs} runs over the replicates (score −∞)")
        }
        PooledReason::NoCompleteRun => "no run where every replicate's pair is finite".into(),
        PooledReason::Tested {
            ci,
            dropped,
            lower,
            bound,
        } => format!(
            "{} replicates × {} runs{}: {} (df {}): lower end {} {} {}",
            ci.replicates,
            ci.runs,
            if *dropped > 0 {
                format!(" ({dropped} left out)")
            } else {
                String::new()
            },
            fmt_ci(ci.mean, ci.half_width, DIGITS),
            fmt_sig(ci.df, 3),
            fmt_sig(*lower, DIGITS),
            if lower > bound { ">" } else { "≤" },
            fmt_sig(*bound, DIGITS)
        ),
    }
}

/// A decision in words: `holds`, `refuted`, `undecided: ≈ 140 runs would decide it`,
/// `undecided: ≈ 12 replicates at 30 runs would decide it (no run count at 5 replicates
/// does)`, `undecided: ≈ 10 replicates × 60 runs would decide it (neither alone does)`.
pub fn decision_text(d: &Decisiveness) -> String {
    match (d.decision, d.replicates_to_decide, d.runs_to_decide) {
        (Decision::Undecided, Some(r), Some(n)) if r == d.replicates => {
            format!("undecided: ≈ {n} runs would decide it")
        }
        (Decision::Undecided, Some(r), Some(n)) if n == d.runs => format!(
            "undecided: ≈ {r} replicates at {n} runs would decide it (no run count at {} \
             replicates does)",
            d.replicates
        ),
        (Decision::Undecided, Some(r), Some(n)) => {
            format!("undecided: ≈ {r} replicates × {n} runs would decide it (neither alone does)")
        }
        (Decision::Undecided, _, _) => "undecided: out of reach".to_string(),
        (d, _, _) => d.name().to_string(),
    }
}

/// One line for the terminal: `claim 1 meta_ge_best_fixed (required): fails on mlp(2,32)`.
pub fn claim_line(v: &ClaimVerdict) -> String {
    let req = if v.required { "required" } else { "optional" };
    let verdict = if v.replicates.len() < 2 {
        let archs = v.architectures();
        let failing: Vec<&str> = archs
            .iter()
            .filter(|a| !a.holds)
            .map(|a| a.architecture.as_str())
            .collect();
        if v.holds {
            "holds".to_string()
        } else if archs.is_empty() {
            "fails: selects no test architecture".to_string()
        } else {
            format!("fails on {}", failing.join(", "))
        }
    } else {
        format!(
            "{} (pooled over {} replicates: {}; {} of them pass)",
            if v.holds { "holds" } else { "fails" },
            v.replicates.len(),
            if v.pooled_holds() { "holds" } else { "fails" },
            v.replicates_passing()
        )
    };
    format!(
        "claim {} {} ({req}): {verdict}",
        v.number,
        v.claim.kind.name()
    )
}
