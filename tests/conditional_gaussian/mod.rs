//! Conditional Gaussians with closed forms, fed through the whole metafeature vector: the
//! conditioning x is the batch's state (d_x coordinates), the target y its action (d_y),
//! so the `a_given_s` features are H(Y|X), C(Y|X) and KL(Y|X) of two steps.
//!
//! Each step is x ~ N(μ, C Cᵀ), y = A x + b + L ε (C, L lower triangular): the joint is a
//! Gaussian of known covariance, y | x ~ N(A x + b, L Lᵀ), and with p the step t and q
//! the step t−1,
//! - H_p(Y|X) = ½ d_y (ln 2π + 1) + Σ ln L_p,ii;
//! - C(p, q) = −E_p[ln q(y|x)] = ½ d_y ln 2π + Σ ln L_q,ii + ½ E‖L_q⁻¹ r‖², r = y − A_q x − b_q
//!   = D x + δ + L_p ε (D = A_p − A_q, δ = b_p − b_q), so
//!   E‖L_q⁻¹ r‖² = ‖L_q⁻¹(D μ_p + δ)‖² + ‖L_q⁻¹ D C_p‖²_F + ‖L_q⁻¹ L_p‖²_F;
//! - KL(p ‖ q) = C − H.
//!
//! d = d_x + d_y from 1 to 9, d_y = max(1, ⌊d/2⌋) (d = 9 is Cartpole's s' | s, a: 5 + 4);
//! d = 1 has no conditioning coordinate (a constant state, dropped by the estimators). The
//! noise L is a third of the state's spread, the regime where joint-minus-marginal fails.

use trmeta::batch::Batch;
use trmeta::metafeatures::{compute, Estimator, MetafeatureConfig, NAMES};
use trmeta::rng::Rng;

const LN_TAU: f64 = 1.837_877_066_409_345_3; // ln 2π

/// One step's conditional Gaussian.
pub struct Step {
    pub dx: usize,
    pub dy: usize,
    mu: Vec<f64>,
    /// d_x × d_x, lower triangular.
    c: Vec<f64>,
    /// d_y × d_x.
    a: Vec<f64>,
    b: Vec<f64>,
    /// d_y × d_y, lower triangular.
    l: Vec<f64>,
}

fn lower_triangular(rng: &mut Rng, d: usize, scale: f64) -> Vec<f64> {
    let mut m = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..i {
            m[i * d + j] = scale * rng.uniform(-0.3, 0.3);
        }
        m[i * d + i] = scale * rng.uniform(0.7, 1.3);
    }
    m
}

/// L⁻¹ v for lower-triangular L (d × d).
fn solve_lower(l: &[f64], d: usize, v: &[f64]) -> Vec<f64> {
    let mut x = vec![0.0; d];
    for i in 0..d {
        let s: f64 = (0..i).map(|j| l[i * d + j] * x[j]).sum();
        x[i] = (v[i] - s) / l[i * d + i];
    }
    x
}

impl Step {
    /// The step t−1 (`p = false`) or t of dimension d, drawn from `rng` (the structure,
    /// not the samples).
    pub fn pair(d: usize, rng: &mut Rng) -> (Step, Step) {
        let dy = (d / 2).max(1);
        let dx = d - dy;
        let r = 1.0 / (dx.max(1) as f64).sqrt();
        let before = Step {
            dx,
            dy,
            mu: vec![0.0; dx],
            c: lower_triangular(rng, dx, 1.0),
            a: (0..dy * dx).map(|_| r * rng.uniform(-1.0, 1.0)).collect(),
            b: vec![0.0; dy],
            l: lower_triangular(rng, dy, 0.3),
        };
        let now = Step {
            dx,
            dy,
            mu: before.mu.iter().map(|m| m + 0.2 * r).collect(),
            c: before.c.clone(),
            a: before
                .a
                .iter()
                .map(|a| a + 0.15 * r * rng.uniform(-1.0, 1.0))
                .collect(),
            b: (0..dy).map(|_| 0.05 * rng.uniform(-1.0, 1.0)).collect(),
            l: before
                .l
                .iter()
                .map(|x| x * rng.uniform(0.85, 1.15))
                .collect(),
        };
        (now, before)
    }

    /// n samples as a batch (state x, or one constant coordinate when d_x = 0; action y;
    /// next state constant, so its features are a point mass and cost nothing).
    pub fn sample(&self, rng: &mut Rng, n: usize) -> Batch {
        let (dx, dy) = (self.dx, self.dy);
        let obs_dim = dx.max(1);
        let (mut obs, mut act) = (Vec::with_capacity(n * obs_dim), Vec::with_capacity(n * dy));
        for _ in 0..n {
            let z: Vec<f64> = (0..dx).map(|_| rng.normal()).collect();
            let x: Vec<f64> = (0..dx)
                .map(|i| self.mu[i] + (0..=i).map(|j| self.c[i * dx + j] * z[j]).sum::<f64>())
                .collect();
            let e: Vec<f64> = (0..dy).map(|_| rng.normal()).collect();
            for i in 0..dy {
                let ax: f64 = (0..dx).map(|j| self.a[i * dx + j] * x[j]).sum();
                let le: f64 = (0..=i).map(|j| self.l[i * dy + j] * e[j]).sum();
                act.push(ax + self.b[i] + le);
            }
            if dx == 0 {
                obs.push(0.0);
            } else {
                obs.extend(x);
            }
        }
        Batch {
            obs_dim,
            act_dim: dy,
            horizon: n,
            gamma: 1.0,
            obs,
            actions: act,
            next_obs: vec![0.0; n * obs_dim],
            rewards: vec![0.0; n],
            timesteps: (0..n).collect(),
            terminal: vec![false; n],
            traj_starts: vec![0, n],
            returns: vec![0.0],
        }
    }

    /// The same step with `delta` added to every coordinate of the conditional mean's
    /// offset b (so KL(self ‖ shifted) = ½‖L⁻¹δ‖² from [`Step::cross_entropy`]).
    pub fn shifted(&self, delta: f64) -> Step {
        Step {
            dx: self.dx,
            dy: self.dy,
            mu: self.mu.clone(),
            c: self.c.clone(),
            a: self.a.clone(),
            b: self.b.iter().map(|b| b + delta).collect(),
            l: self.l.clone(),
        }
    }

    /// H(Y|X) in closed form.
    pub fn entropy(&self) -> f64 {
        let dy = self.dy;
        0.5 * dy as f64 * (LN_TAU + 1.0) + (0..dy).map(|i| self.l[i * dy + i].ln()).sum::<f64>()
    }

    /// C(self, q) = −E_self[ln q(y|x)] in closed form.
    pub fn cross_entropy(&self, q: &Step) -> f64 {
        let (dx, dy) = (self.dx, self.dy);
        let d: Vec<f64> = self.a.iter().zip(&q.a).map(|(a, b)| a - b).collect();
        let mean: Vec<f64> = (0..dy)
            .map(|i| (0..dx).map(|j| d[i * dx + j] * self.mu[j]).sum::<f64>() + self.b[i] - q.b[i])
            .collect();
        let norm2 = |v: &[f64]| solve_lower(&q.l, dy, v).iter().map(|x| x * x).sum::<f64>();
        let mut quad = norm2(&mean);
        for col in 0..dx {
            // Column `col` of D C.
            let v: Vec<f64> = (0..dy)
                .map(|i| (0..dx).map(|j| d[i * dx + j] * self.c[j * dx + col]).sum())
                .collect();
            quad += norm2(&v);
        }
        for col in 0..dy {
            let v: Vec<f64> = (0..dy).map(|i| self.l[i * dy + col]).collect();
            quad += norm2(&v);
        }
        0.5 * dy as f64 * LN_TAU + (0..dy).map(|i| q.l[i * dy + i].ln()).sum::<f64>() + 0.5 * quad
    }
}

/// What the table compares: H(Y|X) of step t, C(t, t−1) and KL(t ‖ t−1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    Entropy,
    CrossEntropy,
    Kl,
}

/// One cell: mean absolute error over the seeds, and the mean signed error (the bias).
pub struct ErrorCell {
    pub estimator: Estimator,
    pub quantity: Quantity,
    pub d: usize,
    pub n: usize,
    pub mae: f64,
    pub bias: f64,
}

fn index(name: &str) -> usize {
    NAMES.iter().position(|n| *n == name).expect("feature name")
}

/// Both estimators' errors for every (d, n) over `seeds` seeds (the same batches for both).
pub fn error_table(ds: &[usize], ns: &[usize], seeds: u64) -> Vec<ErrorCell> {
    let (ih, ic, ik) = (
        index("h_a_given_s_t"),
        index("c_a_given_s_t_prev"),
        index("kl_a_given_s_t_prev"),
    );
    let mut out = Vec::new();
    for &d in ds {
        let (now, before) = Step::pair(d, &mut Rng::new(3000 + d as u64));
        let truth = [
            now.entropy(),
            now.cross_entropy(&before),
            now.cross_entropy(&before) - now.entropy(),
        ];
        for &n in ns {
            for est in [Estimator::Knn, Estimator::Ksg] {
                let cfg = MetafeatureConfig {
                    estimator: est,
                    ..MetafeatureConfig::default()
                };
                let mut abs = [0.0; 3];
                let mut signed = [0.0; 3];
                for seed in 0..seeds {
                    let mut rng = Rng::new(seed * 1_000_003 + n as u64 * 31 + d as u64);
                    let (bt, bp) = (now.sample(&mut rng, n), before.sample(&mut rng, n));
                    let phi = compute(&bt, Some(&bp), &cfg);
                    for (q, &i) in [ih, ic, ik].iter().enumerate() {
                        let e = phi[i] - truth[q];
                        abs[q] += e.abs();
                        signed[q] += e;
                    }
                }
                for (q, quantity) in [Quantity::Entropy, Quantity::CrossEntropy, Quantity::Kl]
                    .into_iter()
                    .enumerate()
                {
                    out.push(ErrorCell {
                        estimator: est,
                        quantity,
                        d,
                        n,
                        mae: abs[q] / seeds as f64,
                        bias: signed[q] / seeds as f64,
                    });
                }
            }
        }
    }
    out
}

/// The tables as Markdown: per quantity, rows d, columns (n, estimator): mean absolute error
/// (mean signed error in brackets).
pub fn markdown(t: &[ErrorCell], ds: &[usize], ns: &[usize]) -> String {
    let mut s = String::new();
    for (q, title) in [
        (Quantity::Entropy, "H(Y|X)"),
        (Quantity::CrossEntropy, "C(Y|X)"),
        (Quantity::Kl, "KL(Y|X)"),
    ] {
        s += &format!(
            "\n{title}: mean absolute error, nats (mean signed error)\n\n| d (d_x + d_y) |"
        );
        for n in ns {
            s += &format!(" knn n={n} | ksg n={n} |");
        }
        s += "\n| --- |";
        for _ in ns {
            s += " ---: | ---: |";
        }
        s += "\n";
        for &d in ds {
            let dy = (d / 2).max(1);
            s += &format!("| {d} ({} + {dy}) |", d - dy);
            for &n in ns {
                for est in [Estimator::Knn, Estimator::Ksg] {
                    let c = t
                        .iter()
                        .find(|c| c.estimator == est && c.quantity == q && c.d == d && c.n == n)
                        .expect("cell");
                    s += &format!(" {:.3} ({:+.3}) |", c.mae, c.bias);
                }
            }
            s += "\n";
        }
    }
    s
}
