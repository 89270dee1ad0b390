//! How each metric folds coordinate differences into a distance measure, and bounds it on a
//! box: the arithmetic every query of [`super::KdTree`] shares.

/// How a distance measure folds one coordinate difference into the sum so far (monotone in
/// both arguments for |u|, so box bounds are exact).
pub(super) trait Fold: Send + Sync {
    fn fold(acc: f64, u: f64) -> f64;

    /// The measure from `q` to a box given by its lower corner `lo` and its *negated* upper
    /// corner `nh` (so that both gaps are one rounded operation, lo_j − q_j and
    /// nh_j + q_j = fl(q_j − hi_j)): a lower bound, exact in floating point, of the measure
    /// to every point in the box (the module doc of [`super`]). `dim` = the slices' length.
    fn to_box(lo: &[f64], nh: &[f64], q: &[f64], dim: usize) -> f64;
}

/// max(a, b) by one comparison (the operands here are never NaN).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// Σ u_j², left to right.
pub(super) struct SquaredSum;
impl Fold for SquaredSum {
    #[inline(always)]
    fn fold(acc: f64, u: f64) -> f64 {
        acc + u * u
    }

    #[inline(always)]
    fn to_box(lo: &[f64], nh: &[f64], q: &[f64], dim: usize) -> f64 {
        let mut s = 0.0;
        for j in 0..dim {
            let gap = larger(larger(lo[j] - q[j], nh[j] + q[j]), 0.0);
            s += gap * gap;
        }
        s
    }
}

/// max_j |u_j|. A plain comparison, not `f64::max` (whose NaN rule costs a blend per lane):
/// the same value for the finite, non-negative operands here (the first is +0 or an earlier
/// |u|), so the same bits.
pub(super) struct MaxAbs;
impl Fold for MaxAbs {
    #[inline(always)]
    fn fold(acc: f64, u: f64) -> f64 {
        let a = u.abs();
        if a > acc {
            a
        } else {
            acc
        }
    }

    /// max(0, max_j (lo_j − q_j), max_j fl(q_j − hi_j)): the per-coordinate gaps of the Fold
    /// form, regrouped (max is exact in any order), in four running maxima per corner so
    /// that the comparisons of neighbouring coordinates pair up into vector lanes.
    #[inline(always)]
    fn to_box(lo: &[f64], nh: &[f64], q: &[f64], dim: usize) -> f64 {
        let mut m = [0.0f64; 4];
        for j in 0..dim {
            m[j % 4] = larger(lo[j] - q[j], m[j % 4]);
        }
        for j in 0..dim {
            m[j % 4] = larger(nh[j] + q[j], m[j % 4]);
        }
        larger(larger(m[0], m[1]), larger(m[2], m[3]))
    }
}
