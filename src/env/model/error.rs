//! A model error: a byte range in the model text, what is wrong, and notes. The spec room,
//! which reads model files, renders it as `file:line:col: error: …` with the offending line
//! and a caret, as it renders its own errors.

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
}
