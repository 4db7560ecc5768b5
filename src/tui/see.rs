//! Looking through a scene's camera for the TUI (I/O, run by the runtime off the UI thread):
//! the domain's bound sim scene is built (perturbed from a seed if asked), its overview camera
//! rendered, and the image read into facts, by the offline pixel reader or, when the configured
//! provider is a language model, by PERCEIVE_SCENE. Then the problem of accepted facts is
//! written where the hybrid loop reads it.

use std::path::PathBuf;
use std::sync::Arc;

use crate::llm::Provider;
use crate::pddl::{load_files, InitItem};
use crate::sim::shoot::capture;
use crate::sim::Binding;
use crate::vision::problem::check_atoms;
use crate::vision::{read_frame, SceneModel};

use super::model::SceneRef;
use super::perception::Seen;

/// The camera the scene source looks through.
pub const CAMERA: &str = "overview";
/// Attempts PERCEIVE_SCENE gets (a reply with unknown predicates or objects is retried).
const VLM_ATTEMPTS: u32 = 3;

/// Renders and reads `scene`'s camera. `provider` reads the image unless it is the offline one.
pub fn look(scene: &SceneRef, seed: Option<u64>, provider: &dyn Provider) -> Result<Seen, String> {
    let (domain, problem) =
        load_files(&scene.domain_path, &scene.problem_path).map_err(|e| e.to_string())?;
    let binding =
        Binding::for_domain(domain.name.as_str()).map_err(|e| e.to_string())?.ok_or_else(|| {
            format!(
                "no camera scene shows the {} domain (scenes exist for: {})",
                domain.name,
                Binding::domains().unwrap_or_default().join(", ")
            )
        })?;
    let sim_scene = binding.scene().map_err(|e| e.to_string())?;
    let (_world, shot) = capture(&sim_scene, seed, CAMERA).map_err(|e| e.to_string())?;
    let predicates: Vec<String> =
        sim_scene.perception.predicates().iter().map(|s| s.to_string()).collect();
    let (mut facts, reader, read_ms) = if provider.name() == "offline" {
        let offline_cannot = |why: String| {
            format!(
                "the offline pixel reader cannot read the {} scene ({why}); a vision-language \
                 model can (--llm anthropic or openai)",
                sim_scene.name
            )
        };
        let model =
            SceneModel::from_scene(&sim_scene).map_err(|e| offline_cannot(e.to_string()))?;
        let (seen, ms) =
            read_frame(&shot.frame, &shot.view, &model, None).map_err(|e| e.to_string())?;
        if seen.facts.is_empty() && sim_scene.kitchen.is_some() {
            return Err(offline_cannot("it reads cubes on platforms".into()));
        }
        (seen.facts, "offline pixel reader".to_string(), ms)
    } else {
        let t0 = std::time::Instant::now();
        let (facts, _) = crate::vision::vlm::perceive_with_model(
            provider,
            &shot.frame.rgb,
            &domain,
            &problem,
            &predicates,
            VLM_ATTEMPTS,
        )
        .map_err(|e| format!("{}: {e}", provider.name()))?;
        (facts, provider.name().to_string(), t0.elapsed().as_secs_f64() * 1e3)
    };
    facts.sort();
    facts.dedup();
    let mut base = problem.clone();
    base.init.retain(|item| match item {
        InitItem::Atom(a) => {
            !predicates.iter().any(|p| a.predicate.as_str().eq_ignore_ascii_case(p))
        }
        InitItem::Assign { .. } => true,
    });
    let invalid = check_atoms(&domain, &base, &facts);
    facts.retain(|f| !invalid.iter().any(|(a, _)| a == f));
    Ok(Seen {
        source: scene.clone(),
        scene: sim_scene.name.clone(),
        camera: shot.view.name.clone(),
        seed,
        reader,
        facts,
        invalid,
        truth: shot.truth,
        image: Arc::new(shot.frame.rgb),
        domain: Arc::new(domain),
        base: Arc::new(base),
        render_ms: shot.render_ms,
        read_ms,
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
