//! The model files' JSON Schema (`trmeta schema --model`, committed as
//! `schema/trmeta-model.schema.json`): current, every model in `specs/envs/` starts with its
//! `#:schema` line and uses only keys it lists, and every key it lists the loader accepts.

use std::path::Path;

use serde_json::Value;
use trmeta::env::model::Model;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn schema() -> Value {
    serde_json::from_str(&trmeta::spec::model_json_schema()).expect("json")
}

#[test]
fn committed_model_schema_is_current() {
    let committed =
        std::fs::read_to_string(root().join("schema/trmeta-model.schema.json")).unwrap_or_default();
    assert!(
        committed == trmeta::spec::model_json_schema(),
        "schema/trmeta-model.schema.json is stale: run `cargo run -- schema --model > schema/trmeta-model.schema.json`"
    );
}

/// Every key of `toml` is a property of `schema` (arrays of tables item by item).
fn keys_in_schema(toml: &toml::Value, schema: &Value, at: &str) {
    match toml {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let sub = &schema["properties"][k];
                assert!(!sub.is_null(), "`{at}{k}` is not in the model schema");
                keys_in_schema(v, sub, &format!("{at}{k}."));
            }
        }
        toml::Value::Array(items) => {
            for v in items {
                keys_in_schema(v, &schema["items"], at);
            }
        }
        _ => {}
    }
}

#[test]
fn every_model_file_starts_with_its_schema_line_and_uses_only_schema_keys() {
    let s = schema();
    let mut names: Vec<_> = std::fs::read_dir(root().join("specs/envs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    // The paper's three and the two new families.
    assert_eq!(names.len(), 5, "{names:?}");
    for path in names {
        let name = path.display();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text.lines().next(),
            Some("#:schema ../../schema/trmeta-model.schema.json"),
            "{name}"
        );
        keys_in_schema(&toml::from_str(&text).unwrap(), &s, "");
    }
}

#[test]
fn every_key_the_schema_lists_is_accepted_and_an_unknown_one_refused() {
    let s = schema();
    let top: Vec<&String> = s["properties"].as_object().unwrap().keys().collect();
    let base = std::fs::read_to_string(root().join("specs/envs/minigolf.toml")).unwrap();
    assert!(Model::compile(&base).is_ok());
    // The optional top-level keys minigolf leaves out, and the sub-tables' optional keys.
    let extra = base
        .replacen("[action]\n", "[action]\nnames = [\"speed\"]\n", 1)
        .replace("= a *", "= speed *")
        .replacen(
            "[action]",
            "[[observation]]\nname = \"d\"\nvalue = \"distance\"\nscale = 20\n\n[action]",
            1,
        );
    let m = Model::compile(&extra).unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(m.action_names, ["speed"]);
    assert!(!m.observes_state());
    for k in top {
        assert!(
            base.contains(&format!("\n{k} ="))
                || base.contains(&format!("[{k}]"))
                || base.contains(&format!("[[{k}]]"))
                || extra.contains(&format!("[[{k}]]")),
            "{k} is exercised"
        );
    }
    let e =
        Model::compile(&base.replacen("horizon = 20", "horizon = 20\nhorizn = 3", 1)).unwrap_err();
    assert!(e.message.contains("horizn"), "{}", e.message);
}
