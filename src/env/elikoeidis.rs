//! Elikoeidis (paper §5): a single-state bandit built to trouble TRPO with linear policies.
//!
//! The observation is the constant 0. The action a is clipped to [0, action_max] (the power
//! below is undefined for a < 0) and the reward is
//! r ~ N(c1·a·sin(a^(1+1/c2)) + c3·a, c4²), c4 read as the standard deviation. The episode
//! never terminates by itself: the rollout's horizon cuts it.

use super::params::{self, Bound, Interval, Param, ANY, NON_NEGATIVE, POSITIVE};
use crate::rng::Rng;

/// The task parameters, in the fixed order of [`Elikoeidis::values`]. Defaults: the paper's
/// single task c = [0.5, 3, 0.5, 1] (§5); action_max 10 (issue 3), which brackets the four
/// local maxima of the mean reward.
pub const PARAMS: [Param; 5] = [
    Param {
        name: "c1",
        default: 0.5,
        allowed: ANY,
        why: "",
    },
    Param {
        name: "c2",
        default: 3.0,
        // a^(1+1/c2) at a = 0 is undefined unless the exponent is positive: c2 = 0 has no
        // exponent and c2 in [-1, 0) gives a non-positive one.
        allowed: &[
            Interval {
                lo: Bound::Unbounded,
                hi: Bound::Open(-1.0),
            },
            Interval {
                lo: Bound::Open(0.0),
                hi: Bound::Unbounded,
            },
        ],
        why: "the exponent 1 + 1/c2 must be positive",
    },
    Param {
        name: "c3",
        default: 0.5,
        allowed: ANY,
        why: "",
    },
    Param {
        name: "c4",
        default: 1.0,
        allowed: NON_NEGATIVE,
        why: "the reward's standard deviation",
    },
    Param {
        name: "action_max",
        default: 10.0,
        allowed: POSITIVE,
        why: "the action range is [0, action_max]",
    },
];

/// Task parameter names, in the fixed order of [`Elikoeidis::values`].
pub const PARAM_NAMES: [&str; 5] = params::names(&PARAMS);

/// Default of each parameter, aligned with [`PARAM_NAMES`].
pub const DEFAULTS: [f64; 5] = params::defaults(&PARAMS);

/// One Elikoeidis task.
#[derive(Clone, Debug, PartialEq)]
pub struct Elikoeidis {
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    /// Reward noise standard deviation.
    pub c4: f64,
    /// Upper action bound (the lower one is 0).
    pub action_max: f64,
}

impl Elikoeidis {
    /// The task from values in [`PARAM_NAMES`] order, each checked against [`PARAMS`].
    pub fn from_values(v: &[f64]) -> Result<Self, String> {
        params::check_all("elikoeidis", &PARAMS, v)?;
        Ok(Elikoeidis {
            c1: v[0],
            c2: v[1],
            c3: v[2],
            c4: v[3],
            action_max: v[4],
        })
    }

    /// The values in [`PARAM_NAMES`] order.
    pub fn values(&self) -> Vec<f64> {
        vec![self.c1, self.c2, self.c3, self.c4, self.action_max]
    }

    /// The mean reward c1·a·sin(a^(1+1/c2)) + c3·a of an already clipped action.
    pub fn mean_reward(&self, a: f64) -> f64 {
        let exponent = 1.0 + 1.0 / self.c2;
        self.c1 * a * libm::sin(libm::pow(a, exponent)) + self.c3 * a
    }

    /// One pull with an applied (clipped) action: the reward, drawing one normal from `rng`.
    pub fn step(&self, applied: f64, rng: &mut Rng) -> f64 {
        self.mean_reward(applied) + self.c4 * rng.normal()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Golden-section search for a maximum of `f` on [lo, hi].
    fn golden_max(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
        let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
        while hi - lo > 1e-12 {
            let x1 = hi - inv_phi * (hi - lo);
            let x2 = lo + inv_phi * (hi - lo);
            if f(x1) < f(x2) {
                lo = x1;
            } else {
                hi = x2;
            }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn default_mean_reward_has_the_four_published_local_maxima() {
        let task = Elikoeidis::from_values(&DEFAULTS).unwrap();
        let f = |a: f64| task.mean_reward(a);
        // Interior local maxima on a fine grid, then refined by golden section.
        let h = 1e-3;
        let n = (10.0 / h) as usize;
        let mut maxima = Vec::new();
        for i in 1..n {
            let (a0, a1, a2) = ((i - 1) as f64 * h, i as f64 * h, (i + 1) as f64 * h);
            if f(a1) > f(a0) && f(a1) >= f(a2) {
                let a_star = golden_max(f, a0, a2);
                maxima.push((a_star, f(a_star)));
            }
        }
        // Issue 3: a ≈ 1.820, 4.775, 7.331, 9.632 with values 1.634, 4.733, 7.311, 9.619.
        let expected = [
            (1.820, 1.634),
            (4.775, 4.733),
            (7.331, 7.311),
            (9.632, 9.619),
        ];
        assert_eq!(maxima.len(), expected.len(), "maxima found: {maxima:?}");
        for ((a, v), (ea, ev)) in maxima.iter().zip(expected) {
            assert!((a - ea).abs() < 1e-3, "argmax {a} vs {ea}");
            assert!((v - ev).abs() < 1e-3, "max {v} vs {ev}");
        }
    }

    #[test]
    fn reward_noise_has_standard_deviation_c4() {
        let mut v = DEFAULTS;
        v[3] = 2.0;
        let task = Elikoeidis::from_values(&v).unwrap();
        let mut rng = Rng::new(7);
        let n = 100_000;
        let a = 3.0;
        let rs: Vec<f64> = (0..n).map(|_| task.step(a, &mut rng)).collect();
        let mean = rs.iter().sum::<f64>() / n as f64;
        let var = rs.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / (n - 1) as f64;
        assert!((mean - task.mean_reward(a)).abs() < 0.03, "mean {mean}");
        assert!((var.sqrt() - 2.0).abs() < 0.03, "std {}", var.sqrt());
    }

    #[test]
    fn task_parameters_change_the_mean_reward() {
        let base = Elikoeidis::from_values(&DEFAULTS).unwrap();
        let mut v = DEFAULTS;
        v[1] = 2.0; // c2
        let other = Elikoeidis::from_values(&v).unwrap();
        assert_ne!(base.mean_reward(4.0), other.mean_reward(4.0));
    }

    #[test]
    fn invalid_exponents_and_std_are_rejected() {
        for (i, bad) in [(1, 0.0), (1, -0.5), (3, -1.0), (4, 0.0)] {
            let mut v = DEFAULTS;
            v[i] = bad;
            let err = Elikoeidis::from_values(&v).unwrap_err();
            assert!(err.contains(PARAM_NAMES[i]), "{err}");
        }
    }
}
