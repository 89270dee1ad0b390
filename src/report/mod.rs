//! The numerical and formatting pieces of the result tables and figures.
//!
//! - [`stats`]: the Student-t distribution (CDF, quantile, two-sided p-values), confidence
//!   intervals of a mean and paired differences.
//! - [`fmt`]: the one float formatter every table cell uses ([`fmt_f64`], shortest round trip)
//!   and the human-readable rounding for Markdown ([`fmt_sig`]).
//! - [`table`]: a small table type written as CSV (exact, RFC 4180) or Markdown (aligned),
//!   and a CSV reader for golden comparisons.
//! - [`svg`]: a dependency-free, deterministic SVG line plot with shaded CI bands.
//! - [`intervals`]: the intervals every writer and the claims share (CIs over the finite
//!   values, paired differences, curve statistics).
//! - [`claims`]: the experiment's claims evaluated on the test results, and `claims.md`.
//! - [`tables`] (`curves.csv`, `runs.csv`, `validation.csv`, `validation_runs.csv`,
//!   `dataset.csv`), [`replicates`] (`replicates.csv`, the replicate section of the summary,
//!   the pooled meta curve), [`summary`] (`summary.md`), [`figures`] (`figures/*.svg`) and
//!   [`manifest`] (`manifest.json`): the writers of the results directory.
//! - [`mod@write`]: the results directory rendered from an [`crate::outcome::Outcome`]
//!   ([`render_results`]) and written atomically ([`write_results`]).
//! - [`error`]: [`ReportError`], the room's one error.
//!
//! The report room touches the file system only through [`crate::store::write_atomic`] (and
//! removes stale figures). `stats`, `fmt`, `table` and `svg` know nothing of experiments:
//! they take plain slices and structs; the rest reads an [`crate::outcome::Outcome`] — and
//! nothing else: not the spec, the plan or the stages — and turns it into files.
//!
//! **Invariant: no import cycle.** `intervals` ← `claims`, and `intervals` ← the writers
//! (`tables`, `replicates`, `summary`, `figures`, `manifest`; `summary` and `figures` read
//! `replicates`); `write` imports both. The claims never import
//! a writer, and nothing here imports `write`.

pub mod aggregate_table;
pub mod aggregates;
pub mod claims;
pub mod claims_md;
pub mod columns;
pub mod compare;
pub mod crossed;
pub mod decide;
pub mod error;
pub mod figures;
pub mod fmt;
pub mod importance;
pub mod intervals;
pub mod manifest;
pub mod pooled;
pub mod replicates;
pub mod stability;
pub mod stats;
pub mod summary;
pub mod svg;
pub mod table;
pub mod tables;
pub mod write;

pub use claims::{ArchVerdict, ClaimVerdict, PooledVerdict, ReplicateVerdict};
pub use error::ReportError;
pub use fmt::{fmt_ci, fmt_f64, fmt_sig};
pub use manifest::RunFacts;
pub use stats::{mean_ci, paired, t_cdf, t_quantile, t_two_sided_p, Ci, Paired, StatsError};
pub use svg::{LinePlot, PlotError, Series};
pub use table::{parse_csv, Cell, CsvError, Record, Table, TableError};
pub use write::{render_results, write_results, Rendered, Written};
