//! Import circles between the modules of one crate: a module that imports
//! (through `use crate::…`, `use super::…` or a `crate::…` path in code)
//! a module that imports it back, directly or around a longer circle. Doc
//! comments and the `#[cfg(test)] mod tests` block at the end of a file are
//! not read: a doc link or a test is no import. The test below keeps every
//! crate of the repository free of them (docs/design.md, "The house").

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module's path inside its crate (`["fixed", "kernel"]`; the root is empty).
type ModulePath = Vec<String>;

/// Every `.rs` file under `src`, by module path.
fn modules(src: &Path) -> std::io::Result<BTreeMap<ModulePath, PathBuf>> {
    let mut out = BTreeMap::new();
    let mut dirs = vec![src.to_path_buf()];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir)? {
            let path = entry?.path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let rel = path.strip_prefix(src).unwrap_or(&path).with_extension("");
                let mut parts: ModulePath = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
                if parts.first().is_some_and(|p| p == "bin") {
                    continue; // binaries are crates of their own
                }
                if parts.last().is_some_and(|p| p == "mod" || p == "lib" || p == "main") {
                    parts.pop();
                }
                out.insert(parts, path);
            }
        }
    }
    Ok(out)
}

/// The code of a file without comment lines and without its trailing test module.
fn code(text: &str) -> String {
    let text = text.split("#[cfg(test)]\nmod tests").next().unwrap_or(text);
    text.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n")
}

/// The module paths `text` (the file of module `module`) names: each
/// `crate::a::b…` and `super::…` path, resolved against `module`.
fn named_paths(module: &[String], text: &str) -> Vec<ModulePath> {
    let mut out = Vec::new();
    for prefix in ["crate::", "super::"] {
        let mut rest = text;
        while let Some(i) = rest.find(prefix) {
            let before = rest[..i].chars().next_back();
            let after = &rest[i + prefix.len()..];
            rest = after;
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue; // part of a longer path or name
            }
            let path: String = after.chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':').collect();
            let mut segments = path.split("::").filter(|s| !s.is_empty()).peekable();
            let mut full: ModulePath = if prefix == "crate::" {
                Vec::new()
            } else {
                // `super` is the parent module, for `x.rs` and `x/mod.rs` alike.
                let mut base = module.to_vec();
                base.pop();
                while segments.peek() == Some(&"super") {
                    segments.next();
                    base.pop();
                }
                base
            };
            full.extend(segments.map(str::to_owned));
            out.push(full);
        }
    }
    out
}

/// Which modules each module imports.
fn import_graph(src: &Path) -> std::io::Result<BTreeMap<ModulePath, BTreeSet<ModulePath>>> {
    let mods = modules(src)?;
    let mut graph = BTreeMap::new();
    for (module, file) in &mods {
        let text = code(&std::fs::read_to_string(file)?);
        let mut targets = BTreeSet::new();
        for path in named_paths(module, &text) {
            // The longest prefix that is a module of this crate.
            let target = (0..=path.len()).rev().map(|k| path[..k].to_vec()).find(|p| mods.contains_key(p));
            if let Some(t) = target.filter(|t| t != module) {
                targets.insert(t);
            }
        }
        graph.insert(module.clone(), targets);
    }
    Ok(graph)
}

/// The import circles under `src`, each as its modules (`a/b`, the root as `crate`).
pub fn circles(src: &Path) -> std::io::Result<Vec<Vec<String>>> {
    let graph = import_graph(src)?;
    let name = |m: &ModulePath| if m.is_empty() { "crate".to_owned() } else { m.join("/") };
    let mut found = BTreeSet::new();
    for start in graph.keys() {
        // Depth-first from `start`, for paths back to it.
        let mut stack = vec![(start.clone(), vec![start.clone()])];
        let mut seen = BTreeSet::new();
        while let Some((at, path)) = stack.pop() {
            for next in graph.get(&at).into_iter().flatten() {
                if next == start {
                    let mut circle: Vec<String> = path.iter().map(name).collect();
                    circle.sort();
                    found.insert(circle);
                } else if seen.insert(next.clone()) {
                    let mut longer = path.clone();
                    longer.push(next.clone());
                    stack.push((next.clone(), longer));
                }
            }
        }
    }
    Ok(found.into_iter().collect())
}

/// Items the crate root defines itself (not re-exports) that a child
/// module imports, as `(module, item)`: a root is a face, and its children
/// must not stand on it.
pub fn root_items_imported(src: &Path) -> std::io::Result<Vec<(String, String)>> {
    let mods = modules(src)?;
    let Some(root_file) = mods.get(&Vec::new()) else { return Ok(Vec::new()) };
    let root = code(&std::fs::read_to_string(root_file)?);
    let defines = |name: &str| {
        ["const ", "static ", "fn ", "struct ", "enum ", "type ", "trait ", "macro_rules! "]
            .iter()
            .any(|kw| root.contains(&format!("{kw}{name}")))
    };
    let mut out = BTreeSet::new();
    for (module, file) in mods.iter().filter(|(m, _)| !m.is_empty()) {
        let text = code(&std::fs::read_to_string(file)?);
        for path in named_paths(module, &text) {
            if let [item] = path.as_slice() {
                if !mods.contains_key(&path) && defines(item) {
                    out.insert((module.join("/"), item.clone()));
                }
            }
        }
    }
    Ok(out.into_iter().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_crate_has_an_import_circle() {
        let root = crate::repo::root();
        let crates = crate::house::crates(&root).unwrap();
        let mut checked = 0;
        for c in &crates {
            let src = root.join(&c.folder).join("src");
            if src.is_dir() {
                let circles = circles(&src).unwrap();
                assert!(circles.is_empty(), "{}: import circles {circles:?}", c.name);
                let on_root = root_items_imported(&src).unwrap();
                assert!(on_root.is_empty(), "{}: children import the root's own items {on_root:?}", c.name);
                checked += 1;
            }
        }
        assert!(checked >= 10, "only {checked} crates checked");
    }

    #[test]
    fn a_circle_is_found() {
        let dir = std::env::temp_dir().join(format!("xtask-imports-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("fixed")).unwrap();
        std::fs::write(dir.join("lib.rs"), "pub mod a;\npub mod fixed;\npub const X: u8 = 1;\n").unwrap();
        std::fs::write(dir.join("a.rs"), "//! [`crate::fixed`] is only a doc link\nuse crate::fixed::k::Y;\n").unwrap();
        std::fs::write(dir.join("fixed/mod.rs"), "pub mod k;\n").unwrap();
        std::fs::write(dir.join("fixed/k.rs"), "pub const Y: u8 = super::super::a::Z + crate::X;\n").unwrap();
        let found = circles(&dir).unwrap();
        let on_root = root_items_imported(&dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        // k names `super::super::a` (a) and `crate::X` (the root, which imports nothing).
        assert_eq!(found, vec![vec!["a".to_owned(), "fixed/k".to_owned()]]);
        assert_eq!(on_root, vec![("fixed/k".to_owned(), "X".to_owned())]);
    }
}
