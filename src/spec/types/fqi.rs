//! `[dataset]` and `[fqi]`: the meta-dataset and the Fitted-Q Iteration grid.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::spec::defaults;

/// Meta-dataset collection: `sessions × steps` tuples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DatasetSpec {
    /// Learning sessions, each on a fresh task from `env.task` and policy from q.
    #[schemars(range(min = 1, max = 1000000))]
    pub sessions: usize,
    /// xTRPO updates per session; each yields one tuple ⟨φ_t, λ_t, l_t, φ_t+1⟩.
    #[schemars(range(min = 1, max = 1000000))]
    pub steps: usize,
}

impl DatasetSpec {
    /// Number of meta-transitions collected.
    pub fn tuples(&self) -> usize {
        self.sessions.saturating_mul(self.steps)
    }
}

/// Fitted-Q Iteration with Extra Trees; one model per (H, ψ) of the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FqiSpec {
    /// Grid of FQI horizons H (iterations), each ≥ 1. Default the prototype's [1, 3, 5].
    #[serde(default = "defaults::fqi_horizon")]
    #[schemars(inner(range(min = 1)), extend("uniqueItems" = true, "minItems" = 1))]
    pub horizon: Vec<usize>,
    /// Grid of Extra Trees minimum split sizes ψ, as a fraction of the samples in (0, 1].
    /// Default the prototype's [5e-5, 1e-3, 1e-2, 5e-2].
    #[serde(default = "defaults::fqi_min_split")]
    #[schemars(extend("uniqueItems" = true, "minItems" = 1))]
    pub min_split: Vec<f64>,
    /// Trees per Extra Trees ensemble. Default 50 (Ernst et al. 2005).
    #[serde(default = "defaults::trees")]
    #[schemars(range(min = 1, max = 1000000))]
    pub trees: usize,
    /// Features tried per split: `"all"` (the default: Geurts et al. 2006 for regression,
    /// and scikit-learn's), `"sqrt"`, or a count.
    #[serde(default)]
    pub max_features: MaxFeatures,
    /// Table 1 metafeatures the meta-model does not see (names as in `dataset.csv`, e.g.
    /// `"h_s_t"`): the FQI models are fitted, and the meta-model chooses λ, on the others.
    /// The meta-dataset still records all 20, so an ablation sweep (`"fqi.exclude_features" =
    /// [["h_s_t"], ["return_var"], …]`) shares it. Default none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schemars(extend("uniqueItems" = true))]
    pub exclude_features: Vec<String>,
}

impl Default for FqiSpec {
    /// The prototype's grid and forest (`spec/defaults.rs`), so that `[fqi]` may be left out.
    fn default() -> Self {
        FqiSpec {
            horizon: defaults::fqi_horizon(),
            min_split: defaults::fqi_min_split(),
            trees: defaults::trees(),
            max_features: MaxFeatures::default(),
            exclude_features: Vec::new(),
        }
    }
}

impl FqiSpec {
    /// The (H, ψ) grid in a fixed order: H ascending as written, then ψ as written.
    pub fn grid(&self) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        for &h in &self.horizon {
            for &psi in &self.min_split {
                out.push((h, psi));
            }
        }
        out
    }
}

/// Features tried per split.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MaxFeatures {
    /// All features.
    #[default]
    All,
    /// ⌈√d⌉ features.
    Sqrt,
    /// This many (capped at d).
    Count(usize),
}

impl MaxFeatures {
    /// Number of features tried out of `d`.
    pub fn resolve(self, d: usize) -> usize {
        match self {
            MaxFeatures::All => d,
            MaxFeatures::Sqrt => {
                let mut k = 0usize;
                while k * k < d {
                    k += 1;
                }
                k.max(1).min(d)
            }
            MaxFeatures::Count(k) => k.min(d),
        }
    }
}
