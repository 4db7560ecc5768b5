//! Reads the scene catalogue: every folder under the domains root that holds `domain.pddl`,
//! with its problem files parsed for the picker (objects, init, goal). This is I/O, run by the
//! runtime; the picker view only shows what it returns.

use std::path::{Path, PathBuf};

use crate::pddl::printer::{print_atom, print_condition};
use crate::pddl::{load_files, TypedName};

use super::model::{DomainEntry, ProblemEntry, SceneDetail};

fn typed(t: &TypedName) -> String {
    let ty: Vec<String> = t.ty.0.iter().map(|n| n.to_string()).collect();
    match ty.as_slice() {
        [one] => format!("{} - {one}", t.name),
        [] => t.name.to_string(),
        many => format!("{} - (either {})", t.name, many.join(" ")),
    }
}

/// The picker's view of one problem: parsed and checked against its domain.
pub fn scene_detail(domain: &Path, problem: &Path) -> Result<SceneDetail, String> {
    let (d, p) = load_files(domain, problem).map_err(|e| e.to_string())?;
    let mut goal = print_condition(&p.goal);
    for pref in &p.preferences {
        goal.push_str(&format!(" (preference {} {})", pref.name, print_condition(&pref.condition)));
    }
    Ok(SceneDetail {
        domain_name: d.name.to_string(),
        problem_name: p.name.to_string(),
        objects: p.objects.iter().chain(d.constants.iter()).map(typed).collect(),
        init: p.init_atoms().map(print_atom).collect(),
        goal,
        signature: crate::hybrid::signature::problem_signature(&p),
        domain_fp: crate::hybrid::signature::domain_fingerprint(&d),
    })
}

fn problems_in(dir: &Path, domain: &Path) -> Vec<ProblemEntry> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "pddl") && p != domain)
                .collect()
        })
        .unwrap_or_default();
    // `problem.pddl` first, then by name.
    files.sort_by_key(|p| {
        let stem = p.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        (stem != "problem", stem)
    });
    files
        .into_iter()
        .map(|path| ProblemEntry {
            name: path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default(),
            detail: scene_detail(domain, &path),
            path,
        })
        .collect()
}

/// Reads every domain folder under `root` (or `root` itself when it holds `domain.pddl`).
pub fn load_catalogue(root: &Path) -> Result<Vec<DomainEntry>, String> {
    let entry = |dir: &Path| {
        let domain_path = dir.join("domain.pddl");
        let name = dir
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| dir.display().to_string());
        DomainEntry { name, problems: problems_in(dir, &domain_path), domain_path }
    };
    if root.join("domain.pddl").is_file() {
        return Ok(vec![entry(root)]);
    }
    let rd = std::fs::read_dir(root).map_err(|e| format!("cannot read {}: {e}", root.display()))?;
    let mut dirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("domain.pddl").is_file())
        .collect();
    dirs.sort();
    Ok(dirs.iter().map(|d| entry(d)).collect())
}

/// A catalogue of one explicit domain/problem pair (`cogent tui DOMAIN PROBLEM`).
pub fn single_scene(domain: &Path, problem: &Path) -> DomainEntry {
    let name = domain
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "domain".into());
    DomainEntry {
        name,
        domain_path: domain.to_path_buf(),
        problems: vec![ProblemEntry {
            name: problem.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default(),
            path: problem.to_path_buf(),
            detail: scene_detail(domain, problem),
        }],
    }
}
