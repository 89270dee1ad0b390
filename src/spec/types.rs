//! The data model of a trmeta spec: one struct per TOML table.
//!
//! Every struct denies unknown fields, so a typo is an error with the nearest valid key.
//! Every field's doc comment is its description in the JSON Schema (`trmeta schema`).
//! Values that have more than one TOML form (a task parameter that is a constant or a
//! distribution, the λ grid as a list or a log-spaced range, …) have hand-written
//! `Deserialize`/`Serialize`/`JsonSchema` impls in this file, so that errors stay precise.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::rng::Rng;

/// A whole experiment: meta-task distributions, policies, inner and meta learners, the
/// meta-dataset, FQI grid, validation, test, and the claims its results must satisfy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Short identifier of the experiment; names the results directory `results/<name>/`.
    pub name: String,
    /// Master seed: every random stream of the experiment is derived from it and a job's
    /// coordinates (see `src/seed.rs`).
    pub seed: u64,
    /// Free-text description shown in reports.
    #[serde(default)]
    pub description: String,
    /// The inner environment and its task distributions (the paper's (𝓜, p)).
    pub env: EnvSpec,
    /// The policy space and its distributions (the paper's (Π, q)).
    pub policy: PolicySpec,
    /// The inner learner: one (x)TRPO update per meta-step.
    pub inner: InnerSpec,
    /// The meta-MDP: λ range, meta-action grid Λ, metafeature estimator settings.
    pub meta: MetaSpec,
    /// Meta-dataset collection: learning sessions with λ_t drawn from the λ range.
    pub dataset: DatasetSpec,
    /// Fitted-Q Iteration over the meta-dataset: the (H, ψ) grid and the Extra Trees.
    pub fqi: FqiSpec,
    /// Meta-validation: how each FQI model is scored to choose (H, ψ).
    pub validation: ValidationSpec,
    /// Meta-test: the chosen model against fixed-λ, random-λ and schedule baselines.
    pub test: TestSpec,
    /// Statements the results must satisfy, evaluated after the test stage.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub claims: Vec<ClaimSpec>,
    /// Named partial specs (`[profiles.smoke]`, `[profiles.paper]`, …) deep-merged over the
    /// spec by `--profile NAME`: tables merge key by key, any other value (arrays included)
    /// replaces. A resolved spec has this table removed (it is empty).
    #[serde(default, skip_serializing)]
    #[schemars(schema_with = "profiles_schema")]
    pub profiles: BTreeMap<String, serde_json::Value>,
}

fn profiles_schema(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "description": "Named partial specs (`[profiles.smoke]`, `[profiles.paper]`, ...) deep-merged over the spec by `--profile NAME`: tables merge key by key, any other value (arrays included) replaces.",
        "type": "object",
        "additionalProperties": { "type": "object" }
    })
}

// ---------------------------------------------------------------------------------------
// [env]
// ---------------------------------------------------------------------------------------

/// The inner environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EnvSpec {
    /// Which environment: `elikoeidis`, `minigolf` or `cartpole`.
    pub kind: EnvKindName,
    /// Steps per trajectory (episode length cap).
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
        match self {
            EnvKindName::Elikoeidis => &["c1", "c2", "c3", "c4", "action_max"],
            EnvKindName::Minigolf => &["putter_length", "friction", "hole_size", "noise_scale"],
            EnvKindName::Cartpole => &["pole_mass", "pole_length", "cart_mass", "force_mag"],
        }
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

/// Draws one task: every parameter in the given order from its distribution.
pub fn sample_task(dist: &[(String, ParamDist)], rng: &mut Rng) -> Vec<(String, f64)> {
    dist.iter()
        .map(|(n, d)| (n.clone(), d.sample(rng)))
        .collect()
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

impl ParamDist {
    /// One draw. A constant consumes no randomness.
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

    /// Whether it is a constant.
    pub fn is_const(&self) -> bool {
        matches!(self, ParamDist::Const(_))
    }
}

/// The keys of the table forms of a distribution.
const DIST_KEYS: &[&str] = &["uniform", "log_uniform", "choice"];

/// The table forms of a distribution, `{ uniform = [a, b] }` etc. (serialization only).
#[derive(Serialize)]
#[serde(rename_all = "snake_case")]
enum DistForm {
    Uniform([f64; 2]),
    LogUniform([f64; 2]),
    Choice(Vec<f64>),
}

/// Reads a table key that must be one of `keys` (so that an unknown key is reported at the
/// key, with the nearest valid one).
struct KeyOneOf(&'static [&'static str]);

impl<'de> de::DeserializeSeed<'de> for KeyOneOf {
    type Value = &'static str;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<&'static str, D::Error> {
        let k = String::deserialize(d)?;
        match self.0.iter().find(|c| **c == k) {
            Some(c) => Ok(c),
            None => Err(de::Error::unknown_field(&k, self.0)),
        }
    }
}

impl Serialize for ParamDist {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ParamDist::Const(v) => s.serialize_f64(*v),
            ParamDist::Uniform(a, b) => DistForm::Uniform([*a, *b]).serialize(s),
            ParamDist::LogUniform(a, b) => DistForm::LogUniform([*a, *b]).serialize(s),
            ParamDist::Choice(vs) => DistForm::Choice(vs.clone()).serialize(s),
        }
    }
}

struct ParamDistVisitor;

impl<'de> Visitor<'de> for ParamDistVisitor {
    type Value = ParamDist;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or one of `{ uniform = [a, b] }`, `{ log_uniform = [a, b] }`, `{ choice = [..] }`")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<ParamDist, E> {
        Ok(ParamDist::Const(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<ParamDist, E> {
        Ok(ParamDist::Const(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<ParamDist, E> {
        Ok(ParamDist::Const(v as f64))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ParamDist, A::Error> {
        let Some(key) = map.next_key_seed(KeyOneOf(DIST_KEYS))? else {
            return Err(de::Error::custom(
                "empty table: expected `{ uniform = [a, b] }`, `{ log_uniform = [a, b] }` or `{ choice = [..] }`",
            ));
        };
        let d = match key {
            "uniform" => {
                let [a, b]: [f64; 2] = map.next_value()?;
                ParamDist::Uniform(a, b)
            }
            "log_uniform" => {
                let [a, b]: [f64; 2] = map.next_value()?;
                ParamDist::LogUniform(a, b)
            }
            _ => ParamDist::Choice(map.next_value()?),
        };
        if let Some(extra) = map.next_key::<String>()? {
            return Err(de::Error::custom(format!(
                "a distribution has exactly one key; found `{key}` and `{extra}`"
            )));
        }
        Ok(d)
    }
}

impl<'de> Deserialize<'de> for ParamDist {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ParamDistVisitor)
    }
}

impl Serialize for TaskParam {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            TaskParam::Scalar(d) => d.serialize(s),
            TaskParam::Vector(ds) => ds.serialize(s),
        }
    }
}

struct TaskParamVisitor;

impl<'de> Visitor<'de> for TaskParamVisitor {
    type Value = TaskParam;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number, a distribution table (`{ uniform = [a, b] }`, `{ log_uniform = [a, b] }`, `{ choice = [..] }`) or a list of those")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<TaskParam, E> {
        Ok(TaskParam::Scalar(ParamDist::Const(v)))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<TaskParam, E> {
        Ok(TaskParam::Scalar(ParamDist::Const(v as f64)))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<TaskParam, E> {
        Ok(TaskParam::Scalar(ParamDist::Const(v as f64)))
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<TaskParam, A::Error> {
        ParamDistVisitor.visit_map(map).map(TaskParam::Scalar)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<TaskParam, A::Error> {
        let mut out = Vec::new();
        while let Some(d) = seq.next_element::<ParamDist>()? {
            out.push(d);
        }
        Ok(TaskParam::Vector(out))
    }
}

impl<'de> Deserialize<'de> for TaskParam {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(TaskParamVisitor)
    }
}

fn pair_schema(what: &str) -> serde_json::Value {
    serde_json::json!({
        "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 2,
        "description": what
    })
}

impl JsonSchema for ParamDist {
    fn schema_name() -> Cow<'static, str> {
        "ParamDist".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "A constant, or a distribution: `{ uniform = [a, b] }`, `{ log_uniform = [a, b] }` (0 < a), `{ choice = [..] }`.",
            "oneOf": [
                { "type": "number", "description": "A constant." },
                { "type": "object", "additionalProperties": false, "required": ["uniform"],
                  "properties": { "uniform": pair_schema("Uniform on [a, b], a < b.") } },
                { "type": "object", "additionalProperties": false, "required": ["log_uniform"],
                  "properties": { "log_uniform": pair_schema("Log-uniform on [a, b], 0 < a < b.") } },
                { "type": "object", "additionalProperties": false, "required": ["choice"],
                  "properties": { "choice": { "type": "array", "items": { "type": "number" }, "minItems": 1,
                                              "description": "Uniform over these values." } } }
            ]
        })
    }
}

impl JsonSchema for TaskParam {
    fn schema_name() -> Cow<'static, str> {
        "TaskParam".into()
    }
    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let one = generator.subschema_for::<ParamDist>();
        json_schema!({
            "description": "A task parameter: a constant or distribution, or (for a vector parameter such as Elikoeidis' `c`) a list of them.",
            "anyOf": [ one, { "type": "array", "items": one } ]
        })
    }
}

// ---------------------------------------------------------------------------------------
// [policy]
// ---------------------------------------------------------------------------------------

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
    pub hidden: Vec<usize>,
    /// Hidden-layer nonlinearity.
    #[serde(default)]
    pub activation: ActivationName,
    /// Relative probability of this architecture in q (> 0; normalised over the list).
    #[serde(default = "one")]
    pub weight: f64,
}

fn one() -> f64 {
    1.0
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

impl ActivationName {
    /// The policy room's enum.
    pub fn to_activation(self) -> crate::policy::Activation {
        match self {
            ActivationName::Tanh => crate::policy::Activation::Tanh,
            ActivationName::Relu => crate::policy::Activation::Relu,
        }
    }
}

impl ArchitectureSpec {
    /// The policy room's architecture.
    pub fn to_architecture(&self) -> crate::policy::Architecture {
        crate::policy::Architecture {
            hidden: self.hidden.clone(),
            activation: self.activation.to_activation(),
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
    /// Architectures of the training list, in order.
    pub fn training_architectures(&self) -> Vec<ArchitectureSpec> {
        self.train.iter().map(|w| w.architecture()).collect()
    }

    /// Normalised weights of q, in the order of the training list.
    pub fn training_weights(&self) -> Vec<f64> {
        let total: f64 = self.train.iter().map(|w| w.weight).sum();
        self.train.iter().map(|w| w.weight / total).collect()
    }

    /// Draws an index into the training list from q (one uniform draw).
    pub fn sample_training_index(&self, rng: &mut Rng) -> usize {
        let u = rng.uniform01();
        let mut acc = 0.0;
        let w = self.training_weights();
        for (i, p) in w.iter().enumerate() {
            acc += p;
            if u < acc {
                return i;
            }
        }
        w.len().saturating_sub(1)
    }

    /// Validation architectures (defaults to the training list).
    pub fn validation_architectures(&self) -> Vec<ArchitectureSpec> {
        match &self.validation {
            Some(v) => v.clone(),
            None => self.training_architectures(),
        }
    }

    /// Whether `arch` is in the training list (else it is "unseen" in the test tables).
    /// Activations are compared only when there is a hidden layer.
    pub fn seen_in_training(&self, arch: &crate::policy::Architecture) -> bool {
        self.train.iter().any(|w| {
            w.hidden == arch.hidden
                && (w.hidden.is_empty() || w.activation.to_activation() == arch.activation)
        })
    }

    /// [`PolicySpec::seen_in_training`] for a spec architecture.
    pub fn spec_seen_in_training(&self, arch: &ArchitectureSpec) -> bool {
        self.seen_in_training(&arch.to_architecture())
    }
}

// ---------------------------------------------------------------------------------------
// [inner]
// ---------------------------------------------------------------------------------------

/// The inner learner: one (x)TRPO update per meta-step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InnerSpec {
    /// `xtrpo` (the paper's update rule: the line search only enforces KL ≤ λ) or `trpo`
    /// (it also requires the surrogate to improve).
    pub algorithm: AlgorithmName,
    /// Trajectories per batch N (the paper: 8 for Elikoeidis, 64 otherwise).
    pub trajectories: usize,
    /// Conjugate-gradient iterations for the natural-gradient direction.
    pub cg_iterations: usize,
    /// Damping added to the Fisher-vector product (F + δI) v.
    pub cg_damping: f64,
    /// CG stops early when the squared residual falls below this.
    #[serde(default = "default_cg_tolerance")]
    pub cg_tolerance: f64,
    /// Maximum backtracking halvings of the step in the line search.
    pub line_search_steps: usize,
    /// λ of generalised advantage estimation (1 = Monte-Carlo returns), in [0, 1].
    pub gae_lambda: f64,
    /// Value baseline subtracted in the advantages: `none` or `linear`.
    pub baseline: BaselineName,
}

fn default_cg_tolerance() -> f64 {
    1e-10
}

/// TRPO variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AlgorithmName {
    /// Line search until KL ≤ λ and the surrogate improves.
    Trpo,
    /// Line search until KL ≤ λ only (§3.1).
    Xtrpo,
}

/// Value baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BaselineName {
    /// No baseline.
    None,
    /// A linear value function of time-augmented state features, refit per batch.
    Linear,
}

impl InnerSpec {
    /// The TRPO room's configuration.
    pub fn to_trpo_config(&self) -> crate::trpo::TrpoConfig {
        crate::trpo::TrpoConfig {
            algorithm: match self.algorithm {
                AlgorithmName::Trpo => crate::trpo::Algorithm::Trpo,
                AlgorithmName::Xtrpo => crate::trpo::Algorithm::Xtrpo,
            },
            cg_iterations: self.cg_iterations,
            cg_damping: self.cg_damping,
            cg_tolerance: self.cg_tolerance,
            line_search_steps: self.line_search_steps,
            gae_lambda: self.gae_lambda,
            baseline: match self.baseline {
                BaselineName::None => crate::trpo::Baseline::None,
                BaselineName::Linear => crate::trpo::Baseline::Linear,
            },
        }
    }
}

// ---------------------------------------------------------------------------------------
// [meta]
// ---------------------------------------------------------------------------------------

/// The meta-MDP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MetaSpec {
    /// Smallest trust region λ (KL bound) sampled in the meta-dataset (> 0).
    pub lambda_min: f64,
    /// Largest trust region λ sampled in the meta-dataset (> lambda_min).
    pub lambda_max: f64,
    /// How λ_t is drawn in the meta-dataset: `uniform` or `log_uniform` on [min, max].
    pub sampling: SamplingName,
    /// The discrete meta-action grid Λ of the argmax: an explicit list `[0.01, 0.1, 1]` or
    /// `{ log_space = { min = 0.01, max = 1, count = 13 } }`. Every value must lie in
    /// [lambda_min, lambda_max].
    pub grid: LambdaGrid,
    /// k of the k-nearest-neighbour entropy and divergence estimators.
    pub knn_k: usize,
    /// At most this many samples enter each metafeature estimate (subsampled beyond).
    pub sample_cap: usize,
    /// Meta-discount γ̃ of FQI, in (0, 1] (the paper: 1).
    #[serde(default = "one")]
    pub discount: f64,
}

/// How λ_t is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SamplingName {
    /// Uniform on [min, max].
    Uniform,
    /// Uniform in log λ on [min, max].
    LogUniform,
}

impl MetaSpec {
    /// The meta-action grid Λ, ascending as written (log-space endpoints exact).
    pub fn lambda_grid(&self) -> Vec<f64> {
        self.grid.values()
    }

    /// One draw of λ_t for the meta-dataset.
    pub fn sample_lambda(&self, rng: &mut Rng) -> f64 {
        match self.sampling {
            SamplingName::Uniform => rng.uniform(self.lambda_min, self.lambda_max),
            SamplingName::LogUniform => rng.log_uniform(self.lambda_min, self.lambda_max),
        }
    }
}

/// The meta-action grid Λ.
#[derive(Clone, Debug, PartialEq)]
pub enum LambdaGrid {
    /// Explicit values.
    List(Vec<f64>),
    /// `count` values log-spaced from `min` to `max` inclusive.
    LogSpace(LogSpace),
}

/// `count` log-spaced values from `min` to `max`, both included.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LogSpace {
    /// First value (> 0).
    pub min: f64,
    /// Last value (> min).
    pub max: f64,
    /// Number of values (≥ 2).
    pub count: usize,
}

impl LogSpace {
    /// The values: min·(max/min)^(i/(count−1)), with the endpoints exact.
    pub fn values(&self) -> Vec<f64> {
        if self.count == 0 {
            return Vec::new();
        }
        if self.count == 1 {
            return vec![self.min];
        }
        let (lo, hi) = (libm::log10(self.min), libm::log10(self.max));
        let n = (self.count - 1) as f64;
        (0..self.count)
            .map(|i| {
                if i == 0 {
                    self.min
                } else if i == self.count - 1 {
                    self.max
                } else {
                    libm::pow(10.0, lo + (hi - lo) * (i as f64) / n)
                }
            })
            .collect()
    }
}

impl LambdaGrid {
    /// The grid's values.
    pub fn values(&self) -> Vec<f64> {
        match self {
            LambdaGrid::List(v) => v.clone(),
            LambdaGrid::LogSpace(l) => l.values(),
        }
    }
}

#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct LogSpaceForm {
    log_space: LogSpace,
}

impl Serialize for LambdaGrid {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            LambdaGrid::List(v) => v.serialize(s),
            LambdaGrid::LogSpace(l) => LogSpaceForm {
                log_space: l.clone(),
            }
            .serialize(s),
        }
    }
}

struct LambdaGridVisitor;

impl<'de> Visitor<'de> for LambdaGridVisitor {
    type Value = LambdaGrid;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of numbers or `{ log_space = { min = .., max = .., count = .. } }`")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<LambdaGrid, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = seq.next_element::<f64>()? {
            out.push(v);
        }
        Ok(LambdaGrid::List(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<LambdaGrid, A::Error> {
        let form = LogSpaceForm::deserialize(de::value::MapAccessDeserializer::new(map))?;
        Ok(LambdaGrid::LogSpace(form.log_space))
    }
}

impl<'de> Deserialize<'de> for LambdaGrid {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(LambdaGridVisitor)
    }
}

impl JsonSchema for LambdaGrid {
    fn schema_name() -> Cow<'static, str> {
        "LambdaGrid".into()
    }
    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let ls = generator.subschema_for::<LogSpace>();
        json_schema!({
            "description": "The meta-action grid Λ: explicit values, or `{ log_space = { min, max, count } }`.",
            "anyOf": [
                { "type": "array", "items": { "type": "number" }, "minItems": 1 },
                { "type": "object", "additionalProperties": false, "required": ["log_space"],
                  "properties": { "log_space": ls } }
            ]
        })
    }
}

// ---------------------------------------------------------------------------------------
// [dataset], [fqi]
// ---------------------------------------------------------------------------------------

/// Meta-dataset collection: `sessions × steps` tuples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DatasetSpec {
    /// Learning sessions, each on a fresh task from `env.task` and policy from q.
    pub sessions: usize,
    /// xTRPO updates per session; each yields one tuple ⟨φ_t, λ_t, l_t, φ_t+1⟩.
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
    /// Grid of FQI horizons H (iterations), each ≥ 1.
    pub horizon: Vec<usize>,
    /// Grid of Extra Trees minimum split sizes ψ, as a fraction of the samples in (0, 1).
    pub min_split: Vec<f64>,
    /// Trees per Extra Trees ensemble.
    pub trees: usize,
    /// Features tried per split: `"all"` (scikit-learn's regression default), `"sqrt"`, or
    /// a count.
    #[serde(default)]
    pub max_features: MaxFeatures,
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

impl Serialize for MaxFeatures {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            MaxFeatures::All => s.serialize_str("all"),
            MaxFeatures::Sqrt => s.serialize_str("sqrt"),
            MaxFeatures::Count(k) => s.serialize_u64(*k as u64),
        }
    }
}

struct MaxFeaturesVisitor;

impl Visitor<'_> for MaxFeaturesVisitor {
    type Value = MaxFeatures;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("`\"all\"`, `\"sqrt\"` or a positive integer")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<MaxFeatures, E> {
        match v {
            "all" => Ok(MaxFeatures::All),
            "sqrt" => Ok(MaxFeatures::Sqrt),
            _ => Err(E::unknown_variant(v, &["all", "sqrt"])),
        }
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<MaxFeatures, E> {
        if v >= 0 {
            Ok(MaxFeatures::Count(v as usize))
        } else {
            Err(E::invalid_value(de::Unexpected::Signed(v), &self))
        }
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<MaxFeatures, E> {
        Ok(MaxFeatures::Count(v as usize))
    }
}

impl<'de> Deserialize<'de> for MaxFeatures {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(MaxFeaturesVisitor)
    }
}

impl JsonSchema for MaxFeatures {
    fn schema_name() -> Cow<'static, str> {
        "MaxFeatures".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "Features tried per split: \"all\", \"sqrt\", or a count.",
            "anyOf": [ { "enum": ["all", "sqrt"] }, { "type": "integer", "minimum": 1 } ]
        })
    }
}

// ---------------------------------------------------------------------------------------
// [validation], [test]
// ---------------------------------------------------------------------------------------

/// Meta-validation of the FQI grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ValidationSpec {
    /// Validation tasks drawn from `env.validation_task`.
    pub tasks: usize,
    /// Learning sessions per (validation task, validation architecture) and model.
    pub runs: usize,
    /// xTRPO updates per validation session.
    pub steps: usize,
    /// Score of a model: `mean_return` (mean over the learning curve) or `final_return`.
    pub criterion: CriterionName,
}

/// How a learning curve is scored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CriterionName {
    /// Mean of the returns over all steps of the curve (area under it).
    MeanReturn,
    /// Return after the last update.
    FinalReturn,
}

/// Meta-test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TestSpec {
    /// Runs per test architecture (the paper: 30); run r uses the same task, initial policy
    /// and rollout noise for every method.
    pub runs: usize,
    /// xTRPO updates per test session (Cartpole: 45, beyond the 15 of the dataset).
    pub steps: usize,
    /// Fixed-λ baselines: one method `fixed:<λ>` per value.
    pub fixed: Vec<f64>,
    /// Whether to run the random-λ baseline (λ_t drawn as in the dataset).
    #[serde(default = "yes")]
    pub random: bool,
    /// Decaying-schedule baselines λ_t = λ0·κ^t.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub schedule: Vec<ScheduleSpec>,
    /// Confidence level of the Student-t intervals, in (0, 1) (the paper: 0.90).
    #[serde(default = "default_ci_level")]
    pub ci_level: f64,
}

fn yes() -> bool {
    true
}

fn default_ci_level() -> f64 {
    0.90
}

/// One decaying schedule λ_t = λ0·κ^t.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScheduleSpec {
    /// λ at step 0 (> 0).
    pub lambda0: f64,
    /// Decay factor κ per step, in (0, 1].
    pub kappa: f64,
}

impl ScheduleSpec {
    /// λ at step t.
    pub fn lambda_at(&self, t: usize) -> f64 {
        self.lambda0 * libm::pow(self.kappa, t as f64)
    }

    /// Method name in tables: `schedule:<λ0>x<κ>`.
    pub fn method_name(&self) -> String {
        format!("schedule:{}x{}", self.lambda0, self.kappa)
    }
}

// ---------------------------------------------------------------------------------------
// [[claims]]
// ---------------------------------------------------------------------------------------

/// A statement the test results must satisfy, per selected architecture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClaimSpec {
    /// What is compared (see `ClaimKind`).
    pub kind: ClaimKind,
    /// Which test architectures: `"all"`, `"seen"`, `"unseen"`, or a list of labels
    /// (`["linear", "mlp(2,32)"]`).
    #[serde(default)]
    pub architectures: ArchitectureSelector,
    /// The score compared: `mean_return` over the curve or `final_return`.
    #[serde(default = "default_metric")]
    pub metric: CriterionName,
    /// Slack granted to meta: `"ci_half_width"` (the compared baseline's CI half-width) or
    /// a non-negative number in return units.
    #[serde(default)]
    pub margin: Margin,
    /// Which fixed λ is "best": chosen on `validation` or, stricter, on `test`.
    #[serde(default)]
    pub best_by: BestBy,
    /// A failing required claim makes `trmeta run` exit 1 (after writing everything).
    #[serde(default = "yes")]
    pub required: bool,
    /// Why the claim is made (shown in claims.md).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

fn default_metric() -> CriterionName {
    CriterionName::MeanReturn
}

/// The comparisons a claim can make.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    /// meta ≥ best fixed λ − margin.
    MetaGeBestFixed,
    /// meta ≥ random λ − margin.
    MetaGeRandom,
    /// The paired difference meta − best fixed has its CI entirely above 0 (margin unused).
    MetaBeatsBestFixed,
}

/// Which fixed λ is the best baseline.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BestBy {
    /// Best on the validation tasks (a fair baseline chosen like the meta-model).
    #[default]
    Validation,
    /// Best on the test runs themselves (the paper's stricter comparison).
    Test,
}

/// Slack granted to meta in a claim.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Margin {
    /// The compared baseline's CI half-width.
    #[default]
    CiHalfWidth,
    /// A fixed amount in return units.
    Absolute(f64),
}

impl Serialize for Margin {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Margin::CiHalfWidth => s.serialize_str("ci_half_width"),
            Margin::Absolute(v) => s.serialize_f64(*v),
        }
    }
}

struct MarginVisitor;

impl Visitor<'_> for MarginVisitor {
    type Value = Margin;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("`\"ci_half_width\"` or a non-negative number")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Margin, E> {
        match v {
            "ci_half_width" => Ok(Margin::CiHalfWidth),
            _ => Err(E::unknown_variant(v, &["ci_half_width"])),
        }
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Margin, E> {
        Ok(Margin::Absolute(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Margin, E> {
        Ok(Margin::Absolute(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Margin, E> {
        Ok(Margin::Absolute(v as f64))
    }
}

impl<'de> Deserialize<'de> for Margin {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(MarginVisitor)
    }
}

impl JsonSchema for Margin {
    fn schema_name() -> Cow<'static, str> {
        "Margin".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "\"ci_half_width\" or a non-negative number in return units.",
            "anyOf": [ { "const": "ci_half_width" }, { "type": "number", "minimum": 0 } ]
        })
    }
}

/// A selection of test architectures.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum ArchitectureSelector {
    /// Every test architecture.
    #[default]
    All,
    /// Test architectures present in the training list.
    Seen,
    /// Test architectures absent from the training list.
    Unseen,
    /// These labels (`linear`, `mlp(2,32)`, …).
    Labels(Vec<String>),
}

impl ArchitectureSelector {
    /// Whether the test architecture `arch` is selected.
    pub fn selects(&self, policy: &PolicySpec, arch: &ArchitectureSpec) -> bool {
        match self {
            ArchitectureSelector::All => true,
            ArchitectureSelector::Seen => policy.spec_seen_in_training(arch),
            ArchitectureSelector::Unseen => !policy.spec_seen_in_training(arch),
            ArchitectureSelector::Labels(ls) => ls.iter().any(|l| *l == arch.label()),
        }
    }
}

impl Serialize for ArchitectureSelector {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ArchitectureSelector::All => s.serialize_str("all"),
            ArchitectureSelector::Seen => s.serialize_str("seen"),
            ArchitectureSelector::Unseen => s.serialize_str("unseen"),
            ArchitectureSelector::Labels(ls) => ls.serialize(s),
        }
    }
}

struct SelectorVisitor;

impl<'de> Visitor<'de> for SelectorVisitor {
    type Value = ArchitectureSelector;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("`\"all\"`, `\"seen\"`, `\"unseen\"` or a list of architecture labels")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<ArchitectureSelector, E> {
        match v {
            "all" => Ok(ArchitectureSelector::All),
            "seen" => Ok(ArchitectureSelector::Seen),
            "unseen" => Ok(ArchitectureSelector::Unseen),
            _ => Err(E::unknown_variant(v, &["all", "seen", "unseen"])),
        }
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ArchitectureSelector, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = seq.next_element::<String>()? {
            out.push(v);
        }
        Ok(ArchitectureSelector::Labels(out))
    }
}

impl<'de> Deserialize<'de> for ArchitectureSelector {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(SelectorVisitor)
    }
}

impl JsonSchema for ArchitectureSelector {
    fn schema_name() -> Cow<'static, str> {
        "ArchitectureSelector".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "\"all\", \"seen\", \"unseen\", or a list of architecture labels (`linear`, `mlp(2,32)`, `mlp[64,32]`).",
            "anyOf": [ { "enum": ["all", "seen", "unseen"] },
                       { "type": "array", "items": { "type": "string" } } ]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flatten_expands_vector_parameters_and_sorts_by_name() {
        let mut task = BTreeMap::new();
        task.insert(
            "action_max".to_string(),
            TaskParam::Scalar(ParamDist::Const(10.0)),
        );
        let c = vec![
            ParamDist::Const(0.5),
            ParamDist::Uniform(2.0, 4.0),
            ParamDist::Const(0.5),
            ParamDist::Const(1.0),
        ];
        task.insert("c".to_string(), TaskParam::Vector(c));
        let flat = flatten_task(EnvKindName::Elikoeidis, &task);
        let names: Vec<&str> = flat.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["action_max", "c1", "c2", "c3", "c4"]);
        assert_eq!(flat[2].1, ParamDist::Uniform(2.0, 4.0));
    }

    #[test]
    fn constants_draw_nothing_and_distributions_stay_in_range() {
        let mut rng = Rng::new(3);
        let mut same = Rng::new(3);
        assert_eq!(ParamDist::Const(1.5).sample(&mut rng), 1.5);
        // The constant consumed no randomness: both streams still agree.
        assert_eq!(rng.next_u64(), same.next_u64());
        for _ in 0..1000 {
            let u = ParamDist::Uniform(0.7, 1.0).sample(&mut rng);
            let l = ParamDist::LogUniform(1e-3, 10.0).sample(&mut rng);
            let c = ParamDist::Choice(vec![1.0, 2.0]).sample(&mut rng);
            assert!(
                (0.7..=1.0).contains(&u) && (1e-3..=10.0).contains(&l) && (c == 1.0 || c == 2.0)
            );
        }
    }

    #[test]
    fn training_index_follows_the_weights_of_q() {
        let arch = |w: f64| WeightedArchitecture {
            hidden: vec![],
            activation: ActivationName::Tanh,
            weight: w,
        };
        let policy = PolicySpec {
            init_mean: 0.0,
            init_std: 1.0,
            train: vec![arch(1.0), arch(3.0)],
            validation: None,
            test: vec![],
        };
        assert_eq!(policy.training_weights(), vec![0.25, 0.75]);
        let mut rng = Rng::new(11);
        let n = 20_000;
        let ones = (0..n)
            .filter(|_| policy.sample_training_index(&mut rng) == 1)
            .count();
        // Binomial(20000, 0.75): sd ≈ 61, so ±400 is > 6 sd.
        assert!((ones as i64 - 15_000).abs() < 400, "{ones}");
    }

    #[test]
    fn max_features_resolves_against_the_feature_count() {
        assert_eq!(MaxFeatures::All.resolve(21), 21);
        assert_eq!(MaxFeatures::Sqrt.resolve(21), 5);
        assert_eq!(MaxFeatures::Sqrt.resolve(16), 4);
        assert_eq!(MaxFeatures::Count(30).resolve(21), 21);
    }

    #[test]
    fn schedule_decays_geometrically() {
        let s = ScheduleSpec {
            lambda0: 1.0,
            kappa: 0.5,
        };
        assert_eq!((s.lambda_at(0), s.lambda_at(3)), (1.0, 0.125));
        assert_eq!(s.method_name(), "schedule:1x0.5");
    }
}
