//! Line and column everywhere: for every table of every spec in `specs/` (top-level tables,
//! nested and inline tables, each entry of an array of tables, profiles, sweeps and their
//! axes and points), a copy of the spec with one unknown key `zzz_bogus = 1` in that table
//! fails `trmeta validate` with an error at `file:line:col` of that line, with the caret.

use std::path::Path;

use toml_edit::{DocumentMut, Item, Value};

/// A step from a table to one inside it.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

/// The path of every table-like node under `item` (its own path first).
fn tables(item: &Item, at: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match item {
        Item::Table(t) => {
            out.push(at.clone());
            for (k, v) in t.iter() {
                at.push(Step::Key(k.to_string()));
                tables(v, at, out);
                at.pop();
            }
        }
        Item::ArrayOfTables(a) => {
            for (i, t) in a.iter().enumerate() {
                at.push(Step::Index(i));
                tables(&Item::Table(t.clone()), at, out);
                at.pop();
            }
        }
        Item::Value(v) => value_tables(v, at, out),
        Item::None => {}
    }
}

fn value_tables(v: &Value, at: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match v {
        Value::InlineTable(t) => {
            out.push(at.clone());
            for (k, v) in t.iter() {
                at.push(Step::Key(k.to_string()));
                value_tables(v, at, out);
                at.pop();
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                at.push(Step::Index(i));
                value_tables(v, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

/// Inserts `zzz_bogus = 1` into the table at `path`.
fn insert_bogus(doc: &mut DocumentMut, path: &[Step]) {
    fn into_item(item: &mut Item, path: &[Step]) {
        match (path.first(), item) {
            (None, Item::Table(t)) => {
                t.insert("zzz_bogus", toml_edit::value(1));
            }
            (None, Item::Value(Value::InlineTable(t))) => {
                t.insert("zzz_bogus", Value::from(1));
            }
            (Some(Step::Key(k)), Item::Table(t)) => into_item(&mut t[k.as_str()], &path[1..]),
            (Some(Step::Index(i)), Item::ArrayOfTables(a)) => {
                let t = a.get_mut(*i).expect("entry");
                let mut item = Item::Table(t.clone());
                into_item(&mut item, &path[1..]);
                *t = item.into_table().expect("a table");
            }
            (Some(_), Item::Value(v)) => into_value(v, path),
            (p, _) => panic!("no table at {p:?}"),
        }
    }
    fn into_value(v: &mut Value, path: &[Step]) {
        match (path.first(), v) {
            (None, Value::InlineTable(t)) => {
                t.insert("zzz_bogus", Value::from(1));
            }
            (Some(Step::Key(k)), Value::InlineTable(t)) => {
                into_value(t.get_mut(k).expect("key"), &path[1..])
            }
            (Some(Step::Index(i)), Value::Array(a)) => {
                into_value(a.get_mut(*i).expect("entry"), &path[1..])
            }
            (p, _) => panic!("no inline table at {p:?}"),
        }
    }
    into_item(doc.as_item_mut(), path);
}

#[test]
fn one_unknown_key_in_every_table_of_every_spec_is_located() {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs");
    let mut specs: Vec<_> = std::fs::read_dir(&root)
        .expect("specs/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    specs.sort();
    // Specs naming a model file (`model = "envs/…"`) read it next to themselves.
    let envs = dir.path().join("envs");
    std::fs::create_dir(&envs).expect("envs/");
    for e in std::fs::read_dir(root.join("envs")).expect("specs/envs/") {
        let p = e.expect("entry").path();
        std::fs::copy(&p, envs.join(p.file_name().unwrap())).expect("copy a model");
    }
    let mut checked = 0;
    let mut unlocated = Vec::new();
    for spec in &specs {
        let text = std::fs::read_to_string(spec).expect("spec");
        let doc: DocumentMut = text.parse().expect("a spec parses");
        let mut paths = Vec::new();
        tables(doc.as_item(), &mut Vec::new(), &mut paths);
        for path in paths {
            let mut bad = doc.clone();
            insert_bogus(&mut bad, &path);
            let bad = bad.to_string();
            let offset = bad.find("zzz_bogus").expect("inserted");
            let line = bad[..offset].matches('\n').count() + 1;
            let file = dir.path().join("bad.toml");
            std::fs::write(&file, &bad).expect("write");
            let v = trmeta::app::validate(&file, None, &[]);
            let errors: String = v.errors.iter().map(|(t, _)| t.as_str()).collect();
            let at = format!("{}:{line}:", file.display());
            let caret = errors
                .lines()
                .any(|l| l.contains(" | ") && l.contains("zzz_bogus"));
            if !(errors.contains(&at) && caret) {
                unlocated.push(format!("{} {path:?}:\n{errors}", spec.display()));
            }
            checked += 1;
        }
    }
    assert!(checked > 50, "only {checked} tables");
    assert!(
        unlocated.is_empty(),
        "{} of {checked} tables without file:line:col and caret:\n{}",
        unlocated.len(),
        unlocated.join("\n")
    );
}
