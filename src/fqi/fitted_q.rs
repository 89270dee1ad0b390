//! Fitted-Q Iteration (Ernst, Geurts, Wehenkel 2005; the paper's §2.1) over the meta-MDP of
//! §4.1: states are metafeature vectors φ, actions are trust-region sizes λ from a grid Λ, and
//! the reward l_t is the learning progress of one TRPO step.
//!
//! The meta-action enters the trees as log10 λ: Extra Trees draw thresholds uniformly over a
//! feature's range, so a raw λ spanning three decades would be split almost only among its
//! largest values. Iteration h = 1 fits Q̂_1 on the regression set
//! {([φ_t, log10 λ_t], l_t)}; iteration h + 1 fits Q̂_{h+1} on the same inputs with targets
//! l_t + γ̃ · max_{λ∈Λ} Q̂_h(φ_{t+1}, λ), without the bootstrap term on a session's last tuple.
//! Each iteration grows a fresh forest from the stream `derive(seed, [("iteration", h)])`.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::extra_trees::{ExtraTrees, ExtraTreesConfig};
use super::{FitError, Transition};
use crate::coords;
use crate::seed::derive;

/// Hyper-parameters of Fitted-Q Iteration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FqiConfig {
    /// Number of iterations H ≥ 1: the model is Q̂_H.
    pub horizon: usize,
    /// The regressor grown at every iteration.
    pub forest: ExtraTreesConfig,
    /// Meta discount γ̃ ≥ 0 (1 in the paper, §4.2).
    pub discount: f64,
}

/// A fitted Q̂_H over the grid Λ: an immutable value. Deserialisation checks its structure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "UncheckedModel")]
pub struct FqiModel {
    horizon: usize,
    /// Λ, strictly ascending.
    grid: Vec<f64>,
    /// Q̂_H on rows [φ, log10 λ].
    forest: ExtraTrees,
}

impl FqiConfig {
    /// Runs `horizon` iterations of FQI on `data` with the action grid `grid` (any order; it is
    /// sorted ascending). Errors on an invalid configuration, an empty data set or grid, a
    /// non-positive, non-finite or repeated λ, ragged or non-finite φ, or a non-finite reward.
    /// The `next_phi` of a `last` tuple is never used and not checked.
    pub fn fit(&self, data: &[Transition], grid: &[f64], seed: u64) -> Result<FqiModel, FitError> {
        self.fit_traced(data, grid, seed).map(|t| t.model)
    }

    /// [`FqiConfig::fit`], keeping what its last iteration regressed on: the same model, the
    /// rows [φ, log10 λ] and targets of iteration H, and Q̂_{H−1} (`None` for H = 1).
    pub fn fit_traced(
        &self,
        data: &[Transition],
        grid: &[f64],
        seed: u64,
    ) -> Result<Traced, FitError> {
        if self.horizon == 0 {
            return Err(FitError::Config("fqi: horizon must be at least 1".into()));
        }
        if !(self.discount.is_finite() && self.discount >= 0.0) {
            return Err(FitError::Config(format!(
                "fqi: discount must be finite and ≥ 0, got {}",
                self.discount
            )));
        }
        let grid = sorted_grid(grid)?;
        let phi_dim = check_data(data)?;
        let width = phi_dim + 1;
        let mut x = Vec::with_capacity(data.len() * width);
        for t in data {
            x.extend_from_slice(&t.phi);
            x.push(libm::log10(t.lambda));
        }
        let iteration_seed = |h: usize| derive(seed, &coords![("iteration", h)]);

        let mut y = targets(data, self.discount, None)?;
        let mut forest = self.forest.fit(&x, width, &y, iteration_seed(1))?;
        let mut previous = None;
        for h in 2..=self.horizon {
            let next_value = max_next_q(&forest, data, &grid);
            y = targets(data, self.discount, Some(&next_value))?;
            let next = self.forest.fit(&x, width, &y, iteration_seed(h))?;
            previous = Some(std::mem::replace(&mut forest, next));
        }
        Ok(Traced {
            model: FqiModel {
                horizon: self.horizon,
                grid,
                forest,
            },
            rows: x,
            targets: y,
            previous,
        })
    }
}

/// A fit with what its last iteration regressed on ([`FqiConfig::fit_traced`]).
#[derive(Clone, Debug)]
pub struct Traced {
    /// The model, the same as [`FqiConfig::fit`]'s.
    pub model: FqiModel,
    /// The rows [φ, log10 λ] of every transition, row-major.
    pub rows: Vec<f64>,
    /// The targets of iteration H.
    pub targets: Vec<f64>,
    /// Q̂_{H−1}, whose greedy value the targets of iteration H bootstrap from (`None` for
    /// H = 1, whose targets are the rewards).
    pub previous: Option<ExtraTrees>,
}

/// The FQI regression targets: `l_t` when `next_value` is None (iteration 1), otherwise
/// `l_t + discount · next_value[t]`, except on `last` tuples, which keep `l_t` (a session's
/// final step has no successor to bootstrap from).
pub fn targets(
    data: &[Transition],
    discount: f64,
    next_value: Option<&[f64]>,
) -> Result<Vec<f64>, FitError> {
    match next_value {
        None => Ok(data.iter().map(|t| t.reward).collect()),
        Some(v) => {
            if v.len() != data.len() {
                return Err(FitError::Shape(format!(
                    "fqi: {} next-state values for {} transitions",
                    v.len(),
                    data.len()
                )));
            }
            Ok(data
                .iter()
                .zip(v)
                .map(|(t, &v)| {
                    if t.last {
                        t.reward
                    } else {
                        t.reward + discount * v
                    }
                })
                .collect())
        }
    }
}

/// Transitions per parallel job of [`max_next_q`].
const NEXT_Q_BLOCK: usize = 32;

/// The most rows (φ, log λ) one `predict_block` call routes when a grid is evaluated: the
/// working memory is at most this many rows of features, whatever the grid's size (a row's
/// value does not depend on the rows routed with it, so the bits are those of one call).
pub const GRID_ROWS: usize = 4096;

/// Q̂(φ_i, λ_j) for every (i, λ_j) of `phis` × `grid`, φ-major, [`GRID_ROWS`] rows at a time,
/// each handed to `take(pair index, value)` in order.
fn over_grid(q: &ExtraTrees, phis: &[&[f64]], grid: &[f64], mut take: impl FnMut(usize, f64)) {
    let pairs = phis.len() * grid.len();
    let rows_per_call = GRID_ROWS.min(pairs);
    let mut rows = Vec::with_capacity(rows_per_call * q.n_features());
    let mut values = vec![0.0; rows_per_call];
    for start in (0..pairs).step_by(GRID_ROWS.max(1)) {
        let end = (start + GRID_ROWS).min(pairs);
        rows.clear();
        for p in start..end {
            rows.extend_from_slice(phis[p / grid.len()]);
            rows.push(libm::log10(grid[p % grid.len()]));
        }
        let out = &mut values[..end - start];
        out.fill(0.0);
        q.predict_block(&rows, out);
        for (p, &v) in (start..end).zip(out.iter()) {
            take(p, v);
        }
    }
}

/// max_{λ∈Λ} Q̂(φ_{t+1}, λ) per transition (0 for `last` tuples, whose value is unused);
/// parallel over blocks of transitions, collected in order. Each block routes its rows through
/// one tree before the next, so a tree stays in cache. The max is the value at
/// [`argmax`]: the first λ's value, replaced only by a strictly greater one.
pub(super) fn max_next_q(q: &ExtraTrees, data: &[Transition], grid: &[f64]) -> Vec<f64> {
    let blocks: Vec<Vec<f64>> = data
        .par_chunks(NEXT_Q_BLOCK)
        .map(|block| {
            let live: Vec<&[f64]> = block
                .iter()
                .filter(|t| !t.last)
                .map(|t| t.next_phi.as_slice())
                .collect();
            let mut best = vec![0.0; live.len()];
            over_grid(q, &live, grid, |p, v| {
                let (i, j) = (p / grid.len(), p % grid.len());
                if j == 0 || v > best[i] {
                    best[i] = v;
                }
            });
            // Only non-last transitions have values, in block order.
            let mut next_value = best.into_iter();
            block
                .iter()
                .map(|t| {
                    if t.last {
                        0.0
                    } else {
                        next_value.next().unwrap_or(0.0)
                    }
                })
                .collect()
        })
        .collect();
    blocks.concat()
}

/// Q̂(φ, λ) for every λ of the grid, in grid order.
fn q_over_grid(q: &ExtraTrees, phi: &[f64], grid: &[f64]) -> Vec<f64> {
    assert_eq!(phi.len() + 1, q.n_features(), "FqiModel: φ length");
    let mut values = vec![0.0; grid.len()];
    over_grid(q, &[phi], grid, |j, v| values[j] = v);
    values
}

/// Index of the largest value; the first (smallest λ) among equals.
fn argmax(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate().skip(1) {
        if v > values[best] {
            best = i;
        }
    }
    best
}

/// The grid sorted ascending, after checking it is non-empty, positive, finite and free of
/// repeats.
fn sorted_grid(grid: &[f64]) -> Result<Vec<f64>, FitError> {
    if grid.is_empty() {
        return Err(FitError::Empty("fqi: the λ grid is empty".into()));
    }
    if let Some(&l) = grid.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
        return Err(FitError::Lambda(format!(
            "fqi: grid λ = {l} is not a positive finite number"
        )));
    }
    let mut sorted = grid.to_vec();
    sorted.sort_by(f64::total_cmp);
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(FitError::Lambda(format!(
            "fqi: grid λ = {} appears twice",
            w[0]
        )));
    }
    Ok(sorted)
}

/// Checks the transitions and returns the common length of φ.
fn check_data(data: &[Transition]) -> Result<usize, FitError> {
    let Some(first) = data.first() else {
        return Err(FitError::Empty("fqi: no transitions".into()));
    };
    let d = first.phi.len();
    for (i, t) in data.iter().enumerate() {
        if t.phi.len() != d {
            return Err(FitError::Shape(format!(
                "fqi: transition {i} has {} metafeatures, transition 0 has {d}",
                t.phi.len()
            )));
        }
        if !t.last && t.next_phi.len() != d {
            return Err(FitError::Shape(format!(
                "fqi: transition {i} has {} next-state metafeatures, expected {d}",
                t.next_phi.len()
            )));
        }
        if let Some(j) = t.phi.iter().position(|v| !v.is_finite()) {
            return Err(FitError::NonFinite(format!(
                "fqi: transition {i}: phi[{j}] = {}",
                t.phi[j]
            )));
        }
        if !t.last {
            if let Some(j) = t.next_phi.iter().position(|v| !v.is_finite()) {
                return Err(FitError::NonFinite(format!(
                    "fqi: transition {i}: next_phi[{j}] = {}",
                    t.next_phi[j]
                )));
            }
        }
        if !t.reward.is_finite() {
            return Err(FitError::NonFinite(format!(
                "fqi: transition {i}: reward = {}",
                t.reward
            )));
        }
        if !(t.lambda.is_finite() && t.lambda > 0.0) {
            return Err(FitError::Lambda(format!(
                "fqi: transition {i}: λ = {} is not a positive finite number",
                t.lambda
            )));
        }
    }
    Ok(d)
}

impl FqiModel {
    /// The number of FQI iterations H behind this Q̂_H.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The action grid Λ, ascending.
    pub fn grid(&self) -> &[f64] {
        &self.grid
    }

    /// The forest Q̂_H, on rows [φ, log10 λ].
    pub fn forest(&self) -> &ExtraTrees {
        &self.forest
    }

    /// Length of φ the model expects.
    pub fn phi_dim(&self) -> usize {
        self.forest.n_features() - 1
    }

    /// Q̂_H(φ, λ), for any λ > 0 (not only grid points).
    ///
    /// # Panics
    /// If `phi.len() != phi_dim()`.
    pub fn q(&self, phi: &[f64], lambda: f64) -> f64 {
        let mut row = Vec::with_capacity(phi.len() + 1);
        row.extend_from_slice(phi);
        row.push(libm::log10(lambda));
        self.forest.predict_one(&row)
    }

    /// Q̂_H(φ, λ) for each λ of [`FqiModel::grid`], in grid order.
    ///
    /// # Panics
    /// If `phi.len() != phi_dim()`.
    pub fn q_values(&self, phi: &[f64]) -> Vec<f64> {
        q_over_grid(&self.forest, phi, &self.grid)
    }

    /// The greedy meta-action argmax_{λ∈Λ} Q̂_H(φ, λ), ties broken to the smallest λ.
    ///
    /// # Panics
    /// If `phi.len() != phi_dim()`; see [`FqiModel::try_greedy`].
    pub fn greedy(&self, phi: &[f64]) -> f64 {
        self.grid[argmax(&self.q_values(phi))]
    }

    /// [`FqiModel::greedy`] with the length and finiteness of φ checked.
    pub fn try_greedy(&self, phi: &[f64]) -> Result<f64, FitError> {
        if phi.len() != self.phi_dim() {
            return Err(FitError::Shape(format!(
                "fqi: φ has {} metafeatures, the model expects {}",
                phi.len(),
                self.phi_dim()
            )));
        }
        if let Some(j) = phi.iter().position(|v| !v.is_finite()) {
            return Err(FitError::NonFinite(format!("fqi: phi[{j}] = {}", phi[j])));
        }
        Ok(self.greedy(phi))
    }
}

/// The serialised form of [`FqiModel`], checked before it becomes a model.
#[derive(Deserialize)]
struct UncheckedModel {
    horizon: usize,
    grid: Vec<f64>,
    forest: ExtraTrees,
}

impl TryFrom<UncheckedModel> for FqiModel {
    type Error = FitError;

    fn try_from(u: UncheckedModel) -> Result<Self, FitError> {
        if u.horizon == 0 {
            return Err(FitError::Corrupt("fqi: horizon 0".into()));
        }
        let sorted = sorted_grid(&u.grid).map_err(|e| FitError::Corrupt(e.to_string()))?;
        if sorted != u.grid {
            return Err(FitError::Corrupt("fqi: grid is not ascending".into()));
        }
        Ok(FqiModel {
            horizon: u.horizon,
            grid: u.grid,
            forest: u.forest,
        })
    }
}
