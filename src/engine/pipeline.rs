//! The one flow: collect → train → validate → (choice of the model) → test → [`Outcome`].
//! Each stage starts only when every job of the stage before it has an artifact.

use std::collections::btree_map::Entry;
use std::collections::BTreeMap;
use std::sync::Arc;

use crate::experiment::{Candidate, Method};
use crate::fqi::{FqiModel, Transition};
use crate::outcome::{
    queries, ChosenModel, CollectRecord, ModelImportance, Outcome, ReplicateOutcome,
    TestArchitecture, TestMethod, TestRecord, ValidationRecord, ValidationSummary,
};
use crate::plan::{self, Job, Plan, Stage, Train};
use crate::stages::{collect, test, train, validate};
use crate::store::{sha256_hex, Key, Lookup};

use super::exec::{have_all, Engine, Slot};
use super::EngineError;

/// The FQI models of every replicate, loaded on demand (they can be large): computed ones
/// stay in memory. Indexed like the train jobs: replicate r's model m is `r·|grid| + m`.
struct Models<'p> {
    jobs: &'p [Job<Train>],
    loaded: Vec<Option<Arc<FqiModel>>>,
    /// Per replicate, why its meta-dataset may be short ([`train::stops`]), for fit errors.
    stops: Vec<String>,
}

impl Models<'_> {
    /// The train job index of `model` (an index into the grid) in `replicate`.
    fn index(plan: &Plan, replicate: usize, model: usize) -> usize {
        replicate * plan.experiment.fqi.candidates.len() + model
    }

    /// Model m (a train job index) from memory or the store; refits it when its artifact
    /// went bad meanwhile.
    fn get(
        &mut self,
        e: &mut Engine<'_>,
        plan: &Plan,
        data: &[Vec<Transition>],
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
        let r = job.work.replicate;
        let model = train::fit(&plan.experiment, job, &data[r]).map_err(|m| EngineError::Job {
            stage: Stage::Train,
            job: job.id.describe(),
            message: format!("{m}{}", self.stops.get(r).map_or("", String::as_str)),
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
    // Collect jobs are replicate-major: one block of `dataset.sessions` per replicate.
    let sessions = plan.experiment.dataset.sessions.max(1);
    let data: Vec<Vec<Transition>> = dataset.chunks(sessions).map(train::dataset).collect();
    let stops: Vec<String> = dataset.chunks(sessions).map(train::stops).collect();
    let Some(mut models) = train_stage(e, plan, &data, stops)? else {
        return Ok(None);
    };
    if !go_on(Stage::Train) {
        return Ok(None);
    }
    let Some(Validated {
        runs: validation_runs,
        summaries,
    }) = validate_stage(e, plan, &data, &mut models)?
    else {
        return Ok(None);
    };
    let choices: Vec<Choice> = summaries
        .into_iter()
        .map(|validation| Choice {
            chosen: ChosenModel {
                index: validation.chosen_model,
                candidate: plan.experiment.fqi.candidates[validation.chosen_model],
            },
            validation,
        })
        .collect();
    if !go_on(Stage::Validate) {
        return Ok(None);
    }
    let chosen: Vec<ChosenModel> = choices.iter().map(|c| c.chosen.clone()).collect();
    let Some(Tested { test, meta }) = test_stage(e, plan, &data, &mut models, &chosen)? else {
        return Ok(None);
    };
    let importance = importance(plan, &data[0], &validation_runs, &chosen[0])?;
    let mut dataset = dataset;
    dataset.truncate(plan.experiment.dataset.sessions);
    let mut o = outcome(plan, dataset, validation_runs, choices, test, meta)?;
    o.importance = Some(importance);
    Ok(Some(o))
}

/// What replicate 0's chosen model relies on ([`train::importance`]): its validation
/// sessions are the held-out transitions.
fn importance(
    plan: &Plan,
    data: &[Transition],
    validation_runs: &[ValidationRecord],
    chosen: &ChosenModel,
) -> Result<ModelImportance, EngineError> {
    let job = &plan.train.jobs[Models::index(plan, 0, chosen.index)];
    let held_out: Vec<Transition> = validation_runs
        .iter()
        .filter(|r| matches!(r.candidate, Candidate::Model { index, .. } if index == chosen.index))
        .flat_map(|r| r.log.transitions())
        .collect();
    train::importance(&plan.experiment, job, data, &held_out).map_err(|message| EngineError::Job {
        stage: Stage::Train,
        job: format!("importances of {}", chosen.candidate.label()),
        message,
    })
}

/// One replicate's validation summary and the model it chose.
struct Choice {
    validation: ValidationSummary,
    chosen: ChosenModel,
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
    data: &[Vec<Transition>],
    stops: Vec<String>,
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
        let r = job.work.replicate;
        train::fit(x, job, &data[r])
            .map_err(|m| format!("{m}{}", stops.get(r).map_or("", String::as_str)))
    })?;
    let mut models = Models {
        jobs: train_jobs,
        loaded: vec![None; train_jobs.len()],
        stops,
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

/// Stage 3: every candidate's validation sessions, then each replicate's choice of the
/// model and of the best fixed λ. Returns replicate 0's sessions and every replicate's summary.
fn validate_stage(
    e: &mut Engine<'_>,
    plan: &Plan,
    data: &[Vec<Transition>],
    models: &mut Models<'_>,
) -> Result<Option<Validated>, EngineError> {
    let x = &plan.experiment;
    let validate_jobs = &plan.validate.jobs;
    e.begin(Stage::Validate, validate_jobs.len());
    let mut vslots = e.lookup::<ValidationRecord, _>(Stage::Validate, validate_jobs)?;
    let mut loaded: BTreeMap<usize, Arc<FqiModel>> = BTreeMap::new();
    for i in e.todo(validate_jobs, &vslots) {
        let job = &validate_jobs[i];
        if let Candidate::Model { index, .. } = job.work.candidate {
            let m = Models::index(plan, job.work.replicate, index);
            if let Entry::Vacant(slot) = loaded.entry(m) {
                slot.insert(models.get(e, plan, data, m)?);
            }
        }
    }
    // A unit is one validation run: its candidates' sessions run together as a tree.
    e.fill_units(Stage::Validate, validate_jobs, &mut vslots, |unit| {
        let models: Vec<Option<&FqiModel>> = unit
            .iter()
            .map(|job| match job.work.candidate {
                Candidate::Model { index, .. } => loaded
                    .get(&Models::index(plan, job.work.replicate, index))
                    .map(|a| a.as_ref()),
                Candidate::Fixed(_) => None,
            })
            .collect();
        validate::sessions(x, unit, &models)
    })?;
    if !e.complete_with(Stage::Validate, validate_jobs, &mut vslots, |store, key| {
        store.lookup_json::<ValidationRecord>(key).map(Lookup::hit)
    })? {
        return Ok(None);
    }
    let mut per_replicate: Vec<Vec<ValidationRecord>> = vec![Vec::new(); x.replicates.max(1)];
    for (job, rec) in validate_jobs.iter().zip(have_all(vslots)) {
        per_replicate[job.work.replicate].push(rec);
    }
    let summaries = per_replicate
        .iter()
        .enumerate()
        .map(|(r, records)| {
            queries::summarize(
                x.validation.criterion,
                &x.fqi.candidates,
                &x.test.fixed,
                records,
            )
            .map_err(|message| EngineError::Job {
                stage: Stage::Validate,
                job: format!("choice of the model (replicate {r})"),
                message,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let runs = per_replicate.swap_remove(0);
    Ok(Some(Validated { runs, summaries }))
}

/// What the validate stage gives the rest: replicate 0's sessions (the tables show them) and
/// every replicate's summary, replicate 0 first.
struct Validated {
    runs: Vec<ValidationRecord>,
    summaries: Vec<ValidationSummary>,
}

/// What the test stage gives the outcome: every session of replicate 0 per architecture and
/// method, and per further replicate its meta sessions per architecture.
struct Tested {
    test: Vec<TestArchitecture>,
    meta: Vec<Vec<TestMethod>>,
}

/// Stage 4: every method's test sessions, grouped by architecture and method (plan order:
/// architecture, run, method), and each further replicate's meta sessions per architecture.
fn test_stage(
    e: &mut Engine<'_>,
    plan: &Plan,
    data: &[Vec<Transition>],
    models: &mut Models<'_>,
    chosen: &[ChosenModel],
) -> Result<Option<Tested>, EngineError> {
    let x = &plan.experiment;
    let test_jobs = &plan.test.jobs;
    e.begin(Stage::Test, test_jobs.len());
    let mut tslots = e.lookup::<TestRecord, _>(Stage::Test, test_jobs)?;
    let mut chosen_models: Vec<Option<Arc<FqiModel>>> = vec![None; chosen.len()];
    for i in e.todo(test_jobs, &tslots) {
        let job = &test_jobs[i];
        let r = job.work.replicate;
        if job.work.method == Method::Meta && chosen_models[r].is_none() {
            let m = Models::index(plan, r, chosen[r].index);
            chosen_models[r] = Some(models.get(e, plan, data, m)?);
        }
    }
    e.fill(Stage::Test, test_jobs, &mut tslots, |job| {
        let model = chosen_models
            .get(job.work.replicate)
            .and_then(|m| m.as_deref());
        test::session(x, job, model)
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
    let arch_count = test.len();
    let mut meta: Vec<Vec<TestMethod>> = (1..x.replicates.max(1))
        .map(|_| {
            (0..arch_count)
                .map(|_| TestMethod {
                    method: Method::Meta,
                    runs: Vec::new(),
                })
                .collect()
        })
        .collect();
    for (job, rec) in test_jobs.iter().zip(have_all(tslots)) {
        if job.work.replicate > 0 {
            meta[job.work.replicate - 1][job.work.architecture]
                .runs
                .push(rec);
            continue;
        }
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
    Ok(Some(Tested { test, meta }))
}

/// The outcome of a complete run (`choices`: one per replicate, replicate 0 first; `meta`:
/// the meta sessions of replicates 1, 2, …).
fn outcome(
    plan: &Plan,
    dataset: Vec<CollectRecord>,
    validation_runs: Vec<ValidationRecord>,
    choices: Vec<Choice>,
    test: Vec<TestArchitecture>,
    meta: Vec<Vec<TestMethod>>,
) -> Result<Outcome, EngineError> {
    let x = &plan.experiment;
    let mut choices = choices.into_iter();
    let Some(Choice {
        validation,
        chosen: chosen_model,
    }) = choices.next()
    else {
        return Err(EngineError::Job {
            stage: Stage::Validate,
            job: "choice of the model".into(),
            message: "no replicate was validated".into(),
        });
    };
    let replicates = choices
        .zip(meta)
        .enumerate()
        .map(|(i, (c, meta))| ReplicateOutcome {
            replicate: i + 1,
            validation: c.validation,
            chosen_model: c.chosen,
            meta,
        })
        .collect();
    Ok(Outcome {
        name: x.name.clone(),
        seed: x.seed,
        version: plan::VERSION.to_string(),
        spec_hash: sha256_hex(x.spec_toml.as_bytes()),
        spec_toml: x.spec_toml.clone(),
        env: x.env.name().to_string(),
        env_model: match (&x.env_model, x.env.model()) {
            (Some(path), Some(m)) => Some(crate::outcome::ModelFile {
                path: path.clone(),
                sha256: sha256_hex(m.source.as_bytes()),
            }),
            _ => None,
        },
        metafeature_names: crate::metafeatures::NAMES
            .iter()
            .map(|s| s.to_string())
            .collect(),
        lambda_grid: x.grid.clone(),
        ci_level: x.test.ci_level,
        test_runs: x.test.runs,
        test_steps: x.test.steps,
        claims: x.claims.clone(),
        aggregates: x.aggregates.clone(),
        dataset,
        validation_runs,
        validation,
        chosen_model,
        test,
        replicates,
        importance: None,
    })
}
