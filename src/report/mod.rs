//! The numerical and formatting pieces of the result tables and figures.
//!
//! - [`stats`]: the Student-t distribution (CDF, quantile, two-sided p-values), confidence
//!   intervals of a mean and paired differences.
//! - [`fmt`]: the one float formatter every table cell uses ([`fmt_f64`], shortest round trip)
//!   and the human-readable rounding for Markdown ([`fmt_sig`]).
//! - [`table`]: a small table type written as CSV (exact, RFC 4180) or Markdown (aligned),
//!   and a CSV reader for golden comparisons.
//! - [`svg`]: a dependency-free, deterministic SVG line plot with shaded CI bands.
//!
//! The report room touches the file system only through [`crate::store::write_atomic`]; it
//! knows nothing of specs or stages: it takes plain slices and structs.

pub mod fmt;
pub mod stats;
pub mod svg;
pub mod table;

pub use fmt::{fmt_ci, fmt_f64, fmt_sig};
pub use stats::{mean_ci, paired, t_cdf, t_quantile, t_two_sided_p, Ci, Paired, StatsError};
pub use svg::{LinePlot, PlotError, Series};
pub use table::{parse_csv, Cell, CsvError, Record, Table, TableError};
