//! Spec errors: where (file or `--set` argument, line, column), what, and what was expected,
//! rendered like a compiler diagnostic with the offending line and a caret.

use std::fmt;
use std::ops::Range;

/// Which text a span points into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceId {
    /// The spec file.
    File,
    /// The i-th `--set` argument (0-based).
    Set(usize),
}

/// A byte range in one source text, and the profile it came through (if any).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loc {
    /// The text the range points into.
    pub source: SourceId,
    /// Byte range.
    pub span: Range<usize>,
    /// Set when the value was merged in from `[profiles.NAME]`.
    pub profile: Option<String>,
}

impl Loc {
    pub(crate) fn new(source: SourceId, span: Range<usize>) -> Loc {
        Loc {
            source,
            span,
            profile: None,
        }
    }
}

/// The texts diagnostics point into.
#[derive(Clone, Debug)]
pub(crate) struct Sources<'a> {
    pub file_name: &'a str,
    pub file_text: &'a str,
    pub sets: &'a [String],
}

/// One rendered problem.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// `specs/minigolf.toml`, or `--set[2]` for the second `--set` argument.
    pub origin: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// 1-based column in characters, when known.
    pub column: Option<usize>,
    /// What is wrong.
    pub message: String,
    /// The offending source line, the caret's column (1-based) and width.
    pub snippet: Option<(String, usize, usize)>,
    /// Extra lines: what was expected, "did you mean", where a value came from.
    pub notes: Vec<String>,
}

/// Everything wrong with a spec (at least one diagnostic). `Display` renders all of them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SpecError {
    /// The problems, in source order of discovery.
    pub diagnostics: Vec<Diagnostic>,
}

impl SpecError {
    /// An error without a position (unreadable file, unknown profile, …).
    pub fn plain(origin: &str, message: impl Into<String>, notes: Vec<String>) -> SpecError {
        SpecError {
            diagnostics: vec![Diagnostic {
                origin: origin.to_string(),
                line: None,
                column: None,
                message: message.into(),
                snippet: None,
                notes,
            }],
        }
    }

    /// The first diagnostic's message (for tests and one-line summaries).
    pub fn message(&self) -> &str {
        self.diagnostics
            .first()
            .map(|d| d.message.as_str())
            .unwrap_or("")
    }
}

impl std::error::Error for SpecError {}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, self.column) {
            (Some(l), Some(c)) => writeln!(f, "{}:{l}:{c}: error: {}", self.origin, self.message)?,
            _ => writeln!(f, "{}: error: {}", self.origin, self.message)?,
        }
        let gutter = self.line.map(|l| l.to_string().len()).unwrap_or(1);
        let pad = " ".repeat(gutter);
        if let Some((text, col, width)) = &self.snippet {
            let lineno = self.line.map(|l| l.to_string()).unwrap_or_default();
            writeln!(f, "{pad} |")?;
            writeln!(f, "{lineno:>gutter$} | {text}")?;
            writeln!(
                f,
                "{pad} | {}{}",
                " ".repeat(col.saturating_sub(1)),
                "^".repeat((*width).max(1))
            )?;
        }
        for n in &self.notes {
            writeln!(f, "{pad} = {n}")?;
        }
        Ok(())
    }
}

impl Sources<'_> {
    fn text(&self, source: SourceId) -> (&str, String) {
        match source {
            SourceId::File => (self.file_text, self.file_name.to_string()),
            SourceId::Set(i) => (
                self.sets.get(i).map(|s| s.as_str()).unwrap_or(""),
                format!("--set[{}]", i + 1),
            ),
        }
    }

    /// A diagnostic at `loc` (or without a position when `loc` is None).
    pub fn diagnostic(
        &self,
        loc: Option<&Loc>,
        message: String,
        mut notes: Vec<String>,
    ) -> Diagnostic {
        let Some(loc) = loc else {
            return Diagnostic {
                origin: self.file_name.to_string(),
                line: None,
                column: None,
                message,
                snippet: None,
                notes,
            };
        };
        let (text, origin) = self.text(loc.source);
        let start = floor_char_boundary(text, loc.span.start.min(text.len()));
        let end = floor_char_boundary(text, loc.span.end.min(text.len()).max(start));
        let line_start = text[..start].rfind('\n').map(|i| i + 1).unwrap_or(0);
        let line_end = text[start..]
            .find('\n')
            .map(|i| start + i)
            .unwrap_or(text.len());
        let line_no = text[..start].matches('\n').count() + 1;
        let line_text = text[line_start..line_end].trim_end_matches('\r');
        let col = text[line_start..start].chars().count() + 1;
        let width = text[start..end.min(line_end).max(start)].chars().count();
        let shown: String = line_text
            .chars()
            .map(|c| if c == '\t' { ' ' } else { c })
            .collect();
        let (shown, caret, width) = window(&shown, col, width);
        if let Some(p) = &loc.profile {
            notes.push(format!("note: this value comes from profile `{p}`"));
        }
        Diagnostic {
            origin,
            line: Some(line_no),
            column: Some(col),
            message,
            snippet: Some((shown, caret, width)),
            notes,
        }
    }
}

/// Longest source line a diagnostic shows whole; a longer one (a generated model's
/// 20 000-character expression) is shown as a window around the caret, cut with `…`.
const MAX_SHOWN: usize = 160;

/// The shown line, the caret's column in it and the caret's width.
fn window(line: &str, col: usize, width: usize) -> (String, usize, usize) {
    let n = line.chars().count();
    if n <= MAX_SHOWN {
        return (line.to_string(), col, width);
    }
    let from = col.saturating_sub(1).saturating_sub(MAX_SHOWN / 4);
    let to = (from + MAX_SHOWN).min(n);
    let mut shown: String = line.chars().skip(from).take(to - from).collect();
    let mut caret = col - from;
    if from > 0 {
        shown.insert(0, '…');
        caret += 1;
    }
    if to < n {
        shown.push('…');
    }
    let width = width.min(to.saturating_sub(col - 1)).max(1);
    (shown, caret, width)
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Levenshtein edit distance between two strings (in chars).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        cur[0] = i;
        for j in 1..=b.len() {
            let sub = prev[j - 1] + usize::from(a[i - 1] != b[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate nearest to `word`, if it is close enough to be a plausible typo
/// (edit distance at most a third of the word's length, and at least 1 allowed).
pub fn nearest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let limit = (word.chars().count() / 3).max(1);
    candidates
        .iter()
        .map(|c| (edit_distance(word, c), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// "expected one of `a`, `b`" plus "did you mean `x`?" notes for an unknown name.
pub fn unknown_name_notes(word: &str, candidates: &[&str]) -> Vec<String> {
    let mut notes = Vec::new();
    if !candidates.is_empty() {
        let list: Vec<String> = candidates.iter().map(|c| format!("`{c}`")).collect();
        notes.push(format!("expected one of {}", list.join(", ")));
    }
    if let Some(n) = nearest(word, candidates) {
        notes.push(format!("help: did you mean `{n}`?"));
    }
    notes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_insertions_deletions_substitutions() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("trajectoris", "trajectories"), 1);
        assert_eq!(edit_distance("same", "same"), 0);
    }

    #[test]
    fn nearest_suggests_close_keys_only() {
        let keys = ["trajectories", "cg_iterations", "baseline"];
        assert_eq!(nearest("trajectoris", &keys), Some("trajectories"));
        assert_eq!(nearest("basline", &keys), Some("baseline"));
        assert_eq!(nearest("zzz", &keys), None);
    }
}
