//! A TOML value tree whose every key and value remembers where it was written (file or
//! `--set` argument, byte span, profile), the profile merge and `--set` edits on it, and a
//! serde `Deserializer` over it that attaches those locations and the key path to errors.

use std::fmt;

use serde::de::{self, DeserializeSeed, IntoDeserializer, MapAccess, SeqAccess, Visitor};
use toml_edit::{Item, Table, Value};

use super::error::{unknown_name_notes, Loc, SourceId};

/// One value of the tree.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Node {
    pub kind: Kind,
    pub loc: Option<Loc>,
}

/// The TOML value kinds.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Kind {
    Table(Vec<Entry>),
    Array(Vec<Node>),
    Str(String),
    Int(i64),
    Float(f64),
    Bool(bool),
    Datetime(String),
}

/// A key of a table with its value.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Entry {
    pub key: String,
    pub key_loc: Option<Loc>,
    pub value: Node,
}

/// Converts a span of a toml_edit item into a location, shifting by `offset` bytes.
fn loc_of(span: Option<std::ops::Range<usize>>, source: SourceId, offset: usize) -> Option<Loc> {
    span.map(|s| Loc::new(source, s.start + offset..s.end + offset))
}

impl Node {
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            Kind::Table(_) => "a table",
            Kind::Array(_) => "an array",
            Kind::Str(_) => "a string",
            Kind::Int(_) => "an integer",
            Kind::Float(_) => "a float",
            Kind::Bool(_) => "a boolean",
            Kind::Datetime(_) => "a datetime",
        }
    }

    /// The tree of a parsed toml_edit table (the document root or a `[table]`).
    pub fn from_table(t: &Table, source: SourceId, offset: usize, fallback: Option<Loc>) -> Node {
        let mut entries = Vec::new();
        for (k, item) in t.iter() {
            let key_loc = t
                .get_key_value(k)
                .and_then(|(key, _)| loc_of(key.span(), source, offset));
            if let Some(value) = Node::from_item(item, source, offset, key_loc.clone()) {
                entries.push(Entry {
                    key: k.to_string(),
                    key_loc,
                    value,
                });
            }
        }
        let loc = loc_of(t.span(), source, offset).or(fallback);
        Node {
            kind: Kind::Table(entries),
            loc,
        }
    }

    fn from_item(
        item: &Item,
        source: SourceId,
        offset: usize,
        fallback: Option<Loc>,
    ) -> Option<Node> {
        match item {
            Item::None => None,
            Item::Value(v) => Some(Node::from_value(v, source, offset, fallback)),
            Item::Table(t) => Some(Node::from_table(t, source, offset, fallback)),
            Item::ArrayOfTables(a) => {
                let items = a
                    .iter()
                    .map(|t| Node::from_table(t, source, offset, fallback.clone()))
                    .collect();
                Some(Node {
                    kind: Kind::Array(items),
                    loc: loc_of(a.span(), source, offset).or(fallback),
                })
            }
        }
    }

    fn from_value(v: &Value, source: SourceId, offset: usize, fallback: Option<Loc>) -> Node {
        let loc = loc_of(v.span(), source, offset).or(fallback.clone());
        let kind = match v {
            Value::String(s) => Kind::Str(s.value().clone()),
            Value::Integer(i) => Kind::Int(*i.value()),
            Value::Float(x) => Kind::Float(*x.value()),
            Value::Boolean(b) => Kind::Bool(*b.value()),
            Value::Datetime(d) => Kind::Datetime(d.value().to_string()),
            Value::Array(a) => Kind::Array(
                a.iter()
                    .map(|x| Node::from_value(x, source, offset, loc.clone()))
                    .collect(),
            ),
            Value::InlineTable(t) => {
                let mut entries = Vec::new();
                for (k, _) in t.iter() {
                    if let Some((key, item)) = t.get_key_value(k) {
                        let key_loc = loc_of(key.span(), source, offset).or(loc.clone());
                        if let Some(value) = Node::from_item(item, source, offset, key_loc.clone())
                        {
                            entries.push(Entry {
                                key: k.to_string(),
                                key_loc,
                                value,
                            });
                        }
                    }
                }
                Kind::Table(entries)
            }
        };
        Node { kind, loc }
    }

    /// The entry `key` of a table.
    pub fn entry(&self, key: &str) -> Option<&Entry> {
        match &self.kind {
            Kind::Table(es) => es.iter().find(|e| e.key == key),
            _ => None,
        }
    }

    /// Removes and returns the entry `key` of a table.
    pub fn remove(&mut self, key: &str) -> Option<Entry> {
        match &mut self.kind {
            Kind::Table(es) => {
                let i = es.iter().position(|e| e.key == key)?;
                Some(es.remove(i))
            }
            _ => None,
        }
    }

    /// The node at a path of keys and array indices (`["policy", "train", "1", "weight"]`).
    pub fn find(&self, path: &[String]) -> Option<&Node> {
        let mut node = self;
        for seg in path {
            node = match &node.kind {
                Kind::Table(_) => &node.entry(seg)?.value,
                Kind::Array(xs) => xs.get(seg.parse::<usize>().ok()?)?,
                _ => return None,
            };
        }
        Some(node)
    }

    /// The location of the key at the end of `path` (for unknown-name errors).
    pub fn find_key_loc(&self, path: &[String]) -> Option<Loc> {
        let (last, parent) = path.split_last()?;
        self.find(parent)?.entry(last)?.key_loc.clone()
    }

    /// Marks every location in this subtree as coming from profile `name`.
    pub fn mark_profile(&mut self, name: &str) {
        if let Some(l) = &mut self.loc {
            l.profile = Some(name.to_string());
        }
        match &mut self.kind {
            Kind::Table(es) => {
                for e in es {
                    if let Some(l) = &mut e.key_loc {
                        l.profile = Some(name.to_string());
                    }
                    e.value.mark_profile(name);
                }
            }
            Kind::Array(xs) => {
                for x in xs {
                    x.mark_profile(name);
                }
            }
            _ => {}
        }
    }

    /// Deep merge: tables merge key by key; any other value replaces.
    pub fn merge(&mut self, over: Node) {
        match (&mut self.kind, over.kind) {
            (Kind::Table(base), Kind::Table(over_entries)) => {
                for oe in over_entries {
                    match base.iter_mut().find(|e| e.key == oe.key) {
                        Some(be) => be.value.merge(oe.value),
                        None => base.push(oe),
                    }
                }
            }
            (_, kind) => {
                self.kind = kind;
                self.loc = over.loc;
            }
        }
    }
}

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

// ---------------------------------------------------------------------------------------
// Deserializer
// ---------------------------------------------------------------------------------------

/// A deserialization error with the location and key path it happened at.
#[derive(Debug)]
pub(crate) struct DeError {
    pub message: String,
    pub loc: Option<Box<Loc>>,
    pub path: Option<String>,
    pub notes: Vec<String>,
}

impl DeError {
    fn at(mut self, loc: &Option<Loc>, path: &str) -> DeError {
        if self.loc.is_none() && self.path.is_none() {
            self.loc = loc.clone().map(Box::new);
            self.path = Some(path.to_string());
        }
        self
    }
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for DeError {}

impl de::Error for DeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        DeError {
            message: msg.to_string(),
            loc: None,
            path: None,
            notes: Vec::new(),
        }
    }
    fn unknown_field(field: &str, expected: &'static [&'static str]) -> Self {
        DeError {
            message: format!("unknown key `{field}`"),
            loc: None,
            path: None,
            notes: unknown_name_notes(field, expected),
        }
    }
    fn unknown_variant(variant: &str, expected: &'static [&'static str]) -> Self {
        DeError {
            message: format!("unknown value `{variant}`"),
            loc: None,
            path: None,
            notes: unknown_name_notes(variant, expected),
        }
    }
    fn invalid_type(unexp: de::Unexpected, exp: &dyn de::Expected) -> Self {
        DeError::custom(format!(
            "wrong type: found {}, expected {}",
            found(&unexp),
            expected(exp)
        ))
    }
    fn invalid_value(unexp: de::Unexpected, exp: &dyn de::Expected) -> Self {
        DeError::custom(format!(
            "invalid value: found {}, expected {}",
            found(&unexp),
            expected(exp)
        ))
    }
    fn missing_field(field: &'static str) -> Self {
        DeError {
            message: format!("missing key `{field}`"),
            loc: None,
            path: None,
            notes: Vec::new(),
        }
    }
}

/// A found value in TOML words.
fn found(u: &de::Unexpected) -> String {
    match u {
        de::Unexpected::Str(s) => format!("string {s:?}"),
        de::Unexpected::Signed(i) => format!("integer `{i}`"),
        de::Unexpected::Unsigned(i) => format!("integer `{i}`"),
        de::Unexpected::Float(x) => format!("float `{x}`"),
        de::Unexpected::Bool(b) => format!("boolean `{b}`"),
        de::Unexpected::Map => "a table".to_string(),
        de::Unexpected::Seq => "an array".to_string(),
        other => other.to_string(),
    }
}

/// What serde expected, in TOML words (`usize` → a non-negative integer).
fn expected(exp: &dyn de::Expected) -> String {
    let e = exp.to_string();
    match e.as_str() {
        "usize" | "u64" | "u32" | "u16" | "u8" => "a non-negative integer".to_string(),
        "i64" | "i32" => "an integer".to_string(),
        "f64" | "f32" => "a number".to_string(),
        "a sequence" => "an array".to_string(),
        "a map" => "a table".to_string(),
        _ if e.starts_with("struct ") => "a table".to_string(),
        _ => e,
    }
}

/// Deserializes one node; `path` is its dotted key path (empty at the root).
pub(crate) struct NodeDe<'a> {
    pub node: &'a Node,
    pub path: String,
}

fn child_path(parent: &str, key: &str) -> String {
    if parent.is_empty() {
        key.to_string()
    } else {
        format!("{parent}.{key}")
    }
}

impl<'de> NodeDe<'de> {
    fn unexpected(&self) -> de::Unexpected<'de> {
        match &self.node.kind {
            Kind::Table(_) => de::Unexpected::Map,
            Kind::Array(_) => de::Unexpected::Seq,
            Kind::Str(s) => de::Unexpected::Str(s),
            Kind::Int(i) => de::Unexpected::Signed(*i),
            Kind::Float(x) => de::Unexpected::Float(*x),
            Kind::Bool(b) => de::Unexpected::Bool(*b),
            Kind::Datetime(_) => de::Unexpected::Other("a datetime"),
        }
    }

    fn any<V: Visitor<'de>>(&self, visitor: V) -> Result<V::Value, DeError> {
        let node: &'de Node = self.node;
        match &node.kind {
            Kind::Table(es) => visitor.visit_map(TableAccess {
                entries: es.iter(),
                pending: None,
                path: self.path.clone(),
            }),
            Kind::Array(xs) => visitor.visit_seq(ArrayAccess {
                items: xs.iter().enumerate(),
                path: self.path.clone(),
            }),
            Kind::Str(s) => visitor.visit_str(s),
            Kind::Int(i) => visitor.visit_i64(*i),
            Kind::Float(x) => visitor.visit_f64(*x),
            Kind::Bool(b) => visitor.visit_bool(*b),
            Kind::Datetime(s) => visitor.visit_str(s),
        }
    }
}

impl<'de> de::Deserializer<'de> for NodeDe<'de> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let r = self.any(visitor);
        r.map_err(|e| e.at(&self.node.loc, &self.path))
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let loc = self.node.loc.clone();
        let path = self.path.clone();
        visitor.visit_some(self).map_err(|e| e.at(&loc, &path))
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let loc = self.node.loc.clone();
        let path = self.path.clone();
        visitor
            .visit_newtype_struct(self)
            .map_err(|e| e.at(&loc, &path))
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let node: &'de Node = self.node;
        let r = match &node.kind {
            Kind::Str(s) => visitor.visit_enum(s.as_str().into_deserializer()),
            Kind::Table(es) => {
                visitor.visit_enum(de::value::MapAccessDeserializer::new(TableAccess {
                    entries: es.iter(),
                    pending: None,
                    path: self.path.clone(),
                }))
            }
            _ => Err(de::Error::invalid_type(self.unexpected(), &visitor)),
        };
        r.map_err(|e| e.at(&self.node.loc, &self.path))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map struct identifier ignored_any
    }
}

struct TableAccess<'a> {
    entries: std::slice::Iter<'a, Entry>,
    pending: Option<&'a Entry>,
    path: String,
}

impl<'de> MapAccess<'de> for TableAccess<'de> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, DeError> {
        let Some(e) = self.entries.next() else {
            return Ok(None);
        };
        self.pending = Some(e);
        let key_de: de::value::BorrowedStrDeserializer<'de, DeError> =
            de::value::BorrowedStrDeserializer::new(&e.key);
        seed.deserialize(key_de)
            .map(Some)
            .map_err(|err| err.at(&e.key_loc, &self.path))
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let Some(e) = self.pending.take() else {
            return Err(de::Error::custom("value requested before key"));
        };
        let path = child_path(&self.path, &e.key);
        seed.deserialize(NodeDe {
            node: &e.value,
            path: path.clone(),
        })
        .map_err(|err| err.at(&e.value.loc, &path))
    }
}

struct ArrayAccess<'a> {
    items: std::iter::Enumerate<std::slice::Iter<'a, Node>>,
    path: String,
}

impl<'de> SeqAccess<'de> for ArrayAccess<'de> {
    type Error = DeError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, DeError> {
        let Some((i, n)) = self.items.next() else {
            return Ok(None);
        };
        let path = format!("{}[{i}]", self.path);
        seed.deserialize(NodeDe {
            node: n,
            path: path.clone(),
        })
        .map(Some)
        .map_err(|err| err.at(&n.loc, &path))
    }
}
