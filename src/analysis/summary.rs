//! The numbers of `summary.md`: per test architecture and method, the CIs of its mean and
//! final return over the finite runs, how many runs diverged and whether it is the best fixed
//! λ (on validation, on test); then meta − each best fixed λ paired over runs, by both
//! metrics.

use crate::experiment::{Criterion, Method};
use crate::outcome::queries::{best_fixed_on_test, best_fixed_on_validation, method, run_scores};
use crate::outcome::Outcome;
use crate::stats::finite::{ci_of_finite, paired_finite};
use crate::stats::{Ci, Paired};

use super::error::{stats, AnalysisError};

/// One method on one architecture.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodSummary {
    pub method: Method,
    /// CIs of the finite mean and final returns.
    pub mean_return: Option<Ci>,
    pub final_return: Option<Ci>,
    /// Runs that stopped (diverged).
    pub diverged: usize,
    /// Whether it is the best fixed λ on validation, on test.
    pub best_on_validation: bool,
    pub best_on_test: bool,
}

/// Where a best fixed λ was chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BestOn {
    Validation,
    Test,
    /// The same λ is best on both.
    Both,
}

/// Meta − a best fixed λ by one metric, paired over the runs where both are finite.
#[derive(Clone, Debug, PartialEq)]
pub struct PairedSummary {
    pub baseline: Method,
    pub best_on: BestOn,
    pub metric: Criterion,
    pub diff: Option<Paired>,
}

/// One test architecture's numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct ArchSummary {
    pub architecture: String,
    pub seen_in_training: bool,
    /// Every method, in table order.
    pub methods: Vec<MethodSummary>,
    /// Meta − the best fixed λ (validation's, then test's when it differs), each metric;
    /// `None` without meta sessions or without a best fixed λ.
    pub paired: Option<Vec<PairedSummary>>,
}

/// The numbers of `summary.md`, per test architecture (see the module doc).
pub fn summarise(outcome: &Outcome) -> Result<Vec<ArchSummary>, AnalysisError> {
    let level = outcome.ci_level;
    let criterion = outcome.validation.criterion;
    let best_val = best_fixed_on_validation(&outcome.validation);
    let mut out = Vec::new();
    for arch in &outcome.test {
        let best_test = best_fixed_on_test(arch, criterion).map(|m| m.method.clone());
        let mut methods = Vec::new();
        for m in &arch.methods {
            let what = format!("{} {}", arch.architecture, m.method.label());
            let ci = |metric| ci_of_finite(&run_scores(m, metric), level).map_err(stats(&what));
            methods.push(MethodSummary {
                method: m.method.clone(),
                mean_return: ci(Criterion::MeanReturn)?,
                final_return: ci(Criterion::FinalReturn)?,
                diverged: m.runs.iter().filter(|r| r.log.stopped.is_some()).count(),
                best_on_validation: best_val.as_ref() == Some(&m.method),
                best_on_test: best_test.as_ref() == Some(&m.method),
            });
        }
        let mut summary = ArchSummary {
            architecture: arch.architecture.clone(),
            seen_in_training: arch.seen_in_training,
            methods,
            paired: None,
        };
        let Some(meta) = method(arch, &Method::Meta) else {
            out.push(summary);
            continue;
        };
        let mut baselines: Vec<(Method, BestOn)> = Vec::new();
        match (&best_val, &best_test) {
            (Some(v), Some(t)) if v == t => baselines.push((v.clone(), BestOn::Both)),
            (v, t) => {
                if let Some(b) = v {
                    baselines.push((b.clone(), BestOn::Validation));
                }
                if let Some(b) = t {
                    baselines.push((b.clone(), BestOn::Test));
                }
            }
        }
        if baselines.is_empty() {
            out.push(summary);
            continue;
        }
        let mut paired = Vec::new();
        for (baseline, best_on) in baselines {
            let Some(base) = method(arch, &baseline) else {
                continue;
            };
            let what = format!("{} meta − {}", arch.architecture, baseline.label());
            for metric in [Criterion::MeanReturn, Criterion::FinalReturn] {
                let diff =
                    paired_finite(&run_scores(meta, metric), &run_scores(base, metric), level)
                        .map_err(stats(&what))?;
                paired.push(PairedSummary {
                    baseline: baseline.clone(),
                    best_on,
                    metric,
                    diff,
                });
            }
        }
        summary.paired = Some(paired);
        out.push(summary);
    }
    Ok(out)
}
