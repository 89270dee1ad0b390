//! The CSV tables of the results directory: `curves.csv`, `runs.csv`, `validation.csv`,
//! `validation_runs.csv` and `dataset.csv` (the file table is in `write.rs`, the definitions in
//! [`crate::analysis::curves`]).

use std::collections::BTreeSet;

use crate::analysis::curves::{candidate_ci, curve_stats};
use crate::experiment::Candidate;
use crate::outcome::Outcome;
use crate::session::SessionLog;

use super::error::ReportError;
use super::table::{Cell, Table};

fn empty() -> Cell {
    Cell::Text(String::new())
}

fn opt(x: Option<f64>) -> Cell {
    x.map(Cell::Float).unwrap_or_else(empty)
}

pub(super) fn push(table: &mut Table, file: &str, row: Vec<Cell>) -> Result<(), ReportError> {
    table.push(row).map_err(|source| ReportError::Table {
        file: file.to_string(),
        source,
    })
}

// ---------------------------------------------------------------------------------------
// curves.csv
// ---------------------------------------------------------------------------------------

/// The columns of `curves.csv`.
pub const CURVES_COLUMNS: [&str; 11] = [
    "environment",
    "architecture",
    "seen_in_training",
    "method",
    "step",
    "runs",
    "diverged",
    "return_mean",
    "return_ci",
    "lambda_mean",
    "lambda_ci",
];

/// `curves.csv`: one row per (architecture, method, step), steps 0..=`test.steps`.
pub fn curves_table(outcome: &Outcome) -> Result<Table, ReportError> {
    let mut t = Table::new(&CURVES_COLUMNS);
    for arch in &outcome.test {
        for m in &arch.methods {
            for s in curve_stats(m, outcome.test_steps, outcome.ci_level)? {
                push(
                    &mut t,
                    "curves.csv",
                    vec![
                        Cell::from(outcome.env.as_str()),
                        Cell::from(arch.architecture.as_str()),
                        Cell::from(arch.seen_in_training),
                        Cell::from(m.method.label()),
                        Cell::from(s.step),
                        Cell::from(s.runs),
                        Cell::from(s.diverged),
                        opt(s.ret.map(|c| c.mean)),
                        opt(s.ret.map(|c| c.half_width)),
                        opt(s.lambda.map(|c| c.mean)),
                        opt(s.lambda.map(|c| c.half_width)),
                    ],
                )?;
            }
        }
    }
    Ok(t)
}

// ---------------------------------------------------------------------------------------
// runs.csv, validation_runs.csv
// ---------------------------------------------------------------------------------------

/// The per-step columns of the session tables (after the identifying ones).
pub const STEP_COLUMNS: [&str; 11] = [
    "step",
    "return_mean",
    "return_var",
    "update",
    "lambda",
    "kl",
    "surrogate_change",
    "halvings",
    "accepted",
    "non_finite",
    "stopped",
];

/// The `stopped` cell of a session that did not stop.
pub const NOT_STOPPED: &str = "no";

/// Sorted union of the task parameter names.
fn task_names<'a>(tasks: impl Iterator<Item = &'a [(String, f64)]>) -> Vec<String> {
    let mut names = BTreeSet::new();
    for t in tasks {
        for (n, _) in t {
            names.insert(n.clone());
        }
    }
    names.into_iter().collect()
}

fn task_cells(names: &[String], task: &[(String, f64)]) -> Vec<Cell> {
    names
        .iter()
        .map(|n| opt(task.iter().find(|(k, _)| k == n).map(|(_, v)| *v)))
        .collect()
}

/// Rows `step = 0..=steps.len()` of one session: the last row is B_T (no update: `update` is
/// false, its float update cells empty, `halvings` 0, `accepted` and `non_finite` false) and
/// carries the stop reason (`stopped`, [`NOT_STOPPED`] otherwise). No integer, boolean or
/// text cell is ever empty, so pandas reads each column with one dtype.
fn session_rows(prefix: &[Cell], log: &SessionLog, task: &[Cell]) -> Vec<Vec<Cell>> {
    let mut rows = Vec::with_capacity(log.steps.len() + 1);
    for s in &log.steps {
        let mut row = prefix.to_vec();
        row.extend([
            Cell::from(s.t),
            Cell::Float(s.return_mean),
            Cell::Float(s.return_var),
            Cell::from(true),
            Cell::Float(s.lambda),
            Cell::Float(s.kl),
            Cell::Float(s.surrogate_change),
            Cell::from(s.halvings),
            Cell::from(s.accepted),
            Cell::from(s.non_finite),
            Cell::from(NOT_STOPPED),
        ]);
        row.extend_from_slice(task);
        rows.push(row);
    }
    let mut row = prefix.to_vec();
    row.extend([
        Cell::from(log.steps.len()),
        Cell::Float(log.final_return_mean),
        Cell::Float(log.final_return_var),
        Cell::from(false),
        empty(),
        empty(),
        empty(),
        Cell::from(0usize),
        Cell::from(false),
        Cell::from(false),
        Cell::Text(
            log.stopped
                .as_ref()
                .map(|s| format!("step {}: {}", s.step, s.reason))
                .unwrap_or_else(|| NOT_STOPPED.to_string()),
        ),
    ]);
    row.extend_from_slice(task);
    rows.push(row);
    rows
}

/// `runs.csv`: every test session, one row per (architecture, method, run, step).
pub fn runs_table(outcome: &Outcome) -> Result<Table, ReportError> {
    let names = task_names(
        outcome
            .test
            .iter()
            .flat_map(|a| a.methods.iter())
            .flat_map(|m| m.runs.iter())
            .map(|r| r.task.as_slice()),
    );
    let mut t = Table::new(&session_columns(
        ["architecture", "seen_in_training", "method", "run"],
        &names,
    ));
    for arch in &outcome.test {
        for m in &arch.methods {
            for r in &m.runs {
                let prefix = [
                    Cell::from(arch.architecture.as_str()),
                    Cell::from(arch.seen_in_training),
                    Cell::from(m.method.label()),
                    Cell::from(r.run),
                ];
                for row in session_rows(&prefix, &r.log, &task_cells(&names, &r.task)) {
                    push(&mut t, "runs.csv", row)?;
                }
            }
        }
    }
    Ok(t)
}

/// The header of a per-session table (`runs.csv`, `validation_runs.csv`): the session's
/// coordinates, the per-step columns, then one `task_<name>` column per task parameter.
fn session_columns(coords: [&str; 4], task_names: &[String]) -> Vec<String> {
    coords
        .iter()
        .chain(STEP_COLUMNS.iter())
        .map(|s| s.to_string())
        .chain(task_names.iter().map(|n| format!("task_{n}")))
        .collect()
}

/// `validation_runs.csv`: every validation session, one row per (candidate, task,
/// architecture, run, step).
pub fn validation_runs_table(outcome: &Outcome) -> Result<Table, ReportError> {
    let names = task_names(
        outcome
            .validation_runs
            .iter()
            .map(|r| r.task_values.as_slice()),
    );
    let mut t = Table::new(&session_columns(
        ["candidate", "task", "architecture", "run"],
        &names,
    ));
    for r in &outcome.validation_runs {
        let prefix = [
            Cell::from(r.candidate.label()),
            Cell::from(r.task),
            Cell::from(r.architecture.as_str()),
            Cell::from(r.run),
        ];
        for row in session_rows(&prefix, &r.log, &task_cells(&names, &r.task_values)) {
            push(&mut t, "validation_runs.csv", row)?;
        }
    }
    Ok(t)
}

// ---------------------------------------------------------------------------------------
// validation.csv
// ---------------------------------------------------------------------------------------

/// `validation.csv`: per candidate, its sessions, the mean score that ranked it (−∞ when a
/// session diverged), the CI of its finite scores, and whether it was chosen (the model among
/// models, the fixed λ among fixed λ).
pub fn validation_table(outcome: &Outcome, level: f64) -> Result<Table, ReportError> {
    let mut t = Table::new(&[
        "candidate",
        "kind",
        "horizon",
        "min_split",
        "lambda",
        "criterion",
        "sessions",
        "diverged",
        "score_mean",
        "score_ci",
        "chosen",
    ]);
    let criterion = outcome.validation.criterion.name();
    for c in &outcome.validation.candidates {
        let label = c.candidate.label();
        let (diverged, ci) = candidate_ci(c, level)?;
        let (kind, horizon, min_split, lambda) = match c.candidate {
            Candidate::Model { fqi, .. } => (
                "model",
                Cell::from(fqi.horizon),
                opt(Some(fqi.min_split)),
                empty(),
            ),
            // H = 0: no model (a horizon is ≥ 1), so the column stays integer.
            Candidate::Fixed(l) => ("fixed", Cell::from(0usize), empty(), opt(Some(l))),
        };
        push(
            &mut t,
            "validation.csv",
            vec![
                Cell::from(label),
                Cell::from(kind),
                horizon,
                min_split,
                lambda,
                Cell::from(criterion),
                Cell::from(c.scores.len()),
                Cell::from(diverged),
                Cell::Float(c.mean),
                opt(ci.map(|c| c.half_width)),
                Cell::from(c.chosen),
            ],
        )?;
    }
    Ok(t)
}

// ---------------------------------------------------------------------------------------
// dataset.csv
// ---------------------------------------------------------------------------------------

/// `dataset.csv`: the meta-dataset, one row per tuple ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩ in
/// (session, step) order, with the session's architecture and task.
pub fn dataset_table(outcome: &Outcome) -> Result<Table, ReportError> {
    let names = task_names(outcome.dataset.iter().map(|r| r.task.as_slice()));
    let phi = &outcome.metafeature_names;
    let mut columns: Vec<String> = ["session", "step", "architecture"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    columns.extend(names.iter().map(|n| format!("task_{n}")));
    columns.extend(phi.iter().cloned());
    columns.extend(["lambda".to_string(), "reward".to_string()]);
    columns.extend(phi.iter().map(|n| format!("next_{n}")));
    columns.push("last".to_string());
    let mut t = Table::new(&columns);
    for row in outcome.dataset_rows() {
        let tr = &row.transition;
        if tr.phi.len() != phi.len() || tr.next_phi.len() != phi.len() {
            return Err(ReportError::Inconsistent(format!(
                "dataset session {} step {}: φ has {} and next φ {} values, expected {}",
                row.session,
                row.step,
                tr.phi.len(),
                tr.next_phi.len(),
                phi.len()
            )));
        }
        let mut cells = vec![
            Cell::from(row.session),
            Cell::from(row.step),
            Cell::from(row.architecture),
        ];
        cells.extend(task_cells(&names, row.task));
        cells.extend(tr.phi.iter().map(|&x| Cell::Float(x)));
        cells.push(Cell::Float(tr.lambda));
        cells.push(Cell::Float(tr.reward));
        cells.extend(tr.next_phi.iter().map(|&x| Cell::Float(x)));
        cells.push(Cell::from(tr.last));
        push(&mut t, "dataset.csv", cells)?;
    }
    Ok(t)
}
