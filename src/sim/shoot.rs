//! One camera shot of the world: the RGB-D frame, the camera at that moment, and the physics
//! truth it is to be scored against, with the time the render took.

use super::camera::{CameraView, RgbdFrame};
use super::render::render;
use super::seen_truth::truth_for_camera;
use super::world::SimWorld;
use super::SimError;
use std::time::Instant;

/// A rendered frame with its truth.
pub struct Shot {
    pub frame: RgbdFrame,
    pub view: CameraView,
    pub truth: Vec<String>,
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
    let (frame, view) = render(world, &spec)?;
    let render_ms = t0.elapsed().as_secs_f64() * 1e3;
    let truth = truth_for_camera(world, &view);
    Ok(Shot { frame, view, truth, render_ms })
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
