//! `manifest.json`: the resolved spec, its hash, versions, the machine facts of the run and
//! the SHA-256 of every other file of the results directory.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::outcome::Outcome;
use crate::store::sha256_hex;

/// Facts about the machine and the build that only the manifest records. The CLI gathers
/// them (git, `option_env!`, CPU-feature *detection*); the report never spawns processes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct RunFacts {
    /// The profile the spec was resolved under (`smoke`), if any.
    pub profile: Option<String>,
    /// The commit trmeta was built from (build time), when known.
    pub git_commit: Option<String>,
    /// Whether tracked files differed from that commit at build time, when known.
    pub git_dirty: Option<bool>,
    /// The compiler that built trmeta (`rustc 1.83.0 (…)`), when known.
    pub rustc: Option<String>,
    /// The target features the binary was compiled for (`sse2`, …; runtime dispatch picks
    /// wider kernels where the CPU has them, with the same bits).
    pub target_features: Vec<String>,
    /// The `--set` overrides applied after the profile, in order.
    pub sets: Vec<String>,
    /// The command line of the run.
    pub command_line: Vec<String>,
    /// `std::env::consts::ARCH`.
    pub target_arch: String,
    /// `std::env::consts::OS`.
    pub target_os: String,
    /// Detected CPU features (`avx2`, `fma`, …), for the record only: no code path depends
    /// on them.
    pub cpu_features: Vec<String>,
    /// Worker threads of the run, when known.
    pub threads: Option<usize>,
}

impl RunFacts {
    /// Only the compile-time target filled in; everything else unknown.
    pub fn new() -> RunFacts {
        RunFacts {
            profile: None,
            git_commit: None,
            git_dirty: None,
            rustc: None,
            target_features: Vec::new(),
            sets: Vec::new(),
            command_line: Vec::new(),
            target_arch: std::env::consts::ARCH.to_string(),
            target_os: std::env::consts::OS.to_string(),
            cpu_features: Vec::new(),
            threads: None,
        }
    }
}

impl Default for RunFacts {
    fn default() -> Self {
        RunFacts::new()
    }
}

#[derive(Serialize)]
struct Target<'a> {
    arch: &'a str,
    os: &'a str,
}

#[derive(Serialize)]
struct Manifest<'a> {
    spec_name: &'a str,
    profile: Option<&'a str>,
    trmeta_version: &'a str,
    spec_hash: &'a str,
    master_seed: u64,
    git_commit: Option<&'a str>,
    git_dirty: Option<bool>,
    rustc: Option<&'a str>,
    target: Target<'a>,
    target_features: &'a [String],
    sets: &'a [String],
    command_line: &'a [String],
    cpu_features: &'a [String],
    threads: Option<usize>,
    /// Relative path → SHA-256 hex of every other output file.
    files: BTreeMap<&'a str, String>,
    spec_toml: &'a str,
    /// A model environment's file: path and SHA-256 of its text.
    #[serde(skip_serializing_if = "Option::is_none")]
    env_model: Option<&'a crate::outcome::ModelFile>,
}

pub(super) fn manifest_json(
    outcome: &Outcome,
    facts: &RunFacts,
    files: &[(String, Vec<u8>)],
) -> String {
    let m = Manifest {
        spec_name: &outcome.name,
        profile: facts.profile.as_deref(),
        trmeta_version: &outcome.version,
        spec_hash: &outcome.spec_hash,
        master_seed: outcome.seed,
        git_commit: facts.git_commit.as_deref(),
        git_dirty: facts.git_dirty,
        rustc: facts.rustc.as_deref(),
        target: Target {
            arch: &facts.target_arch,
            os: &facts.target_os,
        },
        target_features: &facts.target_features,
        sets: &facts.sets,
        command_line: &facts.command_line,
        cpu_features: &facts.cpu_features,
        threads: facts.threads,
        files: files
            .iter()
            .map(|(n, b)| (n.as_str(), sha256_hex(b)))
            .collect(),
        spec_toml: &outcome.spec_toml,
        env_model: outcome.env_model.as_ref(),
    };
    // Plain strings, integers and maps with string keys: serialization cannot fail.
    let mut s =
        serde_json::to_string_pretty(&m).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"));
    s.push('\n');
    s
}
