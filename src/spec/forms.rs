//! The hand-written serde and JSON Schema impls of the values that have more than one TOML
//! form: a task parameter (a constant, a distribution table, or a list of them), the λ grid,
//! `max_features`, a claim's δ and its architecture selector. Hand-written so that a
//! wrong form is reported at the value with what was expected, and an unknown table key
//! with the nearest valid one.

use std::borrow::Cow;
use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::types::*;

/// The keys of the table forms of a distribution.
const DIST_KEYS: &[&str] = &["uniform", "log_uniform", "choice"];

/// The keys of the table forms of a range (the λ range): the distributions over an interval.
const RANGE_KEYS: &[&str] = &["uniform", "log_uniform"];

/// The table forms of a distribution, `{ uniform = [a, b] }` etc. (serialization only).
#[derive(Serialize)]
#[serde(rename_all = "snake_case")]
enum DistForm {
    Uniform([f64; 2]),
    LogUniform([f64; 2]),
    Choice(Vec<f64>),
}

/// Reads a table key that must be one of `keys` (so that an unknown key is reported at the
/// key, with the nearest valid one).
struct KeyOneOf(&'static [&'static str]);

impl<'de> de::DeserializeSeed<'de> for KeyOneOf {
    type Value = &'static str;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<&'static str, D::Error> {
        let k = String::deserialize(d)?;
        match self.0.iter().find(|c| **c == k) {
            Some(c) => Ok(c),
            None => Err(de::Error::unknown_field(&k, self.0)),
        }
    }
}

impl Serialize for ParamDist {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ParamDist::Const(v) => s.serialize_f64(*v),
            ParamDist::Uniform(a, b) => DistForm::Uniform([*a, *b]).serialize(s),
            ParamDist::LogUniform(a, b) => DistForm::LogUniform([*a, *b]).serialize(s),
            ParamDist::Choice(vs) => DistForm::Choice(vs.clone()).serialize(s),
        }
    }
}

struct ParamDistVisitor;

impl<'de> Visitor<'de> for ParamDistVisitor {
    type Value = ParamDist;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or one of `{ uniform = [a, b] }`, `{ log_uniform = [a, b] }`, `{ choice = [..] }`")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<ParamDist, E> {
        Ok(ParamDist::Const(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<ParamDist, E> {
        Ok(ParamDist::Const(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<ParamDist, E> {
        Ok(ParamDist::Const(v as f64))
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ParamDist, A::Error> {
        dist_table(
            map,
            DIST_KEYS,
            "empty table: expected `{ uniform = [a, b] }`, `{ log_uniform = [a, b] }` or `{ choice = [..] }`",
        )
    }
}

/// A distribution table with one of `keys` (`{ uniform = [a, b] }`, …); `empty` is the
/// message for a table without a key.
fn dist_table<'de, A: MapAccess<'de>>(
    mut map: A,
    keys: &'static [&'static str],
    empty: &str,
) -> Result<ParamDist, A::Error> {
    {
        let Some(key) = map.next_key_seed(KeyOneOf(keys))? else {
            return Err(de::Error::custom(empty));
        };
        let d = match key {
            "uniform" => {
                let Pair(a, b) = map.next_value()?;
                ParamDist::Uniform(a, b)
            }
            "log_uniform" => {
                let Pair(a, b) = map.next_value()?;
                ParamDist::LogUniform(a, b)
            }
            _ => ParamDist::Choice(map.next_value()?),
        };
        if let Some(extra) = map.next_key::<String>()? {
            return Err(de::Error::custom(format!(
                "a distribution has exactly one key; found `{key}` and `{extra}`"
            )));
        }
        Ok(d)
    }
}

/// The bounds `[a, b]` of a range: exactly two numbers (serde's fixed-size arrays would read
/// the first two of a longer list and drop the rest without a word).
struct Pair(f64, f64);

struct PairVisitor;

impl<'de> Visitor<'de> for PairVisitor {
    type Value = Pair;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("exactly two numbers `[a, b]`")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Pair, A::Error> {
        let a: f64 = seq
            .next_element()?
            .ok_or_else(|| de::Error::invalid_length(0, &self))?;
        let b: f64 = seq
            .next_element()?
            .ok_or_else(|| de::Error::invalid_length(1, &self))?;
        let mut n = 2;
        while seq.next_element::<de::IgnoredAny>()?.is_some() {
            n += 1;
        }
        if n > 2 {
            return Err(de::Error::invalid_length(n, &self));
        }
        Ok(Pair(a, b))
    }
}

impl<'de> Deserialize<'de> for Pair {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_seq(PairVisitor)
    }
}

impl Serialize for LambdaRange {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let bounds = [self.min, self.max];
        match self.sampling {
            SamplingName::Uniform => DistForm::Uniform(bounds).serialize(s),
            SamplingName::LogUniform => DistForm::LogUniform(bounds).serialize(s),
        }
    }
}

struct LambdaRangeVisitor;

impl<'de> Visitor<'de> for LambdaRangeVisitor {
    type Value = LambdaRange;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("`{ log_uniform = [a, b] }` or `{ uniform = [a, b] }`")
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<LambdaRange, A::Error> {
        let d = dist_table(
            map,
            RANGE_KEYS,
            "empty table: expected `{ log_uniform = [a, b] }` or `{ uniform = [a, b] }`",
        )?;
        Ok(match d {
            ParamDist::Uniform(min, max) => LambdaRange {
                min,
                max,
                sampling: SamplingName::Uniform,
            },
            ParamDist::LogUniform(min, max) => LambdaRange {
                min,
                max,
                sampling: SamplingName::LogUniform,
            },
            // dist_table yields only the forms of RANGE_KEYS.
            ParamDist::Const(_) | ParamDist::Choice(_) => {
                return Err(de::Error::custom(
                    "expected `{ log_uniform = [a, b] }` or `{ uniform = [a, b] }`",
                ))
            }
        })
    }
}

impl<'de> Deserialize<'de> for LambdaRange {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(LambdaRangeVisitor)
    }
}

impl<'de> Deserialize<'de> for ParamDist {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ParamDistVisitor)
    }
}

impl Serialize for TaskParam {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            TaskParam::Scalar(d) => d.serialize(s),
            TaskParam::Vector(ds) => ds.serialize(s),
        }
    }
}

struct TaskParamVisitor;

impl<'de> Visitor<'de> for TaskParamVisitor {
    type Value = TaskParam;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number, a distribution table (`{ uniform = [a, b] }`, `{ log_uniform = [a, b] }`, `{ choice = [..] }`) or a list of those")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<TaskParam, E> {
        Ok(TaskParam::Scalar(ParamDist::Const(v)))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<TaskParam, E> {
        Ok(TaskParam::Scalar(ParamDist::Const(v as f64)))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<TaskParam, E> {
        Ok(TaskParam::Scalar(ParamDist::Const(v as f64)))
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<TaskParam, A::Error> {
        ParamDistVisitor.visit_map(map).map(TaskParam::Scalar)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<TaskParam, A::Error> {
        let mut out = Vec::new();
        while let Some(d) = seq.next_element::<ParamDist>()? {
            out.push(d);
        }
        Ok(TaskParam::Vector(out))
    }
}

impl<'de> Deserialize<'de> for TaskParam {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(TaskParamVisitor)
    }
}

fn pair_schema(what: &str) -> serde_json::Value {
    serde_json::json!({
        "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 2,
        "description": what
    })
}

fn uniform_schema() -> serde_json::Value {
    serde_json::json!({ "type": "object", "additionalProperties": false, "required": ["uniform"],
                        "properties": { "uniform": pair_schema("Uniform on [a, b], a < b.") } })
}

fn log_uniform_schema() -> serde_json::Value {
    serde_json::json!({ "type": "object", "additionalProperties": false, "required": ["log_uniform"],
                        "properties": { "log_uniform": pair_schema("Log-uniform on [a, b], 0 < a < b.") } })
}

impl JsonSchema for ParamDist {
    fn schema_name() -> Cow<'static, str> {
        "ParamDist".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "A constant, or a distribution: `{ uniform = [a, b] }`, `{ log_uniform = [a, b] }` (0 < a), `{ choice = [..] }`.",
            "oneOf": [
                { "type": "number", "description": "A constant." },
                uniform_schema(),
                log_uniform_schema(),
                { "type": "object", "additionalProperties": false, "required": ["choice"],
                  "properties": { "choice": { "type": "array", "items": { "type": "number" }, "minItems": 1,
                                              "description": "Uniform over these values." } } }
            ]
        })
    }
}

impl JsonSchema for TaskParam {
    fn schema_name() -> Cow<'static, str> {
        "TaskParam".into()
    }
    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let one = generator.subschema_for::<ParamDist>();
        json_schema!({
            "description": "A task parameter: a constant or distribution, or (for a vector parameter such as Elikoeidis' `c`) a list of them.",
            "anyOf": [ one, { "type": "array", "items": one } ]
        })
    }
}

impl JsonSchema for LambdaRange {
    fn schema_name() -> Cow<'static, str> {
        "LambdaRange".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "The λ range, written like a task distribution: `{ log_uniform = [a, b] }` or `{ uniform = [a, b] }`, 0 < a < b.",
            "oneOf": [ log_uniform_schema(), uniform_schema() ]
        })
    }
}

/// The table form of a spaced grid, `{ count = 13 }`.
#[derive(Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct CountForm {
    count: usize,
}

impl Serialize for LambdaGrid {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            LambdaGrid::Count(count) => CountForm { count: *count }.serialize(s),
            LambdaGrid::List(v) => v.serialize(s),
        }
    }
}

struct LambdaGridVisitor;

impl<'de> Visitor<'de> for LambdaGridVisitor {
    type Value = LambdaGrid;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("`{ count = n }` or a list of numbers")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<LambdaGrid, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = seq.next_element::<f64>()? {
            out.push(v);
        }
        Ok(LambdaGrid::List(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<LambdaGrid, A::Error> {
        let form = CountForm::deserialize(de::value::MapAccessDeserializer::new(map))?;
        Ok(LambdaGrid::Count(form.count))
    }
}

impl<'de> Deserialize<'de> for LambdaGrid {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(LambdaGridVisitor)
    }
}

impl JsonSchema for LambdaGrid {
    fn schema_name() -> Cow<'static, str> {
        "LambdaGrid".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "The meta-action grid Λ: `{ count = n }`, n values spaced over the λ range as it is sampled (log-spaced for log_uniform, evenly for uniform; both ends exact), or explicit values within the range.",
            "anyOf": [
                { "type": "object", "additionalProperties": false, "required": ["count"],
                  "properties": { "count": { "type": "integer", "minimum": 2,
                                             "description": "Number of values, both ends of the λ range included." } } },
                { "type": "array", "items": { "type": "number" }, "minItems": 1 }
            ]
        })
    }
}

impl Serialize for MaxFeatures {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            MaxFeatures::All => s.serialize_str("all"),
            MaxFeatures::Sqrt => s.serialize_str("sqrt"),
            MaxFeatures::Count(k) => s.serialize_u64(*k as u64),
        }
    }
}

struct MaxFeaturesVisitor;

impl Visitor<'_> for MaxFeaturesVisitor {
    type Value = MaxFeatures;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("`\"all\"`, `\"sqrt\"` or a positive integer")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<MaxFeatures, E> {
        match v {
            "all" => Ok(MaxFeatures::All),
            "sqrt" => Ok(MaxFeatures::Sqrt),
            _ => Err(E::unknown_variant(v, &["all", "sqrt"])),
        }
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<MaxFeatures, E> {
        if v >= 0 {
            Ok(MaxFeatures::Count(v as usize))
        } else {
            Err(E::invalid_value(de::Unexpected::Signed(v), &self))
        }
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<MaxFeatures, E> {
        Ok(MaxFeatures::Count(v as usize))
    }
}

impl<'de> Deserialize<'de> for MaxFeatures {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(MaxFeaturesVisitor)
    }
}

impl JsonSchema for MaxFeatures {
    fn schema_name() -> Cow<'static, str> {
        "MaxFeatures".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "Features tried per split: \"all\", \"sqrt\", or a count.",
            "anyOf": [ { "enum": ["all", "sqrt"] }, { "type": "integer", "minimum": 1 } ]
        })
    }
}

impl Serialize for Delta {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Delta::Absolute(v) => s.serialize_f64(*v),
            Delta::Relative(r) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("relative", r)?;
                m.end()
            }
        }
    }
}

struct DeltaVisitor;

impl<'de> Visitor<'de> for DeltaVisitor {
    type Value = Delta;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a non-negative number (return units) or `{ relative = r }`")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Delta, E> {
        Ok(Delta::Absolute(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Delta, E> {
        Ok(Delta::Absolute(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Delta, E> {
        Ok(Delta::Absolute(v as f64))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Delta, A::Error> {
        let Some(key) = map.next_key::<String>()? else {
            return Err(de::Error::invalid_length(0, &"one key, `relative`"));
        };
        if key != "relative" {
            return Err(de::Error::unknown_field(&key, &["relative"]));
        }
        let r: f64 = map.next_value()?;
        if let Some(extra) = map.next_key::<String>()? {
            return Err(de::Error::unknown_field(&extra, &[]));
        }
        Ok(Delta::Relative(r))
    }
}

impl<'de> Deserialize<'de> for Delta {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(DeltaVisitor)
    }
}

impl JsonSchema for Delta {
    fn schema_name() -> Cow<'static, str> {
        "Delta".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "Non-inferiority margin δ: a non-negative number in return units, or { relative = r }: r times the baseline's |mean score|.",
            "anyOf": [
                { "type": "number", "minimum": 0 },
                {
                    "type": "object",
                    "properties": { "relative": { "type": "number", "minimum": 0 } },
                    "required": ["relative"],
                    "additionalProperties": false
                }
            ]
        })
    }
}

impl Serialize for ArchitectureSelector {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ArchitectureSelector::All => s.serialize_str("all"),
            ArchitectureSelector::Seen => s.serialize_str("seen"),
            ArchitectureSelector::Unseen => s.serialize_str("unseen"),
            ArchitectureSelector::Labels(ls) => ls.serialize(s),
        }
    }
}

struct SelectorVisitor;

impl<'de> Visitor<'de> for SelectorVisitor {
    type Value = ArchitectureSelector;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("`\"all\"`, `\"seen\"`, `\"unseen\"` or a list of architecture labels")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<ArchitectureSelector, E> {
        match v {
            "all" => Ok(ArchitectureSelector::All),
            "seen" => Ok(ArchitectureSelector::Seen),
            "unseen" => Ok(ArchitectureSelector::Unseen),
            _ => Err(E::unknown_variant(v, &["all", "seen", "unseen"])),
        }
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ArchitectureSelector, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = seq.next_element::<String>()? {
            out.push(v);
        }
        Ok(ArchitectureSelector::Labels(out))
    }
}

impl<'de> Deserialize<'de> for ArchitectureSelector {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(SelectorVisitor)
    }
}

impl JsonSchema for ArchitectureSelector {
    fn schema_name() -> Cow<'static, str> {
        "ArchitectureSelector".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "\"all\", \"seen\", \"unseen\", or a list of architecture labels (`linear`, `mlp(2,32)`, `mlp[64,32]`).",
            "anyOf": [ { "enum": ["all", "seen", "unseen"] },
                       { "type": "array", "items": { "type": "string" } } ]
        })
    }
}
