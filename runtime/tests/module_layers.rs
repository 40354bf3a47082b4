//! The library's modules depend on each other one way: no cycle between the top-level
//! modules of `runtime/src`, and none between the files of any one folder.
//!
//! A dependency is a `crate::a::…` path, or within a folder a `super::b::…` path or an item
//! that the folder's `mod.rs` re-exports from `b`, in code outside comments and outside the
//! `#[cfg(test)]` module at the end of a file (a unit test may reach anywhere).

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// A graph from a module name to the modules it uses, with a file that shows each edge.
type Graph = BTreeMap<String, BTreeMap<String, PathBuf>>;

/// The top-level modules, bottom up: each may use only those before it. A new module goes
/// where its dependencies put it; a dependency that points up is a cycle waiting to happen.
const LAYERS: &[&str] = &[
    "units", "clock", "npy", "bus", "robot", "audio", "spectral", "rhythm", "features", "motion",
    "retarget", "model", "eval", "retime", "sampler", "playback", "latency", "live", "render",
    "cli",
];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("readable src") {
        let path = entry.expect("dir entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without line comments, doc comments and its trailing test module.
fn code(path: &Path) -> String {
    let text = fs::read_to_string(path).expect("readable source");
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => &text[..],
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The module path of a file under `src`: `live/pipeline.rs` is `["live", "pipeline"]`.
fn module_of(path: &Path) -> Vec<String> {
    let rel = path
        .strip_prefix(src())
        .expect("under src")
        .with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts
        .last()
        .is_some_and(|p| p == "mod" || p == "lib" || p == "main")
    {
        parts.pop();
    }
    parts
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Every path that follows `prefix` in `code`, split at `::`, with `use` groups flattened
/// (`crate::a::{b, c::d}` gives `[a, b]` and `[a, c, d]`).
fn paths_after(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().next_back();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(|c| is_ident(c) || c == ':') {
            continue;
        }
        expand(rest, Vec::new(), &mut out);
    }
    out
}

fn expand(text: &str, base: Vec<String>, out: &mut Vec<Vec<String>>) {
    let text = text.trim_start();
    if let Some(group) = text.strip_prefix('{') {
        let mut depth = 0;
        let mut start = 0;
        for (i, c) in group.char_indices() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => {
                    expand(&group[start..i], base.clone(), out);
                    return;
                }
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand(&group[start..i], base.clone(), out);
                    start = i + 1;
                }
                _ => {}
            }
        }
        return;
    }
    let end = text.find(|c: char| !is_ident(c)).unwrap_or(text.len());
    if end == 0 {
        if !base.is_empty() {
            out.push(base);
        }
        return;
    }
    let mut path = base;
    path.push(text[..end].to_string());
    match text[end..].strip_prefix("::") {
        Some(next) => expand(next, path, out),
        None => out.push(path),
    }
}

/// What each folder's `mod.rs` re-exports: item name to the child module it comes from.
fn reexports(files: &[PathBuf]) -> BTreeMap<Vec<String>, BTreeMap<String, String>> {
    let mut all = BTreeMap::new();
    for file in files.iter().filter(|f| f.ends_with("mod.rs")) {
        let code = code(file);
        let mut items = BTreeMap::new();
        for path in paths_after(&code, "pub use ") {
            if let [child, .., item] = &path[..]
                && child != "crate"
                && child != "super"
                && child != "self"
            {
                items.insert(item.clone(), child.clone());
            }
        }
        all.insert(module_of(file), items);
    }
    all
}

fn graphs() -> (Graph, BTreeMap<String, Graph>) {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let reexports = reexports(&files);
    let mut top = Graph::new();
    let mut folders: BTreeMap<String, Graph> = BTreeMap::new();
    for file in &files {
        let module = module_of(file);
        let Some(own_top) = module.first() else {
            continue;
        };
        let code = code(file);
        let mut add_sibling = |parent: &[String], from: &str, to: &str| {
            if from != to && to != "self" && to != "super" {
                let folder = parent.join("/");
                folders
                    .entry(folder)
                    .or_default()
                    .entry(from.to_string())
                    .or_default()
                    .entry(to.to_string())
                    .or_insert_with(|| file.clone());
            }
        };
        for path in paths_after(&code, "crate::") {
            if &path[0] != own_top {
                top.entry(own_top.clone())
                    .or_default()
                    .entry(path[0].clone())
                    .or_insert_with(|| file.clone());
            }
            // crate::a::b… from a file of a/: a sibling edge among a's children.
            for depth in 1..module.len() {
                if path.len() > depth && path[..depth] == module[..depth] {
                    let parent = &module[..depth];
                    let to = resolve(&reexports, parent, &path[depth]);
                    add_sibling(parent, &module[depth], &to);
                }
            }
        }
        // super::b… from a file a/x.rs: x uses its sibling b (a/mod.rs has no siblings here).
        let is_mod = file.ends_with("mod.rs");
        if !is_mod && module.len() >= 2 {
            let parent = &module[..module.len() - 1];
            for path in paths_after(&code, "super::") {
                let to = resolve(&reexports, parent, &path[0]);
                add_sibling(parent, &module[module.len() - 1], &to);
            }
        }
    }
    (top, folders)
}

/// The child module that `name` in folder `parent` stands for: itself, or the child its
/// `mod.rs` re-exports it from.
fn resolve(
    reexports: &BTreeMap<Vec<String>, BTreeMap<String, String>>,
    parent: &[String],
    name: &str,
) -> String {
    reexports
        .get(parent)
        .and_then(|items| items.get(name))
        .cloned()
        .unwrap_or_else(|| name.to_string())
}

/// The cycles of `graph`, each with the edges that make it.
fn cycles(graph: &Graph) -> Vec<String> {
    // Tarjan's strongly connected components.
    struct State<'a> {
        graph: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        found: Vec<Vec<&'a str>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in s.graph.get(v).into_iter().flat_map(|e| e.keys()) {
            if !s.index.contains_key(w.as_str()) {
                visit(s, w);
                let low = s.low[v].min(s.low[w.as_str()]);
                s.low.insert(v, low);
            } else if s.on_stack.contains(w.as_str()) {
                let low = s.low[v].min(s.index[w.as_str()]);
                s.low.insert(v, low);
            }
        }
        if s.low[v] == s.index[v] {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                component.push(w);
                if w == v {
                    break;
                }
            }
            s.found.push(component);
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        found: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.found
        .into_iter()
        .filter(|c| c.len() > 1)
        .map(|c| {
            let members: BTreeSet<&str> = c.iter().copied().collect();
            let mut lines = vec![format!("{members:?}")];
            for a in &members {
                for (b, file) in &graph[*a] {
                    if members.contains(b.as_str()) {
                        lines.push(format!("  {a} -> {b} ({})", file.display()));
                    }
                }
            }
            lines.join("\n")
        })
        .collect()
}

#[test]
fn top_level_modules_have_no_cycle() {
    let (top, _) = graphs();
    let found = cycles(&top);
    assert!(found.is_empty(), "module cycles:\n{}", found.join("\n"));
}

#[test]
fn top_level_modules_use_only_the_layers_below() {
    let (top, _) = graphs();
    let rank = |m: &str| LAYERS.iter().position(|l| *l == m);
    let mut wrong = Vec::new();
    for (from, uses) in &top {
        let Some(r) = rank(from) else {
            wrong.push(format!("{from} is not in LAYERS"));
            continue;
        };
        for (to, file) in uses {
            match rank(to) {
                Some(t) if t < r => {}
                Some(_) => wrong.push(format!("{from} -> {to} ({}) points up", file.display())),
                None => wrong.push(format!(
                    "{to} (used by {}) is not in LAYERS",
                    file.display()
                )),
            }
        }
    }
    assert!(wrong.is_empty(), "layering:\n{}", wrong.join("\n"));
}

#[test]
fn files_of_a_folder_have_no_cycle() {
    let (_, folders) = graphs();
    let found: Vec<String> = folders
        .iter()
        .flat_map(|(folder, graph)| {
            cycles(graph)
                .into_iter()
                .map(move |c| format!("{folder}/: {c}"))
        })
        .collect();
    assert!(found.is_empty(), "file cycles:\n{}", found.join("\n"));
}

#[test]
fn the_checker_sees_uses_and_groups() {
    let code = "use crate::a::{b::{C, d}, e};\nlet x = super::f::g();\nfoo::crate::h";
    let crate_paths = paths_after(code, "crate::");
    assert_eq!(
        crate_paths,
        vec![
            vec!["a".to_string(), "b".into(), "C".into()],
            vec!["a".to_string(), "b".into(), "d".into()],
            vec!["a".to_string(), "e".into()],
        ]
    );
    assert_eq!(
        paths_after(code, "super::"),
        vec![vec!["f".to_string(), "g".into()]]
    );
    let mut graph = Graph::new();
    graph
        .entry("a".into())
        .or_default()
        .insert("b".into(), "x.rs".into());
    graph
        .entry("b".into())
        .or_default()
        .insert("a".into(), "y.rs".into());
    graph
        .entry("c".into())
        .or_default()
        .insert("a".into(), "z.rs".into());
    let found = cycles(&graph);
    assert_eq!(found.len(), 1);
    assert!(found[0].contains("a -> b (x.rs)") && found[0].contains("b -> a (y.rs)"));
}
