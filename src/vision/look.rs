//! One look read into a perceived state, the entry point `cogent perceive`, `run-scene` and the
//! TUI's camera share: the scene a domain is perceived in (its bound kitchen, read through the
//! binding, else the cube tabletop), the predicates that scene's image can give, and the reading
//! of one shot: the pixel reader's facts (or a vision-language model's), what the image cannot
//! tell (unknown), and the problem's facts kept for it (assumed, never seen).
//!
//! The shot itself is taken by `sim` (cameras and the rasteriser live there); this module reads
//! what the camera gave and never touches the physics world.

use std::path::Path;

use super::problem::assumed_facts;
use super::{read_frame_with_odometry, CameraNoise, Perceived, SceneModel, VisionError};
use crate::llm::Provider;
use crate::pddl::{Domain, InitItem, Problem};
use crate::sim::shoot::Shot;
use crate::sim::{Binding, Scene};

/// The scene `domain` is perceived in: `path` (a scene file), else the domain's bound kitchen
/// scene, else the cube tabletop; with the binding a kitchen is read through.
pub fn scene_for(
    domain: &Domain,
    path: Option<&Path>,
) -> Result<(Scene, Option<Binding>), VisionError> {
    let binding = Binding::for_domain(domain.name.as_str())?;
    let scene = match (path, &binding) {
        (Some(p), _) => Scene::from_file(p)?,
        (None, Some(b)) if b.scene()?.kitchen.is_some() => b.scene()?,
        (None, _) => Scene::cube_tabletop()?,
    };
    // A binding reads only the kitchen it is for.
    let binding = binding
        .filter(|b| scene.kitchen.is_some() && b.scene.trim_end_matches(".toml") == scene.name);
    Ok((scene, binding))
}

/// The predicates an image of `scene` can give (through `binding` in a kitchen).
pub fn scene_predicates(scene: &Scene, binding: Option<&Binding>) -> Vec<String> {
    match binding {
        Some(b) if scene.kitchen.is_some() => {
            b.facts.iter().filter(|f| f.rule.from_pixels()).map(|f| f.predicate.clone()).collect()
        }
        _ => scene.perception.predicates().into_iter().map(|s| s.to_string()).collect(),
    }
}

/// The scene's perceivable predicates that `domain` has; an error when there is none (the
/// camera would read nothing the domain can use, so a "perceived" state would be made up).
pub fn readable_predicates(
    domain: &Domain,
    scene: &Scene,
    binding: Option<&Binding>,
) -> Result<Vec<String>, VisionError> {
    let seen = scene_predicates(scene, binding);
    let out: Vec<String> = domain
        .predicates
        .iter()
        .map(|p| p.name.as_str().to_lowercase())
        .filter(|p| seen.iter().any(|s| s.eq_ignore_ascii_case(p)))
        .collect();
    if out.is_empty() {
        return Err(VisionError::Scene {
            scene: scene.name.clone(),
            message: format!(
                "its cameras read {} and domain {} has none of them, so nothing can be \
                 perceived for it (the pixel reader reads cubes and platforms, and a kitchen \
                 through the scene binding of the domain it is read for)",
                if seen.is_empty() { "no predicate".to_string() } else { seen.join(", ") },
                domain.name
            ),
        });
    }
    Ok(out)
}

/// Who reads the image besides the pixel reader: a vision-language model (PERCEIVE_SCENE)
/// and the attempts it gets.
pub struct ModelReader<'a> {
    pub provider: &'a dyn Provider,
    pub attempts: u32,
}

/// One shot read into a perceived state.
#[derive(Clone, Debug)]
pub struct Look {
    /// The pixel reader's result; `facts` are the model's when a model read the image.
    pub seen: Perceived,
    /// Who gave the facts: `offline pixel reader` or the provider's name.
    pub reader: String,
    pub read_ms: f64,
    /// The predicates the image gives: the problem's init atoms over them are replaced.
    pub replaced: Vec<String>,
    /// What the image cannot tell, one line each (`(predicate object ...): why`).
    pub unknown: Vec<String>,
    /// The problem's init atoms over `replaced` the image cannot tell: kept as the prior,
    /// never reported as seen (sorted).
    pub assumed: Vec<String>,
}

/// `problem` without its init atoms over `replaced` predicates: what perceived facts are added
/// to (the objects, the goal and what no camera can see stay).
pub fn base_problem(problem: &Problem, replaced: &[String]) -> Problem {
    let mut base = problem.clone();
    base.init.retain(|item| match item {
        InitItem::Atom(a) => !replaced.iter().any(|p| a.predicate.as_str().eq_ignore_ascii_case(p)),
        InitItem::Assign { .. } => true,
    });
    base
}

/// Reads `shot` of `scene` (through `binding` in a kitchen) for `domain` and `problem`: the
/// pixel reader (with camera `noise` if given), then `model` if given, which replaces the
/// facts; what the image cannot tell and the problem's facts assumed for it.
pub fn read_shot(
    domain: &Domain,
    problem: &Problem,
    scene: &Scene,
    binding: Option<&Binding>,
    shot: &Shot,
    noise: Option<(CameraNoise, u64)>,
    model: Option<ModelReader<'_>>,
) -> Result<Look, VisionError> {
    let scene_model = match binding {
        Some(b) => SceneModel::for_binding(scene, b)?,
        None => SceneModel::from_scene(scene)?,
    };
    let (mut seen, mut read_ms) =
        read_frame_with_odometry(&shot.frame, &shot.view, &scene_model, noise, shot.odometry)?;
    let replaced = scene_predicates(scene, binding);
    let mut reader = "offline pixel reader".to_string();
    if let Some(m) = model {
        let t0 = std::time::Instant::now();
        let (facts, _) = super::vlm::perceive_with_model(
            m.provider,
            &shot.frame.rgb,
            domain,
            problem,
            &replaced,
            m.attempts,
        )
        .map_err(|e| VisionError::Reader {
            reader: m.provider.name().to_string(),
            message: e.to_string(),
        })?;
        read_ms = t0.elapsed().as_secs_f64() * 1e3;
        reader = m.provider.name().to_string();
        seen.facts = facts;
        seen.facts.sort();
        seen.facts.dedup();
    }
    let unknown: Vec<String> = seen
        .kitchen
        .iter()
        .flat_map(|k| &k.unknown)
        .map(|u| match &u.object {
            Some(o) => format!("({} {o} ...): {}", u.predicate, u.why),
            None => format!("({} ...): {}", u.predicate, u.why),
        })
        .collect();
    let assumed = assumed_facts(problem, &replaced, |a| seen.knows(a));
    Ok(Look { seen, reader, read_ms, replaced, unknown, assumed })
}
