//! `[env]`: the inner environment and its task distributions (the paper's (𝓜, p)).

use std::collections::BTreeMap;
use std::sync::Arc;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::env::model::Model;
use crate::env::EnvDef;

/// The inner environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EnvSpec {
    /// Which built-in environment: `elikoeidis`, `minigolf` or `cartpole`. Give `kind` or
    /// `model`; with both, the model's name must be `kind`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "EnvKindName")]
    pub kind: Option<EnvKindName>,
    /// An environment declared in a model file (`"envs/cartpole.toml"`), relative to the
    /// spec's directory; its name is the tables' `env`, its task parameters the names
    /// `task` may use, and its text enters every job key that reads the environment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "String")]
    pub model: Option<String>,
    /// The model file read and compiled when the spec was loaded (`None` without `model`).
    #[serde(skip)]
    #[schemars(skip)]
    pub loaded: Option<LoadedModel>,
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
}

/// A model file as the spec loaded it.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedModel {
    /// The file's path (the spec's directory joined with `model`).
    pub path: String,
    /// The compiled model (its `source` is the file's text).
    pub model: Arc<Model>,
}

impl EnvSpec {
    /// The environment the tasks are of: the loaded model, else the built-in kind (`None`
    /// only for a spec that was not loaded through [`crate::spec::load`]'s model step and
    /// names no kind, which validation refuses).
    pub fn def(&self) -> Option<EnvDef> {
        match (&self.loaded, self.kind) {
            (Some(l), _) => Some(EnvDef::Model(l.model.clone())),
            (None, Some(k)) => Some(EnvDef::Builtin(k.to_env_kind())),
            (None, None) => None,
        }
    }

    /// The environment's name: the model's or the kind's.
    pub fn name(&self) -> &str {
        match (&self.loaded, self.kind) {
            (Some(l), _) => &l.model.name,
            (None, Some(k)) => k.as_str(),
            (None, None) => "",
        }
    }

    /// The training task distribution as flat `(name, distribution)` pairs, sorted by name
    /// (`c = [..]` becomes `c1`..`c4`). Draw parameters in this order.
    pub fn training_task(&self) -> Vec<(String, ParamDist)> {
        flatten_task(&self.task)
    }

    /// The validation task distribution (defaults to the training one), flattened.
    pub fn validation_task(&self) -> Vec<(String, ParamDist)> {
        flatten_task(self.validation_task.as_ref().unwrap_or(&self.task))
    }

    /// The test task distribution (defaults to the training one), flattened.
    pub fn test_task(&self) -> Vec<(String, ParamDist)> {
        flatten_task(self.test_task.as_ref().unwrap_or(&self.task))
    }
}

/// Flattens a task table: a vector parameter `v = [..]` becomes its scalars `v1`, `v2`, …
/// (Elikoeidis' `c` is `c1`..`c4`); the result is sorted by flat name so that draws happen
/// in a fixed order.
pub fn flatten_task(task: &BTreeMap<String, TaskParam>) -> Vec<(String, ParamDist)> {
    let mut out = Vec::new();
    for (name, param) in task {
        match param {
            TaskParam::Scalar(d) => out.push((name.clone(), d.clone())),
            TaskParam::Vector(ds) => {
                for (i, d) in ds.iter().enumerate() {
                    out.push((format!("{name}{}", i + 1), d.clone()));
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
