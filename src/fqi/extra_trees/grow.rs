//! Growing one Extra Trees tree: the node stack, the split search (scikit-learn's
//! `RandomSplitter.node_split`) and the partition of a node's samples into its children.
//!
//! Growing keeps every pending node's samples contiguous in each column (two buffers per tree,
//! a split reading one and writing the other), so a candidate costs two contiguous scans of
//! the node and a split one stable permutation of its range: O(n_node · d) per node and no
//! allocation per node.

use super::tree::{Tree, LEAF};
use crate::rng::Rng;

/// A feature whose spread in a node is at most this is constant there (scikit-learn
/// `sklearn/tree/_partitioner.pxd`: `FEATURE_THRESHOLD = 1e-7`).
pub const FEATURE_THRESHOLD: f64 = 1e-7;

/// The shared, read-only training data and settings every tree grows from.
pub(super) struct Grower<'a> {
    /// Column-major features: `cols[f * n + i]` is feature f of sample i.
    pub(super) cols: &'a [f64],
    pub(super) n: usize,
    pub(super) n_features: usize,
    pub(super) max_features: usize,
    pub(super) min_samples_split: usize,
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
    pub(super) fn grow(&self, y: &[f64], rng: &mut Rng) -> Tree {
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
