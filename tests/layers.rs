//! The crate reads as layers from the ground up (ARCHITECTURE.md): no module reaches, through
//! `crate::` paths in its code, a module that reaches it back. A module and its own submodules
//! are one unit here (a parent holds its children).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// `src/a/b.rs` and `src/a/b/mod.rs` as `a::b`.
fn module_of(path: &Path, src: &Path) -> String {
    let rel = path.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts.join("::")
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Each module's `crate::` dependencies on modules that are neither its ancestors nor its
/// descendants: code lines only (no comments, no unit tests).
fn dependencies() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = vec![];
    rust_files(&src, &mut files);
    let modules: BTreeMap<String, String> = files
        .iter()
        .map(|f| (module_of(f, &src), std::fs::read_to_string(f).unwrap()))
        .collect();
    let related = |a: &str, b: &str| {
        a == b || a.starts_with(&format!("{b}::")) || b.starts_with(&format!("{a}::"))
    };
    let mut deps = BTreeMap::new();
    for (module, text) in &modules {
        let code = text.split("#[cfg(test)]\nmod tests").next().unwrap();
        let mut to = BTreeSet::new();
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for (at, _) in line.match_indices("crate::") {
                let path: Vec<&str> = line[at + 7..]
                    .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                    .next()
                    .unwrap()
                    .split("::")
                    .filter(|p| !p.is_empty())
                    .collect();
                let target = (1..=path.len())
                    .rev()
                    .map(|k| path[..k].join("::"))
                    .find(|m| modules.contains_key(m));
                if let Some(target) = target.filter(|t| !related(module, t)) {
                    to.insert(target);
                }
            }
        }
        deps.insert(module.clone(), to);
    }
    deps
}

/// A cycle through `start`, if there is one.
fn cycle_through(deps: &BTreeMap<String, BTreeSet<String>>, start: &str) -> Option<Vec<String>> {
    let mut stack = vec![(start.to_string(), vec![start.to_string()])];
    let mut seen = BTreeSet::new();
    while let Some((at, path)) = stack.pop() {
        for next in &deps[&at] {
            if next == start {
                return Some(path);
            }
            if seen.insert(next.clone()) {
                let mut longer = path.clone();
                longer.push(next.clone());
                stack.push((next.clone(), longer));
            }
        }
    }
    None
}

#[test]
fn no_module_reaches_a_module_that_reaches_it_back() {
    let deps = dependencies();
    // The layers the issue of the cycle named are all here, and see their dependencies.
    for m in [
        "plan", "topp", "eval", "layout", "error", "contract", "io::job",
    ] {
        assert!(deps.contains_key(m), "{m}");
    }
    assert!(deps["topp"].contains("eval") && deps["plan"].contains("topp"));
    // The GPU fills the output types without the reference it is checked against.
    for gpu in deps.keys().filter(|m| m.starts_with("gpu")) {
        assert!(!deps[gpu].contains("eval"), "{gpu} -> eval");
    }
    let cycles: Vec<Vec<String>> = deps
        .keys()
        .filter_map(|m| cycle_through(&deps, m))
        .collect();
    assert!(cycles.is_empty(), "cycles: {cycles:?}");
}

#[test]
fn the_check_finds_a_cycle_where_there_is_one() {
    let mut deps = dependencies();
    // What the crate was before the layout left plan.rs: eval read the plan.
    deps.get_mut("eval").unwrap().insert("plan".into());
    assert!(cycle_through(&deps, "eval").is_some());
}
