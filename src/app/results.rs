//! The commands that read results directories back: `trmeta compare` (directories side by
//! side), `trmeta aggregate` (their test scores pooled) and `trmeta figures` (the SVGs from a
//! directory's `figures.csv`, a sweep's `compare.csv`). Each checks its `--out` first, reads
//! through [`crate::report::read`], computes through [`crate::analysis`] and returns what the
//! CLI prints; the files go out with [`Comparison::write`] / [`Aggregated::write`].

use std::path::{Path, PathBuf};

use crate::analysis::pooled::{pool, PoolSettings};
use crate::experiment::AggregateSettings;
use crate::report::compare::{compare_markdown, compare_table};
use crate::report::pooled::{pooled_markdown, pooled_profile_svg, pooled_table};
use crate::report::read::{read_entry, read_figures, read_scores};
use crate::report::ReportError;
use crate::spec::AGGREGATE_REPS;
use crate::store::write_atomic;

use super::{output_dir, AppError, Layout};

/// What `compare --out` writes.
pub const COMPARE_FILES: &[&str] = &["compare.csv", "compare.md"];

/// What `aggregate --out` writes.
pub const AGGREGATE_FILES: &[&str] = &["aggregates.csv", "aggregates.md", "profile.svg"];

fn other(e: impl std::fmt::Display) -> AppError {
    AppError::Other(e.to_string())
}

/// Writes `files` (name, text) into `out`, created if needed, each atomically.
fn write_files(out: &Path, files: &[(&str, String)]) -> Result<(), AppError> {
    std::fs::create_dir_all(out)
        .map_err(|e| AppError::Other(format!("cannot create {}: {e}", out.display())))?;
    for (name, text) in files {
        write_atomic(&out.join(name), text.as_bytes()).map_err(other)?;
    }
    Ok(())
}

/// `trmeta compare`'s result: `compare.md` (printed) and where the files go.
pub struct Comparison {
    pub csv: String,
    pub markdown: String,
    pub out: Option<PathBuf>,
}

impl Comparison {
    /// Writes `compare.csv` and `compare.md` into `--out`, if given.
    pub fn write(&self) -> Result<(), AppError> {
        match &self.out {
            Some(out) => write_files(
                out,
                &[
                    (COMPARE_FILES[0], self.csv.clone()),
                    (COMPARE_FILES[1], self.markdown.clone()),
                ],
            ),
            None => Ok(()),
        }
    }
}

/// `trmeta compare`: the results directories `dirs` side by side (`out` checked first).
pub fn compare(dirs: &[PathBuf], out: Option<&Path>) -> Result<Comparison, AppError> {
    let out = match out {
        Some(o) => Some(output_dir(o, "--out", Layout::Only(COMPARE_FILES))?),
        None => None,
    };
    let entries = dirs
        .iter()
        .map(|d| read_entry(&d.display().to_string(), d))
        .collect::<Result<Vec<_>, _>>()
        .map_err(other)?;
    let table = compare_table(&entries, &[]);
    let markdown = compare_markdown("Comparison", &table, &entries);
    Ok(Comparison {
        csv: table.to_csv(),
        markdown,
        out,
    })
}

/// `trmeta aggregate`'s result: `aggregates.md` (printed) and the files of `--out`.
pub struct Aggregated {
    pub markdown: String,
    /// `aggregates.csv`, `aggregates.md` and, with finite scores, `profile.svg`.
    pub files: Vec<(&'static str, String)>,
    pub out: Option<PathBuf>,
}

impl Aggregated {
    /// Writes the files into `--out`, if given.
    pub fn write(&self) -> Result<(), AppError> {
        match &self.out {
            Some(out) => write_files(out, &self.files),
            None => Ok(()),
        }
    }
}

/// `trmeta aggregate`: the test scores of the results (or golden) directories `dirs` pooled,
/// one stratum per environment × test architecture, the bootstrap seeded by `seed` with
/// `reps` resamples at `level` and the optimality gap's `gamma` (`None`: the spec's defaults);
/// the files go to `out`. Bad settings are usage errors (exit 2).
pub fn aggregate(
    dirs: &[PathBuf],
    out: Option<&Path>,
    seed: u64,
    reps: Option<usize>,
    level: Option<f64>,
    gamma: Option<f64>,
) -> Result<Aggregated, AppError> {
    let defaults = AggregateSettings::default();
    let reps = reps.unwrap_or(defaults.reps);
    if !AGGREGATE_REPS.contains(&reps) {
        return Err(AppError::Usage(format!(
            "--reps must be in {}..={}, found {reps}",
            AGGREGATE_REPS.start(),
            AGGREGATE_REPS.end()
        )));
    }
    let level = level.unwrap_or(defaults.level);
    if !(level > 0.0 && level < 1.0) {
        return Err(AppError::Usage(format!(
            "--level must be in (0, 1), found {level}"
        )));
    }
    if let Some(g) = gamma.filter(|g| !g.is_finite()) {
        return Err(AppError::Usage(format!(
            "--gamma must be finite, found {g}"
        )));
    }
    let settings = PoolSettings {
        seed,
        reps,
        level,
        gamma,
    };
    let out = match out {
        Some(o) => Some(output_dir(o, "--out", Layout::Only(AGGREGATE_FILES))?),
        None => None,
    };
    let files = dirs
        .iter()
        .map(|d| read_scores(&d.display().to_string(), d))
        .collect::<Result<Vec<_>, _>>()
        .map_err(other)?;
    let pooled = pool(files, &settings).map_err(other)?;
    let failed = |e: ReportError| other(e);
    let markdown = pooled_markdown(&pooled).map_err(failed)?;
    let mut files = vec![
        (
            AGGREGATE_FILES[0],
            pooled_table(&pooled).map_err(failed)?.to_csv(),
        ),
        (AGGREGATE_FILES[1], markdown.clone()),
    ];
    if let Some(svg) = pooled_profile_svg(&pooled).map_err(failed)? {
        files.push((AGGREGATE_FILES[2], svg));
    }
    Ok(Aggregated {
        markdown,
        files,
        out,
    })
}

/// `trmeta figures`: the SVGs of `dir/figures.csv` (and `importance.csv`), or of a sweep's
/// `dir/compare.csv`, written into `out` (default `dir/figures/`), each file atomically.
/// Returns how many were written, and where.
pub fn figures(dir: &Path, out: Option<&Path>) -> Result<(usize, PathBuf), AppError> {
    let out = output_dir(
        &out.map(Path::to_path_buf)
            .unwrap_or_else(|| dir.join("figures")),
        "figures directory",
        Layout::Svgs,
    )?;
    let svgs = read_figures(dir).map_err(other)?;
    std::fs::create_dir_all(&out)
        .map_err(|e| AppError::Other(format!("cannot create {}: {e}", out.display())))?;
    for (file, svg) in &svgs {
        let name = Path::new(file).file_name().unwrap_or(file.as_ref());
        let path = out.join(name);
        write_atomic(&path, svg.as_bytes())
            .map_err(|e| AppError::Other(format!("cannot write {}: {e}", path.display())))?;
    }
    Ok((svgs.len(), out))
}
