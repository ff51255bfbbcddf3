//! The modules of servo-model depend on each other without cycles (ARCHITECTURE.md): every
//! stage reads the stages before it, never one after it, and a parent module may use its
//! children but a child never its parent. Read from the sources: each `crate::…` and
//! `super::…` path in code (comments left out) is an edge from the file's module to the
//! longest module its path names.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a source file: `src/analysis/mod.rs` → `analysis`, `src/lib.rs` → ``.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_owned())
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts
}

/// The code of a file without its comments (line comments and doc comments).
fn code(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            // A `//` inside a string literal is rare in this crate; URLs are in comments.
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The paths after `crate::` or `super::` in `code`, brace groups expanded one level
/// (`super::{a, b::c}` gives `a` and `b::c`), as segment lists with their anchor.
fn paths(code: &str) -> Vec<(&'static str, Vec<String>)> {
    let mut out = Vec::new();
    for (anchor, key) in [("crate", "crate::"), ("super", "super::")] {
        let mut rest = code;
        while let Some(i) = rest.find(key) {
            // `super::super::` counts as one anchor per `super`.
            let before = &rest[..i];
            rest = &rest[i + key.len()..];
            if anchor == "super" && before.ends_with("super::") {
                continue;
            }
            let mut supers = 1;
            let mut tail = rest;
            while let Some(t) = tail.strip_prefix("super::") {
                supers += 1;
                tail = t;
            }
            let anchor = match (anchor, supers) {
                ("crate", _) => "crate",
                (_, 1) => "super",
                _ => "super::super",
            };
            let prefix: Vec<String> = Vec::new();
            collect(tail, prefix, anchor, &mut out);
        }
    }
    out
}

fn collect(
    tail: &str,
    prefix: Vec<String>,
    anchor: &'static str,
    out: &mut Vec<(&'static str, Vec<String>)>,
) {
    if let Some(group) = tail.strip_prefix('{') {
        let end = group.find('}').unwrap_or(group.len());
        for item in group[..end].split(',') {
            let item = item.trim();
            if !item.is_empty() {
                collect(item, prefix.clone(), anchor, out);
            }
        }
        return;
    }
    let mut segs = prefix;
    let mut t = tail;
    loop {
        let len = t
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(t.len());
        if len == 0 {
            break;
        }
        segs.push(t[..len].to_owned());
        t = &t[len..];
        match t.strip_prefix("::") {
            Some(n) if n.starts_with('{') => return collect(n, segs, anchor, out),
            Some(n) => t = n,
            None => break,
        }
    }
    if !segs.is_empty() {
        out.push((anchor, segs));
    }
}

/// The first segments of paths that start at an identifier (`name::`, not after `::`), other
/// than `crate`, `super` and `self`.
fn relative_heads(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let bytes = code.as_bytes();
    let mut i = 0;
    while let Some(j) = code[i..].find("::") {
        let end = i + j;
        let mut start = end;
        while start > 0 && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_') {
            start -= 1;
        }
        let preceded_by_path = start >= 2 && &code[start - 2..start] == "::";
        let head = &code[start..end];
        if !head.is_empty() && !preceded_by_path && !matches!(head, "crate" | "super" | "self") {
            out.insert(head.to_owned());
        }
        i = end + 2;
    }
    out
}

#[test]
fn servo_model_has_no_module_cycles() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(&src, f)).collect();
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for file in &files {
        let from = module_of(&src, file);
        let text = code(&std::fs::read_to_string(file).unwrap());
        for (anchor, segs) in paths(&text) {
            let mut base: Vec<String> = match anchor {
                "crate" => Vec::new(),
                "super" => from[..from.len().saturating_sub(1)].to_vec(),
                _ => from[..from.len().saturating_sub(2)].to_vec(),
            };
            // The longest module the path names (an item's path ends in its module).
            for s in &segs {
                let mut next = base.clone();
                next.push(s.clone());
                if modules.contains(&next) {
                    base = next;
                } else {
                    break;
                }
            }
            if base != from {
                edges.entry(from.clone()).or_default().insert(base);
            }
        }
        // Relative paths to child modules (`zeros::polynomial_roots`, `use coupling::…`).
        for child in relative_heads(&text) {
            let mut m = from.clone();
            m.push(child);
            if modules.contains(&m) {
                edges.entry(from.clone()).or_default().insert(m);
            }
        }
    }
    // Depth-first search for a cycle.
    fn visit(
        m: &Vec<String>,
        edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        match state.get(m) {
            Some(2) => return None,
            Some(1) => {
                let at = stack.iter().position(|s| s == m).unwrap_or(0);
                let mut cycle = stack[at..].to_vec();
                cycle.push(m.clone());
                return Some(cycle);
            }
            _ => {}
        }
        state.insert(m.clone(), 1);
        stack.push(m.clone());
        for n in edges.get(m).into_iter().flatten() {
            if let Some(c) = visit(n, edges, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(m.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in &modules {
        let mut stack = Vec::new();
        if let Some(cycle) = visit(m, &edges, &mut state, &mut stack) {
            let shown: Vec<String> = cycle
                .iter()
                .map(|m| {
                    if m.is_empty() {
                        "crate".to_owned()
                    } else {
                        m.join("::")
                    }
                })
                .collect();
            panic!("module cycle: {}", shown.join(" → "));
        }
    }
    // The graph is not trivially empty: the pipeline reads the stages.
    let pipeline = edges
        .get(&vec!["pipeline".to_owned()])
        .expect("pipeline's edges");
    assert!(
        pipeline.contains(&vec!["analysis".to_owned()]),
        "{pipeline:?}"
    );
    assert!(
        pipeline.contains(&vec!["formulation".to_owned()]),
        "{pipeline:?}"
    );
}
