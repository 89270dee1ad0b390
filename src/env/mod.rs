//! Inner tasks (paper §5): Elikoeidis, Minigolf and Cartpole.
//!
//! This room owns the dynamics of each environment, its flat scalar task parameters as data
//! ([`params`]: name, default, allowed values, and the one check, which spec validation also
//! runs over a distribution's support), and task distributions ([`dist`]: a constant or a
//! distribution per parameter, drawn in a fixed order). It knows nothing of specs. An [`Env`]
//! is built from named values, e.g. `Env::new(EnvKind::Cartpole, &[("pole_mass", 0.12)])`;
//! unnamed parameters take defaults.
//!
//! An environment is built in ([`EnvKind`]) or declared in a model file ([`model`]: the
//! language, its checker and evaluator); [`EnvDef`] is either, and an [`Env`] a task of
//! either. The paper's three exist both ways, bit for bit the same (the Rust ones are the
//! fast path, the model files their checked twins).
//!
//! **Contract.** The batch stores observations: an env steps its state, and its observation
//! is an expression of the state (the state itself for the built-in ones and by default in a
//! model, [`Env::observe_into`]). Every env declares its observation size, the fixed
//! observation scale the policy divides by ([`Env::obs_scale`]), its action bounds and the
//! clipping the environment applies to the raw action it is given. All randomness comes from
//! the `Rng` passed in, in a fixed order per call (documented on [`Env::reset_into`] and
//! [`Env::step_into`]). [`Env::reset_into`] / [`Env::step_into`] do not allocate.
//!
//! **NaN actions.** A NaN raw action is clipped to the *lower* action bound (a fixed,
//! documented choice: the step stays deterministic and never panics). The raw NaN itself is
//! what the rollout stores in its batch, so the learner sees it and can report it.

pub mod cartpole;
pub mod dist;
pub mod elikoeidis;
pub mod minigolf;
pub mod model;
pub mod params;

use std::sync::Arc;

use crate::rng::Rng;
use cartpole::Cartpole;
pub use dist::{ParamDist, TaskDist, TaskValues};
use elikoeidis::Elikoeidis;
use minigolf::Minigolf;
use model::{Model, ModelTask};

/// Which inner environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum EnvKind {
    Elikoeidis,
    Minigolf,
    Cartpole,
}

impl EnvKind {
    /// Every environment, in a fixed order.
    pub const ALL: [EnvKind; 3] = [EnvKind::Elikoeidis, EnvKind::Minigolf, EnvKind::Cartpole];

    /// Stable lower-case name (`elikoeidis`, `minigolf`, `cartpole`).
    pub fn name(self) -> &'static str {
        match self {
            EnvKind::Elikoeidis => "elikoeidis",
            EnvKind::Minigolf => "minigolf",
            EnvKind::Cartpole => "cartpole",
        }
    }

    /// The kind with the given [`EnvKind::name`].
    pub fn from_name(name: &str) -> Result<EnvKind, String> {
        EnvKind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| {
                format!("unknown environment '{name}' (known: elikoeidis, minigolf, cartpole)")
            })
    }

    /// The task parameters (name, default, allowed values), in the fixed order of
    /// [`Env::params`].
    pub fn params(self) -> &'static [params::Param<'static>] {
        match self {
            EnvKind::Elikoeidis => &elikoeidis::PARAMS,
            EnvKind::Minigolf => &minigolf::PARAMS,
            EnvKind::Cartpole => &cartpole::PARAMS,
        }
    }

    /// One task parameter by name, `None` for an unknown name.
    pub fn param(self, name: &str) -> Option<&'static params::Param<'static>> {
        self.params().iter().find(|p| p.name == name)
    }

    /// Task parameter names, in the fixed order of [`Env::params`].
    pub fn param_names(self) -> &'static [&'static str] {
        match self {
            EnvKind::Elikoeidis => &elikoeidis::PARAM_NAMES,
            EnvKind::Minigolf => &minigolf::PARAM_NAMES,
            EnvKind::Cartpole => &cartpole::PARAM_NAMES,
        }
    }

    /// Default value of each parameter, aligned with [`EnvKind::param_names`].
    pub fn param_defaults(self) -> &'static [f64] {
        match self {
            EnvKind::Elikoeidis => &elikoeidis::DEFAULTS,
            EnvKind::Minigolf => &minigolf::DEFAULTS,
            EnvKind::Cartpole => &cartpole::DEFAULTS,
        }
    }

    /// Default value of one parameter, `None` for an unknown name.
    pub fn param_default(self, name: &str) -> Option<f64> {
        let i = self.param_names().iter().position(|n| *n == name)?;
        Some(self.param_defaults()[i])
    }

    /// Default episode horizon: minigolf 20 and cartpole 200 (issue 3); Elikoeidis has no
    /// published horizon — a single-state bandit, it defaults to one pull per episode and the
    /// spec sets its own.
    pub fn default_horizon(self) -> usize {
        match self {
            EnvKind::Elikoeidis => 1,
            EnvKind::Minigolf => 20,
            EnvKind::Cartpole => 200,
        }
    }

    /// Observation size d_s.
    pub fn obs_dim(self) -> usize {
        self.obs_names().len()
    }

    /// Action size d_a (1 for all three).
    pub fn act_dim(self) -> usize {
        1
    }

    /// Names of the observation components (CSV column names).
    pub fn obs_names(self) -> &'static [&'static str] {
        match self {
            EnvKind::Elikoeidis => &["s"],
            EnvKind::Minigolf => &["distance"],
            EnvKind::Cartpole => &["x", "x_dot", "theta", "theta_dot"],
        }
    }
}

/// Which environment: a built-in one or a compiled model (shared by its tasks).
#[derive(Clone, Debug, PartialEq)]
pub enum EnvDef {
    Builtin(EnvKind),
    Model(Arc<Model>),
}

impl EnvDef {
    /// The environment's name (the tables' `env` column): the kind's, or the model's `name`.
    pub fn name(&self) -> &str {
        match self {
            EnvDef::Builtin(k) => k.name(),
            EnvDef::Model(m) => &m.name,
        }
    }

    /// The task parameters (name, default, allowed values), in their fixed order.
    pub fn params(&self) -> Vec<params::Param<'_>> {
        match self {
            EnvDef::Builtin(k) => k.params().to_vec(),
            EnvDef::Model(m) => m.param_view(),
        }
    }

    /// Task parameter names, in their fixed order.
    pub fn param_names(&self) -> Vec<&str> {
        self.params().iter().map(|p| p.name).collect()
    }

    /// Observation size d_s.
    pub fn obs_dim(&self) -> usize {
        match self {
            EnvDef::Builtin(k) => k.obs_dim(),
            EnvDef::Model(m) => m.obs_dim(),
        }
    }

    /// Action size d_a.
    pub fn act_dim(&self) -> usize {
        match self {
            EnvDef::Builtin(k) => k.act_dim(),
            EnvDef::Model(m) => m.act_dim(),
        }
    }

    /// The compiled model, when this is one.
    pub fn model(&self) -> Option<&Model> {
        match self {
            EnvDef::Builtin(_) => None,
            EnvDef::Model(m) => Some(m),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Dynamics {
    Elikoeidis(Elikoeidis),
    Minigolf(Minigolf),
    Cartpole(Cartpole),
    Model(ModelTask),
}

/// One task instance of one environment (its parameters fixed). Immutable: stepping takes the
/// state and a random stream from the caller.
#[derive(Clone, Debug, PartialEq)]
pub struct Env {
    dynamics: Dynamics,
}

/// What an [`Env`] is a task of (its dimensions and names).
enum Which<'a> {
    Kind(EnvKind),
    Model(&'a Model),
}

/// Clip one action component to [lo, hi]; NaN goes to `lo` (see the module doc).
fn clip(a: f64, lo: f64, hi: f64) -> f64 {
    if a.is_nan() {
        lo
    } else {
        a.clamp(lo, hi)
    }
}

impl Env {
    /// The task with the given named scalar parameters; unnamed ones take their defaults.
    /// Errors name the offending parameter: an unknown or repeated name, a non-finite value, or
    /// a value its [`params::Param`] does not allow (a non-positive mass, c2 = 0, …).
    pub fn new(kind: EnvKind, params: &[(&str, f64)]) -> Result<Env, String> {
        let values = params::resolve(kind.name(), kind.params(), params)?;
        let dynamics = match kind {
            EnvKind::Elikoeidis => Dynamics::Elikoeidis(Elikoeidis::from_values(&values)?),
            EnvKind::Minigolf => Dynamics::Minigolf(Minigolf::from_values(&values)?),
            EnvKind::Cartpole => Dynamics::Cartpole(Cartpole::from_values(&values)?),
        };
        Ok(Env { dynamics })
    }

    /// A task of a built-in environment or of a model, as [`Env::new`] builds one.
    pub fn of(def: &EnvDef, params: &[(&str, f64)]) -> Result<Env, String> {
        match def {
            EnvDef::Builtin(kind) => Env::new(*kind, params),
            EnvDef::Model(m) => Ok(Env {
                dynamics: Dynamics::Model(ModelTask::new(m.clone(), params)?),
            }),
        }
    }

    /// The default task of an environment.
    pub fn default_task(kind: EnvKind) -> Env {
        // The defaults are valid by construction (checked by a test).
        Env::new(kind, &[]).expect("default task parameters are valid")
    }

    /// The built-in environment this is a task of (`None` for a model's task).
    pub fn kind(&self) -> Option<EnvKind> {
        match self.which() {
            Which::Kind(k) => Some(k),
            Which::Model(_) => None,
        }
    }

    /// The built-in kind or the model this is a task of.
    fn which(&self) -> Which<'_> {
        match &self.dynamics {
            Dynamics::Elikoeidis(_) => Which::Kind(EnvKind::Elikoeidis),
            Dynamics::Minigolf(_) => Which::Kind(EnvKind::Minigolf),
            Dynamics::Cartpole(_) => Which::Kind(EnvKind::Cartpole),
            Dynamics::Model(t) => Which::Model(t.model()),
        }
    }

    /// The environment's name (the kind's, or the model's).
    pub fn name(&self) -> &str {
        match self.which() {
            Which::Kind(k) => k.name(),
            Which::Model(m) => &m.name,
        }
    }

    /// Every task parameter with its value (defaults filled), in its fixed order.
    pub fn params(&self) -> Vec<(&str, f64)> {
        let (names, values): (Vec<&str>, Vec<f64>) = match &self.dynamics {
            Dynamics::Elikoeidis(e) => (elikoeidis::PARAM_NAMES.to_vec(), e.values()),
            Dynamics::Minigolf(m) => (minigolf::PARAM_NAMES.to_vec(), m.values()),
            Dynamics::Cartpole(c) => (cartpole::PARAM_NAMES.to_vec(), c.values()),
            Dynamics::Model(t) => (
                t.model().params.iter().map(|p| p.name.as_str()).collect(),
                t.values().to_vec(),
            ),
        };
        names.into_iter().zip(values).collect()
    }

    /// `kind=<name> <param>=<value> …`, values in shortest round-trip form.
    pub fn describe(&self) -> String {
        let mut s = format!("kind={}", self.name());
        for (name, value) in self.params() {
            s.push_str(&format!(" {name}={value}"));
        }
        s
    }

    /// State size (the observation size for the built-in environments).
    pub fn state_dim(&self) -> usize {
        match self.which() {
            Which::Kind(k) => k.obs_dim(),
            Which::Model(m) => m.state_dim(),
        }
    }

    /// Observation size d_s.
    pub fn obs_dim(&self) -> usize {
        match self.which() {
            Which::Kind(k) => k.obs_dim(),
            Which::Model(m) => m.obs_dim(),
        }
    }

    /// Action size d_a.
    pub fn act_dim(&self) -> usize {
        match self.which() {
            Which::Kind(k) => k.act_dim(),
            Which::Model(m) => m.act_dim(),
        }
    }

    /// Names of the observation components.
    pub fn obs_names(&self) -> Vec<&str> {
        match self.which() {
            Which::Kind(k) => k.obs_names().to_vec(),
            Which::Model(m) => m.obs_names.iter().map(String::as_str).collect(),
        }
    }

    /// The fixed per-component scale the policy divides observations by (not learned):
    /// - elikoeidis: 1 (the observation is the constant 0; any scale gives the same input);
    /// - minigolf: 20, the largest initial distance, so inputs lie in [0, 1] at reset;
    /// - cartpole: [2.4, 2, 0.21, 2]: the failure thresholds for x and θ (0.21 ≈ 12° in rad)
    ///   and 2 m/s, 2 rad/s, the velocities a balancing cart-pole rarely exceeds;
    /// - a model: the scales it declares.
    pub fn obs_scale(&self) -> Vec<f64> {
        match &self.dynamics {
            Dynamics::Elikoeidis(_) => vec![1.0],
            Dynamics::Minigolf(_) => vec![minigolf::MAX_DISTANCE],
            Dynamics::Cartpole(_) => vec![cartpole::X_THRESHOLD, 2.0, 0.21, 2.0],
            Dynamics::Model(t) => t.model().obs_scale.clone(),
        }
    }

    /// The (low, high) bound of each action component the environment clips to.
    pub fn action_bounds(&self) -> Vec<(f64, f64)> {
        match &self.dynamics {
            Dynamics::Model(t) => t.action_bounds().to_vec(),
            _ => vec![self.action_bound()],
        }
    }

    /// The bounds of the single action component of a built-in environment.
    fn action_bound(&self) -> (f64, f64) {
        match &self.dynamics {
            Dynamics::Elikoeidis(e) => (0.0, e.action_max),
            Dynamics::Minigolf(_) => (minigolf::ACTION_MIN, minigolf::ACTION_MAX),
            Dynamics::Cartpole(_) => (-1.0, 1.0),
            Dynamics::Model(t) => t.action_bounds()[0],
        }
    }

    /// The applied action for a raw one: clipped to [`Env::action_bounds`], NaN to the lower
    /// bound. Writes `out` (act_dim) without allocating.
    pub fn clip_action_into(&self, raw: &[f64], out: &mut [f64]) {
        if let Dynamics::Model(t) = &self.dynamics {
            return t.clip_action_into(raw, out);
        }
        let (lo, hi) = self.action_bound();
        out[0] = clip(raw[0], lo, hi);
    }

    /// The applied action for a raw one (see [`Env::clip_action_into`]).
    pub fn clip_action(&self, raw: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.act_dim()];
        self.clip_action_into(raw, &mut out);
        out
    }

    /// Draws an initial state into `state` (state_dim). Draws: elikoeidis none (state 0),
    /// minigolf one uniform, cartpole four uniforms (x, ẋ, θ, θ̇), a model its initial values'
    /// draws in declaration order.
    pub fn reset_into(&self, rng: &mut Rng, state: &mut [f64]) {
        match &self.dynamics {
            Dynamics::Elikoeidis(_) => state[0] = 0.0,
            Dynamics::Minigolf(m) => state[0] = m.reset(rng),
            Dynamics::Cartpole(c) => c.reset(rng, state),
            Dynamics::Model(t) => t.reset_into(rng, state),
        }
    }

    /// An initial state (see [`Env::reset_into`]).
    pub fn reset(&self, rng: &mut Rng) -> Vec<f64> {
        let mut state = vec![0.0; self.state_dim()];
        self.reset_into(rng, &mut state);
        state
    }

    /// The observation of `state` into `obs` (obs_dim): the state itself unless a model
    /// declares observations. Draws nothing; does not allocate.
    pub fn observe_into(&self, state: &[f64], obs: &mut [f64]) {
        match &self.dynamics {
            Dynamics::Model(t) => t.observe_into(state, obs),
            _ => obs.copy_from_slice(state),
        }
    }

    /// One transition from `state` under the *raw* action (the env clips it): writes the next
    /// state into `next` and returns (reward, episode ended). "Ended" means the environment
    /// terminated (ball stopped in or over the hole, pole fell); horizon cuts are the
    /// rollout's business. Draws: elikoeidis one normal (reward noise), minigolf normals until
    /// |ε| ≤ 1, cartpole none, a model its step's draws in order. Does not allocate.
    pub fn step_into(
        &self,
        state: &[f64],
        raw_action: &[f64],
        rng: &mut Rng,
        next: &mut [f64],
    ) -> (f64, bool) {
        if let Dynamics::Model(t) = &self.dynamics {
            return t.step_into(state, raw_action, rng, next);
        }
        let (lo, hi) = self.action_bound();
        let a = clip(raw_action[0], lo, hi);
        match &self.dynamics {
            Dynamics::Elikoeidis(e) => {
                next[0] = 0.0;
                (e.step(a, rng), false)
            }
            Dynamics::Minigolf(m) => {
                let (s_next, reward, done) = m.step(state[0], a, rng);
                next[0] = s_next;
                (reward, done)
            }
            Dynamics::Cartpole(c) => c.step(state, a, next),
            Dynamics::Model(_) => (f64::NAN, true),
        }
    }

    /// One transition (see [`Env::step_into`]): (next state, reward, episode ended).
    pub fn step(&self, state: &[f64], raw_action: &[f64], rng: &mut Rng) -> (Vec<f64>, f64, bool) {
        let mut next = vec![0.0; self.state_dim()];
        let (reward, done) = self.step_into(state, raw_action, rng, &mut next);
        (next, reward, done)
    }

    /// The Elikoeidis task, if this is one (for its mean reward function).
    pub fn as_elikoeidis(&self) -> Option<&Elikoeidis> {
        match &self.dynamics {
            Dynamics::Elikoeidis(e) => Some(e),
            _ => None,
        }
    }

    /// The Minigolf task, if this is one (for its deterministic `step_with_noise`).
    pub fn as_minigolf(&self) -> Option<&Minigolf> {
        match &self.dynamics {
            Dynamics::Minigolf(m) => Some(m),
            _ => None,
        }
    }

    /// The Cartpole task, if this is one (for its accelerations).
    pub fn as_cartpole(&self) -> Option<&Cartpole> {
        match &self.dynamics {
            Dynamics::Cartpole(c) => Some(c),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_listed_in_fixed_order() {
        for kind in EnvKind::ALL {
            let env = Env::default_task(kind);
            let names: Vec<&str> = env.params().iter().map(|p| p.0).collect();
            assert_eq!(names, kind.param_names());
            let values: Vec<f64> = env.params().iter().map(|p| p.1).collect();
            assert_eq!(values, kind.param_defaults());
            assert_eq!(env.obs_scale().len(), env.obs_dim());
            assert_eq!(env.reset(&mut Rng::new(1)).len(), env.obs_dim());
            assert_eq!(EnvKind::from_name(kind.name()), Ok(kind));
        }
    }

    #[test]
    fn given_parameters_override_defaults() {
        let env = Env::new(
            EnvKind::Minigolf,
            &[("friction", 0.1), ("putter_length", 0.9)],
        )
        .unwrap();
        assert_eq!(
            env.params(),
            vec![
                ("putter_length", 0.9),
                ("friction", 0.1),
                ("hole_size", 0.1),
                ("noise_scale", 0.3)
            ]
        );
        assert_eq!(
            env.describe(),
            "kind=minigolf putter_length=0.9 friction=0.1 hole_size=0.1 noise_scale=0.3"
        );
    }

    #[test]
    fn bad_parameters_are_errors_that_name_them() {
        type Case = (EnvKind, &'static [(&'static str, f64)], &'static str);
        let cases: [Case; 6] = [
            (EnvKind::Cartpole, &[("pole_mas", 0.1)], "pole_mas"),
            (EnvKind::Cartpole, &[("pole_mass", -0.1)], "pole_mass"),
            (EnvKind::Cartpole, &[("cart_mass", f64::NAN)], "cart_mass"),
            (EnvKind::Elikoeidis, &[("c2", 0.0)], "c2"),
            (
                EnvKind::Minigolf,
                &[("friction", 0.1), ("friction", 0.2)],
                "twice",
            ),
            (
                EnvKind::Minigolf,
                &[("hole_size", f64::INFINITY)],
                "hole_size",
            ),
        ];
        for (kind, params, needle) in cases {
            let err = Env::new(kind, params).unwrap_err();
            assert!(err.contains(needle), "{err}");
        }
        assert!(EnvKind::from_name("pendulum").is_err());
    }

    #[test]
    fn actions_are_clipped_to_the_bounds_and_nan_to_the_lower_bound() {
        let cases = [
            (EnvKind::Elikoeidis, [-3.0, 4.0, 11.0], [0.0, 4.0, 10.0]),
            (EnvKind::Minigolf, [-1.0, 2.5, 7.0], [1e-5, 2.5, 5.0]),
            (EnvKind::Cartpole, [-2.0, 0.3, 1.5], [-1.0, 0.3, 1.0]),
        ];
        for (kind, raw, applied) in cases {
            let env = Env::default_task(kind);
            for (r, a) in raw.iter().zip(applied) {
                assert_eq!(env.clip_action(&[*r]), vec![a]);
            }
            let lo = env.action_bounds()[0].0;
            assert_eq!(env.clip_action(&[f64::NAN]), vec![lo]);
            assert_eq!(
                env.clip_action(&[f64::INFINITY])[0],
                env.action_bounds()[0].1
            );
        }
    }

    #[test]
    fn a_nan_action_steps_without_panicking() {
        for kind in EnvKind::ALL {
            let env = Env::default_task(kind);
            let mut rng = Rng::new(4);
            let s = env.reset(&mut rng);
            let (next, reward, _) = env.step(&s, &[f64::NAN], &mut rng);
            assert!(reward.is_finite());
            assert!(next.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn step_applies_the_clipped_action() {
        // Cartpole is noise-free: a raw action of 5 must act exactly like 1.
        let env = Env::default_task(EnvKind::Cartpole);
        let s = [0.01, 0.02, -0.03, 0.04];
        let mut rng = Rng::new(0);
        assert_eq!(
            env.step(&s, &[5.0], &mut rng),
            env.step(&s, &[1.0], &mut rng)
        );
        // Minigolf: same noise stream, raw 9 acts like 5.
        let env = Env::default_task(EnvKind::Minigolf);
        let a = env.step(&[3.0], &[9.0], &mut Rng::new(8));
        let b = env.step(&[3.0], &[5.0], &mut Rng::new(8));
        assert_eq!(a, b);
    }

    #[test]
    fn task_parameters_change_the_env_step() {
        let s = [0.0, 0.1, 0.05, -0.2];
        let light = Env::default_task(EnvKind::Cartpole).step(&s, &[0.5], &mut Rng::new(0));
        let heavy = Env::new(EnvKind::Cartpole, &[("pole_mass", 0.15)])
            .unwrap()
            .step(&s, &[0.5], &mut Rng::new(0));
        assert_ne!(light.0[3], heavy.0[3]);
        let slow = Env::new(EnvKind::Minigolf, &[("friction", 0.07)])
            .unwrap()
            .step(&[10.0], &[1.0], &mut Rng::new(2));
        let fast = Env::new(EnvKind::Minigolf, &[("friction", 0.19)])
            .unwrap()
            .step(&[10.0], &[1.0], &mut Rng::new(2));
        assert!(slow.0[0] < fast.0[0]);
    }
}
