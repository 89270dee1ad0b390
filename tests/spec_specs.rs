//! The paper specs in specs/: they validate under every profile, encode the settings the
//! paper and the prototype prescribe, round-trip through their canonical TOML, and the
//! committed JSON Schema is current. Also the override semantics (profile, then --set).

use std::path::{Path, PathBuf};

use trmeta::spec::{self, load, parse_str, LambdaGrid, ParamDist, SamplingName, Spec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn spec_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("specs"))
        .expect("specs/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().map(|x| x == "toml").unwrap_or(false))
        .collect();
    v.sort();
    v
}

/// Every spec's name (its file stem).
fn spec_names() -> Vec<String> {
    spec_files()
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect()
}

fn spec(name: &str, profile: Option<&str>) -> Spec {
    let path = root().join("specs").join(format!("{name}.toml"));
    load(&path, profile, &[]).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_spec_validates_under_every_profile_and_has_paper_smoke_ci() {
    let files = spec_files();
    // The paper's three and the two families declared in model files (pendulum, lqr).
    assert_eq!(files.len(), 5, "{files:?}");
    for f in files {
        let all = spec::load_all_profiles(&f).unwrap_or_else(|e| panic!("{e}"));
        let names: Vec<String> = all.iter().filter_map(|(p, _)| p.clone()).collect();
        for required in ["paper", "smoke", "ci"] {
            assert!(
                names.iter().any(|n| n == required),
                "{} lacks profile {required}",
                f.display()
            );
        }
        for (p, r) in all {
            if let Err(e) = r {
                panic!("{} --profile {p:?}:\n{e}", f.display());
            }
        }
    }
}

#[test]
fn every_spec_starts_with_the_schema_line() {
    for f in spec_files() {
        let text = std::fs::read_to_string(&f).expect("readable");
        assert_eq!(
            text.lines().next(),
            Some("#:schema ../schema/trmeta.schema.json"),
            "{}",
            f.display()
        );
    }
}

#[test]
fn top_level_is_the_paper_profile() {
    for name in spec_names() {
        assert_eq!(spec(&name, None), spec(&name, Some("paper")), "{name}");
    }
}

#[test]
fn canonical_toml_round_trips_and_is_stable() {
    for name in spec_names() {
        for profile in [None, Some("smoke"), Some("ci")] {
            let s = spec(&name, profile);
            let text = s.canonical_toml();
            // Named as if beside the spec, so a model file (`envs/…`) resolves as it did.
            let beside = root().join("specs").join("canonical.toml");
            let back = parse_str(&text, &beside.display().to_string(), None, &[])
                .unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(back, s, "{name} {profile:?}");
            assert_eq!(back.canonical_toml(), text);
            assert!(
                !text.contains("profiles"),
                "profiles leak into the canonical form"
            );
        }
    }
}

#[test]
fn committed_schema_is_current() {
    let committed =
        std::fs::read_to_string(root().join("schema/trmeta.schema.json")).unwrap_or_default();
    assert!(
        committed == spec::json_schema(),
        "schema/trmeta.schema.json is stale: run `cargo run -- schema > schema/trmeta.schema.json`"
    );
}

#[test]
fn schema_is_draft07_and_describes_every_top_level_field() {
    let v: serde_json::Value = serde_json::from_str(&spec::json_schema()).expect("json");
    assert_eq!(v["$schema"], "http://json-schema.org/draft-07/schema#");
    let props = v["properties"].as_object().expect("properties");
    for key in [
        "name",
        "seed",
        "env",
        "policy",
        "inner",
        "meta",
        "dataset",
        "fqi",
        "validation",
        "test",
        "claims",
        "profiles",
    ] {
        let d = props[key]["description"].as_str().unwrap_or("");
        assert!(!d.is_empty(), "`{key}` has no description");
    }
    assert_eq!(v["additionalProperties"], false);
}

#[test]
fn specs_encode_the_paper_and_prototype_settings() {
    let m = spec("minigolf", None);
    assert_eq!((m.policy.init_mean, m.policy.init_std), (2.5, 1.0));
    assert_eq!((m.meta.lambda_min(), m.meta.lambda_max()), (1e-2, 1.0));
    assert_eq!(m.meta.sampling(), SamplingName::LogUniform);
    assert_eq!(m.meta.lambda_grid().len(), 13);
    assert_eq!(
        (m.env.gamma, m.env.horizon, m.inner.trajectories),
        (1.0, 20, 64)
    );
    assert!(m.dataset.tuples() >= 7000 && m.dataset.tuples() < 7015);
    assert!(
        m.fqi.grid().contains(&(3, 1e-3)),
        "paper's Minigolf model H=3, ψ=1e-3"
    );
    assert_eq!(m.fqi.trees, 50);
    assert_eq!(m.test.runs, 30);
    assert_eq!(m.test.ci_level, 0.90);
    assert_eq!(
        (m.test.fixed[0], *m.test.fixed.last().unwrap()),
        (1e-3, 3.0)
    );

    let c = spec("cartpole", None);
    assert_eq!(c.dataset.tuples(), 15_000);
    assert_eq!(
        (c.dataset.steps, c.test.steps, c.inner.trajectories),
        (15, 45, 64)
    );
    assert!(
        c.fqi.grid().contains(&(1, 5e-5)),
        "paper's Cartpole model H=1, ψ=5e-5"
    );

    let e = spec("elikoeidis", None);
    assert_eq!(e.dataset.tuples(), 100);
    assert_eq!(spec("elikoeidis", Some("extended")).dataset.tuples(), 1500);
    assert_eq!((e.env.horizon, e.inner.trajectories), (1, 8));
    assert_eq!((e.policy.init_mean, e.policy.init_std), (0.0, 0.5));
    assert_eq!((e.meta.lambda_min(), e.meta.lambda_max()), (1e-3, 10.0));
    assert!(
        e.policy.train.iter().all(|a| a.hidden.is_empty()),
        "linear policies only"
    );
    let task = e.env.training_task();
    let c_values: Vec<(String, ParamDist)> = task
        .into_iter()
        .filter(|(n, _)| n.starts_with('c'))
        .collect();
    assert_eq!(
        c_values,
        vec![
            ("c1".to_string(), ParamDist::Const(0.5)),
            ("c2".to_string(), ParamDist::Const(3.0)),
            ("c3".to_string(), ParamDist::Const(0.5)),
            ("c4".to_string(), ParamDist::Const(1.0)),
        ]
    );
}

#[test]
fn test_lists_contain_the_paper_unseen_architectures_in_every_profile() {
    for profile in [None, Some("smoke"), Some("ci")] {
        for name in ["minigolf", "cartpole"] {
            let s = spec(name, profile);
            let unseen: Vec<String> = s
                .policy
                .test
                .iter()
                .filter(|a| !s.policy.seen_in_training(a))
                .map(|a| a.label())
                .collect();
            assert!(
                !unseen.is_empty(),
                "{name} {profile:?} tests no unseen architecture"
            );
        }
    }
    let m = spec("minigolf", None);
    let labels: Vec<(String, bool)> = m
        .policy
        .test
        .iter()
        .map(|a| (a.label(), m.policy.seen_in_training(a)))
        .collect();
    assert_eq!(
        labels,
        vec![
            ("linear".into(), true),
            ("mlp(1,16)".into(), true),
            ("mlp(2,32)".into(), false)
        ]
    );
    let c = spec("cartpole", None);
    let labels: Vec<(String, bool)> = c
        .policy
        .test
        .iter()
        .map(|a| (a.label(), c.policy.seen_in_training(a)))
        .collect();
    assert_eq!(
        labels,
        vec![
            ("linear".into(), true),
            ("mlp(1,16)".into(), false),
            ("mlp(3,64)".into(), false)
        ]
    );
}

#[test]
fn counted_grid_over_a_log_uniform_range_is_log_spaced_with_exact_endpoints() {
    let m = spec("minigolf", None);
    let g = m.meta.lambda_grid();
    assert_eq!((g[0], g[12]), (1e-2, 1.0));
    // 13 values over two decades: 10^(-2 + i/6); the middle one is 0.1.
    assert!((g[6] - 0.1).abs() < 1e-16);
    for w in g.windows(2) {
        let ratio = w[1] / w[0];
        assert!(
            (ratio - libm::pow(10.0, 1.0 / 6.0)).abs() < 1e-12,
            "{ratio}"
        );
    }
    assert_eq!(m.meta.grid, LambdaGrid::Count(13));
}

fn base() -> String {
    std::fs::read_to_string(root().join("tests/bad_specs/base.toml.in")).expect("readable")
}

#[test]
fn profile_deep_merges_tables_and_keeps_unmentioned_keys() {
    let s = parse_str(&base(), "base", Some("smoke"), &[]).expect("valid");
    assert_eq!(s.test.runs, 3, "from the profile");
    assert_eq!(s.test.steps, 3, "kept from the base table");
    assert_eq!(s.test.fixed, vec![0.1, 1.0]);
}

#[test]
fn sets_apply_after_the_profile_in_order() {
    let sets = vec![
        "test.runs=5".to_string(),
        "fqi.horizon=[1,3,5]".to_string(),
        "env.task.friction={uniform=[0.1,0.15]}".to_string(),
        "test.runs=7".to_string(),
        "env.kind=\"minigolf\"".to_string(),
    ];
    let s = parse_str(&base(), "base", Some("smoke"), &sets).expect("valid");
    assert_eq!(
        s.test.runs, 7,
        "the last --set wins over the profile and earlier sets"
    );
    assert_eq!(s.fqi.horizon, vec![1, 3, 5]);
    let friction = s
        .env
        .training_task()
        .into_iter()
        .find(|(n, _)| n == "friction")
        .map(|(_, d)| d);
    assert_eq!(friction, Some(ParamDist::Uniform(0.1, 0.15)));
}

#[test]
fn set_may_add_an_optional_table() {
    let sets = vec!["env.test_task.friction=0.2".to_string()];
    let s = parse_str(&base(), "base", None, &sets).expect("valid");
    assert_eq!(
        s.env
            .test_task()
            .iter()
            .find(|(n, _)| n == "friction")
            .map(|(_, d)| d.clone()),
        Some(ParamDist::Const(0.2))
    );
    // The training distribution is untouched.
    assert_eq!(
        s.env
            .training_task()
            .iter()
            .find(|(n, _)| n == "friction")
            .map(|(_, d)| d.clone()),
        Some(ParamDist::Const(0.131))
    );
}

#[test]
fn unreadable_file_is_an_error_not_a_panic() {
    let e = load(Path::new("/nonexistent/spec.toml"), None, &[]).unwrap_err();
    assert!(e.to_string().contains("cannot read spec"), "{e}");
}

#[test]
fn readme_spec_example_is_a_valid_spec() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("readable");
    let start = readme.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let len = readme[start..].find("```").expect("closed block");
    let example = &readme[start..start + len];
    parse_str(example, "README.md", None, &[]).unwrap_or_else(|e| panic!("{e}"));
    parse_str(example, "README.md", Some("smoke"), &[]).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn counted_grid_over_a_uniform_range_is_evenly_spaced_with_exact_endpoints() {
    let sets = vec![
        "meta.lambda={uniform=[0.1,1.0]}".to_string(),
        "meta.grid={count=4}".to_string(),
    ];
    let s = parse_str(&base(), "base", None, &sets).expect("valid");
    assert!(!s.meta.log_sampling());
    let g = s.meta.lambda_grid();
    assert_eq!((g.len(), g[0], g[3]), (4, 0.1, 1.0));
    for (v, want) in g.iter().zip([0.1, 0.4, 0.7, 1.0]) {
        assert!((v - want).abs() < 1e-15, "{g:?}");
    }
}

/// The `| key | default | source |` rows of a table in the book page, as (key, cell).
fn book_rows(page: &str, columns: usize) -> Vec<Vec<String>> {
    page.lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| ---"))
        .map(|l| {
            let cells: Vec<String> = l
                .trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect();
            cells
        })
        .filter(|cells| cells.len() == columns && cells[0].starts_with('`'))
        .collect()
}

fn book_page() -> String {
    std::fs::read_to_string(root().join("book/src/spec-defaults.md")).expect("book page")
}

#[test]
fn book_lists_every_schema_default_with_its_value_and_nothing_else() {
    let schema: serde_json::Value = serde_json::from_str(&spec::json_schema()).expect("json");
    // Where each table's fields live in a spec file.
    let prefix = |def: &str| match def {
        "EnvSpec" => Some("env."),
        "PolicySpec" => Some("policy."),
        "WeightedArchitecture" => Some("policy.train[]."),
        "ArchitectureSpec" => Some("policy.test[]."),
        "InnerSpec" => Some("inner."),
        "MetaSpec" => Some("meta."),
        "DatasetSpec" => Some("dataset."),
        "FqiSpec" => Some("fqi."),
        "ValidationSpec" => Some("validation."),
        "TestSpec" => Some("test."),
        "ClaimSpec" => Some("claims[]."),
        "ScheduleSpec" => Some("test.schedule[]."),
        "AggregatesSpec" => Some("aggregates."),
        "AggregateClaimSpec" => Some("aggregates.claims[]."),
        _ => None,
    };
    let mut defaults: Vec<(String, serde_json::Value)> = Vec::new();
    let mut tables = vec![(String::new(), &schema)];
    for (name, def) in schema["definitions"].as_object().expect("definitions") {
        if let Some(p) = prefix(name) {
            tables.push((p.to_string(), def));
        }
    }
    for (p, table) in tables {
        for (key, field) in table["properties"].as_object().into_iter().flatten() {
            // A whole table's default (`fqi`) is its fields' defaults, listed one by one.
            let def = field["allOf"][0]["$ref"].as_str().unwrap_or("");
            let is_table = prefix(def.trim_start_matches("#/definitions/")).is_some();
            if let (Some(d), false) = (field.get("default"), is_table) {
                defaults.push((format!("{p}{key}"), d.clone()));
            }
        }
    }
    let rows = book_rows(&book_page(), 3);
    let listed: Vec<(String, serde_json::Value)> = rows
        .iter()
        .map(|r| {
            let key = r[0].trim_matches('`').to_string();
            let cell = r[1].trim_matches('`');
            let v: toml::Value = toml::from_str::<toml::Table>(&format!("v = {cell}"))
                .unwrap_or_else(|e| panic!("{key}: {cell}: {e}"))["v"]
                .clone();
            (key, serde_json::to_value(v).expect("json"))
        })
        .collect();
    let same = |a: &serde_json::Value, b: &serde_json::Value| match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    };
    for (key, d) in &defaults {
        let row = listed.iter().find(|(k, _)| k == key);
        let Some((_, v)) = row else {
            panic!("book/src/spec-defaults.md does not list `{key}` (default {d})")
        };
        let agree = match (d, v) {
            (serde_json::Value::Array(a), serde_json::Value::Array(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(x, y))
            }
            _ => same(d, v),
        };
        assert!(agree, "`{key}`: schema default {d}, book {v}");
    }
    for (key, _) in &listed {
        assert!(
            defaults.iter().any(|(k, _)| k == key),
            "the book lists `{key}`, which has no default"
        );
    }
}

#[test]
fn book_lists_every_task_parameter_with_its_default_and_rule() {
    let page = book_page();
    for kind in trmeta::env::EnvKind::ALL {
        for p in kind.params() {
            let allowed = p.allowed_text().replace('|', "\\|");
            let row = format!(
                "| {} | `{}` | {} | {} |",
                kind.name(),
                p.name,
                p.default,
                allowed
            );
            assert!(page.contains(&row), "book lacks the row\n{row}");
        }
    }
}

#[test]
fn standard_settings_left_out_resolve_to_their_defaults() {
    // base.toml.in writes the standard inner settings and criterion out; without them (and
    // with no [fqi] beyond its sizes) the spec must resolve to the same values.
    let full = parse_str(&base(), "base", None, &[]).expect("valid");
    let mut text = base();
    for line in [
        "algorithm = \"xtrpo\"\n",
        "cg_iterations = 10\n",
        "cg_damping = 0.1\n",
        "line_search_steps = 10\n",
        "gae_lambda = 1.0\n",
        "baseline = \"linear\"\n",
        "knn_k = 4\n",
        "criterion = \"mean_return\"\n",
    ] {
        assert_eq!(text.matches(line).count(), 1, "{line}");
        text = text.replace(line, "");
    }
    let lean = parse_str(&text, "lean", None, &[]).expect("valid without the defaults");
    assert_eq!(lean, full);
}

#[test]
fn the_schema_states_the_bounds_validation_enforces() {
    let schema: serde_json::Value =
        serde_json::from_str(&spec::json_schema()).expect("the schema is JSON");
    let d = &schema["definitions"];
    let hidden = &d["ArchitectureSpec"]["properties"]["hidden"];
    assert_eq!(hidden["maxItems"], spec::MAX_HIDDEN_LAYERS);
    assert_eq!(hidden["items"]["maximum"], spec::MAX_HIDDEN_WIDTH);
    assert_eq!(hidden["items"]["minimum"], 1);
    assert_eq!(schema["properties"]["replicates"]["maximum"], 1000);
    assert_eq!(
        d["DatasetSpec"]["properties"]["sessions"]["maximum"],
        1_000_000
    );
    assert_eq!(d["TestSpec"]["properties"]["runs"]["minimum"], 2);
    // Past the bound, validation refuses with the same number.
    let e = spec::parse_str(
        &std::fs::read_to_string(root().join("specs/minigolf.toml")).expect("readable"),
        "minigolf.toml",
        None,
        &["replicates=1001".to_string()],
    )
    .expect_err("over the bound");
    assert!(e.to_string().contains("at most 1000"), "{e}");
}
