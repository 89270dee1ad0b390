//! Aggregates pooled across experiments (`trmeta aggregate DIR…`): every directory's
//! `scores.csv` contributes its strata (one per test architecture), and the statistics of
//! [`summarise`] run over all of them at once, so one number summarises several environments
//! (rliable's "aggregate over tasks", with environment × architecture as the task).
//!
//! **What is pooled.** A method is pooled when every directory has it (by label: `meta`,
//! `random`, `fixed:0.1`, the composites `best_fixed` and `best_schedule`, …); the others are
//! listed as left out. Scores are pooled as each directory normalised them; pooling
//! `fixed_range` scores with `raw` ones, or `raw` scores of different environments (returns on
//! different scales), is refused with an error.
//!
//! **Weights.** As within one experiment: the mean and IQM pool every score, so a stratum
//! with more runs (meta's strata hold every replicate's) weighs more; the median (of the
//! strata's means) and P(meta > m) weigh every stratum alike.
//!
//! **Seeds.** The bootstrap streams are derived, exactly as within an experiment, from a
//! seed (`--seed`, 0 by default) and the methods behind the strata: pooling one directory
//! with `--seed` set to its master seed reproduces its `aggregates.csv` bit for bit.

use std::fmt::Write as _;
use std::path::Path;

use crate::experiment::{Method, Normalisation};

use super::aggregate_table::{
    aggregates_table, gap_line, methods_markdown, profile_figure, summarise, Aggregates, Bootstrap,
    RunTag, ScoreRow, SCORE_COLUMNS,
};
use super::error::ReportError;
use super::figures::percent;
use super::table::{header_and_rows, Table};
use super::tables::push;

/// One stratum of the pool.
#[derive(Clone, Debug, PartialEq)]
pub struct Stratum {
    /// The directory it came from, as named on the command line.
    pub dir: String,
    pub environment: String,
    pub architecture: String,
    pub seen_in_training: bool,
}

/// The pooled aggregates and what they rest on.
#[derive(Clone, Debug, PartialEq)]
pub struct Pooled {
    pub strata: Vec<Stratum>,
    pub normalisation: Normalisation,
    pub bootstrap: Bootstrap,
    pub aggregates: Aggregates,
    /// Methods some directory lacks (not pooled), in the order first seen.
    pub left_out: Vec<String>,
}

/// How the pooled intervals are drawn; `gamma: None` takes the spec's default for the
/// normalisation (1 under `fixed_range`, no gap under `raw`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoolSettings {
    pub seed: u64,
    pub reps: usize,
    pub level: f64,
    pub gamma: Option<f64>,
}

/// One directory's `scores.csv`.
struct DirScores {
    label: String,
    strata: Vec<Stratum>,
    rows: Vec<ScoreRow>,
    normalisation: Normalisation,
}

/// Reads and checks `dir/scores.csv`.
fn read_scores(label: &str, dir: &Path) -> Result<DirScores, ReportError> {
    let path = dir.join("scores.csv");
    let bad = |m: String| ReportError::Input(format!("{}: {m}", path.display()));
    let text = std::fs::read_to_string(&path).map_err(|e| {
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
    let mut out = DirScores {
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

/// The pooled aggregates of the results (or golden) directories `dirs`, each `(label, path)`.
pub fn pool(dirs: &[(String, &Path)], settings: &PoolSettings) -> Result<Pooled, ReportError> {
    let files = dirs
        .iter()
        .map(|(label, dir)| read_scores(label, dir))
        .collect::<Result<Vec<_>, _>>()?;
    let Some(first) = files.first() else {
        return Err(ReportError::Input("no directory to pool".into()));
    };
    let normalisation = first.normalisation;
    if let Some(other) = files.iter().find(|f| f.normalisation != normalisation) {
        return Err(ReportError::Input(format!(
            "{} holds {} scores, {} {} ones: pool scores normalised one way",
            first.label,
            normalisation.word(),
            other.label,
            other.normalisation.word()
        )));
    }
    if normalisation == Normalisation::Raw {
        let env = |f: &DirScores| f.strata[0].environment.clone();
        if let Some(f) = files
            .iter()
            .find(|f| f.strata.iter().any(|s| s.environment != env(first)))
        {
            return Err(ReportError::Input(format!(
                "{} and {} hold raw scores of different environments ({} and {}), which are not on one scale: pool `normalise = \"fixed_range\"` results",
                first.label,
                f.label,
                env(first),
                f.strata
                    .iter()
                    .find(|s| s.environment != env(first))
                    .map_or("", |s| s.environment.as_str())
            )));
        }
    }
    let mut labels: Vec<String> = Vec::new();
    for f in &files {
        for r in &f.rows {
            if !labels.contains(&r.label) {
                labels.push(r.label.clone());
            }
        }
    }
    let in_all = |l: &str| files.iter().all(|f| f.rows.iter().any(|r| r.label == l));
    let (pooled, left_out): (Vec<String>, Vec<String>) =
        labels.into_iter().partition(|l| in_all(l));
    let rows: Vec<ScoreRow> = pooled
        .iter()
        .map(|l| {
            let mut row: Option<ScoreRow> = None;
            for f in &files {
                let r = f
                    .rows
                    .iter()
                    .find(|r| &r.label == l)
                    .expect("in every file");
                match &mut row {
                    None => row = Some(r.clone()),
                    Some(acc) => {
                        acc.sources.extend(r.sources.iter().cloned());
                        acc.tags.extend(r.tags.iter().cloned());
                        acc.raw.extend(r.raw.iter().cloned());
                        acc.scores.extend(r.scores.iter().cloned());
                    }
                }
            }
            row.expect("at least one file")
        })
        .collect();
    let bootstrap = Bootstrap {
        seed: settings.seed,
        reps: settings.reps,
        level: settings.level,
        gamma: settings.gamma.or(match normalisation {
            Normalisation::FixedRange => Some(1.0),
            Normalisation::Raw => None,
        }),
    };
    let (methods, taus) = summarise(&rows, &bootstrap);
    Ok(Pooled {
        strata: files.into_iter().flat_map(|f| f.strata).collect(),
        normalisation,
        bootstrap,
        aggregates: Aggregates {
            methods,
            scales: Vec::new(),
            taus,
            claims: Vec::new(),
        },
        left_out,
    })
}

impl Pooled {
    /// The environments of the strata, each once, in order.
    pub fn environments(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for s in &self.strata {
            if !out.contains(&s.environment.as_str()) {
                out.push(&s.environment);
            }
        }
        out
    }

    /// `aggregates.csv` of the pool (the columns of an experiment's).
    pub fn table(&self) -> Result<Table, ReportError> {
        aggregates_table(self.normalisation, &self.aggregates)
    }

    /// The pool's `aggregates.md`: its strata, how it was computed, the table.
    pub fn markdown(&self) -> Result<String, ReportError> {
        let b = &self.bootstrap;
        let envs = self.environments();
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Aggregates over {} test architectures of {}\n",
            self.strata.len(),
            envs.join(", ")
        );
        let mut t = Table::new(&[
            "stratum",
            "directory",
            "environment",
            "architecture",
            "seen in training",
            "meta's runs",
        ]);
        let meta = self
            .aggregates
            .methods
            .iter()
            .find(|m| m.row.method == Some(Method::Meta));
        for (i, st) in self.strata.iter().enumerate() {
            push(
                &mut t,
                "aggregates.md",
                vec![
                    (i + 1).into(),
                    st.dir.as_str().into(),
                    st.environment.as_str().into(),
                    st.architecture.as_str().into(),
                    st.seen_in_training.into(),
                    meta.map_or(0, |m| m.row.scores[i].len()).into(),
                ],
            )?;
        }
        s.push_str(&t.to_markdown());
        s.push('\n');
        let _ = writeln!(
            s,
            "- scores: as each directory's scores.csv holds them ({}); a diverged run scores −∞",
            match self.normalisation {
                Normalisation::FixedRange =>
                    "normalised per architecture by its worst and best fixed λ's mean test score",
                Normalisation::Raw => "not normalised",
            }
        );
        let _ = writeln!(
            s,
            "- methods: those every directory has; best_fixed and best_schedule take each stratum's best on test{}",
            if self.left_out.is_empty() {
                String::new()
            } else {
                format!(" (left out: {})", self.left_out.join(", "))
            }
        );
        let _ = writeln!(
            s,
            "- weights: mean and IQM pool every score (meta's strata hold every replicate's runs); the median (of the strata's means) and P(meta > method) weigh the strata alike"
        );
        let _ = writeln!(
            s,
            "- intervals: {}% stratified bootstrap percentile intervals (strata resampled within themselves), {} resamples, seed {}",
            percent(b.level),
            b.reps,
            b.seed
        );
        s.push_str(&gap_line(b.gamma));
        s.push('\n');
        s.push_str(&methods_markdown(&self.aggregates, "aggregates.md")?);
        Ok(s)
    }

    /// The pool's performance profile (`profile.svg`), when it has finite scores.
    pub fn profile_svg(&self) -> Result<Option<String>, ReportError> {
        let title = format!(
            "{}: performance profile over {} test architectures",
            self.environments().join(", "),
            self.strata.len()
        );
        match profile_figure(
            &title,
            self.normalisation,
            self.bootstrap.level,
            &self.aggregates,
        ) {
            Some((_, plot)) => plot.to_svg().map(Some).map_err(|source| ReportError::Plot {
                file: "profile.svg".into(),
                source,
            }),
            None => Ok(None),
        }
    }
}
