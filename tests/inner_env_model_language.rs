//! What the model language promises beyond the paper's three: observations as expressions of
//! the state, several action components with bounds that depend on the task, state variables
//! the step leaves unchanged, draws in the documented order, NaN and infinities carried into
//! the state and reward without a panic, and task parameters checked as the built-in ones.

use std::sync::Arc;

use trmeta::env::model::Model;
use trmeta::env::{Env, EnvDef};
use trmeta::rng::Rng;

/// A small pendulum-like model with two action components and an observation of the angle.
const PENDULUM: &str = r#"
name = "pendulum"
horizon = 100
gamma = 0.99
constants = ["dt = 0.05", "g = 9.81"]

[[param]]
name = "mass"
default = 1.0
allowed = ["> 0"]
why = "a mass"

[[param]]
name = "max_torque"
default = 2.0
allowed = ["(0, 10]"]

[[state]]
name = "theta"
init = "uniform(-pi, pi)"

[[state]]
name = "omega"
init = "0.5 * normal()"

[[state]]
name = "steps"
init = "0"

[[observation]]
name = "cos_theta"
value = "cos(theta)"
scale = 1

[[observation]]
name = "sin_theta"
value = "sin(theta)"
scale = 1

[[observation]]
name = "omega_obs"
value = "omega"
scale = 8

[action]
dim = 2
names = ["torque", "brake"]
low = ["-max_torque", 0]
high = ["max_torque", 1]

[step]
assign = [
  "alpha = (torque - brake * omega) / mass - g * sin(theta)",
  "omega' = clamp(omega + dt * alpha, -8, 8)",
  "theta' = theta + dt * omega'",
]
reward = "-(theta ^ 2 + 0.1 * omega ^ 2 + 0.001 * torque ^ 2)"
done = "false"
"#;

fn pendulum() -> Arc<Model> {
    Arc::new(Model::compile(PENDULUM).unwrap_or_else(|e| panic!("{e:?}")))
}

#[test]
fn observations_actions_and_unchanged_state_follow_the_declarations() {
    let def = EnvDef::Model(pendulum());
    assert_eq!((def.obs_dim(), def.act_dim()), (3, 2));
    let env = Env::of(&def, &[("max_torque", 3.0)]).unwrap();
    assert_eq!(env.state_dim(), 3);
    assert_eq!(env.obs_names(), ["cos_theta", "sin_theta", "omega_obs"]);
    assert_eq!(env.obs_scale(), [1.0, 1.0, 8.0]);
    assert_eq!(env.action_bounds(), [(-3.0, 3.0), (0.0, 1.0)]);
    assert_eq!(env.clip_action(&[9.0, f64::NAN]), [3.0, 0.0]);

    // Reset: θ ~ U(−π, π) then ω = 0.5·N(0, 1), in declaration order, from the task's stream.
    let mut rng = Rng::new(5);
    let s = env.reset(&mut rng);
    let mut by_hand = Rng::new(5);
    let theta = by_hand.uniform(-std::f64::consts::PI, std::f64::consts::PI);
    let omega = 0.5 * by_hand.normal();
    assert_eq!(s, [theta, omega, 0.0]);

    let mut obs = [0.0; 3];
    env.observe_into(&s, &mut obs);
    assert_eq!(obs, [libm::cos(theta), libm::sin(theta), omega]);

    let (next, reward, done) = env.step(&s, &[1.0, 0.5], &mut rng);
    let alpha = (1.0 - 0.5 * omega) / 1.0 - 9.81 * libm::sin(theta);
    let omega1 = (omega + 0.05 * alpha).clamp(-8.0, 8.0);
    assert_eq!(
        next,
        [theta + 0.05 * omega1, omega1, 0.0],
        "steps is unchanged"
    );
    let r = -(libm::pow(theta, 2.0) + 0.1 * libm::pow(omega, 2.0) + 0.001 * libm::pow(1.0, 2.0));
    assert_eq!((reward.to_bits(), done), (r.to_bits(), false));
}

#[test]
fn a_model_environment_rolls_out_its_observations_not_its_state() {
    let def = EnvDef::Model(pendulum());
    let env = Env::of(&def, &[]).unwrap();
    let policy = trmeta::policy::Policy::init(
        &trmeta::policy::Architecture {
            hidden: vec![],
            activation: trmeta::policy::Activation::Tanh,
        },
        &env.obs_scale(),
        2,
        &[0.0, 0.5],
        &[1.0, 0.2],
        &mut Rng::new(1),
    );
    let batch = trmeta::rollout::rollout(&env, &policy, 4, 10, 0.99, &mut Rng::new(2));
    assert_eq!(batch.obs_dim, 3);
    assert_eq!(batch.len(), 40);
    for row in batch.obs.chunks(3) {
        let unit = row[0] * row[0] + row[1] * row[1];
        assert!((unit - 1.0).abs() < 1e-12, "cos² + sin² = 1: {row:?}");
    }
}

#[test]
fn nan_and_infinities_flow_into_state_and_reward_without_a_panic() {
    let env = Env::of(&EnvDef::Model(pendulum()), &[]).unwrap();
    let mut rng = Rng::new(3);
    for s in [
        [f64::NAN, 0.0, 0.0],
        [f64::INFINITY, f64::NEG_INFINITY, 0.0],
    ] {
        let (next, reward, _) = env.step(&s, &[f64::NAN, f64::INFINITY], &mut rng);
        assert!(!reward.is_finite(), "{reward}");
        assert!(next.iter().any(|v| !v.is_finite()), "{next:?}");
    }
}

#[test]
fn task_parameters_are_checked_as_the_built_in_ones_are() {
    let def = EnvDef::Model(pendulum());
    for (given, needle) in [
        (&[("mass", 0.0)][..], "mass"),
        (&[("max_torque", 11.0)][..], "max_torque"),
        (&[("length", 1.0)][..], "unknown task parameter 'length'"),
        (&[("mass", f64::NAN)][..], "finite"),
        (&[("mass", 1.0), ("mass", 2.0)][..], "twice"),
    ] {
        let err = Env::of(&def, given).unwrap_err();
        assert!(err.contains(needle), "{err}");
    }
    // Bounds that cross for a task are refused when the task is built.
    let crossing = PENDULUM
        .replace(
            "low = [\"-max_torque\", 0]",
            "low = [\"max_torque - 2.5\", 0]",
        )
        .replace(
            "high = [\"max_torque\", 1]",
            "high = [\"2.5 - max_torque\", 1]",
        );
    let def = EnvDef::Model(Arc::new(Model::compile(&crossing).unwrap()));
    assert!(Env::of(&def, &[("max_torque", 2.0)]).is_ok());
    let err = Env::of(&def, &[("max_torque", 3.0)]).unwrap_err();
    assert!(err.contains("bounds of action torque"), "{err}");
}

#[test]
fn draws_outside_reset_and_step_and_reads_of_the_future_are_refused() {
    let cases = [
        (
            "high = [\"max_torque\", 1]",
            "high = [\"max_torque * uniform(0, 1)\", 1]",
            "draws at random",
        ),
        (
            "value = \"cos(theta)\"",
            "value = \"cos(theta) + torque\"",
            "cannot read 'torque'",
        ),
        ("init = \"0\"", "init = \"omega\"", "cannot read 'omega'"),
        (
            "\"theta' = theta + dt * omega'\",",
            "\"theta' = theta + dt * omega'\", \"omega' = 1\",",
            "assigned twice",
        ),
        (
            "done = \"false\"",
            "done = \"theta\"",
            "expected a truth value",
        ),
        ("reward = \"-(", "reward = \"-(mass' + ", "next values"),
    ];
    for (from, to, needle) in cases {
        assert!(PENDULUM.contains(from), "{from}");
        let e = Model::compile(&PENDULUM.replacen(from, to, 1)).unwrap_err();
        assert!(e.message.contains(needle), "{to}: {}", e.message);
        let start = PENDULUM.find(from).unwrap();
        assert!(
            e.span.start >= start,
            "{to}: the error points into the edited entry"
        );
    }
}
