//! The NaN-preserving JSON encoding of `f64`, shared by every value that is stored as JSON
//! (session logs, validation scores, the store's artifacts).
//!
//! JSON has no NaN or infinity, and `serde_json` silently writes them as `null`, which then
//! fails to decode. Fields that may hold a non-finite value use this module:
//! `#[serde(with = "trmeta::json_f64")]` on an `f64`, `json_f64::vec` on a `Vec<f64>`,
//! `json_f64::vec2` on a `Vec<Vec<f64>>`, or values wrapped in [`F64`]. Finite values are JSON
//! numbers (exact with `serde_json`'s `float_roundtrip`, `-0.0` included); NaN, +∞ and −∞ are
//! the strings `"NaN"`, `"inf"`, `"-inf"`. The bytes are part of the artifact format: changing
//! them makes stored artifacts unreadable.
//!
//! `finite::check` finds a non-finite float that a value would serialize *without* this
//! encoding, so a writer can refuse it instead of writing `null`.
//!
//! **Architecture Invariant:** a leaf room. It knows nothing of the store, sessions or files;
//! it is serde and nothing else.

use serde::de::{self, Deserializer, Visitor};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};
use std::fmt;

/// An `f64` that serializes with this encoding.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd, Default)]
pub struct F64(pub f64);

impl Serialize for F64 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        serialize(&self.0, s)
    }
}

impl<'de> Deserialize<'de> for F64 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        deserialize(d).map(F64)
    }
}

/// Serializes one `f64`.
pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    if x.is_nan() {
        s.serialize_str("NaN")
    } else if *x == f64::INFINITY {
        s.serialize_str("inf")
    } else if *x == f64::NEG_INFINITY {
        s.serialize_str("-inf")
    } else {
        s.serialize_f64(*x)
    }
}

struct F64Visitor;

impl Visitor<'_> for F64Visitor {
    type Value = f64;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number or one of \"NaN\", \"inf\", \"-inf\"")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<f64, E> {
        match v {
            "NaN" => Ok(f64::NAN),
            "inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
        }
    }
}

/// Deserializes one `f64`.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    d.deserialize_any(F64Visitor)
}

/// The same encoding for `Vec<f64>`.
pub mod vec {
    use super::F64;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(xs: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(xs.iter().map(|&x| F64(x)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let v = Vec::<F64>::deserialize(d)?;
        Ok(v.into_iter().map(|x| x.0).collect())
    }
}

/// The same encoding for `Vec<Vec<f64>>`.
pub mod vec2 {
    use super::F64;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(xss: &[Vec<f64>], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(
            xss.iter()
                .map(|xs| xs.iter().map(|&x| F64(x)).collect::<Vec<_>>()),
        )
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
        let v = Vec::<Vec<F64>>::deserialize(d)?;
        Ok(v.into_iter()
            .map(|xs| xs.into_iter().map(|x| x.0).collect())
            .collect())
    }
}

/// Finds a non-finite `f64`/`f32` anywhere in a serializable value, which `serde_json` would
/// silently write as `null`: a walk with a serializer that writes nothing.
pub(crate) mod finite {
    use serde::ser::{self, Serialize};
    use std::fmt;

    #[derive(Debug)]
    pub struct Found(pub String);

    impl fmt::Display for Found {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str(&self.0)
        }
    }
    impl std::error::Error for Found {}
    impl ser::Error for Found {
        fn custom<T: fmt::Display>(msg: T) -> Self {
            Found(msg.to_string())
        }
    }

    /// `Err(path)` naming where the first non-finite float is, e.g. `.returns[3]`.
    pub fn check<T: Serialize + ?Sized>(value: &T) -> Result<(), String> {
        let mut c = Checker { path: Vec::new() };
        value.serialize(&mut c).map_err(|e| e.0)
    }

    struct Checker {
        path: Vec<String>,
    }

    impl Checker {
        fn float(&self, x: f64) -> Result<(), Found> {
            if x.is_finite() {
                Ok(())
            } else {
                let at = if self.path.is_empty() {
                    "the value".to_string()
                } else {
                    self.path.concat()
                };
                Err(Found(format!("{x} at {at}")))
            }
        }
        fn nested<T: Serialize + ?Sized>(&mut self, seg: String, v: &T) -> Result<(), Found> {
            self.path.push(seg);
            let r = v.serialize(&mut *self);
            self.path.pop();
            r
        }
    }

    struct Compound<'a> {
        c: &'a mut Checker,
        index: usize,
    }

    macro_rules! ok {
        ($($name:ident($t:ty)),*) => {
            $(fn $name(self, _v: $t) -> Result<(), Found> { Ok(()) })*
        };
    }

    impl<'a> ser::Serializer for &'a mut Checker {
        type Ok = ();
        type Error = Found;
        type SerializeSeq = Compound<'a>;
        type SerializeTuple = Compound<'a>;
        type SerializeTupleStruct = Compound<'a>;
        type SerializeTupleVariant = Compound<'a>;
        type SerializeMap = Compound<'a>;
        type SerializeStruct = Compound<'a>;
        type SerializeStructVariant = Compound<'a>;

        ok!(
            serialize_bool(bool),
            serialize_i8(i8),
            serialize_i16(i16),
            serialize_i32(i32),
            serialize_i64(i64),
            serialize_u8(u8),
            serialize_u16(u16),
            serialize_u32(u32),
            serialize_u64(u64),
            serialize_char(char),
            serialize_str(&str),
            serialize_bytes(&[u8]),
            serialize_unit_struct(&'static str)
        );

        fn serialize_f32(self, v: f32) -> Result<(), Found> {
            self.float(f64::from(v))
        }
        fn serialize_f64(self, v: f64) -> Result<(), Found> {
            self.float(v)
        }
        fn serialize_none(self) -> Result<(), Found> {
            Ok(())
        }
        fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<(), Found> {
            v.serialize(self)
        }
        fn serialize_unit(self) -> Result<(), Found> {
            Ok(())
        }
        fn serialize_unit_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
        ) -> Result<(), Found> {
            Ok(())
        }
        fn serialize_newtype_struct<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            v: &T,
        ) -> Result<(), Found> {
            v.serialize(self)
        }
        fn serialize_newtype_variant<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            _: u32,
            variant: &'static str,
            v: &T,
        ) -> Result<(), Found> {
            self.nested(format!("::{variant}"), v)
        }
        fn serialize_seq(self, _: Option<usize>) -> Result<Compound<'a>, Found> {
            Ok(Compound { c: self, index: 0 })
        }
        fn serialize_tuple(self, _: usize) -> Result<Compound<'a>, Found> {
            Ok(Compound { c: self, index: 0 })
        }
        fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Found> {
            Ok(Compound { c: self, index: 0 })
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Compound<'a>, Found> {
            Ok(Compound { c: self, index: 0 })
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Compound<'a>, Found> {
            Ok(Compound { c: self, index: 0 })
        }
        fn serialize_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Found> {
            Ok(Compound { c: self, index: 0 })
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Compound<'a>, Found> {
            Ok(Compound { c: self, index: 0 })
        }
    }

    impl Compound<'_> {
        fn element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
            let seg = format!("[{}]", self.index);
            self.index += 1;
            self.c.nested(seg, v)
        }
        fn field<T: Serialize + ?Sized>(&mut self, name: &str, v: &T) -> Result<(), Found> {
            self.c.nested(format!(".{name}"), v)
        }
    }

    impl ser::SerializeSeq for Compound<'_> {
        type Ok = ();
        type Error = Found;
        fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
            self.element(v)
        }
        fn end(self) -> Result<(), Found> {
            Ok(())
        }
    }
    impl ser::SerializeTuple for Compound<'_> {
        type Ok = ();
        type Error = Found;
        fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
            self.element(v)
        }
        fn end(self) -> Result<(), Found> {
            Ok(())
        }
    }
    impl ser::SerializeTupleStruct for Compound<'_> {
        type Ok = ();
        type Error = Found;
        fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
            self.element(v)
        }
        fn end(self) -> Result<(), Found> {
            Ok(())
        }
    }
    impl ser::SerializeTupleVariant for Compound<'_> {
        type Ok = ();
        type Error = Found;
        fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
            self.element(v)
        }
        fn end(self) -> Result<(), Found> {
            Ok(())
        }
    }
    impl ser::SerializeMap for Compound<'_> {
        type Ok = ();
        type Error = Found;
        fn serialize_key<T: Serialize + ?Sized>(&mut self, k: &T) -> Result<(), Found> {
            // Keys are strings or integers in JSON; a float key is checked like a value.
            k.serialize(&mut *self.c)
        }
        fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
            self.element(v)
        }
        fn end(self) -> Result<(), Found> {
            Ok(())
        }
    }
    impl ser::SerializeStruct for Compound<'_> {
        type Ok = ();
        type Error = Found;
        fn serialize_field<T: Serialize + ?Sized>(
            &mut self,
            name: &'static str,
            v: &T,
        ) -> Result<(), Found> {
            self.field(name, v)
        }
        fn end(self) -> Result<(), Found> {
            Ok(())
        }
    }
    impl ser::SerializeStructVariant for Compound<'_> {
        type Ok = ();
        type Error = Found;
        fn serialize_field<T: Serialize + ?Sized>(
            &mut self,
            name: &'static str,
            v: &T,
        ) -> Result<(), Found> {
            self.field(name, v)
        }
        fn end(self) -> Result<(), Found> {
            Ok(())
        }
    }
}
