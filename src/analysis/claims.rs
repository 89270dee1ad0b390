//! The experiment's claims evaluated on the test results: per replicate, pooled, decided.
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
//! "validation"`, its own best fixed λ) and pooled. The pooled test is on the crossed design
//! replicate × test run ([`crate::stats::crossed`]): the differences d_rj = meta_rj − baseline_rj of
//! every replicate r on every run j, with the interval of their grand mean from the
//! variance components of replicates, runs and their interaction (Satterthwaite df). It
//! estimates the mean over the meta-learning's randomness *and* the task distribution, not
//! given the drawn test tasks, so its interval is wider than a t-interval over the replicate
//! means and differs by baseline. δ is relative to the mean of the replicates' baseline
//! means. Divergence in the design: meta diverging on any run of any replicate fails the
//! pooled test there (as it fails each replicate's); a baseline diverging (score −∞) where
//! meta did not makes the expected difference +∞, so a non-inferiority claim holds there,
//! and a superiority claim is tested on the runs where every replicate's pair is finite (the
//! runs left out are counted). The claim's `holds_if` decides: the pooled test (default), at
//! least `replicate_fraction` of the replicates passing, or both. With one replicate, the
//! verdict is that replicate's test.
//!
//! **Decided or not** ([`super::decide`]): each row a verdict rests on also says whether its
//! interval clears the bound (holds), lies below it (refuted) or straddles it (undecided), and
//! for an undecided one how many test runs would decide it.
//!
//! Each verdict carries *why* as a typed [`ArchReason`] / [`PooledReason`]; the report puts
//! it in words (`report::claims`).

use crate::experiment::{BaselineKind, BestBy, Claim, ClaimTest, HoldsIf, Method};
use crate::outcome::queries::{
    best_fixed_on_test, best_fixed_on_validation, best_schedule_on_test, method, run_scores,
};
use crate::outcome::{Outcome, ReplicateView, TestArchitecture};

use crate::stats::finite::{ci_of_finite, crossed_finite, differences, finite_part, paired_finite};
use crate::stats::{Ci, CrossedCi, Paired};

use super::decide::{decisiveness, Decision, Decisiveness};
use super::error::{stats, AnalysisError};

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
    /// Holds, refuted or undecided, and what would decide it.
    pub decided: Decisiveness,
    /// Why it holds or fails, with the numbers of the comparison.
    pub reason: ArchReason,
}

/// Why a claim holds or fails on one architecture in one replicate.
#[derive(Clone, Debug, PartialEq)]
pub enum ArchReason {
    /// No meta sessions on the architecture.
    NoMeta,
    /// No baseline of this kind to compare with (no schedule, no fixed λ).
    NoBaseline(BaselineKind),
    /// The baseline (by label) has no sessions on the architecture.
    NoBaselineSessions { label: String },
    /// Meta diverged in `diverged` of `runs` runs.
    MetaDiverged { diverged: usize, runs: usize },
    /// The baseline diverged in `diverged` of `runs` runs (score −∞).
    BaselineDiverged {
        label: String,
        diverged: usize,
        runs: usize,
    },
    /// No run where both are finite.
    NoFinitePair,
    /// Fewer than 2 pairs: no interval.
    TooFewPairs { pairs: usize },
    /// The paired test: its lower end against the bound.
    Tested {
        label: String,
        paired: Paired,
        lower: f64,
        bound: f64,
    },
}

/// Why a pooled test holds or fails on one architecture.
#[derive(Clone, Debug, PartialEq)]
pub enum PooledReason {
    /// Meta diverged in this replicate.
    MetaDiverged { replicate: usize },
    /// `missing` of `replicates` replicates have no meta or baseline sessions.
    MissingSessions { missing: usize, replicates: usize },
    /// The baseline diverged in `runs` runs over the replicates (score −∞).
    BaselineDiverged { runs: usize },
    /// No run where every replicate's pair is finite.
    NoCompleteRun,
    /// The crossed design's lower end against the bound (`dropped` runs left out).
    Tested {
        ci: CrossedCi,
        dropped: usize,
        lower: f64,
        bound: f64,
    },
}

/// A claim in one replicate.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplicateVerdict {
    pub replicate: usize,
    /// Whether it holds on every selected architecture (false when it selects none).
    pub holds: bool,
    pub architectures: Vec<ArchVerdict>,
}

/// The pooled test of a claim on one architecture: the crossed design replicate × run of
/// meta − baseline.
#[derive(Clone, Debug, PartialEq)]
pub struct PooledVerdict {
    pub architecture: String,
    /// The crossed design's interval (over the runs where every replicate's pair is finite).
    pub crossed: Option<CrossedCi>,
    /// Runs left out of the design: some replicate's pair is not finite there.
    pub dropped_runs: usize,
    /// δ in return units (0 for superiority).
    pub delta: f64,
    pub holds: bool,
    /// Holds, refuted or undecided, and what would decide it.
    pub decided: Decisiveness,
    pub reason: PooledReason,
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
}

/// One row a verdict rests on: replicate 0's test on an architecture (one replicate) or the
/// pooled test (several).
pub struct BasisRow<'a> {
    pub architecture: &'a str,
    /// The baseline's label (`None` for the pooled row, whose baseline is per replicate).
    pub baseline: Option<&'a str>,
    /// The interval: the crossed design, or replicate 0's paired test as a one-replicate one.
    pub interval: Option<CrossedCi>,
    pub delta: f64,
    pub holds: bool,
    pub decided: Decisiveness,
}

impl ClaimVerdict {
    /// The rows the verdict rests on, in order (`level`: the test's interval level).
    pub fn basis(&self, level: f64) -> Vec<BasisRow<'_>> {
        if self.replicates.len() >= 2 {
            return self
                .pooled
                .iter()
                .map(|p| BasisRow {
                    architecture: &p.architecture,
                    baseline: None,
                    interval: p.crossed,
                    delta: p.delta,
                    holds: p.holds,
                    decided: p.decided,
                })
                .collect();
        }
        self.architectures()
            .iter()
            .map(|a| BasisRow {
                architecture: &a.architecture,
                baseline: a.baseline.as_deref(),
                interval: a.paired.map(|p| CrossedCi::one_replicate(&p, level)),
                delta: a.delta,
                holds: a.holds,
                decided: a.decided,
            })
            .collect()
    }
}

/// Evaluates every claim of the outcome, in spec order.
pub fn evaluate(outcome: &Outcome) -> Result<Vec<ClaimVerdict>, AnalysisError> {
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
) -> Result<ArchVerdict, AnalysisError> {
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
        decided: by_rule(Decision::Undecided),
        reason: ArchReason::NoMeta,
    };
    let Some(meta) = view.meta(a) else {
        return Ok(v);
    };
    let Some(baseline) = baseline else {
        v.reason = ArchReason::NoBaseline(claim.kind.baseline());
        return Ok(v);
    };
    let label = baseline.label();
    let Some(base) = method(arch, &baseline) else {
        v.reason = ArchReason::NoBaselineSessions { label };
        return Ok(v);
    };
    let what = format!("claim on {}", arch.architecture);
    let x = run_scores(meta, claim.metric);
    let y = run_scores(base, claim.metric);
    v.meta_diverged = finite_part(&x).1;
    v.base_diverged = finite_part(&y).1;
    v.meta = ci_of_finite(&x, level).map_err(stats(&what))?;
    v.base = ci_of_finite(&y, level).map_err(stats(&what))?;
    v.paired = paired_finite(&x, &y, level).map_err(stats(&what))?;
    if let (Some(d), Some(b)) = (claim.delta, v.base) {
        v.delta = d.resolve(b.mean);
    }
    if v.meta_diverged > 0 {
        v.reason = ArchReason::MetaDiverged {
            diverged: v.meta_diverged,
            runs: x.len(),
        };
        v.decided = by_rule(Decision::Refuted);
        return Ok(v);
    }
    let non_inferiority = claim.kind.test() == ClaimTest::NonInferiority;
    if v.base_diverged > 0 && non_inferiority {
        v.holds = !x.is_empty();
        v.decided = by_rule(if v.holds {
            Decision::Holds
        } else {
            Decision::Undecided
        });
        v.reason = ArchReason::BaselineDiverged {
            label,
            diverged: v.base_diverged,
            runs: y.len(),
        };
        return Ok(v);
    }
    let Some(p) = v.paired else {
        v.reason = ArchReason::NoFinitePair;
        return Ok(v);
    };
    if p.n < 2 {
        v.reason = ArchReason::TooFewPairs { pairs: p.n };
        return Ok(v);
    }
    let lo = p.mean_diff - p.half_width;
    let threshold = if non_inferiority { -v.delta } else { 0.0 };
    v.holds = lo > threshold;
    v.decided = decided(
        &CrossedCi::one_replicate(&p, outcome.ci_level),
        threshold,
        &what,
    )?;
    v.reason = ArchReason::Tested {
        label,
        paired: p,
        lower: lo,
        bound: threshold,
    };
    Ok(v)
}

/// The pooled test per selected architecture (`selected`: indices into the outcome's test).
fn pool(
    outcome: &Outcome,
    claim: &Claim,
    selected: &[usize],
    replicates: &[ReplicateVerdict],
) -> Result<Vec<PooledVerdict>, AnalysisError> {
    let non_inferiority = claim.kind.test() == ClaimTest::NonInferiority;
    let views = outcome.replicate_views();
    let mut out = Vec::new();
    for (k, &a) in selected.iter().enumerate() {
        let arch = &outcome.test[a];
        let per: Vec<&ArchVerdict> = replicates.iter().map(|r| &r.architectures[k]).collect();
        let mut v = PooledVerdict {
            architecture: arch.architecture.clone(),
            crossed: None,
            dropped_runs: 0,
            delta: 0.0,
            holds: false,
            decided: by_rule(Decision::Undecided),
            reason: PooledReason::NoCompleteRun,
        };
        if let Some(r) = per.iter().position(|p| p.meta_diverged > 0) {
            v.reason = PooledReason::MetaDiverged {
                replicate: replicates[r].replicate,
            };
            v.decided = by_rule(Decision::Refuted);
            out.push(v);
            continue;
        }
        // Every replicate's meta − baseline, run by run.
        let mut rows = Vec::new();
        for view in &views {
            let meta = view.meta(a);
            let base = baseline_of(claim, view, arch).and_then(|b| method(arch, &b));
            if let (Some(m), Some(b)) = (meta, base) {
                rows.push(differences(
                    &run_scores(m, claim.metric),
                    &run_scores(b, claim.metric),
                ));
            }
        }
        if rows.len() < views.len() {
            v.reason = PooledReason::MissingSessions {
                missing: views.len() - rows.len(),
                replicates: views.len(),
            };
            out.push(v);
            continue;
        }
        let base_means: Vec<f64> = per.iter().filter_map(|p| p.base.map(|b| b.mean)).collect();
        if let Some(d) = claim.delta {
            let mean = base_means.iter().sum::<f64>() / base_means.len().max(1) as f64;
            v.delta = d.resolve(mean);
        }
        let base_diverged: usize = per.iter().map(|p| p.base_diverged).sum();
        if base_diverged > 0 && non_inferiority {
            v.holds = true;
            v.decided = by_rule(Decision::Holds);
            v.reason = PooledReason::BaselineDiverged {
                runs: base_diverged,
            };
            out.push(v);
            continue;
        }
        let what = format!("pooled claim on {}", arch.architecture);
        let Some((ci, dropped)) = crossed_finite(&rows, outcome.ci_level).map_err(stats(&what))?
        else {
            v.reason = PooledReason::NoCompleteRun;
            out.push(v);
            continue;
        };
        v.crossed = Some(ci);
        v.dropped_runs = dropped;
        let lo = ci.lo();
        let threshold = if non_inferiority { -v.delta } else { 0.0 };
        v.holds = lo > threshold;
        v.decided = decided(&ci, threshold, &what)?;
        v.reason = PooledReason::Tested {
            ci,
            dropped,
            lower: lo,
            bound: threshold,
        };
        out.push(v);
    }
    Ok(out)
}

/// A decision a rule made (a divergence), or no data left undecided: no interval, no count.
fn by_rule(decision: Decision) -> Decisiveness {
    Decisiveness {
        decision,
        replicates: 0,
        runs: 0,
        half_width: f64::NAN,
        runs_to_decide: None,
        replicates_to_decide: None,
    }
}

/// The decision of an interval against the test's bound.
fn decided(ci: &CrossedCi, bound: f64, what: &str) -> Result<Decisiveness, AnalysisError> {
    decisiveness(ci, bound).map_err(stats(what))
}
