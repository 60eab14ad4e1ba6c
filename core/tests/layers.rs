//! The core's layering, checked: a module may use only the layers below it (`lib.rs` lists them bottom to
//! top). A `crate::…` path in code that points up a layer fails this test with the file, line and path, so the
//! architecture cannot drift silently. Comments and doc text are not code and are skipped.

use std::fs;
use std::path::{Path, PathBuf};

/// Bottom to top; a file in layer `i` may name `crate::<layer j>` only for `j <= i`.
const LAYERS: [&str; 7] = ["error", "sim", "grad", "fast", "model", "env", "learn"];

/// Root re-exports that code may name as `crate::Name`, with the layer each comes from.
const ROOT_NAMES: [(&str, &str); 3] = [("Real", "sim"), ("Error", "error"), ("Result", "error")];

fn rank(layer: &str) -> Option<usize> {
    LAYERS.iter().position(|l| *l == layer)
}

/// The layer of a source file: its top-level folder or file stem under `src/`.
fn layer_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    Some(first.trim_end_matches(".rs").to_string())
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code part of a line: without `//` comments (a `//` inside a string literal does not occur in the core's
/// `crate::` lines, and cutting there would only hide a path, never invent one).
fn code_of(line: &str) -> &str {
    match line.find("//") {
        Some(i) => &line[..i],
        None => line,
    }
}

/// Every `crate::<ident>` named in `code`.
fn crate_paths(code: &str) -> Vec<&str> {
    let mut found = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        let after = &rest[i + "crate::".len()..];
        let end = after.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(after.len());
        let preceded_by_ident = rest[..i].chars().last().is_some_and(|c| c.is_alphanumeric() || c == '_');
        if !preceded_by_ident && end > 0 {
            found.push(&after[..end]);
        }
        rest = &after[end..];
    }
    found
}

fn violations() -> Vec<String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut bad = Vec::new();
    for file in &files {
        let Some(layer) = layer_of(&src, file) else { continue };
        let Some(own) = rank(&layer) else { continue }; // lib.rs: the root may name every layer
        let text = fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            for name in crate_paths(code_of(line)) {
                let target = match ROOT_NAMES.iter().find(|(root, _)| *root == name) {
                    Some((_, from)) => Some(*from),
                    None => LAYERS.iter().copied().find(|l| *l == name),
                };
                match target.and_then(rank) {
                    Some(t) if t > own => bad.push(format!(
                        "{}:{}: layer `{layer}` uses `crate::{name}` from the layer above it ({})",
                        file.strip_prefix(&src).unwrap().display(),
                        n + 1,
                        LAYERS[t]
                    )),
                    Some(_) => {}
                    None => bad.push(format!(
                        "{}:{}: `crate::{name}` is neither a layer nor a known root re-export; add it to this test",
                        file.strip_prefix(&src).unwrap().display(),
                        n + 1
                    )),
                }
            }
        }
    }
    bad
}

#[test]
fn no_module_uses_a_layer_above_it() {
    let bad = violations();
    assert!(bad.is_empty(), "upward imports:\n{}", bad.join("\n"));
}

#[test]
fn lib_rs_declares_the_layers_in_order() {
    let lib = fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let declared: Vec<&str> =
        lib.lines().filter_map(|l| l.trim().strip_prefix("pub mod ")).map(|l| l.trim_end_matches(';')).collect();
    assert_eq!(declared, LAYERS, "lib.rs must declare exactly these layers, bottom to top");
}

#[test]
fn the_checker_sees_an_upward_path() {
    assert_eq!(crate_paths("use crate::learn::dqn::Dqn; x = crate::Real::of(1.0);"), ["learn", "Real"]);
    assert_eq!(crate_paths("decohere_crate::sim"), Vec::<&str>::new());
    assert_eq!(code_of("let a = 1; // crate::learn"), "let a = 1; ");
}
