//! The one flow: collect → train → validate → (choice of the model) → test → [`Outcome`].
//! Each stage starts only when every job of the stage before it has an artifact.

use std::collections::btree_map::Entry;
use std::collections::BTreeMap;
use std::sync::Arc;

use crate::experiment::{Candidate, Method};
use crate::fqi::{FqiModel, Transition};
use crate::outcome::{
    queries, ChosenModel, CollectRecord, Outcome, TestArchitecture, TestMethod, TestRecord,
    ValidationRecord, ValidationSummary,
};
use crate::plan::{self, Job, Plan, Stage, Train};
use crate::stages::{collect, test, train, validate};
use crate::store::{sha256_hex, Key, Lookup};

use super::exec::{have_all, Engine, Slot};
use super::EngineError;

/// The FQI models, loaded on demand (they can be large): computed ones stay in memory.
struct Models<'p> {
    jobs: &'p [Job<Train>],
    loaded: Vec<Option<Arc<FqiModel>>>,
}

impl Models<'_> {
    /// Model m from memory or the store; refits it when its artifact went bad meanwhile.
    fn get(
        &mut self,
        e: &mut Engine<'_>,
        plan: &Plan,
        data: &[Transition],
        m: usize,
    ) -> Result<Arc<FqiModel>, EngineError> {
        if let Some(a) = &self.loaded[m] {
            return Ok(a.clone());
        }
        let job = &self.jobs[m];
        if let Some(model) = e.store.get_json::<FqiModel>(&job.id.key)? {
            let a = Arc::new(model);
            self.loaded[m] = Some(a.clone());
            return Ok(a);
        }
        let model =
            train::fit(&plan.experiment, job, data).map_err(|message| EngineError::Job {
                stage: Stage::Train,
                job: job.id.describe(),
                message,
            })?;
        e.store.put_json(&job.id.key, &model)?;
        e.stats[Stage::Train as usize].computed += 1;
        let a = Arc::new(model);
        self.loaded[m] = Some(a.clone());
        Ok(a)
    }
}

/// Runs every stage of `plan` that can run; the outcome when all are complete (and the run
/// was not told to stop after an earlier stage).
pub(super) fn run_stages(e: &mut Engine<'_>, plan: &Plan) -> Result<Option<Outcome>, EngineError> {
    let last = e.opts.last_stage;
    let go_on = |s: Stage| last != Some(s);
    let Some(dataset) = collect_stage(e, plan)? else {
        return Ok(None);
    };
    if !go_on(Stage::Collect) {
        return Ok(None);
    }
    let data = train::dataset(&dataset);
    let Some(mut models) = train_stage(e, plan, &data)? else {
        return Ok(None);
    };
    if !go_on(Stage::Train) {
        return Ok(None);
    }
    let Some((validation_runs, summary)) = validate_stage(e, plan, &data, &mut models)? else {
        return Ok(None);
    };
    let chosen = ChosenModel {
        index: summary.chosen_model,
        candidate: plan.experiment.fqi.candidates[summary.chosen_model],
    };
    if !go_on(Stage::Validate) {
        return Ok(None);
    }
    let Some(test) = test_stage(e, plan, &data, &mut models, chosen.index)? else {
        return Ok(None);
    };
    Ok(Some(outcome(
        plan,
        dataset,
        validation_runs,
        summary,
        chosen,
        test,
    )))
}

/// Stage 1: the meta-dataset sessions.
fn collect_stage(
    e: &mut Engine<'_>,
    plan: &Plan,
) -> Result<Option<Vec<CollectRecord>>, EngineError> {
    let x = &plan.experiment;
    e.stage(Stage::Collect, &plan.collect.jobs, |job| {
        collect::session(x, job)
    })
}

/// Stage 2: one FQI fit per (H, ψ). Artifacts are checked, not decoded, unless a later job
/// needs the model; the models computed here stay in memory.
fn train_stage<'p>(
    e: &mut Engine<'_>,
    plan: &'p Plan,
    data: &[Transition],
) -> Result<Option<Models<'p>>, EngineError> {
    let x = &plan.experiment;
    let train_jobs = &plan.train.jobs;
    e.begin(Stage::Train, train_jobs.len());
    let mut present = e.lookup_with(Stage::Train, train_jobs, |store, key| {
        Ok(match store.lookup(key)? {
            Lookup::Hit(_) => Lookup::Hit(()),
            Lookup::Missing => Lookup::Missing,
            Lookup::Corrupt(c) => Lookup::Corrupt(c),
        })
    })?;
    let todo = e.todo(train_jobs, &present);
    let fitted = e.compute(Stage::Train, train_jobs, &todo, |job| {
        train::fit(x, job, data)
    })?;
    let mut models = Models {
        jobs: train_jobs,
        loaded: vec![None; train_jobs.len()],
    };
    for (m, model) in fitted {
        present[m] = Slot::Have(());
        models.loaded[m] = Some(Arc::new(model));
    }
    // Completed meanwhile by another shard?
    let complete = e.complete_with(
        Stage::Train,
        train_jobs,
        &mut present,
        |store, key: &Key| Ok(store.contains(key)?.then_some(())),
    )?;
    Ok(complete.then_some(models))
}

/// Stage 3: every candidate's validation sessions, then the choice of the model and of the
/// best fixed λ.
fn validate_stage(
    e: &mut Engine<'_>,
    plan: &Plan,
    data: &[Transition],
    models: &mut Models<'_>,
) -> Result<Option<(Vec<ValidationRecord>, ValidationSummary)>, EngineError> {
    let x = &plan.experiment;
    let validate_jobs = &plan.validate.jobs;
    e.begin(Stage::Validate, validate_jobs.len());
    let mut vslots = e.lookup::<ValidationRecord, _>(Stage::Validate, validate_jobs)?;
    let mut loaded: BTreeMap<usize, Arc<FqiModel>> = BTreeMap::new();
    for i in e.todo(validate_jobs, &vslots) {
        if let Candidate::Model { index, .. } = validate_jobs[i].work.candidate {
            if let Entry::Vacant(slot) = loaded.entry(index) {
                slot.insert(models.get(e, plan, data, index)?);
            }
        }
    }
    e.fill(Stage::Validate, validate_jobs, &mut vslots, |job| {
        let model = match job.work.candidate {
            Candidate::Model { index, .. } => loaded.get(&index).map(|a| a.as_ref()),
            Candidate::Fixed(_) => None,
        };
        validate::session(x, job, model)
    })?;
    if !e.complete_with(Stage::Validate, validate_jobs, &mut vslots, |store, key| {
        store.lookup_json::<ValidationRecord>(key).map(Lookup::hit)
    })? {
        return Ok(None);
    }
    let records = have_all(vslots);
    let summary = queries::summarize(
        x.validation.criterion,
        &x.fqi.candidates,
        &x.test.fixed,
        &records,
    )
    .map_err(|message| EngineError::Job {
        stage: Stage::Validate,
        job: "choice of the model".into(),
        message,
    })?;
    Ok(Some((records, summary)))
}

/// Stage 4: every method's test sessions, grouped by architecture and method (plan order:
/// architecture, run, method).
fn test_stage(
    e: &mut Engine<'_>,
    plan: &Plan,
    data: &[Transition],
    models: &mut Models<'_>,
    chosen: usize,
) -> Result<Option<Vec<TestArchitecture>>, EngineError> {
    let x = &plan.experiment;
    let test_jobs = &plan.test.jobs;
    e.begin(Stage::Test, test_jobs.len());
    let mut tslots = e.lookup::<TestRecord, _>(Stage::Test, test_jobs)?;
    let meta_needed = e
        .todo(test_jobs, &tslots)
        .iter()
        .any(|&i| test_jobs[i].work.method == Method::Meta);
    let chosen_model = if meta_needed {
        Some(models.get(e, plan, data, chosen)?)
    } else {
        None
    };
    e.fill(Stage::Test, test_jobs, &mut tslots, |job| {
        test::session(x, job, chosen_model.as_deref())
    })?;
    if !e.complete_with(Stage::Test, test_jobs, &mut tslots, |store, key| {
        store.lookup_json::<TestRecord>(key).map(Lookup::hit)
    })? {
        return Ok(None);
    }
    let mut test: Vec<TestArchitecture> = x
        .architectures
        .test
        .iter()
        .map(|a| TestArchitecture {
            architecture: a.architecture.label(),
            seen_in_training: a.seen_in_training,
            methods: Vec::new(),
        })
        .collect();
    for (job, rec) in test_jobs.iter().zip(have_all(tslots)) {
        let arch = &mut test[job.work.architecture];
        match arch
            .methods
            .iter_mut()
            .find(|m| m.method == job.work.method)
        {
            Some(m) => m.runs.push(rec),
            None => arch.methods.push(TestMethod {
                method: job.work.method.clone(),
                runs: vec![rec],
            }),
        }
    }
    Ok(Some(test))
}

/// The outcome of a complete run.
fn outcome(
    plan: &Plan,
    dataset: Vec<CollectRecord>,
    validation_runs: Vec<ValidationRecord>,
    validation: ValidationSummary,
    chosen_model: ChosenModel,
    test: Vec<TestArchitecture>,
) -> Outcome {
    let x = &plan.experiment;
    Outcome {
        name: x.name.clone(),
        seed: x.seed,
        version: plan::VERSION.to_string(),
        spec_hash: sha256_hex(x.spec_toml.as_bytes()),
        spec_toml: x.spec_toml.clone(),
        env: x.env.name().to_string(),
        metafeature_names: crate::metafeatures::NAMES
            .iter()
            .map(|s| s.to_string())
            .collect(),
        lambda_grid: x.grid.clone(),
        ci_level: x.test.ci_level,
        test_runs: x.test.runs,
        test_steps: x.test.steps,
        claims: x.claims.clone(),
        dataset,
        validation_runs,
        validation,
        chosen_model,
        test,
    }
}
