//! What a fitted Q̂_H relies on, per input (each metafeature of φ, and log10 λ):
//!
//! - **impurity importance** (scikit-learn's `feature_importances_`): the mean over trees of
//!   each tree's normalised total decrease of squared error at the splits on the input,
//!   weighed by the training rows of iteration H with their targets
//!   ([`ExtraTrees::impurity_importances`]);
//! - **permutation importance** (Breiman 2001; scikit-learn's `permutation_importance` with
//!   the mean squared error): on held-out transitions with their iteration-H targets
//!   r + γ̃ max_λ Q̂_{H−1}(φ', λ) (r for a last tuple or H = 1), the increase of the model's
//!   mean squared error when the input's column is shuffled, averaged over `repeats`
//!   shuffles. 0 means the model does not use the input there; it can be slightly negative
//!   by chance.
//!
//! Each shuffle is a Fisher–Yates permutation from a stream derived from `seed`, the column
//! and the repeat; predictions are [`ExtraTrees::predict`]'s (thread-count independent), so
//! the result is bit-identical for any thread count.

use crate::coords;
use crate::rng::Rng;
use crate::seed::derive;

use super::fitted_q::max_next_q;
use super::{targets, FitError, FqiConfig, Transition};

/// The importances of one fitted model, one entry per input (φ's entries, then log10 λ).
#[derive(Clone, Debug, PartialEq)]
pub struct Importances {
    /// Normalised impurity importances (sum 1 when some tree split).
    pub impurity: Vec<f64>,
    /// Permutation importances: increase of the held-out mean squared error.
    pub permutation: Vec<f64>,
    /// The held-out mean squared error with nothing shuffled.
    pub base_mse: f64,
}

/// The importances of the model `cfg` fits on `data` with `seed` (refitted: the model is the
/// one [`FqiConfig::fit`] gives), permutation importances on `held_out` (NaN when it is
/// empty).
pub fn importances(
    cfg: &FqiConfig,
    data: &[Transition],
    grid: &[f64],
    seed: u64,
    held_out: &[Transition],
    repeats: usize,
    permutation_seed: u64,
) -> Result<Importances, FitError> {
    let traced = cfg.fit_traced(data, grid, seed)?;
    let forest = traced.model.forest();
    let impurity = forest.impurity_importances(&traced.rows, &traced.targets)?;
    let width = forest.n_features();
    if held_out.is_empty() {
        // No held-out transitions (every validation session stopped at once): no
        // permutation importance to measure.
        return Ok(Importances {
            impurity,
            permutation: vec![f64::NAN; width],
            base_mse: f64::NAN,
        });
    }
    let mut rows = Vec::with_capacity(held_out.len() * width);
    for t in held_out {
        if t.phi.len() + 1 != width {
            return Err(FitError::Shape(format!(
                "importances: φ has {} entries, the model {}",
                t.phi.len(),
                width - 1
            )));
        }
        rows.extend_from_slice(&t.phi);
        rows.push(libm::log10(t.lambda));
    }
    let grid = traced.model.grid();
    let y = match &traced.previous {
        None => targets(held_out, cfg.discount, None)?,
        Some(prev) => targets(
            held_out,
            cfg.discount,
            Some(&max_next_q(prev, held_out, grid)),
        )?,
    };
    let mse = |rows: &[f64]| -> f64 {
        let p = forest.predict(rows);
        let sq: f64 = p.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum();
        sq / y.len() as f64
    };
    let base_mse = mse(&rows);
    let n = held_out.len();
    let permutation = (0..width)
        .map(|j| {
            let mut total = 0.0;
            for k in 0..repeats {
                let mut rng = Rng::new(derive(
                    permutation_seed,
                    &coords![("column", j), ("repeat", k)],
                ));
                let mut order: Vec<usize> = (0..n).collect();
                for i in (1..n).rev() {
                    order.swap(i, rng.below(i + 1));
                }
                let mut shuffled = rows.clone();
                for (i, &from) in order.iter().enumerate() {
                    shuffled[i * width + j] = rows[from * width + j];
                }
                total += mse(&shuffled) - base_mse;
            }
            total / repeats.max(1) as f64
        })
        .collect();
    Ok(Importances {
        impurity,
        permutation,
        base_mse,
    })
}
