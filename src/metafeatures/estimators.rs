//! The k-NN estimators of differential entropy and cross-entropy (one consistent family:
//! Euclidean distances, the same k, the same distance floor), and the special functions
//! they need.
//!
//! - Entropy, Kozachenko–Leonenko in the form of Goria et al. (2005):
//!   Ĥ = ln V_d + ln(n−1) − ψ(k) + (d/n) Σ_i ln ρ_k(i), with ρ_k(i) the distance from x_i to
//!   its k-th nearest neighbour among the other n−1 points of its own sample.
//! - Cross-entropy C(p, q) = −E_p[ln q], Leonenko, Pronzato & Savani (2008):
//!   Ĉ = ln V_d + ln m − ψ(k) + (d/n) Σ_i ln ν_k(i), with ν_k(i) the distance from x_i ~ p to
//!   its k-th nearest neighbour among the m points of the sample of q.
//! - Their difference Ĉ − Ĥ = (d/n) Σ ln(ν_k/ρ_k) + ln(m/(n−1)) is the KL estimator of Wang,
//!   Kulkarni & Verdú (2009); callers form the KL as that difference.
//!
//! Every distance is first raised to `floor` (ρ ← max(ρ, floor)), in Ĥ and Ĉ alike, so that
//! duplicated samples give a large negative but finite term instead of ln 0.

use super::kdtree::KdTree;

/// Euler–Mascheroni constant γ (ψ(1) = −γ).
const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;

/// ln V_d, V_d = π^(d/2) / Γ(d/2 + 1) the volume of the unit Euclidean d-ball (ln V_0 = 0).
pub fn ln_unit_ball_volume(d: usize) -> f64 {
    let half_d = d as f64 / 2.0;
    half_d * libm::log(std::f64::consts::PI) - libm::lgamma(half_d + 1.0)
}

/// The digamma function at a positive integer: ψ(k) = −γ + Σ_{j=1}^{k−1} 1/j.
pub fn digamma_int(k: usize) -> f64 {
    assert!(k >= 1, "digamma_int: k must be positive");
    (1..k).fold(-EULER_GAMMA, |s, j| s + 1.0 / j as f64)
}

/// ln max(√d2, floor), with the square root folded into the logarithm.
#[inline]
fn ln_floored_distance(d2: f64, floor2: f64) -> f64 {
    0.5 * libm::log(d2.max(floor2))
}

/// Ĥ of the sample held by `tree` (Kozachenko–Leonenko, Goria form). Requires 1 ≤ k < n.
/// The sum runs in original index order, so the value does not depend on the thread count.
pub fn entropy(tree: &KdTree, k: usize, floor: f64) -> f64 {
    let n = tree.len();
    let d = tree.dim();
    let floor2 = floor * floor;
    let ln_rho = tree.map_kth_self(k, |d2| ln_floored_distance(d2, floor2));
    let sum: f64 = ln_rho.iter().sum();
    ln_unit_ball_volume(d) + libm::log((n - 1) as f64) - digamma_int(k)
        + d as f64 * (sum / n as f64)
}

/// Ĉ(p, q) (Leonenko, Pronzato & Savani): `p` holds the n samples of p (the query points),
/// `q` the m samples of q. Requires 1 ≤ k ≤ m and equal dimensions.
pub fn cross_entropy(p: &KdTree, q: &KdTree, k: usize, floor: f64) -> f64 {
    let n = p.len();
    let m = q.len();
    let d = p.dim();
    let floor2 = floor * floor;
    let ln_nu = q.map_kth_cross(p, k, |d2| ln_floored_distance(d2, floor2));
    let sum: f64 = ln_nu.iter().sum();
    ln_unit_ball_volume(d) + libm::log(m as f64) - digamma_int(k) + d as f64 * (sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_ball_volumes_match_closed_forms() {
        let pi = std::f64::consts::PI;
        let cases = [
            (0, 1.0),
            (1, 2.0),
            (2, pi),
            (3, 4.0 / 3.0 * pi),
            (4, pi * pi / 2.0),
            (9, 32.0 * pi.powi(4) / 945.0),
        ];
        for (d, v) in cases {
            assert!(
                (ln_unit_ball_volume(d) - libm::log(v)).abs() < 1e-13,
                "d = {d}"
            );
        }
    }

    #[test]
    fn digamma_matches_known_values() {
        assert!((digamma_int(1) + 0.577_215_664_901_532_9).abs() < 1e-15);
        // ψ(4) = 1 + 1/2 + 1/3 − γ
        assert!((digamma_int(4) - 1.256_117_668_431_800_5).abs() < 1e-14);
    }
}
