//! `[env]`: the inner environment and its task distributions (the paper's (𝓜, p)).

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The inner environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EnvSpec {
    /// Which environment: `elikoeidis`, `minigolf` or `cartpole`.
    pub kind: EnvKindName,
    /// Steps per trajectory (episode length cap).
    #[schemars(range(min = 1, max = 1000000))]
    pub horizon: usize,
    /// Inner discount factor γ of the return, in (0, 1].
    pub gamma: f64,
    /// Training task distribution p: each task parameter a constant or a distribution.
    /// Parameters left out take the environment's defaults. Elikoeidis: `c` (4 entries,
    /// or `c1`..`c4`), `action_max`; Minigolf: `putter_length`, `friction`, `hole_size`,
    /// `noise_scale`; Cartpole: `pole_mass`, `pole_length` (half-length), `cart_mass`,
    /// `force_mag`.
    #[serde(default)]
    pub task: BTreeMap<String, TaskParam>,
    /// Validation task distribution; defaults to `task`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation_task: Option<BTreeMap<String, TaskParam>>,
    /// Test task distribution; defaults to `task` (tasks are then drawn with other seeds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test_task: Option<BTreeMap<String, TaskParam>>,
}

/// Name of an inner environment.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum EnvKindName {
    /// The single-state environment of §5: R(a) ~ N(c1·a·sin(a^(1+1/c2)) + c3·a, c4).
    Elikoeidis,
    /// Minigolf (Tirinzoni et al., 2019): choose the putter's angular speed per hit.
    Minigolf,
    /// Cartpole (Penner, 2002) with a continuous horizontal force.
    Cartpole,
}

impl EnvKindName {
    /// The environment room's enum.
    pub fn to_env_kind(self) -> crate::env::EnvKind {
        match self {
            EnvKindName::Elikoeidis => crate::env::EnvKind::Elikoeidis,
            EnvKindName::Minigolf => crate::env::EnvKind::Minigolf,
            EnvKindName::Cartpole => crate::env::EnvKind::Cartpole,
        }
    }

    /// The spec spelling (`"minigolf"`).
    pub fn as_str(self) -> &'static str {
        match self {
            EnvKindName::Elikoeidis => "elikoeidis",
            EnvKindName::Minigolf => "minigolf",
            EnvKindName::Cartpole => "cartpole",
        }
    }

    /// The flat scalar task-parameter names the environment understands.
    pub fn task_parameter_names(self) -> &'static [&'static str] {
        self.to_env_kind().param_names()
    }

    /// Vector-valued spellings: `(name, flat names of its entries)`.
    pub fn task_vector_names(self) -> &'static [(&'static str, &'static [&'static str])] {
        match self {
            EnvKindName::Elikoeidis => &[("c", &["c1", "c2", "c3", "c4"])],
            _ => &[],
        }
    }
}

impl EnvSpec {
    /// The training task distribution as flat `(name, distribution)` pairs, sorted by name
    /// (`c = [..]` becomes `c1`..`c4`). Draw parameters in this order.
    pub fn training_task(&self) -> Vec<(String, ParamDist)> {
        flatten_task(self.kind, &self.task)
    }

    /// The validation task distribution (defaults to the training one), flattened.
    pub fn validation_task(&self) -> Vec<(String, ParamDist)> {
        flatten_task(
            self.kind,
            self.validation_task.as_ref().unwrap_or(&self.task),
        )
    }

    /// The test task distribution (defaults to the training one), flattened.
    pub fn test_task(&self) -> Vec<(String, ParamDist)> {
        flatten_task(self.kind, self.test_task.as_ref().unwrap_or(&self.task))
    }
}

/// Flattens a task table: vector parameters become their scalar names; the result is
/// sorted by flat name so that draws happen in a fixed order.
pub fn flatten_task(
    kind: EnvKindName,
    task: &BTreeMap<String, TaskParam>,
) -> Vec<(String, ParamDist)> {
    let mut out = Vec::new();
    for (name, param) in task {
        match param {
            TaskParam::Scalar(d) => out.push((name.clone(), d.clone())),
            TaskParam::Vector(ds) => {
                let names = kind
                    .task_vector_names()
                    .iter()
                    .find(|(v, _)| *v == name.as_str())
                    .map(|(_, flat)| *flat);
                for (i, d) in ds.iter().enumerate() {
                    let flat = match names.and_then(|n| n.get(i)) {
                        Some(n) => (*n).to_string(),
                        None => format!("{name}{}", i + 1),
                    };
                    out.push((flat, d.clone()));
                }
            }
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// A task parameter: one constant or distribution, or (for `c`) a list of them.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskParam {
    /// A scalar parameter.
    Scalar(ParamDist),
    /// A vector parameter such as Elikoeidis' `c = [0.5, 3, 0.5, 1]`.
    Vector(Vec<ParamDist>),
}

/// A constant or a distribution over one scalar.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamDist {
    /// Always this value (`friction = 0.131`).
    Const(f64),
    /// Uniform on [a, b] (`{ uniform = [a, b] }`).
    Uniform(f64, f64),
    /// Log-uniform on [a, b], 0 < a (`{ log_uniform = [a, b] }`).
    LogUniform(f64, f64),
    /// Uniform over the listed values (`{ choice = [..] }`).
    Choice(Vec<f64>),
}
