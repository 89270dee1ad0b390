//! `claims.md`: the definition of the tests, an overview table, then per claim its note,
//! its numbers per architecture (and, with replicates, per replicate and pooled), and whether
//! each row it rests on is decided ([`crate::analysis::decide`]); and the summary's section of
//! the same decisions. The verdicts themselves are [`crate::analysis::claims`].

use std::fmt::Write as _;

use crate::experiment::{BaselineKind, BestBy, Claim, ClaimTest, HoldsIf};
use crate::outcome::Outcome;

use crate::analysis::claims::ClaimVerdict;
use crate::analysis::decide::Decision;
use crate::stats::{Ci, CrossedCi, Paired};

use super::claims::{arch_reason, decision_text, pooled_reason};
use super::fmt::{fmt_ci, fmt_ci_p, fmt_f64, fmt_sig, DIGITS};
use super::table::{Cell, Table};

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
        Some(p) => fmt_ci_p(p.mean_diff, p.half_width, p.p_value),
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
         the claim there; a baseline diverging (score −∞) where meta does not loses to it. One \
         replicate's interval counts the test tasks' variation given its one meta-learned model.",
        outcome.test_runs
    );
    if replicates >= 2 {
        let _ = writeln!(
            o,
            "\n{replicates} replicates (each its own meta-dataset, FQI grid, validation and \
             model; the test runs and baselines shared). The pooled test is on the crossed design \
             replicate × test run: the difference meta − baseline of every replicate on every run, \
             with the interval of their grand mean from the variance components of replicates, \
             runs and their interaction (two-way random-effects ANOVA, negative components set to \
             0, Satterthwaite df). It estimates the expected difference over the meta-learning's \
             randomness *and* the task distribution, not given these test tasks, so it is as wide \
             as the test tasks' variation demands however many replicates there are, and it \
             differs by baseline. Meta diverging on a run of any replicate fails the pooled test; \
             a baseline diverging where meta does not makes a non-inferiority test hold, and a \
             superiority test is made on the runs finite in every replicate (those left out are \
             counted). A claim's `holds if` says whether the pooled test, the fraction of \
             replicates passing, or both decide."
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
        "decided?",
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
            Cell::Text(decided_summary(v, outcome.ci_level)),
        ];
        // Every row has the header's width.
        let _ = t.push(row);
    }
    o.push_str(&t.to_markdown());
    for v in verdicts {
        render_claim(&mut o, v, replicates, outcome.ci_level);
    }
    o
}

/// The overview's word on a claim's decisions: `every row holds`, or the rows that do not,
/// grouped (`refuted: linear; undecided: mlp(1,16), mlp(2,32)`).
fn decided_summary(v: &ClaimVerdict, level: f64) -> String {
    let basis = v.basis(level);
    if basis.is_empty() {
        return "—".into();
    }
    let of = |d: Decision| -> Vec<&str> {
        basis
            .iter()
            .filter(|r| r.decided.decision == d)
            .map(|r| r.architecture)
            .collect()
    };
    let parts: Vec<String> = [Decision::Refuted, Decision::Undecided]
        .into_iter()
        .filter_map(|d| {
            let archs = of(d);
            (!archs.is_empty()).then(|| format!("{}: {}", d.name(), archs.join(", ")))
        })
        .collect();
    if parts.is_empty() {
        "every row holds".into()
    } else {
        parts.join("; ")
    }
}

/// The table of whether each row the verdict rests on is decided, and by how many runs an
/// undecided one would be.
fn render_decided(o: &mut String, v: &ClaimVerdict, level: f64) {
    if v.basis(level).is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "\nDecided? Holds: the interval's lower end clears the bound; refuted: its upper end is \
         below it; undecided: it straddles the bound, and the runs that would bring the \
         half-width under the distance to the bound if the estimate stayed (from this run's \
         variance components{}):\n",
        if v.replicates.len() >= 2 {
            ""
        } else {
            "; one replicate: the variation between replicates is not seen"
        }
    );
    o.push_str(&decided_table(std::slice::from_ref(v), level, false).to_markdown());
}

/// Per row a verdict rests on (with its claim's number when `numbered`): meta − baseline, the
/// half-width the design achieved, the bound and the decision.
fn decided_table(verdicts: &[ClaimVerdict], level: f64, numbered: bool) -> Table {
    let mut head = vec![
        "architecture",
        "design",
        "meta − baseline",
        "half-width",
        "bound",
        "decision",
    ];
    if numbered {
        head.insert(0, "claim");
    }
    let mut t = Table::new(&head);
    for v in verdicts {
        for row in v.basis(level) {
            let num = |f: fn(&CrossedCi) -> f64| {
                row.interval
                    .map_or_else(|| "—".into(), |c| fmt_sig(f(&c), DIGITS))
            };
            let mut cells = vec![
                Cell::from(row.architecture),
                Cell::Text(
                    row.interval
                        .map_or_else(|| "—".into(), |c| format!("{} × {}", c.replicates, c.runs)),
                ),
                Cell::Text(num(|c| c.mean)),
                Cell::Text(num(|c| c.half_width)),
                Cell::Text(fmt_sig(-row.delta, DIGITS)),
                Cell::Text(decision_text(&row.decided)),
            ];
            if numbered {
                cells.insert(0, Cell::from(v.number));
            }
            // Every row has the header's width.
            let _ = t.push(cells);
        }
    }
    t
}

/// The summary's section on the claims: per claim and row its verdict rests on, whether the
/// runs made decide it, and how many would (empty without claims).
pub fn decided_section(verdicts: &[ClaimVerdict], level: f64) -> String {
    if verdicts.is_empty() {
        return String::new();
    }
    let mut o = String::new();
    let _ = writeln!(
        o,
        "\n## Claims: decided by the runs made?\n\n\
         Per claim (`claims.md`) and row its verdict rests on: the design (replicates × test runs), \
         meta − baseline and the half-width achieved, the bound its interval must clear, and \
         whether it holds, is refuted (the whole interval below the bound) or is undecided, with \
         the test runs (or replicates) that would decide it if the estimate stayed, from this \
         run's variance components:\n"
    );
    o.push_str(&decided_table(verdicts, level, true).to_markdown());
    o
}

fn render_claim(o: &mut String, v: &ClaimVerdict, replicates: usize, level: f64) {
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
        "Test: lower end of the interval of meta − baseline {}{}.\n",
        bound_text(&v.claim),
        if replicates >= 2 {
            " (each replicate: paired over its runs; pooled: the crossed design replicate × run)"
        } else {
            " (paired over the runs)"
        }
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
                Cell::Text(arch_reason(&a.reason)),
            ];
            if replicates >= 2 {
                row.insert(0, Cell::from(r.replicate));
            }
            let _ = t.push(row);
        }
    }
    o.push_str(&t.to_markdown());
    if replicates >= 2 {
        let _ = writeln!(
            o,
            "\nPooled over replicates (crossed design replicate × run):\n"
        );
        let mut t = Table::new(&[
            "architecture",
            "meta − baseline (replicates × runs)",
            "δ",
            "verdict",
            "why",
        ]);
        for p in &v.pooled {
            let _ = t.push(vec![
                Cell::from(p.architecture.as_str()),
                Cell::Text(match p.crossed {
                    Some(c) => fmt_ci_p(c.mean, c.half_width, c.p_value),
                    None => "—".into(),
                }),
                Cell::Text(fmt_sig(p.delta, DIGITS)),
                verdict_cell(p.holds),
                Cell::Text(pooled_reason(&p.reason)),
            ]);
        }
        o.push_str(&t.to_markdown());
    }
    render_decided(o, v, level);
    if replicates < 2 {
        return;
    }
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
