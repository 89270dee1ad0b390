//! Stage 2, train: one FQI model per (H, ψ) of the grid, on the whole meta-dataset (§4.2).

use crate::coords;
use crate::fqi::{ExtraTreesConfig, FqiConfig, FqiModel, Transition};
use crate::seed;
use crate::spec::Spec;

use super::collect::CollectRecord;

/// The meta-dataset: every session's transitions, sessions in index order.
pub fn dataset(records: &[CollectRecord]) -> Vec<Transition> {
    records.iter().flat_map(|r| r.transitions()).collect()
}

/// The FQI settings of model (H, ψ).
pub fn fqi_config(spec: &Spec, horizon: usize, min_split: f64) -> FqiConfig {
    FqiConfig {
        horizon,
        forest: ExtraTreesConfig {
            trees: spec.fqi.trees,
            min_split,
            max_features: spec
                .fqi
                .max_features
                .resolve(crate::metafeatures::COUNT + 1),
        },
        discount: spec.meta.discount,
    }
}

/// Fits Q̂_H with min-split ψ on `data` over the spec's grid Λ.
pub fn fit(
    spec: &Spec,
    data: &[Transition],
    horizon: usize,
    min_split: f64,
) -> Result<FqiModel, String> {
    let seed = seed::derive(
        spec.seed,
        &coords![
            ("stage", "train"),
            ("horizon", horizon),
            ("min_split", format!("{min_split}").as_str())
        ],
    );
    fqi_config(spec, horizon, min_split)
        .fit(data, &spec.meta.lambda_grid(), seed)
        .map_err(|e| {
            format!(
                "FQI model (H={horizon}, psi={min_split}) on {} tuples: {e}",
                data.len()
            )
        })
}
