//! A TOML value tree whose every key and value remembers where it was written (file or
//! `--set` argument, byte span, profile), and the profile merge on it. The `--set` edits
//! are in [`super::set`], the serde `Deserializer` over the tree in [`super::de`].

use toml_edit::{Item, Table, Value};

use super::error::{Loc, SourceId};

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
pub(crate) fn loc_of(
    span: Option<std::ops::Range<usize>>,
    source: SourceId,
    offset: usize,
) -> Option<Loc> {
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

    pub(crate) fn from_item(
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
