//! The metafeature vector φ(B_t, B_{t−1}) of Table 1 of the paper: entropy, cross-entropy and
//! KL of the state distribution p(s), the policy p(a|s) and the transitions p(s'|s,a), now
//! and one learning step ago, plus the mean and variance of the returns. This room owns the
//! k-NN estimators ([`estimators`]) and the k-d tree under them ([`kdtree`]); it knows
//! nothing of specs, stages or files.
//!
//! # The vector
//!
//! For each distribution D ∈ {`s`, `a_given_s`, `next_given_sa`}, six features in this order:
//! `h_D_t` = H(D_t), `h_D_prev` = H(D_{t−1}), `c_D_t_prev` = C(D_t, D_{t−1}),
//! `c_D_prev_t` = C(D_{t−1}, D_t), `kl_D_t_prev` = KL(D_t ‖ D_{t−1}),
//! `kl_D_prev_t` = KL(D_{t−1} ‖ D_t), where C(p, q) = −E_p[ln q]. Then `return_mean` and
//! `return_var` of B_t's trajectory returns ([`Batch::return_mean`], [`Batch::return_var`]).
//! 3 × 6 + 2 = [`COUNT`] = 20 features, named by [`NAMES`].
//!
//! # Estimators
//!
//! One k-NN family with Euclidean distances and one k ([`estimators`]): Kozachenko–Leonenko
//! entropy (Goria form), the Leonenko–Pronzato–Savani cross-entropy, and KL = Ĉ − Ĥ, which is
//! exactly the Wang–Kulkarni–Verdú estimator. Each is computed on three *joint* samples per
//! batch, the rows (s), (s, a) and (s, a, s'); conditionals come from the chain rule, joint
//! minus marginal: H(a|s) = H(s,a) − H(s), H(s'|s,a) = H(s,a,s') − H(s,a), and likewise for C.
//! The KL features are then formed as C − H of the reported values (so `kl = c − h` holds
//! bit for bit for every distribution, and for the conditionals it equals the difference of
//! joint and marginal KL). Actions are the raw Gaussian draws of the batch, never the clipped
//! ones: clipping piles samples up on the bounds as exact duplicates.
//!
//! A second family for the conditional features, chosen by [`MetafeatureConfig::estimator`]
//! ([`Estimator::Ksg`], the spec's `meta.estimator = "ksg"`; [`ksg`] has the formulas and
//! their references): H(a|s), H(s'|s,a) and the matching cross-entropies are estimated
//! *directly*, with one k-th neighbour radius per sample found in the joint space under the
//! max-norm and counts within it in the conditioning space (Kraskov–Stögbauer–Grassberger,
//! Frenzel–Pompe; across the pair's two batches after Wang–Kulkarni–Verdú), so the joint
//! and marginal biases cancel instead of adding up. Before that, the pair's samples pass a
//! shared affine map, x standardised and y replaced by its standardised residual from the
//! pooled least-squares regression on x ([`ksg::normalise`]); conditional entropies and
//! cross-entropies move under it by exactly ln|det S|, which is added back. The state
//! features are the `knn` ones under both families, and KL = C − H as above.
//!
//! Coordinates are **not standardised** (by `knn`): the features are differential entropies in the
//! units of the environment. (Any rescaling would shift each entropy by ln|det scale| and
//! would have to be shared by both batches of a pair; leaving the data as it is keeps the
//! features comparable across steps of a session without that bookkeeping.)
//!
//! # Sample cap
//!
//! A batch with n > `sample_cap` samples is thinned deterministically, without randomness, to
//! the evenly spaced samples ⌊j·n/cap⌋, j = 0…cap−1 (every trajectory keeps a share of its
//! samples). Returns always use every trajectory.
//!
//! # Degenerate inputs
//!
//! No feature is ever NaN or infinite; what the features are in the degenerate cases:
//!
//! - **Zero spread.** A coordinate whose spread over the pair's samples (both batches pooled,
//!   after the cap) is zero, max − min ≤ 1e-12·max(|max|, |min|), carries no information and
//!   is dropped from every joint it belongs to, in both batches alike. A joint left with no
//!   coordinate is a point mass, and its H, C (and so KL) are defined as 0: it contributes
//!   nothing to the chain rule. Elikoeidis, with its single state (obs ≡ 0), thus has
//!   H(s) = 0, H(a|s) = H(a), and H(s'|s,a) = H(a) − H(a) = 0.
//! - **Duplicated samples.** Every k-NN distance is raised to a floor before its logarithm,
//!   in Ĥ and Ĉ alike: `dist_floor` × (the largest kept spread of that joint over the pair).
//!   The floor is relative, so rescaling all data rescales it too. A batch of exact
//!   duplicates therefore has a large negative but finite entropy, about
//!   d·ln(`dist_floor`·scale) + ln V_d + ln(n−1) − ψ(k).
//! - **Few samples.** k is lowered to min(k, n_t − 1, n_{t−1} − 1) for the whole pair (the
//!   same k in H and C). A current batch with fewer than 2 samples gives 0 for all 18
//!   distribution features; a previous batch with fewer than 2 samples is treated as absent.
//! - **First step** (`previous = None`): the previous-step features equal the current ones,
//!   H_{t−1} = H_t, both cross-entropies = H_t, both KL = 0.
//! - **1-step episodes** need nothing special: samples are pooled over trajectories.
//!
//! Malformed batches (row counts disagreeing with `obs_dim`/`act_dim`, a previous batch of
//! other dimensions) and non-finite values are errors of [`try_compute`].
//!
//! # Determinism
//!
//! Each tree is built serially; queries run in parallel (rayon) with results collected in
//! query order and every sum taken sequentially in sample order, with `libm` logarithms, so
//! the features are bit-identical for any thread count and CPU.

pub mod boxcount;
pub mod estimators;
pub mod kdtree;
pub mod ksg;

use crate::batch::Batch;
use boxcount::BoxCounter;
use kdtree::{KdTree, Metric};
use std::fmt;

/// Number of metafeatures.
pub const COUNT: usize = 20;

/// The metafeature vector φ, in the order of [`NAMES`].
pub type Features = [f64; COUNT];

/// Stable snake_case names (CSV headers), in vector order.
pub const NAMES: [&str; COUNT] = [
    "h_s_t",
    "h_s_prev",
    "c_s_t_prev",
    "c_s_prev_t",
    "kl_s_t_prev",
    "kl_s_prev_t",
    "h_a_given_s_t",
    "h_a_given_s_prev",
    "c_a_given_s_t_prev",
    "c_a_given_s_prev_t",
    "kl_a_given_s_t_prev",
    "kl_a_given_s_prev_t",
    "h_next_given_sa_t",
    "h_next_given_sa_prev",
    "c_next_given_sa_t_prev",
    "c_next_given_sa_prev_t",
    "kl_next_given_sa_t_prev",
    "kl_next_given_sa_prev_t",
    "return_mean",
    "return_var",
];

/// Which estimators give the conditional features (those of `a_given_s` and
/// `next_given_sa`); the state features are the same k-NN ones under both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Estimator {
    /// Joint minus marginal, each a separate Euclidean k-NN estimate ([`estimators`]).
    #[default]
    Knn,
    /// Shared radii: the k-th neighbour found in the joint space, counts within it in the
    /// conditioning space, max-norm ([`ksg`]).
    Ksg,
}

/// Estimator settings.
#[derive(Clone, Debug, PartialEq)]
pub struct MetafeatureConfig {
    /// The family of the conditional estimators.
    pub estimator: Estimator,
    /// k of the k-NN estimators (≥ 1; lowered for tiny batches, see the module doc).
    pub k: usize,
    /// At most this many samples per batch (deterministic evenly spaced subsample; ≥ 2).
    pub sample_cap: usize,
    /// Relative distance floor: k-NN distances below `dist_floor` × (largest spread of the
    /// joint's coordinates) count as that value (> 0, finite).
    pub dist_floor: f64,
}

impl Default for MetafeatureConfig {
    /// k = 4, no cap, floor 1e-10 (about 23 nats per dimension below a unit-spread sample:
    /// far below any genuine nearest-neighbour distance of a few thousand samples).
    fn default() -> Self {
        MetafeatureConfig {
            estimator: Estimator::Knn,
            k: 4,
            sample_cap: usize::MAX,
            dist_floor: 1e-10,
        }
    }
}

/// Why a pair of batches cannot be described.
#[derive(Clone, Debug, PartialEq)]
pub struct MetafeatureError(pub String);

impl fmt::Display for MetafeatureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "metafeatures: {}", self.0)
    }
}

impl std::error::Error for MetafeatureError {}

/// φ(B_t, B_{t−1}); `previous = None` at the first step.
///
/// # Panics
/// On the errors of [`try_compute`] (a malformed batch, non-finite samples, an invalid
/// config): these are bugs of the caller, not data; call [`try_compute`] to handle them.
pub fn compute(current: &Batch, previous: Option<&Batch>, cfg: &MetafeatureConfig) -> Features {
    match try_compute(current, previous, cfg) {
        Ok(phi) => phi,
        Err(e) => panic!("{e}"),
    }
}

/// φ(B_t, B_{t−1}), or why it cannot be computed.
pub fn try_compute(
    current: &Batch,
    previous: Option<&Batch>,
    cfg: &MetafeatureConfig,
) -> Result<Features, MetafeatureError> {
    check_config(cfg)?;
    check_batch(current, "current batch")?;
    if let Some(prev) = previous {
        check_batch(prev, "previous batch")?;
        if prev.obs_dim != current.obs_dim || prev.act_dim != current.act_dim {
            return Err(MetafeatureError(format!(
                "previous batch has obs/act dims {}/{}, current {}/{}",
                prev.obs_dim, prev.act_dim, current.obs_dim, current.act_dim
            )));
        }
    }
    let mut phi = [0.0; COUNT];
    let cur = Rows::new(current, cfg.sample_cap);
    let prev = previous
        .map(|b| Rows::new(b, cfg.sample_cap))
        .filter(|r| r.len() >= 2);
    if cur.len() >= 2 {
        let ds = current.obs_dim;
        let da = current.act_dim;
        let obs: Vec<Column> = (0..ds).map(Column::Obs).collect();
        let act: Vec<Column> = (0..da).map(Column::Act).collect();
        let next: Vec<Column> = (0..ds).map(Column::Next).collect();
        let s_cols = obs.clone();
        let sa_cols: Vec<Column> = obs.iter().chain(&act).copied().collect();
        let sas_cols: Vec<Column> = obs.iter().chain(&act).chain(&next).copied().collect();
        let k = match &prev {
            Some(p) => cfg.k.min(cur.len() - 1).min(p.len() - 1),
            None => cfg.k.min(cur.len() - 1),
        };
        let est = |cols: &[Column]| pair_estimates(&cur, prev.as_ref(), cols, k, cfg.dist_floor);
        match cfg.estimator {
            Estimator::Knn => {
                let (s, (sa, sas)) = rayon::join(
                    || est(&s_cols),
                    || rayon::join(|| est(&sa_cols), || est(&sas_cols)),
                );
                write_six(&mut phi[0..6], s);
                write_six(&mut phi[6..12], sa.minus(&s));
                write_six(&mut phi[12..18], sas.minus(&sa));
            }
            Estimator::Ksg => {
                let cond = |x: &[Column], y: &[Column]| {
                    ksg_pair_estimates(&cur, prev.as_ref(), x, y, k, cfg.dist_floor)
                };
                let (s, (a_s, n_sa)) = rayon::join(
                    || est(&s_cols),
                    || rayon::join(|| cond(&obs, &act), || cond(&sa_cols, &next)),
                );
                write_six(&mut phi[0..6], s);
                write_six(&mut phi[6..12], a_s);
                write_six(&mut phi[12..18], n_sa);
            }
        }
    }
    phi[18] = current.return_mean();
    phi[19] = current.return_var();
    if let Some(i) = phi.iter().position(|x| !x.is_finite()) {
        return Err(MetafeatureError(format!(
            "feature {} is not finite ({})",
            NAMES[i], phi[i]
        )));
    }
    Ok(phi)
}

/// H and C of one distribution over the pair (t, t−1).
#[derive(Clone, Copy, Debug)]
struct PairEstimates {
    h_t: f64,
    h_prev: f64,
    c_t_prev: f64,
    c_prev_t: f64,
}

impl PairEstimates {
    const POINT_MASS: PairEstimates = PairEstimates {
        h_t: 0.0,
        h_prev: 0.0,
        c_t_prev: 0.0,
        c_prev_t: 0.0,
    };

    /// The chain rule: conditional = joint − marginal, term by term.
    fn minus(&self, marginal: &PairEstimates) -> PairEstimates {
        PairEstimates {
            h_t: self.h_t - marginal.h_t,
            h_prev: self.h_prev - marginal.h_prev,
            c_t_prev: self.c_t_prev - marginal.c_t_prev,
            c_prev_t: self.c_prev_t - marginal.c_prev_t,
        }
    }
}

/// The six features of one distribution, KL formed as C − H.
fn write_six(out: &mut [f64], e: PairEstimates) {
    out[0] = e.h_t;
    out[1] = e.h_prev;
    out[2] = e.c_t_prev;
    out[3] = e.c_prev_t;
    out[4] = e.c_t_prev - e.h_t;
    out[5] = e.c_prev_t - e.h_prev;
}

/// One coordinate of a batch sample.
#[derive(Clone, Copy, Debug)]
enum Column {
    Obs(usize),
    Act(usize),
    Next(usize),
}

/// The samples of a batch the estimators see (after the cap).
struct Rows<'a> {
    batch: &'a Batch,
    rows: Vec<usize>,
}

impl<'a> Rows<'a> {
    fn new(batch: &'a Batch, cap: usize) -> Self {
        Rows {
            batch,
            rows: subsample(batch.len(), cap),
        }
    }

    fn len(&self) -> usize {
        self.rows.len()
    }

    fn value(&self, i: usize, c: Column) -> f64 {
        let b = self.batch;
        match c {
            Column::Obs(j) => b.obs[i * b.obs_dim + j],
            Column::Act(j) => b.actions[i * b.act_dim + j],
            Column::Next(j) => b.next_obs[i * b.obs_dim + j],
        }
    }

    /// (min, max) of a coordinate over the rows.
    fn range(&self, c: Column) -> (f64, f64) {
        self.rows
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
                let x = self.value(i, c);
                (lo.min(x), hi.max(x))
            })
    }

    /// The rows restricted to `cols`, row-major.
    fn matrix(&self, cols: &[Column]) -> Vec<f64> {
        let mut m = Vec::with_capacity(self.rows.len() * cols.len());
        for &i in &self.rows {
            m.extend(cols.iter().map(|&c| self.value(i, c)));
        }
        m
    }
}

/// Evenly spaced indices ⌊j·n/cap⌋ (j < cap) when n > cap, else all of 0..n.
fn subsample(n: usize, cap: usize) -> Vec<usize> {
    if n <= cap {
        return (0..n).collect();
    }
    (0..cap)
        .map(|j| (j as u128 * n as u128 / cap as u128) as usize)
        .collect()
}

/// A coordinate counts as spread when max − min exceeds this fraction of its magnitude.
const SPREAD_REL_TOL: f64 = 1e-12;

/// The coordinates of `cols` with a spread over the pair (both batches pooled, so the same
/// for both), and the largest of those spreads.
fn kept_columns(cur: &Rows, prev: Option<&Rows>, cols: &[Column]) -> (Vec<Column>, f64) {
    let mut kept = Vec::with_capacity(cols.len());
    let mut scale: f64 = 0.0;
    for &c in cols {
        let (mut lo, mut hi) = cur.range(c);
        if let Some(p) = prev {
            let (plo, phi) = p.range(c);
            lo = lo.min(plo);
            hi = hi.max(phi);
        }
        let spread = hi - lo;
        if spread > SPREAD_REL_TOL * lo.abs().max(hi.abs()) {
            kept.push(c);
            scale = scale.max(spread);
        }
    }
    (kept, scale)
}

/// H and C of the joint over `cols` for the pair; the first-step convention without `prev`.
fn pair_estimates(
    cur: &Rows,
    prev: Option<&Rows>,
    cols: &[Column],
    k: usize,
    dist_floor: f64,
) -> PairEstimates {
    // Pooled spreads decide the kept coordinates and the floor, the same for both batches.
    let (kept, scale) = kept_columns(cur, prev, cols);
    if kept.is_empty() {
        return PairEstimates::POINT_MASS;
    }
    let d = kept.len();
    let floor = dist_floor * scale;
    match prev {
        None => {
            let tree = KdTree::build(&cur.matrix(&kept), d);
            let h = estimators::entropy(&tree, k, floor);
            PairEstimates {
                h_t: h,
                h_prev: h,
                c_t_prev: h,
                c_prev_t: h,
            }
        }
        Some(p) => {
            let (tc, tp) = rayon::join(
                || KdTree::build(&cur.matrix(&kept), d),
                || KdTree::build(&p.matrix(&kept), d),
            );
            PairEstimates {
                h_t: estimators::entropy(&tc, k, floor),
                h_prev: estimators::entropy(&tp, k, floor),
                c_t_prev: estimators::cross_entropy(&tc, &tp, k, floor),
                c_prev_t: estimators::cross_entropy(&tp, &tc, k, floor),
            }
        }
    }
}

/// The `ksg` H and C of the conditional `y_cols | x_cols` for the pair (first step as in
/// [`pair_estimates`]). Kept coordinates and the floor come from the joint, as there; a
/// target with no kept coordinate is a point mass given anything (0), a conditioning set
/// with none leaves the target's own entropy.
fn ksg_pair_estimates(
    cur: &Rows,
    prev: Option<&Rows>,
    x_cols: &[Column],
    y_cols: &[Column],
    k: usize,
    dist_floor: f64,
) -> PairEstimates {
    let (kx, _) = kept_columns(cur, prev, x_cols);
    let (ky, _) = kept_columns(cur, prev, y_cols);
    if ky.is_empty() {
        return PairEstimates::POINT_MASS;
    }
    let (dx, dy) = (kx.len(), ky.len());
    let rows = |r: &Rows| (r.matrix(&kx), r.matrix(&ky));
    let (cur_rows, prev_rows) = (rows(cur), prev.map(rows));
    let (mc, mp, ln_det) = ksg::normalise(
        (&cur_rows.0, &cur_rows.1),
        prev_rows.as_ref().map(|(x, y)| (&x[..], &y[..])),
        dx,
        dy,
    );
    let trees = |m: &ksg::Mapped| -> KsgTrees {
        (
            KdTree::build_with(&m.joint, dx + dy, Metric::Max),
            (dx > 0).then(|| BoxCounter::build(&m.x, dx)),
        )
    };
    // The floor relative to the mapped coordinates' largest spread over the pair.
    let mut scale: f64 = 0.0;
    for j in 0..dx + dy {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for m in std::iter::once(&mc).chain(mp.as_ref()) {
            for v in m.joint.iter().skip(j).step_by(dx + dy) {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        scale = scale.max(hi - lo);
    }
    let (tc, tp) = match &mp {
        Some(m) => {
            let (a, b) = rayon::join(|| trees(&mc), || trees(m));
            (a, Some(b))
        }
        None => (trees(&mc), None),
    };
    ksg_terms(&tc, tp.as_ref(), k, dist_floor * scale, ln_det)
}

/// What one batch needs for a `ksg` conditional: the joint max-norm tree and, unless there
/// is nothing to condition on, the conditioning sample's radius counter.
type KsgTrees = (KdTree, Option<BoxCounter>);

/// H and C of both batches from their `ksg` trees, `ln_det` added to each (the first-step
/// convention without `prev`).
fn ksg_terms(
    cur: &KsgTrees,
    prev: Option<&KsgTrees>,
    k: usize,
    floor: f64,
    ln_det: f64,
) -> PairEstimates {
    let h = |t: &KsgTrees| ksg::conditional_entropy(&t.0, t.1.as_ref(), k, floor) + ln_det;
    let c = |p: &KsgTrees, q: &KsgTrees| {
        ksg::conditional_cross_entropy(&p.0, p.1.as_ref(), &q.0, q.1.as_ref(), k, floor) + ln_det
    };
    match prev {
        None => {
            let h = h(cur);
            PairEstimates {
                h_t: h,
                h_prev: h,
                c_t_prev: h,
                c_prev_t: h,
            }
        }
        Some(p) => PairEstimates {
            h_t: h(cur),
            h_prev: h(p),
            c_t_prev: c(cur, p),
            c_prev_t: c(p, cur),
        },
    }
}

fn check_config(cfg: &MetafeatureConfig) -> Result<(), MetafeatureError> {
    if cfg.k == 0 {
        return Err(MetafeatureError("k must be at least 1".into()));
    }
    if cfg.sample_cap < 2 {
        return Err(MetafeatureError(format!(
            "sample_cap must be at least 2, got {}",
            cfg.sample_cap
        )));
    }
    if !(cfg.dist_floor.is_finite() && cfg.dist_floor > 0.0) {
        return Err(MetafeatureError(format!(
            "dist_floor must be positive and finite, got {}",
            cfg.dist_floor
        )));
    }
    Ok(())
}

fn check_batch(b: &Batch, what: &str) -> Result<(), MetafeatureError> {
    let n = b.len();
    let shapes = [
        ("obs", b.obs.len(), n * b.obs_dim),
        ("actions", b.actions.len(), n * b.act_dim),
        ("next_obs", b.next_obs.len(), n * b.obs_dim),
    ];
    for (name, got, want) in shapes {
        if got != want {
            return Err(MetafeatureError(format!(
                "{what}: {name} has {got} values, expected {want}"
            )));
        }
    }
    let values = [
        ("obs", &b.obs),
        ("actions", &b.actions),
        ("next_obs", &b.next_obs),
        ("returns", &b.returns),
    ];
    for (name, v) in values {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(MetafeatureError(format!(
                "{what}: {name}[{i}] is not finite ({})",
                v[i]
            )));
        }
    }
    Ok(())
}
