//! The house's structure, read from its `use` lines: no import circle between
//! modules, and no module importing from a layer above its own.
//!
//! The layers are the ones `src/lib.rs`'s module map names, lowest first. The
//! test reads every `.rs` file under `src/` as text (unit-test modules and
//! comments left out), resolves each `crate::…`, `super::…` and `self::…` path
//! to the deepest module it names, and checks the resulting graph. A new
//! top-level module must be given a layer here, so its place is a decision.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first. A module may import modules of lower layers and of
/// its own layer (without a circle), never of a higher one.
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["components"],
    &["scene", "personality"],
    &["path", "frame", "frozen"],
    &["reward", "sfm"],
    &["optimizer", "repair", "polish", "escape", "berth"],
    &["api"],
    &["plan", "candidates"],
    &["policy"],
    &["distribution", "plot"],
    &["eval"],
    &["train"],
    &["server"],
    &["cli"],
];

/// A module's path below the crate root, e.g. `["policy", "card"]`.
type ModPath = Vec<String>;

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every library module with its file (`main.rs` is the binary, not a module).
fn modules() -> BTreeMap<ModPath, PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push(p);
            }
        }
    }
    let root = src_dir();
    let mut files = Vec::new();
    walk(&root, &mut files);
    files
        .into_iter()
        .filter(|f| f != &root.join("main.rs"))
        .map(|f| {
            let rel = f.strip_prefix(&root).unwrap().with_extension("");
            let mut parts: ModPath = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
                parts.pop();
            }
            (parts, f)
        })
        .collect()
}

/// The file's code without its unit-test module and without comments.
fn code_of(file: &Path) -> String {
    let text = std::fs::read_to_string(file).unwrap();
    let mut code = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]")
            && lines
                .peek()
                .is_some_and(|n| n.trim_start().starts_with("mod tests"))
        {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        code.push_str(line.split(" //").next().unwrap());
        code.push('\n');
    }
    code
}

/// Expands a `use` tree (`a::{b, c::{d, e}}`) into its paths.
fn expand_use(tree: &str) -> Vec<String> {
    let tree: String = tree.chars().filter(|c| !c.is_whitespace()).collect();
    let Some(open) = tree.find('{') else {
        return vec![tree];
    };
    let (prefix, inner) = (&tree[..open], &tree[open + 1..tree.len() - 1]);
    let (mut items, mut depth, mut cur) = (Vec::new(), 0, String::new());
    for ch in inner.chars() {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(std::mem::take(&mut cur));
                continue;
            }
            _ => {}
        }
        cur.push(ch);
    }
    items.push(cur);
    items
        .into_iter()
        .filter(|i| !i.is_empty())
        .flat_map(|i| expand_use(&format!("{prefix}{i}")))
        .collect()
}

/// Every `crate::`/`super::`/`self::` path the code names, in `use` trees and inline.
fn named_paths(code: &str) -> Vec<String> {
    let mut paths = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("use ") {
        let before = rest[..i].chars().last();
        rest = &rest[i + 4..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let end = rest.find(';').unwrap_or(rest.len());
        let tree = &rest[..end];
        if ["crate::", "super::", "self::"]
            .iter()
            .any(|p| tree.trim_start().starts_with(p))
        {
            paths.extend(expand_use(tree));
        }
    }
    let bytes = code.as_bytes();
    for prefix in ["crate::", "super::"] {
        for (i, _) in code.match_indices(prefix) {
            if i > 0
                && (bytes[i - 1].is_ascii_alphanumeric()
                    || bytes[i - 1] == b'_'
                    || bytes[i - 1] == b':')
            {
                continue;
            }
            let end = code[i..]
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .map_or(code.len(), |e| i + e);
            paths.push(code[i..end].trim_end_matches(':').to_string());
        }
    }
    paths
}

/// The deepest known module a path names, seen from module `from`.
fn resolve(from: &ModPath, path: &str, known: &BTreeSet<ModPath>) -> Option<ModPath> {
    let mut segs = path.split("::").filter(|s| !s.is_empty()).peekable();
    let mut full: ModPath = match segs.peek().copied() {
        Some("crate") => {
            segs.next();
            Vec::new()
        }
        Some("super" | "self") => from.clone(),
        _ => return None,
    };
    while let Some(s @ ("super" | "self")) = segs.peek().copied() {
        if s == "super" {
            full.pop();
        }
        segs.next();
    }
    full.extend(segs.map(str::to_string));
    (1..=full.len())
        .rev()
        .map(|k| full[..k].to_vec())
        .find(|cand| known.contains(cand))
}

/// Module → the modules it imports (never itself, its ancestors or descendants).
fn import_graph() -> BTreeMap<ModPath, BTreeSet<ModPath>> {
    let mods = modules();
    let known: BTreeSet<ModPath> = mods.keys().cloned().collect();
    mods.iter()
        .map(|(m, file)| {
            let targets = named_paths(&code_of(file))
                .iter()
                .filter_map(|p| resolve(m, p, &known))
                .filter(|t| !t.starts_with(m) && !m.starts_with(t))
                .collect();
            (m.clone(), targets)
        })
        .collect()
}

fn layer_of(m: &ModPath) -> Option<usize> {
    let top = m.first()?;
    LAYERS.iter().position(|l| l.contains(&top.as_str()))
}

fn show(m: &ModPath) -> String {
    m.join("::")
}

/// Modules from which `to` can be reached again from `from` (a circle), by depth-first search.
fn circle_through(
    graph: &BTreeMap<ModPath, BTreeSet<ModPath>>,
    from: &ModPath,
    to: &ModPath,
) -> Option<Vec<ModPath>> {
    let mut stack = vec![(from.clone(), vec![from.clone()])];
    let mut seen = BTreeSet::new();
    while let Some((m, trail)) = stack.pop() {
        for next in graph.get(&m).into_iter().flatten() {
            if next == to {
                return Some(trail.clone());
            }
            if seen.insert(next.clone()) {
                let mut t = trail.clone();
                t.push(next.clone());
                stack.push((next.clone(), t));
            }
        }
    }
    None
}

#[test]
fn no_module_imports_from_a_higher_layer() {
    let graph = import_graph();
    let mut wrong = Vec::new();
    for (m, targets) in &graph {
        if m.is_empty() {
            continue;
        }
        let layer = layer_of(m)
            .unwrap_or_else(|| panic!("module `{}` has no layer: give it one in LAYERS", show(m)));
        for t in targets {
            if layer_of(t).is_some_and(|l| l > layer) {
                wrong.push(format!(
                    "{} imports {} from a higher layer",
                    show(m),
                    show(t)
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn no_two_modules_import_each_other_through_any_circle() {
    let graph = import_graph();
    let mut circles = BTreeSet::new();
    for (m, targets) in &graph {
        for t in targets {
            if let Some(back) = circle_through(&graph, t, m) {
                // Each circle once: rotated to start at its smallest module.
                let mut names: Vec<String> = std::iter::once(m).chain(&back).map(show).collect();
                let first = (0..names.len()).min_by_key(|&i| &names[i]).unwrap();
                names.rotate_left(first);
                circles.insert(format!("{} -> {}", names.join(" -> "), names[0]));
            }
        }
    }
    let circles: Vec<String> = circles.into_iter().collect();
    assert!(
        circles.is_empty(),
        "import circles:\n{}",
        circles.join("\n")
    );
}

#[test]
fn the_reader_sees_a_circle_and_an_upward_import_when_there_is_one() {
    // The parser itself: a use tree, an inline path and `super` are all read.
    let code = "use crate::{a::{B, c::D}, e};\nfn f() { crate::g::h(); super::k::L; }\n";
    let paths = named_paths(code);
    for p in [
        "crate::a::B",
        "crate::a::c::D",
        "crate::e",
        "crate::g::h",
        "super::k::L",
    ] {
        assert!(paths.iter().any(|q| q == p), "{p} not read from {paths:?}");
    }
    let known: BTreeSet<ModPath> = [
        vec!["x".into()],
        vec!["x".into(), "y".into()],
        vec!["k".into()],
    ]
    .into_iter()
    .collect();
    let from: ModPath = vec!["x".into(), "y".into()];
    assert_eq!(
        resolve(&from, "super::super::k::L", &known),
        Some(vec!["k".into()])
    );
    assert_eq!(resolve(&from, "crate::x::y::Z", &known), Some(from.clone()));
    let mut g = BTreeMap::new();
    g.insert(
        vec!["a".to_string()],
        BTreeSet::from([vec!["b".to_string()]]),
    );
    g.insert(
        vec!["b".to_string()],
        BTreeSet::from([vec!["a".to_string()]]),
    );
    assert!(circle_through(&g, &vec!["b".to_string()], &vec!["a".to_string()]).is_some());
}
