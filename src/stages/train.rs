//! Stage 2, train: one FQI model per (H, ψ) of the grid, on the whole meta-dataset (§4.2).

use crate::experiment::Experiment;
use crate::fqi::{FqiModel, Transition};
use crate::outcome::{CollectRecord, ModelImportance};
use crate::plan::{Job, Train};

/// The meta-dataset: every session's transitions, sessions in index order.
pub fn dataset(records: &[CollectRecord]) -> Vec<Transition> {
    records.iter().flat_map(|r| r.transitions()).collect()
}

/// Why a meta-dataset may hold fewer tuples than planned: how many of its sessions stopped on
/// a non-finite value, and the first one's reason (empty when none stopped). Carried into
/// the error of a fit that fails, so that "0 tuples" names its cause.
pub fn stops(records: &[CollectRecord]) -> String {
    let stopped: Vec<&CollectRecord> = records.iter().filter(|r| r.log.stopped.is_some()).collect();
    match stopped.first().and_then(|r| r.log.stopped.as_ref().map(|s| (r.session, s))) {
        None => String::new(),
        Some((session, s)) => format!(
            "; {} of {} meta-dataset sessions stopped early (first: session {session} at step {}: {})",
            stopped.len(),
            records.len(),
            s.step,
            s.reason
        ),
    }
}

/// `data` restricted to the model's inputs (itself when the model sees every metafeature).
fn projected<'a>(x: &Experiment, data: &'a [Transition]) -> std::borrow::Cow<'a, [Transition]> {
    if x.fqi.sees_all() {
        return std::borrow::Cow::Borrowed(data);
    }
    std::borrow::Cow::Owned(
        data.iter()
            .map(|t| Transition {
                phi: x.fqi.project(&t.phi),
                next_phi: x.fqi.project(&t.next_phi),
                ..t.clone()
            })
            .collect(),
    )
}

/// Fits the model of `job` on `data` over the grid Λ, with the job's seed.
pub fn fit(x: &Experiment, job: &Job<Train>, data: &[Transition]) -> Result<FqiModel, String> {
    let c = &job.work.candidate;
    let data = projected(x, data);
    x.fqi
        .config(c)
        .fit(&data, &x.grid, job.id.seed)
        .map_err(|e| {
            format!(
                "FQI model (H={}, psi={}) on {} tuples: {e}",
                c.horizon,
                c.min_split,
                data.len()
            )
        })
}

/// Shuffles per input of the permutation importance.
pub const PERMUTATION_REPEATS: usize = 5;

/// What the model of `job` relies on: its impurity importances on the meta-dataset `data`
/// (the model refitted with the job's seed: the same model as [`fit`]'s) and its permutation
/// importances on `held_out` (the validation sessions' transitions), per input of the model
/// (its metafeatures, then log10 λ).
pub fn importance(
    x: &Experiment,
    job: &Job<Train>,
    data: &[Transition],
    held_out: &[Transition],
) -> Result<ModelImportance, String> {
    let c = &job.work.candidate;
    let (data, held) = (projected(x, data), projected(x, held_out));
    let seed = crate::seed::stream(job.id.seed, "importance");
    let imp = crate::fqi::importances(
        &x.fqi.config(c),
        &data,
        &x.grid,
        job.id.seed,
        &held,
        PERMUTATION_REPEATS,
        seed,
    )
    .map_err(|e| {
        format!(
            "importances of FQI model (H={}, psi={}): {e}",
            c.horizon, c.min_split
        )
    })?;
    let mut inputs: Vec<String> = x
        .fqi
        .inputs
        .iter()
        .map(|&i| crate::metafeatures::NAMES[i].to_string())
        .collect();
    inputs.push("log10_lambda".into());
    Ok(ModelImportance {
        model: c.label(),
        inputs,
        impurity: imp.impurity,
        permutation: imp.permutation,
        base_mse: imp.base_mse,
        train_tuples: data.len(),
        held_out_tuples: held.len(),
        repeats: PERMUTATION_REPEATS,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{SessionLog, Stopped};

    fn record(session: usize, stopped: Option<(usize, &str)>) -> CollectRecord {
        CollectRecord {
            session,
            task: Vec::new(),
            architecture: "linear".into(),
            log: SessionLog {
                steps: Vec::new(),
                final_return_mean: f64::NAN,
                final_return_var: f64::NAN,
                final_phi: Vec::new(),
                stopped: stopped.map(|(step, reason)| Stopped {
                    step,
                    reason: reason.into(),
                }),
            },
        }
    }

    #[test]
    fn stops_name_how_many_sessions_stopped_and_the_first_reason() {
        assert_eq!(stops(&[record(0, None)]), "");
        let s = stops(&[
            record(0, None),
            record(1, Some((0, "non-finite return statistics of B_0"))),
            record(2, Some((2, "other"))),
        ]);
        assert_eq!(
            s,
            "; 2 of 3 meta-dataset sessions stopped early (first: session 1 at step 0: \
             non-finite return statistics of B_0)"
        );
    }
}
