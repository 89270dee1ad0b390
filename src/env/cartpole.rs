//! Cartpole with a continuous force (the gym `CartPole-v1` equations, after Barto, Sutton and
//! Anderson 1983 and Florian 2007's corrected dynamics; the paper cites Penner 2002).
//!
//! State (x, ẋ, θ, θ̇), each reset ~ U(−0.05, 0.05). The action is clipped to [−1, 1] and scaled
//! to the force F = force_mag·a. One explicit Euler step of Δt = 0.02 s with the *old*
//! velocities. Reward +1 per step, including the one that fails; the episode ends when
//! |x| > 2.4 or |θ| > 12°.

use super::params::{self, Param, NON_NEGATIVE, POSITIVE};
use crate::rng::Rng;

/// The task parameters, in the fixed order of [`Cartpole::values`]. Defaults of gym's
/// CartPole: pole mass 0.1 kg, pole half-length 0.5 m, cart mass 1 kg, force magnitude 10 N.
pub const PARAMS: [Param; 4] = [
    Param {
        name: "pole_mass",
        default: 0.1,
        allowed: POSITIVE,
        why: "a mass",
    },
    Param {
        name: "pole_length",
        default: 0.5,
        allowed: POSITIVE,
        why: "a length",
    },
    Param {
        name: "cart_mass",
        default: 1.0,
        allowed: POSITIVE,
        why: "a mass",
    },
    Param {
        name: "force_mag",
        default: 10.0,
        allowed: NON_NEGATIVE,
        why: "the force is force_mag times the action",
    },
];

/// Task parameter names, in the fixed order of [`Cartpole::values`].
pub const PARAM_NAMES: [&str; 4] = params::names(&PARAMS);

/// Default of each parameter, aligned with [`PARAM_NAMES`].
pub const DEFAULTS: [f64; 4] = params::defaults(&PARAMS);

/// gym CartPole: gravity 9.8 m/s².
pub const GRAVITY: f64 = 9.8;
/// gym CartPole: integration step 0.02 s.
pub const TAU: f64 = 0.02;
/// gym CartPole: the episode fails when |x| exceeds 2.4 m…
pub const X_THRESHOLD: f64 = 2.4;
/// …or |θ| exceeds 12° (written as gym writes it).
pub const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
/// Reset: each state component ~ U(−RESET_RANGE, RESET_RANGE).
pub const RESET_RANGE: f64 = 0.05;

/// One Cartpole task.
#[derive(Clone, Debug, PartialEq)]
pub struct Cartpole {
    /// Pole mass m (kg).
    pub pole_mass: f64,
    /// Pole half-length ℓ (m).
    pub pole_length: f64,
    /// Cart mass M (kg).
    pub cart_mass: f64,
    /// Force for a full action |a| = 1 (N).
    pub force_mag: f64,
}

impl Cartpole {
    /// The task from values in [`PARAM_NAMES`] order, each checked against [`PARAMS`].
    pub fn from_values(v: &[f64]) -> Result<Self, String> {
        params::check_all("cartpole", &PARAMS, v)?;
        Ok(Cartpole {
            pole_mass: v[0],
            pole_length: v[1],
            cart_mass: v[2],
            force_mag: v[3],
        })
    }

    /// The values in [`PARAM_NAMES`] order.
    pub fn values(&self) -> Vec<f64> {
        vec![
            self.pole_mass,
            self.pole_length,
            self.cart_mass,
            self.force_mag,
        ]
    }

    /// Each component ~ U(−0.05, 0.05), drawn in the order x, ẋ, θ, θ̇.
    pub fn reset(&self, rng: &mut Rng, state: &mut [f64]) {
        for s in state.iter_mut().take(4) {
            *s = rng.uniform(-RESET_RANGE, RESET_RANGE);
        }
    }

    /// The accelerations (ẍ, θ̈) under force `force` in `state`.
    pub fn accelerations(&self, state: &[f64], force: f64) -> (f64, f64) {
        let theta = state[2];
        let theta_dot = state[3];
        let (m, l) = (self.pole_mass, self.pole_length);
        let total_mass = m + self.cart_mass;
        let pole_mass_length = m * l;
        let (sin_theta, cos_theta) = (libm::sin(theta), libm::cos(theta));
        let temp = (force + pole_mass_length * theta_dot * theta_dot * sin_theta) / total_mass;
        let theta_acc = (GRAVITY * sin_theta - cos_theta * temp)
            / (l * (4.0 / 3.0 - m * cos_theta * cos_theta / total_mass));
        let x_acc = temp - pole_mass_length * theta_acc * cos_theta / total_mass;
        (x_acc, theta_acc)
    }

    /// One Euler step with an applied (clipped) action in [−1, 1]: writes the next state and
    /// returns (reward, episode ended).
    pub fn step(&self, state: &[f64], applied: f64, next: &mut [f64]) -> (f64, bool) {
        let force = self.force_mag * applied;
        let (x_acc, theta_acc) = self.accelerations(state, force);
        let (x, x_dot, theta, theta_dot) = (state[0], state[1], state[2], state[3]);
        next[0] = x + TAU * x_dot;
        next[1] = x_dot + TAU * x_acc;
        next[2] = theta + TAU * theta_dot;
        next[3] = theta_dot + TAU * theta_acc;
        // A NaN state fails the episode rather than running on silently.
        let within = next[0].abs() <= X_THRESHOLD && next[2].abs() <= THETA_THRESHOLD;
        (1.0, !within)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_step_matches_the_hand_computed_gym_update() {
        // Independent check (python3, math module, gym's formulas):
        //   s = (0.1, -0.2, 0.05, 0.3), F = 10·0.7 = 7, m = 0.1, l = 0.5, M = 1
        //   temp = (7 + 0.05·0.09·sin 0.05)/1.1
        //   θ̈ = (9.8 sin 0.05 − cos 0.05·temp)/(0.5(4/3 − 0.1 cos²0.05/1.1))
        //   ẍ = temp − 0.05·θ̈·cos 0.05/1.1
        // gives ẍ = 6.792452294444645, θ̈ = -9.44125145841649, so
        // s' = (0.096, -0.0641509541111071, 0.056, 0.11117497083167019).
        let task = Cartpole::from_values(&DEFAULTS).unwrap();
        let s = [0.1, -0.2, 0.05, 0.3];
        let (x_acc, theta_acc) = task.accelerations(&s, 7.0);
        assert!((x_acc - 6.792_452_294_444_645).abs() < 1e-12, "{x_acc}");
        assert!(
            (theta_acc + 9.441_251_458_416_49).abs() < 1e-12,
            "{theta_acc}"
        );
        let mut next = [0.0; 4];
        let (r, done) = task.step(&s, 0.7, &mut next);
        let expected = [
            0.096,
            -0.064_150_954_111_107_1,
            0.056,
            0.111_174_970_831_670_19,
        ];
        for (got, want) in next.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{next:?} vs {expected:?}");
        }
        assert_eq!((r, done), (1.0, false));
    }

    #[test]
    fn failing_step_still_pays_and_ends() {
        let task = Cartpole::from_values(&DEFAULTS).unwrap();
        let mut next = [0.0; 4];
        // x moves past 2.4 with the old velocity.
        let (r, done) = task.step(&[2.39, 1.0, 0.0, 0.0], 0.0, &mut next);
        assert_eq!((r, done), (1.0, true));
        // θ moves past 12° = 0.20944 rad.
        let (r, done) = task.step(&[0.0, 0.0, 0.209, 0.1], 0.0, &mut next);
        assert_eq!((r, done), (1.0, true));
    }

    #[test]
    fn pole_mass_and_length_change_the_angular_acceleration() {
        let s = [0.0, 0.1, 0.05, -0.2];
        let base = Cartpole::from_values(&DEFAULTS)
            .unwrap()
            .accelerations(&s, 3.0)
            .1;
        let heavy = Cartpole::from_values(&[0.15, 0.5, 1.0, 10.0]).unwrap();
        let long = Cartpole::from_values(&[0.1, 0.6, 1.0, 10.0]).unwrap();
        assert_ne!(heavy.accelerations(&s, 3.0).1, base);
        // A longer pole falls more slowly: |θ̈| shrinks roughly as 1/ℓ.
        assert!(long.accelerations(&s, 3.0).1.abs() < base.abs());
    }

    #[test]
    fn reset_stays_in_the_small_box() {
        let task = Cartpole::from_values(&DEFAULTS).unwrap();
        let mut rng = Rng::new(5);
        let mut s = [0.0; 4];
        for _ in 0..1000 {
            task.reset(&mut rng, &mut s);
            assert!(s.iter().all(|v| v.abs() <= RESET_RANGE));
        }
    }

    #[test]
    fn non_positive_masses_are_rejected() {
        for i in 0..3 {
            let mut v = DEFAULTS;
            v[i] = 0.0;
            let err = Cartpole::from_values(&v).unwrap_err();
            assert!(err.contains(PARAM_NAMES[i]), "{err}");
        }
    }
}
