//! PDDL front-end tests: the IPC suite parses, the bad-input corpus gives the expected
//! diagnostics, the printer round-trips.

use cogent::pddl::{parse_domain, parse_problem};
use std::path::{Path, PathBuf};

/// `../shared` from the repository root; from a worktree under `/work/wt/NAME`, `../../shared`.
fn shared_dir(sub: &str) -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let candidates = [root.join("../shared").join(sub), root.join("../../shared").join(sub)];
    let found = candidates.iter().find(|d| d.is_dir()).cloned();
    if found.is_none() {
        println!("skipping: {} is absent", candidates[0].display());
    }
    found
}

fn ipc_dir() -> Option<PathBuf> {
    shared_dir("benchmarks/ipc")
}

/// Every `.pddl` file of every IPC domain folder, split into domain files and problem files.
fn ipc_files(dir: &Path) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let mut domains = Vec::new();
    let mut problems = Vec::new();
    let mut folders: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    for folder in folders {
        let mut files: Vec<_> = std::fs::read_dir(&folder)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "pddl"))
            .collect();
        files.sort();
        for f in files {
            let name = f.file_name().unwrap().to_string_lossy().to_string();
            if name.contains("domain") {
                domains.push(f);
            } else {
                problems.push(f);
            }
        }
    }
    (domains, problems)
}

#[test]
fn every_ipc_file_parses() {
    let Some(dir) = ipc_dir() else { return };
    let (domains, problems) = ipc_files(&dir);
    assert!(domains.len() >= 20, "found only {} domain files", domains.len());
    let mut failures = Vec::new();
    for f in &domains {
        let text = std::fs::read_to_string(f).unwrap();
        if let Err(e) = parse_domain(&text) {
            failures.push(e.render(&f.display().to_string(), &text));
        }
    }
    for f in &problems {
        let text = std::fs::read_to_string(f).unwrap();
        if let Err(e) = parse_problem(&text) {
            failures.push(e.render(&f.display().to_string(), &text));
        }
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}
