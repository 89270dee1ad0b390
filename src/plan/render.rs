//! The `trmeta plan` output: stages, job counts and estimates, optionally every job.

use serde::Serialize;

use super::estimate::{counts, human_duration as duration, stage_times, BUDGET_CPU_S};
use super::memory::{human_bytes, peak, MEMORY_BOUND};
use super::{Estimate, Plan, Stage, VERSION};
use crate::experiment::Experiment;

#[derive(Serialize)]
struct PlanJson<'a> {
    name: &'a str,
    seed: u64,
    version: &'a str,
    stages: Vec<StageJson>,
    total: Totals,
    /// Estimated peak memory of a run on the plan's threads (see `plan/memory.rs`).
    estimated_peak_bytes: f64,
}

#[derive(Serialize)]
struct StageJson {
    stage: Stage,
    job_count: u64,
    env_steps: u64,
    trpo_updates: u64,
    forests: u64,
    /// Estimated CPU and wall seconds (see `plan/estimate.rs`).
    estimated_cpu_s: f64,
    estimated_wall_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    jobs: Option<serde_json::Value>,
}

#[derive(Serialize)]
struct Totals {
    job_count: u64,
    env_steps: u64,
    trpo_updates: u64,
}

/// Groups digits by thousands: 1234567 → `1_234_567`.
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push('_');
        }
        out.push(c);
    }
    out
}

fn jobs_json(plan: &Plan, stage: Stage) -> serde_json::Value {
    let v = match stage {
        Stage::Collect => serde_json::to_value(&plan.collect.jobs),
        Stage::Train => serde_json::to_value(&plan.train.jobs),
        Stage::Validate => serde_json::to_value(&plan.validate.jobs),
        Stage::Test => serde_json::to_value(&plan.test.jobs),
    };
    // Plain structs of numbers and strings: serialization cannot fail.
    v.unwrap_or_else(|e| serde_json::Value::String(format!("unserializable jobs: {e}")))
}

fn row(out: &mut String, name: &str, jobs: u64, e: &Estimate) {
    out.push_str(&format!(
        "{:<10} {:>8} {:>18} {:>14} {:>8}\n",
        name,
        jobs,
        grouped(e.env_steps),
        grouped(e.trpo_updates),
        e.forests
    ));
}

/// The `trmeta plan` output of `x`: stages, job counts and estimates (work, then the
/// estimated time on `threads` cores of this machine class), all from the plan's counts;
/// with `jobs` (the built plan), every job's key, seed and coordinates; with `json`, the same
/// as pretty JSON (a trailing newline either way).
pub fn render(x: &Experiment, jobs: Option<&Plan>, json: bool, threads: usize) -> String {
    let c = counts(x);
    let total = c.total();
    let times = stage_times(&c, threads);
    let memory = peak(x, &c, threads);
    if json {
        let doc = PlanJson {
            name: &x.name,
            seed: x.seed,
            version: VERSION,
            stages: Stage::ALL
                .iter()
                .zip(&times)
                .map(|(&s, t)| StageJson {
                    stage: s,
                    estimated_cpu_s: t.cpu_s,
                    estimated_wall_s: t.wall_s,
                    job_count: c.jobs[s as usize],
                    env_steps: c.work[s as usize].env_steps,
                    trpo_updates: c.work[s as usize].trpo_updates,
                    forests: c.work[s as usize].forests,
                    jobs: jobs.map(|plan| jobs_json(plan, s)),
                })
                .collect(),
            total: Totals {
                job_count: c.job_count(),
                env_steps: total.env_steps,
                trpo_updates: total.trpo_updates,
            },
            estimated_peak_bytes: memory.total(),
        };
        let mut s = serde_json::to_string_pretty(&doc)
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        return s;
    }
    let replicates = if x.replicates > 1 {
        format!(", {} replicates", x.replicates)
    } else {
        String::new()
    };
    let mut out = format!(
        "plan of `{}` (seed {}{replicates}, trmeta {})\n\n",
        x.name, x.seed, VERSION
    );
    out.push_str(&format!(
        "{:<10} {:>8} {:>18} {:>14} {:>8}\n",
        "stage", "jobs", "env steps (max)", "trpo updates", "forests"
    ));
    for s in Stage::ALL {
        row(&mut out, s.name(), c.jobs[s as usize], &c.work[s as usize]);
    }
    row(&mut out, "total", c.job_count(), &total);
    let cpu: f64 = times.iter().map(|t| t.cpu_s).sum();
    let wall: f64 = times.iter().map(|t| t.wall_s).sum();
    out.push_str(&format!(
        "\nestimated time on {threads} core(s) of this machine class (an estimate from \
         per-unit costs measured on it; see plan/estimate.rs):\n"
    ));
    for (s, t) in Stage::ALL.iter().zip(&times) {
        out.push_str(&format!(
            "{:<10} {:>12} wall {:>12} CPU\n",
            s.name(),
            duration(t.wall_s),
            duration(t.cpu_s)
        ));
    }
    out.push_str(&format!(
        "{:<10} {:>12} wall {:>12} CPU\n",
        "total",
        duration(wall),
        duration(cpu)
    ));
    out.push_str(&format!(
        "budget without --yes: {} CPU; {}\n",
        duration(BUDGET_CPU_S),
        if cpu > BUDGET_CPU_S {
            "this plan is over it: `trmeta run` asks for --yes"
        } else {
            "this plan is within it"
        }
    ));
    let (part, part_bytes) = memory.largest();
    out.push_str(&format!(
        "estimated peak memory on {threads} thread(s): {} (the largest part: {part}, {}); a \
         spec may ask for {} at one thread; {}\n",
        human_bytes(memory.total()),
        human_bytes(part_bytes),
        human_bytes(MEMORY_BOUND),
        if peak(x, &c, 1).total() > MEMORY_BOUND {
            "this plan is over it: `trmeta validate` and `trmeta run` refuse it"
        } else {
            "this plan is within it"
        }
    ));
    if let Some(plan) = jobs {
        for s in plan.stages() {
            out.push_str(&format!("\n[{}]\n", s.stage.name()));
            for j in &s.jobs {
                out.push_str(&format!(
                    "{:>6} {} {:>20} {}\n",
                    j.index,
                    j.key,
                    j.seed,
                    j.describe()
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thousands_are_grouped() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(1000), "1_000");
        assert_eq!(grouped(1234567), "1_234_567");
    }
}
