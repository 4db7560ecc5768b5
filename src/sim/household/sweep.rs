//! Joint moves checked against the kitchen's fixtures before they run. A joint move is
//! interpolated in joint space, so the links and the hand sweep a path no line was solved
//! for: a wrist turned over on the way to a handle catches the closed door's bar, a fold into
//! the carry pose lifts an open oven door shut. [`Sweep`] places the arm's own collision
//! shapes (the URDF's, as loaded into the physics world) along the move by forward kinematics
//! and tests them against every fixture's panel and handle at the value it will have then;
//! [`clear_joint_move`] goes round a move that sweeps into one, through one of
//! [`Sweep::detours`].

use crate::sim::kinematics::{self, JointVector, ARM_DOF};
use crate::sim::kitchen::part_pose;
// The fingers are taken open, the widest the hand is.
use crate::sim::robot::FINGER_MAX;
use crate::sim::skills::{joint_move, Segment};
use crate::sim::world::{from_iso, SimWorld};
use nalgebra::{Isometry3, Translation3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::query;
use rapier3d::prelude::{Pose, RigidBodyHandle, SharedShape};
use std::collections::BTreeSet;

/// How near (m) the arm's shapes may pass a fixture's panel or handle: the arm lags its
/// planned path by up to a few millimetres.
const CLEARANCE: f32 = 0.01;
/// A joint move is checked at one sample per this much of its largest joint travel (rad).
const STEP: f64 = 0.04;
/// Longest step (rad, any joint) of [`Sweep::connect`]'s trees.
const GROW: f64 = 0.3;
/// Samples [`Sweep::connect`] draws before it gives up.
const TRIES: usize = 400;
/// What [`Sweep::touching_any`] calls the scene's obstacles (with the collider's index).
pub(super) const SCENE: &str = "the scene";
/// The fingers' joint origin on the hand (m, the URDF's `panda_finger_joint*`).
const FINGER_Z: f64 = 0.0584;

/// Where on the arm a collision shape sits.
#[derive(Clone, Copy, Debug)]
enum Link {
    /// The mount (`panda_link0`).
    Mount,
    /// Link frame 1..7 (index 0..6).
    Arm(usize),
    Hand,
    /// A finger, +1 along the hand's y or -1.
    Finger(f64),
}

/// The arm's and the fixtures' shapes for checking moves from one base pose.
pub(super) struct Sweep {
    base: Isometry3<f64>,
    arm: Vec<(Link, Isometry3<f64>, SharedShape)>,
    /// Each fixture's part shapes, placed in the world: (fixture, pose, shape).
    parts: Vec<(String, Pose, SharedShape, Aabb)>,
    /// Everything else the arm could run into where it is now: the scene's fixed shapes
    /// (the floor, counters, carcasses, shelves) and the items not in the hand.
    obstacles: Vec<(String, Pose, SharedShape, Aabb)>,
}

impl Sweep {
    /// The arm on its mount at `base` (world), the fixtures where they are now except those
    /// `set` to another value (the fixture a skill has just moved, at the value it moved it to).
    pub(super) fn new(world: &SimWorld, base: &Isometry3<f64>, set: &[(&str, f64)]) -> Sweep {
        let mut arm = Vec::new();
        for link in &world.robot.links {
            let at = match link.name.as_str() {
                "panda_link0" => Link::Mount,
                "panda_hand" => Link::Hand,
                "panda_leftfinger" => Link::Finger(1.0),
                "panda_rightfinger" => Link::Finger(-1.0),
                name => match name.strip_prefix("panda_link").and_then(|n| n.parse::<usize>().ok())
                {
                    Some(n) if (1..=ARM_DOF).contains(&n) => Link::Arm(n - 1),
                    _ => continue,
                },
            };
            let Some(body) = world.physics.bodies.get(link.body) else { continue };
            for &ch in body.colliders() {
                let Some(c) = world.physics.colliders.get(ch) else { continue };
                let local = c.position_wrt_parent().map(crate::sim::world::to_iso);
                arm.push((at, local.unwrap_or_else(Isometry3::identity), c.shared_shape().clone()));
            }
        }
        let mut parts = Vec::new();
        if let (Some(k), Some(spec)) = (&world.kitchen, &world.scene.kitchen) {
            for f in &spec.fixtures {
                let Some(fb) = k.fixtures.get(&f.name) else { continue };
                let Some(body) = world.physics.bodies.get(fb.body) else { continue };
                let value = set
                    .iter()
                    .find(|(n, _)| *n == f.name)
                    .map(|(_, v)| *v)
                    .or_else(|| world.fixture_value(&f.name))
                    .unwrap_or(0.0);
                let pose = part_pose(f, value);
                for &ch in body.colliders() {
                    let Some(c) = world.physics.colliders.get(ch) else { continue };
                    let local = c.position_wrt_parent().map(crate::sim::world::to_iso);
                    let at = pose * local.unwrap_or_else(Isometry3::identity);
                    let pose = from_iso(&at);
                    let aabb = c.shape().compute_aabb(&pose);
                    parts.push((f.name.clone(), pose, c.shared_shape().clone(), aabb));
                }
            }
        }
        let mut own: std::collections::HashSet<RigidBodyHandle> =
            world.robot.links.iter().map(|l| l.body).collect();
        if let Some(k) = &world.kitchen {
            own.extend(k.fixtures.values().map(|fb| fb.body));
            let held = world
                .attached
                .as_ref()
                .map(|a| a.cube.as_str())
                .into_iter()
                .chain(k.tool.as_deref());
            own.extend(held.filter_map(|item| world.cubes.get(item)).map(|c| c.body));
        }
        let obstacles = world
            .physics
            .colliders
            .iter()
            .filter(|(_, c)| !c.parent().is_some_and(|b| own.contains(&b)))
            .map(|(h, c)| {
                let (index, _) = h.into_raw_parts();
                let aabb = c.shape().compute_aabb(c.position());
                (
                    format!("{SCENE} (collider {index})"),
                    *c.position(),
                    c.shared_shape().clone(),
                    aabb,
                )
            })
            .collect();
        Sweep { base: *base, arm, parts, obstacles }
    }

    /// The arm's shapes placed for configuration `q` (world).
    fn arm_at(&self, q: &JointVector) -> impl Iterator<Item = (Pose, &SharedShape)> + '_ {
        let frames = kinematics::link_frames(q);
        let hand = kinematics::hand_on(&frames);
        self.arm.iter().map(move |(link, local, shape)| {
            let frame = match link {
                Link::Mount => Isometry3::identity(),
                Link::Arm(i) => frames[*i],
                Link::Hand => hand,
                Link::Finger(side) => hand * Translation3::new(0.0, side * FINGER_MAX, FINGER_Z),
            };
            (from_iso(&(self.base * frame * local)), shape)
        })
    }

    /// What the arm at `q` comes within [`CLEARANCE`] of: the fixtures by name, and the
    /// obstacles (named [`SCENE`] and their collider) when `obstacles` is set.
    pub(super) fn touching_any(&self, q: &JointVector, obstacles: bool) -> BTreeSet<String> {
        let near = |a: &Pose, s: &SharedShape, b: &Pose, t: &SharedShape| {
            query::distance(a, s.as_ref(), b, t.as_ref()).is_ok_and(|d| d.distance < CLEARANCE)
        };
        let mut out = BTreeSet::new();
        for (at, shape) in self.arm_at(q) {
            let reach = shape.compute_aabb(&at).loosened(CLEARANCE);
            let others = self.parts.iter().chain(if obstacles { &self.obstacles[..] } else { &[] });
            for (name, pose, part, aabb) in others {
                if reach.intersects(aabb) && !out.contains(name) && near(&at, shape, pose, part) {
                    out.insert(name.clone());
                }
            }
        }
        out
    }

    /// The first fixture a joint move from `from` to `to` sweeps the arm into, of those
    /// neither end of the move is already against (a move that starts or ends at a handle
    /// is meant to be there).
    pub(super) fn hit(&self, from: &JointVector, to: &JointVector) -> Option<String> {
        self.hit_any(from, to, false)
    }

    /// What either end of a move from `from` to `to` is already against.
    fn ends(&self, from: &JointVector, to: &JointVector, obstacles: bool) -> BTreeSet<String> {
        self.touching_any(from, obstacles)
            .union(&self.touching_any(to, obstacles))
            .cloned()
            .collect()
    }

    /// As [`Sweep::hit`], the scene's obstacles too when `obstacles` is set.
    pub(super) fn hit_any(
        &self,
        from: &JointVector,
        to: &JointVector,
        obstacles: bool,
    ) -> Option<String> {
        self.first_on(from, to, &self.ends(from, to, obstacles), obstacles, false)
    }

    /// The first of the fixtures (and obstacles when `obstacles` is set) not in `ignore` that
    /// the arm comes against on the way from `from` to `to`, at `to` too when `to_included`.
    fn first_on(
        &self,
        from: &JointVector,
        to: &JointVector,
        ignore: &BTreeSet<String>,
        obstacles: bool,
        to_included: bool,
    ) -> Option<String> {
        let travel = from.iter().zip(to).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let n = (travel / STEP).ceil().max(1.0) as usize;
        let last = if to_included { n } else { n - 1 };
        (1..=last).find_map(|k| {
            let s = k as f64 / n as f64;
            let q: JointVector = std::array::from_fn(|j| from[j] + (to[j] - from[j]) * s);
            self.touching_any(&q, obstacles).into_iter().find(|f| !ignore.contains(f))
        })
    }

    /// A way from `from` to `to` through free configurations, by RRT-Connect (Kuffner and
    /// LaValle 2000): two trees grown toward random configurations (a fixed seed, so the same
    /// move gets the same way) in steps of at most [`GROW`] rad, until they meet; the path
    /// shortened by joining each waypoint to the farthest later one it reaches in a straight
    /// line. Every edge stays clear of the fixtures and the obstacles the ends do not already
    /// touch. The waypoints after `from`, ending with `to`; `None` after [`TRIES`] samples.
    pub(super) fn connect(&self, from: &JointVector, to: &JointVector) -> Option<Vec<JointVector>> {
        let ends = self.ends(from, to, true);
        let clear =
            |a: &JointVector, b: &JointVector| self.first_on(a, b, &ends, true, true).is_none();
        // Sample within 1 rad of the box the two ends span, inside the joint limits.
        let lo: JointVector =
            std::array::from_fn(|j| (from[j].min(to[j]) - 1.0).max(kinematics::Q_MIN[j]));
        let hi: JointVector =
            std::array::from_fn(|j| (from[j].max(to[j]) + 1.0).min(kinematics::Q_MAX[j]));
        let mut rng = ChaCha8Rng::seed_from_u64(0x5eed);
        let dist = |a: &JointVector, b: &JointVector| {
            a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
        };
        let toward = |a: &JointVector, b: &JointVector| -> JointVector {
            let d = dist(a, b);
            if d <= GROW {
                return *b;
            }
            std::array::from_fn(|j| a[j] + (b[j] - a[j]) * GROW / d)
        };
        // Nodes and their parents, one tree from each end.
        let mut trees: [Vec<(JointVector, usize)>; 2] = [vec![(*from, 0)], vec![(*to, 0)]];
        let nearest = |tree: &[(JointVector, usize)], q: &JointVector| {
            (0..tree.len())
                .min_by(|&a, &b| dist(&tree[a].0, q).total_cmp(&dist(&tree[b].0, q)))
                .unwrap_or(0)
        };
        let mut meet = None;
        'grow: for k in 0..TRIES {
            let (grow, other) = if k % 2 == 0 { (0, 1) } else { (1, 0) };
            let sample: JointVector = std::array::from_fn(|j| rng.gen_range(lo[j]..=hi[j]));
            let near = nearest(&trees[grow], &sample);
            let q_new = toward(&trees[grow][near].0, &sample);
            if !clear(&trees[grow][near].0, &q_new) {
                continue;
            }
            trees[grow].push((q_new, near));
            let new_index = trees[grow].len() - 1;
            // The other tree straight toward the new node, as far as it stays clear.
            let mut at = nearest(&trees[other], &q_new);
            loop {
                let q = toward(&trees[other][at].0, &q_new);
                if !clear(&trees[other][at].0, &q) {
                    break;
                }
                trees[other].push((q, at));
                at = trees[other].len() - 1;
                if dist(&q, &q_new) < 1e-9 {
                    meet = Some(if grow == 0 { (new_index, at) } else { (at, new_index) });
                    break 'grow;
                }
            }
        }
        let (a, b) = meet?;
        let walk = |tree: &[(JointVector, usize)], mut i: usize| {
            let mut out = vec![tree[i].0];
            while i != 0 {
                i = tree[i].1;
                out.push(tree[i].0);
            }
            out
        };
        let mut path = walk(&trees[0], a);
        path.reverse();
        path.extend(walk(&trees[1], b).into_iter().skip(1));
        // Shortcut: from each waypoint, straight to the farthest one reachable.
        let mut short = vec![path[0]];
        let mut i = 0;
        while i + 1 < path.len() {
            let j = (i + 1..path.len()).rev().find(|&j| clear(&path[i], &path[j])).unwrap_or(i + 1);
            short.push(path[j]);
            i = j;
        }
        Some(short.into_iter().skip(1).collect())
    }

    /// Ways round a move from `from` to `to` through one configuration, in the order tried:
    /// the wrist (joints 5 to 7) first, then the shoulder and elbow; the shoulder and elbow
    /// first; through `tucked` (the carry pose).
    pub(super) fn detours(
        from: &JointVector,
        to: &JointVector,
        tucked: &JointVector,
    ) -> [(JointVector, &'static str); 3] {
        let split = |first: &JointVector, second: &JointVector| -> JointVector {
            std::array::from_fn(|j| if j < 4 { first[j] } else { second[j] })
        };
        [
            (split(from, to), "the wrist turned first"),
            (split(to, from), "the shoulder and elbow first"),
            (*tucked, "through the carry pose"),
        ]
    }
}

/// A joint move from `from` to `to` at `fraction` of the joint limits, checked against the
/// fixtures ([`Sweep`]): the direct move where it is clear, else the first of
/// [`Sweep::detours`] whose two legs are, else the way [`Sweep::connect`] finds, else the
/// direct move as it is. The note says which
/// fixture the direct move would have swept and how the arm went round it.
#[allow(clippy::too_many_arguments)]
pub(super) fn clear_joint_move(
    world: &SimWorld,
    base: &Isometry3<f64>,
    set: &[(&str, f64)],
    from: &JointVector,
    to: &JointVector,
    fraction: f64,
    label: &'static str,
) -> (Vec<Segment>, Option<String>) {
    let direct = || vec![joint_move(from, to, fraction, label)];
    let Some(tucked) = world.scene.kitchen.as_ref().map(|s| s.base.carry) else {
        return (direct(), None);
    };
    let sweep = Sweep::new(world, base, set);
    let Some(fixture) = sweep.hit(from, to) else { return (direct(), None) };
    let ends = sweep.ends(from, to, true);
    let same =
        |a: &JointVector, b: &JointVector| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
    for (via, how) in Sweep::detours(from, to, &tucked) {
        if same(&via, from) || same(&via, to) {
            continue;
        }
        // A way round must keep clear of the rest of the scene too (the direct move is
        // checked against the fixtures only, as it ran before), and only the move's own ends
        // may touch: the configuration it goes through may not.
        let leg1 = sweep.first_on(from, &via, &ends, true, true);
        let leg2 = sweep.first_on(&via, to, &ends, true, false);
        if leg1.is_none() && leg2.is_none() {
            return (
                vec![
                    joint_move(from, &via, fraction, label),
                    joint_move(&via, to, fraction, label),
                ],
                Some(format!("{label}: {how}, clear of {fixture}")),
            );
        }
    }
    if let Some(way) = sweep.connect(from, to) {
        let mut segments = Vec::new();
        let mut at = *from;
        for q in &way {
            segments.push(joint_move(&at, q, fraction, label));
            at = *q;
        }
        let n = way.len().saturating_sub(1);
        return (
            segments,
            Some(format!("{label}: round {fixture} through {n} free configurations")),
        );
    }
    (direct(), Some(format!("{label}: sweeps {fixture}; no way round found")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::kitchen::base_iso;
    use crate::sim::scene::Scene;

    fn kitchen() -> SimWorld {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(root.join("assets/scenes/kitchen.toml"))
            .expect("the bundled kitchen scene");
        let scene = Scene::from_toml(&text).expect("kitchen.toml parses");
        SimWorld::new(scene).expect("the kitchen world builds")
    }

    /// The shapes placed by forward kinematics are where the physics world has the arm's
    /// colliders (the same frames, so the check tests the arm that runs).
    #[test]
    fn shapes_sit_where_the_physics_has_them() {
        let mut world = kitchen();
        let base = world.kitchen.as_ref().expect("a kitchen").base;
        world.set_base(base);
        world.step();
        let sweep = Sweep::new(&world, &world.base_pose(), &[]);
        let q = world.arm_q();
        let frames = kinematics::link_frames(&q);
        let hand = kinematics::hand_pose(&q);
        let mut checked = 0;
        for link in &world.robot.links {
            let Some(body) = world.physics.bodies.get(link.body) else { continue };
            let at = match link.name.as_str() {
                "panda_link0" => Isometry3::identity(),
                "panda_hand" => hand,
                name => match name.strip_prefix("panda_link").and_then(|n| n.parse::<usize>().ok())
                {
                    Some(n) if (1..=ARM_DOF).contains(&n) => frames[n - 1],
                    _ => continue,
                },
            };
            let want = sweep.base * at;
            let got = crate::sim::world::to_iso(body.position());
            assert!(
                (want.translation.vector - got.translation.vector).norm() < 2e-3,
                "{}: {:?} against {:?}",
                link.name,
                want.translation,
                got.translation
            );
            assert!(want.rotation.angle_to(&got.rotation) < 1e-2, "{}", link.name);
            checked += 1;
        }
        assert_eq!(checked, ARM_DOF + 2, "link0..7 and the hand");
    }

    /// A move that sweeps the fingers through the closed fridge door's bar is caught (and is
    /// not with the door set open), and the carry pose at the start is clear of everything.
    #[test]
    fn a_move_through_a_door_is_caught_and_the_carry_pose_is_clear() {
        let world = kitchen();
        let spec = world.scene.kitchen.as_ref().expect("a kitchen spec");
        let fridge = spec.fixture("fridge-door").expect("a fridge door");
        let handle = crate::sim::kitchen::handle_grasp(fridge, 0.0);
        // The base 0.55 m in front of the fridge's handle, facing it.
        let into = handle.rotation * nalgebra::Vector3::z();
        let stand = handle.translation.vector - into * 0.55;
        let base = base_iso([stand.x, stand.y, into.y.atan2(into.x)], spec.base.mount_height);
        let sweep = Sweep::new(&world, &base, &[]);
        let carry = spec.base.carry;
        assert!(
            sweep.touching_any(&carry, true).is_empty(),
            "{:?}",
            sweep.touching_any(&carry, true)
        );
        // The hand on the handle, its fingers round the bar.
        let through = handle;
        let q = kinematics::solve_ik(
            &(base.inverse() * through),
            &carry,
            &kinematics::IkOptions::default(),
        )
        .expect("the arm reaches the handle")
        .q;
        // A joint move straight onto the grasp sweeps the fingers across the bar (why the
        // skills come in along a line from the pre-grasp).
        assert_eq!(sweep.hit(&carry, &q).as_deref(), Some("fridge-door"));
        // With the door swung wide open, the same move is clear of it.
        let open = Sweep::new(&world, &base, &[("fridge-door", 1.6)]);
        assert_eq!(open.hit(&carry, &q), None);
        // The checked move says what it went round, or that it found no way; a clear move
        // is the one joint move, with no note.
        let (segments, note) = clear_joint_move(&world, &base, &[], &carry, &q, 0.5, "test");
        let note = note.expect("a note for a move that sweeps the door");
        assert!(note.contains("fridge-door"), "{note}");
        let way = sweep.connect(&carry, &q).expect("a way round the bar");
        let legs = if note.contains("free configurations") { way.len() } else { 2 };
        assert_eq!(segments.len(), legs, "{note}");
        let set = [("fridge-door", 1.6)];
        let (segments, note) = clear_joint_move(&world, &base, &set, &carry, &q, 0.5, "test");
        assert_eq!((segments.len(), note), (1, None));
        // The way round: every edge of it clear, ending at the goal, the same for the same
        // move.
        let ends = sweep.ends(&carry, &q, true);
        let mut at = carry;
        for w in &way {
            assert_eq!(sweep.first_on(&at, w, &ends, true, true), None);
            at = *w;
        }
        assert_eq!(way.last(), Some(&q));
        assert_eq!(sweep.connect(&carry, &q), Some(way));
    }
}
