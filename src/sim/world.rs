//! The simulated world: a rapier [`PhysicsWorld`] holding the Panda, the scene's fixed boxes
//! and its dynamic cubes, stepped at a fixed 1 kHz.
//!
//! Grasping: closing the fingers on a cube is simulated with contact; once both fingers
//! touch the cube with the gripper closed, the cube is *attached*: it becomes a kinematic
//! body that follows the hand at its grasp offset until released (see `docs/arch-sim.md`).

use super::kinematics::JointVector;
use super::robot::{Robot, JOINT_NAMES};
use super::scene::Scene;
use super::SimError;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Physics time step (s): 1 kHz.
pub const DT: f64 = 0.001;
/// Solver substeps per step (rapier's `num_solver_iterations`: each substep updates the arm's
/// multibody mass matrix, the largest cost of a step).
pub const SOLVER_ITERATIONS: usize = 1;
/// Velocity iterations inside each substep (cheap next to a substep).
pub const PGS_ITERATIONS: usize = 2;
/// How far apart (m) two shapes get contacts before they touch (rapier's
/// `normalized_prediction_distance`, default 2 cm). At 2 cm the hand passing a glass 1.7 cm
/// away at 0.8 m/s pushed it off the counter through such a contact; at 1 kHz a hand at
/// 1 m/s covers 1 mm a step, so 5 mm still catches every contact before it happens.
pub const PREDICTION: f32 = 0.005;

/// A cube in the world.
#[derive(Clone, Debug)]
pub struct CubeBody {
    pub name: String,
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    pub half: f64,
}

/// A held cube: its pose in the hand frame.
#[derive(Clone, Debug)]
pub struct Attachment {
    pub cube: String,
    pub in_hand: Pose,
}

/// The whole simulation state.
pub struct SimWorld {
    pub physics: PhysicsWorld,
    pub robot: Robot,
    pub scene: Scene,
    pub cubes: BTreeMap<String, CubeBody>,
    pub attached: Option<Attachment>,
    /// Sides the camera has seen, as `(cube, side)`.
    pub observed: std::collections::BTreeSet<(String, String)>,
    /// The domain binding perception reads kitchen facts through.
    pub binding: Option<super::binding::Binding>,
    /// The kitchen's state (base, fixtures, appliances), for scenes with a `[kitchen]`.
    pub kitchen: Option<super::kitchen::KitchenState>,
    /// Every fact perception has reported so far (for monotone predicates, see
    /// [`super::perception::check_kernel`]).
    pub history: std::collections::BTreeSet<String>,
    /// Sim time (s).
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
}

/// Converts a rapier pose to an f64 nalgebra isometry.
pub fn to_iso(p: &Pose) -> Isometry3<f64> {
    let t = p.translation;
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

/// Converts an f64 nalgebra isometry to a rapier pose.
pub fn from_iso(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

fn v3(a: [f64; 3]) -> Vector {
    Vector::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

impl SimWorld {
    /// Builds the world for `scene` with the bundled Panda URDF.
    pub fn new(scene: Scene) -> Result<SimWorld, SimError> {
        SimWorld::with_urdf(scene, super::scene::PANDA_URDF, Path::new("."))
    }

    /// Builds the world for `scene` with the given URDF text.
    pub fn with_urdf(scene: Scene, urdf: &str, mesh_dir: &Path) -> Result<SimWorld, SimError> {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = DT as f32;
        // At 1 kHz one substep with two velocity iterations holds the contacts and the motors
        // (rapier: 4 substeps); this is the main lever on the real-time factor.
        physics.integration_parameters.num_solver_iterations = SOLVER_ITERATIONS;
        physics.integration_parameters.num_internal_pgs_iterations = PGS_ITERATIONS;
        physics.integration_parameters.normalized_prediction_distance = PREDICTION;

        let base = match &scene.kitchen {
            Some(k) => from_iso(&super::kitchen::base_iso(k.base.start, k.base.mount_height)),
            None => Pose::IDENTITY,
        };
        let mut robot = Robot::load(&mut physics, urdf, mesh_dir, base)?;
        let mut start: Vec<f64> = scene.start.to_vec();
        start.extend([scene.finger_start, scene.finger_start]);
        robot.set_configuration(&mut physics, &start)?;

        let fixed_box = |center: [f64; 3], half: [f64; 3]| {
            ColliderBuilder::cuboid(half[0] as f32, half[1] as f32, half[2] as f32)
                .translation(v3(center))
                .friction(0.8)
                .build()
        };
        if scene.table.half_extents.iter().all(|h| *h > 0.0) {
            physics.insert_collider(fixed_box(scene.table.center, scene.table.half_extents), None);
        }
        for p in &scene.platforms {
            physics.insert_collider(fixed_box(p.center, p.half_extents), None);
        }
        let mut cubes = BTreeMap::new();
        for c in &scene.cubes {
            let p = scene.platform(&c.platform).ok_or_else(|| SimError::Data {
                what: "scene".into(),
                message: format!("unknown platform {}", c.platform),
            })?;
            let slot = p.slots.get(c.slot).copied().unwrap_or([p.center[0], p.center[1]]);
            let half = c.size / 2.0;
            let body = RigidBodyBuilder::dynamic()
                .translation(v3([slot[0], slot[1], p.top() + half]))
                .can_sleep(true)
                .build();
            let handle = physics.insert_body(body);
            let collider = ColliderBuilder::cuboid(half as f32, half as f32, half as f32)
                .mass(c.mass as f32)
                .friction(1.0)
                .build();
            let ch = physics.insert_collider(collider, Some(handle));
            cubes.insert(
                c.name.clone(),
                CubeBody { name: c.name.clone(), body: handle, collider: ch, half },
            );
        }
        let kitchen = match &scene.kitchen {
            Some(k) => {
                let mut state = super::kitchen::build(&mut physics, k, &scene.fixture_start);
                state.root = robot.links.first().map(|l| l.body);
                for it in &k.items {
                    let half = it.height / 2.0;
                    let p = it.position;
                    let yaw = scene.item_yaw.get(&it.name).copied().unwrap_or(0.0);
                    let body = RigidBodyBuilder::dynamic()
                        .translation(v3([p[0], p[1], p[2] + half + 0.001]))
                        .rotation(Vector::new(0.0, 0.0, yaw as f32))
                        .can_sleep(true)
                        .build();
                    let handle = physics.insert_body(body);
                    let collider = ColliderBuilder::cylinder(half as f32, it.radius as f32)
                        .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                        .mass(it.mass as f32)
                        .friction(1.0)
                        .build();
                    let ch = physics.insert_collider(collider, Some(handle));
                    if it.cap {
                        let cap = physics.insert_body(
                            RigidBodyBuilder::dynamic()
                                .translation(v3([p[0], p[1], p[2] + it.height + 0.006]))
                                .build(),
                        );
                        physics.insert_collider(
                            ColliderBuilder::cylinder(0.005, 0.014)
                                .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                                .mass(0.002)
                                .collision_groups(InteractionGroups::none())
                                .build(),
                            Some(cap),
                        );
                        let joint = FixedJointBuilder::new()
                            .local_anchor1(v3([0.0, 0.0, half + 0.006]))
                            .build();
                        let jh = physics.insert_impulse_joint(handle, cap, joint);
                        state.caps.insert(it.name.clone(), (cap, jh));
                    }
                    cubes.insert(
                        it.name.clone(),
                        CubeBody { name: it.name.clone(), body: handle, collider: ch, half },
                    );
                }
                Some(state)
            }
            None => None,
        };
        let mut world = SimWorld {
            binding: None,
            kitchen,
            physics,
            robot,
            scene,
            cubes,
            attached: None,
            observed: Default::default(),
            history: Default::default(),
            time: 0.0,
            steps: 0,
        };
        // The arm's root stands on the base's start pose from the first step (not only after
        // the first drive).
        if let Some(start) = world.kitchen.as_ref().map(|k| k.base) {
            world.set_base(start);
        }
        Ok(world)
    }

    /// Advances one physics step (a held cube follows the hand).
    pub fn step(&mut self) {
        if let Some(tool) = self.kitchen.as_ref().and_then(|k| k.tool.clone()) {
            let hand = self.robot.hand_pose(&self.physics);
            if let Some(b) = self.cubes.get(&tool).and_then(|c| self.physics.bodies.get_mut(c.body))
            {
                b.set_next_kinematic_position(
                    hand * Pose::from_translation(Vector::new(0.06, 0.0, 0.02)),
                );
            }
        }
        if let Some(att) = &self.attached {
            let hand = self.robot.hand_pose(&self.physics);
            if let Some(c) = self.cubes.get(&att.cube) {
                if let Some(b) = self.physics.bodies.get_mut(c.body) {
                    b.set_next_kinematic_position(hand * att.in_hand);
                }
            }
        }
        if let (Some(k), Some(spec)) = (&mut self.kitchen, &self.scene.kitchen) {
            let tcp = to_iso(&self.robot.hand_pose(&self.physics))
                * Translation3::new(0.0, 0.0, super::kinematics::TCP_OFFSET);
            super::kitchen::step(&mut self.physics, spec, k, &self.cubes, &tcp, self.time, DT);
        }
        self.robot.gate_limits(&mut self.physics);
        self.physics.step();
        self.time += DT;
        self.steps += 1;
    }

    /// Moves the mobile base (and the arm on it) to `(x, y, yaw)`.
    pub fn set_base(&mut self, pose: [f64; 3]) {
        let (Some(k), Some(spec)) = (&mut self.kitchen, &self.scene.kitchen) else { return };
        k.base = pose;
        let iso = super::kitchen::base_iso(pose, spec.base.mount_height);
        if let Some(b) = k.root.and_then(|r| self.physics.bodies.get_mut(r)) {
            b.set_position(from_iso(&iso), true);
        }
    }

    /// The arm mount's pose (identity on a tabletop).
    pub fn base_pose(&self) -> Isometry3<f64> {
        match (&self.kitchen, &self.scene.kitchen) {
            (Some(k), Some(spec)) => super::kitchen::base_iso(k.base, spec.base.mount_height),
            _ => Isometry3::identity(),
        }
    }

    /// A fixture's joint value (rad or m).
    pub fn fixture_value(&self, name: &str) -> Option<f64> {
        let spec = self.scene.kitchen.as_ref()?.fixture(name)?;
        let fb = self.kitchen.as_ref()?.fixtures.get(name)?;
        Some(super::kitchen::fixture_value(&self.physics, spec, fb))
    }

    /// Whether both fingers touch a fixture's handle.
    pub fn fingers_touch_handle(&self, fixture: &str) -> bool {
        let Some(fb) = self.kitchen.as_ref().and_then(|k| k.fixtures.get(fixture)) else {
            return false;
        };
        let touching = self.finger_contacts(fb.handle_collider);
        !touching.is_empty() && touching.iter().all(|t| *t)
    }

    /// Per finger, whether it touches `collider`.
    fn finger_contacts(&self, collider: ColliderHandle) -> Vec<bool> {
        self.robot
            .finger_colliders
            .iter()
            .map(|&f| {
                self.physics
                    .contact_pair(f, collider)
                    .map(|p| p.has_any_active_contact())
                    .unwrap_or(false)
            })
            .collect()
    }

    /// Where a fixture's handle stands from the fingers' centre (the TCP's frame: z along the
    /// approach, y across the fingers) and which fingers touch it, to tell a miss from a slip.
    pub fn handle_from_tcp(&self, fixture: &str) -> Option<(Vector3<f64>, Vec<bool>)> {
        let fb = self.kitchen.as_ref()?.fixtures.get(fixture)?;
        let at = to_iso(self.physics.colliders.get(fb.handle_collider)?.position());
        Some((self.from_tcp(&at.translation.vector), self.finger_contacts(fb.handle_collider)))
    }

    /// A world point in the TCP's frame (z along the approach, y across the fingers).
    pub fn from_tcp(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.tcp_pose().inverse_transform_point(&(*point).into()).coords
    }

    /// Couples the hand to a fixture's handle if both fingers touch it (see
    /// [`super::kitchen::step`]: the joint's motor then pulls the handle to the hand).
    pub fn grasp_fixture(&mut self, fixture: &str) -> bool {
        if !self.fingers_touch_handle(fixture) {
            return false;
        }
        let Some(k) = &mut self.kitchen else { return false };
        k.grasped = Some(fixture.to_string());
        k.fixtures.values_mut().for_each(|f| f.in_detent = None);
        true
    }

    /// Lets go of the grasped fixture.
    pub fn release_fixture(&mut self) -> Option<String> {
        let k = self.kitchen.as_mut()?;
        k.fixtures.values_mut().for_each(|f| f.in_detent = None);
        k.grasped.take()
    }

    /// Clips a tool item onto the hand's tool mount (it follows the hand, fingers free).
    pub fn mount_tool(&mut self, item: &str) -> bool {
        let hand = self.robot.hand_pose(&self.physics);
        let Some(c) = self.cubes.get(item) else { return false };
        let Some(k) = &mut self.kitchen else { return false };
        let Some(b) = self.physics.bodies.get_mut(c.body) else { return false };
        // On the back of the hand, 6 cm out along its x axis.
        let mount = hand * Pose::from_translation(Vector::new(0.06, 0.0, 0.02));
        b.set_body_type(RigidBodyType::KinematicPositionBased, true);
        b.set_position(mount, true);
        k.tool = Some(item.to_string());
        // On the mount it is part of the hand's outline, which (like the arm's links) does
        // not collide with the scene.
        let collider = c.collider;
        if let Some(col) = self.physics.colliders.get_mut(collider) {
            col.set_collision_groups(InteractionGroups::none());
        }
        true
    }

    /// Removes a bottle's cap (the opener levers it off): its fixed joint goes, it drops.
    pub fn uncap(&mut self, item: &str) -> bool {
        let Some(k) = &mut self.kitchen else { return false };
        let Some((cap, jh)) = k.caps.remove(item) else { return false };
        self.physics.remove_impulse_joint(jh);
        if let Some(b) = self.physics.bodies.get_mut(cap) {
            b.set_linvel(Vector::new(0.3, 0.0, 0.5), true);
        }
        k.loose_caps.insert(item.to_string(), cap);
        true
    }

    /// World pose of a cube.
    pub fn cube_pose(&self, name: &str) -> Option<Isometry3<f64>> {
        super::state_guard::check("cube_pose");
        let c = self.cubes.get(name)?;
        self.physics.bodies.get(c.body).map(|b| to_iso(b.position()))
    }

    /// Pose of the TCP from the simulated hand.
    pub fn tcp_pose(&self) -> Isometry3<f64> {
        super::state_guard::check("tcp_pose");
        to_iso(&self.robot.hand_pose(&self.physics))
            * Translation3::new(0.0, 0.0, super::kinematics::TCP_OFFSET)
    }

    /// Whether both fingers touch the cube.
    pub fn fingers_touch(&self, cube: &str) -> bool {
        let Some(c) = self.cubes.get(cube) else { return false };
        let touching = self.finger_contacts(c.collider);
        !touching.is_empty() && touching.iter().all(|t| *t)
    }

    /// Attaches `cube` to the hand if both fingers touch it. Returns whether it did.
    pub fn try_attach(&mut self, cube: &str) -> bool {
        if self.attached.is_some() || !self.fingers_touch(cube) {
            return false;
        }
        let hand = self.robot.hand_pose(&self.physics);
        let Some(c) = self.cubes.get(cube) else { return false };
        let Some(b) = self.physics.bodies.get_mut(c.body) else { return false };
        let in_hand = hand.inverse() * *b.position();
        b.set_body_type(RigidBodyType::KinematicPositionBased, true);
        self.attached = Some(Attachment { cube: cube.to_string(), in_hand });
        true
    }

    /// Releases the held cube (it becomes dynamic again, at rest).
    pub fn detach(&mut self) -> Option<String> {
        let att = self.attached.take()?;
        if let Some(c) = self.cubes.get(&att.cube) {
            if let Some(b) = self.physics.bodies.get_mut(c.body) {
                b.set_body_type(RigidBodyType::Dynamic, true);
                b.set_linvel(Vector::ZERO, true);
                b.set_angvel(Vector::ZERO, true);
            }
        }
        Some(att.cube)
    }

    /// Turns the held cube about a world axis through its centre (in-hand re-orientation).
    pub fn rotate_held(
        &mut self,
        axis: nalgebra::Unit<nalgebra::Vector3<f64>>,
        angle: f64,
    ) -> bool {
        let Some(att) = &mut self.attached else { return false };
        let hand = to_iso(&self.robot.hand_pose(&self.physics));
        let cube = hand * to_iso(&att.in_hand);
        let rot = UnitQuaternion::from_axis_angle(&axis, angle);
        let turned = Isometry3::from_parts(cube.translation, rot * cube.rotation);
        att.in_hand = from_iso(&(hand.inverse() * turned));
        true
    }

    /// Moves a cube to a new position, at rest and upright as it is (a perturbation from outside).
    pub fn teleport_cube(&mut self, name: &str, position: [f64; 3]) -> Result<(), SimError> {
        if self.attached.as_ref().map(|a| a.cube == name).unwrap_or(false) {
            self.detach();
        }
        let c = self.cubes.get(name).ok_or_else(|| SimError::Data {
            what: "perturbation".into(),
            message: format!("no cube {name}"),
        })?;
        let b = self.physics.bodies.get_mut(c.body).ok_or_else(|| SimError::Data {
            what: "perturbation".into(),
            message: format!("cube {name} has no body"),
        })?;
        let mut pose = *b.position();
        pose.translation = v3(position);
        b.set_position(pose, true);
        b.set_linvel(Vector::ZERO, true);
        b.set_angvel(Vector::ZERO, true);
        Ok(())
    }

    /// Records the named sides of `cube` that face the camera at `camera` (world position):
    /// those whose outward normal points within 60° of the direction to the camera.
    pub fn look(&mut self, cube: &str, camera: &nalgebra::Vector3<f64>) {
        let (Some(spec), Some(pose)) = (self.scene.cube(cube), self.cube_pose(cube)) else {
            return;
        };
        let to_cam = (camera - pose.translation.vector).normalize();
        for (key, side) in &spec.sides {
            let Some(n) = super::scene::face_key_normal(key) else { continue };
            let wn = pose.rotation * nalgebra::Vector3::new(n[0], n[1], n[2]);
            if wn.dot(&to_cam) > 0.5 {
                self.observed.insert((cube.to_string(), side.clone()));
            }
        }
    }

    /// The simulated arm configuration.
    pub fn arm_q(&self) -> JointVector {
        super::state_guard::check("arm_q");
        self.robot.arm_q(&self.physics)
    }

    /// Names of the controlled joints.
    pub fn joint_names(&self) -> Vec<String> {
        JOINT_NAMES.iter().map(|s| s.to_string()).collect()
    }

    /// World poses of every robot link and cube, for `/tf`.
    pub fn frames(&self) -> Vec<(String, Isometry3<f64>)> {
        super::state_guard::check("frames");
        let mut out = Vec::new();
        for l in &self.robot.links {
            if let Some(b) = self.physics.bodies.get(l.body) {
                out.push((l.name.clone(), to_iso(b.position())));
            }
        }
        for (name, c) in &self.cubes {
            if let Some(b) = self.physics.bodies.get(c.body) {
                out.push((name.clone(), to_iso(b.position())));
            }
        }
        out
    }
}
