//! The data model of a trmeta spec: one struct per TOML table, one file per top-level table.
//!
//! Every struct denies unknown fields, so a typo is an error with the nearest valid key.
//! Every field's doc comment is its description in the JSON Schema (`trmeta schema`).
//! Values that have more than one TOML form (a task parameter that is a constant or a
//! distribution, the λ grid as a count or a list, …) have hand-written
//! `Deserialize`/`Serialize`/`JsonSchema` impls in `spec/forms.rs`, so that errors stay
//! precise.

mod env;
mod evaluation;
mod fqi;
mod inner;
mod meta;
mod policy;

use std::collections::BTreeMap;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::{Deserialize, Serialize};

pub use env::*;
pub use evaluation::*;
pub use fqi::*;
pub use inner::*;
pub use meta::*;
pub use policy::*;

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
    /// Independent repetitions of the whole pipeline (meta-dataset, FQI grid, validation,
    /// meta-test of the chosen model), each with its own streams (replicate 0 keeps the
    /// streams of an unreplicated run); every replicate's meta-model is tested on the same
    /// test runs (tasks, initial policies, rollout noise) as the baselines, which all
    /// replicates share.
    #[serde(default = "crate::spec::defaults::replicates")]
    #[schemars(range(min = 1, max = 1000))]
    pub replicates: usize,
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
    /// Defaults to the prototype's grid and forest.
    #[serde(default)]
    pub fqi: FqiSpec,
    /// Meta-validation: how each FQI model is scored to choose (H, ψ).
    pub validation: ValidationSpec,
    /// Meta-test: the chosen model against fixed-λ, random-λ and schedule baselines.
    pub test: TestSpec,
    /// Statements the results must satisfy, evaluated after the test stage.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub claims: Vec<ClaimSpec>,
    /// Aggregate statistics of the test scores (normalisation, bootstrap, claims on the
    /// probability of improvement); read by the report only.
    #[serde(default)]
    pub aggregates: AggregatesSpec,
    /// Named partial specs (`[profiles.smoke]`, `[profiles.paper]`, …) deep-merged over the
    /// spec by `--profile NAME`: tables merge key by key, any other value (arrays included)
    /// replaces. A resolved spec has this table removed (it is empty).
    #[serde(default, skip_serializing)]
    #[schemars(schema_with = "profiles_schema")]
    pub profiles: BTreeMap<String, serde_json::Value>,
    /// Named sweeps (`[sweeps.NAME]`, run with `--sweep NAME`): sets of experiments, each
    /// point this spec with overrides. A resolved spec has this table removed (it is empty).
    #[serde(default, skip_serializing)]
    #[schemars(schema_with = "sweeps_schema")]
    pub sweeps: BTreeMap<String, serde_json::Value>,
}

fn sweeps_schema(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "description": "Named sweeps, run with `--sweep NAME`: `axes = { \"path\" = [v1, v2] }` (their product, first axis outermost) or `points = [{ \"path\" = value }]`; each point is the spec with these overrides applied after the profile and `--set`.",
        "type": "object",
        "additionalProperties": {
            "type": "object",
            "properties": {
                "axes": { "type": "object", "additionalProperties": { "type": "array", "minItems": 1 } },
                "points": { "type": "array", "minItems": 1, "items": { "type": "object" } }
            },
            "additionalProperties": false
        }
    })
}

fn profiles_schema(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "description": "Named partial specs (`[profiles.smoke]`, `[profiles.paper]`, ...) deep-merged over the spec by `--profile NAME`: tables merge key by key, any other value (arrays included) replaces.",
        "type": "object",
        "additionalProperties": { "type": "object" }
    })
}
