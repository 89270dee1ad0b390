//! A k-d tree for exact k-nearest-neighbour distances, the inner loop of every k-NN estimator.
//!
//! Layout: flat arrays only. The points are copied once into *tree order* (row-major, so a
//! leaf's points are contiguous in memory) next to their original indices; the nodes live in
//! one `Vec` in pre-order, so a node's left child is the next node and only the right child's
//! position is stored, and each node's *tight* bounding box (the min and max of its points
//! per coordinate) lives in a parallel flat array. Built by median split on the widest
//! dimension of each node's points (ties by original index, so the shape is deterministic).
//!
//! Search: depth first, nearer child first, a subtree pruned when the squared distance from
//! the query to its bounding box cannot beat the current k-th distance. The box distance is
//! an *exact* lower bound in floating point, with no slack: it sums, in the same coordinate
//! order as a point distance, terms gap_j² with gap_j = fl(lo_j − q_j) or fl(q_j − hi_j) ≤
//! |fl(q_j − p_j)| for every point p of the box (rounding is monotone), and rounded
//! addition is monotone too. Tight boxes prune far better than split planes alone in the
//! d = 4…9 of the metafeatures. A box keeps its upper corner negated, so the upper gap is
//! one rounded addition, −hi_j + q_j = fl(q_j − hi_j). The dimension is a compile-time
//! constant for d ≤ 12 (the loops unroll; the arithmetic is the same). A box bound only
//! decides what is pruned, never a result, so any exact lower bound gives the same answers.
//!
//! Results are exact and equal a brute-force scan bit for bit: every distance is the same
//! left-to-right sum of squared coordinate differences, then compared. [`KdTree::knn`] ranks
//! by (squared distance, original index), so ties resolve to the smaller index. The batch
//! queries ([`KdTree::map_kth_self`], [`KdTree::map_kth_cross`]) only need the k-th
//! *distance*, which is unique whatever the tie-breaking, so they prune and reject on ties
//! too (a candidate at exactly the current k-th distance cannot change it).
//!
//! Two metrics, fixed when the tree is built ([`Metric`]): Euclidean, whose distance
//! measure is the *squared* distance (the sum of u_j² in coordinate order, as above), and the
//! max-norm of the KSG estimators, whose measure is the distance max_j |u_j| itself. Every
//! query reports and compares the tree's measure; both are exact lower bounds on boxes in
//! the same way (max is exact, and monotone). [`KdTree::count_within`] counts the points
//! strictly inside a radius (the marginal counts n_x of Kraskov et al. 2004): a subtree whose
//! box lies wholly inside is counted by its size, one wholly outside is pruned, both tests
//! exact in floating point, so the counts equal a brute-force scan.

use rayon::prelude::*;

/// Leaves hold at most this many points (unless they are all identical). Tuned on the
/// d = 4…9 shapes of the benches (one-thread CPU, 5000 × 8 entropy / Cartpole vector, before
/// the column-major leaves: 8 → 54/264 ms, 16 → 45/258, 32 → 40/235, 64 → 38/245, 96 →
/// 46/262): a leaf scan is cheap next to a node visit, so leaves are larger than classic.
const LEAF_SIZE: usize = 32;

/// Queries handed to one rayon task at a time (fewer, larger tasks; no effect on results).
const QUERY_CHUNK: usize = 64;

/// The distance a tree measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// Euclidean; queries report squared distances.
    Euclidean,
    /// Max-norm (Chebyshev), max_j |u_j|; queries report the distance.
    Max,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Tree-order point range of this node.
    start: u32,
    end: u32,
    /// Position of the right child in `nodes` (the left child is the next node); 0 marks a
    /// leaf (the root, at 0, is nobody's child).
    right: u32,
    /// A leaf whose points are all identical, sorted by original index.
    duplicates: bool,
    /// A leaf's first column in `leaf_cols` (other nodes, and duplicate leaves: 0).
    cols: u32,
}

/// A k-d tree over `n` points of dimension `dim`.
#[derive(Clone, Debug)]
pub struct KdTree {
    dim: usize,
    metric: Metric,
    /// The points in tree order, row-major (n × dim): the query coordinates.
    data: Vec<f64>,
    /// The points of each leaf (but duplicate ones) again, column-major: `dim` columns of
    /// `LEAF_SIZE` slots from the leaf's `cols` on, coordinate j of its p-th point at slot p
    /// of column `cols + j`, the slots past its points 0. So a leaf scan runs over points in
    /// the inner loop, in fixed-width lanes: independent folds that pipeline and vectorise,
    /// each still the same left-to-right fold over coordinates.
    leaf_cols: Vec<[f64; LEAF_SIZE]>,
    /// Original index of each tree-order point.
    index: Vec<u32>,
    nodes: Vec<Node>,
    /// Per node, the lower corner then the *negated* upper corner of its points' bounding
    /// box (2 · dim values per node, in node order; see [`Fold::to_box`]).
    bounds: Vec<f64>,
}

/// The k best (distance², index) pairs seen so far, ascending, in fixed arrays (for the small
/// k of the estimators an insertion into a sorted array beats a binary heap). With `TIES`
/// candidates are ranked by (distance², index); without, by distance² alone, and a candidate
/// equal to the current k-th distance is rejected (it cannot change that distance).
struct Neighbours<const TIES: bool> {
    k: usize,
    len: usize,
    d2: Vec<f64>,
    idx: Vec<u32>,
    /// The k-th distance² held, ∞ until k are held.
    worst: f64,
}

impl<const TIES: bool> Neighbours<TIES> {
    fn new(k: usize) -> Self {
        Neighbours {
            k,
            len: 0,
            d2: vec![f64::INFINITY; k],
            idx: vec![u32::MAX; k],
            worst: f64::INFINITY,
        }
    }

    fn clear(&mut self) {
        self.len = 0;
        self.worst = f64::INFINITY;
    }

    /// Whether a candidate (a point, or a box's lower bound) at squared distance `d2` may
    /// still enter the list.
    #[inline(always)]
    fn admits(&self, d2: f64) -> bool {
        if TIES {
            d2 <= self.worst
        } else {
            d2 < self.worst
        }
    }

    /// Offers a candidate; returns whether it entered the list.
    #[inline(always)]
    fn offer(&mut self, d2: f64, i: u32) -> bool {
        let k = self.k;
        if self.len == k {
            let w = self.d2[k - 1];
            let out = if TIES {
                d2 > w || (d2 == w && i > self.idx[k - 1])
            } else {
                d2 >= w
            };
            if out {
                return false;
            }
        } else {
            self.len += 1;
        }
        let mut pos = self.len - 1;
        while pos > 0 {
            let pd = self.d2[pos - 1];
            let before = if TIES {
                pd < d2 || (pd == d2 && self.idx[pos - 1] < i)
            } else {
                pd <= d2
            };
            if before {
                break;
            }
            self.d2[pos] = pd;
            self.idx[pos] = self.idx[pos - 1];
            pos -= 1;
        }
        self.d2[pos] = d2;
        self.idx[pos] = i;
        if self.len == k {
            self.worst = self.d2[k - 1];
        }
        true
    }
}

/// Calls `$f::<D, M>` with the dimension `$dim` as a compile-time constant where it is
/// small (`D = 0`, "read it at run time", otherwise) and `M` the fold of the tree's metric.
macro_rules! with_dim {
    ($tree:expr, $f:ident, $($arg:expr),*) => {
        match $tree.metric {
            Metric::Euclidean => with_dim!(@dim $tree.dim, SquaredSum, $f, $($arg),*),
            Metric::Max => with_dim!(@dim $tree.dim, MaxAbs, $f, $($arg),*),
        }
    };
    (@dim $dim:expr, $m:ty, $f:ident, $($arg:expr),*) => {
        match $dim {
            1 => $f::<1, $m>($($arg),*),
            2 => $f::<2, $m>($($arg),*),
            3 => $f::<3, $m>($($arg),*),
            4 => $f::<4, $m>($($arg),*),
            5 => $f::<5, $m>($($arg),*),
            6 => $f::<6, $m>($($arg),*),
            7 => $f::<7, $m>($($arg),*),
            8 => $f::<8, $m>($($arg),*),
            9 => $f::<9, $m>($($arg),*),
            10 => $f::<10, $m>($($arg),*),
            11 => $f::<11, $m>($($arg),*),
            12 => $f::<12, $m>($($arg),*),
            _ => $f::<0, $m>($($arg),*),
        }
    };
}

mod count;
mod fold;

use fold::{Fold, MaxAbs, SquaredSum};

impl KdTree {
    /// Builds the Euclidean tree over `points` (row-major, n × dim). `dim` must be positive
    /// and divide `points.len()`; n must fit in `u32`.
    pub fn build(points: &[f64], dim: usize) -> KdTree {
        KdTree::build_with(points, dim, Metric::Euclidean)
    }

    /// Builds the tree over `points` measuring `metric` (the shape does not depend on it).
    pub fn build_with(points: &[f64], dim: usize, metric: Metric) -> KdTree {
        assert!(dim > 0, "KdTree::build: dim must be positive");
        assert_eq!(points.len() % dim, 0, "KdTree::build: ragged points");
        let n = points.len() / dim;
        assert!(n < u32::MAX as usize, "KdTree::build: too many points");
        let mut perm: Vec<u32> = (0..n as u32).collect();
        let mut builder = Builder {
            points,
            dim,
            nodes: Vec::with_capacity(4 * n / LEAF_SIZE + 1),
            bounds: Vec::with_capacity((4 * n / LEAF_SIZE + 1) * 2 * dim),
        };
        if n > 0 {
            builder.node(&mut perm, 0);
        }
        let mut data = Vec::with_capacity(points.len());
        for &i in &perm {
            let i = i as usize;
            data.extend_from_slice(&points[i * dim..(i + 1) * dim]);
        }
        let mut leaf_cols = Vec::new();
        for nd in builder.nodes.iter_mut() {
            if nd.right != 0 || nd.duplicates {
                continue;
            }
            nd.cols = leaf_cols.len() as u32;
            let (start, len) = (nd.start as usize, (nd.end - nd.start) as usize);
            for j in 0..dim {
                let mut col = [0.0; LEAF_SIZE];
                for (p, slot) in col.iter_mut().enumerate().take(len) {
                    *slot = data[(start + p) * dim + j];
                }
                leaf_cols.push(col);
            }
        }
        KdTree {
            dim,
            metric,
            data,
            leaf_cols,
            index: perm,
            nodes: builder.nodes,
            bounds: builder.bounds,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// Whether the tree holds no point.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Dimension of the points.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The metric the tree measures.
    pub fn metric(&self) -> Metric {
        self.metric
    }

    /// The k nearest neighbours of `query` as (distance measure, original index), ascending
    /// by (distance, index); the point with original index `exclude` is skipped (own-sample
    /// queries). Fewer than k are returned when the tree holds fewer candidates.
    pub fn knn(&self, query: &[f64], k: usize, exclude: Option<usize>) -> Vec<(f64, usize)> {
        assert_eq!(query.len(), self.dim, "KdTree::knn: query dimension");
        if k == 0 || self.is_empty() {
            return Vec::new();
        }
        let mut nb = Neighbours::<true>::new(k);
        let ex = exclude.map_or(u32::MAX, |e| e.min(u32::MAX as usize - 1) as u32);
        fn go<const D: usize, M: Fold>(t: &KdTree, q: &[f64], nb: &mut Neighbours<true>, ex: u32) {
            t.search::<D, M, true>(0, q, nb, ex)
        }
        with_dim!(self, go, self, query, &mut nb, ex);
        (0..nb.len)
            .map(|t| (nb.d2[t], nb.idx[t] as usize))
            .collect()
    }

    /// For every point of this tree, `f` of the distance measure to its k-th nearest *other*
    /// point of the same tree, returned in original index order. Requires k < n.
    pub fn map_kth_self<F>(&self, k: usize, f: F) -> Vec<f64>
    where
        F: Fn(f64) -> f64 + Sync,
    {
        assert!(
            k >= 1 && k < self.len(),
            "KdTree::map_kth_self: need 1 ≤ k < n"
        );
        self.map_kth_queries(self, k, true, f)
    }

    /// For every point of `queries` (another tree, for its tree order), `f` of the distance
    /// measure to its k-th nearest point of this tree, in the original index order of
    /// `queries`. Requires 1 ≤ k ≤ n and equal dimensions.
    pub fn map_kth_cross<F>(&self, queries: &KdTree, k: usize, f: F) -> Vec<f64>
    where
        F: Fn(f64) -> f64 + Sync,
    {
        assert!(
            k >= 1 && k <= self.len(),
            "KdTree::map_kth_cross: need 1 ≤ k ≤ m"
        );
        assert_eq!(
            self.dim, queries.dim,
            "KdTree::map_kth_cross: dimensions differ"
        );
        self.map_kth_queries(queries, k, false, f)
    }

    /// Queries run in the query tree's order (spatially coherent, so cache friendly), each
    /// independently, in fixed chunks; rayon's indexed collect keeps that order for any
    /// thread count, and the results are then scattered to original index order.
    fn map_kth_queries<F>(&self, queries: &KdTree, k: usize, own: bool, f: F) -> Vec<f64>
    where
        F: Fn(f64) -> f64 + Sync,
    {
        fn go<const D: usize, M: Fold>(
            t: &KdTree,
            queries: &KdTree,
            k: usize,
            own: bool,
            f: &(impl Fn(f64) -> f64 + Sync),
        ) -> Vec<f64> {
            let dim = t.dim;
            (0..queries.len())
                .into_par_iter()
                .with_min_len(QUERY_CHUNK)
                .map_init(
                    || Neighbours::<false>::new(k),
                    |nb, s| {
                        nb.clear();
                        let q = &queries.data[s * dim..(s + 1) * dim];
                        let ex = if own { queries.index[s] } else { u32::MAX };
                        t.search::<D, M, false>(0, q, nb, ex);
                        f(nb.worst)
                    },
                )
                .collect()
        }
        let in_tree_order = with_dim!(self, go, self, queries, k, own, &f);
        queries.scatter(in_tree_order, 0.0)
    }

    /// Values computed per point in tree order, put back into original index order.
    fn scatter<T: Copy>(&self, in_tree_order: Vec<T>, zero: T) -> Vec<T> {
        let mut out = vec![zero; self.len()];
        for (t, v) in in_tree_order.into_iter().enumerate() {
            out[self.index[t] as usize] = v;
        }
        out
    }

    /// The distance measures from `q` to the points of a leaf that is not all duplicates
    /// (so of at most `LEAF_SIZE` points), in tree order (slots past its points: garbage).
    /// Points go four at a time, each lane folding the coordinates in order (so every
    /// distance is the same left-to-right fold as a point-by-point scan), the running folds
    /// held in registers across the coordinates.
    #[inline(always)]
    fn leaf_distances<const D: usize, M: Fold>(
        &self,
        nd: &Node,
        q: &[f64],
        d: &mut [f64; LEAF_SIZE],
    ) {
        const LANES: usize = 4;
        let dim = if D == 0 { self.dim } else { D };
        let len = (nd.end - nd.start) as usize;
        let cols = &self.leaf_cols[nd.cols as usize..nd.cols as usize + dim];
        for c in 0..LEAF_SIZE / LANES {
            let p0 = c * LANES;
            if p0 >= len {
                break;
            }
            let mut acc = [0.0; LANES];
            for (col, &qj) in cols.iter().zip(&q[..dim]) {
                for (a, x) in acc.iter_mut().zip(&col[p0..p0 + LANES]) {
                    *a = M::fold(*a, qj - x);
                }
            }
            d[p0..p0 + LANES].copy_from_slice(&acc);
        }
    }

    /// Distance measure from `q` to the bounding box of `node`: a lower bound, exact in
    /// floating point, of every point distance in it (see the module doc).
    #[inline(always)]
    fn box_dist<const D: usize, M: Fold>(&self, node: usize, q: &[f64]) -> f64 {
        let dim = if D == 0 { self.dim } else { D };
        let b = &self.bounds[2 * dim * node..2 * dim * (node + 1)];
        let (lo, nh) = b.split_at(dim);
        M::to_box(lo, nh, &q[..dim], dim)
    }

    /// Depth-first search, nearer child first, pruning boxes that cannot beat the k-th
    /// distance. `D` = the dimension, or 0 for "read it from `self.dim`".
    fn search<const D: usize, M: Fold, const TIES: bool>(
        &self,
        node: usize,
        q: &[f64],
        nb: &mut Neighbours<TIES>,
        ex: u32,
    ) {
        let nd = self.nodes[node];
        if nd.right == 0 {
            self.scan_leaf::<D, M, TIES>(&nd, q, nb, ex);
            return;
        }
        let (left, right) = (node + 1, nd.right as usize);
        let (bl, br) = (
            self.box_dist::<D, M>(left, q),
            self.box_dist::<D, M>(right, q),
        );
        let (near, b_near, far, b_far) = if bl <= br {
            (left, bl, right, br)
        } else {
            (right, br, left, bl)
        };
        if nb.admits(b_near) {
            self.search::<D, M, TIES>(near, q, nb, ex);
        }
        if nb.admits(b_far) {
            self.search::<D, M, TIES>(far, q, nb, ex);
        }
    }

    #[inline(always)]
    fn scan_leaf<const D: usize, M: Fold, const TIES: bool>(
        &self,
        nd: &Node,
        q: &[f64],
        nb: &mut Neighbours<TIES>,
        ex: u32,
    ) {
        let (start, end) = (nd.start as usize, nd.end as usize);
        let dim = if D == 0 { self.dim } else { D };
        if nd.duplicates {
            // Identical coordinates, so one distance for all; ascending indices, so once one
            // point fails to enter no later one can.
            let p = &self.data[start * dim..(start + 1) * dim];
            let mut d2 = 0.0;
            for j in 0..dim {
                d2 = M::fold(d2, q[j] - p[j]);
            }
            for t in start..end {
                let i = self.index[t];
                if i != ex && !nb.offer(d2, i) {
                    break;
                }
            }
            return;
        }
        // Not all identical, so at most LEAF_SIZE points.
        let mut d2 = [0.0; LEAF_SIZE];
        self.leaf_distances::<D, M>(nd, q, &mut d2);
        for (p, &d2) in d2[..end - start].iter().enumerate() {
            if nb.admits(d2) {
                let i = self.index[start + p];
                if i != ex {
                    nb.offer(d2, i);
                }
            }
        }
    }
}

/// Recursive construction state.
struct Builder<'a> {
    points: &'a [f64],
    dim: usize,
    nodes: Vec<Node>,
    bounds: Vec<f64>,
}

impl Builder<'_> {
    /// Builds the subtree over `perm[..]` (which starts at tree-order position `base`),
    /// appending its nodes in pre-order; returns the subtree root's position.
    fn node(&mut self, perm: &mut [u32], base: usize) -> usize {
        let (points, dim) = (self.points, self.dim);
        let me = self.nodes.len();
        let n = perm.len();
        let at = self.bounds.len();
        self.bounds.resize(at + 2 * dim, 0.0);
        // Bounding box, and the widest dimension (ties to the smaller dimension).
        let mut best_dim = 0;
        let mut best_spread = -1.0;
        for j in 0..dim {
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for &i in perm.iter() {
                let x = points[i as usize * dim + j];
                lo = lo.min(x);
                hi = hi.max(x);
            }
            self.bounds[at + j] = lo;
            self.bounds[at + dim + j] = -hi;
            if hi - lo > best_spread {
                best_spread = hi - lo;
                best_dim = j;
            }
        }
        let mut nd = Node {
            start: base as u32,
            end: (base + n) as u32,
            right: 0,
            duplicates: false,
            cols: 0,
        };
        if best_spread <= 0.0 {
            // All points identical: one leaf, in index order so scans can stop early.
            perm.sort_unstable();
            nd.duplicates = n > 1;
            self.nodes.push(nd);
            return me;
        }
        self.nodes.push(nd);
        if n <= LEAF_SIZE {
            return me;
        }
        let j = best_dim;
        let mid = n / 2;
        let key = |i: &u32| points[*i as usize * dim + j];
        perm.select_nth_unstable_by(mid, |a, b| key(a).total_cmp(&key(b)).then(a.cmp(b)));
        let (left, right) = perm.split_at_mut(mid);
        self.node(left, base);
        let r = self.node(right, base + mid);
        self.nodes[me].right = r as u32;
        me
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The reference: sort every candidate by (distance², index).
    fn brute_knn(
        points: &[f64],
        dim: usize,
        q: &[f64],
        k: usize,
        exclude: Option<usize>,
    ) -> Vec<(f64, usize)> {
        let n = points.len() / dim;
        let mut all: Vec<(f64, usize)> = (0..n)
            .filter(|&i| Some(i) != exclude)
            .map(|i| {
                let p = &points[i * dim..(i + 1) * dim];
                let d2 = q.iter().zip(p).fold(0.0, |s, (a, b)| s + (a - b) * (a - b));
                (d2, i)
            })
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.truncate(k);
        all
    }

    /// Random points on a coarse grid, so that equal coordinates and equal distances abound,
    /// plus a block of exact duplicates.
    fn tied_points(rng: &mut Rng, n: usize, dim: usize) -> Vec<f64> {
        let mut pts: Vec<f64> = (0..n * dim).map(|_| rng.below(5) as f64 * 0.5).collect();
        for i in n / 2..n / 2 + n / 5 {
            for j in 0..dim {
                pts[i * dim + j] = pts[(n / 2) * dim + j];
            }
        }
        pts
    }

    #[test]
    fn tree_knn_equals_brute_force_on_continuous_and_tied_data() {
        let mut rng = Rng::new(7);
        for &dim in &[1usize, 2, 3, 5, 9] {
            for tied in [false, true] {
                let n = 300;
                let pts: Vec<f64> = if tied {
                    tied_points(&mut rng, n, dim)
                } else {
                    (0..n * dim).map(|_| rng.normal()).collect()
                };
                let tree = KdTree::build(&pts, dim);
                for &k in &[1usize, 4, 17] {
                    for i in (0..n).step_by(7) {
                        let q = &pts[i * dim..(i + 1) * dim];
                        assert_eq!(tree.knn(q, k, Some(i)), brute_knn(&pts, dim, q, k, Some(i)));
                        let q2: Vec<f64> = q.iter().map(|x| x + 0.25).collect();
                        assert_eq!(tree.knn(&q2, k, None), brute_knn(&pts, dim, &q2, k, None));
                    }
                }
            }
        }
    }

    #[test]
    fn batch_queries_return_kth_distances_in_index_order() {
        let mut rng = Rng::new(8);
        let dim = 3;
        let a = tied_points(&mut rng, 200, dim);
        let b: Vec<f64> = (0..150 * dim).map(|_| rng.normal()).collect();
        let ta = KdTree::build(&a, dim);
        let tb = KdTree::build(&b, dim);
        let own = ta.map_kth_self(4, |d2| d2);
        let cross = tb.map_kth_cross(&ta, 4, |d2| d2);
        for i in 0..200 {
            let q = &a[i * dim..(i + 1) * dim];
            assert_eq!(own[i], brute_knn(&a, dim, q, 4, Some(i))[3].0);
            assert_eq!(cross[i], brute_knn(&b, dim, q, 4, None)[3].0);
        }
    }

    #[test]
    fn all_identical_points_have_zero_neighbour_distance() {
        let pts = vec![1.5; 50 * 2];
        let tree = KdTree::build(&pts, 2);
        let nn = tree.knn(&[1.5, 1.5], 3, Some(0));
        assert_eq!(nn, vec![(0.0, 1), (0.0, 2), (0.0, 3)]);
        assert!(tree.map_kth_self(4, |d2| d2).iter().all(|&d| d == 0.0));
    }

    #[test]
    fn fewer_points_than_k_returns_all_of_them() {
        let pts = vec![0.0, 1.0, 3.0];
        let tree = KdTree::build(&pts, 1);
        let nn = tree.knn(&[0.9], 5, None);
        assert_eq!(nn.iter().map(|p| p.1).collect::<Vec<_>>(), vec![1, 0, 2]);
        assert_eq!(nn, brute_knn(&pts, 1, &[0.9], 5, None));
    }
}
