//! Sweeps: a set of experiments from one spec. A sweep is a list of *points*; a point is a
//! list of overrides `path = value`, applied after the profile and the `--set`s exactly as
//! more `--set`s, so every point is resolved and validated as a whole spec (with the same
//! messages) before anything runs.
//!
//! Written in the spec as named tables beside `[profiles]`, never part of an experiment:
//!
//! ```toml
//! [sweeps.lambda-range]
//! axes = { "meta.lambda.log_uniform" = [[1e-3, 0.3], [1e-3, 1.0]], "dataset.sessions" = [50, 100] }
//!
//! [sweeps.pairs]            # an explicit list of points, for axes that move together
//! points = [{ "fqi.trees" = 10, "fqi.min_split" = [0.05] }, { "fqi.trees" = 50, "fqi.min_split" = [0.01] }]
//! ```
//!
//! and selected with `--sweep lambda-range`; `--sweep 'path=[v1, v2]'` adds an axis from the
//! command line (to a named sweep, or to the sweep `cli`). The points of `axes` are their
//! product, the first axis outermost; each key is one quoted dotted path.

use std::path::Path;

use super::error::{unknown_name_notes, Loc, SourceId, Sources, SpecError};
use super::{parse_str, read_spec, Spec};

/// Most points one sweep may have.
pub const MAX_POINTS: usize = 1000;

/// A resolved sweep: every point's overrides and its validated spec.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The sweep's name (`[sweeps.NAME]`, or `cli`): names `sweep-<name>/`.
    pub name: String,
    /// The swept paths, in column order.
    pub axes: Vec<String>,
    pub points: Vec<SweepPoint>,
}

/// One point of a sweep.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    /// `p00`, `p01`, …: the point's directory under `sweep-<name>/`.
    pub label: String,
    /// `(path, value as TOML text)`, in axis order.
    pub overrides: Vec<(String, String)>,
    /// The `--set` arguments that resolve it: the run's own, then the overrides.
    pub sets: Vec<String>,
    pub spec: Spec,
}

/// Resolves the sweep `args` select in the spec at `path` (under `profile` and `sets`): each
/// argument is a sweep's name or an axis `path=[v1, v2, …]`.
pub fn load_sweep(
    path: &Path,
    profile: Option<&str>,
    sets: &[String],
    args: &[String],
) -> Result<Sweep, SpecError> {
    let file_name = path.display().to_string();
    let text = read_spec(path, &file_name)?;
    sweep_of_text(&text, &file_name, profile, sets, args)
}

/// [`load_sweep`] on text already read.
pub fn sweep_of_text(
    text: &str,
    file_name: &str,
    profile: Option<&str>,
    sets: &[String],
    args: &[String],
) -> Result<Sweep, SpecError> {
    let err = |m: String, notes: Vec<String>| SpecError::plain(file_name, m, notes);
    // The spec itself first: a broken base spec is reported as such, not per point.
    parse_str(text, file_name, profile, sets)?;
    let doc = toml_edit::ImDocument::parse(text)
        .map_err(|e| err(format!("invalid TOML: {}", e.message().trim()), vec![]))?;
    let defined = doc.get("sweeps").and_then(|s| s.as_table_like());
    let names: Vec<String> = defined
        .map(|t| t.iter().map(|(k, _)| k.to_string()).collect())
        .unwrap_or_default();
    let mut name: Option<String> = None;
    let mut axes: Vec<(String, Vec<String>)> = Vec::new();
    let mut listed: Option<Vec<Vec<(String, String)>>> = None;
    let mut spans: Vec<ValueSpan> = Vec::new();
    for arg in args {
        if let Some(eq) = arg.find('=') {
            let (p, v) = (arg[..eq].trim(), arg[eq + 1..].trim());
            let values = parse_axis_values(v).map_err(|m| {
                err(
                    format!("bad --sweep axis `{arg}`: {m}"),
                    vec!["e.g. `--sweep 'dataset.sessions=[50, 100]'`".into()],
                )
            })?;
            axes.push((p.to_string(), values));
            continue;
        }
        if name.is_some() {
            return Err(err(
                format!("--sweep `{arg}`: only one named sweep per run"),
                vec![],
            ));
        }
        if let Some((k, v)) = defined
            .and_then(|t| t.get_key_value(arg))
            .filter(|(_, v)| v.as_table_like().is_none())
        {
            return Err(located(
                text,
                file_name,
                format!("`sweeps.{arg}` is not a table"),
                k.span().or_else(|| v.span()),
                vec!["expected `[sweeps.NAME]` with `axes` or `points`".into()],
            ));
        }
        let Some(table) = defined
            .and_then(|t| t.get(arg))
            .and_then(|s| s.as_table_like())
        else {
            let notes = if names.is_empty() {
                vec!["this spec defines no `[sweeps.NAME]`".to_string()]
            } else {
                vec![format!("sweeps defined: {}", names.join(", "))]
            };
            return Err(err(format!("unknown sweep `{arg}`"), notes));
        };
        let (a, p) = named_sweep(arg, table, &mut spans).map_err(|(m, span)| {
            // `in `sweeps.NAME`: unknown key `KEY``: the valid keys, and the nearest.
            let notes = match m.split('`').nth(3) {
                Some(k) if m.contains(": unknown key `") => {
                    unknown_name_notes(k, &["axes", "points"])
                }
                _ => vec![],
            };
            located(text, file_name, m, span, notes)
        })?;
        axes.splice(0..0, a);
        listed = p;
        name = Some(arg.clone());
    }
    let name = name.unwrap_or_else(|| "cli".to_string());
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(err(
            format!("sweep name `{name}`: use letters, digits, `-` and `_` (it names a directory)"),
            vec![],
        ));
    }
    let mut points: Vec<Vec<(String, String)>> = listed.unwrap_or_else(|| vec![Vec::new()]);
    for (p, values) in &axes {
        let mut next = Vec::with_capacity(points.len() * values.len());
        for point in &points {
            for v in values {
                let mut q = point.clone();
                q.push((p.clone(), v.clone()));
                next.push(q);
            }
            if next.len() > MAX_POINTS {
                return Err(err(
                    format!("sweep `{name}` has more than {MAX_POINTS} points"),
                    vec![],
                ));
            }
        }
        points = next;
    }
    if points.iter().all(|p| p.is_empty()) {
        return Err(err(
            format!("sweep `{name}` has no axis and no point"),
            vec!["give `axes = {{ \"path\" = [v1, v2] }}` or `points = [{{ … }}]`".into()],
        ));
    }
    let mut swept: Vec<String> = Vec::new();
    for point in &points {
        for (p, _) in point {
            if !swept.contains(p) {
                swept.push(p.clone());
            }
        }
    }
    let mut resolved = Vec::with_capacity(points.len());
    for (i, overrides) in points.into_iter().enumerate() {
        for (j, (p, v)) in overrides.iter().enumerate() {
            if overrides[..j].iter().any(|(q, _)| q == p) {
                return Err(err(
                    format!("sweep `{name}` point {i}: `{p}` is set twice ({v})"),
                    vec![],
                ));
            }
        }
        if resolved
            .iter()
            .any(|r: &SweepPoint| same_point(&r.overrides, &overrides))
        {
            return Err(err(
                format!(
                    "sweep `{name}`: point {i} ({}) repeats an earlier one",
                    describe(&overrides)
                ),
                vec![],
            ));
        }
        let label = format!("p{i:02}");
        let mut point_sets = sets.to_vec();
        point_sets.extend(overrides.iter().map(|(p, v)| format!("{p}={v}")));
        let spec = parse_str(text, file_name, profile, &point_sets).map_err(|mut e| {
            for d in &mut e.diagnostics {
                // An override of the spec's own `[sweeps.NAME]` is shown where the file has it.
                let at = d
                    .origin
                    .strip_prefix("--set[")
                    .and_then(|r| r.strip_suffix(']'))
                    .and_then(|i| i.parse::<usize>().ok())
                    .and_then(|i| i.checked_sub(1 + sets.len()))
                    .and_then(|k| overrides.get(k))
                    .and_then(|o| spans.iter().find(|(pv, _)| pv == o));
                if let Some((_, span)) = at {
                    let notes = std::mem::take(&mut d.notes);
                    let message = std::mem::take(&mut d.message);
                    *d = located(text, file_name, message, Some(span.clone()), notes)
                        .diagnostics
                        .remove(0);
                }
                d.notes.push(format!(
                    "in sweep `{name}`, point {label}: {}",
                    describe(&overrides)
                ));
            }
            e
        })?;
        resolved.push(SweepPoint {
            label,
            overrides,
            sets: point_sets,
            spec,
        });
    }
    Ok(Sweep {
        name,
        axes: swept,
        points: resolved,
    })
}

/// An error at `span` of the spec file (`file:line:col` and the caret), or without a
/// position when the span is unknown.
fn located(
    text: &str,
    file_name: &str,
    message: String,
    span: Option<std::ops::Range<usize>>,
    notes: Vec<String>,
) -> SpecError {
    let sources = Sources {
        file_name,
        file_text: text,
        sets: &[],
    };
    let loc = span.map(|s| Loc::new(SourceId::File, s));
    SpecError {
        diagnostics: vec![sources.diagnostic(loc.as_ref(), message, notes)],
    }
}

/// `a = 1, b = [2, 3]`.
pub fn describe(overrides: &[(String, String)]) -> String {
    overrides
        .iter()
        .map(|(p, v)| format!("{p} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn same_point(a: &[(String, String)], b: &[(String, String)]) -> bool {
    a.len() == b.len() && a.iter().all(|x| b.contains(x))
}

/// The values of an axis given as TOML array text.
fn parse_axis_values(text: &str) -> Result<Vec<String>, String> {
    let v: toml_edit::Value = text
        .parse()
        .map_err(|e: toml_edit::TomlError| e.message().trim().to_string())?;
    axis_values(&v)
}

fn axis_values(v: &toml_edit::Value) -> Result<Vec<String>, String> {
    let Some(a) = v.as_array() else {
        return Err("the values must be an array `[v1, v2, …]`".into());
    };
    let values: Vec<String> = a.iter().map(value_text).collect();
    if values.is_empty() {
        return Err("the array of values is empty".into());
    }
    for (i, v) in values.iter().enumerate() {
        if values[..i].contains(v) {
            return Err(format!("the value {v} is repeated"));
        }
    }
    Ok(values)
}

/// A value as TOML text without its surrounding whitespace and comments.
fn value_text(v: &toml_edit::Value) -> String {
    let mut v = v.clone();
    v.decor_mut().clear();
    v.to_string().trim().to_string()
}

/// `(axes, points)` of `[sweeps.NAME]`.
type NamedSweep = (
    Vec<(String, Vec<String>)>,
    Option<Vec<Vec<(String, String)>>>,
);

/// A problem of `[sweeps.NAME]` and the byte span of the text at fault.
type Located = (String, Option<std::ops::Range<usize>>);

/// Where a swept value is written: `((path, value text), byte span)`.
type ValueSpan = ((String, String), std::ops::Range<usize>);

/// Each value's span in the file, by (path, value text), goes to `spans`.
fn named_sweep(
    name: &str,
    t: &dyn toml_edit::TableLike,
    spans: &mut Vec<ValueSpan>,
) -> Result<NamedSweep, Located> {
    let mut axes = Vec::new();
    let mut points = None;
    for (key, item) in t.iter() {
        let key_span = t.get_key_value(key).and_then(|(k, _)| k.span());
        let at_item = |m: String| (m, item.span().or_else(|| key_span.clone()));
        match key {
            "axes" => {
                let Some(a) = item.as_table_like() else {
                    return Err(at_item(format!(
                        "in `sweeps.{name}.axes`: expected a table of `\"path\" = [values]`"
                    )));
                };
                for (p, values) in a.iter() {
                    let span = values
                        .span()
                        .or_else(|| a.get_key_value(p).and_then(|(k, _)| k.span()));
                    let values = values
                        .as_value()
                        .ok_or_else(|| {
                            format!(
                                "in `sweeps.{name}.axes.\"{p}\"`: write the path as one quoted key"
                            )
                        })
                        .and_then(|v| {
                            axis_values(v)
                                .map_err(|m| format!("in `sweeps.{name}.axes.\"{p}\"`: {m}"))
                        })
                        .map_err(|m| (m, span))?;
                    if let Some(arr) = a.get(p).and_then(|v| v.as_array()) {
                        for v in arr.iter() {
                            if let Some(sp) = v.span() {
                                spans.push(((p.to_string(), value_text(v)), sp));
                            }
                        }
                    }
                    axes.push((p.to_string(), values));
                }
            }
            "points" => {
                let list: Vec<&dyn toml_edit::TableLike> = match item {
                    toml_edit::Item::Value(toml_edit::Value::Array(a)) => a
                        .iter()
                        .filter_map(|v| v.as_inline_table().map(|t| t as &dyn toml_edit::TableLike))
                        .collect(),
                    toml_edit::Item::ArrayOfTables(a) => {
                        a.iter().map(|t| t as &dyn toml_edit::TableLike).collect()
                    }
                    _ => Vec::new(),
                };
                let expected = match item {
                    toml_edit::Item::Value(toml_edit::Value::Array(a)) => a.len(),
                    toml_edit::Item::ArrayOfTables(a) => a.len(),
                    _ => usize::MAX,
                };
                if list.len() != expected || list.is_empty() {
                    return Err(at_item(format!(
                        "in `sweeps.{name}.points`: expected a non-empty array of tables `{{ \"path\" = value, … }}`"
                    )));
                }
                let mut ps = Vec::new();
                for (i, t) in list.into_iter().enumerate() {
                    let mut point = Vec::new();
                    for (p, v) in t.iter() {
                        let Some(v) = v.as_value() else {
                            let span = t.get_key_value(p).and_then(|(k, _)| k.span());
                            return Err((
                                format!(
                                    "in `sweeps.{name}.points[{i}]`: write `{p}` as one quoted key with a value"
                                ),
                                span,
                            ));
                        };
                        if let Some(sp) = v.span() {
                            spans.push(((p.to_string(), value_text(v)), sp));
                        }
                        point.push((p.to_string(), value_text(v)));
                    }
                    ps.push(point);
                }
                points = Some(ps);
            }
            other => {
                return Err((
                    format!("in `sweeps.{name}`: unknown key `{other}`"),
                    key_span,
                ))
            }
        }
    }
    Ok((axes, points))
}

/// The names of the `[sweeps.NAME]` the spec at `path` defines, in file order.
pub fn sweep_names(path: &Path) -> Result<Vec<String>, SpecError> {
    let file_name = path.display().to_string();
    let text = read_spec(path, &file_name)?;
    let doc = toml_edit::ImDocument::parse(text.as_str()).map_err(|e| {
        SpecError::plain(
            &file_name,
            format!("invalid TOML: {}", e.message().trim()),
            vec![],
        )
    })?;
    Ok(doc
        .get("sweeps")
        .and_then(|s| s.as_table_like())
        .map(|t| t.iter().map(|(k, _)| k.to_string()).collect())
        .unwrap_or_default())
}
