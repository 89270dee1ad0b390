//! Environments declared in a model file (TOML): the language room of `env`.
//!
//! A model declares its task parameters (name, default, allowed values as a union of
//! intervals, why), its state variables with their initial values, its observations (by
//! default the state) and their fixed scale, its action dimension and bounds (expressions of
//! the task parameters; a raw action is clipped to them and NaN goes to the lower bound, as
//! for every environment), and its step: ordered `name = expression` entries (`x' = …` is
//! state `x`'s next value, other names are intermediates), a reward and a termination
//! condition, with a default horizon and discount. `specs/envs/*.toml` are the paper's three.
//!
//! [`syntax`] parses expressions (a hand-written Pratt parser: the grammar is a dozen
//! operators, so a parser crate would cost more to learn and to trust than it saves, and
//! this one bounds its own recursion); [`check`] resolves names to indices, checks types and
//! arities and emits the flat program of [`eval`], which steps without allocating or looking
//! up a string; [`lower`] walks the file's sections; [`file`] is the TOML as serde reads it.
//! The room reads text, never files: the caller reads the file.
//!
//! **Order of draws**: at reset, each state variable's initial value in declaration order;
//! at each step, the step entries in order, then the reward, then the termination; inside an
//! expression as [`eval`] documents. `normal()`, `uniform(a, b)` and `truncnormal(sd, limit)`
//! are the only draws.

pub mod check;
pub mod error;
pub mod eval;
pub mod file;
pub mod lower;
pub mod syntax;

use std::sync::Arc;

pub use error::ModelError;
use eval::{Inputs, Program};

use super::params::{self, Interval, Param};
use crate::rng::Rng;

/// Largest model text accepted (1 MiB): a longer one is refused before it is parsed.
pub const MAX_TEXT: usize = 1 << 20;
/// Most names (constants, parameters, states, observations, step entries) a model declares.
pub const MAX_NAMES: usize = 1000;
/// Largest action dimension.
pub const MAX_ACTION_DIM: usize = 32;

/// A model's task parameter (the owned twin of [`Param`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelParam {
    pub name: String,
    pub default: f64,
    pub allowed: Vec<Interval>,
    pub why: String,
}

impl ModelParam {
    /// The parameter as the one check of [`params`] reads it.
    pub fn as_param(&self) -> Param<'_> {
        Param {
            name: &self.name,
            default: self.default,
            allowed: &self.allowed,
            why: &self.why,
        }
    }
}

/// A compiled model: immutable, shared by its tasks.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    /// The model file's text, as compiled (plan keys hash it).
    pub source: String,
    pub description: String,
    /// Default episode horizon.
    pub horizon: usize,
    /// Default discount.
    pub gamma: f64,
    pub params: Vec<ModelParam>,
    pub state_names: Vec<String>,
    pub obs_names: Vec<String>,
    pub obs_scale: Vec<f64>,
    pub action_names: Vec<String>,
    /// Stores the initial state in locals 0..state_dim.
    init: Program,
    /// Stores (low, high) of action component i in locals 2i, 2i + 1.
    bounds: Program,
    /// Stores the observations in locals 0..obs_dim; `None`: the observation is the state.
    observe: Option<Program>,
    step: Program,
    /// The local holding each state variable's next value; `None`: unchanged.
    next: Vec<Option<u32>>,
    reward: u32,
    done: u32,
}

impl Model {
    /// Compiles a model from its text; errors carry their byte range in it.
    pub fn compile(text: &str) -> Result<Model, ModelError> {
        lower::compile(text)
    }

    /// The task parameters as the one check of [`params`] reads them.
    pub fn param_view(&self) -> Vec<Param<'_>> {
        self.params.iter().map(ModelParam::as_param).collect()
    }

    pub fn state_dim(&self) -> usize {
        self.state_names.len()
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_names.len()
    }

    pub fn act_dim(&self) -> usize {
        self.action_names.len()
    }

    /// Whether the observation is the state itself.
    pub fn observes_state(&self) -> bool {
        self.observe.is_none()
    }
}

/// One task of a model: its parameter values and action bounds fixed.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelTask {
    model: Arc<Model>,
    values: Vec<f64>,
    bounds: Vec<(f64, f64)>,
}

impl ModelTask {
    /// The task with the given named parameters (unnamed ones take their defaults), checked
    /// as a built-in environment's are; its action bounds must be ordered.
    pub fn new(model: Arc<Model>, given: &[(&str, f64)]) -> Result<ModelTask, String> {
        let view = model.param_view();
        let values = params::resolve(&model.name, &view, given)?;
        params::check_all(&model.name, &view, &values)?;
        let inputs = Inputs {
            params: &values,
            state: &[],
            action: &[],
        };
        let bounds: Vec<(f64, f64)> = model.bounds.run(&inputs, None, |l| {
            l.chunks(2).map(|b| (b[0], b[1])).collect()
        });
        for ((lo, hi), name) in bounds.iter().zip(&model.action_names) {
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(format!(
                    "{}: the bounds of action {name} are [{lo}, {hi}] for this task",
                    model.name
                ));
            }
        }
        Ok(ModelTask {
            model,
            values,
            bounds,
        })
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The parameter values, in the model's order.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The (low, high) bound of each action component.
    pub fn action_bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    /// The applied action: each component clipped to its bounds, NaN to the lower one.
    pub fn clip_action_into(&self, raw: &[f64], out: &mut [f64]) {
        for ((o, r), (lo, hi)) in out.iter_mut().zip(raw).zip(&self.bounds) {
            *o = super::clip(*r, *lo, *hi);
        }
    }

    /// Draws an initial state into `state` (state_dim).
    pub fn reset_into(&self, rng: &mut Rng, state: &mut [f64]) {
        let inputs = Inputs {
            params: &self.values,
            state: &[],
            action: &[],
        };
        self.model.init.run(&inputs, Some(rng), |l| {
            state.copy_from_slice(&l[..state.len()]);
        });
    }

    /// The observation of `state` into `obs` (obs_dim).
    pub fn observe_into(&self, state: &[f64], obs: &mut [f64]) {
        let Some(observe) = &self.model.observe else {
            obs.copy_from_slice(state);
            return;
        };
        let inputs = Inputs {
            params: &self.values,
            state,
            action: &[],
        };
        observe.run(&inputs, None, |l| obs.copy_from_slice(&l[..obs.len()]));
    }

    /// One transition under the raw action (clipped here): writes the next state and
    /// returns (reward, episode ended). Does not allocate.
    pub fn step_into(
        &self,
        state: &[f64],
        raw_action: &[f64],
        rng: &mut Rng,
        next: &mut [f64],
    ) -> (f64, bool) {
        let mut action = [0.0; MAX_ACTION_DIM];
        let action = &mut action[..self.bounds.len()];
        self.clip_action_into(raw_action, action);
        let m = &*self.model;
        let inputs = Inputs {
            params: &self.values,
            state,
            action,
        };
        m.step.run(&inputs, Some(rng), |l| {
            for (i, slot) in m.next.iter().enumerate() {
                next[i] = slot.map_or(state[i], |s| l[s as usize]);
            }
            (l[m.reward as usize], l[m.done as usize] != 0.0)
        })
    }
}
