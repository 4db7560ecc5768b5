//! The physics truth a camera's reading is scored against: every fact [`perceive`] reads off
//! the world, plus `(dot-on c s)` for each black dot whose face turns towards the camera (a
//! camera cannot see through a cube, so a dot on a face turned away is not counted as missed).

use super::camera::CameraView;
use super::perception::perceive;
use super::scene::face_key_normal;
use super::world::SimWorld;
use nalgebra::Vector3;

/// Smallest cosine between a dotted face's normal and the direction to the camera for the
/// dot to count as visible (about 72°).
pub const DOT_VISIBLE_COS: f64 = 0.3;

/// The facts a camera at `view` should report, sorted.
pub fn truth_for_camera(world: &SimWorld, view: &CameraView) -> Vec<String> {
    let mut facts = perceive(world);
    let spec = &world.scene.perception;
    if !spec.dot_on.is_empty() {
        let eye = view.pose.translation.vector;
        for cube in &world.scene.cubes {
            let Some(side) = &cube.black_dot else { continue };
            let Some(pose) = world.cube_pose(&cube.name) else { continue };
            let Some(key) = cube.sides.iter().find(|(_, s)| *s == side).map(|(k, _)| k) else {
                continue;
            };
            let Some(n) = face_key_normal(key) else { continue };
            let n = pose.rotation * Vector3::new(n[0], n[1], n[2]);
            let centre = pose.translation.vector + n * (cube.size / 2.0);
            let to_eye = (eye - centre).normalize();
            if n.dot(&to_eye) >= DOT_VISIBLE_COS {
                facts.push(format!("({} {} {})", spec.dot_on, cube.name, side));
            }
        }
    }
    facts.sort();
    facts.dedup();
    facts
}
