//! **Owns** every file format and every word and digit of the results: it renders the typed
//! results of [`crate::analysis`], reads its own files back, and writes the directory as a set.
//! **Decides nothing**: it computes no interval, p-value, verdict or ranking itself.
//!
//! What it renders: tables (CSV exact, Markdown aligned), SVG figures, `summary.md`,
//! `claims.md`, `compare.md`, the manifest and the column dictionary. The outcome is read only
//! for its structure (names, labels, the best fixed λ's marks).
//!
//! - [`fmt`]: the one float formatter every table cell uses ([`fmt_f64`], shortest round trip)
//!   and the human-readable rounding for Markdown ([`fmt_sig`], [`fmt_ci`], [`fmt::fmt_ci_p`],
//!   [`fmt::ci_text`]).
//! - [`table`]: a small table type written as CSV (exact, RFC 4180) or Markdown (aligned),
//!   and a CSV reader for golden comparisons and read-back.
//! - [`svg`]: a dependency-free, deterministic SVG line plot with shaded CI bands, and bars.
//! - [`tables`] (`curves.csv`, `runs.csv`, `validation.csv`, `validation_runs.csv`,
//!   `dataset.csv`), [`replicates`] (`replicates.csv`, `pooled.csv`, the replicate section of
//!   the summary), [`summary`] (`summary.md`), [`figures`] (`figures/*.svg`, `figures.csv`),
//!   [`importance`], [`aggregate_table`] (`aggregates.csv`, `scores.csv`, the profile),
//!   [`claims`] (`claims.csv`, the verdicts' words), [`claims_md`] (`claims.md`) and
//!   [`manifest`] (`manifest.json`): the writers of the results directory.
//! - [`compare`], [`stability`], [`pooled`]: `compare.csv`/`compare.md` and `aggregates.md`
//!   of several directories; [`read`] reads those directories back.
//! - [`columns`]: the column dictionary of every CSV.
//! - [`mod@write`]: the results directory rendered from an [`crate::outcome::Outcome`]
//!   ([`render_results`]) and written atomically ([`write_results`]).
//! - [`error`]: [`ReportError`], the room's one error.
//!
//! The report room touches the file system only through [`crate::store::write_atomic`] /
//! [`crate::dirset`] and the readers of [`read`].
//!
//! **Invariant: no import cycle.** The writers never import `write`; `claims_md` reads
//! `claims`' words, never the reverse; nothing here is imported by `analysis` or `stats`.

pub mod aggregate_table;
pub mod claims;
pub mod claims_md;
pub mod columns;
pub mod compare;
pub mod error;
pub mod figures;
pub mod fmt;
pub mod importance;
pub mod manifest;
pub mod pooled;
pub mod read;
pub mod replicates;
pub mod stability;
pub mod summary;
pub mod svg;
pub mod table;
pub mod tables;
pub mod write;

pub use error::ReportError;
pub use fmt::{fmt_ci, fmt_f64, fmt_sig};
pub use manifest::RunFacts;
pub use svg::{LinePlot, PlotError, Series};
pub use table::{parse_csv, Cell, CsvError, Record, Table, TableError};
pub use write::{render_results, write_results, Rendered, Written};
