//! The physics truth a camera's reading is scored against: every fact [`perceive`] reads off
//! the world, plus `(dot-on c s)` for each black dot whose face turns towards the camera (a
//! camera cannot see through a cube, so a dot on a face turned away is not counted as missed).
//!
//! In a kitchen, a fact about an item or a fixture counts only when that part shows in the
//! image (at least [`MIN_VISIBLE_PIXELS`] pixels where it is the nearest surface, counted by
//! the renderer): a bottle inside the closed fridge is hidden, not missed. Facts of rules no
//! image shows (a running cycle, heat, water) are hidden too. The hidden facts are reported
//! beside the truth.

use super::binding::{Binding, RuleKind};
use super::camera::CameraView;
use super::perception::{perceive, predicate_of};
use super::scene::face_key_normal;
use super::world::SimWorld;
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// Smallest cosine between a dotted face's normal and the direction to the camera for the
/// dot to count as visible (about 72°).
pub const DOT_VISIBLE_COS: f64 = 0.3;

/// Fewest nearest-surface pixels for an item or a fixture to count as seen.
pub const MIN_VISIBLE_PIXELS: usize = 20;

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

/// The scene parts a kitchen fact is about (items and fixtures, by scene name), or `None`
/// when no image shows its rule.
pub fn parts_of_fact(b: &Binding, atom: &str) -> Option<Vec<String>> {
    let pred = predicate_of(atom);
    let rule = b.facts.iter().find(|r| r.predicate.eq_ignore_ascii_case(pred))?;
    if !rule.rule.from_pixels() {
        return None;
    }
    let args: Vec<&str> = atom
        .trim()
        .trim_start_matches('(')
        .trim_end_matches(')')
        .split_whitespace()
        .skip(1)
        .collect();
    let mut parts: Vec<String> = args.iter().filter_map(|a| b.items.get(*a)).cloned().collect();
    if matches!(rule.rule, RuleKind::Above | RuleKind::Below) {
        if let Some(f) = &rule.fixture {
            parts.push(f.clone());
        }
        if let (Some(role), Some(obj)) = (&rule.part, args.first()) {
            if let Some(f) = b.part(obj, role) {
                parts.push(f.to_string());
            }
        }
    }
    Some(parts)
}

/// A kitchen's truth for one image: (the facts the camera can see, the true facts it cannot),
/// each sorted. `pixels` are the renderer's nearest-surface counts per part.
pub fn kitchen_truth(
    world: &SimWorld,
    pixels: &BTreeMap<String, usize>,
) -> (Vec<String>, Vec<String>) {
    let all = perceive(world);
    let Some(b) = &world.binding else { return (all, Vec::new()) };
    let seen = |part: &String| pixels.get(part).copied().unwrap_or(0) >= MIN_VISIBLE_PIXELS;
    let (mut visible, mut hidden) = (Vec::new(), Vec::new());
    for f in all {
        match parts_of_fact(b, &f) {
            Some(parts) if parts.iter().all(seen) => visible.push(f),
            _ => hidden.push(f),
        }
    }
    (visible, hidden)
}
