//! Provenance fixed at build time, for the manifest: the commit the binary was built from,
//! whether tracked files differed from it, the compiler, and the target features the binary
//! was compiled for. A binary copied elsewhere, or run from another repository, still reports
//! where it came from. Without git (a source tarball) the commit is unknown.

use std::process::Command;

fn output(cmd: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(cmd).args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let git = |args: &[&str]| {
        let mut a = vec!["-C", dir.as_str()];
        a.extend_from_slice(args);
        output("git", &a)
    };
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_default();
    let dirty = match git(&["status", "--porcelain", "--untracked-files=no"]) {
        Some(s) => (!s.is_empty()).to_string(),
        None => String::new(),
    };
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let rustc_version = output(&rustc, &["--version"]).unwrap_or_default();
    let features = std::env::var("CARGO_CFG_TARGET_FEATURE").unwrap_or_default();
    println!("cargo:rustc-env=TRMETA_BUILD_COMMIT={commit}");
    println!("cargo:rustc-env=TRMETA_BUILD_DIRTY={dirty}");
    println!("cargo:rustc-env=TRMETA_BUILD_RUSTC={rustc_version}");
    println!("cargo:rustc-env=TRMETA_BUILD_TARGET_FEATURES={features}");
    // Rebuild the facts when the commit, the index or a source changes.
    for p in [
        ".git/HEAD",
        ".git/index",
        ".git/refs",
        "src",
        "specs",
        "Cargo.toml",
        "Cargo.lock",
        "build.rs",
    ] {
        println!("cargo:rerun-if-changed={p}");
    }
}
