//! Checks a deserialized spec beyond types: sizes, ranges, grids, task parameter names and
//! claims, one file per part of the spec it checks: the policy and the inner update
//! ([`policy`]), the task distributions against the environments' own parameter rules
//! ([`task`]), the meta-learning sections ([`meta`]), validation and test ([`test`]), the
//! claims and aggregates ([`claims`]); here the top-level keys and the plan's size. Each
//! problem carries the key path of the value at fault, so the caller can point at the text
//! that supplied it; [`checker`] holds what every part shares (the float fields' intervals,
//! which the JSON Schema states too).

mod checker;
mod claims;
mod meta;
mod policy;
mod task;
mod test;

pub(crate) use checker::{Interval, FLOAT_RANGES};
pub use claims::AGGREGATE_REPS;

use super::types::*;
use checker::{p, Checker};

/// One semantic problem.
pub(crate) struct Problem {
    /// Key path (array indices as numbers).
    pub path: Vec<String>,
    /// Point at the key itself rather than its value (unknown names).
    pub at_key: bool,
    pub message: String,
    pub notes: Vec<String>,
}

/// All semantic problems of `spec` (empty when valid), in the order of its sections.
pub(crate) fn validate(spec: &Spec) -> Vec<Problem> {
    let mut c = Checker {
        problems: Vec::new(),
    };

    if spec.name.is_empty()
        || !spec
            .name
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
    {
        c.err(
            p(&["name"]),
            format!("`{}` is not a valid name", spec.name),
            "letters, digits, `_` or `-` (it names a directory)",
        );
    }

    // Top-level `[sweeps]` are taken out before this point: one here came from a profile or
    // a `--set`, where it would silently do nothing.
    if !spec.sweeps.is_empty() {
        c.err(
            p(&["sweeps"]),
            "sweeps belong at the top level of the spec file, not in a profile or a --set",
            "a `[sweeps.NAME]` table beside `[profiles]`, run with `--sweep NAME`",
        );
    }

    if spec.replicates == 0 {
        c.err(
            p(&["replicates"]),
            "must be at least 1, found 0",
            "a positive integer",
        );
    } else if spec.replicates > MAX_REPLICATES {
        c.err(
            p(&["replicates"]),
            format!(
                "must be at most {MAX_REPLICATES}, found {}",
                spec.replicates
            ),
            "a few replicates (each repeats the whole pipeline)",
        );
    }

    policy::policy(spec, &mut c);
    meta::meta(spec, &mut c);
    test::test(spec, &mut c);
    claims::claims(spec, &mut c);
    claims::aggregates(spec, &mut c);
    job_count_fits(spec, &mut c);
    c.problems
}

/// The widest hidden layer a spec (or `--architecture`) may ask for: 4096 units, a 4096×4096
/// layer is already 128 MiB of f64 weights per copy, far beyond any policy of the paper.
pub const MAX_HIDDEN_WIDTH: usize = 4096;

/// The deepest network: 16 hidden layers (the paper's deepest is 3).
pub const MAX_HIDDEN_LAYERS: usize = 16;

/// The most conjugate-gradient iterations per update: each costs a Fisher-vector product
/// (the work estimate assumes the customary 10), and CG has converged long before.
pub const MAX_CG_ITERATIONS: usize = 1000;

/// The largest `inner.fisher_subsample` stride.
pub const MAX_FISHER_SUBSAMPLE: usize = 1000;

/// The most halvings of a line search: past 2⁻⁶⁰ a step no longer changes any parameter.
pub const MAX_LINE_SEARCH_STEPS: usize = 60;

/// The most replicates a spec may ask for.
const MAX_REPLICATES: usize = 1000;

/// The largest size any one count of a spec may have.
const MAX_SIZE: usize = 1_000_000;

/// The most jobs a plan may hold: building a plan materialises every job (key, seed,
/// coordinates), so an absurd spec must be refused here, before `trmeta run` could ask for
/// `--yes` on its work estimate.
const MAX_JOBS: u128 = 10_000_000;

/// Refuses specs whose plan would have more than [`MAX_JOBS`] jobs, pointing at the count
/// that contributes most.
fn job_count_fits(spec: &Spec, c: &mut Checker) {
    let n = |v: usize| v as u128;
    let models = n(spec.fqi.horizon.len()) * n(spec.fqi.min_split.len());
    let collect = n(spec.dataset.sessions);
    let validate = (models + n(spec.test.fixed.len()))
        * n(spec.validation.tasks)
        * n(spec.policy.validation_architectures().len())
        * n(spec.validation.runs);
    let methods = 1 + n(spec.test.fixed.len()) + n(spec.test.schedule.len()) + 1;
    let runs = n(spec.policy.test.len()) * n(spec.test.runs);
    let replicates = n(spec.replicates);
    let (collect, validate) = (collect * replicates, validate * replicates);
    let test = runs * methods + runs * replicates.saturating_sub(1);
    let total = collect + models * replicates + validate + test;
    if total > MAX_JOBS {
        let at = if validate >= collect.max(test) {
            p(&["validation", "tasks"])
        } else if test >= collect {
            p(&["test", "runs"])
        } else {
            p(&["dataset", "sessions"])
        };
        c.err(
            at,
            format!("the plan would hold {total} jobs, more than {MAX_JOBS}"),
            "fewer sessions, validation tasks × runs, or test runs",
        );
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// The `--set`s that put `v` into the field of `key` of the Minigolf spec (every list
    /// replaced by a one-element list; a claim by a full one).
    fn sets_for(key: &str, v: f64) -> Vec<String> {
        let claim = |field: &str| {
            format!(
                "claims=[{{ kind = \"meta_ge_best_fixed\", best_by = \"test\", delta = 0.1, {field} }}]"
            )
        };
        let one = match key {
            "policy.train[].weight" => format!("policy.train=[{{ hidden = [], weight = {v:?} }}]"),
            "meta.grid[]" => {
                return vec![
                    "meta.lambda={ log_uniform = [1e-9, 1e9] }".into(),
                    format!("meta.grid=[{v:?}]"),
                ]
            }
            "meta.lambda.uniform[]" => format!("meta.lambda={{ uniform = [{v:?}, 1e9] }}"),
            "meta.lambda.log_uniform[]" => format!("meta.lambda={{ log_uniform = [{v:?}, 1e9] }}"),
            "fqi.min_split[]" => format!("fqi.min_split=[{v:?}]"),
            "test.fixed[]" => format!("test.fixed=[{v:?}]"),
            "test.schedule[].lambda0" => {
                format!("test.schedule=[{{ lambda0 = {v:?}, kappa = 0.9 }}]")
            }
            "test.schedule[].kappa" => {
                format!("test.schedule=[{{ lambda0 = 1.0, kappa = {v:?} }}]")
            }
            "claims[].delta" => {
                format!("claims=[{{ kind = \"meta_ge_best_fixed\", best_by = \"test\", delta = {v:?} }}]")
            }
            "claims[].replicate_fraction" => claim(&format!("replicate_fraction = {v:?}")),
            "aggregates.claims[].above" => {
                format!("aggregates.claims=[{{ baseline = \"best_fixed\", above = {v:?} }}]")
            }
            plain if !plain.contains("[]") => format!("{plain}={v:?}"),
            other => panic!("no --set for {other}: add it here"),
        };
        vec![one]
    }

    /// The schema states each bound of [`FLOAT_RANGES`]; here the validator is shown to
    /// enforce exactly it: a value at an open end or just outside a closed one is refused, a
    /// value just inside (and the closed end itself) is accepted.
    #[test]
    fn the_validator_enforces_every_bound_the_schema_states() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/minigolf.toml");
        let verdict = |key: &str, v: f64| -> Option<String> {
            crate::spec::load(&path, None, &sets_for(key, v))
                .err()
                .map(|e| e.to_string())
        };
        for (key, r) in super::checker::FLOAT_RANGES {
            let out_lo = if r.lo_open { r.lo } else { r.lo - 1e-3 };
            let e = verdict(key, out_lo).unwrap_or_else(|| panic!("{key} = {out_lo} accepted"));
            assert!(
                e.contains("must be") || e.contains("min must"),
                "{key} = {out_lo}: {e}"
            );
            let in_lo = if r.lo_open { r.lo + 1e-3 } else { r.lo };
            assert_eq!(verdict(key, in_lo), None, "{key} = {in_lo} refused");
            if r.hi.is_finite() {
                let out_hi = if r.hi_open { r.hi } else { r.hi + 1e-3 };
                let e = verdict(key, out_hi).unwrap_or_else(|| panic!("{key} = {out_hi} accepted"));
                assert!(e.contains("must be"), "{key} = {out_hi}: {e}");
                let in_hi = if r.hi_open { r.hi - 1e-3 } else { r.hi };
                assert_eq!(verdict(key, in_hi), None, "{key} = {in_hi} refused");
            }
        }
    }

    fn error_of(sets: &[&str]) -> String {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/minigolf.toml");
        match crate::spec::load(&path, None, &sets) {
            Ok(_) => panic!("{sets:?} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn absurd_sizes_are_refused_before_a_plan_is_built() {
        let e = error_of(&["dataset.sessions=100000000"]);
        assert!(e.contains("must be at most 1000000"), "{e}");
        let e = error_of(&[
            "replicates=1",
            "validation.tasks=100000",
            "validation.runs=1000",
        ]);
        assert!(e.contains("the plan would hold 11400001469 jobs"), "{e}");
        // Replicates multiply all but the shared test baselines.
        let e = error_of(&[
            "replicates=2",
            "validation.tasks=100000",
            "validation.runs=1000",
        ]);
        assert!(e.contains("`validation.tasks`"), "{e}");
        assert!(e.contains("`validation.tasks`"), "{e}");
    }
}
