//! The one error of the report room: what can go wrong rendering or writing the results.

use std::fmt;

use crate::analysis::AnalysisError;
use crate::stats::StatsError;
use crate::store::StoreError;

use super::svg::PlotError;
use super::table::TableError;

/// Why the results could not be rendered or written.
#[derive(Debug)]
pub enum ReportError {
    /// Writing a file failed (unwritable directory, disk full); earlier files are intact.
    Io(StoreError),
    /// The outcome does not fit the spec or is internally inconsistent.
    Inconsistent(String),
    /// A results directory read back (`trmeta compare`, `trmeta aggregate`) is missing a
    /// file or holds one that does not parse, or directories that cannot be put together.
    Input(String),
    /// A statistic could not be computed.
    Stats { what: String, source: StatsError },
    /// A figure could not be drawn.
    Plot { file: String, source: PlotError },
    /// A table row of the wrong width (a bug in this module).
    Table { file: String, source: TableError },
}

impl fmt::Display for ReportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReportError::Io(e) => write!(f, "cannot write results: {e}"),
            ReportError::Inconsistent(m) => write!(f, "inconsistent outcome: {m}"),
            ReportError::Input(m) => write!(f, "{m}"),
            ReportError::Stats { what, source } => write!(f, "{what}: {source}"),
            ReportError::Plot { file, source } => write!(f, "figure {file}: {source}"),
            ReportError::Table { file, source } => write!(f, "table {file}: {source}"),
        }
    }
}

impl std::error::Error for ReportError {}

/// The analysis's errors keep their words: a statistic stays [`ReportError::Stats`], tables
/// that cannot be put together stay [`ReportError::Input`].
impl From<AnalysisError> for ReportError {
    fn from(e: AnalysisError) -> Self {
        match e {
            AnalysisError::Stats { what, source } => ReportError::Stats { what, source },
            AnalysisError::Input(m) => ReportError::Input(m),
        }
    }
}

impl From<StoreError> for ReportError {
    fn from(e: StoreError) -> Self {
        ReportError::Io(e)
    }
}
