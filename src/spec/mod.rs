//! The spec language: a TOML file describing a whole experiment of the paper's §5.
//!
//! This room owns the types (serde + schemars: the data model in [`types`], one file per
//! top-level table; the values with several TOML forms in `forms`; the documented defaults
//! of the standard settings in `defaults`), reading a file, the located value tree and the
//! profile merge (`tree`), `--set` overrides (`set`), the deserializer that locates type
//! errors (`de`), validation (`validate`, which checks task distributions against the
//! environments' own parameter rules), and errors with `file:line:col` (`error`). It knows
//! nothing of running experiments.
//!
//! Resolution order: parse the file → deep-merge `[profiles.NAME]` (when `--profile NAME`)
//! → apply each `--set path=value` in order (the value replaces what is there) →
//! deserialize (type errors, unknown keys with the nearest valid key) → validate (ranges,
//! sizes, grids). Errors point at the text that supplied the offending value: the file, the
//! profile's line in it, or the `--set` argument.

mod de;
mod defaults;
mod error;
mod forms;
mod model;
mod model_schema;
mod schema;
mod set;
mod sweep;
mod tree;
pub mod types;
mod validate;

use std::path::Path;

use serde::Deserialize;

pub use error::{edit_distance, nearest, Diagnostic, Loc, SourceId, SpecError};
pub use model_schema::{model_json_schema, MODEL_SCHEMA_ID};
pub use schema::{json_schema, SCHEMA_ID};
pub use sweep::{
    describe as describe_overrides, load_sweep, sweep_names, sweep_of_text, Sweep, SweepPoint,
};
pub use types::*;
pub use validate::{AGGREGATE_REPS, MAX_HIDDEN_LAYERS, MAX_HIDDEN_WIDTH};

use de::NodeDe;
use error::Sources;
use set::{apply_set, parse_set};
use tree::{Kind, Node};

/// Reads, resolves and validates the spec at `path` under an optional profile and `--set`
/// overrides (`"test.runs=5"`, applied in order after the profile).
pub fn load(path: &Path, profile: Option<&str>, sets: &[String]) -> Result<Spec, SpecError> {
    let file_name = path.display().to_string();
    let text = read_spec(path, &file_name)?;
    parse_str(&text, &file_name, profile, sets)
}

/// The text of the spec file at `path`; bytes that are not UTF-8 are an error at their line
/// and column.
fn read_spec(path: &Path, file_name: &str) -> Result<String, SpecError> {
    let bytes = std::fs::read(path)
        .map_err(|e| SpecError::plain(file_name, format!("cannot read spec: {e}"), vec![]))?;
    utf8_text(bytes, file_name, "a spec")
}

/// The bytes of `file_name` as text; bytes that are not UTF-8 are an error at their line and
/// column (`what`: "a spec", "a model file").
fn utf8_text(bytes: Vec<u8>, file_name: &str, what: &str) -> Result<String, SpecError> {
    match String::from_utf8(bytes) {
        Ok(text) => Ok(text),
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let bad = e.as_bytes()[at];
            // Everything before `at` is valid, so its offsets are the same in the lossy text,
            // where the bad sequence became one U+FFFD.
            let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
            let sources = Sources {
                file_name,
                file_text: &text,
                sets: &[],
            };
            let loc = Loc::new(SourceId::File, at..at + '\u{FFFD}'.len_utf8());
            Err(SpecError {
                diagnostics: vec![sources.diagnostic(
                    Some(&loc),
                    format!("invalid UTF-8 (byte 0x{bad:02x})"),
                    vec![format!("{what} is UTF-8 text; re-save it as UTF-8")],
                )],
            })
        }
    }
}

/// [`load`] on text already read; `file_name` is only used in messages.
pub fn parse_str(
    text: &str,
    file_name: &str,
    profile: Option<&str>,
    sets: &[String],
) -> Result<Spec, SpecError> {
    let sources = Sources {
        file_name,
        file_text: text,
        sets,
    };
    let root = resolve_tree(text, &sources, profile, sets)?;
    spec_of(&root, &sources)
}

/// Deserializes and validates a resolved tree.
fn spec_of(root: &Node, sources: &Sources) -> Result<Spec, SpecError> {
    let mut spec = Spec::deserialize(NodeDe {
        node: root,
        path: String::new(),
    })
    .map_err(|e| {
        let message = match &e.path {
            Some(p) if !p.is_empty() => format!("in `{p}`: {}", e.message),
            _ => e.message.clone(),
        };
        SpecError {
            diagnostics: vec![sources.diagnostic(e.loc.as_deref(), message, e.notes.clone())],
        }
    })?;
    model::load(&mut spec, root, sources)?;
    let problems = validate::validate(&spec);
    if problems.is_empty() {
        return Ok(spec);
    }
    let diagnostics = problems
        .into_iter()
        .map(|p| {
            let loc = if p.at_key {
                root.find_key_loc(&p.path)
            } else {
                root.find(&p.path).and_then(|n| n.loc.clone())
            };
            // A value a default filled in has no location: point at the nearest written parent.
            let loc = loc.or_else(|| {
                (0..p.path.len())
                    .rev()
                    .find_map(|k| root.find(&p.path[..k]).and_then(|n| n.loc.clone()))
            });
            let message = format!("in `{}`: {}", display_path(&p.path), p.message);
            sources.diagnostic(loc.as_ref(), message, p.notes)
        })
        .collect();
    Err(SpecError { diagnostics })
}

/// `(profile, result)` pairs of [`load_all_profiles`]; `None` is the spec without a profile.
pub type ProfileResults = Vec<(Option<String>, Result<Spec, SpecError>)>;

/// Names of the profiles a spec file defines, in file order.
pub fn profile_names(text: &str, file_name: &str) -> Result<Vec<String>, SpecError> {
    let sources = Sources {
        file_name,
        file_text: text,
        sets: &[],
    };
    let root = parse_tree(text, &sources)?;
    Ok(match root.entry("profiles").map(|e| &e.value.kind) {
        Some(Kind::Table(es)) => es.iter().map(|e| e.key.clone()).collect(),
        _ => Vec::new(),
    })
}

/// Loads the spec at `path` without a profile and under each of its profiles (the
/// `trmeta validate` check): `(profile, result)` pairs, `None` first.
pub fn load_all_profiles(path: &Path) -> Result<ProfileResults, SpecError> {
    let file_name = path.display().to_string();
    let text = read_spec(path, &file_name)?;
    // One parse; each profile is the base tree plus its own table, so the cost is linear in
    // the number of profiles.
    let sources = Sources {
        file_name: &file_name,
        file_text: &text,
        sets: &[],
    };
    let (base, profiles, names) = split_profiles(parse_tree(&text, &sources)?, &sources)?;
    let resolve = |profile: Option<&str>| {
        apply(
            base.clone(),
            profiles.as_ref(),
            &names,
            &sources,
            profile,
            &[],
        )
        .and_then(|root| spec_of(&root, &sources))
    };
    let mut out = vec![(None, resolve(None))];
    for n in &names {
        out.push((Some(n.clone()), resolve(Some(n))));
    }
    Ok(out)
}

fn display_path(path: &[String]) -> String {
    let mut s = String::new();
    for seg in path {
        if seg.parse::<usize>().is_ok() {
            s.push_str(&format!("[{seg}]"));
        } else {
            if !s.is_empty() {
                s.push('.');
            }
            s.push_str(seg);
        }
    }
    s
}

fn parse_tree(text: &str, sources: &Sources) -> Result<Node, SpecError> {
    let doc = toml_edit::ImDocument::parse(text).map_err(|e| {
        let loc = e.span().map(|s| Loc::new(SourceId::File, s));
        let message = format!("invalid TOML: {}", first_line(e.message()));
        SpecError {
            diagnostics: vec![sources.diagnostic(loc.as_ref(), message, rest_lines(e.message()))],
        }
    })?;
    Ok(Node::from_table(doc.as_table(), SourceId::File, 0, None))
}

fn first_line(s: &str) -> String {
    s.trim().lines().next().unwrap_or("").to_string()
}

fn rest_lines(s: &str) -> Vec<String> {
    s.trim()
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.trim().to_string())
        .collect()
}

/// Parse → merge profile → apply `--set`s, giving the tree to deserialize.
fn resolve_tree(
    text: &str,
    sources: &Sources,
    profile: Option<&str>,
    sets: &[String],
) -> Result<Node, SpecError> {
    let (base, profiles, names) = split_profiles(parse_tree(text, sources)?, sources)?;
    apply(base, profiles.as_ref(), &names, sources, profile, sets)
}

/// The tree without its `profiles` table, that table, and the profile names (each checked
/// to be a table).
fn split_profiles(
    mut root: Node,
    sources: &Sources,
) -> Result<(Node, Option<tree::Entry>, Vec<String>), SpecError> {
    // `[sweeps.NAME]` describe sets of experiments, not one: `sweep` reads them.
    root.remove("sweeps");
    let profiles = root.remove("profiles");
    let mut names: Vec<String> = Vec::new();
    if let Some(p) = &profiles {
        match &p.value.kind {
            Kind::Table(es) => {
                for e in es {
                    if !matches!(e.value.kind, Kind::Table(_)) {
                        let msg = format!(
                            "in `profiles`: profile `{}` must be a table, found {}",
                            e.key,
                            e.value.kind_name()
                        );
                        return Err(SpecError {
                            diagnostics: vec![sources.diagnostic(
                                e.value.loc.as_ref(),
                                msg,
                                vec![],
                            )],
                        });
                    }
                    names.push(e.key.clone());
                }
            }
            _ => {
                let msg = format!(
                    "`profiles` must be a table of tables, found {}",
                    p.value.kind_name()
                );
                return Err(SpecError {
                    diagnostics: vec![sources.diagnostic(p.value.loc.as_ref(), msg, vec![])],
                });
            }
        }
    }
    Ok((root, profiles, names))
}

/// Merges profile `profile` (of `profiles`, named `names`) over `root`, then applies `sets`.
fn apply(
    mut root: Node,
    profiles: Option<&tree::Entry>,
    names: &[String],
    sources: &Sources,
    profile: Option<&str>,
    sets: &[String],
) -> Result<Node, SpecError> {
    if let Some(name) = profile {
        let entry = profiles.and_then(|p| p.value.entry(name));
        let Some(entry) = entry else {
            let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
            let mut notes = Vec::new();
            if refs.is_empty() {
                notes.push("this spec defines no profiles".to_string());
            } else {
                let list: Vec<String> = refs.iter().map(|c| format!("`{c}`")).collect();
                notes.push(format!("profiles defined: {}", list.join(", ")));
                if let Some(n) = nearest(name, &refs) {
                    notes.push(format!("help: did you mean `{n}`?"));
                }
            }
            return Err(SpecError::plain(
                sources.file_name,
                format!("unknown profile `{name}`"),
                notes,
            ));
        };
        let mut over = entry.value.clone();
        over.mark_profile(name);
        root.merge(over);
    }
    for (i, arg) in sets.iter().enumerate() {
        let result = parse_set(i, arg).and_then(|edit| {
            if edit
                .path
                .first()
                .map(|(k, _)| k == "profiles")
                .unwrap_or(false)
            {
                let loc = edit.path[0].1.clone();
                return Err((
                    "bad --set path: profiles cannot be set; use --profile".to_string(),
                    loc,
                    vec![],
                ));
            }
            apply_set(&mut root, edit)
        });
        if let Err((message, loc, notes)) = result {
            return Err(SpecError {
                diagnostics: vec![sources.diagnostic(loc.as_ref(), message, notes)],
            });
        }
    }
    Ok(root)
}

impl Spec {
    /// Deterministic TOML text of the resolved spec (profiles removed, defaults filled):
    /// the manifest's record and the input of cache keys. Same spec, same bytes.
    pub fn canonical_toml(&self) -> String {
        // Serialization of these plain structs cannot fail (no maps with non-string keys,
        // no unsupported types); an error here is a bug in this file's types.
        toml::to_string(self).unwrap_or_else(|e| format!("# canonical serialization failed: {e}\n"))
    }

    /// Number of FQI models (size of the (H, ψ) grid).
    pub fn fqi_models(&self) -> usize {
        self.fqi.horizon.len() * self.fqi.min_split.len()
    }
}
