//! Task distributions: each named task parameter a constant or a distribution, drawn in a
//! fixed (sorted-by-name) order from one stream, then built into an [`Env`].

use crate::rng::Rng;

use super::{Env, EnvDef};

/// A constant or a distribution over one scalar task parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamDist {
    /// Always this value; consumes no randomness.
    Const(f64),
    /// Uniform on [a, b].
    Uniform(f64, f64),
    /// Log-uniform on [a, b], 0 < a.
    LogUniform(f64, f64),
    /// Uniform over the listed values.
    Choice(Vec<f64>),
}

impl ParamDist {
    /// One draw.
    pub fn sample(&self, rng: &mut Rng) -> f64 {
        match self {
            ParamDist::Const(v) => *v,
            ParamDist::Uniform(a, b) => rng.uniform(*a, *b),
            ParamDist::LogUniform(a, b) => rng.log_uniform(*a, *b),
            ParamDist::Choice(vs) => {
                if vs.is_empty() {
                    f64::NAN
                } else {
                    vs[rng.below(vs.len())]
                }
            }
        }
    }
}

/// A task distribution: flat scalar parameters (vector spellings such as Elikoeidis' `c`
/// already expanded to `c1`..`c4`), sorted by name; parameters left out take the
/// environment's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskDist {
    pub env: EnvDef,
    pub params: Vec<(String, ParamDist)>,
}

/// A task instance: named parameter values in the distribution's order.
pub type TaskValues = Vec<(String, f64)>;

impl TaskDist {
    /// Draws every parameter in order from `rng`.
    pub fn sample(&self, rng: &mut Rng) -> TaskValues {
        self.params
            .iter()
            .map(|(n, d)| (n.clone(), d.sample(rng)))
            .collect()
    }

    /// Draws a task ([`TaskDist::sample`]) and builds the environment.
    pub fn draw(&self, rng: &mut Rng) -> Result<(Env, TaskValues), String> {
        let values = self.sample(rng);
        let named: Vec<(&str, f64)> = values.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        let env = Env::of(&self.env, &named)
            .map_err(|e| format!("cannot build task {}: {e}", describe(&values)))?;
        Ok((env, values))
    }
}

/// `friction=0.1, putter_length=0.8`, for messages.
pub fn describe(values: &[(String, f64)]) -> String {
    values
        .iter()
        .map(|(n, v)| format!("{n}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}
