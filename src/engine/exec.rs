//! The generic machinery every stage runs on: look each job up in the store (counting hits
//! and corruptions), compute this process's share of the missing ones in parallel (storing
//! each artifact as soon as it is computed, with its index entry), then pick up what other
//! shards completed meanwhile. Results are always put back in job order.

use std::io::IsTerminal;

use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::experiment::Experiment;
use crate::plan::estimate::JobCost;
use crate::plan::{self, Job, JobId, Plan, Stage};
use crate::store::{Key, Lookup, Store, StoreError};

use super::progress::{units, Tracker};
use super::{EngineError, Options, StageStats};

/// The index entry written beside each artifact (see the engine's module doc).
#[derive(Serialize, Deserialize)]
pub(super) struct IndexEntry {
    pub version: String,
    pub key: String,
    pub fragment: String,
    pub inputs: String,
}

/// Where the index entry of `job` of experiment `name` lives.
pub(super) fn index_key(name: &str, job: &JobId) -> Key {
    let coords = serde_json::to_string(&job.coords).unwrap_or_default();
    // Version-independent on purpose: explain can then say "trmeta version changed".
    Key::of_version(
        "-",
        "job-index",
        &[
            name.as_bytes(),
            job.stage.name().as_bytes(),
            coords.as_bytes(),
        ],
    )
}

/// Per-job state after lookups.
pub(super) enum Slot<A> {
    Have(A),
    Missing,
}

impl<A> Slot<A> {
    pub fn is_missing(&self) -> bool {
        matches!(self, Slot::Missing)
    }
}

/// Whether `job` is in the share of `shard` (all jobs without one): its unit's.
fn in_share(shard: Option<(usize, usize)>, job: &JobId) -> bool {
    match shard {
        Some((i, n)) => job.unit % n == i,
        None => true,
    }
}

/// The work units of the jobs of `jobs` that `keep` selects.
fn work_of<W: JobCost>(x: &Experiment, jobs: &[Job<W>], keep: impl Fn(&Job<W>) -> bool) -> u64 {
    jobs.iter()
        .filter(|j| keep(j))
        .map(|j| units(j.work.cost_s(x)))
        .sum()
}

/// One run's engine: the store, the pool, the options and what happened so far.
pub(super) struct Engine<'a> {
    /// The experiment's name (index entries are keyed by it).
    pub name: &'a str,
    /// The experiment (its jobs' costs weigh the progress).
    x: &'a Experiment,
    pub store: &'a Store,
    pub pool: rayon::ThreadPool,
    pub opts: &'a Options,
    pub stats: Vec<StageStats>,
    pub corruptions: Vec<String>,
    clock: Option<(usize, std::time::Instant)>,
    tracker: Tracker,
}

impl<'a> Engine<'a> {
    /// The engine of `plan`'s run; its progress counts the work of this process's share of
    /// the stages it will run.
    pub fn new(
        plan: &'a Plan,
        store: &'a Store,
        pool: rayon::ThreadPool,
        opts: &'a Options,
    ) -> Self {
        let x = &plan.experiment;
        let last = opts.last_stage.unwrap_or(Stage::Test) as usize;
        let mine = |id: &JobId| in_share(opts.shard, id) && id.stage as usize <= last;
        let total = work_of(x, &plan.collect.jobs, |j| mine(&j.id))
            + work_of(x, &plan.train.jobs, |j| mine(&j.id))
            + work_of(x, &plan.validate.jobs, |j| mine(&j.id))
            + work_of(x, &plan.test.jobs, |j| mine(&j.id));
        Engine {
            name: &x.name,
            x,
            store,
            pool,
            opts,
            stats: Stage::ALL
                .iter()
                .map(|&s| StageStats {
                    stage: Some(s),
                    ..StageStats::default()
                })
                .collect(),
            corruptions: Vec::new(),
            clock: None,
            tracker: Tracker::new(total, opts.quiet, std::io::stderr().is_terminal()),
        }
    }

    /// Whether `job` is in this process's share.
    pub fn mine(&self, job: &JobId) -> bool {
        in_share(self.opts.shard, job)
    }

    /// Looks every job up with `fetch` (all `Missing` when `fresh`), counting hits and
    /// corruptions.
    pub fn lookup_with<A, W, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job<W>],
        fetch: F,
    ) -> Result<Vec<Slot<A>>, EngineError>
    where
        A: Send,
        W: Sync,
        F: Fn(&Store, &Key) -> Result<Lookup<A>, StoreError> + Sync,
    {
        if self.opts.fresh {
            return Ok(jobs.iter().map(|_| Slot::Missing).collect());
        }
        let store = self.store;
        let found: Vec<Result<Lookup<A>, StoreError>> = self
            .pool
            .install(|| jobs.par_iter().map(|j| fetch(store, &j.id.key)).collect());
        let mut out = Vec::with_capacity(jobs.len());
        let st = &mut self.stats[stage as usize];
        for (job, r) in jobs.iter().zip(found) {
            match r? {
                Lookup::Hit(a) => {
                    st.cached += 1;
                    out.push(Slot::Have(a));
                }
                Lookup::Missing => out.push(Slot::Missing),
                Lookup::Corrupt(c) => {
                    st.corrupt += 1;
                    self.corruptions.push(format!(
                        "{} ({}): {}",
                        stage.name(),
                        job.id.describe(),
                        c.reason
                    ));
                    out.push(Slot::Missing);
                }
            }
        }
        Ok(out)
    }

    /// [`Engine::lookup_with`] decoding each artifact.
    pub fn lookup<A, W>(
        &mut self,
        stage: Stage,
        jobs: &[Job<W>],
    ) -> Result<Vec<Slot<A>>, EngineError>
    where
        A: DeserializeOwned + Send,
        W: Sync,
    {
        self.lookup_with(stage, jobs, |store, key| store.lookup_json::<A>(key))
    }

    /// The jobs of this process's share whose slot is missing.
    pub fn todo<A, W>(&self, jobs: &[Job<W>], slots: &[Slot<A>]) -> Vec<usize> {
        (0..jobs.len())
            .filter(|&i| slots[i].is_missing() && self.mine(&jobs[i].id))
            .collect()
    }

    /// Computes the jobs `todo` in parallel, storing each artifact (and its index entry) as
    /// soon as it is computed; results in `todo` order. An error is reported for the first
    /// failing job in job order. The stage's other jobs of this share count as done work.
    /// [`Engine::compute_units`] with one job per call.
    pub fn compute<A, W, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job<W>],
        todo: &[usize],
        f: F,
    ) -> Result<Vec<(usize, A)>, EngineError>
    where
        A: Serialize + Send,
        W: Sync + JobCost,
        F: Fn(&Job<W>) -> Result<A, String> + Sync,
    {
        self.compute_units(stage, jobs, todo, |unit| {
            unit.iter().map(|&job| f(job)).collect()
        })
    }

    /// Computes the jobs `todo` unit by unit ([`JobId::unit`]), the units in parallel: `f`
    /// gets a unit's jobs of `todo` in job order and returns one result per job, in that
    /// order. Each artifact (and its index entry) is stored as soon as its unit is computed;
    /// results in `todo` order, an error reported for the first failing job in job order.
    /// The stage's other jobs of this share count as done work.
    pub fn compute_units<A, W, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job<W>],
        todo: &[usize],
        f: F,
    ) -> Result<Vec<(usize, A)>, EngineError>
    where
        A: Serialize + Send,
        W: Sync + JobCost,
        F: Fn(&[&Job<W>]) -> Vec<Result<A, String>> + Sync,
    {
        let x = self.x;
        let cost = |i: usize| units(jobs[i].work.cost_s(x));
        let todo_units: u64 = todo.iter().map(|&i| cost(i)).sum();
        let share = work_of(x, jobs, |j| self.mine(&j.id));
        self.tracker.cached(share.saturating_sub(todo_units));
        let pb = self.tracker.stage(stage.name(), todo.len(), todo_units);
        let (name, store) = (self.name, self.store);
        // The units of `todo`, in the order of their first job, each in job order.
        let mut groups: Vec<Vec<usize>> = Vec::new();
        let mut group_of: std::collections::BTreeMap<usize, usize> = Default::default();
        for &i in todo {
            let g = *group_of.entry(jobs[i].id.unit).or_insert_with(|| {
                groups.push(Vec::new());
                groups.len() - 1
            });
            groups[g].push(i);
        }
        let store_one = |job: &Job<W>, a: &A| -> Result<(), EngineError> {
            store.put_json(&job.id.key, a)?;
            let entry = IndexEntry {
                version: plan::VERSION.to_string(),
                key: job.id.key.as_str().to_string(),
                fragment: job.id.fragment.to_string(),
                inputs: job.id.inputs.to_string(),
            };
            store.put_json(&index_key(name, &job.id), &entry)?;
            Ok(())
        };
        let results: Vec<Vec<(usize, Result<A, EngineError>)>> = self.pool.install(|| {
            groups
                .par_iter()
                .map(|group| {
                    let unit: Vec<&Job<W>> = group.iter().map(|&i| &jobs[i]).collect();
                    let mut out = f(&unit);
                    // A unit that returns too few results fails its remaining jobs.
                    out.truncate(group.len());
                    let mut out = out.into_iter();
                    group
                        .iter()
                        .map(|&i| {
                            let job = &jobs[i];
                            let r = out
                                .next()
                                .unwrap_or_else(|| Err("no result computed".to_string()))
                                .map_err(|message| EngineError::Job {
                                    stage,
                                    job: job.id.describe(),
                                    message,
                                })
                                .and_then(|a| {
                                    store_one(job, &a)?;
                                    pb.inc(cost(i));
                                    Ok(a)
                                });
                            (i, r)
                        })
                        .collect()
                })
                .collect()
        });
        pb.finish();
        let mut results: Vec<(usize, Result<A, EngineError>)> =
            results.into_iter().flatten().collect();
        results.sort_by_key(|(i, _)| *i);
        let mut out = Vec::with_capacity(todo.len());
        for (i, r) in results {
            out.push((i, r?));
            self.stats[stage as usize].computed += 1;
        }
        Ok(out)
    }

    /// [`Engine::compute`] of this process's missing share, into the slots.
    pub fn fill<A, W, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job<W>],
        slots: &mut [Slot<A>],
        f: F,
    ) -> Result<(), EngineError>
    where
        A: Serialize + Send,
        W: Sync + JobCost,
        F: Fn(&Job<W>) -> Result<A, String> + Sync,
    {
        self.fill_units(stage, jobs, slots, |unit| {
            unit.iter().map(|&job| f(job)).collect()
        })
    }

    /// [`Engine::compute_units`] of this process's missing share, into the slots.
    pub fn fill_units<A, W, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job<W>],
        slots: &mut [Slot<A>],
        f: F,
    ) -> Result<(), EngineError>
    where
        A: Serialize + Send,
        W: Sync + JobCost,
        F: Fn(&[&Job<W>]) -> Vec<Result<A, String>> + Sync,
    {
        let todo = self.todo(jobs, slots);
        for (i, a) in self.compute_units(stage, jobs, todo.as_slice(), f)? {
            slots[i] = Slot::Have(a);
        }
        Ok(())
    }

    /// After computing: fills the slots other shards may have completed meanwhile (with
    /// `fetch`), and says whether the stage is complete.
    pub fn complete_with<A, W, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job<W>],
        slots: &mut [Slot<A>],
        fetch: F,
    ) -> Result<bool, EngineError>
    where
        A: Send,
        W: Sync,
        F: Fn(&Store, &Key) -> Result<Option<A>, StoreError> + Sync,
    {
        let missing: Vec<usize> = (0..jobs.len()).filter(|&i| slots[i].is_missing()).collect();
        if missing.is_empty() {
            return Ok(true);
        }
        let store = self.store;
        let found: Vec<Result<Option<A>, StoreError>> = self.pool.install(|| {
            missing
                .par_iter()
                .map(|&i| fetch(store, &jobs[i].id.key))
                .collect()
        });
        let mut left = 0;
        for (&i, r) in missing.iter().zip(found) {
            match r? {
                Some(a) => slots[i] = Slot::Have(a),
                None => left += 1,
            }
        }
        self.stats[stage as usize].left = left;
        Ok(left == 0)
    }

    /// Starts the clock of `stage` (stopping the previous one).
    pub fn begin(&mut self, stage: Stage, jobs: usize) {
        self.tick();
        self.clock = Some((stage as usize, std::time::Instant::now()));
        let st = &mut self.stats[stage as usize];
        st.reached = true;
        st.jobs = jobs;
    }

    /// Stops the clock of the running stage.
    pub fn tick(&mut self) {
        if let Some((i, t)) = self.clock.take() {
            self.stats[i].seconds = t.elapsed().as_secs_f64();
        }
    }

    /// Runs a stage whose artifacts are all kept in memory: lookup, compute, complete.
    /// `None` when it is incomplete (jobs left to other shards).
    pub fn stage<A, W, F>(
        &mut self,
        stage: Stage,
        jobs: &[Job<W>],
        f: F,
    ) -> Result<Option<Vec<A>>, EngineError>
    where
        A: Serialize + DeserializeOwned + Send,
        W: Sync + JobCost,
        F: Fn(&Job<W>) -> Result<A, String> + Sync,
    {
        self.begin(stage, jobs.len());
        let mut slots = self.lookup::<A, W>(stage, jobs)?;
        self.fill(stage, jobs, &mut slots, f)?;
        if !self.complete_with(stage, jobs, &mut slots, |store, key| {
            store.lookup_json::<A>(key).map(Lookup::hit)
        })? {
            return Ok(None);
        }
        Ok(Some(have_all(slots)))
    }
}

/// The values of slots known to be complete.
pub(super) fn have_all<A>(slots: Vec<Slot<A>>) -> Vec<A> {
    slots
        .into_iter()
        .filter_map(|s| match s {
            Slot::Have(a) => Some(a),
            Slot::Missing => None,
        })
        .collect()
}
