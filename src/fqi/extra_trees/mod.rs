//! Extremely randomised trees for regression (Geurts, Ernst, Wehenkel 2006), with the
//! semantics of scikit-learn's `ExtraTreesRegressor` (criterion "squared_error",
//! `bootstrap=False`, `min_samples_leaf=1`, no depth limit):
//!
//! - every tree sees the whole training set (no bootstrap);
//! - at each node, candidate features are drawn without replacement (Fisher–Yates), as in
//!   scikit-learn's `RandomSplitter.node_split`: it stops after `max_features` draws as soon as
//!   at least one drawn feature was non-constant, where constant means a spread
//!   `max − min ≤ 1e-7` in the node; features found constant in a node are remembered and
//!   never drawn again below it;
//! - one threshold per candidate, uniform in [min, max) of the node's values
//!   ([`Rng::uniform`]); a threshold that rounds to max becomes min, so both sides are
//!   non-empty; samples with `x ≤ threshold` go left;
//! - the best candidate maximises the variance-reduction proxy
//!   Σ_left²/n_left + Σ_right²/n_right (scikit-learn's `proxy_impurity_improvement`); the first
//!   candidate wins ties;
//! - a node is a leaf when it has fewer than `min_samples_split = max(2, ⌈ψ·n⌉)` samples, when
//!   its targets are all equal or their variance is ≤ f64::EPSILON (scikit-learn's
//!   `impurity <= EPSILON`), or when every feature is constant in it; a leaf predicts the mean
//!   of its targets (their common value when they are all equal);
//! - the forest predicts the average of its trees, summed in tree order.
//!
//! Tree i draws from its own stream `Rng::new(derive(seed, [("tree", i)]))`; trees are grown in
//! parallel and collected in tree order, so a fit is bit-identical for any thread count.
//!
//! This file owns the forest's API: the hyper-parameters ([`ExtraTreesConfig`]), their checks
//! and `fit`, the fitted forest ([`ExtraTrees`]) with its predictions and its checked
//! deserialisation. One fitted tree, its flat node arrays and their lockstep routing are in
//! `tree`; growing one tree (the split search of the list above) is in `grow`.

mod grow;
mod tree;

pub use grow::FEATURE_THRESHOLD;
pub use tree::{Node, Tree};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::FitError;
use crate::coords;
use crate::rng::Rng;
use crate::seed::derive;
use grow::Grower;
use tree::LANES;

/// Rows per parallel prediction job.
const PREDICT_CHUNK: usize = 256;

/// Hyper-parameters of an Extra Trees forest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExtraTreesConfig {
    /// Number of trees M (≥ 1).
    pub trees: usize,
    /// ψ ∈ [0, 1]: a node with fewer than `max(2, ⌈ψ·n⌉)` samples is a leaf (scikit-learn's
    /// float `min_samples_split`; n is the training-set size).
    pub min_split: f64,
    /// Candidate features drawn per node, K ∈ [1, n_features]; **0 means all features**
    /// (scikit-learn's regressor default, `max_features=1.0`).
    pub max_features: usize,
}

impl ExtraTreesConfig {
    /// `min_samples_split` for a training set of `n` samples: `max(2, ⌈ψ·n⌉)`, as scikit-learn
    /// maps a float `min_samples_split` (`sklearn/tree/_classes.py`).
    pub fn min_samples_split(&self, n: usize) -> usize {
        let m = (self.min_split * n as f64).ceil();
        // ψ ≤ 1 is validated by `fit`; the cast saturates for anything else.
        (m as usize).max(2)
    }

    /// Candidate features per node for `n_features` inputs (resolves 0 to all).
    pub fn candidates(&self, n_features: usize) -> usize {
        if self.max_features == 0 {
            n_features
        } else {
            self.max_features
        }
    }

    fn validate(&self, n_features: usize) -> Result<(), FitError> {
        if self.trees == 0 {
            return Err(FitError::Config(
                "extra trees: trees must be at least 1".into(),
            ));
        }
        if !(0.0..=1.0).contains(&self.min_split) {
            return Err(FitError::Config(format!(
                "extra trees: min_split ψ must be in [0, 1], got {}",
                self.min_split
            )));
        }
        if self.max_features > n_features {
            return Err(FitError::Config(format!(
                "extra trees: max_features {} exceeds the {} features (0 means all)",
                self.max_features, n_features
            )));
        }
        Ok(())
    }

    /// Fits a forest on `x` (row-major, `y.len()` rows × `n_features` columns) and targets `y`.
    ///
    /// Errors: empty data, `x.len() != y.len() · n_features`, NaN/±∞ anywhere in `x` or `y`,
    /// or hyper-parameters out of range.
    pub fn fit(
        &self,
        x: &[f64],
        n_features: usize,
        y: &[f64],
        seed: u64,
    ) -> Result<ExtraTrees, FitError> {
        if n_features == 0 {
            return Err(FitError::Shape(
                "extra trees: n_features must be at least 1".into(),
            ));
        }
        self.validate(n_features)?;
        let n = y.len();
        if n == 0 {
            return Err(FitError::Empty("extra trees: no training samples".into()));
        }
        if x.len() != n * n_features {
            return Err(FitError::Shape(format!(
                "extra trees: x has {} values, expected {} rows × {} features = {}",
                x.len(),
                n,
                n_features,
                n * n_features
            )));
        }
        if n > u32::MAX as usize {
            return Err(FitError::Shape(format!(
                "extra trees: {n} samples exceed the supported {}",
                u32::MAX
            )));
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FitError::NonFinite(format!(
                "extra trees: x[row {}, feature {}] = {}",
                i / n_features,
                i % n_features,
                x[i]
            )));
        }
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(FitError::NonFinite(format!(
                "extra trees: y[{i}] = {}",
                y[i]
            )));
        }

        // Column-major copy, shared by all trees: the root scans each feature as one
        // contiguous column; splits then keep every node's range contiguous per column.
        let mut cols = vec![0.0; n * n_features];
        for (i, row) in x.chunks_exact(n_features).enumerate() {
            for (f, &v) in row.iter().enumerate() {
                cols[f * n + i] = v;
            }
        }
        let grower = Grower {
            cols: &cols,
            n,
            max_features: self.candidates(n_features),
            n_features,
            min_samples_split: self.min_samples_split(n),
        };
        let trees: Vec<Tree> = (0..self.trees)
            .into_par_iter()
            .map(|i| {
                let mut rng = Rng::new(derive(seed, &coords![("tree", i)]));
                grower.grow(y, &mut rng)
            })
            .collect();
        Ok(ExtraTrees { n_features, trees })
    }
}

/// A fitted forest: an immutable value. Deserialisation checks its structure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "UncheckedForest")]
pub struct ExtraTrees {
    n_features: usize,
    trees: Vec<Tree>,
}

impl ExtraTrees {
    /// Width of a row.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// The trees, in the order they are averaged.
    pub fn trees(&self) -> &[Tree] {
        &self.trees
    }

    /// Predictions for `rows` (row-major, `n_features` per row), in row order; parallel over
    /// blocks of rows, each row summed over the trees in tree order (thread-count independent,
    /// equal bit for bit to [`ExtraTrees::predict_one`]).
    ///
    /// # Panics
    /// If `rows.len()` is not a multiple of `n_features` (a programming error; see
    /// [`ExtraTrees::try_predict`]).
    pub fn predict(&self, rows: &[f64]) -> Vec<f64> {
        let d = self.n_features;
        assert!(
            d > 0 && rows.len().is_multiple_of(d),
            "ExtraTrees::predict: {} values are not whole rows of {} features",
            rows.len(),
            d
        );
        let mut out = vec![0.0; rows.len() / d];
        out.par_chunks_mut(PREDICT_CHUNK)
            .zip(rows.par_chunks(PREDICT_CHUNK * d))
            .for_each(|(out, rows)| self.predict_block(rows, out));
        out
    }

    /// [`ExtraTrees::predict`] with the row width and finiteness of `rows` checked.
    pub fn try_predict(&self, rows: &[f64]) -> Result<Vec<f64>, FitError> {
        // A forest of no features has no whole rows (and is refused here, not divided by).
        if self.n_features == 0 || !rows.len().is_multiple_of(self.n_features) {
            return Err(FitError::Shape(format!(
                "extra trees: {} values are not whole rows of {} features",
                rows.len(),
                self.n_features
            )));
        }
        if let Some(i) = rows.iter().position(|v| !v.is_finite()) {
            return Err(FitError::NonFinite(format!(
                "extra trees: row {}, feature {} = {}",
                i / self.n_features,
                i % self.n_features,
                rows[i]
            )));
        }
        Ok(self.predict(rows))
    }

    /// Impurity (mean decrease of variance) importances of each feature, as scikit-learn's
    /// `feature_importances_` defines them for a forest grown on `rows`/`y` (the training set:
    /// Extra Trees grow on all of it, so routing it again reproduces every node's samples):
    /// for each tree, every split node k adds n_k·Var_k − n_l·Var_l − n_r·Var_r (its sum of
    /// squared deviations less its children's) to its feature; the tree's vector is
    /// normalised to sum 1 (left at 0 if the tree never split), the forest's is the mean of
    /// the trees' vectors, normalised to sum 1 again. Sequential, in tree and row order.
    pub fn impurity_importances(&self, rows: &[f64], y: &[f64]) -> Result<Vec<f64>, FitError> {
        let d = self.n_features;
        if d == 0 || !rows.len().is_multiple_of(d) || rows.len() / d != y.len() {
            return Err(FitError::Shape(format!(
                "importances: {} values are not {} rows of {} features",
                rows.len(),
                y.len(),
                d
            )));
        }
        let sse = |idx: &[usize]| -> f64 {
            if idx.is_empty() {
                return 0.0;
            }
            let mean = idx.iter().map(|&i| y[i]).sum::<f64>() / idx.len() as f64;
            idx.iter().map(|&i| (y[i] - mean) * (y[i] - mean)).sum()
        };
        let mut forest = vec![0.0; d];
        for tree in &self.trees {
            // The training rows reaching every node.
            let mut at: Vec<Vec<usize>> = vec![Vec::new(); tree.node_count()];
            for i in 0..y.len() {
                for k in tree.path(&rows[i * d..(i + 1) * d]) {
                    at[k].push(i);
                }
            }
            let mut imp = vec![0.0; d];
            for (k, here) in at.iter().enumerate() {
                if let Node::Split {
                    feature,
                    left,
                    right,
                    ..
                } = tree.node(k)
                {
                    imp[feature] += sse(here) - sse(&at[left]) - sse(&at[right]);
                }
            }
            let total: f64 = imp.iter().sum();
            if total > 0.0 {
                for (f, v) in forest.iter_mut().zip(&imp) {
                    *f += v / total;
                }
            }
        }
        let n = self.trees.len() as f64;
        let mut out: Vec<f64> = forest.iter().map(|v| v / n).collect();
        let total: f64 = out.iter().sum();
        if total > 0.0 {
            for v in &mut out {
                *v /= total;
            }
        }
        Ok(out)
    }

    /// The prediction for one row of `n_features` values.
    ///
    /// # Panics
    /// If `row.len() != n_features`.
    pub fn predict_one(&self, row: &[f64]) -> f64 {
        assert_eq!(
            row.len(),
            self.n_features,
            "ExtraTrees::predict_one: row width"
        );
        let mut sum = 0.0;
        for tree in &self.trees {
            sum += tree.predict_row(row);
        }
        sum / self.trees.len() as f64
    }

    /// Sequential predictions of whole `rows` into `out` (one per row), tree-major inside the
    /// block; equal bit for bit to [`ExtraTrees::predict_one`] per row.
    pub(super) fn predict_block(&self, rows: &[f64], out: &mut [f64]) {
        // Tree-major inside a block: each tree stays in cache while it routes the block's rows;
        // every row still accumulates the trees in tree order.
        let d = self.n_features;
        for tree in &self.trees {
            let mut row_groups = rows.chunks_exact(d * LANES);
            let mut out_groups = out.chunks_exact_mut(LANES);
            for (group, o) in (&mut row_groups).zip(&mut out_groups) {
                let leaves = tree.leaves_of_group(group, d);
                for (o, &k) in o.iter_mut().zip(&leaves) {
                    *o += tree.value[k];
                }
            }
            let rest = row_groups.remainder().chunks_exact(d);
            for (o, row) in out_groups.into_remainder().iter_mut().zip(rest) {
                *o += tree.predict_row(row);
            }
        }
        let m = self.trees.len() as f64;
        for o in out {
            *o /= m;
        }
    }
}

/// The serialised form of [`ExtraTrees`], checked before it becomes a model.
#[derive(Deserialize)]
struct UncheckedForest {
    n_features: usize,
    trees: Vec<Tree>,
}

impl TryFrom<UncheckedForest> for ExtraTrees {
    type Error = FitError;

    fn try_from(u: UncheckedForest) -> Result<Self, FitError> {
        if u.n_features == 0 || u.trees.is_empty() {
            return Err(FitError::Corrupt(format!(
                "extra trees: {} features, {} trees",
                u.n_features,
                u.trees.len()
            )));
        }
        for (i, tree) in u.trees.iter().enumerate() {
            tree.check(u.n_features)
                .map_err(|m| FitError::Corrupt(format!("extra trees: tree {i}: {m}")))?;
        }
        Ok(ExtraTrees {
            n_features: u.n_features,
            trees: u.trees,
        })
    }
}
