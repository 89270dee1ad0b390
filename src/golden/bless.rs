//! Blessing a run into `golden/`, the digests golden keeps instead of large files, and the
//! golden view of a results directory (what golden keeps of it).

use std::fs;
use std::io;
use std::path::Path;

use super::compare::{compare_dirs, list_files, read, with_path};
use crate::store::write_atomic;

/// Makes `golden` hold exactly the run's files: copies each file (all of `actual`'s, or
/// `files`) atomically, removes golden files not among them that are `owned` (names bless
/// writes; any other file stays where it is), and returns the diff of what
/// changed (as [`Comparison::render`](super::Comparison::render)) or `"unchanged"`. Nothing is written when a file to
/// bless is missing from the run.
pub fn bless(
    golden: &Path,
    actual: &Path,
    files: Option<&[&str]>,
    owned: impl Fn(&str) -> bool,
) -> io::Result<String> {
    let set: Vec<String> = match files {
        Some(list) => {
            let mut v: Vec<String> = list.iter().map(|s| s.to_string()).collect();
            v.sort();
            v.dedup();
            v
        }
        None => list_files(actual)?,
    };
    for f in &set {
        let p = actual.join(f);
        if !p.is_file() {
            return Err(io::Error::new(
                io::ErrorKind::NotFound,
                format!("cannot bless {f}: the run did not produce {}", p.display()),
            ));
        }
    }
    let comparison = compare_dirs(
        golden,
        actual,
        Some(&set.iter().map(String::as_str).collect::<Vec<_>>()),
        None,
    )?;
    for f in &set {
        let bytes = read(&actual.join(f))?;
        let dst = golden.join(f);
        if fs::read(&dst).ok().as_deref() != Some(bytes.as_slice()) {
            write_atomic(&dst, &bytes)?;
        }
    }
    for f in list_files(golden)? {
        if !set.contains(&f) && owned(&f) {
            let p = golden.join(&f);
            fs::remove_file(&p).map_err(|e| with_path(e, "remove stale golden file", &p))?;
        }
    }
    Ok(if comparison.is_match() {
        "unchanged".to_string()
    } else {
        comparison.render()
    })
}

/// SHA-256 of a file's bytes as lowercase hex (golden keeps the digest of `dataset.csv`
/// rather than the dataset).
pub fn digest_file(path: &Path) -> io::Result<String> {
    Ok(crate::store::sha256_hex(&read(path)?))
}

/// Writes `dst` as a `sha256sum`-compatible line for `src`: `"<hex>  <file name>\n"`, so
/// `sha256sum -c` verifies it and the golden diff shows the digest moving.
pub fn write_digest(src: &Path, dst: &Path) -> io::Result<()> {
    let name = src
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let line = format!("{}  {name}\n", digest_file(src)?);
    write_atomic(dst, line.as_bytes())?;
    Ok(())
}

/// Builds in `view` what golden keeps of a results directory: each file of `copy` verbatim,
/// and for each file of `digest` (e.g. `dataset.csv`) a `<name>.sha256` line instead of the
/// file. Returns the relative names golden must hold, sorted, to pass as `files` to
/// [`compare_dirs`] and [`bless`] with `actual = view`. A file absent from `results` is not
/// written but still listed, so the comparison reports it as not produced by the run.
pub fn golden_view(
    results: &Path,
    view: &Path,
    copy: &[&str],
    digest: &[&str],
) -> io::Result<Vec<String>> {
    let mut names = Vec::new();
    for f in copy {
        let src = results.join(f);
        if src.is_file() {
            write_atomic(&view.join(f), &read(&src)?)?;
        }
        names.push(f.to_string());
    }
    for f in digest {
        let src = results.join(f);
        let name = format!("{f}.sha256");
        if src.is_file() {
            write_digest(&src, &view.join(&name))?;
        }
        names.push(name);
    }
    names.sort();
    names.dedup();
    Ok(names)
}
