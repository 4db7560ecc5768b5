//! The layering, kept by a test: a module only uses modules below it in the pipeline; search
//! never sees PDDL; the validator never uses the grounder; `llm` never plans, grounds, searches
//! or validates; `cache` never uses `llm`; `cli` holds no benchmark logic; only `llm` talks to
//! the network; only `tui` draws on the terminal.

use std::path::{Path, PathBuf};

/// The layers, lowest first (the order of `src/lib.rs`).
const LAYERS: &[&str] = &[
    "cancel",
    "pddl",
    "task",
    "ground",
    "search",
    "validate",
    "planner",
    "llm",
    "commonsense",
    "cache",
    "hybrid",
    "sim",
    "vision",
    "session",
    "bench",
    "tui",
    "cli",
];

/// Extra prohibitions beyond the order: (module, crate module it must not use, why).
const FORBIDDEN: &[(&str, &str, &str)] = &[
    ("search", "pddl", "search never sees PDDL"),
    ("task", "pddl", "the grounded task is PDDL-free"),
    ("validate", "ground", "the validator never uses the grounder"),
    ("validate", "task", "the validator never uses the grounded task"),
    ("validate", "search", "the validator never uses search"),
    ("llm", "planner", "`llm` is LLM plumbing and never plans: the reasoner that uses the planner is `commonsense`"),
    ("llm", "ground", "`llm` is LLM plumbing and never grounds: the reasoner that grounds is `commonsense`"),
    ("llm", "search", "`llm` is LLM plumbing and never searches: the reasoner that searches is `commonsense`"),
    ("llm", "validate", "`llm` is LLM plumbing and never validates plans: the hybrid loop and `commonsense` do"),
    ("cache", "llm", "`cache` stores its own rows (`pddl::patch::{Feedback, FixSet}`), never decoded through the LLM reply schema"),
];

/// External crates only one module may use: (crate path prefix, allowed modules).
const EXCLUSIVE: &[(&str, &[&str])] = &[
    ("ratatui", &["tui"]),
    ("crossterm", &["tui"]),
    ("ratatui_image", &["tui"]),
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

/// Does `code` use the crate module `module`, as `crate::module` or inside `crate::{...}`?
fn uses_module(code: &str, module: &str) -> bool {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let pattern = format!("crate::{module}");
    let direct = code.match_indices(&pattern).any(|(at, _)| {
        let next = code[at + pattern.len()..].chars().next();
        !next.is_some_and(is_word)
    });
    let grouped = code.match_indices("crate::{").any(|(at, open)| {
        // The names at the group's first level: `crate::{llm::Feedback, pddl::{Atom}}` names
        // `llm`, `Feedback` and `pddl`.
        let (mut depth, mut word, mut names) = (1, String::new(), Vec::new());
        for c in code[at + open.len()..].chars() {
            if is_word(c) {
                word.push(c);
                continue;
            }
            if depth == 1 && !word.is_empty() {
                names.push(std::mem::take(&mut word));
            }
            word.clear();
            match c {
                '{' => depth += 1,
                '}' if depth == 1 => break,
                '}' => depth -= 1,
                _ => {}
            }
        }
        names.iter().any(|n| n == module)
    });
    direct || grouped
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
            if !uses_module(&code, other) {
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
    for (m, _, _) in FORBIDDEN {
        assert!(
            files.iter().any(|f| layer_of(&src, f) == Some(*m)),
            "no source file of `{m}` found: its prohibitions would check nothing"
        );
    }
    assert!(violations.is_empty(), "layering violations:\n{}", violations.join("\n"));
}

#[test]
fn the_use_detector_sees_paths_and_groups() {
    assert!(uses_module("use crate::llm::Feedback;", "llm"));
    assert!(uses_module("use crate::{pddl::{Atom, Domain}, llm::Feedback};", "llm"));
    assert!(uses_module("let x = crate::search::CancelToken::new();", "search"));
    assert!(!uses_module("use crate::llmx::Feedback;", "llm"));
    assert!(!uses_module("use crate::{pddl::{llm}};", "llm"));
    assert!(!uses_module("use crate::pddl::patch::Feedback;", "llm"));
}

/// The most lines of code (comments and blank lines aside) `src/cli/bench.rs` may have: a clap
/// subcommand enum and one call per benchmark.
const BENCH_FRONT_LINES: usize = 40;

#[test]
fn cli_holds_no_benchmark_logic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let front = root.join("src/cli/bench.rs");
    let text = std::fs::read_to_string(&front).expect("src/cli/bench.rs, the bench front");
    let code = code_of(&text);
    let lines = code.lines().filter(|l| !l.trim().is_empty()).count();
    assert!(
        lines <= BENCH_FRONT_LINES,
        "src/cli/bench.rs has {lines} lines of code (at most {BENCH_FRONT_LINES}): benchmark logic belongs in src/bench/"
    );
    // It calls one `run` per benchmark, and each is a file of the bench layer.
    let runs: Vec<&str> = code
        .match_indices("bench::")
        .filter_map(|(at, _)| code[at + "bench::".len()..].split_once("::run("))
        .map(|(name, _)| name)
        .filter(|name| name.chars().all(|c| c.is_alphanumeric() || c == '_'))
        .collect();
    assert!(
        runs.len() >= 3,
        "src/cli/bench.rs calls bench::<benchmark>::run for each benchmark, found {runs:?}"
    );
    for name in &runs {
        assert!(
            root.join("src/bench").join(format!("{name}.rs")).is_file(),
            "src/cli/bench.rs calls bench::{name}::run, but src/bench/{name}.rs does not exist"
        );
    }
    // It uses no layer but `bench`, runs no process, times nothing, reads no file.
    for layer in LAYERS.iter().filter(|l| **l != "bench") {
        assert!(
            !uses_module(&code, layer),
            "src/cli/bench.rs uses `{layer}` itself: it only parses arguments and calls `bench`"
        );
    }
    for tool in ["std::process", "Instant", "std::fs", "Command::new"] {
        assert!(
            !code.contains(tool),
            "src/cli/bench.rs uses `{tool}`: measuring belongs in src/bench/"
        );
    }
    // No command front carries a benchmark's default path outside the repository.
    let mut files = Vec::new();
    rust_files(&root.join("src/cli"), &mut files);
    assert!(files.len() > 5, "found the cli sources");
    for f in &files {
        let code = code_of(&std::fs::read_to_string(f).unwrap_or_default());
        assert!(
            !code.contains("../shared"),
            "{}: a path outside the repository; name it as a constant in src/bench/",
            f.display()
        );
    }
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

/// The pixel reader gets what a real RGB-D camera gives and the scene's names and colours:
/// it never touches the physics world, the physics-state perception or the renderer.
#[test]
fn the_pixel_reader_never_uses_the_physics_world() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/vision");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(!files.is_empty(), "src/vision has no files");
    let banned = [
        "sim::world",
        "sim::perception",
        "sim::render",
        "sim::executor",
        "SimWorld",
        "rapier",
        "state_guard",
        "PhysicsWorld",
    ];
    let mut violations = Vec::new();
    for f in &files {
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        for b in banned {
            if code.contains(b) {
                violations.push(format!("{} uses {b}", f.display()));
            }
        }
    }
    assert!(
        violations.is_empty(),
        "the pixel reader reaches the physics:\n{}",
        violations.join("\n")
    );
}

/// The names in `code` declared as a plan of strings (`plan: Vec<String>`, `fixed: &[String]`...).
fn string_plans(code: &str) -> Vec<String> {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let mut out = Vec::new();
    for ty in [": Vec<String>", ": &[String]", ": &'x [String]"] {
        for (at, _) in code.match_indices(ty) {
            let mut name: Vec<char> =
                code[..at].chars().rev().take_while(|c| is_word(*c)).collect();
            name.reverse();
            let name: String = name.into_iter().collect();
            if name.contains("plan") || ["steps", "original", "fixed"].contains(&name.as_str()) {
                out.push(format!("{name}{ty}"));
            }
        }
    }
    out
}

/// Plans travel between layers as one type, `pddl::Plan`: text becomes a plan once, where it
/// enters (`Plan::parse` for files, `Plan::from_lines` for LLM replies, requests and stored
/// rows), and is printed where it leaves. So no module but `src/pddl/plan.rs` reads plan text
/// itself, and no field or parameter holds a plan as strings outside the LLM wire schema
/// (`src/llm/reply.rs`, whose replies are text).
#[test]
fn plans_travel_as_one_type() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 20, "found the sources");
    let mut violations = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap_or(f).to_string_lossy().replace('\\', "/");
        let code = code_of(&std::fs::read_to_string(f).unwrap_or_default());
        if rel != "pddl/plan.rs" {
            for bad in ["parse_plan(", "step_of("] {
                if code.contains(bad) {
                    violations.push(format!(
                        "{rel}: calls `{bad}` (use `Plan::parse` or `Plan::from_lines` where text enters)"
                    ));
                }
            }
        }
        if rel != "llm/reply.rs" {
            for decl in string_plans(&code) {
                violations.push(format!("{rel}: `{decl}` holds a plan as strings (use `Plan`)"));
            }
        }
    }
    assert!(violations.is_empty(), "plans outside the one plan type:\n{}", violations.join("\n"));
}

#[test]
fn the_plan_rule_sees_string_plans() {
    assert_eq!(string_plans("pub struct X { pub plan: Vec<String> }"), ["plan: Vec<String>"]);
    assert_eq!(string_plans("fn f(original: &[String], fixed: &Plan)"), ["original: &[String]"]);
    assert!(string_plans("pub struct X { pub plan: Plan, pub notes: Vec<String> }").is_empty());
}
