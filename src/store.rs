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
//! **Writes are atomic**: the bytes go to a temporary file in the destination directory and
//! the file is renamed into place. A killed process or a full disk leaves either the old file
//! or the new one, never a torn one, and the temporary file is removed on failure. Artifacts
//! are not fsynced ([`Durability::Verified`]): only a crash of the whole machine can leave one
//! torn, and its length and checksum then make it corrupt, so it is recomputed. The two fsyncs
//! of each of the two files a job writes (artifact and index entry) cost 13 of the 76 s wall
//! of Minigolf's paper run (3,420 validation jobs of ~35 ms). Result tables and golden files,
//! which nothing verifies, are fsynced ([`write_atomic`]).
//!
//! **JSON and non-finite floats**: [`Store::put_json`] uses `serde_json` (with
//! `float_roundtrip`, so finite `f64` values, `-0.0` included, come back with the same bits).
//! JSON has no NaN or infinity and `serde_json` silently writes them as `null`, which then
//! fails to decode. Fields that may hold a non-finite value must use the [`json_f64`] room's
//! encoding (`#[serde(with = "trmeta::json_f64")]`, or `json_f64::vec` for `Vec<f64>`), which
//! writes them as the strings `"NaN"`, `"inf"`, `"-inf"`; `put_json` refuses any other
//! non-finite float. An artifact whose checksum is valid but whose JSON does not decode as the
//! requested type is reported as corrupt and recomputed.

use std::fmt;
use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::json_f64;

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
        remove_stale_temporaries(root);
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
        let path = self.path_of(key);
        // Whatever is not a regular file there (a directory, a special file) was reported
        // corrupt by `lookup`: clear it so the rename can land.
        if let Ok(meta) = fs::symlink_metadata(&path) {
            if meta.is_dir() {
                fs::remove_dir_all(&path).map_err(io_err("remove", &path))?;
            } else if !meta.file_type().is_file() {
                fs::remove_file(&path).map_err(io_err("remove", &path))?;
            }
        }
        let mut file = Vec::with_capacity(HEADER_LEN + payload.len());
        file.extend_from_slice(MAGIC);
        file.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        file.extend_from_slice(&checksum(key, payload));
        file.extend_from_slice(payload);
        write_atomic_with(&self.path_of(key), &file, Durability::Verified)
    }

    /// Looks `key` up and verifies it. I/O errors other than "not found" are errors; a file
    /// that fails verification is [`Lookup::Corrupt`] and is also logged for
    /// [`Store::take_corruptions`].
    pub fn lookup(&self, key: &Key) -> Result<Lookup<Vec<u8>>, StoreError> {
        let path = self.path_of(key);
        // Inspect before opening: a FIFO would block, a directory cannot be read.
        let meta = match fs::symlink_metadata(&path) {
            Ok(m) => m,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Lookup::Missing),
            Err(e) => return Err(io_err("inspect artifact", &path)(e)),
        };
        if !meta.file_type().is_file() {
            let what = if meta.is_dir() {
                "a directory"
            } else if meta.file_type().is_symlink() {
                "a symbolic link"
            } else {
                "a special file"
            };
            let reason = format!("not a regular file ({what})");
            return Ok(Lookup::Corrupt(self.record(key, path, reason)));
        }
        let mut bytes = Vec::new();
        match fs::File::open(&path) {
            Ok(f) => {
                // Read the header, then at most the length it records (plus one byte, to see
                // an appended tail): a huge or growing file is never read whole.
                let mut f = f.take(HEADER_LEN as u64);
                f.read_to_end(&mut bytes)
                    .map_err(io_err("read artifact", &path))?;
                if let Some(declared) = declared_len(&bytes) {
                    let mut f = f.into_inner().take(declared.saturating_add(1));
                    f.read_to_end(&mut bytes)
                        .map_err(io_err("read artifact", &path))?;
                }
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
        if let Err(at) = json_f64::finite::check(value) {
            return Err(StoreError::Encode {
                key: key.to_string(),
                message: format!(
                    "non-finite float {at}; JSON cannot hold it: encode the field with \
                     trmeta::json_f64"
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

/// The payload length a complete header records, if `bytes` starts with one.
fn declared_len(bytes: &[u8]) -> Option<u64> {
    if bytes.len() < HEADER_LEN || &bytes[..MAGIC.len()] != MAGIC {
        return None;
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[MAGIC.len()..MAGIC.len() + 8]);
    Some(u64::from_le_bytes(len))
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

/// A temporary or staging entry this old belongs to no live writer (an artifact is written in
/// milliseconds, a whole results set is staged in well under a minute).
pub const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(600);

/// Removes the `.tmp-*` files a killed writer left in the store's shard directories, once they
/// are older than [`STALE_AFTER`] (a live writer's are milliseconds old, so
/// concurrent runs on one store are safe). Best effort: what cannot be read or removed stays.
fn remove_stale_temporaries(root: &Path) {
    let Ok(shards) = fs::read_dir(root) else {
        return;
    };
    for shard in shards.flatten() {
        let Ok(entries) = fs::read_dir(shard.path()) else {
            continue;
        };
        for e in entries.flatten() {
            let stale = e.file_name().to_string_lossy().starts_with(".tmp-")
                && e.metadata()
                    .and_then(|m| m.modified())
                    .ok()
                    .and_then(|t| std::time::SystemTime::now().duration_since(t).ok())
                    .is_some_and(|age| age >= STALE_AFTER);
            if stale {
                let _ = fs::remove_file(e.path());
            }
        }
    }
}

/// How a write reaches the disk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    /// Fsync the file before the rename and the directory after it: for files nothing else
    /// verifies (result tables, golden files, scripts).
    Synced,
    /// No fsync: for store artifacts, whose length and checksum catch a torn file after a
    /// machine crash (it is then recomputed).
    Verified,
}

/// Writes `bytes` to `path` atomically and durably ([`Durability::Synced`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    write_atomic_with(path, bytes, Durability::Synced)
}

/// Writes `bytes` to `path` atomically, creating parent directories: temporary file in the
/// same directory, rename into place (with fsyncs as `durability` says). On any failure the
/// previous content of `path` (if any) is intact and the temporary file is removed.
pub fn write_atomic_with(
    path: &Path,
    bytes: &[u8],
    durability: Durability,
) -> Result<(), StoreError> {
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
    let synced = durability == Durability::Synced;
    if synced {
        tmp.as_file().sync_all().map_err(io_err("sync", path))?;
    }
    tmp.persist(path)
        .map_err(|e| io_err("rename temporary file onto", path)(e.error))?;
    // Durability of the rename itself; not all platforms can open a directory, so best effort.
    if synced {
        if let Ok(dir) = fs::File::open(parent) {
            let _ = dir.sync_all();
        }
    }
    Ok(())
}
