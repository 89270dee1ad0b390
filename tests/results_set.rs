//! The results directory is written as a set: a full disk while staging leaves the previous
//! set whole, a kill -9 at any moment of `trmeta report` leaves the previous or the new set
//! whole (every file the manifest lists, with its hash), and files that are not trmeta's are
//! carried over.

mod cli_common;

use std::fs;
use std::path::Path;
use std::process::Command;

use cli_common::*;
use trmeta::dirset::{recover, replace_dir};
use trmeta::store::sha256_hex;

fn set(tag: &str, sizes: &[(&str, usize)]) -> Vec<(String, Vec<u8>)> {
    sizes
        .iter()
        .map(|(n, len)| {
            let mut b = format!("{tag} {n}\n").into_bytes();
            b.resize(*len, b'x');
            (n.to_string(), b)
        })
        .collect()
}

#[test]
fn a_new_set_replaces_the_old_and_carries_over_foreign_files() {
    let root = tempfile::tempdir().expect("tempdir");
    let dir = root.path().join("results");
    let old = set("old", &[("a.csv", 10), ("figures/x.svg", 10), ("b.md", 10)]);
    replace_dir(&dir, &old, |_| false).expect("first set");
    fs::write(dir.join("notes.txt"), "mine").expect("a user's file");
    let new = set("new", &[("a.csv", 20), ("figures/y.svg", 20)]);
    replace_dir(&dir, &new, |rel| rel.ends_with(".svg")).expect("second set");
    let t = tree(&dir);
    let names: Vec<&str> = t.keys().map(|s| s.as_str()).collect();
    // b.md and notes.txt are carried over, x.svg dropped as the caller asked.
    assert_eq!(names, ["a.csv", "b.md", "figures/y.svg", "notes.txt"]);
    assert!(t["a.csv"].starts_with(b"new"));
    assert_eq!(t["notes.txt"], b"mine");
    // Nothing is left next to the directory.
    let siblings: Vec<String> = fs::read_dir(root.path())
        .expect("readable")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(siblings, ["results"]);
}

#[test]
fn a_regular_file_where_the_set_goes_is_refused_and_stays_in_place() {
    let root = tempfile::tempdir().expect("tempdir");
    let dir = root.path().join("notes.txt");
    fs::write(&dir, "the user's notes\n").expect("a user's file");
    let err = replace_dir(&dir, &set("new", &[("a.csv", 10)]), |_| false)
        .expect_err("a file is not a results directory");
    assert!(err.to_string().contains("not a directory"), "{err}");
    assert_eq!(fs::read_to_string(&dir).unwrap(), "the user's notes\n");
    let siblings: Vec<String> = fs::read_dir(root.path())
        .expect("readable")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        siblings,
        ["notes.txt"],
        "nothing renamed or staged beside it"
    );
}

#[test]
fn an_interrupted_fallback_swap_is_undone() {
    // Killed between the two renames of the fallback: the directory is missing and the old
    // set sits aside; recovery puts it back.
    let root = tempfile::tempdir().expect("tempdir");
    let dir = root.path().join("results");
    replace_dir(&dir, &set("old", &[("a.csv", 10)]), |_| false).expect("set");
    let aside = root.path().join(".results.old-12345");
    fs::rename(&dir, &aside).expect("rename");
    recover(&dir).expect("recover");
    assert!(tree(&dir)["a.csv"].starts_with(b"old"));
    assert!(!aside.exists());
}

/// Whether the process can mount a tmpfs (root, as in CI).
fn mount_tmpfs(at: &Path, size: &str) -> bool {
    Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
        .arg(at)
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn a_full_disk_while_staging_leaves_the_old_set_whole() {
    let root = tempfile::tempdir().expect("tempdir");
    let mnt = root.path().join("small");
    fs::create_dir(&mnt).expect("mkdir");
    if !mount_tmpfs(&mnt, "256k") {
        eprintln!("skipped: cannot mount a tmpfs here (needs root; CI runs as root)");
        return;
    }
    // Unmounted however the test ends.
    struct Mounted(std::path::PathBuf);
    impl Drop for Mounted {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _mounted = Mounted(mnt.clone());
    let dir = mnt.join("results");
    let old = set("old", &[("a.csv", 60_000), ("b.csv", 60_000)]);
    replace_dir(&dir, &old, |_| false).expect("the old set fits");
    let before = tree(&dir);
    // 200 KB more does not fit next to the old 120 KB on a 256 KiB file system.
    let new = set("new", &[("a.csv", 100_000), ("b.csv", 100_000)]);
    let err = replace_dir(&dir, &new, |_| false).expect_err("the disk is full");
    assert!(err.to_string().contains("space"), "{err}");
    assert_eq!(tree(&dir), before, "the old set is whole");
    let left: Vec<String> = fs::read_dir(&mnt)
        .expect("readable")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["results"], "the staging directory is removed");
}

/// The results directory holds a whole set: every file the manifest lists, with its hash,
/// and no other file.
fn whole_set(dir: &Path) -> Result<String, String> {
    let manifest: serde_json::Value = serde_json::from_str(
        &fs::read_to_string(dir.join("manifest.json")).map_err(|e| format!("manifest: {e}"))?,
    )
    .map_err(|e| format!("manifest: {e}"))?;
    let files = manifest["files"]
        .as_object()
        .ok_or("no files in manifest")?;
    let t = tree(dir);
    for (name, hash) in files {
        let bytes = t.get(name).ok_or(format!("{name} missing"))?;
        if Some(sha256_hex(bytes).as_str()) != hash.as_str() {
            return Err(format!("{name} does not match the manifest"));
        }
    }
    if t.len() != files.len() + 1 {
        return Err(format!("{} files, manifest lists {}", t.len(), files.len()));
    }
    Ok(sha256_hex(&t["summary.md"]))
}

#[test]
fn a_kill_during_the_writes_leaves_the_old_or_the_new_set_whole() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = spec("minigolf");
    let base = ["--profile", "smoke"];
    // A cached run, then reports that differ (the confidence level changes every table) and
    // are killed at spread-out moments.
    ok_in(
        dir.path(),
        &["run", s.as_str(), "--profile", "smoke", "--quiet"],
    );
    let results = smoke_results(dir.path());
    whole_set(&results).expect("the first set is whole");
    // How long one `report` from the warm store takes on this machine, now (about 50 ms on
    // an idle one, several times that on a busy one): the kills are spread from 0 to 1.6
    // times it, so they land before, during and after its writes however fast it runs.
    let started = std::time::Instant::now();
    ok_in(
        dir.path(),
        &[
            "report",
            s.as_str(),
            "--profile",
            "smoke",
            "--results",
            "results/minigolf/smoke",
        ],
    );
    let step = started.elapsed() / 25;
    let (mut killed, mut finished) = (0, 0);
    let mut sets = std::collections::BTreeSet::new();
    for i in 0..40u32 {
        let level = if i % 2 == 0 {
            "test.ci_level=0.8"
        } else {
            "test.ci_level=0.9"
        };
        let mut child = trmeta(dir.path())
            .args(["report", s.as_str(), "--set", level])
            .args(base)
            .args(["--results", "results/minigolf/smoke"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("trmeta starts");
        std::thread::sleep(step * i);
        let _ = child.kill();
        let status = child.wait().expect("wait");
        if status.success() {
            finished += 1;
        } else {
            killed += 1;
        }
        match whole_set(&results) {
            Ok(summary) => {
                sets.insert(summary);
            }
            Err(e) => panic!("after a kill at {:?}: {e}", step * i),
        }
    }
    eprintln!(
        "{killed} of 40 reports killed, {finished} finished; {} distinct sets seen",
        sets.len()
    );
    assert!(finished > 0, "no report finished: the kills proved nothing");
    assert_eq!(sets.len(), 2, "both sets were written and seen whole");
}
