//! `trmeta plan --explain`: per stage, how many jobs are cached and why the others are not,
//! from the index entry the engine writes beside each artifact.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::plan::{self, JobId, Plan, Stage};
use crate::store::{Lookup, Store};

use super::exec::{index_key, IndexEntry};
use super::EngineError;

/// Why the jobs of one stage are or are not cached.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct StageExplanation {
    pub stage: Stage,
    pub jobs: usize,
    pub cached: usize,
    /// Reason → number of jobs not cached for it, sorted by reason.
    pub reasons: BTreeMap<String, usize>,
}

/// Per stage: how many jobs are cached, and why the others are not.
pub fn explain(plan: &Plan, store: &Store) -> Result<Vec<StageExplanation>, EngineError> {
    let mut out = Vec::new();
    for sp in plan.stages() {
        let mut ex = StageExplanation {
            stage: sp.stage,
            jobs: sp.jobs.len(),
            cached: 0,
            reasons: BTreeMap::new(),
        };
        for job in &sp.jobs {
            let reason = match store.lookup(&job.key)? {
                Lookup::Hit(_) => {
                    ex.cached += 1;
                    continue;
                }
                Lookup::Corrupt(c) => format!("corrupt artifact ({})", c.reason),
                Lookup::Missing => why_missing(&plan.experiment.name, store, job)?,
            };
            *ex.reasons.entry(reason).or_insert(0) += 1;
        }
        out.push(ex);
    }
    let _ = store.take_corruptions();
    Ok(out)
}

fn why_missing(name: &str, store: &Store, job: &JobId) -> Result<String, EngineError> {
    let Some(prev) = store.get_json::<IndexEntry>(&index_key(name, job))? else {
        return Ok("never computed".to_string());
    };
    if prev.version != plan::VERSION {
        return Ok(format!(
            "trmeta version changed ({} → {})",
            prev.version,
            plan::VERSION
        ));
    }
    if *prev.fragment != *job.fragment {
        let a: serde_json::Value = serde_json::from_str(&prev.fragment).unwrap_or_default();
        let b: serde_json::Value = serde_json::from_str(&job.fragment).unwrap_or_default();
        let mut paths = Vec::new();
        diff_paths(&a, &b, String::new(), &mut paths);
        return Ok(format!("spec changed: {}", paths.join(", ")));
    }
    if *prev.inputs != *job.inputs {
        return Ok("inputs changed (an upstream job changed)".to_string());
    }
    Ok("artifact removed".to_string())
}
/// Paths (`inner.cg_iterations`) at which two JSON values differ, at most 5.
fn diff_paths(a: &serde_json::Value, b: &serde_json::Value, at: String, out: &mut Vec<String>) {
    use serde_json::Value;
    if out.len() >= 5 || a == b {
        return;
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                diff_paths(
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    p,
                    out,
                );
            }
        }
        _ => out.push(if at.is_empty() {
            "(fragment)".into()
        } else {
            at
        }),
    }
}

/// Text of [`explain`] for `trmeta plan --explain`.
pub fn render_explain(ex: &[StageExplanation]) -> String {
    let mut s = String::new();
    for st in ex {
        s.push_str(&format!(
            "{:<9} {:>6} jobs: {:>6} cached, {:>6} to run\n",
            st.stage.name(),
            st.jobs,
            st.cached,
            st.jobs - st.cached
        ));
        for (reason, n) in &st.reasons {
            s.push_str(&format!("{:>16} {n:>6}  {reason}\n", ""));
        }
    }
    s
}
