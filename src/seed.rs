//! The one seed-derivation function.
//!
//! Every random stream in trmeta is `Rng::new(derive(master, coords))`, where `coords` names
//! the job or sub-stream that owns it: `[("stage", "collect"), ("session", 17), ("step", 3)]`.
//!
//! **Stable contract.** `derive` hashes a canonical byte encoding with SHA-256 and takes the
//! first eight bytes of the digest, little-endian:
//!
//! ```text
//! bytes = "trmeta-seed-v1" ‖ u64_le(master) ‖ for each (name, value):
//!           u32_le(len(name)) ‖ name ‖ tag ‖ payload
//!         tag 0x01 (text):    u32_le(len(text)) ‖ utf8 text
//!         tag 0x02 (integer): u64_le(value)
//! seed  = u64_le(sha256(bytes)[0..8])
//! ```
//!
//! Coordinates are *named*, so a new stage, method or coordinate is a new name and leaves every
//! existing stream untouched (there are no enum indices to shift). Nothing here depends on the
//! platform, the thread, std's `DefaultHasher` or any shared RNG. The pinned vectors in the
//! tests below fail if the derivation ever changes.

use sha2::{Digest, Sha256};

/// The value of one coordinate of a job: a name (`"meta"`, `"fixed:0.01"`) or an index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coord<'a> {
    Text(&'a str),
    Int(u64),
}

impl<'a> From<&'a str> for Coord<'a> {
    fn from(s: &'a str) -> Self {
        Coord::Text(s)
    }
}

impl<'a> From<&'a String> for Coord<'a> {
    fn from(s: &'a String) -> Self {
        Coord::Text(s.as_str())
    }
}

impl From<u64> for Coord<'_> {
    fn from(v: u64) -> Self {
        Coord::Int(v)
    }
}

impl From<usize> for Coord<'_> {
    fn from(v: usize) -> Self {
        Coord::Int(v as u64)
    }
}

impl From<u32> for Coord<'_> {
    fn from(v: u32) -> Self {
        Coord::Int(u64::from(v))
    }
}

/// Derives the seed of the stream named by `coords` under the master seed `master`.
///
/// The order of `coords` matters (it is a path, not a set).
pub fn derive(master: u64, coords: &[(&str, Coord<'_>)]) -> u64 {
    let mut h = Sha256::new();
    h.update(b"trmeta-seed-v1");
    h.update(master.to_le_bytes());
    for (name, value) in coords {
        h.update((name.len() as u32).to_le_bytes());
        h.update(name.as_bytes());
        match value {
            Coord::Text(t) => {
                h.update([0x01]);
                h.update((t.len() as u32).to_le_bytes());
                h.update(t.as_bytes());
            }
            Coord::Int(v) => {
                h.update([0x02]);
                h.update(v.to_le_bytes());
            }
        }
    }
    let digest = h.finalize();
    let mut first = [0u8; 8];
    first.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(first)
}

/// The sub-stream `name` of a job or run seed: `derive(base, [("stream", name)])` (a
/// session's task, architecture, policy, rollout or λ stream).
pub fn stream(base: u64, name: &str) -> u64 {
    derive(base, &[("stream", Coord::Text(name))])
}

/// Shorthand for building coordinate lists: `coords![("stage", "test"), ("run", 3usize)]`.
#[macro_export]
macro_rules! coords {
    ($(($name:expr, $value:expr)),* $(,)?) => {
        [$(($name, $crate::seed::Coord::from($value))),*]
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivation_is_pinned() {
        // Pinned on 2026-12-12. If this fails, every stream of every experiment moved:
        // that is a breaking change of all golden results, not a refactor.
        assert_eq!(derive(0, &[]), PINNED[0]);
        assert_eq!(derive(42, &coords![("stage", "collect")]), PINNED[1]);
        assert_eq!(
            derive(
                42,
                &coords![("stage", "test"), ("run", 3u64), ("step", 7u64)]
            ),
            PINNED[2]
        );
        assert_eq!(
            derive(
                u64::MAX,
                &coords![("method", "fixed:0.01"), ("architecture", "mlp(2,32)")]
            ),
            PINNED[3]
        );
    }

    // Cross-checked with an independent Python hashlib implementation of the encoding above.
    const PINNED: [u64; 4] = [
        13762834134907018971,
        738654359804377866,
        3409497908983499208,
        2359179873603972438,
    ];

    #[test]
    fn coordinates_are_named_not_positional() {
        let a = derive(1, &coords![("run", 1u64)]);
        let b = derive(1, &coords![("step", 1u64)]);
        assert_ne!(a, b);
        // Text and integer values never collide.
        assert_ne!(derive(1, &coords![("run", "1")]), a);
        // Order is part of the path.
        assert_ne!(
            derive(1, &coords![("a", 1u64), ("b", 2u64)]),
            derive(1, &coords![("b", 2u64), ("a", 1u64)])
        );
    }

    #[test]
    fn adding_a_coordinate_leaves_existing_streams_alone() {
        // A new method name is a new stream; the old ones are the same function of their coords.
        let meta = derive(7, &coords![("stage", "test"), ("method", "meta")]);
        let _new = derive(7, &coords![("stage", "test"), ("method", "schedule:1x0.9")]);
        assert_eq!(
            meta,
            derive(7, &coords![("stage", "test"), ("method", "meta")])
        );
    }
}
