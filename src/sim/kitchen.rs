//! The kitchen: a mobile base under the Panda, fixed furniture, articulated fixtures (hinged
//! doors, a drawer, knobs and a tap lever on revolute or prismatic joints with friction and a
//! closing detent, a push button on a spring), appliances that act on what is inside them
//! (the microwave heats while its door is closed and its cycle runs, the oven bakes while its
//! knob is on and its door closed), the tap that fills a glass held under its spout, and the
//! items of the household domains. All of it is data (`[kitchen]` of a scene file).
//!
//! What is physical and what is stated:
//! - fixtures move only through their joints, driven by the hand: on grasp, with both fingers
//!   touching the handle, the hand is attached to the handle by a fixed joint (stated attach),
//!   the arm follows the hinge's arc (or the slide) by differential IK, and the door follows
//!   by the joint constraint against its friction and detent;
//! - the base is holonomic and kinematic (x, y, yaw): the arm's root body is moved along the
//!   drive; it has no wheels and no collider;
//! - heating, baking and filling are state read off the physics (what is inside which
//!   volume, door angles, knob angles, the button's travel), not rigid-body physics;
//! - the opener clips onto the hand's tool mount (an attach, stated), so the fingers stay free
//!   for the bottle; opening the bottle releases its cap's fixed joint next to the opener.

use super::world::{from_iso, to_iso, CubeBody};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The kitchen part of a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KitchenSpec {
    pub base: BaseSpec,
    pub stations: Vec<StationSpec>,
    #[serde(default)]
    pub furniture: Vec<FurnitureSpec>,
    #[serde(default)]
    pub fixtures: Vec<FixtureSpec>,
    #[serde(default)]
    pub volumes: Vec<VolumeSpec>,
    #[serde(default)]
    pub surfaces: Vec<SurfaceSpec>,
    #[serde(default)]
    pub appliances: Vec<ApplianceSpec>,
    #[serde(default)]
    pub taps: Vec<TapSpec>,
    #[serde(default)]
    pub items: Vec<ItemSpec>,
    /// Bounds of `--randomize`.
    pub randomize: RandomizeSpec,
}

/// The holonomic base carrying the arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseSpec {
    /// Height of the arm's mount (`panda_link0`) above the floor (m).
    pub mount_height: f64,
    /// Start pose `(x, y, yaw)` (m, m, rad).
    pub start: [f64; 3],
    /// Top speed (m/s) and yaw rate (rad/s) of drives.
    pub speed: f64,
    pub yaw_rate: f64,
    /// Top acceleration (m/s²) and yaw acceleration (rad/s²) of drives.
    pub accel: f64,
    pub yaw_accel: f64,
    /// Arm configuration while driving and between skills.
    pub carry: [f64; 7],
}

/// A named base pose: a location of the domains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationSpec {
    pub name: String,
    /// `(x, y, yaw)`.
    pub pose: [f64; 3],
    /// Fixtures, items and surfaces the arm must reach from here (checked on arrival).
    #[serde(default)]
    pub reach: Vec<String>,
    /// The arm's carry pose while the base stands here, where the base's own carry pose
    /// would put the hand into a fixture (a closed door's handle bar right in front of the
    /// station); the base's carry elsewhere.
    #[serde(default)]
    pub carry: Option<[f64; 7]>,
}

/// Fixed furniture: a box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FurnitureSpec {
    pub name: String,
    pub center: [f64; 3],
    pub half_extents: [f64; 3],
}

/// How a fixture moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// An articulated part: a door, a drawer, a knob, a lever, a button.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixtureSpec {
    pub name: String,
    pub joint: JointKind,
    /// A point on the hinge axis (revolute) or the part's closed reference (prismatic), world.
    pub origin: [f64; 3],
    /// Joint axis (world, unit): positive values open.
    pub axis: [f64; 3],
    /// Joint range (rad or m); 0 is closed / off.
    pub range: [f64; 2],
    /// The moving panel (box) at joint value 0: centre relative to `origin`, half extents.
    pub panel_center: [f64; 3],
    pub panel_half: [f64; 3],
    pub mass: f64,
    /// The handle bar (box) at joint value 0: centre relative to `origin`, half extents.
    pub handle: [f64; 3],
    pub handle_half: [f64; 3],
    /// Outward direction from the handle toward the hand at value 0 (world, unit).
    pub approach: [f64; 3],
    /// Turn of the hand about the approach axis (deg): 0 closes the fingers horizontally
    /// (vertical bars), 90 vertically (horizontal bars).
    #[serde(default)]
    pub grasp_roll_deg: f64,
    /// Coulomb friction of the joint (N m or N).
    pub friction: f64,
    /// Below this value (rad or m) a detent pulls the part to 0 (a latch, a magnet seal)...
    #[serde(default)]
    pub detent: f64,
    /// ...with this stiffness (N m/rad or N/m).
    #[serde(default)]
    pub detent_stiffness: f64,
    /// A spring back to 0 over the whole range (buttons), N m/rad or N/m.
    #[serde(default)]
    pub spring: f64,
    /// Value the skills drive it to when they open / switch it on.
    pub open_value: f64,
}

/// A box-shaped region (the inside of an appliance or a cupboard).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeSpec {
    pub name: String,
    pub center: [f64; 3],
    pub half_extents: [f64; 3],
    /// Where items are put inside, `(x, y)` on its floor.
    pub slots: Vec<[f64; 2]>,
}

/// A place items stand on (a counter top, a table, a shelf).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    pub name: String,
    /// Height of the top (m).
    pub height: f64,
    /// Extent `[x_min, x_max, y_min, y_max]`.
    pub extent: [f64; 4],
    /// Where items are put, `(x, y)`.
    pub slots: Vec<[f64; 2]>,
}

/// What an appliance does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ApplianceKind {
    /// A press of `button` with the door closed starts a cycle of `cycle_s`, a press while it
    /// runs or opening the door stops it; items inside heat while it runs.
    Microwave,
    /// Heats items inside while `knob` is above `on_above` and the door is closed.
    Oven,
}

/// An appliance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApplianceSpec {
    pub name: String,
    pub kind: ApplianceKind,
    pub door: String,
    pub volume: String,
    #[serde(default)]
    pub button: Option<String>,
    #[serde(default)]
    pub knob: Option<String>,
    /// Button travel (m) that counts as pressed / knob angle (rad) that counts as on.
    pub on_above: f64,
    /// The door counts as closed below this (rad).
    pub door_closed_below: f64,
    /// Length of a cycle (s).
    #[serde(default)]
    pub cycle_s: f64,
    /// Heating time an item needs to count as done (s).
    pub done_after_s: f64,
}

/// A tap: its lever fixture, its spout and its flow.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TapSpec {
    pub name: String,
    pub lever: String,
    /// Water runs while the lever is above this (rad).
    pub open_above: f64,
    /// Mouth of the spout (world).
    pub spout: [f64; 3],
    /// Flow (litres per second).
    pub flow_lps: f64,
}

/// An item: a cylinder standing upright.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ItemSpec {
    pub name: String,
    pub radius: f64,
    pub height: f64,
    pub mass: f64,
    /// Centre of the bottom face at the start (world).
    pub position: [f64; 3],
    /// Holds this much water (litres), if a vessel.
    #[serde(default)]
    pub capacity_l: Option<f64>,
    /// Carries a crown cap (a bottle).
    #[serde(default)]
    pub cap: bool,
    /// A tool that clips onto the hand's tool mount instead of being held by the fingers.
    #[serde(default)]
    pub tool: bool,
}

/// Bounds of `--randomize SEED`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomizeSpec {
    /// Base start offset (m) and yaw (rad), each within ±.
    pub base_xy: f64,
    pub base_yaw: f64,
    /// Item positions (m) and yaws (rad), each within ±.
    pub item_xy: f64,
    pub item_yaw: f64,
    /// Closed fixtures start within `[0, fixture_closed]` of their range (inside the detent).
    pub fixture_closed: f64,
}

impl KitchenSpec {
    /// Consistency checks (names exist, ranges sensible).
    pub fn check(&self) -> Result<(), String> {
        let fixture = |n: &str| self.fixtures.iter().any(|f| f.name == n);
        let volume = |n: &str| self.volumes.iter().any(|v| v.name == n);
        for f in &self.fixtures {
            if !(f.range[0] <= 0.0 && f.range[1] > 0.0) {
                return Err(format!("fixture {}: range must contain 0 and open upwards", f.name));
            }
            if f.open_value <= 0.0 || f.open_value > f.range[1] {
                return Err(format!("fixture {}: open_value outside the range", f.name));
            }
            if (norm(f.axis) - 1.0).abs() > 1e-3 || (norm(f.approach) - 1.0).abs() > 1e-3 {
                return Err(format!("fixture {}: axis and approach must be unit vectors", f.name));
            }
        }
        for a in &self.appliances {
            if !fixture(&a.door) || !volume(&a.volume) {
                return Err(format!("appliance {}: unknown door or volume", a.name));
            }
            for part in a.button.iter().chain(a.knob.iter()) {
                if !fixture(part) {
                    return Err(format!("appliance {}: unknown fixture {part}", a.name));
                }
            }
        }
        for t in &self.taps {
            if !fixture(&t.lever) {
                return Err(format!("tap {}: unknown lever {}", t.name, t.lever));
            }
        }
        for s in &self.stations {
            for r in &s.reach {
                let known = fixture(r)
                    || self.items.iter().any(|i| &i.name == r)
                    || self.surfaces.iter().any(|x| &x.name == r)
                    || volume(r);
                if !known {
                    return Err(format!(
                        "station {}: reach target {r} is not in the scene",
                        s.name
                    ));
                }
            }
        }
        for i in &self.items {
            if !(i.radius > 0.0 && i.height > 0.0 && i.mass > 0.0) {
                return Err(format!("item {} needs a positive radius, height and mass", i.name));
            }
        }
        Ok(())
    }

    pub fn fixture(&self, name: &str) -> Option<&FixtureSpec> {
        self.fixtures.iter().find(|f| f.name == name)
    }
    pub fn item(&self, name: &str) -> Option<&ItemSpec> {
        self.items.iter().find(|f| f.name == name)
    }
    pub fn station(&self, name: &str) -> Option<&StationSpec> {
        self.stations.iter().find(|f| f.name == name)
    }
    /// The arm's carry pose for a base at `base`: the nearest station's own (within
    /// [`AT_LOCATION`]) if it states one, else the base's.
    pub fn carry_at(&self, base: &[f64; 3]) -> [f64; 7] {
        let d = |s: &&StationSpec| (s.pose[0] - base[0]).hypot(s.pose[1] - base[1]);
        self.stations
            .iter()
            .filter(|s| AT_LOCATION.holds(base, &s.pose))
            .min_by(|a, b| d(a).total_cmp(&d(b)))
            .and_then(|s| s.carry)
            .unwrap_or(self.base.carry)
    }
    pub fn volume(&self, name: &str) -> Option<&VolumeSpec> {
        self.volumes.iter().find(|f| f.name == name)
    }
    pub fn surface(&self, name: &str) -> Option<&SurfaceSpec> {
        self.surfaces.iter().find(|f| f.name == name)
    }
    pub fn appliance(&self, name: &str) -> Option<&ApplianceSpec> {
        self.appliances.iter().find(|f| f.name == name)
    }
    pub fn tap(&self, name: &str) -> Option<&TapSpec> {
        self.taps.iter().find(|f| f.name == name)
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

pub(crate) fn vec3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn rv(a: Vector3<f64>) -> Vector {
    Vector::new(a.x as f32, a.y as f32, a.z as f32)
}

/// A fixture in the world.
#[derive(Clone, Debug)]
pub struct FixtureBody {
    pub name: String,
    pub body: RigidBodyHandle,
    pub handle_collider: ColliderHandle,
    pub joint: ImpulseJointHandle,
    pub in_detent: Option<bool>,
}

/// Kitchen state in the world.
#[derive(Clone, Debug, Default)]
pub struct KitchenState {
    /// Current base pose `(x, y, yaw)`.
    pub base: [f64; 3],
    /// Root body of the arm.
    pub root: Option<RigidBodyHandle>,
    pub fixtures: BTreeMap<String, FixtureBody>,
    /// The fixture whose handle the hand holds.
    pub grasped: Option<String>,
    /// The item on the tool mount.
    pub tool: Option<String>,
    /// Running microwave cycles: appliance → sim time it ends.
    pub cycles: BTreeMap<String, f64>,
    /// Whether each button was pressed at the last step (edge detection).
    pub pressed: BTreeMap<String, bool>,
    /// Heating received per item (s).
    pub heat: BTreeMap<String, f64>,
    /// Water per item (litres).
    pub water: BTreeMap<String, f64>,
    /// Caps still on their bottle: item → (cap body, fixed joint).
    pub caps: BTreeMap<String, (RigidBodyHandle, ImpulseJointHandle)>,
    /// Loose caps (after opening): item → cap body.
    pub loose_caps: BTreeMap<String, RigidBodyHandle>,
    /// The floor's collider (not drawn by the cameras: they see the scene's background there).
    pub floor: Option<ColliderHandle>,
}

/// Base pose as an isometry of the arm's mount.
pub fn base_iso(base: [f64; 3], mount_height: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(base[0], base[1], mount_height),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), base[2]),
    )
}

/// Builds the furniture, fixtures and caps into `physics`; items are built by the world as
/// graspable bodies. Returns the state.
pub fn build(
    physics: &mut PhysicsWorld,
    spec: &KitchenSpec,
    start_values: &BTreeMap<String, f64>,
) -> KitchenState {
    let mut state = KitchenState { base: spec.base.start, ..KitchenState::default() };
    // The floor (z = 0, 20 m square): an item knocked off a surface comes to rest on it
    // instead of falling without end. It is not furniture: the cameras and the map leave it out.
    state.floor = Some(
        physics.insert_collider(
            ColliderBuilder::cuboid(10.0, 10.0, 0.05)
                .translation(rv(Vector3::new(0.0, 0.0, -0.05)))
                .friction(0.8)
                .build(),
            None,
        ),
    );
    for f in &spec.furniture {
        physics.insert_collider(
            ColliderBuilder::cuboid(
                f.half_extents[0] as f32,
                f.half_extents[1] as f32,
                f.half_extents[2] as f32,
            )
            .translation(rv(vec3(f.center)))
            .friction(0.8)
            .build(),
            None,
        );
    }
    for f in &spec.fixtures {
        let origin = vec3(f.origin);
        let axis = Unit::new_normalize(vec3(f.axis));
        let v0 = start_values.get(&f.name).copied().unwrap_or(0.0);
        let pose0 = part_pose(f, v0);
        let anchor = physics.insert_body(RigidBodyBuilder::fixed().translation(rv(origin)).build());
        let body = physics.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(from_iso(&pose0))
                .linear_damping(2.0)
                .angular_damping(2.0)
                .build(),
        );
        let panel_mass = f.mass * 0.9;
        physics.insert_collider(
            ColliderBuilder::cuboid(
                f.panel_half[0] as f32,
                f.panel_half[1] as f32,
                f.panel_half[2] as f32,
            )
            .translation(rv(vec3(f.panel_center)))
            .mass(panel_mass as f32)
            .friction(0.6)
            .build(),
            Some(body),
        );
        let handle_collider = physics.insert_collider(
            ColliderBuilder::cuboid(
                f.handle_half[0] as f32,
                f.handle_half[1] as f32,
                f.handle_half[2] as f32,
            )
            .translation(rv(vec3(f.handle)))
            .mass((f.mass * 0.1) as f32)
            .friction(1.0)
            .build(),
            Some(body),
        );
        let lim = [f.range[0] as f32, f.range[1] as f32];
        let joint: GenericJoint = match f.joint {
            JointKind::Revolute => RevoluteJointBuilder::new(rv(axis.into_inner()))
                .limits(lim)
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(0.0, 50.0)
                .motor_max_force(f.friction as f32)
                .contacts_enabled(false)
                .build()
                .into(),
            JointKind::Prismatic => PrismaticJointBuilder::new(rv(axis.into_inner()))
                .limits(lim)
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(0.0, 200.0)
                .motor_max_force(f.friction as f32)
                .contacts_enabled(false)
                .build()
                .into(),
        };
        // Both frames sit at the origin with the axis as the joint axis; the body starts
        // turned (or slid) by v0 about it, which the joint reads as its value.
        let jh = physics.insert_impulse_joint(anchor, body, joint);
        state.fixtures.insert(
            f.name.clone(),
            FixtureBody { name: f.name.clone(), body, handle_collider, joint: jh, in_detent: None },
        );
    }
    state
}

/// The world pose of a fixture's moving part (the body its panel and handle hang on) at
/// joint value `value`: turned about the hinge through `origin`, or slid along the axis.
pub fn part_pose(spec: &FixtureSpec, value: f64) -> Isometry3<f64> {
    let origin = vec3(spec.origin);
    let axis = Unit::new_normalize(vec3(spec.axis));
    match spec.joint {
        JointKind::Revolute => Isometry3::from_parts(
            Translation3::from(origin),
            UnitQuaternion::from_axis_angle(&axis, value),
        ),
        JointKind::Prismatic => Isometry3::from_parts(
            Translation3::from(origin + axis.into_inner() * value),
            UnitQuaternion::identity(),
        ),
    }
}

/// The joint value of a fixture (rad or m), read off its body pose.
pub fn fixture_value(physics: &PhysicsWorld, spec: &FixtureSpec, fb: &FixtureBody) -> f64 {
    let Some(b) = physics.bodies.get(fb.body) else { return 0.0 };
    let pose = to_iso(b.position());
    let axis = vec3(spec.axis);
    match spec.joint {
        JointKind::Revolute => {
            let q = pose.rotation.quaternion();
            let v = Vector3::new(q.i, q.j, q.k);
            2.0 * v.dot(&axis).atan2(q.w)
        }
        JointKind::Prismatic => (pose.translation.vector - vec3(spec.origin)).dot(&axis),
    }
}

/// World pose of a fixture's grasp at joint value `value`: TCP on the handle, approach axis
/// pointing into it.
pub fn handle_grasp(spec: &FixtureSpec, value: f64) -> Isometry3<f64> {
    let origin = vec3(spec.origin);
    let axis = Unit::new_normalize(vec3(spec.axis));
    let (move_rot, shift) = match spec.joint {
        JointKind::Revolute => (UnitQuaternion::from_axis_angle(&axis, value), Vector3::zeros()),
        JointKind::Prismatic => (UnitQuaternion::identity(), axis.into_inner() * value),
    };
    let p = origin + shift + move_rot * vec3(spec.handle);
    let approach = move_rot * vec3(spec.approach);
    let roll =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), spec.grasp_roll_deg.to_radians());
    // A hand approaching along the joint's axis (a knob) turns with the joint; looking along
    // the same approach at every value, it did not, and the knob was never turned.
    let along = vec3(spec.approach).normalize().cross(&axis).norm() < 1e-6;
    let rot = if spec.joint == JointKind::Revolute && along {
        move_rot * super::kinematics::looking(&(-vec3(spec.approach))) * roll
    } else {
        super::kinematics::looking(&(-approach)) * roll
    };
    Isometry3::from_parts(Translation3::from(p), rot)
}

/// The hand's pose while following a fixture from `start` to `value`: on the handle, with
/// the hand turned by `turn` of the joint's rotation (a bar handle turns in the fingers, so
/// the hand need not turn with a door; a knob's grasp turns fully).
pub fn follow_pose(spec: &FixtureSpec, start: f64, value: f64, turn: f64) -> Isometry3<f64> {
    let at = handle_grasp(spec, value);
    let rot = handle_grasp(spec, start + (value - start) * turn).rotation;
    Isometry3::from_parts(at.translation, rot)
}

/// A hinged door leaf at one joint value, in the plane across its (vertical) hinge: the hinge
/// point, the unit axis, `u` from the hinge toward the free edge, `n` outward (the handle's
/// side), the radius of the free edge and the outer face's offset along `n`.
#[derive(Clone, Copy, Debug)]
pub struct Leaf {
    pub hinge: Vector3<f64>,
    pub axis: Vector3<f64>,
    pub u: Vector3<f64>,
    pub n: Vector3<f64>,
    pub radius: f64,
    pub face: f64,
}

impl Leaf {
    /// `p` in the leaf's coordinates: (along `u`, along `n`, along the axis).
    pub fn coords(&self, p: &Vector3<f64>) -> (f64, f64, f64) {
        let r = p - self.hinge;
        (r.dot(&self.u), r.dot(&self.n), r.dot(&self.axis))
    }

    /// The point at `(s, t)` of the leaf's plane coordinates, at height `w` along the axis.
    pub fn point(&self, s: f64, t: f64, w: f64) -> Vector3<f64> {
        self.hinge + self.u * s + self.n * t + self.axis * w
    }
}

/// The leaf of a revolute fixture with a vertical hinge (a door), at joint value `value`;
/// `None` for other fixtures (drawers, knobs, levers, bottom-hinged doors).
pub fn leaf(spec: &FixtureSpec, value: f64) -> Option<Leaf> {
    let axis = vec3(spec.axis);
    if spec.joint != JointKind::Revolute || axis.z.abs() < 0.9 || !bar_handle(spec) {
        return None;
    }
    let rot = UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), value);
    let c = vec3(spec.panel_center);
    let h = vec3(spec.panel_half);
    let flat = |v: Vector3<f64>| v - axis * v.dot(&axis);
    let u0 = flat(c);
    if u0.norm() < 1e-6 {
        return None;
    }
    let u0 = u0.normalize();
    let n0 = flat(vec3(spec.approach)).normalize();
    let mut radius: f64 = 0.0;
    let mut face: f64 = 0.0;
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let corner = c + Vector3::new(sx * h.x, sy * h.y, sz * h.z);
                radius = radius.max(flat(corner).norm());
                face = face.max(corner.dot(&n0));
            }
        }
    }
    Some(Leaf { hinge: vec3(spec.origin), axis, u: rot * u0, n: rot * n0, radius, face })
}

/// Whether the fixture's handle is a bar away from its hinge (turns in the fingers).
pub fn bar_handle(spec: &FixtureSpec) -> bool {
    let h = vec3(spec.handle);
    let ax = vec3(spec.axis);
    spec.joint == JointKind::Revolute && (h - ax * h.dot(&ax)).norm() > 0.05
}

/// Per-step update: detents and springs, microwave cycles, heating, filling.
pub fn step(
    physics: &mut PhysicsWorld,
    spec: &KitchenSpec,
    state: &mut KitchenState,
    items: &BTreeMap<String, CubeBody>,
    tcp_pose: &Isometry3<f64>,
    time: f64,
    dt: f64,
) {
    let tcp = &tcp_pose.translation.vector;
    // Detents and springs: a position motor toward 0 inside the detent (or everywhere for a
    // spring), friction only outside.
    let held = state.grasped.clone();
    for f in &spec.fixtures {
        let Some(fb) = state.fixtures.get_mut(&f.name) else { continue };
        let v = fixture_value(physics, f, fb);
        if held.as_deref() == Some(f.name.as_str()) {
            // The grasp: a stiff spring between the fingers and the handle, acting through
            // the fixture's own joint (the value whose handle point is nearest the hand; for
            // a handle on the joint's axis, a knob, the value the hand is turned to).
            let target = if on_axis(f) {
                value_turned(f, &tcp_pose.rotation)
            } else {
                value_nearest(f, tcp)
            };
            let target = target.clamp(f.range[0], f.range[1]);
            if let Some(j) = physics.impulse_joints.get_mut(fb.joint, true) {
                let ax = match f.joint {
                    JointKind::Revolute => JointAxis::AngX,
                    JointKind::Prismatic => JointAxis::LinX,
                };
                let r = match f.joint {
                    JointKind::Revolute => {
                        let h = vec3(f.handle);
                        let a = vec3(f.axis);
                        (h - a * h.dot(&a)).norm().max(0.02)
                    }
                    JointKind::Prismatic => 1.0,
                };
                // 3000 N/m at the handle, critically damped for the panel's mass.
                let k = 3000.0 * r * r;
                let c = 2.0 * (k * f.mass * r * r).sqrt();
                j.data.set_motor(ax, target as f32, 0.0, k as f32, c as f32);
                j.data.set_motor_max_force(ax, (150.0 * r) as f32);
            }
            fb.in_detent = None;
            continue;
        }
        let stiff = if f.spring > 0.0 {
            Some(f.spring)
        } else if f.detent > 0.0 && v < f.detent && held.as_deref() != Some(f.name.as_str()) {
            Some(f.detent_stiffness)
        } else {
            None
        };
        let want = Some(stiff.is_some());
        if fb.in_detent != want {
            fb.in_detent = want;
            if let Some(j) = physics.impulse_joints.get_mut(fb.joint, true) {
                let ax = match f.joint {
                    JointKind::Revolute => JointAxis::AngX,
                    JointKind::Prismatic => JointAxis::LinX,
                };
                match stiff {
                    Some(k) => {
                        j.data.set_motor(ax, 0.0, 0.0, k as f32, (k * 0.1).max(1.0) as f32);
                        j.data.set_motor_max_force(ax, (k * f.range[1]).max(f.friction) as f32);
                    }
                    None => {
                        j.data.set_motor(ax, 0.0, 0.0, 0.0, 50.0);
                        j.data.set_motor_max_force(ax, f.friction as f32);
                    }
                }
            }
        }
    }
    let value = |state: &KitchenState, name: &str| -> f64 {
        match (spec.fixture(name), state.fixtures.get(name)) {
            (Some(s), Some(b)) => fixture_value(physics, s, b),
            _ => 0.0,
        }
    };
    let item_pos = |name: &str| -> Option<Vector3<f64>> {
        items
            .get(name)
            .and_then(|c| physics.bodies.get(c.body))
            .map(|b| to_iso(b.position()).translation.vector)
    };
    for a in &spec.appliances {
        let door_closed = value(state, &a.door) < a.door_closed_below;
        let on = match a.kind {
            ApplianceKind::Microwave => {
                // Pressed past `on_above`, released below half of it (a switch's hysteresis:
                // a button trembling about the threshold under the fingertips is one press).
                let was = state.pressed.get(&a.name).copied().unwrap_or(false);
                let at = if was { a.on_above * 0.5 } else { a.on_above };
                let pressed = a.button.as_deref().map(|b| value(state, b) > at).unwrap_or(false);
                state.pressed.insert(a.name.clone(), pressed);
                // A start/stop button: a press starts a cycle (door closed) or stops the
                // running one.
                if pressed && !was {
                    if state.cycles.contains_key(&a.name) {
                        state.cycles.remove(&a.name);
                    } else if door_closed {
                        state.cycles.insert(a.name.clone(), time + a.cycle_s);
                    }
                }
                if !door_closed {
                    state.cycles.remove(&a.name);
                }
                match state.cycles.get(&a.name) {
                    Some(&end) if time < end => true,
                    Some(_) => {
                        state.cycles.remove(&a.name);
                        false
                    }
                    None => false,
                }
            }
            ApplianceKind::Oven => {
                door_closed
                    && a.knob.as_deref().map(|k| value(state, k) > a.on_above).unwrap_or(false)
            }
        };
        if on {
            if let Some(vol) = spec.volume(&a.volume) {
                for i in &spec.items {
                    if let Some(p) = item_pos(&i.name) {
                        if inside(vol, &p) {
                            *state.heat.entry(i.name.clone()).or_insert(0.0) += dt;
                        }
                    }
                }
            }
        }
    }
    for t in &spec.taps {
        if value(state, &t.lever) <= t.open_above {
            continue;
        }
        let spout = vec3(t.spout);
        for i in &spec.items {
            let (Some(cap), Some(p)) = (i.capacity_l, item_pos(&i.name)) else { continue };
            // Under the spout: the stream (straight down) enters the open top.
            let horizontal = ((p.x - spout.x).powi(2) + (p.y - spout.y).powi(2)).sqrt();
            let top = p.z + i.height / 2.0;
            if horizontal < i.radius * 0.8 && top < spout.z && top > spout.z - 0.3 {
                let w = state.water.entry(i.name.clone()).or_insert(0.0);
                *w = (*w + t.flow_lps * dt).min(cap);
            }
        }
    }
}

/// The joint value at which the handle's grasp point is nearest `p`.
pub fn value_nearest(spec: &FixtureSpec, p: &Vector3<f64>) -> f64 {
    let origin = vec3(spec.origin);
    let axis = vec3(spec.axis).normalize();
    match spec.joint {
        JointKind::Prismatic => (p - (origin + vec3(spec.handle))).dot(&axis),
        JointKind::Revolute => {
            let h = vec3(spec.handle);
            let h = h - axis * h.dot(&axis);
            let q = p - origin;
            let q = q - axis * q.dot(&axis);
            if h.norm() < 0.02 || q.norm() < 1e-6 {
                return 0.0;
            }
            let c = h.dot(&q);
            let s = axis.dot(&h.cross(&q));
            s.atan2(c)
        }
    }
}

/// Whether a revolute fixture's handle lies on its axis (a knob): where the handle is does
/// not tell the joint's value, how the hand holding it is turned does.
pub fn on_axis(spec: &FixtureSpec) -> bool {
    let (h, a) = (vec3(spec.handle), vec3(spec.axis).normalize());
    spec.joint == JointKind::Revolute && (h - a * h.dot(&a)).norm() < 0.02
}

/// The joint value of a knob held by a hand turned to `rot`: the hand's turn about the joint's
/// axis from the grasp at 0 ([`handle_grasp`]), within (-π, π].
pub fn value_turned(spec: &FixtureSpec, rot: &UnitQuaternion<f64>) -> f64 {
    let axis = vec3(spec.axis).normalize();
    let flat = |v: Vector3<f64>| v - axis * v.dot(&axis);
    let (x0, x) = (flat(handle_grasp(spec, 0.0).rotation * Vector3::x()), flat(rot * Vector3::x()));
    if x0.norm() < 1e-6 || x.norm() < 1e-6 {
        return 0.0;
    }
    axis.dot(&x0.cross(&x)).atan2(x0.dot(&x))
}

/// Whether a point lies inside a volume.
pub fn inside(v: &VolumeSpec, p: &Vector3<f64>) -> bool {
    (0..3).all(|k| (p[k] - v.center[k]).abs() <= v.half_extents[k])
}

/// Reads the binding's facts off a kitchen world (see [`super::binding::RuleKind`]).
pub fn perceive_kitchen(
    world: &super::world::SimWorld,
    b: &super::binding::Binding,
) -> Vec<String> {
    use super::binding::RuleKind;
    let (Some(spec), Some(state)) = (&world.scene.kitchen, &world.kitchen) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let robot = b.robot.clone().unwrap_or_default();
    let held = world.attached.as_ref().map(|a| a.cube.clone());
    let pos = |item: &str| world.cube_pose(item).map(|p| p.translation.vector);
    let value = |f: &str| world.fixture_value(f);
    for rule in &b.facts {
        let p = &rule.predicate;
        match rule.rule {
            RuleKind::BaseAt => {
                for (loc, sts) in &b.stations {
                    let here = sts
                        .iter()
                        .filter_map(|st| spec.station(st))
                        .any(|s| AT_LOCATION.holds(&state.base, &s.pose));
                    if here {
                        out.push(format!("({p} {robot} {loc})"));
                    }
                }
            }
            RuleKind::Holding => {
                for (obj, item) in &b.items {
                    if held.as_deref() == Some(item) || state.tool.as_deref() == Some(item) {
                        out.push(format!("({p} {robot} {obj})"));
                    }
                }
            }
            RuleKind::HandEmpty => {
                if held.is_none() {
                    out.push(if robot.is_empty() {
                        format!("({p})")
                    } else {
                        format!("({p} {robot})")
                    });
                }
            }
            RuleKind::OnSurface => {
                for (obj, item) in &b.items {
                    if held.as_deref() == Some(item) || state.tool.as_deref() == Some(item) {
                        continue;
                    }
                    let (Some(it), Some(c)) = (spec.item(item), pos(item)) else { continue };
                    for (loc, surf) in &b.surfaces {
                        let Some(s) = spec.surface(surf) else { continue };
                        let bottom = c.z - it.height / 2.0;
                        if c.x >= s.extent[0]
                            && c.x <= s.extent[1]
                            && c.y >= s.extent[2]
                            && c.y <= s.extent[3]
                            && (bottom - s.height).abs() < 0.02
                        {
                            out.push(format!("({p} {obj} {loc})"));
                        }
                    }
                }
            }
            RuleKind::Inside => {
                for (obj, item) in &b.items {
                    let Some(c) = pos(item) else { continue };
                    if let Some(v) = rule.volume.as_deref().and_then(|v| spec.volume(v)) {
                        if inside(v, &c) {
                            out.push(format!("({p} {obj})"));
                        }
                    }
                    if rule.volume.is_none() {
                        for (container, parts) in &b.parts {
                            let Some(v) = parts.get("volume").and_then(|v| spec.volume(v)) else {
                                continue;
                            };
                            if inside(v, &c) {
                                out.push(format!("({p} {obj} {container})"));
                            }
                        }
                    }
                }
            }
            RuleKind::Above | RuleKind::Below => {
                let test = |v: f64| match rule.rule {
                    RuleKind::Above => v > rule.threshold,
                    _ => v < rule.threshold,
                };
                if let Some(f) = &rule.fixture {
                    if value(f).map(test).unwrap_or(false) {
                        out.push(format!("({p})"));
                    }
                } else if let Some(role) = &rule.part {
                    for (obj, parts) in &b.parts {
                        if let Some(f) = parts.get(role) {
                            if value(f).map(test).unwrap_or(false) {
                                out.push(format!("({p} {obj})"));
                            }
                        }
                    }
                }
            }
            RuleKind::Running => {
                for (obj, parts) in &b.parts {
                    if let Some(a) = parts.get("appliance") {
                        if state.cycles.contains_key(a) {
                            out.push(format!("({p} {obj})"));
                        }
                    }
                }
            }
            RuleKind::Heated => {
                for (obj, item) in &b.items {
                    if state.heat.get(item).copied().unwrap_or(0.0) >= rule.threshold {
                        out.push(format!("({p} {obj})"));
                    }
                }
            }
            RuleKind::Full => {
                for (obj, item) in &b.items {
                    let cap = spec.item(item).and_then(|i| i.capacity_l).unwrap_or(f64::INFINITY);
                    if state.water.get(item).copied().unwrap_or(0.0) >= rule.threshold * cap {
                        out.push(format!("({p} {obj})"));
                    }
                }
            }
            RuleKind::CapOff => {
                for (obj, item) in &b.items {
                    if spec.item(item).map(|i| i.cap).unwrap_or(false)
                        && !state.caps.contains_key(item)
                    {
                        out.push(format!("({p} {obj})"));
                    }
                }
            }
        }
    }
    out
}

/// The region around a station in which the base is at the station's location: 0.3 m and
/// 0.3 rad. A manipulation step's work-pose move corrects the base from anywhere in it (a start
/// off the station, `--randomize`), and perception reports the location for all of it, so the
/// two agree. In every domain's binding the stations of different locations lie further apart
/// than twice this in the plane or in yaw, so one base pose is at one location
/// (`no_base_pose_is_at_two_locations_of_a_domain`). The bench's binding is the exception:
/// its `drawer-front` is 0.27 m from `counter-front`, and there the location a step names
/// decides where it works (`household::work_pose`).
pub const AT_LOCATION: Tolerance = Tolerance { xy: 0.3, yaw: 0.3 };
/// The base stands on a station: 5 cm and 0.1 rad (no work-pose move is needed).
pub const ON_STATION: Tolerance = Tolerance { xy: 0.05, yaw: 0.1 };

/// A distance in the plane (m) and a yaw (rad) within which a base pose counts as at a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    pub xy: f64,
    pub yaw: f64,
}

impl Tolerance {
    /// Whether `base` `(x, y, yaw)` is within this tolerance of `pose`.
    pub fn holds(&self, base: &[f64; 3], pose: &[f64; 3]) -> bool {
        (base[0] - pose[0]).hypot(base[1] - pose[1]) < self.xy
            && angle_diff(base[2], pose[2]).abs() < self.yaw
    }
}

/// `a - b` folded into `(-π, π]`.
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b) % std::f64::consts::TAU;
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else if d <= -std::f64::consts::PI {
        d + std::f64::consts::TAU
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::binding::Binding;

    fn beer_world() -> crate::sim::world::SimWorld {
        let b = Binding::for_domain("beer")
            .unwrap_or_else(|e| panic!("{e}"))
            .unwrap_or_else(|| panic!("no beer binding"));
        b.world(None).unwrap_or_else(|e| panic!("{e}"))
    }

    /// An item dropped in the open comes to rest on the floor (z = 0), where no camera sees
    /// a floor body.
    #[test]
    fn a_dropped_item_comes_to_rest_on_the_floor() {
        let mut w = beer_world();
        w.teleport_cube("cup", [0.0, -0.2, 0.6]).unwrap_or_else(|e| panic!("{e}"));
        for _ in 0..2000 {
            w.step();
        }
        let z = w.cube_pose("cup").map(|p| p.translation.vector.z).unwrap_or(f64::NAN);
        assert!(z > 0.0 && z < 0.15, "the cup at z = {z}");
        let floor = w.kitchen.as_ref().and_then(|k| k.floor);
        assert!(floor.is_some_and(|h| w.physics.colliders.get(h).is_some()));
    }

    /// A knob's handle is on its axis, so where the hand is tells nothing: the value the
    /// grasp pulls the knob to is how far the hand holding it is turned.
    #[test]
    fn a_grasped_knob_turns_with_the_hand() {
        let w = beer_world();
        let spec = w.scene.kitchen.as_ref().unwrap_or_else(|| panic!("kitchen"));
        let knob = spec.fixture("oven-knob").unwrap_or_else(|| panic!("knob"));
        assert!(on_axis(knob));
        let door = spec.fixture("fridge-door").unwrap_or_else(|| panic!("door"));
        assert!(!on_axis(door));
        for v in [0.0, 0.4, 1.57, -0.3] {
            let rot = handle_grasp(knob, v).rotation;
            assert!((value_turned(knob, &rot) - v).abs() < 1e-9, "{v}");
            // The nearest handle point is the same for every turn.
            let at = handle_grasp(knob, v).translation.vector;
            assert!(value_nearest(knob, &at).abs() < 1e-9);
        }
    }

    #[test]
    fn a_grasped_door_follows_the_hand_and_the_detent_shuts_it() {
        let mut w = beer_world();
        let spec = w.scene.kitchen.clone().unwrap_or_else(|| panic!("kitchen"));
        let f = spec.fixture("fridge-door").unwrap_or_else(|| panic!("door")).clone();
        assert!(w.binding.is_some());
        // Perceived closed at the start, not open.
        let facts = crate::sim::perceive(&w);
        assert!(facts.contains(&"(fridge-closed)".to_string()), "{facts:?}");
        assert!(!facts.contains(&"(fridge-open)".to_string()));
        // A hand on the handle's path at 0.8 rad pulls the door there through its joint.
        let hand = handle_grasp(&f, 0.8).translation.vector;
        assert!((value_nearest(&f, &hand) - 0.8).abs() < 1e-9);
        if let Some(k) = &mut w.kitchen {
            k.grasped = Some("fridge-door".into());
        }
        let items = BTreeMap::new();
        for _ in 0..1000 {
            if let Some(k) = &mut w.kitchen {
                step(
                    &mut w.physics,
                    &spec,
                    k,
                    &items,
                    &Isometry3::from_parts(hand.into(), UnitQuaternion::identity()),
                    0.0,
                    0.001,
                );
            }
            w.physics.step();
        }
        let v = w.fixture_value("fridge-door").unwrap_or(0.0);
        assert!((v - 0.8).abs() < 0.02, "door at {v}");
        let facts = crate::sim::perceive(&w);
        assert!(facts.contains(&"(fridge-open)".to_string()), "{facts:?}");
        // Let go near closed: inside the detent the seal pulls it shut.
        let hand = handle_grasp(&f, 0.04).translation.vector;
        for _ in 0..800 {
            if let Some(k) = &mut w.kitchen {
                step(
                    &mut w.physics,
                    &spec,
                    k,
                    &items,
                    &Isometry3::from_parts(hand.into(), UnitQuaternion::identity()),
                    0.0,
                    0.001,
                );
            }
            w.physics.step();
        }
        if let Some(k) = &mut w.kitchen {
            k.grasped = None;
        }
        for _ in 0..1500 {
            if let Some(k) = &mut w.kitchen {
                step(
                    &mut w.physics,
                    &spec,
                    k,
                    &items,
                    &Isometry3::from_parts(hand.into(), UnitQuaternion::identity()),
                    0.0,
                    0.001,
                );
            }
            w.physics.step();
        }
        let v = w.fixture_value("fridge-door").unwrap_or(1.0);
        assert!(v.abs() < 0.01, "door at {v} after the detent");
    }

    /// No base pose is at two locations of one domain: every pair of stations of different
    /// locations in a bundled domain binding lies more than twice `AT_LOCATION` apart in the
    /// plane or in yaw (`microwave-front` and `table-front`, 0.55 m apart, face opposite ways).
    #[test]
    fn no_base_pose_is_at_two_locations_of_a_domain() {
        let bindings = Binding::bundled().unwrap_or_else(|e| panic!("{e}"));
        let mut pairs = 0;
        for b in bindings.iter().filter(|b| !b.stations.is_empty()) {
            let scene = b.scene().unwrap_or_else(|e| panic!("{}: {e}", b.domain));
            let k = scene.kitchen.as_ref().unwrap_or_else(|| panic!("{}: no kitchen", b.domain));
            let poses: Vec<(&String, [f64; 3])> = b
                .stations
                .iter()
                .flat_map(|(loc, sts)| {
                    sts.iter().map(move |s| {
                        let st = k.station(s).unwrap_or_else(|| panic!("{}: no {s}", b.domain));
                        (loc, st.pose)
                    })
                })
                .collect();
            for (i, (l1, p1)) in poses.iter().enumerate() {
                for (l2, p2) in &poses[i + 1..] {
                    if l1 == l2 {
                        continue;
                    }
                    pairs += 1;
                    let apart = (p1[0] - p2[0]).hypot(p1[1] - p2[1]) >= 2.0 * AT_LOCATION.xy
                        || angle_diff(p1[2], p2[2]).abs() >= 2.0 * AT_LOCATION.yaw;
                    assert!(apart, "{}: {l1} {p1:?} and {l2} {p2:?}", b.domain);
                }
            }
        }
        assert!(pairs >= 10, "only {pairs} pairs of stations checked");
    }

    #[test]
    fn the_kitchen_scene_and_its_randomisation_are_data() {
        let w = beer_world();
        let k = w.scene.kitchen.as_ref().unwrap_or_else(|| panic!("kitchen"));
        assert!((k.surface("counter-top").map(|s| s.height).unwrap_or(0.0) - 0.9).abs() < 1e-9);
        for f in [
            "fridge-door",
            "microwave-door",
            "cupboard-door",
            "drawer",
            "tap-lever",
            "oven-door",
            "oven-knob",
        ] {
            assert!(k.fixture(f).is_some(), "{f}");
        }
        let a = crate::sim::randomize::perturb_scene(&w.scene, 7);
        let b = crate::sim::randomize::perturb_scene(&w.scene, 7);
        let c = crate::sim::randomize::perturb_scene(&w.scene, 8);
        assert_eq!(a, b, "the same seed gives the same scene");
        assert_ne!(a, c);
        let (ka, k0) = (a.kitchen.as_ref().unwrap_or_else(|| panic!()), k);
        for (i, j) in ka.items.iter().zip(&k0.items) {
            assert!((i.position[0] - j.position[0]).abs() <= 0.03 + 1e-9);
            assert!((i.position[1] - j.position[1]).abs() <= 0.03 + 1e-9);
        }
        assert!(a.item_yaw.values().all(|y| y.abs() <= 15f64.to_radians() + 1e-9));
    }

    /// A randomised base start stays at the start's location, as perception reads it: the
    /// kitchen's bounds fit inside `AT_LOCATION`, and every seed's start is perceived there.
    #[test]
    fn a_randomised_base_start_is_perceived_at_its_location() {
        let w = beer_world();
        let k = w.scene.kitchen.as_ref().unwrap_or_else(|| panic!("kitchen"));
        let r = &k.randomize;
        assert!(r.base_xy * std::f64::consts::SQRT_2 < AT_LOCATION.xy, "{r:?}");
        assert!(r.base_yaw < AT_LOCATION.yaw, "{r:?}");
        let start = k.base.start;
        assert!(ON_STATION.holds(&start, &start) && AT_LOCATION.holds(&start, &start));
        let off = [start[0] + 0.2, start[1] - 0.1, start[2] + 0.2];
        assert!(AT_LOCATION.holds(&off, &start) && !ON_STATION.holds(&off, &start));
        assert!(!AT_LOCATION.holds(&[start[0] + 0.31, start[1], start[2]], &start));
        assert!(!AT_LOCATION.holds(&[start[0], start[1], start[2] + 0.31], &start));
        for seed in 0..20 {
            let b = Binding::for_domain("beer")
                .unwrap_or_else(|e| panic!("{e}"))
                .unwrap_or_else(|| panic!("no beer binding"));
            let world = b.world(Some(seed)).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            let facts = crate::sim::perception::perceive(&world);
            assert!(facts.iter().any(|f| f == "(at robot table)"), "seed {seed}: {facts:?}");
        }
    }
}
