//! The shared queries on sessions and outcomes, each rule written once: a session's score,
//! the argmax with its tie rule (the chosen model, the best fixed λ on validation and on
//! test), and per-step values of a session.

use crate::experiment::{Candidate, Criterion, FqiCandidate, Method};
use crate::session::SessionLog;

use super::{CandidateScore, TestArchitecture, TestMethod, ValidationRecord, ValidationSummary};

/// A session's score: the mean of its learning curve Ĵ(B_0..B_T) (`mean_return`) or Ĵ(B_T)
/// (`final_return`). A session that stopped on a non-finite value scores −∞, so that a
/// candidate that diverges is never chosen over one that does not.
pub fn score(log: &SessionLog, criterion: Criterion) -> f64 {
    if log.stopped.is_some() {
        return f64::NEG_INFINITY;
    }
    match criterion {
        Criterion::MeanReturn => {
            let c = log.curve();
            c.iter().sum::<f64>() / c.len() as f64
        }
        Criterion::FinalReturn => log.final_return_mean,
    }
}

/// The mean of `xs`, −∞ for none.
fn mean_or_worst(xs: &[f64]) -> f64 {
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

/// The argmax of `means` (NaN lowest); among equal means the index `prefer(i, j)` favours
/// over the best so far. `None` for no candidates.
pub fn argmax(means: &[f64], prefer: impl Fn(usize, usize) -> bool) -> Option<usize> {
    let mut best: Option<usize> = None;
    for i in 0..means.len() {
        best = Some(match best {
            None => i,
            Some(b) => {
                let (s, sb) = (rank(means[i]), rank(means[b]));
                if s > sb || (s == sb && prefer(i, b)) {
                    i
                } else {
                    b
                }
            }
        });
    }
    best
}

/// Index of the best model: highest mean score; ties to the simpler model (smaller H, then
/// larger ψ).
pub fn choose_model(grid: &[FqiCandidate], means: &[f64]) -> Option<usize> {
    let n = grid.len().min(means.len());
    argmax(&means[..n], |i, b| {
        let (a, c) = (grid[i], grid[b]);
        a.horizon < c.horizon || (a.horizon == c.horizon && a.min_split > c.min_split)
    })
}

/// Index of the best fixed λ: highest mean score; ties to the smaller λ.
pub fn choose_fixed(lambdas: &[f64], means: &[f64]) -> Option<usize> {
    let n = lambdas.len().min(means.len());
    argmax(&means[..n], |i, b| lambdas[i] < lambdas[b])
}

/// Scores the validation sessions under `criterion` and chooses the model among `models`
/// and the best λ among `fixed`. Errors when there is no model to choose.
pub fn summarize(
    criterion: Criterion,
    models: &[FqiCandidate],
    fixed: &[f64],
    records: &[ValidationRecord],
) -> Result<ValidationSummary, String> {
    let mut model_scores = vec![Vec::new(); models.len()];
    let mut fixed_scores = vec![Vec::new(); fixed.len()];
    for rec in records {
        let s = score(&rec.log, criterion);
        match rec.candidate {
            Candidate::Model { index, .. } => {
                if let Some(v) = model_scores.get_mut(index) {
                    v.push(s);
                }
            }
            Candidate::Fixed(l) => {
                // The fixed λ values are distinct (validated); match by value.
                if let Some(i) = fixed.iter().position(|&x| x == l) {
                    fixed_scores[i].push(s);
                }
            }
        }
    }
    let model_means: Vec<f64> = model_scores.iter().map(|v| mean_or_worst(v)).collect();
    let fixed_means: Vec<f64> = fixed_scores.iter().map(|v| mean_or_worst(v)).collect();
    let chosen_model =
        choose_model(models, &model_means).ok_or("the FQI grid is empty: no model to choose")?;
    let best_fixed = choose_fixed(fixed, &fixed_means);
    let mut candidates = Vec::with_capacity(models.len() + fixed.len());
    for (index, (&fqi, scores)) in models.iter().zip(model_scores).enumerate() {
        candidates.push(CandidateScore {
            candidate: Candidate::Model { index, fqi },
            scores,
            mean: model_means[index],
            chosen: index == chosen_model,
        });
    }
    for (i, (&l, scores)) in fixed.iter().zip(fixed_scores).enumerate() {
        candidates.push(CandidateScore {
            candidate: Candidate::Fixed(l),
            scores,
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

/// The best fixed λ on validation (of `validation`, one replicate's summary), if the
/// experiment has fixed-λ baselines.
pub fn best_fixed_on_validation(validation: &ValidationSummary) -> Option<Method> {
    validation
        .candidates
        .iter()
        .find_map(|c| match c.candidate {
            Candidate::Fixed(l) if c.chosen => Some(Method::Fixed(l)),
            _ => None,
        })
}

/// The best fixed-λ method of `arch` on its own test runs under `criterion`: highest mean
/// score (a diverged run counts −∞), ties to the smaller λ.
pub fn best_fixed_on_test(arch: &TestArchitecture, criterion: Criterion) -> Option<&TestMethod> {
    let fixed: Vec<(&TestMethod, f64)> = arch
        .methods
        .iter()
        .filter_map(|m| m.method.fixed_lambda().map(|l| (m, l)))
        .collect();
    let lambdas: Vec<f64> = fixed.iter().map(|(_, l)| *l).collect();
    let means: Vec<f64> = fixed
        .iter()
        .map(|(m, _)| mean_or_worst(&run_scores(m, criterion)))
        .collect();
    choose_fixed(&lambdas, &means).map(|i| fixed[i].0)
}

/// The best schedule of `arch` on its own test runs under `criterion`: highest mean score (a
/// diverged run counts −∞), ties to the earlier schedule of the spec.
pub fn best_schedule_on_test(arch: &TestArchitecture, criterion: Criterion) -> Option<&TestMethod> {
    let schedules: Vec<&TestMethod> = arch
        .methods
        .iter()
        .filter(|m| matches!(m.method, Method::Schedule { .. }))
        .collect();
    let means: Vec<f64> = schedules
        .iter()
        .map(|m| mean_or_worst(&run_scores(m, criterion)))
        .collect();
    argmax(&means, |_, _| false).map(|i| schedules[i])
}

/// The sessions of `method` on `arch`.
pub fn method<'a>(arch: &'a TestArchitecture, method: &Method) -> Option<&'a TestMethod> {
    arch.methods.iter().find(|m| &m.method == method)
}

/// Each run's score under `criterion`, in run order (−∞ for a run that diverged).
pub fn run_scores(method: &TestMethod, criterion: Criterion) -> Vec<f64> {
    method
        .runs
        .iter()
        .map(|r| score(&r.log, criterion))
        .collect()
}

/// Ĵ(B_step) of a session, `None` when the session did not reach `step` or it is not finite.
pub fn return_at(log: &SessionLog, step: usize) -> Option<f64> {
    let v = match step.cmp(&log.steps.len()) {
        std::cmp::Ordering::Less => log.steps[step].return_mean,
        std::cmp::Ordering::Equal => log.final_return_mean,
        std::cmp::Ordering::Greater => return None,
    };
    v.is_finite().then_some(v)
}

/// λ_step of a session, `None` at or after its last update.
pub fn lambda_at(log: &SessionLog, step: usize) -> Option<f64> {
    log.steps
        .get(step)
        .map(|s| s.lambda)
        .filter(|l| l.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(g: &[(usize, f64)]) -> Vec<FqiCandidate> {
        g.iter()
            .map(|&(horizon, min_split)| FqiCandidate { horizon, min_split })
            .collect()
    }

    #[test]
    fn ties_go_to_smaller_horizon_then_larger_min_split() {
        let g = grid(&[(3, 1e-3), (1, 1e-3), (1, 5e-2), (5, 5e-2)]);
        assert_eq!(choose_model(&g, &[1.0, 1.0, 1.0, 1.0]), Some(2));
        assert_eq!(choose_model(&g, &[2.0, 1.0, 1.0, 1.0]), Some(0));
        assert_eq!(choose_model(&g, &[f64::NAN, 0.0, -1.0, -1.0]), Some(1));
        assert_eq!(choose_model(&[], &[]), None);
    }

    #[test]
    fn fixed_ties_go_to_smaller_lambda() {
        assert_eq!(choose_fixed(&[1.0, 0.1, 3.0], &[5.0, 5.0, 4.0]), Some(1));
        assert_eq!(choose_fixed(&[1.0, 0.1, 3.0], &[5.0, 4.0, 6.0]), Some(2));
    }
}
