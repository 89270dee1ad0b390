//! Stage 2, train: one FQI model per (H, ψ) of the grid, on the whole meta-dataset (§4.2).

use crate::experiment::Experiment;
use crate::fqi::{FqiModel, Transition};
use crate::outcome::CollectRecord;
use crate::plan::{Job, Train};

/// The meta-dataset: every session's transitions, sessions in index order.
pub fn dataset(records: &[CollectRecord]) -> Vec<Transition> {
    records.iter().flat_map(|r| r.transitions()).collect()
}

/// Fits the model of `job` on `data` over the grid Λ, with the job's seed.
pub fn fit(x: &Experiment, job: &Job<Train>, data: &[Transition]) -> Result<FqiModel, String> {
    let c = &job.work.candidate;
    x.fqi
        .config(c)
        .fit(data, &x.grid, job.id.seed)
        .map_err(|e| {
            format!(
                "FQI model (H={}, psi={}) on {} tuples: {e}",
                c.horizon,
                c.min_split,
                data.len()
            )
        })
}
