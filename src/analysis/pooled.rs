//! Aggregates pooled across experiments (`trmeta aggregate DIR…`): every directory's
//! `scores.csv` (read back by `report::read` into a [`ScoreFile`]) contributes its strata (one
//! per test architecture), and the statistics of [`summarise`] run over all of them at once,
//! so one number summarises several environments (rliable's "aggregate over tasks", with
//! environment × architecture as the task).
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

use crate::experiment::Normalisation;

use super::aggregates::{summarise, Aggregates, Bootstrap, ScoreRow};
use super::error::AnalysisError;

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

/// One directory's `scores.csv`: its strata, a score row per method (strata in the file's
/// order, every row with scores on every stratum), and the normalisation of every score.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreFile {
    /// The directory, as named on the command line.
    pub label: String,
    pub strata: Vec<Stratum>,
    pub rows: Vec<ScoreRow>,
    pub normalisation: Normalisation,
}

/// The pooled aggregates of the score files of several results (or golden) directories.
pub fn pool(files: Vec<ScoreFile>, settings: &PoolSettings) -> Result<Pooled, AnalysisError> {
    let Some(first) = files.first() else {
        return Err(AnalysisError::Input("no directory to pool".into()));
    };
    let normalisation = first.normalisation;
    if let Some(other) = files.iter().find(|f| f.normalisation != normalisation) {
        return Err(AnalysisError::Input(format!(
            "{} holds {} scores, {} {} ones: pool scores normalised one way",
            first.label,
            normalisation.word(),
            other.label,
            other.normalisation.word()
        )));
    }
    if normalisation == Normalisation::Raw {
        let env = |f: &ScoreFile| f.strata[0].environment.clone();
        if let Some(f) = files
            .iter()
            .find(|f| f.strata.iter().any(|s| s.environment != env(first)))
        {
            return Err(AnalysisError::Input(format!(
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
}
