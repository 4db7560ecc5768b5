//! Perception from the sim state: symbolic facts read off the rapier world as PDDL atoms,
//! and the comparison with the facts a plan expects.
//!
//! - `(on-platform c p)`: `c` is not held, its centre lies over `p`'s top (within the
//!   position tolerance) and its bottom rests on that top (within the height tolerance);
//! - `(cube-side-up c s)`: the face named `s` has its world normal within the angle
//!   tolerance of +z;
//! - `(holding c)`: `c` is attached to the closed gripper and within 3 cm of the TCP;
//! - `(hand-empty)` (if the scene names it): nothing is held;
//! - `(dot-on c s)` (if the scene names it): the black dot is on side `s` of `c`, perceived
//!   once the camera has seen that side; known false once the camera has seen side `s`
//!   without the dot or the dot on another side; unknown (never checked) before.
//!
//! Predicate names come from the scene's `[perception]` table.

use super::scene::face_key_normal;
use super::world::SimWorld;
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeSet;

/// Distance from TCP beyond which an attached cube no longer counts as held (m).
const HOLD_RADIUS: f64 = 0.03;

/// Reads every perceivable fact, sorted.
pub fn perceive(world: &SimWorld) -> Vec<String> {
    super::state_guard::check("perception::perceive");
    let spec = &world.scene.perception;
    let mut facts = BTreeSet::new();
    if let Some(b) = &world.binding {
        facts.extend(super::kitchen::perceive_kitchen(world, b));
    }
    let held = world.attached.as_ref().map(|a| a.cube.clone());
    let tcp = world.tcp_pose().translation.vector;
    for cube in &world.scene.cubes {
        let Some(pose) = world.cube_pose(&cube.name) else { continue };
        let centre = pose.translation.vector;
        let half = cube.size / 2.0;
        let is_held =
            held.as_deref() == Some(cube.name.as_str()) && (centre - tcp).norm() < HOLD_RADIUS;
        if is_held && !spec.holding.is_empty() {
            facts.insert(format!("({} {})", spec.holding, cube.name));
        }
        if !is_held && !spec.on_platform.is_empty() {
            for p in &world.scene.platforms {
                let dx = (centre.x - p.center[0]).abs();
                let dy = (centre.y - p.center[1]).abs();
                let bottom = centre.z - half;
                if dx <= p.half_extents[0] + spec.position_tolerance
                    && dy <= p.half_extents[1] + spec.position_tolerance
                    && (bottom - p.top()).abs() <= spec.height_tolerance
                {
                    facts.insert(format!("({} {} {})", spec.on_platform, cube.name, p.name));
                }
            }
        }
        if !spec.side_up.is_empty() {
            let cos_tol = spec.angle_tolerance_deg.to_radians().cos();
            for (key, side) in &cube.sides {
                let Some(n) = face_key_normal(key) else { continue };
                let world_n = pose.rotation * Vector3::new(n[0], n[1], n[2]);
                if world_n.z >= cos_tol {
                    facts.insert(format!("({} {} {})", spec.side_up, cube.name, side));
                }
            }
        }
    }
    if !spec.hand_empty.is_empty() && held.is_none() {
        facts.insert(format!("({})", spec.hand_empty));
    }
    if !spec.dot_on.is_empty() {
        for cube in &world.scene.cubes {
            if let Some(dot) = &cube.black_dot {
                if world.observed.contains(&(cube.name.clone(), dot.clone())) {
                    facts.insert(format!("({} {} {dot})", spec.dot_on, cube.name));
                }
            }
        }
    }
    facts.into_iter().collect()
}

/// Whether perception can tell `atom` true or false now: its predicate is perceived, and for
/// `dot-on` the camera has looked at the cube.
pub fn knowable(world: &SimWorld, atom: &str) -> bool {
    let atom = normalise(atom);
    let pred = predicate_of(&atom);
    let spec = &world.scene.perception;
    if let Some(b) = &world.binding {
        if b.predicates().contains(&pred) {
            return true;
        }
    }
    if !spec.predicates().contains(&pred) {
        return false;
    }
    if pred == spec.dot_on {
        let words: Vec<&str> =
            atom.trim_matches(|c| c == '(' || c == ')').split_whitespace().collect();
        let (Some(cube), Some(side)) = (words.get(1), words.get(2)) else { return false };
        let seen = |s: &str| world.observed.contains(&(cube.to_string(), s.to_string()));
        let dot = world.scene.cube(cube).and_then(|c| c.black_dot.clone());
        return seen(side) || dot.map(|d| seen(&d)).unwrap_or(false);
    }
    true
}

/// One kernel fact and whether it was perceived.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct FactCheck {
    pub fact: String,
    pub held: bool,
}

/// A kernel checked on the perceived state: the knowable facts with their results, and the
/// kernel facts perception cannot tell (not checked, never assumed false).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct KernelCheck {
    pub checked: Vec<FactCheck>,
    pub unchecked: Vec<String>,
}

impl KernelCheck {
    /// True when every checked fact was perceived.
    pub fn holds(&self) -> bool {
        self.checked.iter().all(|c| c.held)
    }
    /// The failed facts.
    pub fn missing(&self) -> Vec<String> {
        self.checked.iter().filter(|c| !c.held).map(|c| c.fact.clone()).collect()
    }
}

/// Checks `kernel` on `perceived` (facts read off `world` just now).
///
/// A fact of a `monotone` predicate (one no action of the domain deletes, as in the seed's
/// add-only cube domain) means "has held" in the model, so it holds if perception has ever
/// reported it in this world ([`SimWorld::history`]); every other fact must be perceived now.
pub fn check_kernel(
    world: &SimWorld,
    kernel: &[String],
    perceived: &[String],
    monotone: &[String],
) -> KernelCheck {
    let perceived: BTreeSet<String> = perceived.iter().map(|a| normalise(a)).collect();
    let mut out = KernelCheck::default();
    for fact in kernel.iter().map(|a| normalise(a)) {
        if knowable(world, &fact) {
            let held = perceived.contains(&fact)
                || (monotone.iter().any(|m| m == predicate_of(&fact))
                    && world.history.contains(&fact));
            out.checked.push(FactCheck { fact, held });
        } else {
            out.unchecked.push(fact);
        }
    }
    out
}

/// The side of `cube` that faces up, if a named one does.
pub fn side_up(world: &SimWorld, cube: &str) -> Option<String> {
    let spec = world.scene.cube(cube)?;
    let pose = world.cube_pose(cube)?;
    let cos_tol = world.scene.perception.angle_tolerance_deg.to_radians().cos();
    spec.sides.iter().find_map(|(key, side)| {
        let n = face_key_normal(key)?;
        let w = pose.rotation * Vector3::new(n[0], n[1], n[2]);
        (w.z >= cos_tol).then(|| side.clone())
    })
}

/// How perceived facts differ from the expected ones.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct FactDiff {
    /// Expected (over perceivable predicates) but not perceived: these stop execution.
    pub missing: Vec<String>,
    /// Perceived, over the objects the expectation mentions, but not expected (information).
    pub unexpected: Vec<String>,
}

impl FactDiff {
    /// True when every expected fact was perceived.
    pub fn holds(&self) -> bool {
        self.missing.is_empty()
    }
}

/// The predicate of an atom string `(p a b)`.
pub fn predicate_of(atom: &str) -> &str {
    atom.trim()
        .trim_start_matches('(')
        .trim_end_matches(')')
        .split_whitespace()
        .next()
        .unwrap_or("")
}

/// `( P  A B )` → `(p a b)`.
pub fn normalise(atom: &str) -> String {
    let inner = atom.trim().trim_start_matches('(').trim_end_matches(')').to_lowercase();
    format!("({})", inner.split_whitespace().collect::<Vec<_>>().join(" "))
}

/// Compares `expected` atoms with `perceived` ones, over the predicates in `perceivable`;
/// expected atoms of other predicates are ignored.
pub fn compare_facts(expected: &[String], perceived: &[String], perceivable: &[&str]) -> FactDiff {
    let perceived: BTreeSet<String> = perceived.iter().map(|a| normalise(a)).collect();
    let expected: BTreeSet<String> = expected
        .iter()
        .map(|a| normalise(a))
        .filter(|a| perceivable.contains(&predicate_of(a)))
        .collect();
    let missing = expected.difference(&perceived).cloned().collect();
    let unexpected = if expected.is_empty() {
        Vec::new()
    } else {
        let preds: BTreeSet<&str> = expected.iter().map(|a| predicate_of(a)).collect();
        perceived
            .difference(&expected)
            .filter(|a| preds.contains(predicate_of(a)))
            .cloned()
            .collect()
    };
    FactDiff { missing, unexpected }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comparison_ignores_unperceivable_predicates_and_case() {
        let expected = vec![
            "(ON-PLATFORM cube-a platform-b)".to_string(),
            "(inspected cube-a platform-a)".to_string(),
        ];
        let perceived = vec!["(on-platform cube-a platform-b)".to_string()];
        let d = compare_facts(&expected, &perceived, &["on-platform", "holding"]);
        assert!(d.holds(), "{d:?}");
        let d = compare_facts(
            &expected,
            &["(on-platform cube-a platform-a)".to_string()],
            &["on-platform"],
        );
        assert_eq!(d.missing, vec!["(on-platform cube-a platform-b)".to_string()]);
        assert_eq!(d.unexpected, vec!["(on-platform cube-a platform-a)".to_string()]);
    }
}
