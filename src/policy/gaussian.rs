//! The diagonal Gaussian π(·|s) = N(μ, diag(exp(log_std))²): its log-density and the KL
//! between two, in log-std form so that huge or tiny σ never overflow.

/// log N(a; μ, diag(exp(log_std))²) = Σ_j −½ z_j² − log σ_j − ½ ln 2π, z_j = (a_j − μ_j)·e^{−log σ_j}.
pub fn diag_gaussian_log_prob(action: &[f64], mean: &[f64], log_std: &[f64]) -> f64 {
    let mut lp = 0.0;
    for ((&a, &mu), &ls) in action.iter().zip(mean).zip(log_std) {
        let z = (a - mu) * libm::exp(-ls);
        lp += -0.5 * z * z - ls - HALF_LN_TWO_PI;
    }
    lp
}

/// ½ ln 2π.
const HALF_LN_TWO_PI: f64 = 0.918_938_533_204_672_8;

/// D_KL(N(μ_p, σ_p²) ‖ N(μ_q, σ_q²)) for diagonal Gaussians, in log-std form:
/// Σ_j (log σ_q − log σ_p) + ½ e^{2(log σ_p − log σ_q)} + ½ ((μ_p − μ_q) e^{−log σ_q})² − ½
/// (Σ_j log σ_q/σ_p + (σ_p² + (μ_p − μ_q)²)/(2σ_q²) − ½ with every σ kept in log space).
pub fn diag_gaussian_kl(mu_p: &[f64], log_std_p: &[f64], mu_q: &[f64], log_std_q: &[f64]) -> f64 {
    let mut kl = 0.0;
    for j in 0..mu_p.len().min(mu_q.len()) {
        let d_ls = log_std_p[j] - log_std_q[j];
        let z = (mu_p[j] - mu_q[j]) * libm::exp(-log_std_q[j]);
        // ½(e^{2d} − 1) − d by expm1: no cancellation of O(1) terms for small d.
        kl += 0.5 * libm::expm1(2.0 * d_ls) - d_ls + 0.5 * z * z;
    }
    kl
}
