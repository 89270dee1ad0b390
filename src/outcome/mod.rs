//! The one boundary between the engine and the report: what an experiment produced (every
//! session's log, the validation scores, the chosen model, the test sessions per architecture
//! and method) with the few facts of the experiment the report renders, and the shared queries
//! on it ([`queries`]: scores, the argmax with its tie rule, best fixed λ on validation or on
//! test).
//!
//! **Architecture Invariant:** the report reads only an [`Outcome`]; it never sees the spec,
//! the plan or the stages. Methods and candidates stay typed here ([`Method`], [`Candidate`]);
//! the report turns them into labels.

pub mod queries;

use serde::{Deserialize, Serialize};

use crate::env::TaskValues;
use crate::experiment::{AggregateSettings, Candidate, Claim, Criterion, FqiCandidate, Method};
use crate::fqi::Transition;
use crate::json_f64;
use crate::session::SessionLog;

/// The artifact of one collect job: a meta-dataset session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CollectRecord {
    /// Session index i.
    pub session: usize,
    /// The task drawn from the training distribution.
    pub task: TaskValues,
    /// Label of the architecture drawn from q.
    pub architecture: String,
    /// The session, φ_T included (the last tuple's next state).
    pub log: SessionLog,
}

impl CollectRecord {
    /// The session's meta-transitions in step order.
    pub fn transitions(&self) -> Vec<Transition> {
        self.log.transitions()
    }
}

/// The artifact of one validation job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidationRecord {
    /// What drove the session.
    pub candidate: Candidate,
    /// Validation task index.
    pub task: usize,
    /// Its parameter values.
    pub task_values: TaskValues,
    /// Architecture label.
    pub architecture: String,
    /// Run index.
    pub run: usize,
    /// The session.
    pub log: SessionLog,
}

/// The artifact of one test job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestRecord {
    /// Architecture label.
    pub architecture: String,
    /// Run index.
    pub run: usize,
    /// The method that chose λ_t.
    pub method: Method,
    /// The run's task.
    pub task: TaskValues,
    /// The session.
    pub log: SessionLog,
}

/// One validation candidate's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateScore {
    /// The model or the fixed λ.
    pub candidate: Candidate,
    /// Per-session scores in job order (task, then architecture, then run).
    #[serde(with = "json_f64::vec")]
    pub scores: Vec<f64>,
    /// Their mean (the selection criterion).
    #[serde(with = "json_f64")]
    pub mean: f64,
    /// Whether this candidate was chosen (the model among models, the λ among fixed λ).
    pub chosen: bool,
}

/// The validation summary: every candidate's scores, the chosen model and best fixed λ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidationSummary {
    /// The criterion used.
    pub criterion: Criterion,
    /// Models in grid order, then fixed λ in `test.fixed` order.
    pub candidates: Vec<CandidateScore>,
    /// Index (into the FQI grid) of the chosen model.
    pub chosen_model: usize,
    /// Index (into `test.fixed`) of the best fixed λ on validation, if there are any.
    pub best_fixed: Option<usize>,
}

/// The FQI model the validation chose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChosenModel {
    /// Index into the FQI grid.
    pub index: usize,
    /// (H, ψ).
    pub candidate: FqiCandidate,
}

/// One method's test sessions on one architecture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestMethod {
    pub method: Method,
    /// One record per run, in run order; run r of every method shares its task, initial
    /// policy and rollout noise.
    pub runs: Vec<TestRecord>,
}

/// All test sessions of one test architecture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestArchitecture {
    /// `linear`, `mlp(2,32)`.
    pub architecture: String,
    /// Whether it is in the training list (else "unseen").
    pub seen_in_training: bool,
    /// Methods in the experiment's order: meta, fixed λ, random (if enabled), schedules.
    pub methods: Vec<TestMethod>,
}

/// What a further replicate (r ≥ 1) produced beyond the shared test baselines: its validation
/// summary, its chosen model and its meta-model's test sessions. (Its meta-dataset and
/// validation sessions stay in the store: the tables show replicate 0's.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplicateOutcome {
    /// r ≥ 1.
    pub replicate: usize,
    pub validation: ValidationSummary,
    pub chosen_model: ChosenModel,
    /// Per test architecture (in test order), the meta sessions of this replicate's model on
    /// the shared test runs.
    pub meta: Vec<TestMethod>,
}

/// One replicate seen whole: replicate 0 from the outcome's own fields, the others from
/// [`Outcome::replicates`].
#[derive(Clone, Copy, Debug)]
pub struct ReplicateView<'a> {
    pub replicate: usize,
    pub validation: &'a ValidationSummary,
    pub chosen_model: &'a ChosenModel,
    /// Per test architecture (in test order), its meta sessions, if the outcome has them.
    meta: &'a [TestMethod],
    outcome: &'a Outcome,
}

impl<'a> ReplicateView<'a> {
    /// The meta sessions of this replicate on test architecture `a` (an index into
    /// [`Outcome::test`]).
    pub fn meta(&self, a: usize) -> Option<&'a TestMethod> {
        if self.replicate == 0 {
            let arch = self.outcome.test.get(a)?;
            queries::method(arch, &Method::Meta)
        } else {
            self.meta.get(a)
        }
    }
}

/// Everything the report needs, a pure function of the resolved spec and trmeta's version.
///
/// Serializes deterministically (serde_json; non-finite floats as `"NaN"`/`"inf"`/`"-inf"`),
/// so two outcomes can be compared by their bytes.
///
/// Every session is a [`SessionLog`]: per step t, Ĵ(B_t), its variance, λ_t, the KL reached,
/// halvings, accepted, non_finite, φ_t and l_t; then Ĵ(B_T). A session that met a non-finite
/// value has `stopped` set and fewer steps than planned (its curve is shorter): the report must
/// count such sessions rather than assume full curves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The experiment's name.
    pub name: String,
    /// The master seed.
    pub seed: u64,
    /// trmeta's version.
    pub version: String,
    /// The resolved spec as canonical TOML.
    pub spec_toml: String,
    /// SHA-256 hex of `spec_toml`.
    pub spec_hash: String,
    /// The environment's name: `elikoeidis`, `minigolf`, `cartpole` or a model's.
    pub env: String,
    /// The model file of a model environment: its path and the SHA-256 of its text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub env_model: Option<ModelFile>,
    /// The metafeature names (φ's columns).
    pub metafeature_names: Vec<String>,
    /// The meta-action grid Λ.
    pub lambda_grid: Vec<f64>,
    /// Confidence level of the report's intervals.
    pub ci_level: f64,
    /// Test runs per architecture and method, as planned.
    pub test_runs: usize,
    /// Updates per test session, as planned (a session has at most this many steps).
    pub test_steps: usize,
    /// The experiment's claims, in spec order.
    pub claims: Vec<Claim>,
    /// How the test scores are aggregated (`aggregates.csv`, the aggregate claims).
    #[serde(default)]
    pub aggregates: AggregateSettings,
    /// The meta-dataset: one record per session in index order.
    pub dataset: Vec<CollectRecord>,
    /// Every validation session, in plan order (candidate, task, architecture, run).
    pub validation_runs: Vec<ValidationRecord>,
    /// The per-candidate scores, the chosen model, the best fixed λ on validation.
    pub validation: ValidationSummary,
    /// The chosen model.
    pub chosen_model: ChosenModel,
    /// Test sessions per architecture (in test order) and method: every baseline, and the
    /// meta sessions of replicate 0.
    pub test: Vec<TestArchitecture>,
    /// Replicates 1, 2, … (empty for an unreplicated experiment). The fields above
    /// (`dataset`, `validation_runs`, `validation`, `chosen_model`, meta in `test`) are
    /// replicate 0's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replicates: Vec<ReplicateOutcome>,
    /// What replicate 0's chosen model relies on (`None` for an outcome assembled without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub importance: Option<ModelImportance>,
}

/// The importances of one FQI model per input (its metafeatures, then `log10_lambda`):
/// impurity importances on the meta-dataset's iteration-H targets, permutation importances
/// (increase of mean squared error) on the validation sessions' transitions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelImportance {
    /// `fqi(<H>,<ψ>)`.
    pub model: String,
    /// The model's inputs, in column order.
    pub inputs: Vec<String>,
    #[serde(with = "json_f64::vec")]
    pub impurity: Vec<f64>,
    #[serde(with = "json_f64::vec")]
    pub permutation: Vec<f64>,
    /// The held-out mean squared error with nothing shuffled.
    #[serde(with = "json_f64")]
    pub base_mse: f64,
    pub train_tuples: usize,
    pub held_out_tuples: usize,
    /// Shuffles per input.
    pub repeats: usize,
}

/// One meta-dataset tuple with its session's metadata (a row of `dataset.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetRow<'a> {
    pub session: usize,
    pub step: usize,
    pub task: &'a [(String, f64)],
    pub architecture: &'a str,
    pub transition: Transition,
}

/// A model file's provenance (the manifest's `env_model`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// The path the spec named (joined to the spec's directory).
    pub path: String,
    /// SHA-256 hex of the file's text (the text every environment job key hashes).
    pub sha256: String,
}

impl Outcome {
    /// The meta-dataset's tuples in order (session, step), with their metadata.
    pub fn dataset_rows(&self) -> Vec<DatasetRow<'_>> {
        let mut rows = Vec::new();
        for r in &self.dataset {
            for (step, t) in r.transitions().into_iter().enumerate() {
                rows.push(DatasetRow {
                    session: r.session,
                    step,
                    task: &r.task,
                    architecture: &r.architecture,
                    transition: t,
                });
            }
        }
        rows
    }

    /// The number of replicates (≥ 1).
    pub fn replicate_count(&self) -> usize {
        1 + self.replicates.len()
    }

    /// Every replicate, replicate 0 first.
    pub fn replicate_views(&self) -> Vec<ReplicateView<'_>> {
        let first = ReplicateView {
            replicate: 0,
            validation: &self.validation,
            chosen_model: &self.chosen_model,
            meta: &[],
            outcome: self,
        };
        std::iter::once(first)
            .chain(self.replicates.iter().map(|r| ReplicateView {
                replicate: r.replicate,
                validation: &r.validation,
                chosen_model: &r.chosen_model,
                meta: &r.meta,
                outcome: self,
            }))
            .collect()
    }

    /// Deterministic JSON of the whole outcome.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}
