//! The layering, kept by a test: a module only uses modules below it in the pipeline; search
//! never sees PDDL; the validator never uses the grounder; only `llm` talks to the network;
//! only `tui` draws on the terminal.

use std::path::{Path, PathBuf};

/// The layers, lowest first (the order of `src/lib.rs`).
const LAYERS: &[&str] = &[
    "pddl", "task", "ground", "search", "validate", "planner", "llm", "cache", "hybrid", "sim",
    "session", "tui", "cli",
];

/// Extra prohibitions beyond the order: (module, crate module it must not use, why).
const FORBIDDEN: &[(&str, &str, &str)] = &[
    ("search", "pddl", "search never sees PDDL"),
    ("task", "pddl", "the grounded task is PDDL-free"),
    ("validate", "ground", "the validator never uses the grounder"),
    ("validate", "task", "the validator never uses the grounded task"),
    ("validate", "search", "the validator never uses search"),
];

/// External crates only one module may use: (crate path prefix, allowed modules).
const EXCLUSIVE: &[(&str, &[&str])] = &[
    ("ratatui", &["tui"]),
    ("crossterm", &["tui"]),
    ("reqwest", &["llm"]),
    ("rusqlite", &["cache"]),
    ("postgres", &["cache"]),
    ("tokio_postgres", &["cache"]),
    ("rapier3d", &["sim"]),
    ("mcap", &["sim"]),
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The layer a source file belongs to (`src/<layer>/...` or `src/<layer>.rs`).
fn layer_of(src: &Path, file: &Path) -> Option<&'static str> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_string_lossy().to_string();
    let name = first.trim_end_matches(".rs");
    LAYERS.iter().copied().find(|l| *l == name)
}

/// Code without comments (line comments and doc comments), so prose may name any module.
fn code_of(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn lower_layers_never_use_higher_ones() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 20, "found the sources");
    let mut violations = Vec::new();
    for f in &files {
        let Some(layer) = layer_of(&src, f) else { continue };
        let rank = LAYERS.iter().position(|l| *l == layer).unwrap_or(0);
        let text = std::fs::read_to_string(f).unwrap_or_default();
        let code = code_of(&text);
        for (i, other) in LAYERS.iter().enumerate() {
            let pattern = format!("crate::{other}");
            let used = code.match_indices(&pattern).any(|(at, _)| {
                let next = code[at + pattern.len()..].chars().next();
                !next.is_some_and(|c| c.is_alphanumeric() || c == '_')
            });
            if !used {
                continue;
            }
            if i > rank {
                violations.push(format!("{}: `{layer}` uses higher layer `{other}`", f.display()));
            }
            for (m, bad, why) in FORBIDDEN {
                if *m == layer && bad == other {
                    violations.push(format!("{}: {why}", f.display()));
                }
            }
        }
        for (krate, allowed) in EXCLUSIVE {
            let uses =
                code.contains(&format!("{krate}::")) || code.contains(&format!("use {krate}"));
            if uses && !allowed.contains(&layer) {
                violations.push(format!("{}: only {allowed:?} may use `{krate}`", f.display()));
            }
        }
    }
    assert!(violations.is_empty(), "layering violations:\n{}", violations.join("\n"));
}

#[test]
fn every_layer_is_declared_in_lib_rs() {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let mut declared: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod ").map(|s| s.trim_end_matches(';')))
        .collect();
    declared.sort_unstable();
    let mut layers = LAYERS.to_vec();
    layers.sort_unstable();
    assert_eq!(declared, layers, "src/lib.rs declares exactly the layers this test knows");
}
