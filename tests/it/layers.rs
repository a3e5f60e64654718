//! The library's top-level modules form no cycle: each names only modules
//! below it (`crate::X` paths in its files), so a reader can follow a tick
//! from a DDS sample to a published command from the bottom up. `config`,
//! `msg`, `clock` and `files` are leaves; `model` reads its file through
//! `config` and uses nothing else.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Top-level module -> the top-level modules its files name.
fn uses() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut graph = BTreeMap::new();
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        if ["lib", "main", "cli"].contains(&name.as_str()) {
            continue; // the crate root and the binary sit above everything
        }
        let mut text = String::new();
        read_all(&path, &mut text);
        let mut used = BTreeSet::new();
        for (i, _) in text.match_indices("crate::") {
            let rest = &text[i + "crate::".len()..];
            let module: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !module.is_empty() && module != name {
                used.insert(module);
            }
        }
        graph.insert(name, used);
    }
    graph
}

fn read_all(path: &Path, out: &mut String) {
    if path.is_dir() {
        for entry in std::fs::read_dir(path).unwrap() {
            read_all(&entry.unwrap().path(), out);
        }
    } else if path.extension().is_some_and(|e| e == "rs") {
        let text = std::fs::read_to_string(path).unwrap();
        // A file's unit tests (its trailing `#[cfg(test)]` module) may use
        // what the code may not: they are not part of the layering.
        let code = text.split("\n#[cfg(test)]\nmod tests").next().unwrap_or("");
        out.push_str(code);
    }
}

/// A cycle through `at`, if one exists (depth-first).
fn cycle(
    graph: &BTreeMap<String, BTreeSet<String>>,
    at: &str,
    path: &mut Vec<String>,
) -> Option<Vec<String>> {
    if let Some(i) = path.iter().position(|m| m == at) {
        let mut c = path[i..].to_vec();
        c.push(at.to_string());
        return Some(c);
    }
    path.push(at.to_string());
    for next in graph.get(at).into_iter().flatten() {
        if let Some(c) = cycle(graph, next, path) {
            return Some(c);
        }
    }
    path.pop();
    None
}

#[test]
fn top_level_modules_form_no_cycle() {
    let graph = uses();
    assert!(graph.contains_key("ros") && graph.contains_key("decision"));
    for module in graph.keys() {
        if let Some(c) = cycle(&graph, module, &mut Vec::new()) {
            panic!("modules form a cycle: {}", c.join(" -> "));
        }
    }
}

#[test]
fn the_configuration_and_the_messages_are_leaves() {
    let graph = uses();
    for leaf in ["config", "msg", "clock", "files"] {
        assert_eq!(graph[leaf], BTreeSet::new(), "{leaf} uses other modules");
    }
    assert_eq!(
        graph["model"],
        BTreeSet::from(["config".to_string()]),
        "the model uses more than its configuration"
    );
}

/// Within each top-level module, its files -> the sibling files they name
/// (`super::x`, `crate::top::x`); `mod.rs`, the parent, is left out.
fn sibling_uses(top: &str) -> BTreeMap<String, BTreeSet<String>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(top);
    let mut files = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        if name != "mod" && (path.is_dir() || path.extension().is_some_and(|e| e == "rs")) {
            files.push((name, path));
        }
    }
    let mut graph = BTreeMap::new();
    for (name, path) in &files {
        let mut text = String::new();
        read_all(path, &mut text);
        let mut used = BTreeSet::new();
        for prefix in ["super::".to_string(), format!("crate::{top}::")] {
            for (i, _) in text.match_indices(prefix.as_str()) {
                let rest = &text[i + prefix.len()..];
                let module: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if module != *name && files.iter().any(|(n, _)| *n == module) {
                    used.insert(module);
                }
            }
        }
        graph.insert(name.clone(), used);
    }
    graph
}

/// The comparison's files among themselves (the sweep runs what `runs`
/// describes, and not the other way round), and the node's and the
/// learners' likewise.
#[test]
fn the_files_of_a_module_form_no_cycle() {
    for top in [
        "compare", "learn", "ros", "decision", "bag", "policy", "eval",
    ] {
        let graph = sibling_uses(top);
        assert!(graph.len() > 1, "{top} has no files");
        for module in graph.keys() {
            if let Some(c) = cycle(&graph, module, &mut Vec::new()) {
                panic!("{top}: files form a cycle: {}", c.join(" -> "));
            }
        }
    }
}

#[test]
fn the_cycle_finder_finds_one() {
    let mut graph = BTreeMap::new();
    graph.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    graph.insert("b".to_string(), BTreeSet::from(["a".to_string()]));
    assert_eq!(
        cycle(&graph, "a", &mut Vec::new()).unwrap(),
        ["a", "b", "a"]
    );
}
