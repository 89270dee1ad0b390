//! The k-NN entropy, cross-entropy and KL estimators against Gaussian closed forms
//! (n = 5000, k = 4, correlated covariances, shifted means), in 1, 4 and 9 dimensions.

use trmeta::metafeatures::estimators::{cross_entropy, entropy};
use trmeta::metafeatures::kdtree::KdTree;
use trmeta::rng::Rng;

/// A Gaussian N(μ, L Lᵀ) with L lower triangular (row-major d × d).
struct Gaussian {
    mu: Vec<f64>,
    l: Vec<f64>,
}

impl Gaussian {
    fn dim(&self) -> usize {
        self.mu.len()
    }

    /// A random correlated Gaussian: diagonal of L in [0.7, 1.3], below it in [−0.3, 0.3].
    fn random(rng: &mut Rng, d: usize) -> Gaussian {
        let mu = vec![0.0; d];
        let mut l = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..i {
                l[i * d + j] = rng.uniform(-0.3, 0.3);
            }
            l[i * d + i] = rng.uniform(0.7, 1.3);
        }
        Gaussian { mu, l }
    }

    /// A neighbour of `self`, as the next policy's distribution is of the current one: the
    /// mean moved by ±(0.2…0.4)/√d per coordinate, every entry of L scaled by a factor in
    /// 1 ± 0.2/√d (so the KL stays of the same size, a few tenths of a nat, in every d).
    fn perturbed(&self, rng: &mut Rng) -> Gaussian {
        let r = 1.0 / (self.dim() as f64).sqrt();
        let mu = self
            .mu
            .iter()
            .map(|m| {
                let shift = r * rng.uniform(0.2, 0.4);
                if rng.below(2) == 0 {
                    m + shift
                } else {
                    m - shift
                }
            })
            .collect();
        let l = self
            .l
            .iter()
            .map(|x| x * rng.uniform(1.0 - 0.2 * r, 1.0 + 0.2 * r))
            .collect();
        Gaussian { mu, l }
    }

    /// n samples μ + L z, row-major.
    fn sample(&self, rng: &mut Rng, n: usize) -> Vec<f64> {
        let d = self.dim();
        let mut out = Vec::with_capacity(n * d);
        for _ in 0..n {
            let z: Vec<f64> = (0..d).map(|_| rng.normal()).collect();
            for i in 0..d {
                let lz: f64 = (0..=i).map(|j| self.l[i * d + j] * z[j]).sum();
                out.push(self.mu[i] + lz);
            }
        }
        out
    }

    fn log_det(&self) -> f64 {
        let d = self.dim();
        (0..d).map(|i| 2.0 * self.l[i * d + i].ln()).sum()
    }

    /// L⁻¹ v by forward substitution.
    fn solve_l(&self, v: &[f64]) -> Vec<f64> {
        let d = self.dim();
        let mut x = vec![0.0; d];
        for i in 0..d {
            let s: f64 = (0..i).map(|j| self.l[i * d + j] * x[j]).sum();
            x[i] = (v[i] - s) / self.l[i * d + i];
        }
        x
    }

    /// H(p) = ½ ln((2πe)^d |Σ|).
    fn entropy(&self) -> f64 {
        let d = self.dim() as f64;
        0.5 * (d * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln() + self.log_det())
    }

    /// C(p, q) = −E_p[ln q] = ½ (d ln 2π + ln|Σ_q| + tr(Σ_q⁻¹ Σ_p) + δᵀ Σ_q⁻¹ δ), δ = μ_p − μ_q.
    fn cross_entropy(p: &Gaussian, q: &Gaussian) -> f64 {
        let d = p.dim();
        // tr(Σ_q⁻¹ Σ_p) = ‖L_q⁻¹ L_p‖²_F, column by column.
        let mut trace = 0.0;
        for c in 0..d {
            let col: Vec<f64> = (0..d).map(|r| p.l[r * d + c]).collect();
            trace += q.solve_l(&col).iter().map(|x| x * x).sum::<f64>();
        }
        let delta: Vec<f64> = p.mu.iter().zip(&q.mu).map(|(a, b)| a - b).collect();
        let maha: f64 = q.solve_l(&delta).iter().map(|x| x * x).sum();
        0.5 * (d as f64 * (2.0 * std::f64::consts::PI).ln() + q.log_det() + trace + maha)
    }
}

/// Estimates vs closed forms for one dimension; asserts within `tol` nats.
fn check_dimension(d: usize, tol: f64, seed: u64) {
    let worst = max_error(d, seed);
    assert!(worst.0 <= tol, "d = {d}: {} > {tol}", worst.1);
}

/// The largest |estimate − closed form| over H(p), H(q), C both ways, KL both ways, and its
/// description.
fn max_error(d: usize, seed: u64) -> (f64, String) {
    let n = 5000;
    let k = 4;
    let floor = 1e-10;
    let mut rng = Rng::new(seed);
    let p = Gaussian::random(&mut rng, d);
    let q = p.perturbed(&mut rng);
    let xp = p.sample(&mut rng, n);
    let xq = q.sample(&mut rng, n);
    let tp = KdTree::build(&xp, d);
    let tq = KdTree::build(&xq, d);

    let h_p = entropy(&tp, k, floor);
    let h_q = entropy(&tq, k, floor);
    let c_pq = cross_entropy(&tp, &tq, k, floor);
    let c_qp = cross_entropy(&tq, &tp, k, floor);
    let kl_pq = c_pq - h_p;
    let kl_qp = c_qp - h_q;

    let exact = [
        ("H(p)", h_p, p.entropy()),
        ("H(q)", h_q, q.entropy()),
        ("C(p,q)", c_pq, Gaussian::cross_entropy(&p, &q)),
        ("C(q,p)", c_qp, Gaussian::cross_entropy(&q, &p)),
        (
            "KL(p‖q)",
            kl_pq,
            Gaussian::cross_entropy(&p, &q) - p.entropy(),
        ),
        (
            "KL(q‖p)",
            kl_qp,
            Gaussian::cross_entropy(&q, &p) - q.entropy(),
        ),
    ];
    // The KL closed forms are not trivially zero: the test would otherwise prove little.
    assert!(Gaussian::cross_entropy(&p, &q) - p.entropy() > 0.01);
    let mut worst = (0.0, String::new());
    for (what, est, truth) in exact {
        let err = (est - truth).abs();
        // A NaN estimate must become the worst error, not slip past the comparison.
        if err.is_nan() || err >= worst.0 {
            worst = (
                err,
                format!("{what} estimated {est}, closed form {truth}, error {err}"),
            );
        }
    }
    worst
}

#[test]
fn gaussian_estimates_match_closed_forms_in_1d() {
    check_dimension(1, 0.05, 101);
}

#[test]
fn gaussian_estimates_match_closed_forms_in_4d() {
    check_dimension(4, 0.10, 104);
}

#[test]
fn gaussian_estimates_match_closed_forms_in_9d() {
    check_dimension(9, 0.15, 109);
}

#[test]
fn entropy_shifts_by_d_ln_c_under_uniform_scaling() {
    // Ĥ(c·X) = Ĥ(X) + d ln c exactly up to rounding when the floor scales with the data.
    let d = 3;
    let mut rng = Rng::new(5);
    let x: Vec<f64> = (0..2000 * d).map(|_| rng.normal()).collect();
    let c = 8.0; // a power of two: scaling is exact in floating point
    let cx: Vec<f64> = x.iter().map(|v| c * v).collect();
    let h = entropy(&KdTree::build(&x, d), 4, 1e-10);
    let hc = entropy(&KdTree::build(&cx, d), 4, 1e-10 * c);
    assert!((hc - h - d as f64 * c.ln()).abs() < 1e-12, "{h} {hc}");
}
