//! Golden snapshots: compare a run's result tables with `golden/<spec>/<profile>/` and bless
//! new ones.
//!
//! Comparison is byte for byte by default, which is what CI uses: a result table is a pure
//! function of the spec, so any moved byte is a regression or a deliberate change to bless.
//! With a relative tolerance (for paper-scale comparisons across trmeta versions) numeric CSV
//! cells, and numeric tokens of text files, may differ by at most `rel · max(|golden|,
//! |actual|)`.
//!
//! A mismatch is meant to be read by a reviewer: for a CSV file, the first differing rows with
//! their identifying cells, and per differing cell the golden and actual values side by side
//! with the absolute and relative change, plus how many rows differ; for other files (the
//! Markdown summaries) the first differing lines of a line diff.
//!
//! Files are always listed in sorted order of their relative `/`-separated paths, never in
//! `read_dir` order, so the rendered diff is itself deterministic.
//!
//! The room has three parts: `compare.rs` (directories, bytes, CSV cells, text lines),
//! `render.rs` (the mismatch report a reviewer reads) and `bless.rs` (copying a run into
//! `golden/`, digests of files too large to keep, the golden view of a results directory).
//! This module holds the types they share; the public functions are re-exported here.

mod bless;
mod compare;
mod render;

pub use bless::{bless, digest_file, golden_view, write_digest};
pub use compare::{compare_bytes, compare_dirs, list_files};

/// How many differing rows (CSV) or lines (text) a diff shows per file.
pub const SHOWN: usize = 10;

/// The outcome of comparing a golden directory with a run's output directory.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Every file considered, sorted (relative paths with `/`).
    pub files: Vec<String>,
    /// The files that do not match, in the order of `files`.
    pub mismatches: Vec<FileMismatch>,
    /// The relative tolerance used, `None` for byte-exact.
    pub tolerance: Option<f64>,
}

/// One file that does not match.
#[derive(Clone, Debug, PartialEq)]
pub struct FileMismatch {
    /// Relative path of the file (`curves.csv`).
    pub file: String,
    pub kind: Mismatch,
}

/// Why a file does not match.
#[derive(Clone, Debug, PartialEq)]
pub enum Mismatch {
    /// A golden file the run did not produce.
    MissingActual,
    /// A file the run produced that has no golden counterpart.
    MissingGolden,
    /// A golden file outside the list of files this comparison expects.
    Stale,
    /// A CSV file with differing cells, rows or header.
    Csv(CsvDiff),
    /// Any other file (or an unparsable CSV) with differing lines.
    Text(TextDiff),
}

/// The differences between two CSV files.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvDiff {
    /// Data rows (header excluded) in each file.
    pub golden_rows: usize,
    pub actual_rows: usize,
    /// `Some((golden, actual))` when the headers differ.
    pub header: Option<(Vec<String>, Vec<String>)>,
    /// How many data rows differ (rows present on one side only included).
    pub differing_rows: usize,
    /// The first [`SHOWN`] differing rows.
    pub rows: Vec<RowDiff>,
    /// Set when the bytes differ but every cell is equal (quoting, line ends, final newline).
    pub note: Option<String>,
}

/// One differing data row, compared by position.
#[derive(Clone, Debug, PartialEq)]
pub struct RowDiff {
    /// 1-based data row (the header is row 0).
    pub row: usize,
    /// 1-based line in each file, `None` where the row is absent.
    pub golden_line: Option<usize>,
    pub actual_line: Option<usize>,
    /// The row's equal, non-float cells (`method=meta`, `step=3`): which row this is.
    pub context: Vec<(String, String)>,
    /// The differing cells.
    pub cells: Vec<CellDiff>,
}

/// One differing cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellDiff {
    pub column: String,
    /// The cell text, `None` where the row or column is absent.
    pub golden: Option<String>,
    pub actual: Option<String>,
    /// `actual − golden`, when both are finite numbers.
    pub abs_change: Option<f64>,
    /// `(actual − golden) / |golden|`, when both are finite numbers and golden ≠ 0.
    pub rel_change: Option<f64>,
}

/// The first differences of a line diff.
#[derive(Clone, Debug, PartialEq)]
pub struct TextDiff {
    pub golden_lines: usize,
    pub actual_lines: usize,
    /// Lines removed plus lines added.
    pub differing_lines: usize,
    /// The first [`SHOWN`] removed or added lines, in file order.
    pub lines: Vec<LineDiff>,
    pub note: Option<String>,
}

/// One line of a line diff, with its 1-based line number in its file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LineDiff {
    Removed { line: usize, text: String },
    Added { line: usize, text: String },
}

impl Comparison {
    /// Whether every file matches.
    pub fn is_match(&self) -> bool {
        self.mismatches.is_empty()
    }
}
