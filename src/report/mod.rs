//! The numerical and formatting pieces of the result tables and figures.
//!
//! - [`stats`]: the Student-t distribution (CDF, quantile, two-sided p-values), confidence
//!   intervals of a mean and paired differences.
//! - [`fmt`]: the one float formatter every table cell uses ([`fmt_f64`], shortest round trip)
//!   and the human-readable rounding for Markdown ([`fmt_sig`]).
//! - [`table`]: a small table type written as CSV (exact, RFC 4180) or Markdown (aligned),
//!   and a CSV reader for golden comparisons.
//! - [`svg`]: a dependency-free, deterministic SVG line plot with shaded CI bands.
//! - [`results`]: the results directory of an experiment (`curves.csv`, `runs.csv`,
//!   `validation.csv`, `dataset.csv`, `summary.md`, `claims.md`, `figures/*.svg`,
//!   `manifest.json`) rendered from an [`crate::engine::Outcome`] and written atomically.
//! - [`claims`]: the spec's `[[claims]]` evaluated on the test results.
//!
//! The report room touches the file system only through [`crate::store::write_atomic`] (and
//! removes stale figures). `stats`, `fmt`, `table` and `svg` know nothing of specs or stages:
//! they take plain slices and structs; `results` and `claims` are the one place that reads
//! an outcome and the spec's claims and turns them into files.

pub mod claims;
pub mod fmt;
pub mod results;
pub mod stats;
pub mod svg;
pub mod table;

pub use claims::{ArchVerdict, ClaimVerdict};
pub use fmt::{fmt_ci, fmt_f64, fmt_sig};
pub use results::{render_results, write_results, Rendered, ReportError, RunFacts, Written};
pub use stats::{mean_ci, paired, t_cdf, t_quantile, t_two_sided_p, Ci, Paired, StatsError};
pub use svg::{LinePlot, PlotError, Series};
pub use table::{parse_csv, Cell, CsvError, Record, Table, TableError};
