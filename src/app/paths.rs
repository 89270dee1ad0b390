//! The output paths of every command, checked before any work starts (nothing is renamed or
//! created when a check fails; every failure is a usage error, exit 2, with the path and
//! what it is).
//!
//! **Directories** (`run --results/--store`, `check`/`bless --golden`, `bless --store`, the
//! `--out` of `compare`, `aggregate` and `figures`, `report`'s `--results/--store`, `slurm
//! --logs`): the path must be absent, a directory, or a symbolic link to one (the link is
//! kept: trmeta writes into its target), and nothing above it may be a non-directory.
//!
//! **Foreign directories are refused.** An existing non-empty directory must hold what the
//! command itself writes there ([`Layout`]): a results directory its `manifest.json`, a
//! store only its two-hex-digit shards, a golden directory only golden files, an `--out`
//! only the files that command writes. Anything else is a directory trmeta did not write:
//! it is refused, never swapped out, emptied or written into, so no file of the user's is
//! ever moved, replaced or removed. An empty directory is always accepted.
//!
//! **Files** (`slurm --out`): absent or a regular file (replaced atomically); a directory, a
//! symbolic link or anything else is refused.

use std::fs;
use std::path::{Path, PathBuf};

use super::AppError;

/// What an existing, non-empty directory must look like for a command to write into it.
#[derive(Clone, Copy, Debug)]
pub enum Layout {
    /// A results directory: holds `manifest.json`.
    Results,
    /// A sweep's directory: holds `compare.csv`, or a point directory with `manifest.json`.
    Sweep,
    /// An artifact store: only shard directories named by two hex digits.
    Store,
    /// A root under which trmeta creates its own subdirectories (the golden root, the results
    /// root of a sweep, Slurm's logs): any content, nothing in it is replaced.
    Root,
    /// Only these file names (a command's `--out` files); `.tmp-` files of an interrupted
    /// atomic write are trmeta's too.
    Only(&'static [&'static str]),
    /// Only golden files ([`super::is_golden_file`]) and `.tmp-` files.
    Golden,
    /// Only `*.svg` files (the figures directory).
    Svgs,
}

fn usage(m: String) -> AppError {
    AppError::Usage(m)
}

/// What a non-directory file system entry is, for messages.
fn kind_of(meta: &fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_file() {
        "a regular file"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a directory"
    } else {
        "a special file"
    }
}

/// Refuses `path` when one of its ancestors exists and is not a directory.
fn check_ancestors(path: &Path, what: &str) -> Result<(), AppError> {
    for a in path.ancestors().skip(1) {
        if a.as_os_str().is_empty() {
            continue;
        }
        if let Ok(meta) = fs::metadata(a) {
            if !meta.is_dir() {
                return Err(usage(format!(
                    "{what} {} lies under {}, which is {}, not a directory",
                    path.display(),
                    a.display(),
                    kind_of(&meta)
                )));
            }
        }
    }
    Ok(())
}

/// Checks a directory output (see the module doc) and returns the path to write to: `path`
/// itself, or the target of a symbolic link to a directory.
pub fn output_dir(path: &Path, what: &str, layout: Layout) -> Result<PathBuf, AppError> {
    check_ancestors(path, what)?;
    let Ok(link) = fs::symlink_metadata(path) else {
        return Ok(path.to_path_buf());
    };
    let dir = if link.file_type().is_symlink() {
        match fs::metadata(path) {
            Ok(m) if m.is_dir() => fs::canonicalize(path).map_err(|e| {
                usage(format!(
                    "{what} {}: cannot resolve the link: {e}",
                    path.display()
                ))
            })?,
            Ok(m) => {
                return Err(usage(format!(
                    "{what} {} is a symbolic link to {}, not a directory",
                    path.display(),
                    kind_of(&m)
                )))
            }
            Err(_) => {
                return Err(usage(format!(
                    "{what} {} is a symbolic link to nothing (dangling)",
                    path.display()
                )))
            }
        }
    } else if link.is_dir() {
        path.to_path_buf()
    } else {
        return Err(usage(format!(
            "{what} {} is {}, not a directory",
            path.display(),
            kind_of(&link)
        )));
    };
    if let Some(foreign) = foreign_entry(&dir, layout)? {
        return Err(usage(format!(
            "{what} {} is a non-empty directory trmeta did not write (it holds `{foreign}`); \
             trmeta never writes into, empties or replaces such a directory: give an empty \
             or new directory",
            path.display()
        )));
    }
    Ok(dir)
}

/// The first entry of `dir` (sorted) that `layout` does not allow, or, for a layout that
/// needs a marker file, the reason it is missing; `None` when `dir` is trmeta's or empty.
fn foreign_entry(dir: &Path, layout: Layout) -> Result<Option<String>, AppError> {
    let mut names: Vec<(String, bool)> = fs::read_dir(dir)
        .map_err(|e| usage(format!("cannot read directory {}: {e}", dir.display())))?
        .filter_map(|e| e.ok())
        .map(|e| {
            let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
            (e.file_name().to_string_lossy().into_owned(), is_dir)
        })
        .collect();
    names.sort();
    let Some((first, _)) = names.first() else {
        return Ok(None);
    };
    let ours = |n: &str| n.starts_with(".tmp-");
    let found = match layout {
        Layout::Root => None,
        Layout::Results => (!dir.join("manifest.json").is_file()).then(|| first.clone()),
        Layout::Sweep => {
            let point = names
                .iter()
                .any(|(n, d)| *d && dir.join(n).join("manifest.json").is_file());
            (!(point || dir.join("compare.csv").is_file())).then(|| first.clone())
        }
        Layout::Store => names
            .iter()
            .find(|(n, d)| {
                !(ours(n) || (*d && n.len() == 2 && n.bytes().all(|b| b.is_ascii_hexdigit())))
            })
            .map(|(n, _)| n.clone()),
        Layout::Only(allowed) => names
            .iter()
            .find(|(n, d)| *d || !(allowed.contains(&n.as_str()) || ours(n)))
            .map(|(n, _)| n.clone()),
        Layout::Golden => names
            .iter()
            .find(|(n, d)| *d || !(super::is_golden_file(n) || ours(n)))
            .map(|(n, _)| n.clone()),
        Layout::Svgs => names
            .iter()
            .find(|(n, d)| *d || !(n.ends_with(".svg") || ours(n)))
            .map(|(n, _)| n.clone()),
    };
    Ok(found)
}

/// Checks a file output: absent or a regular file (which an atomic write replaces), under
/// directories only.
pub fn output_file(path: &Path, what: &str) -> Result<(), AppError> {
    check_ancestors(path, what)?;
    match fs::symlink_metadata(path) {
        Ok(meta) if !meta.file_type().is_file() => Err(usage(format!(
            "{what} {} is {}, not a regular file; trmeta replaces only a regular file",
            path.display(),
            kind_of(&meta)
        ))),
        _ => Ok(()),
    }
}
