//! One camera shot of the world: the RGB-D frame, the camera at that moment, and the physics
//! truth it is to be scored against, with the time the render took.

use super::camera::{CameraView, RgbdFrame};
use super::render::render_counted;
use super::seen_truth::{kitchen_truth, truth_for_camera};
use super::world::SimWorld;
use super::SimError;
use std::time::Instant;

/// A rendered frame with its truth.
pub struct Shot {
    pub frame: RgbdFrame,
    pub view: CameraView,
    /// The true facts the camera can see.
    pub truth: Vec<String>,
    /// True facts the camera cannot see (hidden parts, rules no image shows); kitchens only.
    pub hidden: Vec<String>,
    /// The mobile base's pose `(x, y, yaw)` as its drive reports it (odometry), if any.
    pub odometry: Option<[f64; 3]>,
    pub render_ms: f64,
}

/// Renders `camera` of `world` and reads the truth for it.
pub fn shoot(world: &SimWorld, camera: &str) -> Result<Shot, SimError> {
    let spec = world.scene.camera(camera).ok_or_else(|| SimError::Data {
        what: format!("scene {}", world.scene.name),
        message: format!(
            "no camera {camera:?} (it has {})",
            world.scene.cameras().iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
        ),
    })?;
    let t0 = Instant::now();
    let (frame, view, pixels) = render_counted(world, &spec)?;
    let render_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (truth, hidden) = if world.binding.is_some() {
        kitchen_truth(world, &pixels)
    } else {
        (truth_for_camera(world, &view), Vec::new())
    };
    Ok(Shot { frame, view, truth, hidden, odometry: odometry(world), render_ms })
}

/// The base's pose as its drive reports it (a kitchen's holonomic base), for the reader.
pub fn odometry(world: &SimWorld) -> Option<[f64; 3]> {
    world.kitchen.as_ref().map(|k| k.base)
}

/// Builds the world for `scene`, perturbs it from `seed` if given, and shoots `camera`.
pub fn capture(
    scene: &super::Scene,
    seed: Option<u64>,
    camera: &str,
) -> Result<(SimWorld, Shot), SimError> {
    let mut world = SimWorld::new(scene.clone())?;
    if let Some(seed) = seed {
        super::randomize::randomize(&mut world, seed)?;
    }
    let shot = shoot(&world, camera)?;
    Ok((world, shot))
}

/// Builds the world of a kitchen `binding` (in `scene`, the bound one or a variant of it),
/// rearranged for perception from `seed` if given ([`super::randomize::perception_scene`]),
/// and shoots `camera`.
pub fn capture_bound(
    binding: &super::Binding,
    scene: &super::Scene,
    seed: Option<u64>,
    camera: &str,
) -> Result<(SimWorld, Shot), SimError> {
    let scene = match seed {
        Some(s) => super::randomize::perception_scene(scene, binding, s),
        None => scene.clone(),
    };
    let mut world = SimWorld::new(scene)?;
    world.binding = Some(binding.clone());
    let shot = shoot(&world, camera)?;
    Ok((world, shot))
}

/// Shoots `camera` of `scene`: through [`capture_bound`] when a kitchen `binding` is given,
/// else [`capture`].
pub fn capture_for(
    scene: &super::Scene,
    binding: Option<&super::Binding>,
    seed: Option<u64>,
    camera: &str,
) -> Result<(SimWorld, Shot), SimError> {
    match binding {
        Some(b) => capture_bound(b, scene, seed, camera),
        None => capture(scene, seed, camera),
    }
}
