//! ARCHITECTURE.md is the map, and this test keeps it true: every room under `src/` has a row
//! in its room table, every row names files that exist, a room uses only the rooms its row
//! says it may use, and the rooms form no import cycle. Beyond the table: results flow
//! report → analysis → stats and lower rooms never look up, and no source file holds more
//! than 600 lines before its tests.
//!
//! A *room* is a top-level module (`src/plan/`, `src/seed.rs`); it *uses* another when one of
//! its files names `crate::<other>` (or `trmeta::<other>` in `main.rs`), comments excluded.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The room a source file belongs to: `src/plan/keys.rs` → `plan`, `src/seed.rs` → `seed`.
fn room_of(rel: &Path) -> String {
    let mut parts = rel.components().skip(1); // "src"
    let first = parts
        .next()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .unwrap_or_default();
    first.trim_end_matches(".rs").to_string()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = fs::read_dir(dir)
        .expect("readable dir")
        .map(|e| e.expect("entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without `//` comments (doc comments included) and without its
/// `#[cfg(test)]` module (tests may reach anywhere).
fn code(text: &str) -> String {
    let body = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    body.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The rooms a file's code names as `crate::<room>` / `trmeta::<room>`, including the grouped
/// form `use crate::{a, b::c}`.
fn uses(code: &str, rooms: &BTreeSet<String>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for prefix in ["crate::", "trmeta::"] {
        let mut rest = code;
        while let Some(i) = rest.find(prefix) {
            rest = &rest[i + prefix.len()..];
            let names: Vec<String> = if let Some(group) = rest.strip_prefix('{') {
                let end = group.find('}').unwrap_or(group.len());
                group[..end]
                    .split(',')
                    .map(|s| s.trim().split("::").next().unwrap_or("").to_string())
                    .collect()
            } else {
                let end = rest
                    .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .unwrap_or(rest.len());
                vec![rest[..end].to_string()]
            };
            out.extend(names.into_iter().filter(|n| rooms.contains(n)));
        }
    }
    out
}

/// Room table rows: (room, paths named in the first column, rooms in the "may use" column;
/// `None` when the column says "everything").
type Row = (String, Vec<String>, Option<BTreeSet<String>>);

fn table(rooms: &BTreeSet<String>) -> Vec<Row> {
    let text = fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let section = text
        .split("\n## Rooms")
        .nth(1)
        .expect("a `## Rooms` section")
        .split("\n## ")
        .next()
        .unwrap_or("");
    let mut rows = Vec::new();
    for line in section.lines().filter(|l| l.starts_with("| `src/")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let path_cell = cells.get(1).copied().unwrap_or("");
        let paths: Vec<String> = path_cell
            .split('`')
            .filter(|p| p.starts_with("src/"))
            .map(str::to_string)
            .collect();
        let room = paths
            .first()
            .map(|p| room_of(Path::new(p.trim_end_matches('/'))))
            .unwrap_or_default();
        let column = cells.get(3).copied().unwrap_or("");
        let may_use: BTreeSet<String> = column
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .filter(|w| rooms.contains(*w))
            .map(str::to_string)
            .collect();
        let everything = column.contains("everything");
        rows.push((room, paths, (!everything).then_some(may_use)));
    }
    rows
}

/// `src/report/{stats,fmt}.rs` → `src/report/stats.rs`, `src/report/fmt.rs`.
fn expand(path: &str) -> Vec<String> {
    match (path.find('{'), path.find('}')) {
        (Some(a), Some(b)) if a < b => path[a + 1..b]
            .split(',')
            .map(|m| format!("{}{}{}", &path[..a], m.trim(), &path[b + 1..]))
            .collect(),
        _ => vec![path.to_string()],
    }
}

#[test]
fn the_room_table_matches_the_files_and_rooms_use_only_what_it_allows() {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let rel = |p: &PathBuf| p.strip_prefix(root()).expect("under root").to_path_buf();
    let rooms: BTreeSet<String> = files
        .iter()
        .map(|p| room_of(&rel(p)))
        .filter(|r| r != "lib")
        .collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let room = room_of(&rel(f));
        if room == "lib" {
            continue;
        }
        let text = fs::read_to_string(f).expect("readable");
        let mut used = uses(&code(&text), &rooms);
        used.remove(&room);
        graph.entry(room).or_default().extend(used);
    }

    let rows = table(&rooms);
    let mut problems = Vec::new();
    // A room may have several rows (one per part); what it may use is their union.
    let mut allowed: BTreeMap<String, Option<BTreeSet<String>>> = BTreeMap::new();
    for (room, paths, may_use) in &rows {
        for p in paths.iter().flat_map(|p| expand(p)) {
            if !root().join(&p).exists() {
                problems.push(format!("ARCHITECTURE.md names `{p}`, which does not exist"));
            }
        }
        let entry = allowed
            .entry(room.clone())
            .or_insert_with(|| Some(BTreeSet::new()));
        match (entry.as_mut(), may_use) {
            (Some(set), Some(m)) => set.extend(m.iter().cloned()),
            _ => *entry = None,
        }
    }
    for (room, used) in &graph {
        match allowed.get(room) {
            None => problems.push(format!("room `{room}` has no row in ARCHITECTURE.md")),
            Some(None) => {} // "everything"
            Some(Some(ok)) => {
                for u in used.difference(ok) {
                    problems.push(format!(
                        "room `{room}` uses `{u}`, which its row does not allow"
                    ));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn rooms_form_no_import_cycle() {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let rel = |p: &PathBuf| p.strip_prefix(root()).expect("under root").to_path_buf();
    let rooms: BTreeSet<String> = files.iter().map(|p| room_of(&rel(p))).collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let room = room_of(&rel(f));
        let text = fs::read_to_string(f).expect("readable");
        let mut used = uses(&code(&text), &rooms);
        used.remove(&room);
        used.remove("lib");
        graph.entry(room).or_default().extend(used);
    }
    graph.remove("lib");
    graph.remove("main");
    // Depth-first search for a back edge; report the cycle's path.
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = path.iter().position(|p| p == m).unwrap_or(0);
                    let mut cycle = path[start..].to_vec();
                    cycle.push(m.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, &graph, &mut state, &mut Vec::new()) {
                panic!("import cycle between rooms: {}", c.join(" → "));
            }
        }
    }
}

/// The rooms of a code base's files and what each uses, `lib` and `main` included.
fn room_graph() -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let rel = |p: &PathBuf| p.strip_prefix(root()).expect("under root").to_path_buf();
    let rooms: BTreeSet<String> = files.iter().map(|p| room_of(&rel(p))).collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let room = room_of(&rel(f));
        let text = fs::read_to_string(f).expect("readable");
        let mut used = uses(&code(&text), &rooms);
        used.remove(&room);
        graph.entry(room).or_default().extend(used);
    }
    graph
}

/// The directions the results take, stated once more than the table does (a row can be widened
/// by mistake; these cannot without editing this test): the report renders the analysis, the
/// analysis decides on the statistics, and never the other way; the statistics and every lower
/// room know nothing of specs, the app, the report or the analysis.
#[test]
fn results_flow_report_to_analysis_to_stats_and_lower_rooms_never_look_up() {
    let graph = room_graph();
    let used = |room: &str| graph.get(room).cloned().unwrap_or_default();
    let mut problems = Vec::new();
    let mut forbid = |room: &str, above: &[&str]| {
        for a in above {
            if used(room).contains(*a) {
                problems.push(format!("room `{room}` uses `{a}`"));
            }
        }
    };
    // stats: pure numerics on slices.
    forbid(
        "stats",
        &[
            "analysis",
            "report",
            "app",
            "spec",
            "experiment",
            "outcome",
            "plan",
            "engine",
            "stages",
            "store",
            "dirset",
            "golden",
            "session",
        ],
    );
    // analysis: no formatting, no files, nothing above it.
    forbid(
        "analysis",
        &[
            "report", "app", "golden", "spec", "store", "dirset", "engine", "plan", "stages",
        ],
    );
    // Lower rooms never import what reads specs, runs commands or renders results.
    for lower in [
        "numeric",
        "rng",
        "seed",
        "batch",
        "json_f64",
        "env",
        "policy",
        "rollout",
        "trpo",
        "metafeatures",
        "fqi",
        "session",
        "stats",
    ] {
        forbid(
            lower,
            &["spec", "app", "report", "analysis", "golden", "main"],
        );
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    // And the rooms that must exist for the sentence above to mean something do.
    for room in ["stats", "analysis", "report"] {
        assert!(graph.contains_key(room), "no room `{room}`");
    }
    assert!(
        used("report").contains("analysis"),
        "the report renders the analysis"
    );
    assert!(
        used("analysis").contains("stats"),
        "the analysis computes with stats"
    );
}

/// The most lines a source file may hold before its `#[cfg(test)]` module.
const MAX_CODE_LINES: usize = 600;

/// Lines of a file before its first top-level `#[cfg(test)]` (the whole file without one).
fn code_lines(text: &str) -> usize {
    text.lines()
        .take_while(|l| !l.starts_with("#[cfg(test)]"))
        .count()
}

#[test]
fn no_source_file_holds_more_than_600_lines_of_code() {
    assert_eq!(code_lines("a\nb\n#[cfg(test)]\nmod tests {}\n"), 2);
    assert_eq!(code_lines("a\nb\nc\n"), 3);
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = code_lines(&fs::read_to_string(f).expect("readable"));
            let rel = f.strip_prefix(root()).expect("under root").display();
            (n > MAX_CODE_LINES).then(|| format!("{rel}: {n} lines before its tests"))
        })
        .collect();
    assert!(long.is_empty(), "{}", long.join("\n"));
}
