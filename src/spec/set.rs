//! `--set path=value` overrides: parsing an argument (the path with the location of each
//! key, the value as a located TOML tree) and applying it to the resolved tree, creating
//! optional tables on the way.

use super::error::{Loc, SourceId};
use super::tree::{Entry, Kind, Node};

/// One parsed `--set path=value`: key path with locations, and the value.
pub(crate) struct SetEdit {
    pub path: Vec<(String, Option<Loc>)>,
    pub value: Node,
}

/// Why a `--set` argument could not be applied: message, location, notes.
pub(crate) type SetProblem = (String, Option<Loc>, Vec<String>);

/// Parses the i-th `--set` argument `path=value` (value in TOML syntax).
pub(crate) fn parse_set(i: usize, arg: &str) -> Result<SetEdit, SetProblem> {
    let whole = Some(Loc::new(SourceId::Set(i), 0..arg.len()));
    let Some(eq) = find_unquoted(arg, '=') else {
        return Err((
            "bad --set argument: expected `path=value`".to_string(),
            whole,
            vec!["e.g. `--set test.runs=5` or `--set fqi.horizon=[1,3]`".to_string()],
        ));
    };
    let path_text = &arg[..eq];
    let value_text = &arg[eq + 1..];
    // Keys: toml_edit's dotted-key parser (quotes allowed); spans by unquoted dots.
    let keys = match toml_edit::Key::parse(path_text.trim()) {
        Ok(k) if !k.is_empty() => k,
        _ => {
            return Err((
                format!("bad --set path `{}`", path_text.trim()),
                Some(Loc::new(SourceId::Set(i), 0..eq)),
                vec!["expected dotted keys such as `env.task.friction`".to_string()],
            ))
        }
    };
    let mut seg_spans = Vec::new();
    let mut start = 0;
    for (j, c) in path_text.char_indices() {
        if c == '.' && !in_quotes(path_text, j) {
            seg_spans.push(start..j);
            start = j + 1;
        }
    }
    seg_spans.push(start..path_text.len());
    let trim = |r: std::ops::Range<usize>| {
        let s = &path_text[r.clone()];
        let lead = s.len() - s.trim_start().len();
        let tail = s.len() - s.trim_end().len();
        r.start + lead..r.end - tail
    };
    let path = keys
        .iter()
        .enumerate()
        .map(|(j, k)| {
            let span = if seg_spans.len() == keys.len() {
                trim(seg_spans[j].clone())
            } else {
                0..eq
            };
            (k.get().to_string(), Some(Loc::new(SourceId::Set(i), span)))
        })
        .collect::<Vec<_>>();
    // The value: parsed as the document `v=<value>`, spans shifted back onto the argument.
    let doc_text = format!("v={value_text}");
    let offset = eq + 1;
    let shift = |s: Option<std::ops::Range<usize>>| {
        s.map(|r| {
            Loc::new(
                SourceId::Set(i),
                (r.start + offset).saturating_sub(2).min(arg.len())
                    ..(r.end + offset).saturating_sub(2).min(arg.len()),
            )
        })
    };
    let value_loc = Some(Loc::new(SourceId::Set(i), offset..arg.len()));
    let doc = match toml_edit::ImDocument::parse(doc_text.as_str()) {
        Ok(d) => d,
        Err(e) => {
            let mut notes = vec![format!("expected a TOML value: {}", one_line(e.message()))];
            if value_text
                .chars()
                .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
                && !value_text.is_empty()
            {
                notes.push(format!(
                    "help: strings need quotes: `{path_text}=\"{value_text}\"`"
                ));
            }
            return Err((
                "bad --set value".to_string(),
                shift(e.span()).or(value_loc),
                notes,
            ));
        }
    };
    let root = doc.as_table();
    if root.len() != 1
        || !doc
            .trailing()
            .as_str()
            .map(|s| s.trim().is_empty())
            .unwrap_or(true)
    {
        return Err((
            "bad --set value: expected exactly one TOML value".to_string(),
            value_loc,
            vec![],
        ));
    }
    let Some(item) = root.get("v") else {
        return Err((
            "bad --set value: expected exactly one TOML value".to_string(),
            value_loc,
            vec![],
        ));
    };
    let value = match Node::from_item(item, SourceId::Set(i), 0, value_loc.clone()) {
        Some(mut n) => {
            shift_tree(&mut n, offset);
            n
        }
        None => return Err(("bad --set value: empty".to_string(), value_loc, vec![])),
    };
    Ok(SetEdit { path, value })
}

/// toml_edit spans of the `v=` document are 2 bytes past the value's place in the argument.
fn shift_tree(n: &mut Node, offset: usize) {
    let fix = |l: &mut Option<Loc>| {
        if let Some(l) = l {
            l.span =
                (l.span.start + offset).saturating_sub(2)..(l.span.end + offset).saturating_sub(2);
        }
    };
    fix(&mut n.loc);
    match &mut n.kind {
        Kind::Table(es) => {
            for e in es {
                fix(&mut e.key_loc);
                shift_tree(&mut e.value, offset);
            }
        }
        Kind::Array(xs) => {
            for x in xs {
                shift_tree(x, offset);
            }
        }
        _ => {}
    }
}

/// A multi-line parser message on one line.
pub(crate) fn one_line(s: &str) -> String {
    s.split('\n')
        .map(|l| l.trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

fn in_quotes(s: &str, at: usize) -> bool {
    let mut quote: Option<char> = None;
    for (j, c) in s.char_indices() {
        if j >= at {
            break;
        }
        match quote {
            Some(q) if c == q => quote = None,
            None if c == '"' || c == '\'' => quote = Some(c),
            _ => {}
        }
    }
    quote.is_some()
}

fn find_unquoted(s: &str, needle: char) -> Option<usize> {
    s.char_indices()
        .find(|&(j, c)| c == needle && !in_quotes(s, j))
        .map(|(j, _)| j)
}

/// Applies a `--set` edit: intermediate tables are created when missing (an unknown key is
/// then reported by deserialization at the argument), the leaf value replaced.
pub(crate) fn apply_set(root: &mut Node, edit: SetEdit) -> Result<(), SetProblem> {
    let mut node = root;
    let n = edit.path.len();
    let mut walked: Vec<&str> = Vec::new();
    for (j, (key, key_loc)) in edit.path.iter().enumerate() {
        let last = j + 1 == n;
        let kind_name = node.kind_name();
        let Kind::Table(entries) = &mut node.kind else {
            return Err((
                format!(
                    "bad --set path: `{}` is {kind_name}, not a table",
                    walked.join(".")
                ),
                key_loc.clone(),
                if kind_name == "an array" {
                    vec![format!(
                        "help: --set cannot index arrays; replace the whole array: `{}=[..]`",
                        walked.join(".")
                    )]
                } else {
                    vec![]
                },
            ));
        };
        let pos = entries.iter().position(|e| e.key == *key);
        let idx = match pos {
            Some(p) => p,
            None => {
                entries.push(Entry {
                    key: key.clone(),
                    key_loc: key_loc.clone(),
                    value: Node {
                        kind: Kind::Table(Vec::new()),
                        loc: key_loc.clone(),
                    },
                });
                entries.len() - 1
            }
        };
        if last {
            entries[idx].value = edit.value;
            return Ok(());
        }
        walked.push(key);
        node = &mut entries[idx].value;
    }
    Ok(())
}
