//! A directory written as a set: every file goes into a staging sibling first, then one swap
//! puts the whole set in place (Linux: `renameat2(RENAME_EXCHANGE)`, atomic; elsewhere, or
//! where the file system refuses it, two renames that [`recover`] completes or undoes). A
//! reader, or a run killed at any moment, sees the previous set whole or the new set whole;
//! a failure while staging (a full disk) leaves the previous set untouched.
//!
//! Entries of the previous directory that the new set does not hold are carried over (hard
//! links, so nothing is copied and nothing already written is lost) unless the caller's
//! `drop` says they are the caller's own stale files.
//!
//! Names next to `dir`: `.<name>.new-<pid>` (staging), `.<name>.old-<pid>` (the previous set
//! between the two renames of the fallback). [`recover`] removes stale ones: older than
//! [`STALE_AFTER`], or — an interrupted fallback swap — restores the previous set when `dir`
//! itself is missing.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use crate::store::{write_atomic, StoreError, STALE_AFTER};

fn io_err(op: &'static str, path: &Path) -> impl FnOnce(io::Error) -> StoreError {
    let path = path.to_path_buf();
    move |source| StoreError::Io { op, path, source }
}

/// `dir`'s parent (`.` for a bare name) and its file name.
fn split(dir: &Path) -> Result<(PathBuf, String), StoreError> {
    let name = dir
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| StoreError::Io {
            op: "use as a results directory",
            path: dir.to_path_buf(),
            source: io::Error::new(io::ErrorKind::InvalidInput, "no UTF-8 final name"),
        })?
        .to_string();
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((parent, name))
}

fn is_stale(path: &Path) -> bool {
    fs::symlink_metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .is_some_and(|age| age >= STALE_AFTER)
}

/// Completes or undoes an interrupted swap of `dir` and removes stale staging directories
/// next to it. Cheap when there is nothing to do.
pub fn recover(dir: &Path) -> Result<(), StoreError> {
    let (parent, name) = split(dir)?;
    let Ok(entries) = fs::read_dir(&parent) else {
        return Ok(());
    };
    let new_prefix = format!(".{name}.new-");
    let old_prefix = format!(".{name}.old-");
    let mut olds = Vec::new();
    let mut news = Vec::new();
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if n.starts_with(&old_prefix) {
            olds.push(e.path());
        } else if n.starts_with(&new_prefix) {
            news.push(e.path());
        }
    }
    olds.sort();
    news.sort();
    for old in olds {
        if !dir.exists() {
            // Killed between the two renames of the fallback swap: put the old set back.
            fs::rename(&old, dir).map_err(io_err("restore the previous results", &old))?;
        } else if is_stale(&old) {
            fs::remove_dir_all(&old).map_err(io_err("remove", &old))?;
        }
    }
    for new in news.into_iter().filter(|p| is_stale(p)) {
        fs::remove_dir_all(&new).map_err(io_err("remove", &new))?;
    }
    Ok(())
}

/// Replaces the contents of `dir` by `files` (`(relative path with '/', bytes)`) as one set
/// (see the module doc). Entries of the previous set that `files` does not hold are carried
/// over unless `drop(relative path)`; anything there that is neither a file, a directory nor
/// a symbolic link is an error before anything changes.
pub fn replace_dir(
    dir: &Path,
    files: &[(String, Vec<u8>)],
    drop: impl Fn(&str) -> bool,
) -> Result<(), StoreError> {
    recover(dir)?;
    let (parent, name) = split(dir)?;
    // Only a directory is replaced as a set: a file (or a link) at `dir` is the user's.
    if let Ok(meta) = fs::symlink_metadata(dir) {
        if !meta.is_dir() {
            return Err(StoreError::Io {
                op: "use as a results directory",
                path: dir.to_path_buf(),
                source: io::Error::new(io::ErrorKind::AlreadyExists, "not a directory"),
            });
        }
    }
    fs::create_dir_all(&parent).map_err(io_err("create directory", &parent))?;
    let staging = parent.join(format!(".{name}.new-{}", std::process::id()));
    if staging.exists() {
        fs::remove_dir_all(&staging).map_err(io_err("remove", &staging))?;
    }
    let staged = stage(dir, &staging, files, &drop);
    if let Err(e) = staged {
        let _ = fs::remove_dir_all(&staging);
        return Err(e);
    }
    if let Ok(d) = fs::File::open(&staging) {
        let _ = d.sync_all();
    }
    swap(&staging, dir, &parent, &name)?;
    if let Ok(d) = fs::File::open(&parent) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Writes `files` into `staging` and carries over what `dir` holds besides them.
fn stage(
    dir: &Path,
    staging: &Path,
    files: &[(String, Vec<u8>)],
    drop: &impl Fn(&str) -> bool,
) -> Result<(), StoreError> {
    fs::create_dir_all(staging).map_err(io_err("create directory", staging))?;
    for (rel, bytes) in files {
        write_atomic(&staging.join(rel), bytes)?;
    }
    if dir.is_dir() {
        let new: std::collections::BTreeSet<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        carry(dir, staging, "", &new, drop)?;
    }
    Ok(())
}

/// Hard-links (or recreates) every entry under `from/prefix` not in `new` and not dropped
/// into `to/prefix`.
fn carry(
    from: &Path,
    to: &Path,
    prefix: &str,
    new: &std::collections::BTreeSet<&str>,
    drop: &impl Fn(&str) -> bool,
) -> Result<(), StoreError> {
    let here = from.join(prefix);
    let mut entries: Vec<fs::DirEntry> = fs::read_dir(&here)
        .map_err(io_err("read directory", &here))?
        .filter_map(|e| e.ok())
        .collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let n = e.file_name().to_string_lossy().into_owned();
        let rel = if prefix.is_empty() {
            n.clone()
        } else {
            format!("{prefix}/{n}")
        };
        if new.contains(rel.as_str()) || drop(&rel) || n.starts_with(".tmp-") {
            continue;
        }
        let src = e.path();
        let dst = to.join(&rel);
        let meta = fs::symlink_metadata(&src).map_err(io_err("inspect", &src))?;
        let kind = meta.file_type();
        if kind.is_dir() {
            fs::create_dir_all(&dst).map_err(io_err("create directory", &dst))?;
            carry(from, to, &rel, new, drop)?;
        } else if kind.is_file() {
            if dst.exists() {
                continue;
            }
            if fs::hard_link(&src, &dst).is_err() {
                fs::copy(&src, &dst).map_err(io_err("carry over", &src))?;
            }
        } else if kind.is_symlink() {
            #[cfg(unix)]
            {
                let target = fs::read_link(&src).map_err(io_err("read link", &src))?;
                std::os::unix::fs::symlink(target, &dst).map_err(io_err("carry over", &src))?;
            }
        } else {
            return Err(StoreError::Io {
                op: "carry over",
                path: src,
                source: io::Error::new(
                    io::ErrorKind::InvalidData,
                    "neither a file, a directory nor a symbolic link",
                ),
            });
        }
    }
    Ok(())
}

/// Puts `staging` at `dir`: a plain rename when `dir` does not exist, else an atomic exchange
/// (the previous set then sits at `staging` and is removed), else two renames.
fn swap(staging: &Path, dir: &Path, parent: &Path, name: &str) -> Result<(), StoreError> {
    if !dir.exists() {
        return fs::rename(staging, dir).map_err(io_err("move the new results into", dir));
    }
    if exchange(staging, dir).is_ok() {
        return fs::remove_dir_all(staging).map_err(io_err("remove the previous results", staging));
    }
    let old = parent.join(format!(".{name}.old-{}", std::process::id()));
    fs::rename(dir, &old).map_err(io_err("move the previous results aside from", dir))?;
    if let Err(e) = fs::rename(staging, dir) {
        let _ = fs::rename(&old, dir);
        return Err(io_err("move the new results into", dir)(e));
    }
    fs::remove_dir_all(&old).map_err(io_err("remove the previous results", &old))
}

/// Atomically exchanges two paths (Linux `renameat2` with `RENAME_EXCHANGE`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let a = CString::new(a.as_os_str().as_bytes())?;
    let b = CString::new(b.as_os_str().as_bytes())?;
    // SAFETY: both are valid NUL-terminated paths; renameat2 reads them and touches nothing
    // else of this process.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> io::Result<()> {
    Err(io::Error::new(
        io::ErrorKind::Unsupported,
        "no atomic exchange",
    ))
}
