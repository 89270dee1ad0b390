//! A model error: a byte range in the model text, what is wrong, and notes; rendered as
//! `file:line:col: error: …` with the offending line and a caret, like a spec error.

use std::fmt;
use std::ops::Range;

/// One problem with a model, located in its text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelError {
    /// Byte range in the model text (empty when the error has no position).
    pub span: Range<usize>,
    /// What is wrong.
    pub message: String,
    /// What was expected, or known names.
    pub notes: Vec<String>,
}

impl ModelError {
    /// An error at a byte range of the model text.
    pub fn at(span: Range<usize>, message: impl Into<String>) -> ModelError {
        ModelError {
            span,
            message: message.into(),
            notes: Vec::new(),
        }
    }

    /// Adds a note.
    pub fn note(mut self, note: impl Into<String>) -> ModelError {
        self.notes.push(note.into());
        self
    }

    /// The error located in `text` (the model file `origin`), ready to print.
    pub fn located(&self, origin: &str, text: &str) -> LocatedError {
        let start = floor_boundary(text, self.span.start.min(text.len()));
        let end = floor_boundary(text, self.span.end.min(text.len()).max(start));
        let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
        let line = text[..start].matches('\n').count() + 1;
        let column = text[line_start..start].chars().count() + 1;
        let width = text[start..end.min(line_end).max(start)].chars().count();
        LocatedError {
            origin: origin.to_string(),
            line,
            column,
            message: self.message.clone(),
            source_line: text[line_start..line_end]
                .trim_end_matches('\r')
                .replace('\t', " "),
            width,
            notes: self.notes.clone(),
        }
    }
}

fn floor_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A model error with its file, line and column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LocatedError {
    pub origin: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
    pub message: String,
    /// The offending line and the caret's width.
    pub source_line: String,
    pub width: usize,
    pub notes: Vec<String>,
}

impl std::error::Error for LocatedError {}

impl fmt::Display for LocatedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (l, c) = (self.line, self.column);
        writeln!(f, "{}:{l}:{c}: error: {}", self.origin, self.message)?;
        let gutter = l.to_string().len();
        let pad = " ".repeat(gutter);
        writeln!(f, "{pad} |")?;
        writeln!(f, "{l} | {}", self.source_line)?;
        writeln!(
            f,
            "{pad} | {}{}",
            " ".repeat(c - 1),
            "^".repeat(self.width.max(1))
        )?;
        for n in &self.notes {
            writeln!(f, "{pad} = {n}")?;
        }
        Ok(())
    }
}
