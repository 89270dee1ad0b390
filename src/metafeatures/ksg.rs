//! The `ksg` estimators of conditional entropy and conditional cross-entropy: one k-th
//! neighbour radius per query point, found in the *joint* space (x, y) under the max-norm,
//! and counts within that same radius in the conditioning space x, so that the bias of the
//! joint term and that of the marginal term cancel instead of adding up.
//!
//! - Conditional entropy, Kraskov, Stögbauer & Grassberger (2004), their estimator I(1)
//!   written for H(Y|X) = H(X, Y) − H(X), as Frenzel & Pompe (2007) do for conditional
//!   mutual information: with ε_i the max-norm distance from z_i = (x_i, y_i) to its k-th
//!   nearest other point of its own sample (n points) and n_x(i) the number of other points
//!   with ‖x_j − x_i‖_∞ < ε_i,
//!   Ĥ(Y|X) = ⟨ψ(n_x + 1)⟩ − ψ(k) + d_y⟨ln 2ε⟩.
//!   (The joint term ψ(n) − ψ(k) + (d_x + d_y)⟨ln 2ε⟩ minus the marginal term
//!   ψ(n) − ⟨ψ(n_x + 1)⟩ + d_x⟨ln 2ε⟩: ψ(n) and d_x⟨ln 2ε⟩ cancel.) Hence
//!   Ĥ(X, Y) − Ĥ(Y|X) − Ĥ(X|Y) is exactly I(1) = ψ(k) + ψ(n) − ⟨ψ(n_x + 1) + ψ(n_y + 1)⟩,
//!   the check in `tests/metafeatures_ksg.rs`.
//! - Conditional cross-entropy C(p, q) = −E_{p(x,y)}[ln q(y|x)] between two samples (n of p,
//!   m of q), the same construction across samples in the manner of Wang, Kulkarni & Verdú
//!   (2009), whose bias-reduced divergence estimator replaces fixed neighbour ranks by the
//!   counts within a shared radius (their ψ(l_i) − ψ(k_i) correction): ε_i the max-norm
//!   distance from z_i ~ p to its k-th nearest point of q's sample, m_x(i) the number of q's
//!   points with ‖x_j − x_i‖_∞ < ε_i, and
//!   Ĉ(Y|X) = ⟨ψ(m_x + 1)⟩ − ψ(k) + d_y⟨ln 2ε⟩,
//!   from ln q̂(z_i) = ψ(k) − ψ(m + 1) − ln(2ε_i)^(d_x+d_y) (the mass of a k-th neighbour
//!   ball around a point outside the sample is Beta(k, m − k + 1)) less the same for x with
//!   m_x + 1 in place of k: ψ(m + 1) cancels.
//! - KL(p_{Y|X} ‖ q_{Y|X}) (averaged over p(x)) is Ĉ − Ĥ, as for the `knn` family.
//!
//! With no conditioning coordinate (d_x = 0) every point counts, n_x = n − 1 and m_x = m:
//! the formulas become the Kozachenko–Leonenko entropy and its cross-entropy under the
//! max-norm. Every ε is raised to `floor` first, as in [`super::estimators`]. Sums run in
//! original index order; the counts are exact integers ([`BoxCounter::count_within`]), so the
//! values do not depend on the thread count.

use super::boxcount::BoxCounter;
use super::estimators::digamma_int;
use super::kdtree::{KdTree, Metric};

/// The samples of one batch after the pair's shared affine map: the joint rows (x', y')
/// and the conditioning rows x', row-major.
pub struct Mapped {
    pub joint: Vec<f64>,
    pub x: Vec<f64>,
}

/// The pair's samples under the affine map (x, y) ↦ (x', y') = (T(x − x̄), S(y − g(x))),
/// fitted on both batches pooled: g the least-squares affine regression of y on x, T and S
/// diagonal, dividing each coordinate by its pooled standard deviation (of x, and of the
/// residual y − g(x)). Returns the mapped batches and ln|det S|⁻¹ = Σ ln sd_j, to be added
/// to every conditional H and C of y' | x'.
///
/// Why this is exact: given x, y ↦ S(y − g(x)) is an affine map of y with Jacobian S, so
/// H(Y'|X) = H(Y|X) + ln|det S|, and −E_p[ln q'(y'|x)] = −E_p[ln q(y|x)] + ln|det S| when
/// the same map is applied to p and q; an invertible map of x changes neither. Why it
/// helps: the KSG radii cancel the joint and marginal biases only where the density is
/// roughly uniform within a joint ε-box (Gao, Ver Steeg & Galstyan 2015 show the error
/// growing with the dependence); after the map, y' is uncorrelated with x' and every
/// coordinate has unit spread, so the max-norm boxes see comparable scales.
pub fn normalise(
    cur: (&[f64], &[f64]),
    prev: Option<(&[f64], &[f64])>,
    dx: usize,
    dy: usize,
) -> (Mapped, Option<Mapped>, f64) {
    let batches: Vec<(&[f64], &[f64])> = std::iter::once(cur).chain(prev).collect();
    let rows = |b: &(&[f64], &[f64])| b.1.len() / dy;
    let total: usize = batches.iter().map(rows).sum();
    let nf = total as f64;
    let x_at = |b: &(&[f64], &[f64]), i: usize, j: usize| b.0[i * dx + j];
    let y_at = |b: &(&[f64], &[f64]), i: usize, j: usize| b.1[i * dy + j];
    // Means, then centred cross-products, each summed in batch then row order.
    let mut xm = vec![0.0; dx];
    let mut ym = vec![0.0; dy];
    for b in &batches {
        for i in 0..rows(b) {
            for (j, m) in xm.iter_mut().enumerate() {
                *m += x_at(b, i, j);
            }
            for (j, m) in ym.iter_mut().enumerate() {
                *m += y_at(b, i, j);
            }
        }
    }
    xm.iter_mut().for_each(|m| *m /= nf);
    ym.iter_mut().for_each(|m| *m /= nf);
    let mut sxx = vec![0.0; dx * dx];
    let mut sxy = vec![0.0; dx * dy];
    for b in &batches {
        for i in 0..rows(b) {
            for a in 0..dx {
                let u = x_at(b, i, a) - xm[a];
                for c in 0..dx {
                    sxx[a * dx + c] += u * (x_at(b, i, c) - xm[c]);
                }
                for c in 0..dy {
                    sxy[a * dy + c] += u * (y_at(b, i, c) - ym[c]);
                }
            }
        }
    }
    let coef = solve_spd(&sxx, &sxy, dx, dy);
    let x_sd: Vec<f64> = (0..dx).map(|a| (sxx[a * dx + a] / nf).sqrt()).collect();
    let residual = |b: &(&[f64], &[f64]), i: usize, c: usize| {
        let mut r = y_at(b, i, c) - ym[c];
        for a in 0..dx {
            r -= coef[a * dy + c] * (x_at(b, i, a) - xm[a]);
        }
        r
    };
    let mut r_ss = vec![0.0; dy];
    let mut y_ss = vec![0.0; dy];
    for b in &batches {
        for i in 0..rows(b) {
            for c in 0..dy {
                let r = residual(b, i, c);
                r_ss[c] += r * r;
                let v = y_at(b, i, c) - ym[c];
                y_ss[c] += v * v;
            }
        }
    }
    // A residual with (almost) no spread left (y an exact affine function of x) keeps a
    // tiny fraction of y's spread as its scale: finite, and the distance floor does the rest.
    let r_sd: Vec<f64> = (0..dy)
        .map(|c| (r_ss[c] / nf).sqrt().max(1e-12 * (y_ss[c] / nf).sqrt()))
        .collect();
    let map = |b: &(&[f64], &[f64])| {
        let n = rows(b);
        let mut joint = Vec::with_capacity(n * (dx + dy));
        let mut x = Vec::with_capacity(n * dx);
        for i in 0..n {
            for a in 0..dx {
                let v = (x_at(b, i, a) - xm[a]) / x_sd[a];
                joint.push(v);
                x.push(v);
            }
            for (c, sd) in r_sd.iter().enumerate().take(dy) {
                joint.push(residual(b, i, c) / sd);
            }
        }
        Mapped { joint, x }
    };
    let ln_det: f64 = r_sd.iter().map(|s| libm::log(*s)).sum();
    (map(&batches[0]), batches.get(1).map(map), ln_det)
}

/// B = A⁻¹ C for the symmetric positive semi-definite A (d × d) and C (d × m), by Cholesky
/// with a ridge of 1e-10 × the largest diagonal entry (collinear coordinates get a finite,
/// minimum-norm-like fit instead of a failure). Fixed operation order.
fn solve_spd(a: &[f64], c: &[f64], d: usize, m: usize) -> Vec<f64> {
    let ridge = 1e-10 * (0..d).fold(0.0f64, |s, i| s.max(a[i * d + i]));
    let mut l = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = a[i * d + j] + if i == j { ridge } else { 0.0 };
            for t in 0..j {
                s -= l[i * d + t] * l[j * d + t];
            }
            l[i * d + j] = if i == j {
                s.max(f64::MIN_POSITIVE).sqrt()
            } else {
                s / l[j * d + j]
            };
        }
    }
    let mut b = vec![0.0; d * m];
    for col in 0..m {
        let mut z = vec![0.0; d];
        for i in 0..d {
            let mut s = c[i * m + col];
            for t in 0..i {
                s -= l[i * d + t] * z[t];
            }
            z[i] = s / l[i * d + i];
        }
        for i in (0..d).rev() {
            let mut s = z[i];
            for t in i + 1..d {
                s -= l[t * d + i] * b[t * m + col];
            }
            b[i * m + col] = s / l[i * d + i];
        }
    }
    b
}

/// ψ(j) for j = 0…n (index 0 unused, 0.0), by ψ(j + 1) = ψ(j) + 1/j from ψ(1) = −γ: the
/// same sums as [`digamma_int`], in the same order.
fn digamma_table(n: usize) -> Vec<f64> {
    let mut t = vec![0.0; n + 1];
    if n >= 1 {
        t[1] = digamma_int(1);
    }
    for j in 1..n {
        t[j + 1] = t[j] + 1.0 / j as f64;
    }
    t
}

/// ⟨ψ(c + 1)⟩ − ψ(k) + d_y (ln 2 + ⟨ln ε⟩) over the queries' radii `eps` (floored) and
/// counts `counts`.
fn combine(eps: &[f64], counts: &[u32], k: usize, dy: usize) -> f64 {
    let n = eps.len();
    let top = counts.iter().copied().max().unwrap_or(0) as usize;
    let psi = digamma_table(top + 1);
    let mut sum_psi = 0.0;
    let mut sum_ln = 0.0;
    for (&e, &c) in eps.iter().zip(counts) {
        sum_psi += psi[c as usize + 1];
        sum_ln += libm::log(e);
    }
    sum_psi / n as f64 - digamma_int(k) + dy as f64 * (std::f64::consts::LN_2 + sum_ln / n as f64)
}

fn check_max(t: &KdTree, what: &str) {
    assert_eq!(
        t.metric(),
        Metric::Max,
        "ksg: the {what} tree must use the max-norm"
    );
}

/// Ĥ(Y|X) of one sample. `joint` holds the points (x, y) (any column order), a max-norm
/// tree; `x` the same points, in the same order, restricted to the conditioning
/// coordinates (`None`: there are none). Requires 1 ≤ k < n.
pub fn conditional_entropy(joint: &KdTree, x: Option<&BoxCounter>, k: usize, floor: f64) -> f64 {
    check_max(joint, "joint");
    let n = joint.len();
    let dx = x.map_or(0, |t| {
        assert_eq!(
            t.len(),
            n,
            "ksg: the conditioning sample holds other points"
        );
        t.dim()
    });
    let eps = joint.map_kth_self(k, |e| e.max(floor));
    let counts = match x {
        // Each query point lies in its own ball: the others are one fewer.
        Some(t) => t
            .count_within(t.points(), &eps)
            .iter()
            .map(|c| c - 1)
            .collect(),
        None => vec![(n - 1) as u32; n],
    };
    combine(&eps, &counts, k, joint.dim() - dx)
}

/// Ĉ(Y|X) = −E_p[ln q(y|x)] (`p_joint`, `p_x` the n points of p; `q_joint`, `q_x` the m
/// points of q; as in [`conditional_entropy`], both `x` samples or neither). Requires
/// 1 ≤ k ≤ m and equal dimensions.
pub fn conditional_cross_entropy(
    p_joint: &KdTree,
    p_x: Option<&BoxCounter>,
    q_joint: &KdTree,
    q_x: Option<&BoxCounter>,
    k: usize,
    floor: f64,
) -> f64 {
    check_max(p_joint, "joint");
    check_max(q_joint, "joint");
    let m = q_joint.len();
    let eps = q_joint.map_kth_cross(p_joint, k, |e| e.max(floor));
    let (counts, dx) = match (p_x, q_x) {
        (Some(px), Some(qx)) => (qx.count_within(px.points(), &eps), qx.dim()),
        (None, None) => (vec![m as u32; p_joint.len()], 0),
        _ => panic!("ksg: conditioning samples for one sample only"),
    };
    combine(&eps, &counts, k, p_joint.dim() - dx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalise_regresses_out_an_affine_map_and_reports_the_residual_scale() {
        // y = 2 + 3 x₀ − x₁ + 0.5 e with e = ±1 alternating: the residual is exactly ±0.5.
        let n = 400;
        let mut x = Vec::new();
        let mut y = Vec::new();
        for i in 0..n {
            let (a, b) = ((i as f64 * 0.37).sin(), (i as f64 * 0.11).cos());
            x.extend([a, b]);
            let e = if i % 2 == 0 { 1.0 } else { -1.0 };
            y.push(2.0 + 3.0 * a - b + 0.5 * e);
        }
        let (m, none, ln_det) = normalise((&x, &y), None, 2, 1);
        assert!(none.is_none());
        assert!((ln_det - libm::log(0.5)).abs() < 1e-3, "{ln_det}");
        for i in 0..n {
            let r = m.joint[i * 3 + 2];
            assert!((r.abs() - 1.0).abs() < 1e-2, "{r}");
            assert_eq!(m.x[i * 2..i * 2 + 2], m.joint[i * 3..i * 3 + 2]);
        }
    }

    #[test]
    fn digamma_table_matches_the_integer_digamma() {
        let t = digamma_table(40);
        for (j, &v) in t.iter().enumerate().skip(1) {
            assert!((v - digamma_int(j)).abs() < 1e-14, "ψ({j})");
        }
    }
}
