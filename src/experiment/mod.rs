//! The typed experiment: a validated spec lowered once ([`lower`]) into the settings every
//! later room reads — task distributions, architectures, the session's TRPO and metafeature
//! configurations, the λ range and grid Λ, the FQI candidates, the test methods and the claims.
//!
//! **Architecture Invariant:** nothing below the plan sees [`crate::spec::Spec`]. The plan,
//! the stages, the engine, the outcome and the report read an [`Experiment`]; only
//! [`lower`] reads the spec. The vocabulary here (methods, candidates, criteria, claims) stays
//! typed until the report renders it; [`Method::label`] and [`FqiCandidate::label`] are the
//! one spelling of a method or a model, used both as seed coordinates and as table names.

mod claims;
mod lower;

use serde::{Deserialize, Serialize};

pub use claims::{
    AggregateClaim, AggregateSettings, BaselineKind, BestBy, Claim, ClaimKind, ClaimTest, Delta,
    HoldsIf, Normalisation, Selector,
};
pub use lower::lower;

use crate::env::{EnvDef, TaskDist};
use crate::fqi::{ExtraTreesConfig, FqiConfig};
use crate::metafeatures::MetafeatureConfig;
use crate::policy::Architecture;
use crate::rng::Rng;
use crate::session::{SessionConfig, Uniform};
use crate::trpo::TrpoConfig;

/// A whole experiment, ready to plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// `spec.name`: names the results directory.
    pub name: String,
    /// The master seed of every random stream.
    pub seed: u64,
    /// Independent repetitions of collect → train → validate → meta test (≥ 1).
    pub replicates: usize,
    /// The resolved spec as canonical TOML (provenance only: hashed into the outcome and
    /// written into the manifest, read by no stage).
    pub spec_toml: String,
    /// The inner environment: built in, or a compiled model file.
    pub env: EnvDef,
    /// The model file's path as the spec named it (provenance only: the manifest records it
    /// with the digest of the text, which the plan keys hash).
    pub env_model: Option<String>,
    /// Training, validation and test task distributions.
    pub tasks: Tasks,
    /// What every learning session shares, whatever its stage.
    pub session: SessionSettings,
    /// The policy architectures of training (q), validation and test.
    pub architectures: Architectures,
    /// The λ range of the meta-dataset's exploration and of random-λ tests.
    pub lambda: LambdaRange,
    /// The meta-action grid Λ of the argmax, ascending.
    pub grid: Vec<f64>,
    /// The meta-dataset: `sessions` sessions of `steps` updates.
    pub dataset: DatasetSettings,
    /// The FQI grid and its forests.
    pub fqi: FqiSettings,
    /// How the candidates are scored to choose the model (and the best fixed λ).
    pub validation: ValidationSettings,
    /// The meta-test: methods compared on every test architecture.
    pub test: TestSettings,
    /// Statements the results must satisfy, in spec order.
    pub claims: Vec<Claim>,
    /// How the report aggregates the test scores (read by the report only).
    pub aggregates: AggregateSettings,
}

/// The three task distributions (validation and test default to training in the spec).
#[derive(Clone, Debug, PartialEq)]
pub struct Tasks {
    pub train: TaskDist,
    pub validation: TaskDist,
    pub test: TaskDist,
}

/// What every learning session reads: batch size, horizon, discount, the inner update, the
/// metafeature estimators and the initial Gaussian policy.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionSettings {
    /// Trajectories per batch N.
    pub trajectories: usize,
    /// Episode horizon T.
    pub horizon: usize,
    /// Inner discount γ.
    pub gamma: f64,
    /// The (x)TRPO update's settings other than λ.
    pub trpo: TrpoConfig,
    /// The metafeature estimators.
    pub metafeatures: MetafeatureConfig,
    /// Initial action mean, in action units, for every action dimension.
    pub init_mean: f64,
    /// Initial action standard deviation, in action units.
    pub init_std: f64,
}

impl SessionSettings {
    /// The session loop's configuration for sessions of `steps` updates (`record_features`:
    /// record φ at every step and after the last update, which only the meta-dataset needs).
    pub fn config(&self, steps: usize, record_features: bool) -> SessionConfig {
        SessionConfig {
            steps,
            trajectories: self.trajectories,
            horizon: self.horizon,
            gamma: self.gamma,
            trpo: self.trpo.clone(),
            metafeatures: self.metafeatures.clone(),
            record_features,
        }
    }
}

/// A training architecture and its (unnormalised) weight in q.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightedArchitecture {
    pub architecture: Architecture,
    pub weight: f64,
}

/// A test architecture and whether training saw it.
#[derive(Clone, Debug, PartialEq)]
pub struct TestArchitecture {
    pub architecture: Architecture,
    /// In the training list (same widths; same activation when there is a hidden layer).
    pub seen_in_training: bool,
}

/// The policy architectures of each stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Architectures {
    /// q: the meta-dataset draws a session's architecture from these weights.
    pub train: Vec<WeightedArchitecture>,
    /// Validation architectures (the training list when the spec gives none).
    pub validation: Vec<Architecture>,
    /// Test architectures, seen in training or not.
    pub test: Vec<TestArchitecture>,
}

impl Architectures {
    /// Draws an index into the training list from q with one uniform draw: the first index
    /// whose cumulative normalised weight exceeds it (the last one for rounding leftovers).
    pub fn sample_train(&self, rng: &mut Rng) -> usize {
        let u = rng.uniform01();
        let total: f64 = self.train.iter().map(|w| w.weight).sum();
        let mut acc = 0.0;
        for (i, w) in self.train.iter().enumerate() {
            acc += w.weight / total;
            if u < acc {
                return i;
            }
        }
        self.train.len().saturating_sub(1)
    }
}

/// The λ range [min, max], sampled uniformly or uniformly in log λ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LambdaRange {
    pub min: f64,
    pub max: f64,
    /// Log-uniform rather than uniform.
    pub log: bool,
}

impl LambdaRange {
    /// The chooser that draws λ_t from this range with its own stream.
    pub fn chooser(&self, seed: u64) -> Uniform {
        Uniform {
            min: self.min,
            max: self.max,
            log: self.log,
            rng: Rng::new(seed),
        }
    }
}

/// Meta-dataset collection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DatasetSettings {
    /// Learning sessions, each from a fresh task, architecture and policy.
    pub sessions: usize,
    /// Updates per session (tuples per session).
    pub steps: usize,
}

/// One FQI model of the grid: Q̂_H with Extra Trees of min-split ψ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FqiCandidate {
    /// H, the FQI iterations.
    pub horizon: usize,
    /// ψ, the Extra Trees' min-split fraction.
    pub min_split: f64,
}

impl FqiCandidate {
    /// Table name and seed coordinate: `fqi(3,0.001)` (floats in shortest round-trip form).
    pub fn label(&self) -> String {
        format!("fqi({},{})", self.horizon, self.min_split)
    }
}

/// The FQI grid and the settings its models share.
#[derive(Clone, Debug, PartialEq)]
pub struct FqiSettings {
    /// The (H, ψ) grid, H outer, ψ inner (the order of the train jobs and model indices).
    pub candidates: Vec<FqiCandidate>,
    /// Trees per forest.
    pub trees: usize,
    /// Features tried per split (resolved against the model's inputs: the metafeatures it
    /// sees + log λ).
    pub max_features: usize,
    /// Indices (into Table 1's 20) of the metafeatures the meta-model sees, ascending; all
    /// 20 unless `fqi.exclude_features` drops some.
    pub inputs: Vec<usize>,
    /// Meta-discount γ̃.
    pub discount: f64,
}

impl FqiSettings {
    /// φ restricted to the model's inputs.
    pub fn project(&self, phi: &[f64]) -> Vec<f64> {
        self.inputs
            .iter()
            .map(|&i| phi.get(i).copied().unwrap_or(f64::NAN))
            .collect()
    }

    /// Whether the model sees every metafeature (nothing to project).
    pub fn sees_all(&self) -> bool {
        self.inputs.len() == crate::metafeatures::COUNT
    }

    /// The FQI room's configuration of `candidate`.
    pub fn config(&self, candidate: &FqiCandidate) -> FqiConfig {
        FqiConfig {
            horizon: candidate.horizon,
            forest: ExtraTreesConfig {
                trees: self.trees,
                min_split: candidate.min_split,
                max_features: self.max_features,
            },
            discount: self.discount,
        }
    }
}

/// How a session is scored (validation choice, claims, best fixed λ).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// The mean of the learning curve Ĵ(B_0..B_T).
    MeanReturn,
    /// Ĵ(B_T).
    FinalReturn,
}

impl Criterion {
    /// The spec spelling (`mean_return`).
    pub fn name(self) -> &'static str {
        match self {
            Criterion::MeanReturn => "mean_return",
            Criterion::FinalReturn => "final_return",
        }
    }
}

/// Meta-validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidationSettings {
    /// Validation tasks.
    pub tasks: usize,
    /// Runs per (task, architecture).
    pub runs: usize,
    /// Updates per session.
    pub steps: usize,
    /// The score the model (and the best fixed λ) is chosen by.
    pub criterion: Criterion,
}

/// How a test (or validation) session chooses λ_t.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// argmax over Λ of the chosen FQI model.
    Meta,
    /// A constant λ.
    Fixed(f64),
    /// λ_t drawn from the λ range, as in the meta-dataset.
    Random,
    /// λ_t = λ0·κ^t.
    Schedule { lambda0: f64, kappa: f64 },
}

impl Method {
    /// Table name and seed coordinate: `meta`, `fixed:0.01`, `random`, `schedule:1x0.9`
    /// (floats in Rust's shortest round-trip form).
    pub fn label(&self) -> String {
        match self {
            Method::Meta => "meta".to_string(),
            Method::Fixed(l) => format!("fixed:{l}"),
            Method::Random => "random".to_string(),
            Method::Schedule { lambda0, kappa } => format!("schedule:{lambda0}x{kappa}"),
        }
    }

    /// The method of a [`Method::label`] (its inverse; `None` for any other text).
    pub fn from_label(label: &str) -> Option<Method> {
        let float = |t: &str| t.parse::<f64>().ok().filter(|x| x.is_finite());
        match label {
            "meta" => Some(Method::Meta),
            "random" => Some(Method::Random),
            _ => {
                if let Some(l) = label.strip_prefix("fixed:") {
                    return float(l).map(Method::Fixed);
                }
                let (l0, k) = label.strip_prefix("schedule:")?.split_once('x')?;
                Some(Method::Schedule {
                    lambda0: float(l0)?,
                    kappa: float(k)?,
                })
            }
        }
    }

    /// The λ of a fixed-λ method.
    pub fn fixed_lambda(&self) -> Option<f64> {
        match self {
            Method::Fixed(l) => Some(*l),
            _ => None,
        }
    }
}

/// What drives a validation session: an FQI model of the grid or a fixed λ of the test's
/// baselines (so that the best fixed λ "on validation" is chosen like the model).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Candidate {
    /// Model number `index` of [`FqiSettings::candidates`], (H, ψ) = `fqi`.
    Model { index: usize, fqi: FqiCandidate },
    /// A fixed λ of [`TestSettings::fixed`].
    Fixed(f64),
}

impl Candidate {
    /// Table name and seed coordinate: `fqi(3,0.001)` or `fixed:0.1`.
    pub fn label(&self) -> String {
        match self {
            Candidate::Model { fqi, .. } => fqi.label(),
            Candidate::Fixed(l) => Method::Fixed(*l).label(),
        }
    }
}

/// The meta-test.
#[derive(Clone, Debug, PartialEq)]
pub struct TestSettings {
    /// Runs per architecture (each run: one task, one initial policy, one rollout noise
    /// shared by every method).
    pub runs: usize,
    /// Updates per session.
    pub steps: usize,
    /// The fixed-λ baselines, in spec order (also validation candidates).
    pub fixed: Vec<f64>,
    /// Every method, in table order: meta, fixed λ, random (when enabled), schedules.
    pub methods: Vec<Method>,
    /// Confidence level of every interval of the report.
    pub ci_level: f64,
}
