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

/// Snapshots say `trmeta [version]`: a release must not rewrite them.
fn without_version(text: &str) -> String {
    text.replace(
        &format!("trmeta {}", trmeta::plan::VERSION),
        "trmeta [version]",
    )
}

#[test]
fn plan_text_snapshot() {
    let plan = trmeta::plan::build(&trmeta::experiment::lower(&spec("minigolf", "smoke")));
    insta::assert_snapshot!(
        "plan_minigolf_smoke",
        without_version(&trmeta::plan::render(&plan.experiment, None, false, 2))
    );
}

#[test]
fn plan_jobs_snapshot() {
    // Every job's identity and seed: a moved seed or a changed job (its coordinates, the
    // fragment of the experiment it reads, its inputs) is a visible diff. Identities carry no
    // version, so a release leaves this file alone (the cache keys change with it).
    let plan = trmeta::plan::build(&trmeta::experiment::lower(&spec("elikoeidis", "smoke")));
    let mut text = String::new();
    for stage in plan.stages() {
        text.push_str(&format!("[{}]\n", stage.stage.name()));
        for j in &stage.jobs {
            text.push_str(&format!(
                "{:>6} {} {:>20} {}\n",
                j.index,
                j.identity,
                j.seed,
                j.describe()
            ));
        }
    }
    insta::assert_snapshot!("plan_elikoeidis_smoke_jobs", text);
}
