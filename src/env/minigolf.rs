//! Minigolf (Tirinzoni, Salvini, Restelli 2019, "Transfer of samples in policy search via
//! multiple importance sampling"; ball physics after Penner 2002).
//!
//! The state is the distance s to the hole, s0 ~ U(0, 20). Each step the agent chooses the
//! club's angular speed a ∈ [1e-5, 5]; the ball leaves at u = a·L·(1+ε) with multiplicative
//! noise ε = noise_scale·z, z ~ N(0, 1) redrawn while |ε| > 1, and rolls with constant
//! deceleration d = (5/7)·f·g, so it travels u²/(2d). It stops short (reward −1, go on) when
//! u < v_min = √(2·d·s) = √((10/7)·f·g·s); it flies over the hole (reward −100, end) when
//! u > v_max = √((2h − r)²·g/(2r) + v_min²); otherwise it drops in (reward 0, end).
//!
//! The next state is always the formula's s' = s − u²/(2d), as in the reference code: > 0 when
//! the ball stops short, ≤ 0 (past the hole) on the two terminal outcomes.

use super::params::{self, Bound, Interval, Param, POSITIVE};
use crate::rng::Rng;

/// The task parameters, in the fixed order of [`Minigolf::values`]. Defaults: putter length
/// and friction at the midpoints of the task distribution U(0.7, 1.0) × U(0.065, 0.196)
/// (Tirinzoni et al. 2019); hole size 0.10 m and noise scale 0.3 from the same reference.
pub const PARAMS: [Param; 4] = [
    Param {
        name: "putter_length",
        default: 0.85,
        allowed: POSITIVE,
        why: "a length",
    },
    Param {
        name: "friction",
        default: 0.1305,
        allowed: POSITIVE,
        why: "it divides the ball's travel",
    },
    Param {
        name: "hole_size",
        default: 0.10,
        allowed: &[Interval {
            lo: Bound::Open(BALL_RADIUS),
            hi: Bound::Unbounded,
        }],
        why: "it must exceed the ball's radius",
    },
    Param {
        name: "noise_scale",
        default: 0.3,
        allowed: &[Interval {
            lo: Bound::Closed(0.0),
            hi: Bound::Closed(MAX_NOISE_SCALE),
        }],
        why: "beyond it the draw of |ε| ≤ 1 rarely succeeds",
    },
];

/// Task parameter names, in the fixed order of [`Minigolf::values`].
pub const PARAM_NAMES: [&str; 4] = params::names(&PARAMS);

/// Default of each parameter, aligned with [`PARAM_NAMES`].
pub const DEFAULTS: [f64; 4] = params::defaults(&PARAMS);

/// Tirinzoni et al. 2019 minigolf: ball radius 0.02135 m.
pub const BALL_RADIUS: f64 = 0.02135;
/// Gravity used by the reference implementation (m/s²).
pub const GRAVITY: f64 = 9.81;
/// Action bounds of the reference implementation: the club's angular speed.
pub const ACTION_MIN: f64 = 1e-5;
pub const ACTION_MAX: f64 = 5.0;
/// Initial distance s0 ~ U(0, MAX_DISTANCE).
pub const MAX_DISTANCE: f64 = 20.0;
/// Largest accepted noise scale: the rejection loop for |ε| ≤ 1 accepts with probability
/// P(|z| ≤ 1/noise_scale) ≈ 0.08 at 10, so a step never spins for long.
pub const MAX_NOISE_SCALE: f64 = 10.0;

/// Reward when the ball stops short of the hole.
pub const REWARD_SHORT: f64 = -1.0;
/// Reward when the ball flies over the hole (episode ends).
pub const REWARD_OVERSHOOT: f64 = -100.0;
/// Reward when the ball drops in (episode ends).
pub const REWARD_HOLE: f64 = 0.0;

/// One Minigolf task.
#[derive(Clone, Debug, PartialEq)]
pub struct Minigolf {
    /// Putter length L (m).
    pub putter_length: f64,
    /// Rolling friction coefficient f.
    pub friction: f64,
    /// Hole size h (m).
    pub hole_size: f64,
    /// Scale of the multiplicative speed noise ε.
    pub noise_scale: f64,
}

impl Minigolf {
    /// The task from values in [`PARAM_NAMES`] order, each checked against [`PARAMS`].
    pub fn from_values(v: &[f64]) -> Result<Self, String> {
        params::check_all("minigolf", &PARAMS, v)?;
        Ok(Minigolf {
            putter_length: v[0],
            friction: v[1],
            hole_size: v[2],
            noise_scale: v[3],
        })
    }

    /// The values in [`PARAM_NAMES`] order.
    pub fn values(&self) -> Vec<f64> {
        vec![
            self.putter_length,
            self.friction,
            self.hole_size,
            self.noise_scale,
        ]
    }

    /// s0 ~ U(0, 20).
    pub fn reset(&self, rng: &mut Rng) -> f64 {
        rng.uniform(0.0, MAX_DISTANCE)
    }

    /// ε = noise_scale·z with z ~ N(0, 1), redrawn while |ε| > 1 (so 1 + ε ≥ 0).
    pub fn draw_noise(&self, rng: &mut Rng) -> f64 {
        loop {
            let eps = self.noise_scale * rng.normal();
            if eps.abs() <= 1.0 {
                return eps;
            }
        }
    }

    /// The deterministic part of a step: from distance `s`, applied (clipped) action `a` and
    /// noise `eps`, the (next distance, reward, episode ended).
    pub fn step_with_noise(&self, s: f64, a: f64, eps: f64) -> (f64, f64, bool) {
        let u = a * self.putter_length * (1.0 + eps);
        let deceleration = (5.0 / 7.0) * self.friction * GRAVITY;
        let v_min = (10.0 / 7.0 * self.friction * GRAVITY * s).sqrt();
        let lip = 2.0 * self.hole_size - BALL_RADIUS;
        let v_max = (lip * lip * GRAVITY / (2.0 * BALL_RADIUS) + v_min * v_min).sqrt();
        let s_next = s - u * u / (2.0 * deceleration);
        if u < v_min {
            (s_next, REWARD_SHORT, false)
        } else if u > v_max {
            (s_next, REWARD_OVERSHOOT, true)
        } else {
            (s_next, REWARD_HOLE, true)
        }
    }

    /// One step with an applied (clipped) action, drawing the noise from `rng`.
    pub fn step(&self, s: f64, a: f64, rng: &mut Rng) -> (f64, f64, bool) {
        let eps = self.draw_noise(rng);
        self.step_with_noise(s, a, eps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task() -> Minigolf {
        // Tirinzoni's reference task: L = 1, f = 0.131, h = 0.10.
        Minigolf::from_values(&[1.0, 0.131, 0.10, 0.3]).unwrap()
    }

    // Hand values for s = 5, L = 1, f = 0.131, h = 0.10, r = 0.02135, g = 9.81
    // (python3: d = 5/7*0.131*9.81; vmin = sqrt(10/7*0.131*9.81*5);
    //  vmax = sqrt((0.2-0.02135)**2*9.81/(2*0.02135) + vmin**2)):
    //   d = 0.9179357142857144, v_min = 3.0297453924145414, v_max = 4.063468277618078,
    //   and v_max = 5.197873977035952 for h = 0.15.
    const D: f64 = 0.917_935_714_285_714_4;

    #[test]
    fn ball_stops_short_with_reward_minus_one_and_goes_on() {
        // u = 2·1·(1 + 0.1) = 2.2 < v_min; s' = 5 − 2.2²/(2d) = 2.3636498042969083 (python3)
        let (s1, r, done) = task().step_with_noise(5.0, 2.0, 0.1);
        assert_eq!((r, done), (-1.0, false));
        assert!((s1 - (5.0 - 2.2 * 2.2 / (2.0 * D))).abs() < 1e-12);
        assert!((s1 - 2.363_649_804_296_908).abs() < 1e-9, "{s1}");
    }

    #[test]
    fn ball_in_the_hole_gives_zero_and_ends() {
        // u = 3.5·1·(1 + 0) = 3.5 ∈ [v_min, v_max] = [3.0297, 4.0635].
        let (s1, r, done) = task().step_with_noise(5.0, 3.5, 0.0);
        assert_eq!((r, done), (0.0, true));
        assert!((s1 - (5.0 - 3.5 * 3.5 / (2.0 * D))).abs() < 1e-12);
        assert!(s1 <= 0.0);
    }

    #[test]
    fn overshoot_gives_minus_one_hundred_and_ends() {
        // u = 4.2·1·(1 + 0.05) = 4.41 > v_max = 4.0635.
        let (s1, r, done) = task().step_with_noise(5.0, 4.2, 0.05);
        assert_eq!((r, done), (-100.0, true));
        assert!(s1 < 0.0);
    }

    #[test]
    fn friction_and_putter_length_change_the_travel() {
        let base = task().step_with_noise(10.0, 1.5, 0.2).0;
        let mut v = task().values();
        v[1] = 0.07;
        let slick = Minigolf::from_values(&v)
            .unwrap()
            .step_with_noise(10.0, 1.5, 0.2)
            .0;
        assert!(
            slick < base,
            "less friction rolls further: {slick} vs {base}"
        );
        let mut v = task().values();
        v[0] = 0.7;
        let short = Minigolf::from_values(&v)
            .unwrap()
            .step_with_noise(10.0, 1.5, 0.2)
            .0;
        assert!(
            short > base,
            "a shorter putter hits softer: {short} vs {base}"
        );
    }

    #[test]
    fn hole_size_widens_the_window_of_success() {
        // u = 4.41 overshoots the 0.10 hole from s = 5 but drops into a 0.15 one
        // (v_max = 5.1979 for h = 0.15).
        let mut v = task().values();
        v[2] = 0.15;
        let wide = Minigolf::from_values(&v).unwrap();
        assert_eq!(task().step_with_noise(5.0, 4.2, 0.05).1, -100.0);
        assert_eq!(wide.step_with_noise(5.0, 4.2, 0.05).1, 0.0);
    }

    #[test]
    fn noise_is_truncated_to_unit_magnitude() {
        let mut v = task().values();
        v[3] = 2.0;
        let noisy = Minigolf::from_values(&v).unwrap();
        let mut rng = Rng::new(3);
        for _ in 0..10_000 {
            assert!(noisy.draw_noise(&mut rng).abs() <= 1.0);
        }
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        for (i, bad) in [(0, 0.0), (1, -0.1), (2, 0.01), (3, -0.1), (3, 11.0)] {
            let mut v = task().values();
            v[i] = bad;
            let err = Minigolf::from_values(&v).unwrap_err();
            assert!(err.contains(PARAM_NAMES[i]), "{err}");
        }
    }
}
