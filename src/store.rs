//! Content-addressed artifacts under a root directory (`runs/`): keys, atomic writes,
//! checksums, and the atomic writer used for result files.
//!
//! The store owns the bytes on disk and nothing else: it knows no specs, stages or jobs. The
//! engine names each job's artifact by a [`Key`] that hashes everything the artifact depends
//! on, asks [`Store::lookup`] (or [`Store::get`]) before computing, and [`Store::put`]s after.
//!
//! **Key encoding** (stable; changing it invalidates every cache, nothing worse):
//!
//! ```text
//! bytes = "trmeta-store-v1" ‖ u32_le(len(version)) ‖ version
//!         ‖ u32_le(len(namespace)) ‖ namespace
//!         ‖ for each part: u64_le(len(part)) ‖ part
//! key   = lowercase hex of sha256(bytes)                      (64 characters)
//! ```
//!
//! `version` is trmeta's `CARGO_PKG_VERSION`, so a new release never trusts an old artifact.
//! Parts are length-prefixed, so `["ab", "c"]` and `["a", "bc"]` are different keys.
//!
//! **Artifact file format**, at `<root>/<key[0..2]>/<key>`:
//!
//! ```text
//! "trmeta-artifact-v1\n" (19 bytes) ‖ u64_le(len(payload)) ‖ sha256(key ‖ payload) (32 bytes)
//! ‖ payload
//! ```
//!
//! The checksum covers the key too, so a file copied under the wrong name is caught. A file
//! that is truncated, has extra bytes, a wrong magic or a wrong checksum is *corrupt*: it is
//! reported (as [`Lookup::Corrupt`] and in [`Store::take_corruptions`]) and treated as missing,
//! so the caller recomputes and [`Store::put`] replaces it. It is never trusted.
//!
//! **Writes are atomic**: the bytes go to a temporary file in the destination directory,
//! are fsynced, and the file is renamed into place (then the directory is fsynced). A killed
//! process or a full disk leaves either the old file or the new one, never a torn one, and the
//! temporary file is removed on failure.
//!
//! **JSON and non-finite floats**: [`Store::put_json`] uses `serde_json` (with
//! `float_roundtrip`, so finite `f64` values, `-0.0` included, come back with the same bits).
//! JSON has no NaN or infinity and `serde_json` silently writes them as `null`, which then
//! fails to decode. Fields that may hold a non-finite value must use [`json_f64`]
//! (`#[serde(with = "trmeta::store::json_f64")]`, or `json_f64::vec` for `Vec<f64>`), which
//! writes them as the strings `"NaN"`, `"inf"`, `"-inf"`. An artifact whose checksum is valid
//! but whose JSON does not decode as the requested type is reported as corrupt and recomputed.

use std::fmt;
use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Magic prefix of every artifact file; the trailing version lets the format evolve.
const MAGIC: &[u8; 19] = b"trmeta-artifact-v1\n";
/// Bytes before the payload: magic, payload length, checksum.
const HEADER_LEN: usize = MAGIC.len() + 8 + 32;

/// Errors of the store: every I/O failure names the path and the operation.
#[derive(Debug)]
pub enum StoreError {
    /// An I/O operation on `path` failed (unwritable directory, disk full, ...).
    Io {
        op: &'static str,
        path: PathBuf,
        source: io::Error,
    },
    /// A string that is not 64 lowercase hexadecimal characters was used as a key.
    InvalidKey(String),
    /// A value could not be serialized to JSON.
    Encode { key: String, message: String },
}

impl fmt::Display for StoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StoreError::Io { op, path, source } => {
                write!(f, "cannot {op} {}: {source}", path.display())
            }
            StoreError::InvalidKey(k) => {
                write!(
                    f,
                    "invalid store key {k:?}: expected 64 lowercase hex digits"
                )
            }
            StoreError::Encode { key, message } => {
                write!(f, "cannot encode artifact {key} as JSON: {message}")
            }
        }
    }
}

impl std::error::Error for StoreError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            StoreError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

impl From<StoreError> for io::Error {
    fn from(e: StoreError) -> io::Error {
        match e {
            StoreError::Io { op, path, source } => io::Error::new(
                source.kind(),
                format!("cannot {op} {}: {source}", path.display()),
            ),
            other => io::Error::other(other.to_string()),
        }
    }
}

fn io_err<'a>(op: &'static str, path: &'a Path) -> impl FnOnce(io::Error) -> StoreError + 'a {
    move |source| StoreError::Io {
        op,
        path: path.to_path_buf(),
        source,
    }
}

/// The address of one artifact: the lowercase hex SHA-256 of its canonical description.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Key(String);

impl Key {
    /// The key of `parts` in `namespace` under this trmeta version (encoding in the module doc).
    pub fn of(namespace: &str, parts: &[&[u8]]) -> Key {
        Key::of_version(env!("CARGO_PKG_VERSION"), namespace, parts)
    }

    /// As [`Key::of`] with an explicit version string; for tests and cache-invalidation checks.
    pub fn of_version(version: &str, namespace: &str, parts: &[&[u8]]) -> Key {
        let mut h = Sha256::new();
        h.update(b"trmeta-store-v1");
        h.update((version.len() as u32).to_le_bytes());
        h.update(version.as_bytes());
        h.update((namespace.len() as u32).to_le_bytes());
        h.update(namespace.as_bytes());
        for part in parts {
            h.update((part.len() as u64).to_le_bytes());
            h.update(part);
        }
        Key(hex(&h.finalize()))
    }

    /// The key of a serializable description: its `serde_json` bytes are the one part.
    ///
    /// Canonical as long as the value serializes deterministically (structs in field order,
    /// `BTreeMap`s, never `HashMap`s).
    pub fn of_json<T: Serialize + ?Sized>(namespace: &str, value: &T) -> Result<Key, StoreError> {
        let bytes = serde_json::to_vec(value).map_err(|e| StoreError::Encode {
            key: format!("<key of namespace {namespace}>"),
            message: e.to_string(),
        })?;
        Ok(Key::of(namespace, &[&bytes]))
    }

    /// Parses a key written by [`Key::as_str`] (64 lowercase hex digits).
    pub fn from_hex(s: &str) -> Result<Key, StoreError> {
        if s.len() == 64
            && s.bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
        {
            Ok(Key(s.to_string()))
        } else {
            Err(StoreError::InvalidKey(s.to_string()))
        }
    }

    /// The 64 hex digits.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl Serialize for Key {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.0)
    }
}

impl<'de> Deserialize<'de> for Key {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Key, D::Error> {
        let s = String::deserialize(d)?;
        Key::from_hex(&s).map_err(serde::de::Error::custom)
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Lowercase hex of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        s.push(DIGITS[usize::from(b >> 4)] as char);
        s.push(DIGITS[usize::from(b & 0x0f)] as char);
    }
    s
}

/// SHA-256 of `bytes` as lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// An artifact that failed verification and was treated as missing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Corruption {
    pub key: Key,
    pub path: PathBuf,
    /// What was wrong: "truncated header", "checksum mismatch", "does not decode: ...".
    pub reason: String,
}

impl fmt::Display for Corruption {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "corrupt artifact {} ({}): {}; it will be recomputed",
            self.key,
            self.path.display(),
            self.reason
        )
    }
}

/// The outcome of looking an artifact up.
#[derive(Clone, Debug, PartialEq)]
pub enum Lookup<T> {
    /// Present and verified.
    Hit(T),
    /// No file under this key.
    Missing,
    /// A file exists but failed verification; the caller must recompute.
    Corrupt(Corruption),
}

impl<T> Lookup<T> {
    /// The value of a hit; `None` for missing and corrupt alike.
    pub fn hit(self) -> Option<T> {
        match self {
            Lookup::Hit(v) => Some(v),
            _ => None,
        }
    }
}

/// A content-addressed artifact store rooted at one directory. Safe to share across threads.
#[derive(Debug)]
pub struct Store {
    root: PathBuf,
    corruptions: Mutex<Vec<Corruption>>,
}

impl Store {
    /// Opens (creating if needed) the store at `root`.
    pub fn open(root: &Path) -> Result<Store, StoreError> {
        fs::create_dir_all(root).map_err(io_err("create store directory", root))?;
        let meta = fs::metadata(root).map_err(io_err("read store directory", root))?;
        if !meta.is_dir() {
            return Err(StoreError::Io {
                op: "open store directory",
                path: root.to_path_buf(),
                source: io::Error::other("not a directory"),
            });
        }
        Ok(Store {
            root: root.to_path_buf(),
            corruptions: Mutex::new(Vec::new()),
        })
    }

    /// The directory the store lives in.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Where the artifact of `key` lives: `<root>/<first two hex digits>/<key>`.
    pub fn path_of(&self, key: &Key) -> PathBuf {
        self.root.join(&key.0[..2]).join(&key.0)
    }

    /// Stores `payload` under `key`, atomically replacing any previous (e.g. corrupt) file.
    pub fn put(&self, key: &Key, payload: &[u8]) -> Result<(), StoreError> {
        let mut file = Vec::with_capacity(HEADER_LEN + payload.len());
        file.extend_from_slice(MAGIC);
        file.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        file.extend_from_slice(&checksum(key, payload));
        file.extend_from_slice(payload);
        write_atomic(&self.path_of(key), &file)
    }

    /// Looks `key` up and verifies it. I/O errors other than "not found" are errors; a file
    /// that fails verification is [`Lookup::Corrupt`] and is also logged for
    /// [`Store::take_corruptions`].
    pub fn lookup(&self, key: &Key) -> Result<Lookup<Vec<u8>>, StoreError> {
        let path = self.path_of(key);
        let mut bytes = Vec::new();
        match fs::File::open(&path) {
            Ok(mut f) => {
                f.read_to_end(&mut bytes)
                    .map_err(io_err("read artifact", &path))?;
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Lookup::Missing),
            Err(e) => return Err(io_err("open artifact", &path)(e)),
        }
        match verify(key, &bytes) {
            Ok(()) => {
                bytes.drain(..HEADER_LEN);
                Ok(Lookup::Hit(bytes))
            }
            Err(reason) => Ok(Lookup::Corrupt(self.record(key, path, reason))),
        }
    }

    /// The verified payload of `key`, or `None` when it is missing or corrupt (corruptions are
    /// logged for [`Store::take_corruptions`]).
    pub fn get(&self, key: &Key) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(self.lookup(key)?.hit())
    }

    /// Whether a verified artifact exists under `key` (reads and checks it).
    pub fn contains(&self, key: &Key) -> Result<bool, StoreError> {
        Ok(matches!(self.lookup(key)?, Lookup::Hit(_)))
    }

    /// Stores `value` as JSON.
    ///
    /// A NaN or infinite `f64` anywhere in `value` outside a [`json_f64`] field is an
    /// [`StoreError::Encode`] naming where it is (`NaN at .returns[3]`): `serde_json` would
    /// write it as `null` and the artifact could never be read back.
    pub fn put_json<T: Serialize + ?Sized>(&self, key: &Key, value: &T) -> Result<(), StoreError> {
        if let Err(at) = finite::check(value) {
            return Err(StoreError::Encode {
                key: key.to_string(),
                message: format!(
                    "non-finite float {at}; JSON cannot hold it: encode the field with \
                     trmeta::store::json_f64"
                ),
            });
        }
        let bytes = serde_json::to_vec(value).map_err(|e| StoreError::Encode {
            key: key.to_string(),
            message: e.to_string(),
        })?;
        self.put(key, &bytes)
    }

    /// Looks up a JSON artifact; one that does not decode as `T` is corrupt.
    pub fn lookup_json<T: DeserializeOwned>(&self, key: &Key) -> Result<Lookup<T>, StoreError> {
        Ok(match self.lookup(key)? {
            Lookup::Hit(bytes) => match serde_json::from_slice::<T>(&bytes) {
                Ok(v) => Lookup::Hit(v),
                Err(e) => Lookup::Corrupt(self.record(
                    key,
                    self.path_of(key),
                    format!("does not decode as {}: {e}", std::any::type_name::<T>()),
                )),
            },
            Lookup::Missing => Lookup::Missing,
            Lookup::Corrupt(c) => Lookup::Corrupt(c),
        })
    }

    /// The decoded JSON artifact of `key`, or `None` when missing, corrupt or undecodable.
    pub fn get_json<T: DeserializeOwned>(&self, key: &Key) -> Result<Option<T>, StoreError> {
        Ok(self.lookup_json(key)?.hit())
    }

    /// Deletes the artifact of `key` if present.
    pub fn remove(&self, key: &Key) -> Result<(), StoreError> {
        let path = self.path_of(key);
        match fs::remove_file(&path) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(io_err("remove artifact", &path)(e)),
        }
    }

    /// Drains the log of corrupt artifacts met since the last call, in the order met.
    /// (With parallel lookups that order is the threads'; sort by key to report
    /// deterministically.)
    pub fn take_corruptions(&self) -> Vec<Corruption> {
        match self.corruptions.lock() {
            Ok(mut v) => std::mem::take(&mut *v),
            Err(poisoned) => std::mem::take(&mut *poisoned.into_inner()),
        }
    }

    fn record(&self, key: &Key, path: PathBuf, reason: String) -> Corruption {
        let c = Corruption {
            key: key.clone(),
            path,
            reason,
        };
        match self.corruptions.lock() {
            Ok(mut v) => v.push(c.clone()),
            Err(poisoned) => poisoned.into_inner().push(c.clone()),
        }
        c
    }
}

fn checksum(key: &Key, payload: &[u8]) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(key.0.as_bytes());
    h.update(payload);
    h.finalize().into()
}

/// Checks magic, length and checksum of an artifact file's bytes.
fn verify(key: &Key, bytes: &[u8]) -> Result<(), String> {
    if bytes.len() < HEADER_LEN {
        return Err(format!(
            "truncated header ({} bytes, expected at least {HEADER_LEN})",
            bytes.len()
        ));
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err("not a trmeta artifact (wrong magic)".to_string());
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[MAGIC.len()..MAGIC.len() + 8]);
    let expected_len = u64::from_le_bytes(len);
    let payload = &bytes[HEADER_LEN..];
    if payload.len() as u64 != expected_len {
        return Err(format!(
            "payload is {} bytes, header says {expected_len} (truncated or appended)",
            payload.len()
        ));
    }
    if bytes[MAGIC.len() + 8..HEADER_LEN] != checksum(key, payload) {
        return Err("checksum mismatch".to_string());
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically, creating parent directories: temporary file in the
/// same directory, fsync, rename into place, fsync of the directory. On any failure the
/// previous content of `path` (if any) is intact and the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    fs::create_dir_all(parent).map_err(io_err("create directory", parent))?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(".tmp-");
    // tempfile creates 0600 files; results and artifacts are ordinary files (0644 minus the
    // umask, which the kernel applies at creation).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(fs::Permissions::from_mode(0o644));
    }
    let mut tmp = builder
        .tempfile_in(parent)
        .map_err(io_err("create a temporary file in", parent))?;
    tmp.write_all(bytes).map_err(io_err("write", path))?;
    tmp.as_file().sync_all().map_err(io_err("sync", path))?;
    tmp.persist(path)
        .map_err(|e| io_err("rename temporary file onto", path)(e.error))?;
    // Durability of the rename itself; not all platforms can open a directory, so best effort.
    if let Ok(dir) = fs::File::open(parent) {
        let _ = dir.sync_all();
    }
    Ok(())
}

/// Serde helpers for `f64` fields that may be non-finite: finite values are JSON numbers
/// (exact with `float_roundtrip`); NaN, +∞ and −∞ are the strings `"NaN"`, `"inf"`, `"-inf"`.
///
/// `#[serde(with = "trmeta::store::json_f64")]` on an `f64`, `json_f64::vec` on a `Vec<f64>`,
/// `json_f64::vec2` on a `Vec<Vec<f64>>`, or wrap values in [`json_f64::F64`].
pub mod json_f64 {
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
}

/// Finds a non-finite `f64`/`f32` anywhere in a serializable value, which `serde_json` would
/// silently write as `null`: a walk with a serializer that writes nothing.
mod finite {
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
