//! insta snapshots of what is text by nature (issue 6): the JSON Schema and `trmeta plan`
//! output. (Rendered spec errors: `spec_bad_specs.rs`; a small curves.csv: `report_results.rs`.)
//! CI checks them with `INSTA_UPDATE=no`; a change shows as a reviewable diff.

use std::path::Path;

fn spec(name: &str, profile: &str) -> trmeta::spec::Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("specs")
        .join(format!("{name}.toml"));
    match trmeta::spec::load(&path, Some(profile), &[]) {
        Ok(s) => s,
        Err(e) => panic!("{name} --profile {profile}: {e}"),
    }
}

#[test]
fn json_schema_snapshot() {
    insta::assert_snapshot!("json_schema", trmeta::spec::json_schema());
}

#[test]
fn plan_text_snapshot() {
    let plan = trmeta::plan::build(&trmeta::experiment::lower(&spec("minigolf", "smoke")));
    insta::assert_snapshot!(
        "plan_minigolf_smoke",
        trmeta::plan::render(&plan, false, false)
    );
}

#[test]
fn plan_jobs_snapshot() {
    // Every job's key and seed: a moved seed or key is a visible diff.
    let plan = trmeta::plan::build(&trmeta::experiment::lower(&spec("elikoeidis", "smoke")));
    insta::assert_snapshot!(
        "plan_elikoeidis_smoke_jobs",
        trmeta::plan::render(&plan, true, false)
    );
}
