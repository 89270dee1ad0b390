//! A serde `Deserializer` over a located [`Node`] tree: every error carries the location of
//! the value (or key) at fault and its dotted key path, and unknown keys or variants get
//! the nearest valid name.

use std::fmt;

use serde::de::{self, DeserializeSeed, IntoDeserializer, MapAccess, SeqAccess, Visitor};

use super::error::{unknown_name_notes, Loc};
use super::tree::{Entry, Kind, Node};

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

    /// A struct is a TOML table: an array is not read positionally (serde would accept
    /// `[1.0, 0.8]` for `{ lambda0 = 1.0, kappa = 0.8 }`).
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        if matches!(self.node.kind, Kind::Array(_)) {
            let e: DeError = de::Error::invalid_type(
                self.unexpected(),
                &format!("a table `{{ key = value, … }}` ({name})").as_str(),
            );
            return Err(e.at(&self.node.loc, &self.path));
        }
        self.deserialize_any(visitor)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map identifier ignored_any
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
