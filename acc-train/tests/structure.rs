//! The crate's shape, checked on its source: burn is named only inside the burn engine, and no
//! two of its modules import each other, directly or around a circle.

use std::{
    collections::{BTreeMap, BTreeSet},
    path::{Path, PathBuf},
};

/// Every `.rs` file under `dir`.
fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(sources(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out.sort();
    out
}

/// The code of a file that builds outside tests: a `tests.rs` file (a test module of its own)
/// has none; otherwise everything before its first `#[cfg(test)]` line, comments removed.
fn non_test_code(path: &Path) -> String {
    if path.file_name().is_some_and(|n| n == "tests.rs") {
        return String::new();
    }
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .take_while(|l| l.trim() != "#[cfg(test)]")
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The positions where a path starts with `name::` (not a segment of a longer path or name).
fn path_starts(code: &str, name: &str) -> Vec<usize> {
    let pat = format!("{name}::");
    code.match_indices(&pat)
        .map(|(i, _)| i)
        .filter(|&i| !code[..i].ends_with(|c: char| c == ':' || c == '_' || c.is_alphanumeric()))
        .collect()
}

#[test]
fn burn_is_named_only_inside_the_burn_engine() {
    let engine = src().join("engines").join("burn.rs");
    let mut found = Vec::new();
    for path in sources(&src()).into_iter().filter(|p| *p != engine) {
        let code = non_test_code(&path);
        for i in path_starts(&code, "burn") {
            let line = code[..i].matches('\n').count() + 1;
            found.push(format!("{}:{line}", path.strip_prefix(src()).unwrap().display()));
        }
    }
    assert!(found.is_empty(), "burn named outside src/engines/burn.rs (non-test code): {found:?}");
}

/// The top-level module a source file belongs to (`engines/fused/mod.rs` → `engines`); `None`
/// for the crate root and the binary.
fn module_of(path: &Path) -> Option<String> {
    let rel = path.strip_prefix(src()).unwrap();
    let first = rel.components().next()?.as_os_str().to_str()?.trim_end_matches(".rs").to_string();
    (first != "lib" && first != "main").then_some(first)
}

/// The first segments of the paths after each `crate::` in `code`: `crate::a::b` gives `a`,
/// `crate::{a::b, c}` gives `a` and `c`.
fn crate_imports(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for i in path_starts(code, "crate") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let (mut depth, mut item) = (0usize, String::new());
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.insert(first_segment(&item));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                if depth == 0 {
                    item.push(c);
                }
            }
            out.insert(first_segment(&item));
        } else {
            out.insert(first_segment(rest));
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn first_segment(path: &str) -> String {
    path.trim().chars().take_while(|c| *c == '_' || c.is_alphanumeric()).collect()
}

#[test]
fn no_two_modules_import_each_other_around_a_circle() {
    let files = sources(&src());
    let modules: BTreeSet<String> = files.iter().filter_map(|p| module_of(p)).collect();
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for path in &files {
        let Some(from) = module_of(path) else { continue };
        let to = crate_imports(&non_test_code(path));
        let entry = edges.entry(from.clone()).or_default();
        entry.extend(to.into_iter().filter(|m| modules.contains(m) && *m != from));
    }
    assert!(edges.get("sac").is_some_and(|e| e.contains("run")), "the parser found no imports: {edges:?}");
    // Depth-first search for a back edge, reporting the circle it closes.
    fn visit(
        m: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = stack.iter().position(|s| s == m) {
            let mut circle = stack[at..].to_vec();
            circle.push(m.to_string());
            return Some(circle);
        }
        if done.contains(m) {
            return None;
        }
        stack.push(m.to_string());
        for next in edges.get(m).into_iter().flatten() {
            if let Some(c) = visit(next, edges, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for m in &modules {
        if let Some(circle) = visit(m, &edges, &mut Vec::new(), &mut done) {
            panic!("an import circle: {}", circle.join(" → "));
        }
    }
}

#[test]
fn the_import_parser_reads_groups_and_paths() {
    let code = "use crate::{\n    Error, agent::{Agent, UpdateStats},\n    run::{self, Mode},\n};\nlet x = crate::export::f();";
    let got: Vec<String> = crate_imports(code).into_iter().collect();
    assert_eq!(got, ["Error", "agent", "export", "run"]);
    assert_eq!(path_starts("use burn::x; self::burn::y; a_burn::z; (burn::w)", "burn").len(), 2);
}
