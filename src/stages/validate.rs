//! Stage 3, validate: each FQI model of the grid, and each fixed λ of the baseline grid,
//! drives xTRPO on validation tasks × validation architectures × runs; a model's score is the
//! mean of its sessions' criterion. The best (H, ψ) is chosen, ties to the simplest model
//! (smaller H, then larger ψ); the best fixed λ on validation is chosen the same way (ties to
//! the smaller λ), so that a baseline tuned like the model is available to the report.
//!
//! Every candidate of a validation run (task, architecture, run) starts from the same task,
//! initial policy and rollout noise, so that the comparison is paired.

use serde::{Deserialize, Serialize};

use crate::fqi::FqiModel;
use crate::json_f64;
use crate::plan::{self, Candidate};
use crate::session::{self, Chooser, Fixed, Meta, SessionLog};
use crate::spec::{CriterionName, Spec};

use super::{draw_task, init_policy, session_config, stream, TaskValues};

/// The artifact of one validation job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidationRecord {
    /// `fqi(3,0.001)` or `fixed:0.1`.
    pub candidate: String,
    /// Validation task index.
    pub task: usize,
    /// Its parameter values.
    pub task_values: TaskValues,
    /// Architecture label.
    pub architecture: String,
    /// Run index.
    pub run: usize,
    /// The session.
    pub log: SessionLog,
}

/// Runs the validation session of `candidate` on (task, architecture, run). `model` must be
/// the candidate's fitted model for [`Candidate::Model`].
pub fn session(
    spec: &Spec,
    candidate: &Candidate,
    model: Option<&FqiModel>,
    task: usize,
    architecture: usize,
    run: usize,
) -> Result<ValidationRecord, String> {
    let archs = spec.policy.validation_architectures();
    let arch = archs
        .get(architecture)
        .ok_or_else(|| format!("no validation architecture number {architecture}"))?;
    let label = arch.label();
    let (env, task_values) = draw_task(
        spec,
        &spec.env.validation_task(),
        plan::validation_task_seed(spec, task),
    )?;
    let run_seed = plan::validation_run_seed(spec, task, &label, run);
    let policy = init_policy(spec, &env, arch, stream(run_seed, "policy"));
    let cfg = session_config(spec, spec.validation.steps, false);
    let (name, log) = match candidate {
        Candidate::Model(m) => {
            let model =
                model.ok_or_else(|| format!("validation of model {m} needs its fitted model"))?;
            let grid = spec.fqi.grid();
            let (h, psi) = grid
                .get(*m)
                .copied()
                .ok_or_else(|| format!("no FQI model number {m}"))?;
            let mut chooser = Meta(model);
            (
                plan::model_label(h, psi),
                run_with(&env, policy, &cfg, &mut chooser, run_seed),
            )
        }
        Candidate::Fixed(l) => (
            plan::Method::Fixed(*l).label(),
            run_with(&env, policy, &cfg, &mut Fixed(*l), run_seed),
        ),
    };
    Ok(ValidationRecord {
        candidate: name,
        task,
        task_values,
        architecture: label,
        run,
        log,
    })
}

fn run_with(
    env: &crate::env::Env,
    policy: crate::policy::Policy,
    cfg: &session::SessionConfig,
    chooser: &mut dyn Chooser,
    run_seed: u64,
) -> SessionLog {
    session::run(env, policy, cfg, chooser, stream(run_seed, "rollout"))
}

/// A session's score: the mean of its learning curve Ĵ(B_0..B_T) (`mean_return`) or Ĵ(B_T)
/// (`final_return`). A session that stopped on a non-finite value scores −∞, so that a
/// candidate that diverges is never chosen over one that does not.
pub fn score(log: &SessionLog, criterion: CriterionName) -> f64 {
    if log.stopped.is_some() {
        return f64::NEG_INFINITY;
    }
    match criterion {
        CriterionName::MeanReturn => {
            let c = log.curve();
            c.iter().sum::<f64>() / c.len() as f64
        }
        CriterionName::FinalReturn => log.final_return_mean,
    }
}

/// One candidate's validation result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateScore {
    /// `fqi(3,0.001)` or `fixed:0.1`.
    pub label: String,
    /// H, for a model.
    pub horizon: Option<usize>,
    /// ψ, for a model.
    pub min_split: Option<f64>,
    /// λ, for a fixed baseline.
    pub lambda: Option<f64>,
    /// Per-session scores in job order (task, then architecture, then run).
    #[serde(with = "json_f64::vec")]
    pub scores: Vec<f64>,
    /// Their mean (the selection criterion).
    #[serde(with = "json_f64")]
    pub mean: f64,
    /// Whether this candidate was chosen (the model among models, the λ among fixed λ).
    pub chosen: bool,
}

fn mean(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        return f64::NEG_INFINITY;
    }
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// NaN ranks below everything.
fn rank(x: f64) -> f64 {
    if x.is_nan() {
        f64::NEG_INFINITY
    } else {
        x
    }
}

/// Index of the best model: highest mean score; ties to smaller H, then larger ψ.
pub fn choose_model(grid: &[(usize, f64)], means: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for i in 0..grid.len().min(means.len()) {
        best = Some(match best {
            None => i,
            Some(b) => {
                let (s, sb) = (rank(means[i]), rank(means[b]));
                let simpler =
                    grid[i].0 < grid[b].0 || (grid[i].0 == grid[b].0 && grid[i].1 > grid[b].1);
                if s > sb || (s == sb && simpler) {
                    i
                } else {
                    b
                }
            }
        });
    }
    best
}

/// Index of the best fixed λ: highest mean score; ties to the smaller λ.
pub fn choose_fixed(lambdas: &[f64], means: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for i in 0..lambdas.len().min(means.len()) {
        best = Some(match best {
            None => i,
            Some(b) => {
                let (s, sb) = (rank(means[i]), rank(means[b]));
                if s > sb || (s == sb && lambdas[i] < lambdas[b]) {
                    i
                } else {
                    b
                }
            }
        });
    }
    best
}

/// The validation summary: every candidate's scores, the chosen model and best fixed λ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidationSummary {
    /// The criterion used.
    pub criterion: CriterionName,
    /// Models in `fqi.grid()` order, then fixed λ in `test.fixed` order.
    pub candidates: Vec<CandidateScore>,
    /// Index (into `fqi.grid()`) of the chosen model.
    pub chosen_model: usize,
    /// Index (into `test.fixed`) of the best fixed λ on validation, if there are any.
    pub best_fixed: Option<usize>,
}

/// Scores the validation records (`records[i]` belongs to `candidates[i]`, in plan order) and
/// chooses. Errors when the grid is empty.
pub fn summarize(
    spec: &Spec,
    jobs: &[(Candidate, &ValidationRecord)],
) -> Result<ValidationSummary, String> {
    let criterion = spec.validation.criterion;
    let grid = spec.fqi.grid();
    let mut model_scores = vec![Vec::new(); grid.len()];
    let mut fixed_scores = vec![Vec::new(); spec.test.fixed.len()];
    for (cand, rec) in jobs {
        let s = score(&rec.log, criterion);
        match cand {
            Candidate::Model(m) => {
                if let Some(v) = model_scores.get_mut(*m) {
                    v.push(s);
                }
            }
            Candidate::Fixed(l) => {
                // The fixed λ values are distinct (validated); match by value.
                if let Some(i) = spec.test.fixed.iter().position(|x| x == l) {
                    fixed_scores[i].push(s);
                }
            }
        }
    }
    let model_means: Vec<f64> = model_scores.iter().map(|v| mean(v)).collect();
    let fixed_means: Vec<f64> = fixed_scores.iter().map(|v| mean(v)).collect();
    let chosen_model =
        choose_model(&grid, &model_means).ok_or("the FQI grid is empty: no model to choose")?;
    let best_fixed = choose_fixed(&spec.test.fixed, &fixed_means);
    let mut candidates = Vec::new();
    for (m, &(h, psi)) in grid.iter().enumerate() {
        candidates.push(CandidateScore {
            label: plan::model_label(h, psi),
            horizon: Some(h),
            min_split: Some(psi),
            lambda: None,
            scores: model_scores[m].clone(),
            mean: model_means[m],
            chosen: m == chosen_model,
        });
    }
    for (i, &l) in spec.test.fixed.iter().enumerate() {
        candidates.push(CandidateScore {
            label: plan::Method::Fixed(l).label(),
            horizon: None,
            min_split: None,
            lambda: Some(l),
            scores: fixed_scores[i].clone(),
            mean: fixed_means[i],
            chosen: Some(i) == best_fixed,
        });
    }
    Ok(ValidationSummary {
        criterion,
        candidates,
        chosen_model,
        best_fixed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_go_to_smaller_horizon_then_larger_min_split() {
        let grid = [(3, 1e-3), (1, 1e-3), (1, 5e-2), (5, 5e-2)];
        assert_eq!(choose_model(&grid, &[1.0, 1.0, 1.0, 1.0]), Some(2));
        assert_eq!(choose_model(&grid, &[2.0, 1.0, 1.0, 1.0]), Some(0));
        assert_eq!(choose_model(&grid, &[f64::NAN, 0.0, -1.0, -1.0]), Some(1));
        assert_eq!(choose_model(&[], &[]), None);
    }

    #[test]
    fn fixed_ties_go_to_smaller_lambda() {
        assert_eq!(choose_fixed(&[1.0, 0.1, 3.0], &[5.0, 5.0, 4.0]), Some(1));
        assert_eq!(choose_fixed(&[1.0, 0.1, 3.0], &[5.0, 4.0, 6.0]), Some(2));
    }
}
