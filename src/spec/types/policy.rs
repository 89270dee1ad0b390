//! `[policy]`: the policy space (the paper's (Π, q)) and the initial Gaussian.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::spec::defaults;

/// The policy space: architectures for training (with weights q), validation and test,
/// and the initial Gaussian.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PolicySpec {
    /// Initial action mean, in action units (the output bias starts here), for every action
    /// dimension.
    pub init_mean: f64,
    /// Initial action standard deviation, in action units (> 0).
    pub init_std: f64,
    /// The training distribution q: architectures with relative weights.
    pub train: Vec<WeightedArchitecture>,
    /// Architectures for validation; defaults to the training list (weights ignored).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<Vec<ArchitectureSpec>>,
    /// Architectures tested; may contain architectures absent from training ("unseen").
    pub test: Vec<ArchitectureSpec>,
}

/// A policy architecture: `{ hidden = [64, 64], activation = "tanh" }`; `hidden = []` is the
/// linear policy.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArchitectureSpec {
    /// Hidden-layer widths; empty for the linear (affine) policy.
    #[schemars(length(max = 16), inner(range(min = 1, max = 4096)))]
    pub hidden: Vec<usize>,
    /// Hidden-layer nonlinearity.
    #[serde(default)]
    pub activation: ActivationName,
}

/// A training architecture and its weight in q.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WeightedArchitecture {
    /// Hidden-layer widths; empty for the linear (affine) policy.
    #[schemars(length(max = 16), inner(range(min = 1, max = 4096)))]
    pub hidden: Vec<usize>,
    /// Hidden-layer nonlinearity.
    #[serde(default)]
    pub activation: ActivationName,
    /// Relative probability of this architecture in q (> 0; normalised over the list).
    #[serde(default = "defaults::one")]
    pub weight: f64,
}

/// Hidden-layer nonlinearity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ActivationName {
    /// tanh (the default).
    #[default]
    Tanh,
    /// max(0, x).
    Relu,
}

impl ArchitectureSpec {
    /// The policy room's architecture (the one conversion: labels and the lowering use it).
    pub fn to_architecture(&self) -> crate::policy::Architecture {
        crate::policy::Architecture {
            hidden: self.hidden.clone(),
            activation: match self.activation {
                ActivationName::Tanh => crate::policy::Activation::Tanh,
                ActivationName::Relu => crate::policy::Activation::Relu,
            },
        }
    }

    /// Table label (`linear`, `mlp(2,32)`, `mlp[64,32]`): `policy::Architecture::label`.
    pub fn label(&self) -> String {
        self.to_architecture().label()
    }
}

impl WeightedArchitecture {
    /// The architecture without its weight.
    pub fn architecture(&self) -> ArchitectureSpec {
        ArchitectureSpec {
            hidden: self.hidden.clone(),
            activation: self.activation,
        }
    }
}

impl PolicySpec {
    /// Validation architectures (defaults to the training list).
    pub fn validation_architectures(&self) -> Vec<ArchitectureSpec> {
        match &self.validation {
            Some(v) => v.clone(),
            None => self.train.iter().map(|w| w.architecture()).collect(),
        }
    }

    /// Whether `arch` is in the training list (else it is "unseen" in the test tables), by
    /// [`crate::policy::Architecture::same_network`].
    pub fn seen_in_training(&self, arch: &ArchitectureSpec) -> bool {
        let arch = arch.to_architecture();
        self.train
            .iter()
            .any(|w| w.architecture().to_architecture().same_network(&arch))
    }
}
