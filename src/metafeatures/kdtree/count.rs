//! Radius counts: how many points of a tree lie strictly within a radius of each query point
//! (the marginal counts n_x of the KSG estimators), exact and in original index order.

use rayon::prelude::*;

use super::{Fold, KdTree, MaxAbs, Metric, Node, SquaredSum, QUERY_CHUNK};

impl KdTree {
    /// For each row of `queries` (row-major, this tree's dimension), how many points of this
    /// tree lie at a distance measure strictly below its radius (`radii`, one per query); a
    /// query that is also a point of this tree counts itself. Results in query order.
    pub fn count_within(&self, queries: &[f64], radii: &[f64]) -> Vec<u32> {
        let dim = self.dim;
        assert_eq!(
            queries.len() % dim,
            0,
            "KdTree::count_within: ragged queries"
        );
        assert_eq!(
            radii.len(),
            queries.len() / dim,
            "KdTree::count_within: radii"
        );
        fn go<const D: usize, M: Fold>(t: &KdTree, queries: &[f64], radii: &[f64]) -> Vec<u32> {
            let dim = t.dim;
            (0..radii.len())
                .into_par_iter()
                .with_min_len(QUERY_CHUNK)
                .map(|s| {
                    let q = &queries[s * dim..(s + 1) * dim];
                    let r = radii[s];
                    // Nothing within r (NaN included): no point counts.
                    if t.is_empty()
                        || t.box_dist::<D, M>(0, q).partial_cmp(&r)
                            != Some(std::cmp::Ordering::Less)
                    {
                        return 0;
                    }
                    t.count::<D, M>(0, q, r)
                })
                .collect()
        }
        with_dim!(self, go, self, queries, radii)
    }

    /// Points of the subtree at `node` strictly within `r` of `q`; the node's box is known
    /// to reach inside `r`.
    fn count<const D: usize, M: Fold>(&self, node: usize, q: &[f64], r: f64) -> u32 {
        let nd = self.nodes[node];
        if self.box_far::<D, M>(node, q) < r {
            return nd.end - nd.start;
        }
        if nd.right == 0 {
            return self.count_leaf::<D, M>(&nd, q, r);
        }
        let mut total = 0;
        for child in [node + 1, nd.right as usize] {
            if self.box_dist::<D, M>(child, q) < r {
                total += self.count::<D, M>(child, q, r);
            }
        }
        total
    }

    fn count_leaf<const D: usize, M: Fold>(&self, nd: &Node, q: &[f64], r: f64) -> u32 {
        let (start, end) = (nd.start as usize, nd.end as usize);
        let dim = if D == 0 { self.dim } else { D };
        if nd.duplicates {
            let p = &self.data[start * dim..(start + 1) * dim];
            let d = (0..dim).fold(0.0, |s, j| M::fold(s, q[j] - p[j]));
            return if d < r { (end - start) as u32 } else { 0 };
        }
        let mut d = [0.0; super::LEAF_SIZE];
        self.leaf_distances::<D, M>(nd, q, &mut d);
        d[..end - start].iter().filter(|&&d| d < r).count() as u32
    }

    /// Distance measure from `q` to the farthest corner of the bounding box of `node`: an
    /// upper bound, exact in floating point, of every point distance in it
    /// (fl(hi_j − q_j) ≥ fl(p_j − q_j) for every point p, rounding being monotone).
    #[inline(always)]
    fn box_far<const D: usize, M: Fold>(&self, node: usize, q: &[f64]) -> f64 {
        let dim = if D == 0 { self.dim } else { D };
        let b = &self.bounds[2 * dim * node..2 * dim * (node + 1)];
        let (lo, nh) = b.split_at(dim);
        let mut s = 0.0;
        for j in 0..dim {
            // −(nh_j + q_j) = fl(hi_j − q_j): rounding is symmetric under negation.
            s = M::fold(s, (q[j] - lo[j]).max(-(nh[j] + q[j])));
        }
        s
    }
}
