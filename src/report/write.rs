//! The result directory `results/<spec>/<profile>/` of an experiment: every table, figure and
//! the manifest, rendered from an [`Outcome`] and written atomically.
//!
//! | file | what |
//! | ---- | ---- |
//! | `curves.csv` | per (architecture, method, step): runs, diverged, return mean and CI, λ mean and CI |
//! | `runs.csv` | per (architecture, method, run, step): the test values behind every mean |
//! | `validation.csv` | per candidate ((H, ψ) model or fixed λ): sessions, score mean and CI, chosen |
//! | `validation_runs.csv` | per (candidate, task, architecture, run, step): the validation sessions |
//! | `dataset.csv` | the meta-dataset ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩ with session metadata |
//! | `replicates.csv` | per (replicate, architecture, method): score mean and CI, meta − method paired over runs, which claim baseline it is (see [`crate::analysis::replicates`]) |
//! | `pooled.csv` | per (architecture, method): score and meta − method pooled over the crossed design replicate × test run, with df, p-value and variance components (see [`crate::analysis::replicates`]) |
//! | `aggregates.csv` | per method: mean, median, IQM, optimality gap of the normalised scores and P(meta > method), with stratified bootstrap intervals (see [`crate::analysis::aggregates`]) |
//! | `scores.csv` | per (method or composite, architecture, replicate, run): the raw and normalised score the aggregates read (`trmeta aggregate` pools it across experiments) |
//! | `importance.csv` | per input of replicate 0's chosen model (metafeatures, log10 λ): impurity and permutation importance with ranks (see [`super::importance`]) |
//! | `summary.md` | per architecture and method: mean and final return with CI, best fixed λ, paired meta − best fixed; the aggregates; the importances |
//! | `claims.md` | each `[[claims]]` and `aggregates.claims` entry evaluated (see [`crate::analysis::claims`]) |
//! | `claims.csv` | the rows each claim's verdict rests on, with their numbers, decision and the runs that would decide it (`trmeta compare` reads it) |
//! | `figures/<arch>-return.svg`, `figures/<arch>-lambda.svg` | return curves and λ_t per step with CI bands |
//! | `figures/profile.svg` | the performance profile: per method, the fraction of runs above τ, with bootstrap bands |
//! | `figures/importance.svg` | the chosen model's importances per input (bars; from `importance.csv`, so `trmeta figures` redraws it) |
//! | `figures.csv` | every point the figures draw (`trmeta figures` renders them from it alone) |
//! | `manifest.json` | resolved spec, hashes, versions, machine facts, SHA-256 of every other file |
//!
//! The tables are rendered by [`super::tables`], the summary by [`super::summary`], the figures
//! by [`super::figures`], the manifest by [`super::manifest`]; every number they show comes
//! from [`crate::analysis`] (the definitions behind each: [`crate::analysis::curves`], and
//! [`crate::outcome::queries`] for a session's score and the best fixed λ).
//!
//! **Determinism.** Every table is a pure function of the outcome: rows in outcome order
//! (architectures in `policy.test` order, methods in plan order, runs in run order), columns
//! fixed, task parameters in sorted name order, floats by [`fmt_f64`](super::fmt::fmt_f64)
//! (exact) or [`fmt_sig`](super::fmt::fmt_sig) (Markdown). Machine facts (git commit, rustc, target, CPU features, threads) are given by
//! the caller in [`RunFacts`] and appear in `manifest.json` only.
//!
//! **Writing.** All contents are computed first; then the directory is replaced as a set
//! ([`crate::dirset`]): every file is written into a staging sibling, and one swap puts the
//! set in place. A failure before the swap (a full disk) leaves the previous set whole; a kill
//! at any moment leaves the previous set or the new one, whole (an interrupted fallback swap
//! is completed or undone by the next write). Stale `*.svg` in `figures/` (an architecture no
//! longer tested) are not carried into the new set; other files there are.

use std::path::{Path, PathBuf};

use crate::analysis::aggregates::{aggregates, AggregateVerdict};
use crate::analysis::claims::{self, ClaimVerdict};
use crate::analysis::replicates::{pooled_rows, replicate_rows};
use crate::dirset::replace_dir;
use crate::outcome::Outcome;
use crate::store::sha256_hex;

use super::aggregate_table::{
    aggregate_claim_line, aggregate_section, aggregates_table, claims_section, profile_plot,
    scores_table,
};
use super::claims::{claim_line, claims_table};
use super::claims_md;
use super::error::ReportError;
use super::figures::{figures_table, plots, render};
use super::importance::{importance_figure, importance_section, importance_table};
use super::manifest::{manifest_json, RunFacts};
use super::replicates::{pooled_table, replicates_table};
use super::summary::summary_markdown;
use super::tables::{
    curves_table, dataset_table, runs_table, validation_runs_table, validation_table,
};

/// Every file of a results directory, rendered but not yet written.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// `(relative path with '/', bytes)` in write order; `manifest.json` last.
    pub files: Vec<(String, Vec<u8>)>,
    /// The claim verdicts, in spec order.
    pub claims: Vec<ClaimVerdict>,
    /// The aggregate claims' verdicts, in spec order.
    pub aggregate_claims: Vec<AggregateVerdict>,
}

impl Rendered {
    /// The bytes of the file `name` (`"curves.csv"`, `"figures/linear-return.svg"`).
    pub fn file(&self, name: &str) -> Option<&[u8]> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, b)| b.as_slice())
    }

    /// Whether a claim with `required = true` fails.
    pub fn required_failed(&self) -> bool {
        self.claims.iter().any(|c| c.required && !c.holds)
            || self
                .aggregate_claims
                .iter()
                .any(|c| c.claim.required && !c.holds)
    }
}

/// What [`write_results`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The results directory.
    pub dir: PathBuf,
    /// `(relative path, SHA-256 hex)` of every file written, in write order (manifest last).
    pub files: Vec<(String, String)>,
    /// The claim verdicts, in spec order.
    pub claims: Vec<ClaimVerdict>,
    /// The aggregate claims' verdicts, in spec order.
    pub aggregate_claims: Vec<AggregateVerdict>,
    /// Whether a required claim fails (`trmeta run` then exits 1).
    pub required_failed: bool,
}

impl Written {
    /// One line per claim verdict, then per aggregate claim verdict.
    pub fn claim_lines(&self) -> Vec<String> {
        self.claims
            .iter()
            .map(claim_line)
            .chain(self.aggregate_claims.iter().map(aggregate_claim_line))
            .collect()
    }
}

/// Renders every file of the results directory (see the module doc) without writing.
pub fn render_results(outcome: &Outcome, facts: &RunFacts) -> Result<Rendered, ReportError> {
    check(outcome)?;
    let level = outcome.ci_level;
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    let mut put = |name: &str, text: String| files.push((name.to_string(), text.into_bytes()));

    put("curves.csv", curves_table(outcome)?.to_csv());
    put("runs.csv", runs_table(outcome)?.to_csv());
    put("validation.csv", validation_table(outcome, level)?.to_csv());
    put(
        "validation_runs.csv",
        validation_runs_table(outcome)?.to_csv(),
    );
    put("dataset.csv", dataset_table(outcome)?.to_csv());
    put(
        "replicates.csv",
        replicates_table(&replicate_rows(outcome)?)?.to_csv(),
    );
    put("pooled.csv", pooled_table(&pooled_rows(outcome)?)?.to_csv());
    let agg = aggregates(outcome);
    put(
        "aggregates.csv",
        aggregates_table(outcome.aggregates.normalisation, &agg)?.to_csv(),
    );
    put("scores.csv", scores_table(outcome, &agg)?.to_csv());
    put("importance.csv", importance_table(outcome)?.to_csv());
    let verdicts = claims::evaluate(outcome)?;
    put(
        "summary.md",
        summary_markdown(outcome)?
            + &aggregate_section(outcome, &agg)?
            + &importance_section(outcome)?
            + &claims_md::decided_section(&verdicts, level),
    );
    put(
        "claims.md",
        claims_md::render(outcome, &verdicts) + &claims_section(&agg),
    );
    put(
        "claims.csv",
        claims_table(&verdicts, outcome.ci_level)?.to_csv(),
    );
    // The figures and the table of what they draw, from one set of plots: `trmeta figures`
    // renders the same SVGs from figures.csv alone.
    let mut plots = plots(outcome)?;
    plots.extend(profile_plot(outcome, &agg));
    put("figures.csv", figures_table(&plots)?.to_csv());
    for (name, svg) in render(&plots)? {
        put(&name, svg);
    }
    if let Some((name, svg)) = importance_figure(outcome)? {
        put(&name, svg);
    }
    let manifest = manifest_json(outcome, facts, &files);
    files.push(("manifest.json".to_string(), manifest.into_bytes()));
    Ok(Rendered {
        files,
        claims: verdicts,
        aggregate_claims: agg.claims,
    })
}

/// Renders the results of `outcome` and writes them into `dir` as one set
/// ([`crate::dirset::replace_dir`]): every file staged next to `dir`, then swapped in whole.
/// Figures of architectures no longer tested are dropped; anything else already in `dir`
/// (a user's notes) is carried over.
pub fn write_results(
    outcome: &Outcome,
    dir: &Path,
    facts: &RunFacts,
) -> Result<Written, ReportError> {
    let rendered = render_results(outcome, facts)?;
    replace_dir(dir, &rendered.files, is_stale_figure)?;
    let written = rendered
        .files
        .iter()
        .map(|(name, bytes)| (name.clone(), sha256_hex(bytes)))
        .collect();
    let required_failed = rendered.required_failed();
    Ok(Written {
        dir: dir.to_path_buf(),
        files: written,
        claims: rendered.claims,
        aggregate_claims: rendered.aggregate_claims,
        required_failed,
    })
}

/// A figure of the previous set that the new one does not hold (an architecture no longer
/// tested): dropped, not carried over.
fn is_stale_figure(rel: &str) -> bool {
    rel.starts_with("figures/") && rel.ends_with(".svg")
}

// ---------------------------------------------------------------------------------------
// Consistency
// ---------------------------------------------------------------------------------------

/// Every architecture's methods share their runs, and no session has more steps than
/// planned (an outcome assembled by hand, e.g. in a test, may break either).
fn check(outcome: &Outcome) -> Result<(), ReportError> {
    for arch in &outcome.test {
        let Some(first) = arch.methods.first() else {
            continue;
        };
        let runs: Vec<usize> = first.runs.iter().map(|r| r.run).collect();
        for m in &arch.methods {
            let these: Vec<usize> = m.runs.iter().map(|r| r.run).collect();
            if these != runs {
                return Err(ReportError::Inconsistent(format!(
                    "{}: method {} has runs {these:?} but {} has {runs:?}; paired comparisons need the same runs",
                    arch.architecture, m.method.label(), first.method.label()
                )));
            }
            if let Some(r) = m
                .runs
                .iter()
                .find(|r| r.log.steps.len() > outcome.test_steps)
            {
                return Err(ReportError::Inconsistent(format!(
                    "{} {} run {} has {} steps, more than test.steps = {}",
                    arch.architecture,
                    m.method.label(),
                    r.run,
                    r.log.steps.len(),
                    outcome.test_steps
                )));
            }
        }
    }
    for r in &outcome.replicates {
        for (arch, meta) in outcome.test.iter().zip(&r.meta) {
            let Some(first) = arch.methods.first() else {
                continue;
            };
            let runs: Vec<usize> = first.runs.iter().map(|x| x.run).collect();
            let these: Vec<usize> = meta.runs.iter().map(|x| x.run).collect();
            if these != runs {
                return Err(ReportError::Inconsistent(format!(
                    "{}: replicate {}'s meta has runs {these:?} but {} has {runs:?}",
                    arch.architecture,
                    r.replicate,
                    first.method.label()
                )));
            }
        }
        if r.meta.len() != outcome.test.len() {
            return Err(ReportError::Inconsistent(format!(
                "replicate {} has meta sessions for {} architectures, the test {}",
                r.replicate,
                r.meta.len(),
                outcome.test.len()
            )));
        }
    }
    Ok(())
}
