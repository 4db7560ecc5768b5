//! Looking through a scene's camera for the TUI (I/O, run by the runtime off the UI thread):
//! the scene `cogent perceive` reads for the domain is built (perturbed from a seed if asked),
//! its overview camera rendered, and the image read into facts through the same entry point
//! (`vision::look`), by the pixel reader (cubes, and a kitchen through its binding) or, when
//! the configured provider is a language model, by PERCEIVE_SCENE. Then the problem of accepted facts is
//! written where the hybrid loop reads it.

use std::path::PathBuf;
use std::sync::Arc;

use crate::llm::Provider;
use crate::pddl::load_files;
use crate::sim::shoot::capture_for;
use crate::vision::look::{base_problem, read_shot, readable_predicates, scene_for, ModelReader};
use crate::vision::problem::check_atoms;

use super::model::SceneRef;
use super::perception::Seen;

/// The camera the scene source looks through.
pub const CAMERA: &str = "overview";
/// Attempts PERCEIVE_SCENE gets (a reply with unknown predicates or objects is retried).
const VLM_ATTEMPTS: u32 = 3;

/// Renders and reads `scene`'s camera through the entry point `cogent perceive` uses
/// ([`crate::vision::look`]): the domain's bound kitchen through its binding, the cube tabletop
/// otherwise. `provider` reads the image unless it is the offline one. What the image cannot
/// tell comes back as the problem's facts assumed for it, listed apart from the seen ones.
pub fn look(scene: &SceneRef, seed: Option<u64>, provider: &dyn Provider) -> Result<Seen, String> {
    let (domain, problem) =
        load_files(&scene.domain_path, &scene.problem_path).map_err(|e| e.to_string())?;
    let (sim_scene, binding) = scene_for(&domain, None).map_err(|e| e.to_string())?;
    readable_predicates(&domain, &sim_scene, binding.as_ref()).map_err(|e| e.to_string())?;
    let (_world, shot) =
        capture_for(&sim_scene, binding.as_ref(), seed, CAMERA).map_err(|e| e.to_string())?;
    let model =
        (provider.name() != "offline").then_some(ModelReader { provider, attempts: VLM_ATTEMPTS });
    let look = read_shot(&domain, &problem, &sim_scene, binding.as_ref(), &shot, None, model)
        .map_err(|e| e.to_string())?;
    let base = base_problem(&problem, &look.replaced);
    let mut facts = look.seen.facts.clone();
    let invalid = check_atoms(&domain, &base, &facts);
    facts.retain(|f| !invalid.iter().any(|(a, _)| a == f));
    // An assumed fact the reader also reported is a seen one.
    let assumed: Vec<String> =
        look.assumed.iter().filter(|a| !facts.contains(a)).cloned().collect();
    Ok(Seen {
        source: scene.clone(),
        scene: sim_scene.name.clone(),
        camera: shot.view.name.clone(),
        seed,
        reader: look.reader,
        facts,
        assumed,
        unknown: look.unknown,
        invalid,
        truth: shot.truth,
        image: Arc::new(shot.frame.rgb),
        domain: Arc::new(domain),
        base: Arc::new(base),
        render_ms: shot.render_ms,
        read_ms: look.read_ms,
    })
}

/// A problem of accepted facts, written for the hybrid loop; the folder goes when this drops.
pub struct SeenProblem {
    pub scene: SceneRef,
    /// The scene's perturbation seed, so the simulator starts from the scene that was seen.
    pub seed: Option<u64>,
    _dir: tempfile::TempDir,
}

/// Writes `problem` (PDDL) into a new temporary folder as the problem of `source`'s domain.
pub fn write_problem(
    source: &SceneRef,
    problem: &str,
    seed: Option<u64>,
) -> Result<SeenProblem, String> {
    let dir = tempfile::Builder::new()
        .prefix("cogent-seen-")
        .tempdir()
        .map_err(|e| format!("a folder for the perceived problem: {e}"))?;
    let stem = source
        .problem_path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "problem".into());
    let path: PathBuf = dir.path().join(format!("{stem}.pddl"));
    std::fs::write(&path, problem).map_err(|e| format!("{}: {e}", path.display()))?;
    // Read back through the loader: what runs is what was written.
    load_files(&source.domain_path, &path).map_err(|e| e.to_string())?;
    Ok(SeenProblem {
        scene: SceneRef {
            domain_path: source.domain_path.clone(),
            problem_path: path,
            label: format!("{} (seen)", source.label),
        },
        seed,
        _dir: dir,
    })
}
