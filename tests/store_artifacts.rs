//! The artifact store: keys, round trips, corruption detection, atomic writes.

use std::fs;

use serde::{Deserialize, Serialize};
use trmeta::json_f64;
use trmeta::store::{write_atomic, Key, Lookup, Store, StoreError};

fn key(s: &str) -> Key {
    Key::of("test", &[s.as_bytes()])
}

#[test]
fn key_is_sha256_of_the_documented_encoding() {
    // Independent recomputation of the encoding in the module doc.
    let mut bytes = Vec::new();
    bytes.extend_from_slice(b"trmeta-store-v1");
    bytes.extend_from_slice(&3u32.to_le_bytes());
    bytes.extend_from_slice(b"9.9");
    bytes.extend_from_slice(&2u32.to_le_bytes());
    bytes.extend_from_slice(b"ns");
    bytes.extend_from_slice(&2u64.to_le_bytes());
    bytes.extend_from_slice(b"ab");
    bytes.extend_from_slice(&0u64.to_le_bytes());
    let expected = trmeta::store::sha256_hex(&bytes);
    let k = Key::of_version("9.9", "ns", &[b"ab", b""]);
    assert_eq!(k.as_str(), expected);
    assert_eq!(k.as_str().len(), 64);
}

#[test]
fn sha256_hex_matches_the_fips_test_vector() {
    // FIPS 180-2 appendix B.1: SHA-256("abc").
    assert_eq!(
        trmeta::store::sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
}

#[test]
fn key_parts_are_length_prefixed_and_versioned() {
    assert_ne!(Key::of("ns", &[b"ab", b"c"]), Key::of("ns", &[b"a", b"bc"]));
    assert_ne!(Key::of("ns", &[b"x"]), Key::of("nt", &[b"x"]));
    assert_ne!(
        Key::of_version("0.1.0", "ns", &[b"x"]),
        Key::of_version("0.1.1", "ns", &[b"x"])
    );
    assert_eq!(
        Key::of("ns", &[b"x"]),
        Key::of_version(env!("CARGO_PKG_VERSION"), "ns", &[b"x"])
    );
}

#[test]
fn key_from_hex_accepts_only_64_lowercase_hex_digits() {
    let k = key("a");
    assert_eq!(Key::from_hex(k.as_str()).unwrap(), k);
    assert!(matches!(
        Key::from_hex("abc"),
        Err(StoreError::InvalidKey(_))
    ));
    assert!(Key::from_hex(&k.as_str().to_uppercase()).is_err());
    assert!(Key::from_hex(&"g".repeat(64)).is_err());
}

#[test]
fn put_then_get_returns_the_same_bytes_in_a_sharded_layout() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("runs")).unwrap();
    let k = key("job-1");
    assert_eq!(store.get(&k).unwrap(), None);
    assert_eq!(store.lookup(&k).unwrap(), Lookup::Missing);
    store.put(&k, b"payload bytes").unwrap();
    assert_eq!(
        store.get(&k).unwrap().as_deref(),
        Some(&b"payload bytes"[..])
    );
    let path = store.path_of(&k);
    assert_eq!(
        path,
        dir.path()
            .join("runs")
            .join(&k.as_str()[..2])
            .join(k.as_str())
    );
    assert!(path.is_file());
    // Overwrite replaces.
    store.put(&k, b"").unwrap();
    assert_eq!(store.get(&k).unwrap(), Some(Vec::new()));
    assert!(store.take_corruptions().is_empty());
    // No temporary files are left behind.
    let names: Vec<_> = fs::read_dir(path.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1);
}

#[test]
fn flipped_byte_is_corrupt_reported_and_treated_as_missing() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let k = key("job");
    store.put(&k, b"some artifact payload").unwrap();
    let path = store.path_of(&k);
    let mut bytes = fs::read(&path).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x01;
    fs::write(&path, &bytes).unwrap();

    match store.lookup(&k).unwrap() {
        Lookup::Corrupt(c) => {
            assert_eq!(c.key, k);
            assert!(c.reason.contains("checksum"), "{}", c.reason);
        }
        other => panic!("expected corrupt, got {other:?}"),
    }
    assert_eq!(store.get(&k).unwrap(), None);
    let log = store.take_corruptions();
    assert_eq!(log.len(), 2);
    assert!(log[0].to_string().contains("recomputed"));
    assert!(store.take_corruptions().is_empty());
    // Recompute and put repairs it.
    store.put(&k, b"some artifact payload").unwrap();
    assert_eq!(
        store.get(&k).unwrap().as_deref(),
        Some(&b"some artifact payload"[..])
    );
}

#[test]
fn truncated_and_extended_and_foreign_files_are_corrupt() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let k = key("t");
    store.put(&k, b"0123456789").unwrap();
    let path = store.path_of(&k);
    let good = fs::read(&path).unwrap();

    for (name, bytes) in [
        ("truncated payload", good[..good.len() - 3].to_vec()),
        ("truncated header", good[..10].to_vec()),
        ("empty", Vec::new()),
        ("appended", [good.clone(), b"xx".to_vec()].concat()),
        (
            "foreign",
            b"hello world, not an artifact at all, long enough".to_vec(),
        ),
    ] {
        fs::write(&path, &bytes).unwrap();
        assert!(
            matches!(store.lookup(&k).unwrap(), Lookup::Corrupt(_)),
            "{name} should be corrupt"
        );
    }
    // A valid artifact of another key copied under this name is caught too.
    let other = key("other");
    store.put(&other, b"0123456789").unwrap();
    fs::copy(store.path_of(&other), &path).unwrap();
    assert!(matches!(store.lookup(&k).unwrap(), Lookup::Corrupt(_)));
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct Artifact {
    name: String,
    values: Vec<f64>,
    #[serde(with = "json_f64")]
    maybe_nan: f64,
    #[serde(with = "json_f64::vec")]
    returns: Vec<f64>,
}

#[test]
fn json_round_trip_keeps_every_bit_including_nonfinite_via_json_f64() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let values = vec![
        0.1,
        -0.0,
        1.0 / 3.0,
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        -1.2345678901234567e-300,
        std::f64::consts::PI,
    ];
    let a = Artifact {
        name: "x".into(),
        values: values.clone(),
        maybe_nan: f64::NAN,
        returns: vec![f64::INFINITY, f64::NEG_INFINITY, 2.5, -0.0],
    };
    let k = key("json");
    store.put_json(&k, &a).unwrap();
    let b: Artifact = store.get_json(&k).unwrap().unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&b.values), bits(&values));
    assert!(b.maybe_nan.is_nan());
    assert_eq!(bits(&b.returns), bits(&a.returns));
}

#[test]
fn json_that_does_not_decode_is_corrupt_not_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let k = key("j");
    store.put(&k, b"{\"unexpected\": true}").unwrap();
    assert!(matches!(
        store.lookup_json::<Artifact>(&k).unwrap(),
        Lookup::Corrupt(_)
    ));
    assert_eq!(store.get_json::<Artifact>(&k).unwrap(), None);
    assert_eq!(store.get_json::<Artifact>(&key("absent")).unwrap(), None);
}

#[test]
fn write_atomic_creates_parents_and_replaces() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("results/spec/smoke/curves.csv");
    write_atomic(&path, b"a,b\n").unwrap();
    write_atomic(&path, b"a,b\n1,2\n").unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"a,b\n1,2\n");
    let entries = fs::read_dir(path.parent().unwrap()).unwrap().count();
    assert_eq!(entries, 1, "no temporary file left behind");
}

#[test]
fn unwritable_destination_is_an_error_naming_the_path_and_keeps_earlier_artifacts() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("runs")).unwrap();
    let k = key("earlier");
    store.put(&k, b"earlier").unwrap();

    // A regular file where a directory must be: fails even for root, unlike permissions.
    let blocker = dir.path().join("blocker");
    fs::write(&blocker, b"").unwrap();
    let err = write_atomic(&blocker.join("sub/out.csv"), b"x").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("blocker"), "{msg}");

    // The same inside the store: the shard directory of a new key is blocked by a file.
    let k2 = key("later");
    let shard = store.path_of(&k2).parent().unwrap().to_path_buf();
    if !shard.exists() {
        fs::write(&shard, b"").unwrap();
        let err = store.put(&k2, b"later").unwrap_err();
        assert!(err.to_string().contains(&k2.as_str()[..2]), "{err}");
        let io: std::io::Error = err.into();
        assert!(io.to_string().contains("cannot"));
    }
    assert_eq!(store.get(&k).unwrap().as_deref(), Some(&b"earlier"[..]));

    let err = Store::open(&blocker).unwrap_err();
    assert!(err.to_string().contains("blocker"), "{err}");
}

#[test]
fn store_is_shareable_across_threads() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    std::thread::scope(|s| {
        for t in 0..4u8 {
            let store = &store;
            s.spawn(move || {
                for i in 0..20u8 {
                    let k = Key::of("thr", &[&[t, i]]);
                    store.put(&k, &[t, i, 7]).unwrap();
                    assert_eq!(store.get(&k).unwrap(), Some(vec![t, i, 7]));
                }
            });
        }
    });
}

#[derive(Debug, Serialize, Deserialize)]
struct Plain {
    x: f64,
}

#[test]
fn put_json_refuses_a_plain_nan_field_instead_of_writing_an_unreadable_artifact() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let k = key("nan");
    let err = store.put_json(&k, &Plain { x: f64::NAN }).unwrap_err();
    assert!(matches!(err, StoreError::Encode { .. }));
    assert!(err.to_string().contains("json_f64"), "{err}");
    assert_eq!(
        store.lookup(&k).unwrap(),
        Lookup::Missing,
        "nothing written"
    );
    store.put_json(&k, &Plain { x: -0.0 }).unwrap();
    let back: Plain = store.get_json(&k).unwrap().unwrap();
    assert_eq!(back.x.to_bits(), (-0.0f64).to_bits());
}

#[derive(Debug, Serialize, Deserialize)]
struct Nested {
    name: String,
    sessions: Vec<Plain>,
    tagged: Option<(u32, f64)>,
}

#[test]
fn put_json_names_where_a_nested_nonfinite_float_is() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let v = Nested {
        name: "n".into(),
        sessions: vec![
            Plain { x: 1.0 },
            Plain {
                x: f64::NEG_INFINITY,
            },
        ],
        tagged: None,
    };
    let err = store.put_json(&key("nested"), &v).unwrap_err().to_string();
    assert!(err.contains("-inf at .sessions[1].x"), "{err}");
    let v = Nested {
        name: "n".into(),
        sessions: vec![],
        tagged: Some((3, f64::NAN)),
    };
    let err = store.put_json(&key("nested"), &v).unwrap_err().to_string();
    assert!(err.contains("NaN at .tagged[1]"), "{err}");
}

#[test]
fn key_serializes_as_its_hex_string_and_validates_on_read() {
    let k = key("serde");
    let json = serde_json::to_string(&k).unwrap();
    assert_eq!(json, format!("\"{k}\""));
    assert_eq!(serde_json::from_str::<Key>(&json).unwrap(), k);
    assert!(serde_json::from_str::<Key>("\"nothex\"").is_err());
}

#[test]
fn an_entry_that_is_not_a_regular_file_is_corrupt_and_replaced_by_the_next_put() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    // A directory where the artifact should be.
    let k = key("dir");
    fs::create_dir_all(store.path_of(&k).join("inside")).unwrap();
    match store.lookup(&k).unwrap() {
        Lookup::Corrupt(c) => assert!(c.to_string().contains("a directory"), "{c}"),
        other => panic!("{other:?}"),
    }
    store.put(&k, b"fresh").unwrap();
    assert_eq!(store.get(&k).unwrap().as_deref(), Some(&b"fresh"[..]));
    // A FIFO: reported, never opened (opening one would block).
    #[cfg(unix)]
    {
        let k = key("fifo");
        let p = store.path_of(&k);
        fs::create_dir_all(p.parent().unwrap()).unwrap();
        let made = std::process::Command::new("mkfifo").arg(&p).status();
        if made.is_ok_and(|s| s.success()) {
            match store.lookup(&k).unwrap() {
                Lookup::Corrupt(c) => assert!(c.to_string().contains("special file"), "{c}"),
                other => panic!("{other:?}"),
            }
            store.put(&k, b"after fifo").unwrap();
            assert_eq!(store.get(&k).unwrap().as_deref(), Some(&b"after fifo"[..]));
        }
    }
}

#[test]
fn a_file_longer_than_its_header_says_is_corrupt_without_being_read_whole() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let k = key("long");
    store.put(&k, b"payload").unwrap();
    // Append 8 MiB: the read stops one byte past the recorded length.
    let p = store.path_of(&k);
    let mut bytes = fs::read(&p).unwrap();
    bytes.extend(std::iter::repeat_n(0u8, 8 << 20));
    fs::write(&p, &bytes).unwrap();
    match store.lookup(&k).unwrap() {
        Lookup::Corrupt(c) => assert!(c.to_string().contains("appended"), "{c}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn stale_temporary_files_are_removed_when_the_store_opens_and_fresh_ones_kept() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let k = key("x");
    store.put(&k, b"x").unwrap();
    let shard = store.path_of(&k).parent().unwrap().to_path_buf();
    let stale = shard.join(".tmp-killed");
    let fresh = shard.join(".tmp-live");
    fs::write(&stale, b"half").unwrap();
    fs::write(&fresh, b"half").unwrap();
    let old = std::time::SystemTime::now() - trmeta::store::STALE_AFTER * 2;
    fs::File::options()
        .write(true)
        .open(&stale)
        .unwrap()
        .set_modified(old)
        .unwrap();
    drop(store);
    let store = Store::open(dir.path()).unwrap();
    assert!(
        !stale.exists(),
        "a killed writer's temporary file is cleaned"
    );
    assert!(fresh.exists(), "a live writer's is not");
    assert_eq!(store.get(&k).unwrap().as_deref(), Some(&b"x"[..]));
}
