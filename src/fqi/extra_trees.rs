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
//! Growing keeps every pending node's samples contiguous in each column (two buffers per tree,
//! a split reading one and writing the other), so a candidate costs two contiguous scans of
//! the node and a split one stable permutation of its range: O(n_node · d) per node and no
//! allocation per node.
//!
//! A fitted tree is three flat arrays (feature, left child, threshold-or-value): the two
//! children of a node are adjacent, so the right child is `left + 1`.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::FitError;
use crate::coords;
use crate::rng::Rng;
use crate::seed::derive;

/// A feature whose spread in a node is at most this is constant there (scikit-learn
/// `sklearn/tree/_partitioner.pxd`: `FEATURE_THRESHOLD = 1e-7`).
pub const FEATURE_THRESHOLD: f64 = 1e-7;

/// `feature` value marking a leaf.
const LEAF: u32 = u32::MAX;

/// Rows per parallel prediction job.
const PREDICT_CHUNK: usize = 256;

/// Rows routed through a tree in lockstep.
const LANES: usize = 8;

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

/// One fitted tree as flat node arrays. Node 0 is the root; an internal node k sends a row
/// with `row[feature[k]] ≤ value[k]` to `left[k]`, otherwise to `left[k] + 1`; a leaf
/// (`feature[k] == u32::MAX`) predicts `value[k]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    feature: Vec<u32>,
    left: Vec<u32>,
    value: Vec<f64>,
}

/// A node of a [`Tree`], for inspection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Node {
    Leaf {
        value: f64,
    },
    Split {
        feature: usize,
        threshold: f64,
        left: usize,
        right: usize,
    },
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
            rows.len() % d == 0,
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
        if rows.len() % self.n_features != 0 {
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

impl Tree {
    /// Number of nodes (internal and leaves).
    pub fn node_count(&self) -> usize {
        self.feature.len()
    }

    /// Node `k` (`k < node_count()`).
    pub fn node(&self, k: usize) -> Node {
        if self.feature[k] == LEAF {
            Node::Leaf {
                value: self.value[k],
            }
        } else {
            let left = self.left[k] as usize;
            Node::Split {
                feature: self.feature[k] as usize,
                threshold: self.value[k],
                left,
                right: left + 1,
            }
        }
    }

    /// The leaf `row` falls into, and the nodes on its path from the root (root first).
    pub fn path(&self, row: &[f64]) -> Vec<usize> {
        let mut k = 0;
        let mut path = vec![0];
        while self.feature[k] != LEAF {
            k = self.child(k, row);
            path.push(k);
        }
        path
    }

    /// Longest root-to-leaf path, in edges (a single leaf has depth 0).
    pub fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((k, depth)) = stack.pop() {
            deepest = deepest.max(depth);
            if self.feature[k] != LEAF {
                let l = self.left[k] as usize;
                stack.push((l, depth + 1));
                stack.push((l + 1, depth + 1));
            }
        }
        deepest
    }

    /// The leaves of `LANES` rows (row-major, `d` per row), routed in lockstep: the lanes'
    /// descents are independent, so their loads and comparisons overlap instead of each
    /// level waiting on the previous (and on a mispredicted branch).
    fn leaves_of_group(&self, group: &[f64], d: usize) -> [usize; LANES] {
        let mut k = [0usize; LANES];
        loop {
            let mut moved = false;
            for (l, k) in k.iter_mut().enumerate() {
                let f = self.feature[*k];
                if f != LEAF {
                    let goes_left = group[l * d + f as usize] <= self.value[*k];
                    *k = self.left[*k] as usize + 1 - goes_left as usize;
                    moved = true;
                }
            }
            if !moved {
                return k;
            }
        }
    }

    /// This tree's prediction for `row`.
    pub fn predict_row(&self, row: &[f64]) -> f64 {
        let mut k = 0;
        while self.feature[k] != LEAF {
            k = self.child(k, row);
        }
        self.value[k]
    }

    /// The child of internal node k that `row` goes to: `left` if `x ≤ threshold`, else the
    /// adjacent right child.
    #[inline]
    fn child(&self, k: usize, row: &[f64]) -> usize {
        let l = self.left[k] as usize;
        if row[self.feature[k] as usize] <= self.value[k] {
            l
        } else {
            l + 1
        }
    }

    /// Structural checks for a deserialised tree: equal array lengths, children after their
    /// parent and in range (so every path ends), features in range, finite values.
    fn check(&self, n_features: usize) -> Result<(), String> {
        let len = self.feature.len();
        if len == 0 || self.left.len() != len || self.value.len() != len {
            return Err(format!(
                "node arrays of lengths {}, {}, {}",
                len,
                self.left.len(),
                self.value.len()
            ));
        }
        for k in 0..len {
            if !self.value[k].is_finite() {
                return Err(format!("node {k} holds {}", self.value[k]));
            }
            if self.feature[k] == LEAF {
                continue;
            }
            let l = self.left[k] as usize;
            if l <= k || l + 1 >= len {
                return Err(format!(
                    "node {k} has children {l}, {} of {len} nodes",
                    l + 1
                ));
            }
            if self.feature[k] as usize >= n_features {
                return Err(format!(
                    "node {k} splits on feature {} of {n_features}",
                    self.feature[k]
                ));
            }
        }
        Ok(())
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

/// The shared, read-only training data and settings every tree grows from.
struct Grower<'a> {
    /// Column-major features: `cols[f * n + i]` is feature f of sample i.
    cols: &'a [f64],
    n: usize,
    n_features: usize,
    max_features: usize,
    min_samples_split: usize,
}

/// A node waiting to be grown: its samples are positions `start..end` of the node-ordered
/// columns; the first `n_constant` entries of the feature order are features known to be
/// constant in it.
struct Frame {
    node: usize,
    start: usize,
    end: usize,
    n_constant: usize,
    /// Which copy of the data holds this node's range.
    side: Side,
}

/// Where a node's data lives: the shared input (the root only) or one of the two buffers a
/// split alternates between (a split reads one and writes the other, so no copy-back).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Side {
    Input,
    A,
    B,
}

impl Side {
    /// The buffer a split of a node on this side writes its children into.
    fn next(self) -> Side {
        match self {
            Side::A => Side::B,
            Side::Input | Side::B => Side::A,
        }
    }
}

/// The chosen split of a node.
struct Split {
    feature: usize,
    threshold: f64,
}

/// One tree's working copies of the training set, kept in node order: the samples of every
/// node on the stack occupy one contiguous range of each column and of the targets (in the
/// buffer its `Side` names), so a candidate feature is scanned as a contiguous slice (no
/// gathers) and a split is a stable partition of that range into the other buffer.
struct Workspace<'a> {
    /// The input, column-major: `x_in[f * n + i]`, and its targets.
    x_in: &'a [f64],
    y_in: &'a [f64],
    /// Column-major, permuted: `xs[side][f * n + i]` is feature f of the sample at position i.
    xs: [Vec<f64>; 2],
    /// Targets at the same positions.
    ys: [Vec<f64>; 2],
    /// Scratch: the node's positions in their new order (left samples first, both sides in
    /// their old order).
    order: Vec<u32>,
    /// Scratch: features known constant in the children (their columns are not moved).
    skip: Vec<bool>,
}

impl Workspace<'_> {
    /// All columns on `side` (index `f * n + i`).
    fn xs(&self, side: Side) -> &[f64] {
        on_side(self.x_in, &self.xs, side)
    }

    /// All targets on `side`.
    fn ys(&self, side: Side) -> &[f64] {
        on_side(self.y_in, &self.ys, side)
    }
}

/// The data on `side`: the input or one of the buffers.
fn on_side<'s>(input: &'s [f64], bufs: &'s [Vec<f64>; 2], side: Side) -> &'s [f64] {
    match side {
        Side::Input => input,
        Side::A => &bufs[0],
        Side::B => &bufs[1],
    }
}

/// (data on `side`, the buffer a split on `side` writes into).
fn read_write<'s>(
    input: &'s [f64],
    bufs: &'s mut [Vec<f64>; 2],
    side: Side,
) -> (&'s [f64], &'s mut [f64]) {
    let [a, b] = bufs;
    match side {
        Side::Input => (input, a),
        Side::A => (a, b),
        Side::B => (b, a),
    }
}

impl Grower<'_> {
    /// Grows one tree depth first (left child first).
    fn grow(&self, y: &[f64], rng: &mut Rng) -> Tree {
        let n = self.n;
        let mut ws = Workspace {
            x_in: self.cols,
            y_in: y,
            xs: [vec![0.0; self.cols.len()], vec![0.0; self.cols.len()]],
            ys: [vec![0.0; n], vec![0.0; n]],
            order: vec![0; n],
            skip: vec![false; self.n_features],
        };
        // scikit-learn's feature bookkeeping: `features` is the current draw order;
        // `constant` remembers the prefix of features known constant for the node being grown.
        let mut features: Vec<usize> = (0..self.n_features).collect();
        let mut constant = vec![0usize; self.n_features];
        let mut tree = Tree {
            feature: vec![LEAF],
            left: vec![0],
            value: vec![0.0],
        };
        let mut stack = vec![Frame {
            node: 0,
            start: 0,
            end: n,
            n_constant: 0,
            side: Side::Input,
        }];
        while let Some(frame) = stack.pop() {
            let Frame {
                node,
                start,
                end,
                n_constant,
                side,
            } = frame;
            let count = end - start;
            let y_node = &ws.ys(side)[start..end];
            let sum = sum4(y_node);
            // Constant targets predict their value exactly (a rounded mean might not).
            let constant_y = y_node.iter().all(|&v| v == y_node[0]);
            let mean = if constant_y {
                y_node[0]
            } else {
                sum / count as f64
            };
            let mut split = None;
            if count >= self.min_samples_split
                && !constant_y
                && variance(y_node, mean) > f64::EPSILON
            {
                let (best, n_constant_child) = self.best_split(
                    &ws,
                    side,
                    start,
                    end,
                    sum,
                    &mut features,
                    &mut constant,
                    n_constant,
                    rng,
                );
                split = best.map(|s| (s, n_constant_child));
            }
            match split {
                None => tree.value[node] = mean,
                Some((s, n_constant_child)) => {
                    let pos = start
                        + self.partition(
                            &mut ws,
                            side,
                            start,
                            end,
                            &s,
                            &constant[..n_constant_child],
                        );
                    let left = tree.feature.len();
                    tree.feature.extend([LEAF, LEAF]);
                    tree.left.extend([0, 0]);
                    tree.value.extend([0.0, 0.0]);
                    tree.feature[node] = s.feature as u32;
                    tree.left[node] = left as u32;
                    tree.value[node] = s.threshold;
                    // Pushed right first so the left child is grown first.
                    stack.push(Frame {
                        node: left + 1,
                        start: pos,
                        end,
                        n_constant: n_constant_child,
                        side: side.next(),
                    });
                    stack.push(Frame {
                        node: left,
                        start,
                        end: pos,
                        n_constant: n_constant_child,
                        side: side.next(),
                    });
                }
            }
        }
        tree
    }

    /// scikit-learn's `RandomSplitter.node_split`: draws candidate features without
    /// replacement, one random threshold each, keeps the best proxy improvement. Returns the
    /// split (None when every feature is constant in the node) and the number of features
    /// known constant for the children (listed first in `constant` afterwards).
    #[allow(clippy::too_many_arguments)]
    fn best_split(
        &self,
        ws: &Workspace,
        side: Side,
        start: usize,
        end: usize,
        sum: f64,
        features: &mut [usize],
        constant: &mut [usize],
        n_known: usize,
        rng: &mut Rng,
    ) -> (Option<Split>, usize) {
        let n = self.n;
        let count = end - start;
        let y_node = &ws.ys(side)[start..end];
        let xs = ws.xs(side);
        // Invariant of `features` (scikit-learn's): [0, drawn) drawn known constants;
        // [drawn, n_known) known constants not yet drawn; [n_known, total) constants found
        // here; [total, f_i) not yet drawn; [f_i, d) drawn and non-constant.
        let mut f_i = features.len();
        let (mut visited, mut found, mut drawn) = (0usize, 0usize, 0usize);
        let mut total = n_known;
        let mut best: Option<Split> = None;
        let mut best_proxy = f64::NEG_INFINITY;
        while f_i > total && (visited < self.max_features || visited <= found + drawn) {
            visited += 1;
            let mut f_j = drawn + rng.below(f_i - found - drawn);
            if f_j < n_known {
                features.swap(drawn, f_j);
                drawn += 1;
                continue;
            }
            f_j += found;
            let f = features[f_j];
            let x_node = &xs[f * n + start..f * n + end];
            let (lo, hi) = min_max(x_node);
            if hi <= lo + FEATURE_THRESHOLD {
                features.swap(f_j, total);
                found += 1;
                total += 1;
                continue;
            }
            f_i -= 1;
            features.swap(f_i, f_j);
            let mut threshold = rng.uniform(lo, hi);
            if threshold >= hi {
                // Rounding reached max: scikit-learn falls back to min (left keeps the minima).
                threshold = lo;
            }
            let (sum_left, n_left) = sum_below(x_node, y_node, threshold);
            let n_right = count - n_left;
            let sum_right = sum - sum_left;
            let proxy =
                sum_left * sum_left / n_left as f64 + sum_right * sum_right / n_right as f64;
            if proxy > best_proxy {
                best_proxy = proxy;
                best = Some(Split {
                    feature: f,
                    threshold,
                });
            }
        }
        // Restore the known-constant prefix in its original order for the siblings, and
        // append the constants found here for the children.
        features[..n_known].copy_from_slice(&constant[..n_known]);
        constant[n_known..n_known + found].copy_from_slice(&features[n_known..n_known + found]);
        (best, total)
    }

    /// Stable partition of positions `start..end` (every column not in `constant`, and the
    /// targets) from `side` into `side.next()`, so samples with `x_f ≤ threshold` come first;
    /// returns how many did. Columns of features constant in the node are never read below it,
    /// so they are not moved.
    fn partition(
        &self,
        ws: &mut Workspace,
        side: Side,
        start: usize,
        end: usize,
        split: &Split,
        constant: &[usize],
    ) -> usize {
        let n = self.n;
        let count = end - start;
        let f = split.feature;
        let x_split = &on_side(ws.x_in, &ws.xs, side)[f * n + start..f * n + end];
        let order = &mut ws.order[..count];
        // Branch-free (the comparison is data): each index is written to both destinations
        // and only the matching cursor advances; the right part is built from the back.
        let mut n_left = 0;
        let mut n_right = 0;
        for (i, &x) in x_split.iter().enumerate() {
            let go = (x <= split.threshold) as usize;
            order[n_left] = i as u32;
            n_left += go;
            order[count - 1 - n_right] = i as u32;
            n_right += 1 - go;
        }
        order[n_left..].reverse();
        ws.skip.fill(false);
        for &c in constant {
            ws.skip[c] = true;
        }
        let (src, dst) = read_write(ws.x_in, &mut ws.xs, side);
        for g in 0..self.n_features {
            if !ws.skip[g] {
                let range = g * n + start..g * n + end;
                permute(&src[range.clone()], order, &mut dst[range]);
            }
        }
        let (src, dst) = read_write(ws.y_in, &mut ws.ys, side);
        permute(&src[start..end], order, &mut dst[start..end]);
        n_left
    }
}

/// `dst[i] = src[order[i]]` (independent loads, no dependency chain).
fn permute(src: &[f64], order: &[u32], dst: &mut [f64]) {
    for (d, &o) in dst.iter_mut().zip(order) {
        *d = src[o as usize];
    }
}

/// (min, max) of a non-empty slice, in four independent lanes.
fn min_max(xs: &[f64]) -> (f64, f64) {
    let mut lo = [f64::INFINITY; 4];
    let mut hi = [f64::NEG_INFINITY; 4];
    let mut x4 = xs.chunks_exact(4);
    for x in &mut x4 {
        for l in 0..4 {
            lo[l] = if x[l] < lo[l] { x[l] } else { lo[l] };
            hi[l] = if x[l] > hi[l] { x[l] } else { hi[l] };
        }
    }
    for &x in x4.remainder() {
        lo[0] = if x < lo[0] { x } else { lo[0] };
        hi[0] = if x > hi[0] { x } else { hi[0] };
    }
    (
        lo[0].min(lo[1]).min(lo[2].min(lo[3])),
        hi[0].max(hi[1]).max(hi[2].max(hi[3])),
    )
}

/// (Σ y over x ≤ threshold, their count), in a fixed four-lane order. Branch-free (the
/// comparison is data and would mispredict): y is masked by its bits, so the loop compiles to
/// packed compare/and/add.
fn sum_below(xs: &[f64], ys: &[f64], threshold: f64) -> (f64, usize) {
    let mut acc = [0.0; 4];
    let mut cnt = [0u64; 4];
    let mut x4 = xs.chunks_exact(4);
    let mut y4 = ys.chunks_exact(4);
    for (x, y) in (&mut x4).zip(&mut y4) {
        for l in 0..4 {
            let go = (x[l] <= threshold) as u64;
            acc[l] += f64::from_bits(y[l].to_bits() & go.wrapping_neg());
            cnt[l] += go;
        }
    }
    for (&x, &y) in x4.remainder().iter().zip(y4.remainder()) {
        let go = (x <= threshold) as u64;
        acc[0] += f64::from_bits(y.to_bits() & go.wrapping_neg());
        cnt[0] += go;
    }
    (
        (acc[0] + acc[1]) + (acc[2] + acc[3]),
        (cnt[0] + cnt[1] + cnt[2] + cnt[3]) as usize,
    )
}

/// Σ y in a fixed four-lane order.
fn sum4(ys: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let mut y4 = ys.chunks_exact(4);
    for y in &mut y4 {
        for l in 0..4 {
            acc[l] += y[l];
        }
    }
    for &y in y4.remainder() {
        acc[0] += y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Mean squared deviation from `mean` (two-pass: no cancellation of large sums).
fn variance(ys: &[f64], mean: f64) -> f64 {
    let mut acc = [0.0; 4];
    let mut y4 = ys.chunks_exact(4);
    for y in &mut y4 {
        for l in 0..4 {
            let d = y[l] - mean;
            acc[l] += d * d;
        }
    }
    for &y in y4.remainder() {
        let d = y - mean;
        acc[0] += d * d;
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) / ys.len() as f64
}
