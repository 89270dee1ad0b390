//! The JSON Schema (draft-07) of a spec file: schemars' schema of [`Spec`], completed with what
//! the validator knows and the types alone do not say, so that an editor (taplo, VS Code's
//! Even Better TOML) flags what `trmeta validate` would refuse:
//!
//! - **ranges of float fields** from the validator's own table
//!   ([`FLOAT_RANGES`](super::validate::FLOAT_RANGES): `minimum`, `exclusiveMinimum`,
//!   `maximum`, `exclusiveMaximum`); integer ranges come from the types' `range` attributes;
//!   enumerations are the types' (every string choice is a `const` of a `oneOf`);
//! - **typed profiles**: `profiles.NAME` is a partial spec — every key of the top level but
//!   `profiles` and `sweeps`, nothing required, and every table a partial table (profiles deep-merge tables
//!   key by key), while arrays and other values are whole values (they replace);
//! - an **`$id`** ([`SCHEMA_ID`]).

use serde_json::{json, Map, Value};

use super::types::Spec;
use super::validate::{Interval, FLOAT_RANGES};

/// The schema's `$id`.
pub const SCHEMA_ID: &str = "urn:trmeta:spec-schema";

/// The JSON Schema of a spec file, pretty-printed with a trailing newline.
pub fn json_schema() -> String {
    let settings = schemars::generate::SchemaSettings::draft07();
    let schema = settings.into_generator().into_root_schema_for::<Spec>();
    let mut root =
        serde_json::to_value(&schema).unwrap_or_else(|e| json!({ "error": e.to_string() }));
    complete(&mut root);
    // Back into a schemars schema, whose serializer keeps the keywords in its reading order
    // (`$schema`, `$id`, `title`, `description`, `type`, `properties`, …).
    let schema = schemars::Schema::try_from(root)
        .unwrap_or_else(|e| schemars::json_schema!({ "error": e.to_string() }));
    let mut s =
        serde_json::to_string_pretty(&schema).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    s.push('\n');
    s
}

/// Adds the ranges, the typed profiles and the `$id` to schemars' schema.
fn complete(root: &mut Value) {
    for (path, range) in FLOAT_RANGES {
        let segs: Vec<&str> = path.split('.').collect();
        let mut leaves = Vec::new();
        find(root, "", &segs, &mut leaves);
        for ptr in leaves {
            if let Some(Value::Object(node)) = root.pointer_mut(&ptr) {
                bound(node, range);
            }
        }
    }
    profiles(root);
    if let Value::Object(top) = root {
        top.insert("$id".into(), Value::String(SCHEMA_ID.into()));
    }
}

/// The JSON pointer of a `#/definitions/X` reference.
fn ref_pointer(node: &Value) -> Option<String> {
    node.get("$ref")
        .and_then(Value::as_str)
        .and_then(|r| r.strip_prefix('#'))
        .map(str::to_string)
}

/// The pointers of the numeric leaves at `segs` below the node at `ptr`, following `$ref`s
/// and every branch of `allOf` / `anyOf` / `oneOf`; a segment `name[]` is the property's
/// `items`. At the end of the path every numeric leaf below counts (a number or a
/// `{ relative = r }` table, say).
fn find(root: &Value, ptr: &str, segs: &[&str], out: &mut Vec<String>) {
    let Some(node) = root.pointer(ptr) else {
        return;
    };
    if let Some(target) = ref_pointer(node) {
        find(root, &target, segs, out);
    }
    for key in ["allOf", "anyOf", "oneOf"] {
        if let Some(Value::Array(branches)) = node.get(key) {
            for i in 0..branches.len() {
                find(root, &format!("{ptr}/{key}/{i}"), segs, out);
            }
        }
    }
    match segs.split_first() {
        None => {
            let numeric = |t: &Value| t == "number" || t == "integer";
            let is_num = match node.get("type") {
                Some(Value::Array(ts)) => ts.iter().any(numeric),
                Some(t) => numeric(t),
                None => false,
            };
            if is_num {
                out.push(ptr.to_string());
            }
            if let Some(Value::Object(props)) = node.get("properties") {
                for name in props.keys() {
                    find(
                        root,
                        &format!("{ptr}/properties/{}", escape(name)),
                        &[],
                        out,
                    );
                }
            }
        }
        Some((seg, rest)) => {
            let (name, items) = match seg.strip_suffix("[]") {
                Some(n) => (n, true),
                None => (*seg, false),
            };
            if node.get("properties").and_then(|p| p.get(name)).is_some() {
                let mut next = format!("{ptr}/properties/{}", escape(name));
                if items {
                    // The property may itself be a `$ref` or `allOf` around the array.
                    let mut arrays = Vec::new();
                    arrays_at(root, &next, &mut arrays);
                    for a in arrays {
                        find(root, &format!("{a}/items"), rest, out);
                    }
                    return;
                }
                find(root, &std::mem::take(&mut next), rest, out);
            }
        }
    }
}

/// The pointers of the array schemas at `ptr` (itself, or behind `$ref` / `allOf` / …).
fn arrays_at(root: &Value, ptr: &str, out: &mut Vec<String>) {
    let Some(node) = root.pointer(ptr) else {
        return;
    };
    if node.get("items").is_some() {
        out.push(ptr.to_string());
    }
    if let Some(target) = ref_pointer(node) {
        arrays_at(root, &target, out);
    }
    for key in ["allOf", "anyOf", "oneOf"] {
        if let Some(Value::Array(branches)) = node.get(key) {
            for i in 0..branches.len() {
                arrays_at(root, &format!("{ptr}/{key}/{i}"), out);
            }
        }
    }
}

/// JSON-pointer escaping of one key.
fn escape(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

/// Writes `range` as draft-07 keywords on a numeric schema.
fn bound(node: &mut Map<String, Value>, range: &Interval) {
    for k in ["minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"] {
        node.remove(k);
    }
    let num = |v: f64| json!(v);
    node.insert(
        if range.lo_open {
            "exclusiveMinimum"
        } else {
            "minimum"
        }
        .into(),
        num(range.lo),
    );
    if range.hi.is_finite() {
        node.insert(
            if range.hi_open {
                "exclusiveMaximum"
            } else {
                "maximum"
            }
            .into(),
            num(range.hi),
        );
    }
}

/// The name of the partial version of definition `name`.
fn partial_name(name: &str) -> String {
    format!("Partial{name}")
}

/// `profiles.NAME`: the top level's properties but `profiles`, none required, every table a
/// partial table. Tables are the properties that are (or `allOf`-wrap) a `$ref` to a
/// definition with `properties`; their partial definitions are added beside them.
fn profiles(root: &mut Value) {
    let Some(props) = root.get("properties").and_then(Value::as_object).cloned() else {
        return;
    };
    let mut defs_to_add: Vec<(String, Value)> = Vec::new();
    let mut partial_props = Map::new();
    for (key, schema) in props {
        if key == "profiles" || key == "sweeps" {
            continue;
        }
        partial_props.insert(key, partial_of(root, schema, &mut defs_to_add));
    }
    if let Some(Value::Object(defs)) = root.get_mut("definitions") {
        for (name, def) in defs_to_add {
            defs.insert(name, def);
        }
        defs.insert(
            "Profile".into(),
            json!({
                "description": "A partial spec: any top-level key but `profiles` and `sweeps`, nothing required; tables merge key by key over the spec, arrays and other values replace.",
                "type": "object",
                "properties": Value::Object(partial_props),
                "additionalProperties": false,
            }),
        );
    }
    if let Some(Value::Object(p)) = root.pointer_mut("/properties/profiles") {
        p.insert(
            "additionalProperties".into(),
            json!({ "$ref": "#/definitions/Profile" }),
        );
    }
}

/// The definition name a property schema refers to as a table (`$ref` or `allOf: [$ref]`).
fn table_ref(root: &Value, schema: &Value) -> Option<String> {
    let r = ref_pointer(schema).or_else(|| match schema.get("allOf") {
        Some(Value::Array(b)) if b.len() == 1 => ref_pointer(&b[0]),
        _ => None,
    })?;
    let name = r.strip_prefix("/definitions/")?.to_string();
    root.pointer(&r)?.get("properties")?;
    Some(name)
}

/// `schema` as a profile sees it: a table becomes a `$ref` to its partial definition (made,
/// with its own tables partial, into `defs` once); anything else stays whole.
fn partial_of(root: &Value, schema: Value, defs: &mut Vec<(String, Value)>) -> Value {
    let Some(name) = table_ref(root, &schema) else {
        return schema;
    };
    let partial = partial_name(&name);
    if !defs.iter().any(|(n, _)| *n == partial) {
        defs.push((partial.clone(), Value::Null));
        let mut def = root
            .pointer(&format!("/definitions/{name}"))
            .cloned()
            .unwrap_or(Value::Null);
        if let Value::Object(d) = &mut def {
            d.remove("required");
            if let Some(Value::Object(props)) = d.get("properties").cloned() {
                let mut out = Map::new();
                for (k, v) in props {
                    out.insert(k, partial_of(root, v, defs));
                }
                d.insert("properties".into(), Value::Object(out));
            }
        }
        if let Some(slot) = defs.iter_mut().find(|(n, _)| *n == partial) {
            slot.1 = def;
        }
    }
    let mut out = Map::new();
    if let Some(d) = schema.get("description") {
        out.insert("description".into(), d.clone());
    }
    out.insert(
        "allOf".into(),
        json!([{ "$ref": format!("#/definitions/{partial}") }]),
    );
    Value::Object(out)
}
