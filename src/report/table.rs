//! Result tables: one value, two renderings. CSV is exact (every float through
//! [`fmt_f64`], RFC 4180 quoting, `\n` line ends, header first) and is what golden files
//! compare; Markdown is for humans (aligned pipes, [`Cell::Rounded`] cells rounded).
//! [`parse_csv`] reads CSV back (for golden diffs and tests).

use std::fmt;

use super::fmt::{fmt_f64, fmt_sig};

/// One table cell.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    Text(String),
    Int(i64),
    /// Shortest round-trip in both CSV and Markdown.
    Float(f64),
    /// Shortest round-trip in CSV; `digits` significant digits in Markdown.
    Rounded(f64, usize),
}

impl Cell {
    /// The CSV text of the cell (before quoting).
    pub fn exact(&self) -> String {
        match self {
            Cell::Text(s) => s.clone(),
            Cell::Int(i) => i.to_string(),
            Cell::Float(x) | Cell::Rounded(x, _) => fmt_f64(*x),
        }
    }

    /// The Markdown text of the cell (before escaping).
    pub fn human(&self) -> String {
        match self {
            Cell::Rounded(x, digits) => fmt_sig(*x, *digits),
            other => other.exact(),
        }
    }

    fn is_numeric(&self) -> bool {
        !matches!(self, Cell::Text(_))
    }
}

impl From<&str> for Cell {
    fn from(s: &str) -> Cell {
        Cell::Text(s.to_string())
    }
}
impl From<String> for Cell {
    fn from(s: String) -> Cell {
        Cell::Text(s)
    }
}
impl From<f64> for Cell {
    fn from(x: f64) -> Cell {
        Cell::Float(x)
    }
}
impl From<i64> for Cell {
    fn from(i: i64) -> Cell {
        Cell::Int(i)
    }
}
impl From<usize> for Cell {
    fn from(i: usize) -> Cell {
        Cell::Int(i as i64)
    }
}
impl From<u64> for Cell {
    fn from(i: u64) -> Cell {
        Cell::Int(i as i64)
    }
}
impl From<bool> for Cell {
    /// `true` / `false`, as pandas reads them.
    fn from(b: bool) -> Cell {
        Cell::Text(if b { "true" } else { "false" }.to_string())
    }
}

/// A row whose length differs from the header's.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableError {
    pub columns: usize,
    pub cells: usize,
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "row has {} cells but the table has {} columns",
            self.cells, self.columns
        )
    }
}

impl std::error::Error for TableError {}

/// A table: named columns and rows of cells, in the order they will be written.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// An empty table with these column names.
    pub fn new<S: AsRef<str>>(columns: &[S]) -> Table {
        Table {
            columns: columns.iter().map(|c| c.as_ref().to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row; its length must match the columns.
    pub fn push(&mut self, row: Vec<Cell>) -> Result<(), TableError> {
        if row.len() != self.columns.len() {
            return Err(TableError {
                columns: self.columns.len(),
                cells: row.len(),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// RFC 4180 CSV: header line, one line per row, every line ending in `\n`; a field is
    /// quoted (with `""` for a quote) when it holds a comma, quote, CR or LF.
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        write_csv_line(&mut out, self.columns.iter().map(|c| c.as_str()));
        for row in &self.rows {
            let cells: Vec<String> = row.iter().map(Cell::exact).collect();
            write_csv_line(&mut out, cells.iter().map(|c| c.as_str()));
        }
        out
    }

    /// A GitHub-flavoured Markdown table with padded, aligned columns: numeric columns
    /// (every cell `Int`, `Float` or `Rounded`) right-aligned, others left-aligned. `|` is
    /// escaped and line breaks become spaces.
    pub fn to_markdown(&self) -> String {
        let ncol = self.columns.len();
        let header: Vec<String> = self.columns.iter().map(|c| md_escape(c)).collect();
        let body: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|r| r.iter().map(|c| md_escape(&c.human())).collect())
            .collect();
        let numeric: Vec<bool> = (0..ncol)
            .map(|j| {
                !self.rows.is_empty()
                    && self
                        .rows
                        .iter()
                        .all(|r| r.get(j).is_some_and(Cell::is_numeric))
            })
            .collect();
        // Width 3 at least, for the `---` separator.
        let mut width: Vec<usize> = header.iter().map(|h| h.chars().count().max(3)).collect();
        for row in &body {
            for (j, c) in row.iter().enumerate().take(ncol) {
                width[j] = width[j].max(c.chars().count());
            }
        }
        let mut out = String::new();
        let line = |out: &mut String, cells: &[String]| {
            out.push('|');
            for j in 0..ncol {
                let c = cells.get(j).map(String::as_str).unwrap_or("");
                let pad = width[j] - c.chars().count().min(width[j]);
                out.push(' ');
                if numeric[j] {
                    out.push_str(&" ".repeat(pad));
                    out.push_str(c);
                } else {
                    out.push_str(c);
                    out.push_str(&" ".repeat(pad));
                }
                out.push_str(" |");
            }
            out.push('\n');
        };
        line(&mut out, &header);
        out.push('|');
        for j in 0..ncol {
            out.push(' ');
            if numeric[j] {
                out.push_str(&"-".repeat(width[j] - 1));
                out.push(':');
            } else {
                out.push_str(&"-".repeat(width[j]));
            }
            out.push_str(" |");
        }
        out.push('\n');
        for row in &body {
            line(&mut out, row);
        }
        out
    }
}

fn md_escape(s: &str) -> String {
    s.replace('|', "\\|")
        .replace("\r\n", " ")
        .replace(['\n', '\r'], " ")
}

fn write_csv_line<'a>(out: &mut String, fields: impl Iterator<Item = &'a str>) {
    for (i, f) in fields.enumerate() {
        if i > 0 {
            out.push(',');
        }
        if f.contains([',', '"', '\n', '\r']) {
            out.push('"');
            out.push_str(&f.replace('"', "\"\""));
            out.push('"');
        } else {
            out.push_str(f);
        }
    }
    out.push('\n');
}

/// A malformed CSV text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CsvError {
    /// 1-based line where the problem is.
    pub line: usize,
    pub message: String,
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CSV line {}: {}", self.line, self.message)
    }
}

impl std::error::Error for CsvError {}

/// A parsed CSV record with the 1-based line it starts on.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Record {
    pub line: usize,
    pub fields: Vec<String>,
}

impl Record {
    /// The index of the column `name` in this (header) record.
    pub fn column(&self, name: &str) -> Result<usize, String> {
        self.fields
            .iter()
            .position(|f| f == name)
            .ok_or_else(|| format!("no column `{name}`"))
    }

    /// The float in column `c`: empty is `None`; `inf`, `-inf` as written by `fmt_f64`.
    pub fn number(&self, c: usize) -> Result<Option<f64>, String> {
        let s = self.fields.get(c).map(String::as_str).unwrap_or("");
        match s {
            "" => Ok(None),
            "inf" => Ok(Some(f64::INFINITY)),
            "-inf" => Ok(Some(f64::NEG_INFINITY)),
            _ => s
                .parse()
                .map(Some)
                .map_err(|_| format!("line {}: `{s}` is not a number", self.line)),
        }
    }

    /// The text in column `c` (empty when the record is short).
    pub fn text(&self, c: usize) -> &str {
        self.fields.get(c).map(String::as_str).unwrap_or("")
    }
}

/// The header and the rows of a CSV text (an error for an empty one).
pub fn header_and_rows(text: &str) -> Result<(Record, Vec<Record>), String> {
    let mut records = parse_csv(text).map_err(|e| e.to_string())?;
    if records.is_empty() {
        return Err("empty file".into());
    }
    let header = records.remove(0);
    Ok((header, records))
}

/// Parses RFC 4180 CSV (quoted fields may hold commas, `""` and line breaks; `\n` or `\r\n`
/// line ends; a final line end is optional). Returns every record, the header included.
pub fn parse_csv(text: &str) -> Result<Vec<Record>, CsvError> {
    let mut records = Vec::new();
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut line = 1usize;
    let mut start_line = 1usize;
    let mut chars = text.chars().peekable();
    let mut in_record = false;
    while let Some(c) = chars.next() {
        in_record = true;
        match c {
            '"' if field.is_empty() => {
                // Quoted field: up to the closing quote.
                let open_line = line;
                loop {
                    match chars.next() {
                        Some('"') => {
                            if chars.peek() == Some(&'"') {
                                chars.next();
                                field.push('"');
                            } else {
                                break;
                            }
                        }
                        Some(ch) => {
                            if ch == '\n' {
                                line += 1;
                            }
                            field.push(ch);
                        }
                        None => {
                            return Err(CsvError {
                                line: open_line,
                                message: "unterminated quoted field".to_string(),
                            })
                        }
                    }
                }
                match chars.peek() {
                    None | Some(',') | Some('\n') | Some('\r') => {}
                    Some(other) => {
                        return Err(CsvError {
                            line,
                            message: format!("unexpected {other:?} after a closing quote"),
                        })
                    }
                }
            }
            ',' => fields.push(std::mem::take(&mut field)),
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' | '\r' => {
                fields.push(std::mem::take(&mut field));
                records.push(Record {
                    line: start_line,
                    fields: std::mem::take(&mut fields),
                });
                line += 1;
                start_line = line;
                in_record = false;
            }
            '"' => {
                return Err(CsvError {
                    line,
                    message: "quote inside an unquoted field".to_string(),
                })
            }
            ch => field.push(ch),
        }
    }
    if in_record {
        fields.push(field);
        records.push(Record {
            line: start_line,
            fields,
        });
    }
    Ok(records)
}
