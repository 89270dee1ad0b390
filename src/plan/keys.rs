//! Job identities and cache keys.
//!
//! A job's *identity* is the SHA-256 of (stage, coordinates JSON, fragment JSON, inputs), with
//! no trmeta version in it; its cache *key* is `store::Key::of("job", [identity])`, which adds
//! the version. So identities are stable across releases (the plan snapshot pins them) while
//! every release gets fresh keys.
//!
//! The *fragment* is exactly the part of the experiment a job reads, serialized by serde_json
//! from the fixed structs below (so canonical); *inputs* is the SHA-256 of the identities of
//! the jobs whose artifacts it consumes. Hence, e.g.: `test.runs` enters no key (a run's job does not depend
//! on how many runs there are, so adding runs adds jobs); `fqi.trees` enters the train keys
//! and, through them, the keys of the model validations and of the `meta` test jobs, but no
//! collect key and no fixed-λ key; `dataset.sessions` enters no collect key, only the train
//! keys through their inputs.
//!
//! The fragments keep the spellings of the spec (`"xtrpo"`, `{ "uniform": [a, b] }`, …) so
//! that a key names what a user wrote, and keys stay stable across refactors of the types.

use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

use crate::env::{ParamDist, TaskDist};
use crate::experiment::{Experiment, FqiCandidate, LambdaRange, Method};
use crate::metafeatures::Estimator;
use crate::policy::{Activation, Architecture};
use crate::store::{sha256_hex, Key};
use crate::trpo::{Algorithm, Baseline};

use super::{CoordValue, Stage};

/// The version-free identity of a job.
pub(super) fn job_identity(
    stage: Stage,
    coords: &[(String, CoordValue)],
    fragment: &str,
    inputs: &str,
) -> Key {
    let coords_json = to_json(&coords);
    Key::of_version(
        "-",
        "job-identity",
        &[
            stage.name().as_bytes(),
            coords_json.as_bytes(),
            fragment.as_bytes(),
            inputs.as_bytes(),
        ],
    )
}

/// The cache key of a job with `identity`, under this trmeta version.
pub(super) fn job_key(identity: &Key) -> Key {
    Key::of("job", &[identity.as_str().as_bytes()])
}

/// SHA-256 hex of a list of identities (one per line); empty for no inputs.
pub(super) fn digest<'a>(keys: impl IntoIterator<Item = &'a Key>) -> String {
    let mut text = String::new();
    for k in keys {
        text.push_str(k.as_str());
        text.push('\n');
    }
    if text.is_empty() {
        String::new()
    } else {
        sha256_hex(text.as_bytes())
    }
}

fn to_json<T: Serialize>(v: &T) -> String {
    // Plain structs of numbers, strings and vectors: serialization cannot fail.
    serde_json::to_string(v).unwrap_or_else(|e| format!("<unserializable fragment: {e}>"))
}

/// The inner update as the spec spells it.
#[derive(Serialize)]
struct Inner {
    algorithm: &'static str,
    trajectories: usize,
    cg_iterations: usize,
    cg_damping: f64,
    cg_tolerance: f64,
    line_search_steps: usize,
    gae_lambda: f64,
    baseline: &'static str,
    /// Only when not 1, so every key of an exact-product spec is what it was before the
    /// field existed.
    #[serde(skip_serializing_if = "is_one")]
    fisher_subsample: usize,
}

fn is_one(k: &usize) -> bool {
    *k == 1
}

/// What every learning session reads, whatever its stage.
#[derive(Serialize)]
struct Session<'a> {
    env: &'a str,
    /// SHA-256 of a model environment's file text, so editing the model reruns every job
    /// that reads the environment (absent for a built-in one: its keys are unchanged).
    #[serde(skip_serializing_if = "Option::is_none")]
    model: Option<String>,
    horizon: usize,
    gamma: f64,
    init_mean: f64,
    init_std: f64,
    inner: Inner,
    knn_k: usize,
    sample_cap: usize,
    /// Only when not the default `knn`, so every key of a `knn` spec is what it was before
    /// the field existed.
    #[serde(skip_serializing_if = "Option::is_none")]
    estimator: Option<&'static str>,
}

fn session(x: &Experiment) -> Session<'_> {
    let s = &x.session;
    let t = &s.trpo;
    Session {
        env: x.env.name(),
        model: x.env.model().map(|m| sha256_hex(m.source.as_bytes())),
        horizon: s.horizon,
        gamma: s.gamma,
        init_mean: s.init_mean,
        init_std: s.init_std,
        inner: Inner {
            algorithm: match t.algorithm {
                Algorithm::Trpo => "trpo",
                Algorithm::Xtrpo => "xtrpo",
            },
            trajectories: s.trajectories,
            cg_iterations: t.cg_iterations,
            cg_damping: t.cg_damping,
            cg_tolerance: t.cg_tolerance,
            line_search_steps: t.line_search_steps,
            gae_lambda: t.gae_lambda,
            baseline: match t.baseline {
                Baseline::None => "none",
                Baseline::Linear => "linear",
            },
            fisher_subsample: t.fisher_subsample,
        },
        knn_k: s.metafeatures.k,
        sample_cap: s.metafeatures.sample_cap,
        estimator: match s.metafeatures.estimator {
            Estimator::Knn => None,
            Estimator::Ksg => Some("ksg"),
        },
    }
}

/// A task parameter's distribution as the spec spells it.
struct Dist<'a>(&'a ParamDist);

impl Serialize for Dist<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (key, values): (&str, &[f64]) = match self.0 {
            ParamDist::Const(v) => return s.serialize_f64(*v),
            ParamDist::Uniform(a, b) => ("uniform", &[*a, *b]),
            ParamDist::LogUniform(a, b) => ("log_uniform", &[*a, *b]),
            ParamDist::Choice(vs) => ("choice", vs),
        };
        let mut m = s.serialize_map(Some(1))?;
        m.serialize_entry(key, values)?;
        m.end()
    }
}

fn task(d: &TaskDist) -> Vec<(&str, Dist<'_>)> {
    d.params
        .iter()
        .map(|(n, p)| (n.as_str(), Dist(p)))
        .collect()
}

#[derive(Serialize)]
struct Arch {
    hidden: Vec<usize>,
    activation: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    weight: Option<f64>,
}

fn arch(a: &Architecture, weight: Option<f64>) -> Arch {
    Arch {
        hidden: a.hidden.clone(),
        activation: match a.activation {
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
        },
        weight,
    }
}

#[derive(Serialize)]
struct Lambda {
    min: f64,
    max: f64,
    sampling: &'static str,
}

fn lambda(l: &LambdaRange) -> Lambda {
    Lambda {
        min: l.min,
        max: l.max,
        sampling: if l.log { "log_uniform" } else { "uniform" },
    }
}

#[derive(Serialize)]
struct CollectFragment<'a> {
    seed: u64,
    session: Session<'a>,
    task: Vec<(&'a str, Dist<'a>)>,
    architectures: Vec<Arch>,
    lambda: Lambda,
    steps: usize,
}

/// What a meta-dataset session reads.
pub(super) fn collect_fragment(x: &Experiment) -> String {
    to_json(&CollectFragment {
        seed: x.seed,
        session: session(x),
        task: task(&x.tasks.train),
        architectures: x
            .architectures
            .train
            .iter()
            .map(|w| arch(&w.architecture, Some(w.weight)))
            .collect(),
        lambda: lambda(&x.lambda),
        steps: x.dataset.steps,
    })
}

#[derive(Serialize)]
struct TrainFragment<'a> {
    seed: u64,
    horizon: usize,
    min_split: f64,
    trees: usize,
    max_features: usize,
    grid: &'a [f64],
    discount: f64,
    /// The metafeatures the model sees, when not all 20 (absent otherwise, so that the keys
    /// of every spec without `fqi.exclude_features` are what they were before it existed).
    #[serde(skip_serializing_if = "Option::is_none")]
    inputs: Option<&'a [usize]>,
}

/// What an FQI fit reads (besides the meta-dataset, its input).
pub(super) fn train_fragment(x: &Experiment, c: &FqiCandidate) -> String {
    to_json(&TrainFragment {
        seed: x.seed,
        horizon: c.horizon,
        min_split: c.min_split,
        trees: x.fqi.trees,
        max_features: x.fqi.max_features,
        grid: &x.grid,
        discount: x.fqi.discount,
        inputs: (!x.fqi.sees_all()).then_some(x.fqi.inputs.as_slice()),
    })
}

#[derive(Serialize)]
struct EvalFragment<'a> {
    seed: u64,
    session: Session<'a>,
    task: Vec<(&'a str, Dist<'a>)>,
    architecture: Arch,
    steps: usize,
    /// Random-λ tests read the λ range.
    #[serde(skip_serializing_if = "Option::is_none")]
    lambda: Option<Lambda>,
    /// Meta tests read the validation criterion (through the choice of the model).
    #[serde(skip_serializing_if = "Option::is_none")]
    criterion: Option<&'static str>,
}

/// What a validation session reads (besides its candidate's model, an input).
pub(super) fn validate_fragment(x: &Experiment, a: &Architecture) -> String {
    to_json(&EvalFragment {
        seed: x.seed,
        session: session(x),
        task: task(&x.tasks.validation),
        architecture: arch(a, None),
        steps: x.validation.steps,
        lambda: None,
        criterion: None,
    })
}

/// What a test session of `method` reads (besides the choice of the model, for meta).
pub(super) fn test_fragment(x: &Experiment, a: &Architecture, method: &Method) -> String {
    to_json(&EvalFragment {
        seed: x.seed,
        session: session(x),
        task: task(&x.tasks.test),
        architecture: arch(a, None),
        steps: x.test.steps,
        lambda: (*method == Method::Random).then(|| lambda(&x.lambda)),
        criterion: (*method == Method::Meta).then(|| x.validation.criterion.name()),
    })
}
