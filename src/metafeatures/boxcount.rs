//! Max-norm radius counts by ranks and bitsets: how many points of a sample lie strictly
//! within a max-norm radius of each query point, the marginal counts n_x of the KSG
//! estimators ([`super::ksg`]), exact and equal to [`KdTree::count_within`] under
//! [`Metric::Max`] (so equal to a brute-force scan).
//!
//! A max-norm ball is a box, and a box is an intersection of slabs, one per coordinate. In
//! each coordinate the points of a slab are a contiguous run of that coordinate's sorted
//! order: fl(q_j − p_j) is monotone in p_j (rounding is monotone), so {p : |fl(q_j − p_j)|
//! < r} is found exactly by two binary searches on the *same* predicate the tree applies.
//! The count is then the size of an intersection of runs. Bits are indexed by the points'
//! rank in coordinate 0, where coordinate 0's run is a contiguous bit range; for every other
//! coordinate c the bitset of points whose c-rank is below t·B is kept for t = 0, 1, …
//! (B a power of two, chosen so these tables stay near 1 MiB), so that coordinate's run is
//! the exclusive-or of two stored rows and at most 2(B − 1) single bits. A query then costs
//! d binary searches plus, per further coordinate, a few word operations over coordinate 0's
//! run (a fraction of n/64 words) — against a tree descent that, in the d_x = 3…5 of the
//! conditioning spaces, scans most leaves a box touches only in part.
//!
//! The tables grow as n²/B: above [`RANK_LIMIT`] points the counter keeps a max-norm k-d
//! tree instead (the same counts, bounded memory). Queries run in parallel (rayon) with
//! results in query order; the counts are integers, so nothing depends on the thread count.

use rayon::prelude::*;

use super::kdtree::{KdTree, Metric};

/// The largest sample counted by ranks; larger ones by a k-d tree.
pub const RANK_LIMIT: usize = 1 << 15;

/// Bytes the stored rows of one counter may take before B doubles (B ≥ 8 regardless).
const TABLE_BUDGET: usize = 1 << 20;

/// Queries handed to one rayon task at a time (no effect on results).
const QUERY_CHUNK: usize = 64;

/// Strict max-norm radius counts over one sample of points.
#[derive(Clone, Debug)]
pub struct BoxCounter {
    dim: usize,
    n: usize,
    /// The points, row-major as given (the queries of an own-sample count).
    points: Vec<f64>,
    inner: Inner,
}

#[derive(Clone, Debug)]
enum Inner {
    Ranks(Ranks),
    Tree(KdTree),
}

#[derive(Clone, Debug)]
struct Ranks {
    /// Per coordinate, the points' values ascending (coordinate-major, dim × n).
    sorted: Vec<f64>,
    /// Per coordinate, where a binary search starts: the sorted values' buckets.
    guides: Vec<Guide>,
    /// Per coordinate c ≥ 1, the coordinate-0 rank of the point of each c-rank ((dim−1) × n).
    rank0: Vec<u32>,
    /// B, a power of two.
    block: usize,
    /// 64-bit words per bitset, ⌈n/64⌉.
    words: usize,
    /// Rows per coordinate, ⌊n/B⌋ + 1.
    rows: usize,
    /// Per coordinate c ≥ 1, row t: the bitset over coordinate-0 ranks of the points whose
    /// c-rank is below t·B ((dim−1) × rows × words).
    table: Vec<u64>,
}

impl BoxCounter {
    /// The counter over `points` (row-major, n × dim, finite): by ranks up to
    /// [`RANK_LIMIT`] points, by a max-norm k-d tree beyond.
    pub fn build(points: &[f64], dim: usize) -> BoxCounter {
        if points.len() / dim.max(1) <= RANK_LIMIT {
            BoxCounter::by_ranks(points, dim)
        } else {
            BoxCounter::by_tree(points, dim)
        }
    }

    /// The counter by ranks, whatever n (tests compare both ways).
    pub fn by_ranks(points: &[f64], dim: usize) -> BoxCounter {
        let n = check_shape(points, dim);
        BoxCounter {
            dim,
            n,
            points: points.to_vec(),
            inner: Inner::Ranks(Ranks::build(points, dim, n)),
        }
    }

    /// The counter by a max-norm k-d tree, whatever n.
    pub fn by_tree(points: &[f64], dim: usize) -> BoxCounter {
        let n = check_shape(points, dim);
        BoxCounter {
            dim,
            n,
            points: points.to_vec(),
            inner: Inner::Tree(KdTree::build_with(points, dim, Metric::Max)),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the counter holds no point.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Dimension of the points.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The points, row-major, in the order given.
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// For each row of `queries` (row-major, finite, this counter's dimension), how many
    /// points lie at a max-norm distance strictly below its radius (`radii`, one per query;
    /// a radius that is not positive, NaN included, counts nothing). A query that is itself
    /// one of the points counts itself. Results in query order.
    pub fn count_within(&self, queries: &[f64], radii: &[f64]) -> Vec<u32> {
        let dim = self.dim;
        assert_eq!(
            queries.len() % dim,
            0,
            "BoxCounter::count_within: ragged queries"
        );
        assert_eq!(
            radii.len(),
            queries.len() / dim,
            "BoxCounter::count_within: radii"
        );
        match &self.inner {
            Inner::Tree(t) => t.count_within(queries, radii),
            Inner::Ranks(r) => {
                let len = radii.len();
                (0..len)
                    .into_par_iter()
                    .with_min_len(QUERY_CHUNK)
                    .map_init(
                        || vec![0u64; 2 * r.words],
                        |scratch, i| {
                            let q = &queries[i * dim..(i + 1) * dim];
                            r.count(q, radii[i], dim, self.n, scratch)
                        },
                    )
                    .collect()
            }
        }
    }
}

fn check_shape(points: &[f64], dim: usize) -> usize {
    assert!(dim > 0, "BoxCounter: dim must be positive");
    assert_eq!(points.len() % dim, 0, "BoxCounter: ragged points");
    let n = points.len() / dim;
    assert!(n < u32::MAX as usize, "BoxCounter: too many points");
    n
}

impl Ranks {
    fn build(points: &[f64], dim: usize, n: usize) -> Ranks {
        let words = n.div_ceil(64);
        let mut sorted = Vec::with_capacity(dim * n);
        let mut rank_of = vec![0u32; n];
        let mut orders = Vec::with_capacity(dim);
        let mut guides = Vec::with_capacity(dim);
        for c in 0..dim {
            let key = |i: u32| points[i as usize * dim + c];
            let mut order: Vec<u32> = (0..n as u32).collect();
            order.sort_unstable_by(|&a, &b| key(a).total_cmp(&key(b)).then(a.cmp(&b)));
            let at = sorted.len();
            sorted.extend(order.iter().map(|&i| key(i)));
            guides.push(Guide::build(&sorted[at..]));
            if c == 0 {
                for (r, &i) in order.iter().enumerate() {
                    rank_of[i as usize] = r as u32;
                }
            }
            orders.push(order);
        }
        let row_bytes = 8 * words * (dim - 1).max(1);
        let mut block = 8;
        while (n / block + 1) * row_bytes > TABLE_BUDGET && block < n {
            block *= 2;
        }
        let rows = n / block + 1;
        let mut rank0 = Vec::with_capacity((dim - 1) * n);
        let mut table = Vec::with_capacity((dim - 1) * rows * words);
        for order in &orders[1..] {
            let at = rank0.len();
            rank0.extend(order.iter().map(|&i| rank_of[i as usize]));
            let mut bits = vec![0u64; words];
            for (r, &p) in rank0[at..].iter().enumerate() {
                if r % block == 0 {
                    table.extend_from_slice(&bits);
                }
                bits[p as usize / 64] |= 1 << (p % 64);
            }
            if n.is_multiple_of(block) {
                table.extend_from_slice(&bits);
            }
        }
        Ranks {
            sorted,
            guides,
            rank0,
            block,
            words,
            rows,
            table,
        }
    }

    /// The run of coordinate `c`'s sorted order within `r` of `v`: the ranks [lo, hi) with
    /// |fl(v − p)| < r, where the two monotone predicates fl(v − p) ≥ r (false from lo on)
    /// and fl(v − p) > −r (false from hi on) change value (v, p finite).
    #[inline]
    fn run(&self, c: usize, n: usize, v: f64, r: f64) -> (usize, usize) {
        let s = &self.sorted[c * n..(c + 1) * n];
        let g = &self.guides[c];
        let lo = g.partition_point(s, v - r, |p| v - p >= r);
        let hi = g.partition_point(s, v + r, |p| v - p > -r);
        (lo, hi)
    }

    fn count(&self, q: &[f64], r: f64, dim: usize, n: usize, scratch: &mut [u64]) -> u32 {
        // Not positive or NaN: nothing lies strictly within.
        if r.is_nan() || r <= 0.0 || n == 0 {
            return 0;
        }
        let (lo0, hi0) = self.run(0, n, q[0], r);
        if lo0 >= hi0 {
            return 0;
        }
        if dim == 1 {
            return (hi0 - lo0) as u32;
        }
        // Coordinate 0's run as a word span; bits outside [lo0, hi0) are masked at the end.
        // The scratch rows are indexed by whole words: bits set outside the span are never
        // read, so the single-bit updates need no range test.
        let (wl, wh) = (lo0 / 64, (hi0 - 1) / 64);
        let (acc, tmp) = scratch.split_at_mut(self.words);
        let (b, w) = (self.block, self.words);
        for (c, &v) in q.iter().enumerate().skip(1) {
            let (lo, hi) = self.run(c, n, v, r);
            if lo >= hi {
                return 0;
            }
            let (tl, th) = (lo / b, hi / b);
            let table = &self.table[(c - 1) * self.rows * w..c * self.rows * w];
            let upper = &table[th * w + wl..=th * w + wh];
            let lower = &table[tl * w + wl..=tl * w + wh];
            let out: &mut [u64] = if c == 1 { &mut *acc } else { &mut *tmp };
            for ((o, u), l) in out[wl..=wh].iter_mut().zip(upper).zip(lower) {
                *o = u ^ l;
            }
            // The ranks [th·B, hi) join the run, [tl·B, lo) leave it (in that order: when
            // tl = th the second range lies inside the first).
            let rank0 = &self.rank0[(c - 1) * n..c * n];
            for &p in &rank0[th * b..hi] {
                out[p as usize / 64] |= 1 << (p % 64);
            }
            for &p in &rank0[tl * b..lo] {
                out[p as usize / 64] &= !(1 << (p % 64));
            }
            if c > 1 {
                for (a, t) in acc[wl..=wh].iter_mut().zip(&tmp[wl..=wh]) {
                    *a &= t;
                }
            }
        }
        let acc = &mut acc[wl..=wh];
        let span = acc.len();
        acc[0] &= !0u64 << (lo0 % 64);
        let top = hi0 - wh * 64; // 1…64 bits of the last word are in the run
        if top < 64 {
            acc[span - 1] &= (1u64 << top) - 1;
        }
        acc.iter().map(|x| x.count_ones()).sum()
    }
}

/// Buckets of equal width over a sorted coordinate's range, each with the first rank whose
/// value falls in it, so that a search for a threshold near t looks only at the ranks of
/// t's bucket and its two neighbours (found by the same rounding as the values' buckets,
/// so monotone in the value); the answer is checked at the window's ends and the whole
/// range searched where it does not lie inside.
#[derive(Clone, Debug)]
struct Guide {
    lo: f64,
    /// Buckets per unit of value (0 when every value is the same).
    scale: f64,
    /// starts[b]: the first rank in bucket b or above; starts[buckets] = n.
    starts: Vec<u32>,
}

impl Guide {
    fn build(sorted: &[f64]) -> Guide {
        let n = sorted.len();
        let buckets = (n / 2).max(1);
        let (lo, hi) = (
            sorted.first().copied().unwrap_or(0.0),
            sorted.last().copied().unwrap_or(0.0),
        );
        let scale = if hi > lo {
            buckets as f64 / (hi - lo)
        } else {
            0.0
        };
        let mut g = Guide {
            lo,
            scale,
            starts: vec![n as u32; buckets + 1],
        };
        let mut b = 0;
        for (r, &v) in sorted.iter().enumerate() {
            let at = g.bucket(v);
            while b <= at {
                g.starts[b] = r as u32;
                b += 1;
            }
        }
        g
    }

    #[inline(always)]
    fn bucket(&self, v: f64) -> usize {
        let top = self.starts.len() - 2;
        let x = (v - self.lo) * self.scale;
        // `as` saturates (NaN to 0): clamped into 0..=top.
        (x as usize).min(top)
    }

    /// The first rank of `sorted` where `pred` turns false (`pred` true then false over the
    /// ranks), the turn expected near the value `near`.
    #[inline(always)]
    fn partition_point(&self, sorted: &[f64], near: f64, pred: impl Fn(f64) -> bool) -> usize {
        let n = sorted.len();
        let b = self.bucket(near);
        let a = self.starts[b.saturating_sub(1)] as usize;
        let e = self.starts[(b + 2).min(self.starts.len() - 1)] as usize;
        let inside = (a == 0 || pred(sorted[a - 1])) && (e == n || !pred(sorted[e]));
        if inside {
            a + sorted[a..e].partition_point(|&p| pred(p))
        } else {
            sorted.partition_point(|&p| pred(p))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn guided_searches_equal_plain_binary_searches() {
        let mut rng = Rng::new(3);
        // Continuous, heavy-tailed (uneven buckets), and few distinct values (ties).
        for kind in 0..3 {
            let mut s: Vec<f64> = (0..500)
                .map(|_| match kind {
                    0 => rng.normal(),
                    1 => rng.normal().powi(5),
                    _ => rng.below(3) as f64,
                })
                .collect();
            s.sort_by(f64::total_cmp);
            let g = Guide::build(&s);
            for t in 0..400 {
                let v = s[t % s.len()] + rng.normal() * 0.01 * (t % 7) as f64;
                let r = [1e-3, 0.1, 1.0, 1e3][t % 4];
                for (near, pred) in [
                    (v - r, &(|p: f64| v - p >= r) as &dyn Fn(f64) -> bool),
                    (v + r, &|p: f64| v - p > -r),
                    // A wrong hint: the window check must catch it.
                    (v + 50.0, &|p: f64| v - p > -r),
                ] {
                    assert_eq!(
                        g.partition_point(&s, near, pred),
                        s.partition_point(|&p| pred(p)),
                        "kind {kind} v {v} r {r}"
                    );
                }
            }
        }
    }

    #[test]
    fn ranks_with_a_large_block_count_like_the_tree() {
        // n and d large enough that the table budget doubles B past its minimum of 8.
        let mut rng = Rng::new(4);
        let (n, dim) = (3000, 9);
        let pts: Vec<f64> = (0..n * dim).map(|_| rng.normal()).collect();
        let ranks = BoxCounter::by_ranks(&pts, dim);
        match &ranks.inner {
            Inner::Ranks(r) => assert!(r.block > 8, "block {}", r.block),
            Inner::Tree(_) => unreachable!(),
        }
        let tree = BoxCounter::by_tree(&pts, dim);
        let radii: Vec<f64> = (0..n).map(|i| 0.2 + (i % 13) as f64 * 0.15).collect();
        assert_eq!(
            ranks.count_within(&pts, &radii),
            tree.count_within(&pts, &radii)
        );
        // Radii that count nothing.
        let none = [0.0, -1.0, f64::NAN];
        assert_eq!(ranks.count_within(&pts[..3 * dim], &none), vec![0, 0, 0]);
        assert_eq!(tree.count_within(&pts[..3 * dim], &none), vec![0, 0, 0]);
    }
}
