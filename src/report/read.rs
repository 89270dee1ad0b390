//! Results directories read back (`trmeta compare`, `trmeta aggregate`, `trmeta figures`, a
//! sweep's comparison): the report room owns the file formats, so it is the one reader of them. Each
//! reader checks what it reads (a missing file, a bad cell is an error naming the file and the
//! line) and hands typed rows to the analysis ([`crate::analysis::compare`],
//! [`crate::analysis::pooled`]).

use std::collections::BTreeMap;
use std::path::Path;

use crate::analysis::aggregates::{RunTag, ScoreRow};
use crate::analysis::compare::{claim_keys, headlines, ClaimRow, Entry, HeadlineRow};
use crate::analysis::pooled::{ScoreFile, Stratum};
use crate::experiment::{Method, Normalisation};

use super::aggregate_table::SCORE_COLUMNS;
use super::compare::compare_plots;
use super::error::ReportError;
use super::figures::{plots_from_csv, render};
use super::importance::{importance_figure_from_csv, IMPORTANCE_FIGURE};
use super::table::header_and_rows;

/// An input error naming the file `dir/name`.
fn input_error(dir: &Path, name: &str, m: impl std::fmt::Display) -> ReportError {
    ReportError::Input(format!("{}: {m}", dir.join(name).display()))
}

/// The text of the file `dir/name`; failing to read it is an input error naming it.
fn read_text(dir: &Path, name: &str) -> Result<String, ReportError> {
    std::fs::read_to_string(dir.join(name))
        .map_err(|e| input_error(dir, name, format!("cannot read: {e}")))
}

/// The SVG figures (file name, text) a results directory's tables describe: a sweep's
/// directory (or its golden) by its `compare.csv`, any other by its `figures.csv` and, where
/// present (absent in older directories), its `importance.csv`.
pub fn read_figures(dir: &Path) -> Result<Vec<(String, String)>, ReportError> {
    let bad = |name: &'static str| move |m: String| input_error(dir, name, m);
    if dir.join("compare.csv").is_file() {
        let plots = compare_plots(&read_text(dir, "compare.csv")?).map_err(bad("compare.csv"))?;
        return render(&plots);
    }
    let plots = plots_from_csv(&read_text(dir, "figures.csv")?).map_err(bad("figures.csv"))?;
    let mut svgs = render(&plots)?;
    if dir.join("importance.csv").is_file() {
        let text = read_text(dir, "importance.csv")?;
        if let Some(svg) = importance_figure_from_csv(&text).map_err(bad("importance.csv"))? {
            svgs.push((IMPORTANCE_FIGURE.to_string(), svg));
        }
    }
    Ok(svgs)
}

/// Reads `manifest.json`, `claims.csv` and `pooled.csv` (`replicates.csv` in a directory
/// written before `pooled.csv` existed) of the results directory `dir`.
pub fn read_entry(label: &str, dir: &Path) -> Result<Entry, ReportError> {
    let bad = |name: &str, m: String| input_error(dir, name, m);
    let read = |name: &str| read_text(dir, name);
    let manifest: serde_json::Value = serde_json::from_str(&read("manifest.json")?)
        .map_err(|e| bad("manifest.json", e.to_string()))?;
    let spec_text = manifest
        .get("spec_toml")
        .and_then(|v| v.as_str())
        .ok_or_else(|| bad("manifest.json", "no `spec_toml`".into()))?;
    let spec: toml::Table = spec_text
        .parse()
        .map_err(|e: toml::de::Error| bad("manifest.json", format!("spec_toml: {e}")))?;
    let mut leaves = BTreeMap::new();
    flatten("", &toml::Value::Table(spec), &mut leaves);
    let claims = claim_rows(&read("claims.csv")?).map_err(|m| bad("claims.csv", m))?;
    // Pooled over the replicates; a directory written before `pooled.csv` existed gives
    // replicate 0's paired numbers.
    let headline = if dir.join("pooled.csv").is_file() {
        headline_rows(&read("pooled.csv")?, false).map_err(|m| bad("pooled.csv", m))?
    } else {
        headline_rows(&read("replicates.csv")?, true).map_err(|m| bad("replicates.csv", m))?
    };
    Ok(Entry {
        label: label.to_string(),
        spec: leaves,
        claims: claim_keys(&claims),
        headline: headlines(&headline),
    })
}

/// The rows of `pooled.csv`, or replicate 0's rows of `replicates.csv` (`replicate_0`).
fn headline_rows(text: &str, replicate_0: bool) -> Result<Vec<HeadlineRow>, String> {
    let (header, rows) = header_and_rows(text)?;
    let c_rep = if replicate_0 {
        Some(header.column("replicate")?)
    } else {
        None
    };
    let (c_arch, c_role) = (
        header.column("architecture")?,
        header.column("baseline_of")?,
    );
    let (c_diff, c_ci) = (
        header.column("meta_minus_method")?,
        header.column("meta_minus_method_ci")?,
    );
    let mut out = Vec::new();
    for r in rows
        .iter()
        .filter(|r| c_rep.is_none_or(|c| r.fields.get(c).map(String::as_str) == Some("0")))
    {
        out.push(HeadlineRow {
            architecture: r.fields.get(c_arch).cloned().unwrap_or_default(),
            roles: r.fields.get(c_role).cloned().unwrap_or_default(),
            diff: r.number(c_diff)?,
            ci: r.number(c_ci)?,
        });
    }
    Ok(out)
}

/// The rows of `claims.csv`.
fn claim_rows(text: &str) -> Result<Vec<ClaimRow>, String> {
    let (header, rows) = header_and_rows(text)?;
    let col = |name: &str| header.column(name);
    let (c_claim, c_holds, c_arch) = (col("claim")?, col("claim_holds")?, col("architecture")?);
    let (c_diff, c_ci, c_lower, c_bound) = (
        col("meta_minus_baseline")?,
        col("ci")?,
        col("lower")?,
        col("bound")?,
    );
    let c_decision = col("decision").ok();
    let mut out = Vec::new();
    for r in rows {
        let field = |c: usize| r.fields.get(c).cloned().unwrap_or_default();
        let claim: usize = field(c_claim)
            .parse()
            .map_err(|_| format!("line {}: bad claim number", r.line))?;
        let lower = r.number(c_lower)?;
        let bound = r.number(c_bound)?;
        out.push(ClaimRow {
            claim,
            claim_holds: field(c_holds) == "true",
            architecture: field(c_arch),
            diff: r.number(c_diff)?,
            ci: r.number(c_ci)?,
            lower,
            bound,
            decision: c_decision.map(field),
        });
    }
    Ok(out)
}

/// Every leaf of a TOML value: dotted path (array entries as `[i]`) → TOML text.
fn flatten(path: &str, v: &toml::Value, out: &mut BTreeMap<String, String>) {
    let join = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&join(k), v, out);
            }
        }
        toml::Value::Array(a) if a.iter().any(|x| x.is_table()) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&format!("{path}[{i}]"), x, out);
            }
        }
        other => {
            out.insert(path.to_string(), other.to_string());
        }
    }
}

/// Reads and checks `dir/scores.csv`: every row's stratum (environment × architecture) and
/// method, one source per method and stratum, every method with scores on every stratum.
pub fn read_scores(label: &str, dir: &Path) -> Result<ScoreFile, ReportError> {
    let bad = |m: String| input_error(dir, "scores.csv", m);
    let text = std::fs::read_to_string(dir.join("scores.csv")).map_err(|e| {
        bad(format!(
            "{e} (a results directory written before scores.csv existed gets it from `trmeta report`)"
        ))
    })?;
    let (header, records) = header_and_rows(&text).map_err(&bad)?;
    let cols = SCORE_COLUMNS
        .iter()
        .map(|c| header.column(c))
        .collect::<Result<Vec<usize>, String>>()
        .map_err(&bad)?;
    let [c_env, c_arch, c_seen, c_method, c_source, c_rep, c_run, c_score, c_norm, c_how] =
        cols[..]
    else {
        unreachable!("SCORE_COLUMNS has ten columns")
    };
    let mut out = ScoreFile {
        label: label.to_string(),
        strata: Vec::new(),
        rows: Vec::new(),
        normalisation: Normalisation::Raw,
    };
    for (i, r) in records.iter().enumerate() {
        let at = |m: String| bad(format!("line {}: {m}", r.line));
        let how = Normalisation::from_word(r.text(c_how))
            .ok_or_else(|| at(format!("unknown normalisation `{}`", r.text(c_how))))?;
        if i == 0 {
            out.normalisation = how;
        } else if how != out.normalisation {
            return Err(at("the normalisation changes within the file".into()));
        }
        let seen = match r.text(c_seen) {
            "true" => true,
            "false" => false,
            t => return Err(at(format!("seen_in_training `{t}` is not true or false"))),
        };
        let (env, arch) = (r.text(c_env), r.text(c_arch));
        let s = match out
            .strata
            .iter()
            .position(|s| s.environment == env && s.architecture == arch)
        {
            Some(s) => s,
            None => {
                out.strata.push(Stratum {
                    dir: label.to_string(),
                    environment: env.to_string(),
                    architecture: arch.to_string(),
                    seen_in_training: seen,
                });
                for row in &mut out.rows {
                    grow(row, out.strata.len());
                }
                out.strata.len() - 1
            }
        };
        let count = |t: &str| -> Result<usize, ReportError> {
            t.parse().map_err(|_| at(format!("`{t}` is not a count")))
        };
        let tag = RunTag {
            replicate: match r.text(c_rep) {
                "all" => None,
                t => Some(count(t)?),
            },
            run: count(r.text(c_run))?,
        };
        let number = |c: usize| -> Result<f64, ReportError> {
            r.number(c)
                .map_err(&at)?
                .ok_or_else(|| at(format!("no `{}`", SCORE_COLUMNS[c])))
        };
        let (raw, score) = (number(c_score)?, number(c_norm)?);
        let label = r.text(c_method);
        let m = match out.rows.iter().position(|x| x.label == label) {
            Some(m) => m,
            None => {
                let mut row = ScoreRow {
                    label: label.to_string(),
                    method: Method::from_label(label),
                    sources: Vec::new(),
                    tags: Vec::new(),
                    raw: Vec::new(),
                    scores: Vec::new(),
                };
                grow(&mut row, out.strata.len());
                out.rows.push(row);
                out.rows.len() - 1
            }
        };
        let row = &mut out.rows[m];
        let source = r.text(c_source);
        if row.tags[s].is_empty() {
            row.sources[s] = source.to_string();
        } else if row.sources[s] != source {
            return Err(at(format!(
                "{label} on {env}/{arch} holds the runs of both {} and {source}",
                row.sources[s]
            )));
        }
        row.tags[s].push(tag);
        row.raw[s].push(raw);
        row.scores[s].push(score);
    }
    if out.rows.is_empty() {
        return Err(bad("no scores".into()));
    }
    if let Some((row, s)) = out.rows.iter().find_map(|row| {
        let s = row.tags.iter().position(Vec::is_empty)?;
        Some((row, s))
    }) {
        let st = &out.strata[s];
        return Err(bad(format!(
            "{} has no scores on {}/{}",
            row.label, st.environment, st.architecture
        )));
    }
    Ok(out)
}

/// Extends a row to `strata` (empty) strata.
fn grow(row: &mut ScoreRow, strata: usize) {
    row.sources.resize(strata, String::new());
    row.tags.resize(strata, Vec::new());
    row.raw.resize(strata, Vec::new());
    row.scores.resize(strata, Vec::new());
}
