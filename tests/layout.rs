//! The code's shape holds: neither path imports the other, the top-level modules import each
//! other without a circle, and no source file grows past 500 lines.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The lines of a Rust file that are code (comment lines left out).
fn code_lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .map(String::from)
        .collect()
}

/// The top-level module a file of `src/` belongs to (None for lib.rs and the binary).
fn module_of(path: &Path) -> Option<String> {
    let rel = path.strip_prefix(src()).unwrap();
    let first = rel
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .to_string();
    let name = first.trim_end_matches(".rs").to_string();
    (!["lib", "bin"].contains(&name.as_str())).then_some(name)
}

/// The modules `line` names as `crate::NAME`, including `crate::{a::…, b}` groups.
fn crate_paths(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    for part in line.split("crate::").skip(1) {
        if let Some(group) = part.strip_prefix('{') {
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            for item in inner.split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                out.push(name);
            }
        } else {
            out.push(
                part.chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect(),
            );
        }
    }
    out
}

/// Which top-level modules each one imports.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for path in common::walk(&src()) {
        let Some(module) = module_of(&path) else {
            continue;
        };
        let entry = graph.entry(module.clone()).or_default();
        for line in code_lines(&path) {
            for name in crate_paths(&line) {
                if name != module && !name.is_empty() {
                    entry.insert(name);
                }
            }
        }
    }
    graph
}

#[test]
fn neither_path_imports_the_other() {
    let graph = imports();
    assert!(
        !graph["gpu"].contains("cpu"),
        "src/gpu imports src/cpu: {:?}",
        graph["gpu"]
    );
    assert!(
        !graph["cpu"].contains("gpu"),
        "src/cpu imports src/gpu: {:?}",
        graph["cpu"]
    );
    // The scan sees imports: the GPU path does use the shared core.
    assert!(graph["gpu"].contains("step_rules") && graph["cpu"].contains("step_rules"));
}

#[test]
fn the_top_level_modules_import_each_other_without_a_circle() {
    let graph = imports();
    assert!(graph.len() > 15, "modules: {:?}", graph.keys());
    // Depth-first search for a back edge.
    fn visit<'a>(
        node: &'a str,
        graph: &'a BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<&'a str, bool>,
        path: &mut Vec<&'a str>,
    ) {
        match state.get(node) {
            Some(true) => return,
            Some(false) => panic!("import circle: {} → {node}", path.join(" → ")),
            None => {}
        }
        state.insert(node, false);
        path.push(node);
        for next in graph.get(node).into_iter().flatten() {
            if graph.contains_key(next) {
                visit(next, graph, state, path);
            }
        }
        path.pop();
        state.insert(node, true);
    }
    let mut state = BTreeMap::new();
    for node in graph.keys() {
        visit(node, &graph, &mut state, &mut Vec::new());
    }
}

#[test]
fn no_source_file_is_over_500_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = common::walk(&src());
    files.extend(common::walk(&root.join("shaders")));
    for path in files {
        let lines = std::fs::read_to_string(&path).unwrap().lines().count();
        assert!(lines <= 500, "{} has {lines} lines", path.display());
    }
}
