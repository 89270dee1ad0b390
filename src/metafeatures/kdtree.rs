//! A k-d tree for exact k-nearest-neighbour distances, the inner loop of every k-NN estimator.
//!
//! Layout: flat arrays only. The points are copied once into *tree order* (row-major, so a
//! leaf's points are contiguous in memory) next to their original indices; the nodes live in
//! one `Vec` in pre-order, so a node's left child is the next node and only the right child's
//! position is stored. Built by median split on the widest dimension of each node's points.
//!
//! Queries are exact and deterministic: neighbours are ranked by (squared Euclidean
//! distance, original index), so ties between equal distances always resolve to the smaller
//! index, and the result equals a brute-force scan bit for bit (each distance is the same
//! left-to-right sum of squared coordinate differences in both). Pruning is conservative
//! (a node is skipped only when its lower bound exceeds the current k-th distance by more
//! than rounding can explain), so it never changes a result, only the time.

use rayon::prelude::*;

/// Leaves hold at most this many points (unless they are all identical). Tuned on the
/// d = 4…9 shapes of the benches: smaller leaves prune better, larger ones recurse less.
const LEAF_SIZE: usize = 8;

/// Marks a leaf in `Node::dim`.
const LEAF: u32 = u32::MAX;

/// Relative slack on the pruning bound: the incrementally updated box distance may round a
/// few ulps above a point's directly summed distance, so a subtree is skipped only when its
/// bound is clearly above the k-th distance.
const PRUNE_SLACK: f64 = 1.0 - 1e-10;

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Split coordinate value: points of the left child are ≤ it, of the right child ≥ it.
    split: f64,
    /// Tree-order point range of this node.
    start: u32,
    end: u32,
    /// Position of the right child in `nodes` (the left child is the next node).
    right: u32,
    /// Split dimension, or [`LEAF`].
    dim: u32,
    /// A leaf whose points are all identical, sorted by original index: a scan over it may
    /// stop at the first point that fails to enter the neighbour list.
    duplicates: bool,
}

/// A k-d tree over `n` points of dimension `dim`.
#[derive(Clone, Debug)]
pub struct KdTree {
    dim: usize,
    /// The points in tree order, row-major (n × dim).
    data: Vec<f64>,
    /// Original index of each tree-order point.
    index: Vec<u32>,
    nodes: Vec<Node>,
}

/// The k best (distance², index) pairs seen so far, ascending: a bounded priority list (for
/// the small k of the estimators an insertion into a sorted array beats a binary heap).
struct Neighbours {
    k: usize,
    best: Vec<(f64, u32)>,
}

impl Neighbours {
    fn new(k: usize) -> Self {
        Neighbours {
            k,
            best: Vec::with_capacity(k + 1),
        }
    }

    fn clear(&mut self) {
        self.best.clear();
    }

    /// The distance² a candidate must not exceed to be considered (∞ until k are held).
    #[inline]
    fn worst(&self) -> f64 {
        if self.best.len() < self.k {
            f64::INFINITY
        } else {
            self.best[self.k - 1].0
        }
    }

    /// Offers a candidate; returns whether it entered the list.
    #[inline]
    fn offer(&mut self, d2: f64, i: u32) -> bool {
        if self.best.len() == self.k {
            let (wd, wi) = self.best[self.k - 1];
            if d2 > wd || (d2 == wd && i > wi) {
                return false;
            }
            self.best.pop();
        }
        let mut pos = self.best.len();
        while pos > 0 {
            let (pd, pi) = self.best[pos - 1];
            if pd < d2 || (pd == d2 && pi < i) {
                break;
            }
            pos -= 1;
        }
        self.best.insert(pos, (d2, i));
        true
    }
}

impl KdTree {
    /// Builds the tree over `points` (row-major, n × dim). `dim` must be positive and
    /// divide `points.len()`; n must fit in `u32`.
    pub fn build(points: &[f64], dim: usize) -> KdTree {
        assert!(dim > 0, "KdTree::build: dim must be positive");
        assert_eq!(points.len() % dim, 0, "KdTree::build: ragged points");
        let n = points.len() / dim;
        assert!(n < u32::MAX as usize, "KdTree::build: too many points");
        let mut perm: Vec<u32> = (0..n as u32).collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF_SIZE + 1);
        if n > 0 {
            build_node(points, dim, &mut perm, 0, &mut nodes);
        }
        let mut data = Vec::with_capacity(points.len());
        for &i in &perm {
            let i = i as usize;
            data.extend_from_slice(&points[i * dim..(i + 1) * dim]);
        }
        KdTree {
            dim,
            data,
            index: perm,
            nodes,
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

    /// The k nearest neighbours of `query` as (squared distance, original index), ascending
    /// by (distance, index); the point with original index `exclude` is skipped (own-sample
    /// queries). Fewer than k are returned when the tree holds fewer candidates.
    pub fn knn(&self, query: &[f64], k: usize, exclude: Option<usize>) -> Vec<(f64, usize)> {
        assert_eq!(query.len(), self.dim, "KdTree::knn: query dimension");
        if k == 0 || self.is_empty() {
            return Vec::new();
        }
        let mut nb = Neighbours::new(k);
        let mut off = vec![0.0; self.dim];
        let ex = exclude.map_or(u32::MAX, |e| e.min(u32::MAX as usize - 1) as u32);
        self.search(0, query, 0.0, &mut off, &mut nb, ex);
        nb.best.iter().map(|&(d2, i)| (d2, i as usize)).collect()
    }

    /// For every point of this tree, `f` of the squared distance to its k-th nearest *other*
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

    /// For every point of `queries` (another tree, for its tree order), `f` of the squared
    /// distance to its k-th nearest point of this tree, in the original index order of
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
    /// independently; rayon's indexed collect keeps that order for any thread count, and the
    /// results are then scattered to original index order.
    fn map_kth_queries<F>(&self, queries: &KdTree, k: usize, own: bool, f: F) -> Vec<f64>
    where
        F: Fn(f64) -> f64 + Sync,
    {
        let dim = self.dim;
        let in_tree_order: Vec<f64> = (0..queries.len())
            .into_par_iter()
            .map_init(
                || (Neighbours::new(k), vec![0.0; dim]),
                |(nb, off), t| {
                    nb.clear();
                    off.iter_mut().for_each(|o| *o = 0.0);
                    let q = &queries.data[t * dim..(t + 1) * dim];
                    let ex = if own { queries.index[t] } else { u32::MAX };
                    self.search(0, q, 0.0, off, nb, ex);
                    f(nb.worst())
                },
            )
            .collect();
        let mut out = vec![0.0; queries.len()];
        for (t, v) in in_tree_order.into_iter().enumerate() {
            out[queries.index[t] as usize] = v;
        }
        out
    }

    /// Depth-first search, nearer child first, with the Arya–Mount incremental box distance
    /// `rd` = Σ_j off_j² (off_j: the query's offset from the node's cell along j).
    fn search(
        &self,
        node: usize,
        q: &[f64],
        rd: f64,
        off: &mut [f64],
        nb: &mut Neighbours,
        ex: u32,
    ) {
        let nd = self.nodes[node];
        if nd.dim == LEAF {
            self.scan_leaf(&nd, q, nb, ex);
            return;
        }
        let j = nd.dim as usize;
        let diff = q[j] - nd.split;
        let (near, far) = if diff <= 0.0 {
            (node + 1, nd.right as usize)
        } else {
            (nd.right as usize, node + 1)
        };
        self.search(near, q, rd, off, nb, ex);
        let old = off[j];
        let far_rd = rd - old * old + diff * diff;
        if far_rd * PRUNE_SLACK <= nb.worst() {
            off[j] = diff;
            self.search(far, q, far_rd, off, nb, ex);
            off[j] = old;
        }
    }

    /// Scans a leaf with the dimension as a compile-time constant where it is small (the
    /// distance loop unrolls; the arithmetic, and so every result, is the same).
    #[inline]
    fn scan_leaf(&self, nd: &Node, q: &[f64], nb: &mut Neighbours, ex: u32) {
        match self.dim {
            1 => self.scan_leaf_dim::<1>(nd, q, nb, ex),
            2 => self.scan_leaf_dim::<2>(nd, q, nb, ex),
            3 => self.scan_leaf_dim::<3>(nd, q, nb, ex),
            4 => self.scan_leaf_dim::<4>(nd, q, nb, ex),
            5 => self.scan_leaf_dim::<5>(nd, q, nb, ex),
            6 => self.scan_leaf_dim::<6>(nd, q, nb, ex),
            7 => self.scan_leaf_dim::<7>(nd, q, nb, ex),
            8 => self.scan_leaf_dim::<8>(nd, q, nb, ex),
            9 => self.scan_leaf_dim::<9>(nd, q, nb, ex),
            10 => self.scan_leaf_dim::<10>(nd, q, nb, ex),
            11 => self.scan_leaf_dim::<11>(nd, q, nb, ex),
            12 => self.scan_leaf_dim::<12>(nd, q, nb, ex),
            _ => self.scan_leaf_dim::<0>(nd, q, nb, ex),
        }
    }

    /// `D` = the dimension, or 0 for "read it from `self.dim`".
    #[inline(always)]
    fn scan_leaf_dim<const D: usize>(&self, nd: &Node, q: &[f64], nb: &mut Neighbours, ex: u32) {
        let dim = if D == 0 { self.dim } else { D };
        let q = &q[..dim];
        for t in nd.start as usize..nd.end as usize {
            let i = self.index[t];
            if i == ex {
                continue;
            }
            let p = &self.data[t * dim..t * dim + dim];
            let worst = nb.worst();
            // Partial sums of non-negative terms only grow, so stopping early when one exceeds
            // `worst` rejects exactly the points the full sum would reject.
            let mut d2 = 0.0;
            let mut rejected = false;
            for j in 0..dim {
                let u = q[j] - p[j];
                d2 += u * u;
                if d2 > worst {
                    rejected = true;
                    break;
                }
            }
            let entered = !rejected && nb.offer(d2, i);
            if !entered && nd.duplicates {
                // Same distance for all, ascending indices: no later point can enter.
                break;
            }
        }
    }
}

/// Builds the subtree over `perm[..]` (which starts at tree-order position `base`),
/// appending its nodes in pre-order; returns the subtree root's position.
fn build_node(
    points: &[f64],
    dim: usize,
    perm: &mut [u32],
    base: usize,
    nodes: &mut Vec<Node>,
) -> usize {
    let me = nodes.len();
    let n = perm.len();
    let mut leaf = Node {
        split: 0.0,
        start: base as u32,
        end: (base + n) as u32,
        right: 0,
        dim: LEAF,
        duplicates: false,
    };
    // Widest dimension of the node's points (ties to the smaller dimension).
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
        if hi - lo > best_spread {
            best_spread = hi - lo;
            best_dim = j;
        }
    }
    if best_spread <= 0.0 {
        // All points identical: one leaf, in index order so scans can stop early.
        perm.sort_unstable();
        leaf.duplicates = n > 1;
        nodes.push(leaf);
        return me;
    }
    if n <= LEAF_SIZE {
        nodes.push(leaf);
        return me;
    }
    let j = best_dim;
    let mid = n / 2;
    let key = |i: &u32| points[*i as usize * dim + j];
    perm.select_nth_unstable_by(mid, |a, b| key(a).total_cmp(&key(b)).then(a.cmp(b)));
    let split = key(&perm[mid]);
    nodes.push(Node {
        split,
        start: base as u32,
        end: (base + n) as u32,
        right: 0,
        dim: j as u32,
        duplicates: false,
    });
    let (left, right) = perm.split_at_mut(mid);
    build_node(points, dim, left, base, nodes);
    let r = build_node(points, dim, right, base + mid, nodes);
    nodes[me].right = r as u32;
    me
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
