//! The diagonal Gaussian π(·|s) = N(μ, diag(exp(log_std))²): its log-density and the KL
//! between two, in log-std form so that huge or tiny σ never overflow. The batch forms
//! compute each dimension's transcendentals (e^{−log σ}, the KL's σ-only terms) once, not per
//! sample; every sample's value is the same expression on the same operands as the one-row
//! forms, so the bits agree.

/// ½ ln 2π.
const HALF_LN_TWO_PI: f64 = 0.918_938_533_204_672_8;

/// e^{−log σ_j} per dimension.
fn inverse_std(log_std: &[f64]) -> Vec<f64> {
    log_std.iter().map(|&ls| libm::exp(-ls)).collect()
}

/// One row's log-density, given `inv_std` = [`inverse_std`]`(log_std)`.
fn log_prob_row(action: &[f64], mean: &[f64], log_std: &[f64], inv_std: &[f64]) -> f64 {
    let mut lp = 0.0;
    for (((&a, &mu), &ls), &inv) in action.iter().zip(mean).zip(log_std).zip(inv_std) {
        let z = (a - mu) * inv;
        lp += -0.5 * z * z - ls - HALF_LN_TWO_PI;
    }
    lp
}

/// log N(a; μ, diag(exp(log_std))²) = Σ_j −½ z_j² − log σ_j − ½ ln 2π, z_j = (a_j − μ_j)·e^{−log σ_j}.
pub fn diag_gaussian_log_prob(action: &[f64], mean: &[f64], log_std: &[f64]) -> f64 {
    log_prob_row(action, mean, log_std, &inverse_std(log_std))
}

/// [`diag_gaussian_log_prob`] of each of n samples (actions and means n × d, row-major).
pub fn diag_gaussian_log_probs(
    actions: &[f64],
    means: &[f64],
    log_std: &[f64],
    n: usize,
) -> Vec<f64> {
    let d = log_std.len();
    let inv_std = inverse_std(log_std);
    (0..n)
        .map(|s| {
            let row = s * d..(s + 1) * d;
            log_prob_row(&actions[row.clone()], &means[row], log_std, &inv_std)
        })
        .collect()
}

/// The KL's per-dimension constants for σ_p, σ_q: (e^{−log σ_q}, ½(e^{2d} − 1) − d) with
/// d = log σ_p − log σ_q, the second by expm1: no cancellation of O(1) terms for small d.
fn kl_constants(log_std_p: &[f64], log_std_q: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let sigma_terms = log_std_p
        .iter()
        .zip(log_std_q)
        .map(|(&lp, &lq)| {
            let d_ls = lp - lq;
            0.5 * libm::expm1(2.0 * d_ls) - d_ls
        })
        .collect();
    (inverse_std(log_std_q), sigma_terms)
}

/// One row's KL, given [`kl_constants`].
fn kl_row(mu_p: &[f64], mu_q: &[f64], inv_std_q: &[f64], sigma_terms: &[f64]) -> f64 {
    let mut kl = 0.0;
    for j in 0..mu_p.len().min(mu_q.len()).min(sigma_terms.len()) {
        let z = (mu_p[j] - mu_q[j]) * inv_std_q[j];
        kl += sigma_terms[j] + 0.5 * z * z;
    }
    kl
}

/// D_KL(N(μ_p, σ_p²) ‖ N(μ_q, σ_q²)) for diagonal Gaussians, in log-std form:
/// Σ_j (log σ_q − log σ_p) + ½ e^{2(log σ_p − log σ_q)} + ½ ((μ_p − μ_q) e^{−log σ_q})² − ½
/// (Σ_j log σ_q/σ_p + (σ_p² + (μ_p − μ_q)²)/(2σ_q²) − ½ with every σ kept in log space).
pub fn diag_gaussian_kl(mu_p: &[f64], log_std_p: &[f64], mu_q: &[f64], log_std_q: &[f64]) -> f64 {
    let (inv_std_q, sigma_terms) = kl_constants(log_std_p, log_std_q);
    kl_row(mu_p, mu_q, &inv_std_q, &sigma_terms)
}

/// The mean over n states of [`diag_gaussian_kl`] (means n × d, row-major), summed in state
/// order; 0 for n = 0.
pub fn diag_gaussian_mean_kl(
    mu_p: &[f64],
    log_std_p: &[f64],
    mu_q: &[f64],
    log_std_q: &[f64],
    n: usize,
) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let d = log_std_p.len();
    let (inv_std_q, sigma_terms) = kl_constants(log_std_p, log_std_q);
    let mut sum = 0.0;
    for s in 0..n {
        let row = s * d..(s + 1) * d;
        sum += kl_row(&mu_p[row.clone()], &mu_q[row], &inv_std_q, &sigma_terms);
    }
    sum / n as f64
}
