//! What the replicates show: every replicate × test architecture × method with its score's
//! CI and meta − that method paired over runs ([`replicate_rows`], `replicates.csv` and the
//! summary's replicate section), and the same pooled over the replicates ([`pooled_rows`],
//! `pooled.csv`). The pooled meta curve of the figures is [`super::curves::pooled_meta_curve`].
//!
//! Every replicate has its own meta-dataset, FQI grid, validation and model; the test runs
//! and the baselines' sessions are shared (common random numbers), so a baseline's row is the
//! same in every replicate except for which baseline is the best fixed λ on validation.
//!
//! **Pooling** is over the crossed design replicate × test run ([`crate::stats::crossed`]): meta's
//! score on run j in replicate r, or meta − a method there, one cell each; the interval of
//! the grand mean counts the replicates' variation, the test tasks' and their interaction, so
//! it estimates the expectation over the meta-learning *and* the task distribution. Runs that
//! are not finite in every replicate are left out of the design (`dropped_runs` counts them);
//! a design whose rows are all the same (one replicate, a shared baseline) is the t-interval
//! over its runs.

use crate::experiment::{Criterion, FqiCandidate, Method};
use crate::outcome::queries::{
    best_fixed_on_test, best_fixed_on_validation, best_schedule_on_test, method, run_scores,
};
use crate::outcome::{Outcome, ReplicateView, TestArchitecture, TestMethod};
use crate::stats::finite::{ci_of_finite, crossed_finite, differences, finite_part, paired_finite};
use crate::stats::{Ci, CrossedCi, Paired};

use super::error::{stats, AnalysisError};

/// The claim baselines of one replicate on one architecture, chosen once per table block.
struct Baselines {
    fixed_validation: Option<Method>,
    fixed_test: Option<Method>,
    schedule_test: Option<Method>,
}

impl Baselines {
    fn of(view: &ReplicateView<'_>, arch: &TestArchitecture, criterion: Criterion) -> Baselines {
        Baselines {
            fixed_validation: best_fixed_on_validation(view.validation),
            fixed_test: best_fixed_on_test(arch, criterion).map(|b| b.method.clone()),
            schedule_test: best_schedule_on_test(arch, criterion).map(|b| b.method.clone()),
        }
    }

    /// The claim baselines `m` is, `;`-separated (`best_fixed_validation;best_fixed_test`),
    /// `meta` for meta's own row, `none` when it is no baseline (text cells are never empty).
    fn roles(&self, m: &Method) -> String {
        if *m == Method::Meta {
            return "meta".into();
        }
        let mut r = Vec::new();
        if self.fixed_validation.as_ref() == Some(m) {
            r.push("best_fixed_validation");
        }
        if self.fixed_test.as_ref() == Some(m) {
            r.push("best_fixed_test");
        }
        if *m == Method::Random {
            r.push("random");
        }
        if self.schedule_test.as_ref() == Some(m) {
            r.push("best_schedule_test");
        }
        if r.is_empty() {
            return "none".into();
        }
        r.join(";")
    }
}

/// One (replicate, test architecture, method): the method's scores and meta (of that
/// replicate) − the method paired over the runs where both are finite.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplicateRow {
    pub replicate: usize,
    pub architecture: String,
    pub seen_in_training: bool,
    /// The replicate's chosen model.
    pub chosen_model: FqiCandidate,
    pub method: Method,
    /// The claim baselines it is (`;`-separated), `meta`, or `none`.
    pub baseline_of: String,
    /// The CI of its finite scores.
    pub score: Option<Ci>,
    /// Its runs that diverged.
    pub diverged: usize,
    /// Meta − the method (`None` on meta's own row).
    pub diff: Option<Paired>,
}

/// Every (replicate, test architecture, method), scored by the validation criterion: per
/// replicate, per architecture, its methods in order (meta's row left out where the replicate
/// has no meta sessions).
pub fn replicate_rows(outcome: &Outcome) -> Result<Vec<ReplicateRow>, AnalysisError> {
    let level = outcome.ci_level;
    let criterion = outcome.validation.criterion;
    let mut out = Vec::new();
    for view in outcome.replicate_views() {
        for (a, arch) in outcome.test.iter().enumerate() {
            let meta = view.meta(a);
            let meta_scores = meta.map(|m| run_scores(m, criterion));
            let baselines = Baselines::of(&view, arch, criterion);
            for m in &arch.methods {
                let sessions: &TestMethod = if m.method == Method::Meta {
                    match meta {
                        Some(s) => s,
                        None => continue,
                    }
                } else {
                    m
                };
                let scores = run_scores(sessions, criterion);
                let what = format!(
                    "replicate {} {} {}",
                    view.replicate,
                    arch.architecture,
                    m.method.label()
                );
                let score = ci_of_finite(&scores, level).map_err(stats(&what))?;
                let diff: Option<Paired> = match (&meta_scores, m.method == Method::Meta) {
                    (Some(ms), false) => paired_finite(ms, &scores, level).map_err(stats(&what))?,
                    _ => None,
                };
                out.push(ReplicateRow {
                    replicate: view.replicate,
                    architecture: arch.architecture.clone(),
                    seen_in_training: arch.seen_in_training,
                    chosen_model: view.chosen_model.candidate,
                    method: m.method.clone(),
                    baseline_of: baselines.roles(&m.method),
                    score,
                    diverged: finite_part(&scores).1,
                    diff,
                });
            }
        }
    }
    Ok(out)
}

/// One method on one architecture pooled over the replicates.
#[derive(Clone, Debug, PartialEq)]
pub struct PooledRow {
    pub architecture: String,
    pub seen_in_training: bool,
    /// A method's label, or `best_fixed_validation` for each replicate's best fixed λ on validation.
    pub method: String,
    /// The claim baselines it is (`;`-separated), `meta`, or `none`.
    pub baseline_of: String,
    /// The design of the method's scores (replicates × runs; the same row in every replicate
    /// for a shared baseline).
    pub score: Option<CrossedCi>,
    /// The design of meta − the method (`None` on meta's own row).
    pub diff: Option<CrossedCi>,
    /// Runs left out of the design that decides the row (the difference's, else the score's).
    pub dropped_runs: usize,
}

/// Each replicate's scores of a method (`None` in a replicate without them).
type ScoreRows = Vec<Option<Vec<f64>>>;

/// The scores of `m` in every replicate (`None` in a replicate without them).
fn score_rows(
    views: &[ReplicateView<'_>],
    a: usize,
    arch: &TestArchitecture,
    criterion: Criterion,
    m: impl Fn(&ReplicateView<'_>) -> Option<Method>,
) -> ScoreRows {
    views
        .iter()
        .map(|view| {
            let sessions = match m(view)? {
                Method::Meta => view.meta(a)?,
                other => method(arch, &other)?,
            };
            Some(run_scores(sessions, criterion))
        })
        .collect()
}

/// Every (architecture, method) pooled over the replicates: meta, then each method of the
/// architecture, then `best_fixed_validation` (each replicate's best fixed λ on validation).
pub fn pooled_rows(outcome: &Outcome) -> Result<Vec<PooledRow>, AnalysisError> {
    let level = outcome.ci_level;
    let criterion = outcome.validation.criterion;
    let views = outcome.replicate_views();
    let mut out = Vec::new();
    for (a, arch) in outcome.test.iter().enumerate() {
        let meta = score_rows(&views, a, arch, criterion, |_| Some(Method::Meta));
        let meta: Vec<Vec<f64>> = meta.into_iter().flatten().collect();
        let fixed_test = best_fixed_on_test(arch, criterion).map(|b| b.method.clone());
        let schedule_test = best_schedule_on_test(arch, criterion).map(|b| b.method.clone());
        // (label, roles, each replicate's scores)
        let mut entries: Vec<(String, String, ScoreRows)> = Vec::new();
        for m in &arch.methods {
            let roles = if m.method == Method::Meta {
                "meta".to_string()
            } else {
                let mut r = Vec::new();
                if fixed_test.as_ref() == Some(&m.method) {
                    r.push("best_fixed_test");
                }
                if m.method == Method::Random {
                    r.push("random");
                }
                if schedule_test.as_ref() == Some(&m.method) {
                    r.push("best_schedule_test");
                }
                if r.is_empty() {
                    "none".to_string()
                } else {
                    r.join(";")
                }
            };
            let rows = score_rows(&views, a, arch, criterion, |_| Some(m.method.clone()));
            entries.push((m.method.label(), roles, rows));
        }
        let best = score_rows(&views, a, arch, criterion, |v| {
            best_fixed_on_validation(v.validation)
        });
        entries.push((
            "best_fixed_validation".into(),
            "best_fixed_validation".into(),
            best,
        ));
        for (label, roles, rows) in entries {
            let what = format!("pooled {} {label}", arch.architecture);
            let rows: Vec<Vec<f64>> = rows.into_iter().flatten().collect();
            if rows.is_empty() {
                continue;
            }
            let score = crossed_finite(&rows, level).map_err(stats(&what))?;
            let diff = if roles == "meta" || meta.len() != rows.len() {
                None
            } else {
                let d: Vec<Vec<f64>> = meta
                    .iter()
                    .zip(&rows)
                    .map(|(m, b)| differences(m, b))
                    .collect();
                crossed_finite(&d, level).map_err(stats(&what))?
            };
            let dropped = diff.or(score).map_or(0, |(_, k)| k);
            out.push(PooledRow {
                architecture: arch.architecture.clone(),
                seen_in_training: arch.seen_in_training,
                method: label,
                baseline_of: roles,
                score: score.map(|(c, _)| c),
                diff: diff.map(|(c, _)| c),
                dropped_runs: dropped,
            });
        }
    }
    Ok(out)
}
