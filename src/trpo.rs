//! TRPO and xTRPO: one policy update from one batch (§2 and §3.1 of the paper; Schulman et
//! al. 2015). Read top to bottom:
//!
//! 1. advantages: GAE(γ, λ_gae) on a linear feature baseline refit to this batch (or none),
//!    then normalised;
//! 2. the gradient g of the surrogate L(θ) = mean(π_θ(a|s)/π_old(a|s) · Â) at θ_old;
//! 3. the natural-gradient direction x ≈ F⁻¹g by conjugate gradient on (F + δI)x = g;
//! 4. the full step √(2λ / xᵀFx)·x, the largest step whose quadratic KL model reaches λ;
//! 5. the backtracking line search, where TRPO and xTRPO differ (§3.1).
//!
//! A NaN anywhere rejects the step and returns the old policy: it is reported, never
//! propagated and never a panic.
//!
//! Architecture Invariant: this room knows the policy and the batch only; nothing of specs,
//! environments or sessions.

use crate::batch::Batch;
use crate::policy::{
    diag_gaussian_log_probs as log_probs, diag_gaussian_mean_kl as mean_kl, ForwardCache, Policy,
};

/// TRPO shrinks the step until KL ≤ λ *and* the surrogate improves; xTRPO only needs KL ≤ λ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Algorithm {
    Trpo,
    Xtrpo,
}

/// The value baseline subtracted in GAE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Baseline {
    /// V ≡ 0: Â_t = Σ_k (γλ_gae)^k r_{t+k}.
    None,
    /// Ridge regression of the returns-to-go on [o, o², t/T, (t/T)², (t/T)³, 1], refit to
    /// every batch (Duan et al. 2016, rllab's `LinearFeatureBaseline`).
    Linear,
}

/// Hyper-parameters of one update other than λ.
#[derive(Clone, Debug, PartialEq)]
pub struct TrpoConfig {
    pub algorithm: Algorithm,
    /// Maximum conjugate-gradient iterations.
    pub cg_iterations: usize,
    /// δ in (F + δI)x = g.
    pub cg_damping: f64,
    /// CG stops once the squared residual rᵀr is below this.
    pub cg_tolerance: f64,
    /// Maximum halvings of the full step: candidates 2⁻ᵏ·step for k = 0..=line_search_steps.
    pub line_search_steps: usize,
    /// λ of GAE (1 = Monte-Carlo returns minus the baseline).
    pub gae_lambda: f64,
    pub baseline: Baseline,
    /// The Fisher-vector products (conjugate gradient and the step's xᵀFx) use every k-th
    /// sample of the batch, from the first (OpenAI Baselines' TRPO uses k = 5); 1 = every
    /// sample, the exact product. The gradient, surrogate and line-search KL always use the
    /// whole batch.
    pub fisher_subsample: usize,
}

/// What one update did.
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    /// Mean KL(π_old ‖ π_returned) over the batch's states: that of the accepted candidate,
    /// 0 when the policy stays.
    pub kl: f64,
    /// L(θ_returned) − L(θ_old) for the surrogate L; 0 when the policy stays.
    pub surrogate_change: f64,
    /// Halvings of the full step before acceptance (all tried ones when none was accepted).
    pub halvings: usize,
    /// Whether the policy changed.
    pub accepted: bool,
    /// Whether a NaN or infinity stopped the update (the policy then stays).
    pub non_finite: bool,
    /// Why the policy stays (`None` when accepted).
    pub rejection: Option<&'static str>,
}

impl StepReport {
    /// The report of an update that leaves the policy unchanged.
    fn stays(halvings: usize, non_finite: bool, why: &'static str) -> StepReport {
        StepReport {
            kl: 0.0,
            surrogate_change: 0.0,
            halvings,
            accepted: false,
            non_finite,
            rejection: Some(why),
        }
    }
}

/// One (x)TRPO update with trust region λ on `batch`: the new policy and what happened.
/// The old policy comes back unchanged when no candidate is accepted, the batch does not fit
/// the policy, or a non-finite value appears. The same as [`Direction::new`] then
/// [`Direction::step`], after the checks of λ.
pub fn step(policy: &Policy, batch: &Batch, lambda: f64, cfg: &TrpoConfig) -> (Policy, StepReport) {
    let stays = |why, non_finite| (policy.clone(), StepReport::stays(0, non_finite, why));
    if let Err(why) = check_batch(policy, batch) {
        return stays(why, false);
    }
    if lambda.is_nan() || !finite_input(batch) {
        return stays(NON_FINITE_INPUT, true);
    }
    if lambda <= 0.0 {
        return stays("trust region λ ≤ 0", false);
    }
    match Direction::new(policy, batch, cfg) {
        Ok(direction) => direction.step(lambda),
        Err(report) => (policy.clone(), report),
    }
}

const NON_FINITE_INPUT: &str = "non-finite input (λ, observations or actions)";

/// Steps 1–4 of an update without λ: the advantages, the natural-gradient direction x and
/// its curvature xᵀFx on one batch at θ_old. Only the full step's length √(2λ / xᵀFx) and
/// the line search depend on λ, so updates of the same policy on the same batch with
/// several λ share one direction ([`Direction::step`] per λ), with the bits of [`step`].
pub struct Direction<'a> {
    policy: &'a Policy,
    batch: &'a Batch,
    cfg: &'a TrpoConfig,
    advantages: Vec<f64>,
    old_means: Vec<f64>,
    old_log_prob: Vec<f64>,
    /// x ≈ (F + δI)⁻¹ g.
    x: Vec<f64>,
    x_fx: f64,
}

impl<'a> Direction<'a> {
    /// The direction of an update of `policy` on `batch`, or the report of an update that
    /// leaves the policy unchanged whatever λ (a batch that does not fit, a non-finite
    /// value, a zero gradient, no curvature).
    pub fn new(
        policy: &'a Policy,
        batch: &'a Batch,
        cfg: &'a TrpoConfig,
    ) -> Result<Direction<'a>, StepReport> {
        let stays = |why, non_finite| Err(StepReport::stays(0, non_finite, why));
        if let Err(why) = check_batch(policy, batch) {
            return stays(why, false);
        }
        if !finite_input(batch) {
            return stays(NON_FINITE_INPUT, true);
        }
        let n = batch.len();

        // 1. Advantages Â by GAE on the baseline, normalised to mean 0 and std 1.
        let advantages = normalise(&gae(batch, batch.gamma, cfg.gae_lambda, cfg.baseline));
        if !all_finite(&advantages) {
            return stays("non-finite advantages", true);
        }

        // 2. g = ∇θ L(θ_old) = mean(Â ∇θ log π_old(a|s)): the ratio is 1 at θ_old.
        let old = policy.forward_cache(&batch.obs);
        let old_means = old.means();
        let old_log_prob = log_probs(&batch.actions, &old_means, policy.log_std(), n);
        let g = old.grad_log_prob(&batch.actions, &advantages);
        if !all_finite(&g) || !all_finite(&old_log_prob) {
            return stays("non-finite policy gradient", true);
        }
        if g.iter().all(|&g_k| g_k == 0.0) {
            return stays("zero policy gradient", false);
        }

        // 3. The natural-gradient direction: x ≈ (F + δI)⁻¹ g by conjugate gradient, F the
        //    Fisher information, i.e. the Hessian of the mean KL at θ_old ("an iterative
        //    conjugate gradient optimization to find the search direction, to approximate the
        //    natural gradient", §2).
        let sub_obs: Option<Vec<f64>> = (cfg.fisher_subsample > 1)
            .then(|| every_kth_row(&batch.obs, batch.obs_dim, cfg.fisher_subsample));
        let sub = sub_obs.as_deref().map(|o| policy.forward_cache(o));
        let fisher = sub.as_ref().unwrap_or(&old);
        let x = conjugate_gradient(fisher, &g, cfg);
        if !all_finite(&x) {
            return stays("non-finite conjugate-gradient solution", true);
        }

        // 4. The curvature along x, for the full step β·x with ½ (βx)ᵀF(βx) = λ: the
        //    quadratic model of the constraint D_KL(π_t ‖ π_{t+1}) ≤ λ of eq. (3) is tight
        //    there.
        let x_fx = dot(&x, &fisher.fisher_vector_product(&x));
        if !x_fx.is_finite() {
            return stays("non-finite xᵀFx", true);
        }
        if x_fx <= 0.0 {
            return stays("no curvature along the search direction (xᵀFx ≤ 0)", false);
        }
        Ok(Direction {
            policy,
            batch,
            cfg,
            advantages,
            old_means,
            old_log_prob,
            x,
            x_fx,
        })
    }

    /// The update with trust region λ (positive and finite) along this direction: steps 4
    /// and 5 of [`step`].
    pub fn step(&self, lambda: f64) -> (Policy, StepReport) {
        let (policy, batch, cfg) = (self.policy, self.batch, self.cfg);
        let (advantages, old_means, old_log_prob) =
            (&self.advantages, &self.old_means, &self.old_log_prob);
        let n = batch.len();
        let stays = |why, non_finite| (policy.clone(), StepReport::stays(0, non_finite, why));
        let beta = (2.0 * lambda / self.x_fx).sqrt();
        let full_step: Vec<f64> = self.x.iter().map(|x_k| beta * x_k).collect();
        if !all_finite(&full_step) {
            return stays("non-finite full step", true);
        }

        // 5. Backtracking line search: "starting from a maximum threshold following the
        //    direction found in the previous phase, the stepsize is halved if the trust region
        //    constraint is not satisfied or if the surrogate function does not predict a
        //    return improvement" (§2). xTRPO "does not shrink the step size when the surrogate
        //    loss does not predict an improvement" (§3.1): only the KL decides.
        let surrogate_old = surrogate(old_log_prob, old_log_prob, advantages);
        let mut coef = 1.0;
        for halvings in 0..=cfg.line_search_steps {
            let theta: Vec<f64> = policy
                .params()
                .iter()
                .zip(&full_step)
                .map(|(t, s)| t + coef * s)
                .collect();
            let Some(candidate) = policy.with_params(theta) else {
                return stays("parameter length mismatch", false);
            };
            let new_means = candidate.means(&batch.obs);
            let kl = mean_kl(
                old_means,
                policy.log_std(),
                &new_means,
                candidate.log_std(),
                n,
            );
            if kl.is_nan() {
                return (
                    policy.clone(),
                    StepReport::stays(halvings, true, "NaN KL in line search"),
                );
            }
            // KL = +∞ is a legitimate "far outside the trust region": halve.
            if kl <= lambda {
                let new_log_prob = log_probs(&batch.actions, &new_means, candidate.log_std(), n);
                let surrogate_change =
                    surrogate(&new_log_prob, old_log_prob, advantages) - surrogate_old;
                if !surrogate_change.is_finite() {
                    return (
                        policy.clone(),
                        StepReport::stays(halvings, true, "non-finite surrogate"),
                    );
                }
                let improves = surrogate_change > 0.0;
                if cfg.algorithm == Algorithm::Xtrpo || improves {
                    let report = StepReport {
                        kl,
                        surrogate_change,
                        halvings,
                        accepted: true,
                        non_finite: false,
                        rejection: None,
                    };
                    return (candidate, report);
                }
            }
            coef *= 0.5;
        }
        let why = match cfg.algorithm {
            Algorithm::Trpo => "no halving met KL ≤ λ with a surrogate improvement",
            Algorithm::Xtrpo => "no halving met KL ≤ λ",
        };
        (
            policy.clone(),
            StepReport::stays(cfg.line_search_steps, false, why),
        )
    }
}

/// The batch's observations and actions are finite.
fn finite_input(batch: &Batch) -> bool {
    all_finite(&batch.obs) && all_finite(&batch.actions)
}

// ---------------------------------------------------------------------------------------
// 1. Advantages
// ---------------------------------------------------------------------------------------

/// Generalised advantage estimates (Schulman et al. 2016) per sample:
/// δ_t = r_t + γ V(s_{t+1}) − V(s_t), Â_t = δ_t + γλ Â_{t+1}, per trajectory. After a
/// terminal transition V(s_{t+1}) = 0; after a horizon cut the episode would have gone on, so
/// the baseline's value of `next_obs` at t+1 bootstraps it.
pub fn gae(batch: &Batch, gamma: f64, gae_lambda: f64, baseline: Baseline) -> Vec<f64> {
    let n = batch.len();
    let weights = match baseline {
        Baseline::None => None,
        Baseline::Linear => fit_linear_baseline(batch, gamma),
    };
    let mut phi = Vec::with_capacity(2 * batch.obs_dim + 4);
    let mut value = |obs: &[f64], t: usize| match &weights {
        Some(w) => {
            features_into(obs, t, batch.horizon, &mut phi);
            dot(w, &phi)
        }
        None => 0.0,
    };
    let mut advantages = vec![0.0; n];
    for tr in batch.traj_starts.windows(2) {
        let mut next_advantage = 0.0;
        for i in (tr[0]..tr[1]).rev() {
            let t = batch.timesteps[i];
            let next_value = if batch.terminal[i] {
                0.0
            } else {
                value(batch.next_obs_row(i), t + 1)
            };
            let delta = batch.rewards[i] + gamma * next_value - value(batch.obs_row(i), t);
            let continues = if batch.terminal[i] { 0.0 } else { 1.0 };
            advantages[i] = delta + gamma * gae_lambda * continues * next_advantage;
            next_advantage = advantages[i];
        }
    }
    advantages
}

/// (Â − mean) / (std + 1e-8): the normalisation of rllab and OpenAI baselines; the 1e-8
/// keeps a constant advantage (std = 0) at 0 instead of dividing by zero.
fn normalise(advantages: &[f64]) -> Vec<f64> {
    let n = advantages.len() as f64;
    let mean = advantages.iter().sum::<f64>() / n;
    let var = advantages
        .iter()
        .map(|a| (a - mean) * (a - mean))
        .sum::<f64>()
        / n;
    let std = var.sqrt();
    advantages
        .iter()
        .map(|a| (a - mean) / (std + 1e-8))
        .collect()
}

/// Baseline features [o, o², t/T, (t/T)², (t/T)³, 1] (rllab's `LinearFeatureBaseline`, with
/// time measured in horizons).
/// Written into `phi` (cleared first), so that the per-sample loops allocate nothing.
fn features_into(obs: &[f64], t: usize, horizon: usize, phi: &mut Vec<f64>) {
    let tau = t as f64 / horizon.max(1) as f64;
    phi.clear();
    phi.extend_from_slice(obs);
    phi.extend(obs.iter().map(|o| o * o));
    phi.extend([tau, tau * tau, tau * tau * tau, 1.0]);
}

/// Ridge regression of the discounted returns-to-go on the features: the weights w solving
/// (ΦᵀΦ + ρI) w = ΦᵀG by Cholesky. ρ starts at 1e-5 and grows ×10 until the system is
/// positive definite with finite weights (rllab's `reg_coeff` schedule); `None` (no baseline)
/// if it never is.
fn fit_linear_baseline(batch: &Batch, gamma: f64) -> Option<Vec<f64>> {
    let d = 2 * batch.obs_dim + 4;
    let mut returns_to_go = vec![0.0; batch.len()];
    for tr in batch.traj_starts.windows(2) {
        let mut g = 0.0;
        for i in (tr[0]..tr[1]).rev() {
            g = batch.rewards[i] + gamma * g;
            returns_to_go[i] = g;
        }
    }
    // ΦᵀΦ on and above the diagonal, then mirrored: entry (b, a) would add the same products
    // φ_b·φ_a = φ_a·φ_b (IEEE multiplication commutes exactly) in the same sample order, so
    // the mirror has the bits a full accumulation would give, at half the work.
    let mut gram = vec![0.0; d * d];
    let mut rhs = vec![0.0; d];
    let mut phi = Vec::with_capacity(d);
    for (i, &g) in returns_to_go.iter().enumerate() {
        features_into(
            batch.obs_row(i),
            batch.timesteps[i],
            batch.horizon,
            &mut phi,
        );
        for a in 0..d {
            rhs[a] += phi[a] * g;
            for b in a..d {
                gram[a * d + b] += phi[a] * phi[b];
            }
        }
    }
    for a in 0..d {
        for b in 0..a {
            gram[a * d + b] = gram[b * d + a];
        }
    }
    let mut ridge = 1e-5;
    for _ in 0..10 {
        let mut a = gram.clone();
        for k in 0..d {
            a[k * d + k] += ridge;
        }
        if let Some(w) = cholesky_solve(&mut a, &rhs, d) {
            if all_finite(&w) {
                return Some(w);
            }
        }
        ridge *= 10.0;
    }
    None
}

/// Solves A w = b for a symmetric positive-definite d × d A (row-major, overwritten by its
/// Cholesky factor L, A = LLᵀ). `None` if a pivot is not positive and finite.
fn cholesky_solve(a: &mut [f64], b: &[f64], d: usize) -> Option<Vec<f64>> {
    for j in 0..d {
        let mut pivot = a[j * d + j];
        for k in 0..j {
            pivot -= a[j * d + k] * a[j * d + k];
        }
        if !(pivot > 0.0 && pivot.is_finite()) {
            return None;
        }
        let l_jj = pivot.sqrt();
        a[j * d + j] = l_jj;
        for i in j + 1..d {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= a[i * d + k] * a[j * d + k];
            }
            a[i * d + j] = s / l_jj;
        }
    }
    // L y = b, then Lᵀ w = y.
    let mut y = b.to_vec();
    for i in 0..d {
        for k in 0..i {
            y[i] -= a[i * d + k] * y[k];
        }
        y[i] /= a[i * d + i];
    }
    for i in (0..d).rev() {
        for k in i + 1..d {
            y[i] -= a[k * d + i] * y[k];
        }
        y[i] /= a[i * d + i];
    }
    Some(y)
}

// ---------------------------------------------------------------------------------------
// 2. The surrogate and the KL on the batch
// ---------------------------------------------------------------------------------------

/// L = mean(exp(log π_new − log π_old) · Â): the importance-sampled surrogate J_{π_t}(π̃) of
/// eq. (3), estimated with the trajectories of π_t only.
fn surrogate(new_log_prob: &[f64], old_log_prob: &[f64], advantages: &[f64]) -> f64 {
    let mut sum = 0.0;
    for ((lp_new, lp_old), a) in new_log_prob.iter().zip(old_log_prob).zip(advantages) {
        sum += libm::exp(lp_new - lp_old) * a;
    }
    sum / advantages.len() as f64
}

// ---------------------------------------------------------------------------------------
// 3. Conjugate gradient
// ---------------------------------------------------------------------------------------

/// Solves (F + δI) x = g by at most `cg_iterations` conjugate-gradient iterations from x = 0,
/// stopping once rᵀr < `cg_tolerance` (Hestenes & Stiefel 1952; Schulman et al. 2015, App. C).
/// Each iteration costs one Fisher-vector product on the cached forward pass.
fn conjugate_gradient(old: &ForwardCache<'_>, g: &[f64], cfg: &TrpoConfig) -> Vec<f64> {
    let mut x = vec![0.0; g.len()];
    let mut r = g.to_vec(); // r = g − (F + δI)x
    let mut p = g.to_vec(); // search direction
    let mut rr = dot(&r, &r);
    for _ in 0..cfg.cg_iterations {
        // rr = 0 is convergence too (with a zero tolerance the next α would be 0/0).
        if rr < cfg.cg_tolerance || rr == 0.0 {
            break;
        }
        let mut fp = old.fisher_vector_product(&p);
        for (fp_k, p_k) in fp.iter_mut().zip(&p) {
            *fp_k += cfg.cg_damping * p_k;
        }
        let p_fp = dot(&p, &fp);
        if p_fp.is_nan() || p_fp <= 0.0 {
            // No positive curvature left along p (or a NaN, which xᵀFx will report): stop
            // with the x reached so far rather than divide by it.
            break;
        }
        let alpha = rr / p_fp;
        for k in 0..x.len() {
            x[k] += alpha * p[k];
            r[k] -= alpha * fp[k];
        }
        let rr_new = dot(&r, &r);
        let mu = rr_new / rr;
        for k in 0..p.len() {
            p[k] = r[k] + mu * p[k];
        }
        rr = rr_new;
    }
    x
}

// ---------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------

/// Rows 0, k, 2k, … of a row-major matrix with `cols` columns.
fn every_kth_row(m: &[f64], cols: usize, k: usize) -> Vec<f64> {
    m.chunks_exact(cols).step_by(k).flatten().copied().collect()
}

/// Σ_k a_k b_k in index order.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The batch's shape matches the policy and is internally consistent.
fn check_batch(policy: &Policy, batch: &Batch) -> Result<(), &'static str> {
    let n = batch.len();
    if n == 0 {
        return Err("empty batch");
    }
    if batch.obs_dim != policy.obs_dim() || batch.act_dim != policy.act_dim() {
        return Err("batch dimensions do not match the policy");
    }
    let consistent = batch.obs.len() == n * batch.obs_dim
        && batch.next_obs.len() == n * batch.obs_dim
        && batch.actions.len() == n * batch.act_dim
        && batch.timesteps.len() == n
        && batch.terminal.len() == n
        && batch.traj_starts.first() == Some(&0)
        && batch.traj_starts.last() == Some(&n)
        && batch.traj_starts.windows(2).all(|w| w[0] <= w[1]);
    if consistent {
        Ok(())
    } else {
        Err("inconsistent batch lengths")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{Activation, Architecture};
    use crate::rng::Rng;

    fn arch(hidden: &[usize]) -> Architecture {
        Architecture {
            hidden: hidden.to_vec(),
            activation: Activation::Tanh,
        }
    }

    fn config(algorithm: Algorithm, baseline: Baseline) -> TrpoConfig {
        TrpoConfig {
            algorithm,
            cg_iterations: 10,
            cg_damping: 1e-3,
            cg_tolerance: 1e-10,
            line_search_steps: 10,
            gae_lambda: 0.97,
            baseline,
            fisher_subsample: 1,
        }
    }

    /// One-step, terminal trajectories in the single state 0, with hand-chosen actions and
    /// rewards: with γ·anything irrelevant and no baseline, Â = normalised reward.
    fn bandit_batch(actions: &[f64], rewards: &[f64]) -> Batch {
        let n = actions.len();
        Batch {
            obs_dim: 1,
            act_dim: 1,
            horizon: 1,
            gamma: 0.99,
            obs: vec![0.0; n],
            actions: actions.to_vec(),
            next_obs: vec![0.0; n],
            rewards: rewards.to_vec(),
            timesteps: vec![0; n],
            terminal: vec![true; n],
            traj_starts: (0..=n).collect(),
            returns: rewards.to_vec(),
        }
    }

    /// Elikoeidis' mean reward c1·a·sin(a^(1+1/c2)) + c3·a with c = [0.5, 3, 0.5] (§5).
    fn elikoeidis_mean(a: f64) -> f64 {
        0.5 * a * libm::sin(libm::pow(a, 1.0 + 1.0 / 3.0)) + 0.5 * a
    }

    /// N trajectories of `horizon` steps of `policy` in an Elikoeidis-like one-state task
    /// (obs 0, action clipped to [0, 10], reward noise N(0, 1)), sampled here by hand.
    fn elikoeidis_batch(
        policy: &Policy,
        trajectories: usize,
        horizon: usize,
        rng: &mut Rng,
    ) -> Batch {
        one_state_batch(policy, trajectories, horizon, rng, |a| {
            elikoeidis_mean(a.clamp(0.0, 10.0))
        })
    }

    /// N trajectories of `horizon` steps in the one state 0 with mean reward `reward(a)` and
    /// N(0, 1) reward noise.
    fn one_state_batch(
        policy: &Policy,
        trajectories: usize,
        horizon: usize,
        rng: &mut Rng,
        reward: impl Fn(f64) -> f64,
    ) -> Batch {
        let gamma = 0.99;
        let mut b = Batch {
            obs_dim: 1,
            act_dim: 1,
            horizon,
            gamma,
            traj_starts: vec![0],
            ..Batch::default()
        };
        let mu = policy.means(&[0.0])[0];
        let sigma = libm::exp(policy.log_std()[0]);
        for _ in 0..trajectories {
            let mut ret = 0.0;
            for t in 0..horizon {
                let a = mu + sigma * rng.normal();
                let r = reward(a) + rng.normal();
                ret += libm::pow(gamma, t as f64) * r;
                b.obs.push(0.0);
                b.actions.push(a);
                b.next_obs.push(0.0);
                b.rewards.push(r);
                b.timesteps.push(t);
                b.terminal.push(false);
            }
            b.traj_starts.push(b.rewards.len());
            b.returns.push(ret);
        }
        b
    }

    /// A batch with state-dependent optimal actions: obs ~ N(0, 1)^3, one-step trajectories,
    /// reward −(a − tanh(s₀ + s₁))².
    fn regression_batch(policy: &Policy, n: usize, seed: u64) -> Batch {
        let mut rng = Rng::new(seed);
        let d_s = 3;
        let obs: Vec<f64> = (0..n * d_s).map(|_| rng.normal()).collect();
        let means = policy.means(&obs);
        let sigma = libm::exp(policy.log_std()[0]);
        let actions: Vec<f64> = means.iter().map(|m| m + sigma * rng.normal()).collect();
        let rewards: Vec<f64> = (0..n)
            .map(|s| {
                let target = libm::tanh(obs[s * d_s] + obs[s * d_s + 1]);
                -(actions[s] - target) * (actions[s] - target)
            })
            .collect();
        Batch {
            obs_dim: d_s,
            act_dim: 1,
            horizon: 1,
            gamma: 0.99,
            next_obs: obs.clone(),
            obs,
            actions,
            returns: rewards.clone(),
            rewards,
            timesteps: vec![0; n],
            terminal: vec![true; n],
            traj_starts: (0..=n).collect(),
        }
    }

    fn policy(hidden: &[usize], obs_dim: usize, seed: u64) -> Policy {
        let scale = vec![1.0; obs_dim];
        Policy::init(
            &arch(hidden),
            &scale,
            1,
            &[0.0],
            &[1.0],
            &mut Rng::new(seed),
        )
    }

    #[test]
    fn gae_matches_hand_computation_without_baseline() {
        let mut b = bandit_batch(&[0.0; 3], &[1.0, 2.0, 3.0]);
        b.timesteps = vec![0, 1, 2];
        b.terminal = vec![false, false, true];
        b.traj_starts = vec![0, 3];
        let a = gae(&b, 0.9, 0.5, Baseline::None);
        // Â₂ = 3, Â₁ = 2 + 0.45·3 = 3.35, Â₀ = 1 + 0.45·3.35 = 2.5075.
        let expected = [2.5075, 3.35, 3.0];
        for (x, y) in a.iter().zip(&expected) {
            assert!((x - y).abs() < 1e-12, "{a:?}");
        }
    }

    #[test]
    fn linear_baseline_fits_exact_returns_and_zeroes_advantages() {
        // Reward 1 per step, γ = 1, cut at T = 10: G_t = 10·(1 − t/T), linear in the features,
        // so V fits it and δ_t = 1 + V(t+1) − V(t) = 0 (bootstrapping V(T) = 0 at the cut).
        let horizon = 10;
        let trajectories = 4;
        let n = horizon * trajectories;
        let mut rng = Rng::new(3);
        let obs: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let b = Batch {
            obs_dim: 1,
            act_dim: 1,
            horizon,
            gamma: 1.0,
            next_obs: obs.clone(),
            obs,
            actions: vec![0.0; n],
            rewards: vec![1.0; n],
            timesteps: (0..n).map(|i| i % horizon).collect(),
            terminal: vec![false; n],
            traj_starts: (0..=trajectories).map(|i| i * horizon).collect(),
            returns: vec![10.0; trajectories],
        };
        let a = gae(&b, 1.0, 0.97, Baseline::Linear);
        assert!(a.iter().all(|x| x.abs() < 1e-3), "{a:?}");
        let raw = gae(&b, 1.0, 0.97, Baseline::None);
        assert!(
            raw[0] > 5.0,
            "without a baseline the advantages are the returns: {raw:?}"
        );
    }

    #[test]
    fn horizon_cut_bootstraps_and_terminal_does_not() {
        let p = policy(&[], 1, 4);
        let mut rng = Rng::new(5);
        let mut b = elikoeidis_batch(&p, 3, 6, &mut rng);
        for (i, o) in b.next_obs.iter_mut().enumerate() {
            *o = 0.1 * i as f64; // states that differ, so V(next) is not a constant
        }
        let w = fit_linear_baseline(&b, b.gamma).unwrap();
        let last = b.len() - 1;
        let mut phi = Vec::new();
        features_into(
            b.next_obs_row(last),
            b.timesteps[last] + 1,
            b.horizon,
            &mut phi,
        );
        let v_next = dot(&w, &phi);
        assert!(v_next.abs() > 1e-3);
        let cut = gae(&b, b.gamma, 0.9, Baseline::Linear);
        b.terminal[last] = true;
        let term = gae(&b, b.gamma, 0.9, Baseline::Linear);
        assert!((cut[last] - term[last] - b.gamma * v_next).abs() < 1e-9);
    }

    #[test]
    fn surrogate_gradient_matches_central_differences() {
        for (c, hidden) in [&[][..], &[16][..], &[8, 8, 8][..]].iter().enumerate() {
            let mut rng = Rng::new(10 + c as u64);
            let p0 = policy(hidden, 3, 20 + c as u64);
            // Well-scaled random parameters, so the test is not only about the small output layer.
            let theta: Vec<f64> = (0..p0.num_params()).map(|_| 0.4 * rng.normal()).collect();
            let p = p0.with_params(theta).unwrap();
            let b = regression_batch(&p, 300, 30 + c as u64);
            let adv = normalise(&gae(&b, b.gamma, 0.97, Baseline::None));
            let n = b.len();
            let lp_old = log_probs(&b.actions, &p.means(&b.obs), p.log_std(), n);
            let l = |q: &Policy| {
                surrogate(
                    &log_probs(&b.actions, &q.means(&b.obs), q.log_std(), n),
                    &lp_old,
                    &adv,
                )
            };
            let g = p.forward_cache(&b.obs).grad_log_prob(&b.actions, &adv);
            let h = 1e-5;
            let mut err = 0.0f64;
            let mut scale = 0.0f64;
            for k in 0..p.num_params() {
                let mut up = p.params().to_vec();
                up[k] += h;
                let mut down = p.params().to_vec();
                down[k] -= h;
                let fd =
                    (l(&p.with_params(up).unwrap()) - l(&p.with_params(down).unwrap())) / (2.0 * h);
                err = err.max((fd - g[k]).abs());
                scale = scale.max(fd.abs());
            }
            assert!(
                err / scale < 1e-6,
                "{hidden:?}: relative error {}",
                err / scale
            );
        }
    }

    #[test]
    fn kl_after_accepted_step_is_within_lambda() {
        for hidden in [&[][..], &[16][..], &[8, 8, 8][..]] {
            for lambda in [1e-3, 0.05, 1.0] {
                for algorithm in [Algorithm::Trpo, Algorithm::Xtrpo] {
                    let p = policy(hidden, 3, 40);
                    let b = regression_batch(&p, 500, 41);
                    let (q, report) = step(&p, &b, lambda, &config(algorithm, Baseline::Linear));
                    assert!(
                        report.accepted,
                        "{hidden:?} λ={lambda} {algorithm:?}: {report:?}"
                    );
                    // Recomputed independently of the line search's own numbers.
                    let kl = p.mean_kl(&q, &b.obs);
                    assert!(kl <= lambda && kl > 0.0, "KL {kl} vs λ {lambda}");
                    assert!((kl - report.kl).abs() <= 1e-12 * lambda.max(kl));
                    if algorithm == Algorithm::Trpo {
                        assert!(report.surrogate_change > 0.0);
                    }
                }
            }
        }
    }

    /// `fisher_subsample = k` computes the Fisher-vector products on rows 0, k, 2k, … only:
    /// on a batch whose every sample appears k times in a row, that subsample holds each
    /// distinct sample once, so F (a mean over samples) and hence the step are those of the
    /// exact product, up to rounding; on an ordinary batch the step differs, and the line
    /// search (on every sample) still keeps the KL within λ.
    #[test]
    fn a_fisher_subsample_is_every_kth_sample() {
        let k = 5;
        let p = policy(&[8], 3, 50);
        let base = regression_batch(&p, 120, 51);
        let rep = |v: &[f64], w: usize| -> Vec<f64> {
            v.chunks_exact(w)
                .flat_map(|row| std::iter::repeat_n(row, k).flatten().copied())
                .collect()
        };
        let n = base.len() * k;
        let repeated = Batch {
            obs: rep(&base.obs, 3),
            next_obs: rep(&base.next_obs, 3),
            actions: rep(&base.actions, 1),
            rewards: rep(&base.rewards, 1),
            returns: rep(&base.returns, 1),
            timesteps: vec![0; n],
            terminal: vec![true; n],
            traj_starts: (0..=n).collect(),
            ..base.clone()
        };
        let v: Vec<f64> = (0..p.params().len())
            .map(|i| (i as f64 * 0.37).sin())
            .collect();
        let f_rep = p.fisher_vector_product(&repeated.obs, &v);
        let f_sub = p.fisher_vector_product(&every_kth_row(&repeated.obs, 3, k), &v);
        let f_base = p.fisher_vector_product(&base.obs, &v);
        assert_eq!(f_sub, f_base, "the subsample is the base batch");
        let fs = f_rep.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (x, y) in f_rep.iter().zip(&f_sub) {
            assert!((x - y).abs() <= 1e-13 * fs, "{x} vs {y}");
        }
        // The spec's damping 0.1 keeps (F + δI) well conditioned, so the conjugate gradient
        // does not amplify the rounding of the two F's (with δ = 1e-3 it does, to 1e-4).
        let exact = TrpoConfig {
            cg_damping: 0.1,
            ..config(Algorithm::Xtrpo, Baseline::None)
        };
        let sub = TrpoConfig {
            fisher_subsample: k,
            ..exact.clone()
        };
        let lambda = 0.05;
        let (a, ra) = step(&p, &repeated, lambda, &exact);
        let (b, rb) = step(&p, &repeated, lambda, &sub);
        assert!(ra.accepted && rb.accepted, "{ra:?} {rb:?}");
        let scale = a.params().iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (x, y) in a.params().iter().zip(b.params()) {
            assert!((x - y).abs() <= 1e-9 * scale, "{x} vs {y}");
        }
        // An ordinary batch: another step, within the trust region all the same.
        let (c, rc) = step(&p, &base, lambda, &exact);
        let (d, rd) = step(&p, &base, lambda, &sub);
        assert!(rc.accepted && rd.accepted);
        assert_ne!(c.params(), d.params());
        let kl = p.mean_kl(&d, &base.obs);
        assert!(kl <= lambda && kl > 0.0, "KL {kl} vs λ {lambda}");
        // k larger than the batch: the first sample alone, still a finite step.
        let one = TrpoConfig {
            fisher_subsample: 1000,
            ..exact
        };
        let (_, r1) = step(&p, &base, lambda, &one);
        assert!(!r1.non_finite, "{r1:?}");
    }

    /// Four samples at z = 1 rewarded, one at z = 3 punished, three at z = 0 punished: the
    /// gradient pushes the mean up, but the full mean step (δ ≈ 0.95σ for λ = 0.45) makes the
    /// z = 3 sample's ratio e^{3δ−δ²/2} dominate and the surrogate fall; half of it improves.
    fn overshooting_batch() -> Batch {
        bandit_batch(
            &[1.0, 1.0, 1.0, 1.0, 3.0, 0.0, 0.0, 0.0],
            &[1.0, 1.0, 1.0, 1.0, -1.0, -2.3, -2.3, -2.3],
        )
    }

    #[test]
    fn xtrpo_keeps_a_full_step_that_trpo_shrinks() {
        let p = policy(&[], 1, 50);
        let b = overshooting_batch();
        let lambda = 0.45;
        let (x_pol, x_rep) = step(&p, &b, lambda, &config(Algorithm::Xtrpo, Baseline::None));
        let (t_pol, t_rep) = step(&p, &b, lambda, &config(Algorithm::Trpo, Baseline::None));
        // xTRPO takes the full step although the surrogate predicts a loss (§3.1) …
        assert!(x_rep.accepted && x_rep.halvings == 0, "{x_rep:?}");
        assert!(x_rep.surrogate_change < 0.0, "{x_rep:?}");
        // … TRPO halves until the surrogate improves.
        assert!(t_rep.accepted && t_rep.halvings >= 1, "{t_rep:?}");
        assert!(t_rep.surrogate_change > 0.0, "{t_rep:?}");
        assert_ne!(x_pol, t_pol);
        // Same direction, TRPO's a 2^-halvings fraction of xTRPO's.
        let frac = libm::pow(0.5, t_rep.halvings as f64);
        for ((x, t), p0) in x_pol.params().iter().zip(t_pol.params()).zip(p.params()) {
            assert!(((t - p0) - frac * (x - p0)).abs() < 1e-12);
        }
    }

    #[test]
    fn trpo_keeps_the_policy_when_no_halving_improves() {
        // With one halving allowed TRPO only tries 1 and ½ of the step; make both lose by
        // asking for λ so large that even half overshoots.
        let p = policy(&[], 1, 50);
        let b = overshooting_batch();
        let mut cfg = config(Algorithm::Trpo, Baseline::None);
        cfg.line_search_steps = 1;
        let (q, report) = step(&p, &b, 8.0, &cfg);
        assert!(!report.accepted && !report.non_finite, "{report:?}");
        assert_eq!(q, p);
        cfg.algorithm = Algorithm::Xtrpo;
        let (_, report) = step(&p, &b, 8.0, &cfg);
        assert!(
            report.accepted && report.surrogate_change < 0.0,
            "{report:?}"
        );
    }

    /// Ten λ = 10 steps, each on a fresh batch of the current policy; returns the last policy.
    fn lambda_ten_session(
        algorithm: Algorithm,
        baseline: Baseline,
        hidden: &[usize],
        reward: impl Fn(f64) -> f64 + Copy,
    ) -> Policy {
        let mut p = Policy::init(&arch(hidden), &[1.0], 1, &[1.0], &[1.0], &mut Rng::new(60));
        let mut rng = Rng::new(61);
        let cfg = config(algorithm, baseline);
        for t in 0..10 {
            let b = one_state_batch(&p, 8, 10, &mut rng, reward);
            let (q, report) = step(&p, &b, 10.0, &cfg);
            assert!(!report.non_finite, "{algorithm:?} step {t}: {report:?}");
            assert!(report.kl.is_finite() && report.surrogate_change.is_finite());
            assert!(q.params().iter().all(|x| x.is_finite()), "step {t}");
            p = q;
        }
        p
    }

    #[test]
    fn session_at_lambda_ten_stays_finite() {
        // λ = 10 is in the paper's range for Elikoeidis (§5): ten steps never go non-finite.
        let elikoeidis = |a: f64| elikoeidis_mean(a.clamp(0.0, 10.0));
        for (algorithm, baseline, hidden) in [
            (Algorithm::Xtrpo, Baseline::Linear, &[][..]),
            (Algorithm::Xtrpo, Baseline::None, &[16][..]),
            (Algorithm::Trpo, Baseline::Linear, &[16][..]),
        ] {
            let p = lambda_ten_session(algorithm, baseline, hidden, elikoeidis);
            assert!(
                p.means(&[0.0])[0] > 5.0,
                "the mean did not climb: {:?}",
                p.params()
            );
        }
    }

    #[test]
    fn exploding_std_at_lambda_ten_stays_finite() {
        // A reward for spread (|a|) makes every step raise log σ by ≈ √λ: σ passes 1e11
        // within ten steps, as seen on Elikoeidis with large λ. Log space keeps it finite.
        for hidden in [&[][..], &[16][..]] {
            let p = lambda_ten_session(Algorithm::Xtrpo, Baseline::Linear, hidden, f64::abs);
            assert!(
                p.log_std()[0] > libm::log(1e11),
                "log σ = {}",
                p.log_std()[0]
            );
        }
    }

    #[test]
    fn non_finite_batch_is_rejected_without_touching_the_policy() {
        let p = policy(&[16], 3, 70);
        let clean = regression_batch(&p, 100, 71);
        let cfg = config(Algorithm::Xtrpo, Baseline::Linear);
        let mut corrupt: Vec<Batch> = Vec::new();
        for value in [f64::NAN, f64::INFINITY] {
            let mut b = clean.clone();
            b.rewards[7] = value;
            corrupt.push(b);
            let mut b = clean.clone();
            b.obs[5] = value;
            corrupt.push(b);
            let mut b = clean.clone();
            b.actions[3] = value;
            corrupt.push(b);
            let mut b = clean.clone();
            b.next_obs[2] = value; // the baseline bootstraps only at a cut: make it one
            b.terminal[0] = false;
            corrupt.push(b);
        }
        for b in &corrupt {
            let (q, report) = step(&p, b, 0.01, &cfg);
            assert!(report.non_finite && !report.accepted, "{report:?}");
            assert_eq!(q, p);
        }
        let (q, report) = step(&p, &clean, f64::NAN, &cfg);
        assert!(report.non_finite && q == p);
        let (q, report) = step(&p, &clean, f64::INFINITY, &cfg);
        assert!(report.non_finite && q == p);
    }

    #[test]
    fn malformed_batches_are_rejected_without_panic() {
        let p = policy(&[4], 3, 80);
        let cfg = config(Algorithm::Xtrpo, Baseline::Linear);
        let clean = regression_batch(&p, 20, 81);
        let mut short = clean.clone();
        short.actions.pop();
        let mut wrong_dim = clean.clone();
        wrong_dim.obs_dim = 2;
        let mut bad_starts = clean.clone();
        bad_starts.traj_starts = vec![0, 30];
        for b in [Batch::default(), short, wrong_dim, bad_starts] {
            let (q, report) = step(&p, &b, 0.01, &cfg);
            assert!(!report.accepted && report.rejection.is_some());
            assert_eq!(q, p);
        }
    }

    #[test]
    fn step_is_bit_identical_across_thread_counts() {
        let p = policy(&[16, 16], 3, 90);
        let b = regression_batch(&p, 1500, 91);
        let cfg = config(Algorithm::Xtrpo, Baseline::Linear);
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| step(&p, &b, 0.02, &cfg))
        };
        let (q1, r1) = run(1);
        let (q3, r3) = run(3);
        assert!(r1.accepted);
        assert_eq!(r1, r3);
        let bits = |q: &Policy| q.params().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&q1), bits(&q3));
    }

    #[test]
    fn conjugate_gradient_solves_the_damped_fisher_system() {
        let p = policy(&[5], 3, 100);
        let b = regression_batch(&p, 200, 101);
        let cache = p.forward_cache(&b.obs);
        let adv = normalise(&gae(&b, b.gamma, 0.97, Baseline::None));
        let g = cache.grad_log_prob(&b.actions, &adv);
        let mut cfg = config(Algorithm::Xtrpo, Baseline::None);
        cfg.cg_iterations = 3 * p.num_params();
        cfg.cg_tolerance = 1e-24;
        let x = conjugate_gradient(&cache, &g, &cfg);
        let fx = cache.fisher_vector_product(&x);
        let residual: f64 = (0..g.len())
            .map(|k| {
                let e = fx[k] + cfg.cg_damping * x[k] - g[k];
                e * e
            })
            .sum::<f64>()
            .sqrt();
        assert!(residual < 1e-8 * dot(&g, &g).sqrt(), "residual {residual}");
    }

    #[test]
    fn conjugate_gradient_stops_cleanly_at_exact_convergence() {
        // One state 0: the weight has neither gradient nor curvature; with zero damping and
        // zero tolerance CG converges exactly and must not divide 0 by 0.
        let p = policy(&[], 1, 110);
        let b = bandit_batch(&[0.5, -1.0, 2.0, 0.1], &[1.0, 0.0, 3.0, -1.0]);
        let mut cfg = config(Algorithm::Xtrpo, Baseline::None);
        cfg.cg_damping = 0.0;
        cfg.cg_tolerance = 0.0;
        cfg.cg_iterations = 50;
        let (q, report) = step(&p, &b, 0.01, &cfg);
        assert!(report.accepted && !report.non_finite, "{report:?}");
        assert!(q.params().iter().all(|x| x.is_finite()));
    }
}
