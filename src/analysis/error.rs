//! The one error of the analysis room: a statistic that could not be computed, or inputs that
//! cannot be put together.

use std::fmt;

use crate::stats::StatsError;

/// Why an analysis could not be made.
#[derive(Debug)]
pub enum AnalysisError {
    /// A statistic could not be computed (`what` names it).
    Stats { what: String, source: StatsError },
    /// Tables read back (`trmeta aggregate`) that cannot be put together.
    Input(String),
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalysisError::Stats { what, source } => write!(f, "{what}: {source}"),
            AnalysisError::Input(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for AnalysisError {}

/// Names a statistic's error: `ci_of_finite(&x, level).map_err(stats(&what))?`.
pub fn stats(what: &str) -> impl Fn(StatsError) -> AnalysisError + '_ {
    move |source| AnalysisError::Stats {
        what: what.to_string(),
        source,
    }
}
