//! Reproducible-builds style variation (issue 6): the same spec run from different working
//! directories (different absolute paths, a relative or absolute spec path), under different
//! `TZ` and `LANG`/`LC_ALL`, gives byte-identical tables. The order in which the file system
//! lists directories cannot be varied from a test (no disorderfs here); the library sorts
//! every listing it reads instead.

mod cli_common;

use cli_common::*;

#[test]
fn tables_do_not_depend_on_paths_time_zone_or_locale() {
    let s = spec("minigolf");
    let base = tempfile::tempdir().expect("tempdir");
    let a = base.path().join("a");
    let b = base.path().join("some/much/deeper dir with spaces");
    std::fs::create_dir_all(&a).expect("mkdir");
    std::fs::create_dir_all(&b).expect("mkdir");
    // The second copy reads the spec through a relative path.
    let spec_copy = b.join("minigolf.toml");
    std::fs::copy(&s, &spec_copy).expect("copy spec");

    let out = trmeta(&a)
        .args(["run", s.as_str(), "--profile", "smoke", "--quiet"])
        .env("TZ", "UTC")
        .env("LANG", "C")
        .env("LC_ALL", "C")
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let out = trmeta(&b)
        .args(["run", "minigolf.toml", "--profile", "smoke", "--quiet"])
        .env("TZ", "Asia/Kathmandu")
        .env("LANG", "de_DE.UTF-8")
        .env("LC_ALL", "de_DE.UTF-8")
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_same_tables(&smoke_results(&a), &smoke_results(&b));
}
