//! Skills: what each symbolic action does physically. A [`SkillTable`] (data, TOML) maps
//! PDDL action names to a [`SkillKind`]; [`compile`] turns one plan step into
//! [`Segment`]s (joint trajectories from IK, gripper moves, attach/release, in-hand turns,
//! dwells) against the current world.
//!
//! Arguments are resolved by name: the first argument naming a scene cube is the cube, the
//! first naming a platform is the platform, the first naming a side of that cube the side.

use super::kinematics::{self, looking, solve_ik, top_down, IkOptions, JointVector, ARM_DOF};
use super::perception;
use super::timing::{Axis, Scaling};
use super::world::SimWorld;
use super::SimError;
use crate::validate::PlanStep;
use nalgebra::{Isometry3, Translation3, Unit, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;
use std::path::Path;

/// The bundled skill table for `domains/cube-black-dot`.
pub const CUBE_SKILLS_TOML: &str = include_str!("../../assets/scenes/cube-black-dot.skills.toml");

/// What a skill does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SkillKind {
    /// Approach above the cube, descend, close the gripper, lift.
    Pick,
    /// Move above a free slot of the platform, descend, open, retreat.
    Place,
    /// Quarter-turn the held cube about world X/Y/Z until the named side is up.
    Rotate,
    /// Put the hand camera above the cube.
    Inspect,
    /// No motion: a symbolic (knowledge) action; dwell and look.
    Perceive,
    /// Drive the mobile base to the station of the step's last location argument.
    Drive,
    /// Grasp a fixture's handle and follow its joint to its open value.
    Open,
    /// Grasp a fixture's handle and follow its joint back to 0.
    Close,
    /// Push a button in and let it spring back.
    Press,
    /// Pick an item up from wherever it is (a surface, an appliance, a cupboard).
    PickItem,
    /// Put the held item on the surface of the step's location.
    PlaceItem,
    /// Put the held item into the volume of the step's container.
    PutIn,
    /// Clip a tool onto the hand's tool mount.
    MountTool,
    /// Lever the held bottle's cap off with the mounted opener.
    OpenBottle,
    /// Hold the held vessel under the tap's spout until it is full.
    Fill,
    /// Wait for an appliance's cycle to end (or `duration`).
    Wait,
}

/// A skill-table entry: the skill, plus which part of the step's objects it works on
/// (`door`, `knob`, `lever`, `button`) or which fixture (for actions that name none).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ActionEntry {
    Kind(SkillKind),
    Detailed {
        skill: SkillKind,
        #[serde(default)]
        part: Option<String>,
        #[serde(default)]
        fixture: Option<String>,
        #[serde(default)]
        duration: Option<f64>,
    },
}

impl ActionEntry {
    pub fn kind(&self) -> SkillKind {
        match self {
            ActionEntry::Kind(k) => *k,
            ActionEntry::Detailed { skill, .. } => *skill,
        }
    }
    pub fn part(&self) -> Option<&str> {
        match self {
            ActionEntry::Detailed { part, .. } => part.as_deref(),
            _ => None,
        }
    }
    pub fn fixture(&self) -> Option<&str> {
        match self {
            ActionEntry::Detailed { fixture, .. } => fixture.as_deref(),
            _ => None,
        }
    }
    pub fn duration(&self) -> Option<f64> {
        match self {
            ActionEntry::Detailed { duration, .. } => *duration,
            _ => None,
        }
    }
}

/// Tunable skill parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkillParams {
    pub grasp_yaw_deg: f64,
    pub approach_height: f64,
    pub lift_height: f64,
    pub inspect_height: f64,
    pub cartesian_speed: f64,
    pub joint_speed_fraction: f64,
    pub quarter_turn_time: f64,
    pub finger_open: f64,
    pub finger_closed: f64,
    pub gripper_time: f64,
    pub dwell_time: f64,
}

/// Action name → skill, plus parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkillTable {
    pub actions: BTreeMap<String, ActionEntry>,
    pub params: SkillParams,
}

impl SkillTable {
    /// Parses a skill table.
    pub fn from_toml(text: &str) -> Result<SkillTable, SimError> {
        toml::from_str(text)
            .map_err(|e| SimError::Data { what: "skill table".into(), message: e.to_string() })
    }

    /// Reads a skill table file.
    pub fn from_file(path: &Path) -> Result<SkillTable, SimError> {
        let text = std::fs::read_to_string(path)
            .map_err(|reason| SimError::Io { path: path.to_path_buf(), reason })?;
        SkillTable::from_toml(&text)
    }

    /// The bundled table for the cube domain.
    pub fn cube_black_dot() -> Result<SkillTable, SimError> {
        SkillTable::from_toml(CUBE_SKILLS_TOML)
    }

    /// The skill of an action, if the table has one.
    pub fn skill(&self, action: &str) -> Option<SkillKind> {
        self.actions.get(&action.to_lowercase()).map(|e| e.kind())
    }

    /// The whole entry of an action.
    pub fn entry(&self, action: &str) -> Option<&ActionEntry> {
        self.actions.get(&action.to_lowercase())
    }
}

/// One piece of motion.
#[derive(Clone, Debug)]
pub enum Segment {
    /// Arm joint trajectory sampled every `dt` seconds (the first sample is the start).
    Arm { samples: Vec<JointVector>, dt: f64, label: &'static str },
    /// Move both fingers to `position` (m each) in `duration`.
    Gripper { position: f64, duration: f64 },
    /// Attach `cube` if both fingers touch it.
    Attach { cube: String },
    /// Release the held cube.
    Release,
    /// Turn the held cube by `angle` about a world `axis` in `duration`.
    TurnHeld { axis: Unit<Vector3<f64>>, angle: f64, duration: f64, label: String },
    /// Hold still.
    Dwell { duration: f64 },
    /// The hand camera, at `camera` (world position), sees the sides of `cube` facing it.
    Look { cube: String, camera: Vector3<f64> },
    /// Base and arm together (whole-body): at sample `k` the base stands at `bases[k]` and
    /// the arm tracks `samples[k]`, both at `dt` spacing.
    Reach { bases: Vec<[f64; 3]>, samples: Vec<JointVector>, dt: f64, label: &'static str },
    /// Drive the base from `from` to `to` (`x, y, yaw`), straight, on `timing`.
    Base { from: [f64; 3], to: [f64; 3], timing: Scaling },
    /// Attach the hand to a fixture's handle if both fingers touch it.
    GraspFixture { fixture: String },
    /// Let go of the fixture.
    ReleaseFixture,
    /// Clip a tool item onto the hand's mount.
    MountTool { item: String },
    /// Take a bottle's cap off.
    Uncap { item: String },
    /// Dwell until an appliance's cycle ends, at most `max` seconds.
    WaitAppliance { appliance: String, max: f64 },
}

impl Segment {
    /// Nominal duration (s).
    pub fn duration(&self) -> f64 {
        match self {
            Segment::Arm { samples, dt, .. } | Segment::Reach { samples, dt, .. } => {
                samples.len().saturating_sub(1) as f64 * dt
            }
            Segment::Gripper { duration, .. }
            | Segment::TurnHeld { duration, .. }
            | Segment::Dwell { duration } => *duration,
            Segment::Base { timing, .. } => timing.duration,
            Segment::WaitAppliance { max, .. } => *max,
            Segment::Attach { .. }
            | Segment::Release
            | Segment::Look { .. }
            | Segment::GraspFixture { .. }
            | Segment::ReleaseFixture
            | Segment::MountTool { .. }
            | Segment::Uncap { .. } => 0.0,
        }
    }
}

/// Sampling period of arm trajectories (s).
pub const SAMPLE_DT: f64 = 0.01;

pub fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// Top acceleration of straight-line TCP moves (m/s²).
pub const CARTESIAN_ACCEL: f64 = 1.0;

/// A joint-space move from `a` to `b` ([`Scaling`]: rest to rest, at least 0.3 s), timed so
/// no joint exceeds `fraction` of its velocity or acceleration limit.
pub fn joint_move(a: &JointVector, b: &JointVector, fraction: f64, label: &'static str) -> Segment {
    let axes: [Axis; ARM_DOF] = std::array::from_fn(|i| Axis {
        distance: b[i] - a[i],
        speed: fraction * kinematics::QD_MAX[i],
        accel: fraction * kinematics::QDD_MAX[i],
    });
    let timing = Scaling::fastest(&axes, 0.3);
    let n = (timing.duration / SAMPLE_DT).ceil() as usize;
    let samples = timing
        .samples(n)
        .map(|s| {
            let mut q = *a;
            for i in 0..ARM_DOF {
                q[i] = a[i] + (b[i] - a[i]) * s;
            }
            q
        })
        .collect();
    Segment::Arm { samples, dt: SAMPLE_DT, label }
}

pub fn ik(target: &Isometry3<f64>, seed: &JointVector, what: &str) -> Result<JointVector, String> {
    solve_ik(target, seed, &IkOptions::default()).map(|s| s.q).map_err(|e| format!("{what}: {e}"))
}

/// A straight-line TCP move (min-jerk timed) from the TCP pose at `seed` to `to`, solved by
/// IK at every sample. Returns the segment and the final configuration.
pub fn cartesian_move(
    seed: &JointVector,
    to: &Isometry3<f64>,
    speed: f64,
    label: &'static str,
) -> Result<(Segment, JointVector), String> {
    let samples = line_samples(seed, to, speed, |pose, q| ik(pose, q, label))?;
    let q = samples.last().copied().unwrap_or(*seed);
    Ok((Segment::Arm { samples, dt: SAMPLE_DT, label }, q))
}

/// The joint samples of a straight-line TCP move from the TCP pose at `seed` to `to`, timed by
/// [`Scaling`] at `speed` (m/s) and [`CARTESIAN_ACCEL`] (at least 0.3 s), each solved by
/// `solve` from the sample before. The first sample is `seed`.
pub fn line_samples(
    seed: &JointVector,
    to: &Isometry3<f64>,
    speed: f64,
    mut solve: impl FnMut(&Isometry3<f64>, &JointVector) -> Result<JointVector, String>,
) -> Result<Vec<JointVector>, String> {
    let from = kinematics::tcp_pose(seed);
    let dist = (to.translation.vector - from.translation.vector).norm();
    let timing = Scaling::fastest(&[Axis { distance: dist, speed, accel: CARTESIAN_ACCEL }], 0.3);
    let n = (timing.duration / SAMPLE_DT).ceil() as usize;
    let mut q = *seed;
    let mut samples = vec![q];
    for s in timing.samples(n).skip(1) {
        let p = from.translation.vector.lerp(&to.translation.vector, s);
        let r = from.rotation.slerp(&to.rotation, s);
        q = solve(&Isometry3::from_parts(Translation3::from(p), r), &q)?;
        samples.push(q);
    }
    Ok(samples)
}

/// Yaw of a cube about z, folded into `[-π/4, π/4]` (a cube looks the same every quarter turn).
fn grasp_yaw(pose: &Isometry3<f64>) -> f64 {
    let x = pose.rotation * Vector3::x();
    let y = pose.rotation * Vector3::y();
    // Use whichever body axis lies most horizontal.
    let a = if x.z.abs() < y.z.abs() { x } else { y };
    let yaw = a.y.atan2(a.x);
    let q = FRAC_PI_2;
    yaw - (yaw / q).round() * q
}

fn resolve(step: &PlanStep, pred: impl Fn(&str) -> bool) -> Option<&str> {
    step.args.iter().map(|s| s.as_str()).find(|a| pred(a))
}

fn resolve_last(step: &PlanStep, pred: impl Fn(&str) -> bool) -> Option<&str> {
    step.args.iter().map(|s| s.as_str()).rev().find(|a| pred(a))
}

/// What a compiled step does, plus notes for the report.
#[derive(Clone, Debug, Default)]
pub struct Compiled {
    pub segments: Vec<Segment>,
    pub notes: Vec<String>,
}

/// Compiles one step into segments against the current world.
pub fn compile(
    kind: SkillKind,
    step: &PlanStep,
    world: &SimWorld,
    p: &SkillParams,
) -> Result<Compiled, String> {
    let cube_name = resolve(step, |a| world.scene.cube(a).is_some());
    let platform_name = resolve(step, |a| world.scene.platform(a).is_some());
    let q0 = world.robot.arm_target();
    let need_cube =
        || cube_name.ok_or_else(|| format!("no argument of {step} names a cube of the scene"));
    let mut out = Compiled::default();
    match kind {
        SkillKind::Pick => {
            let cube = need_cube()?;
            if world.attached.is_some() {
                return Err("the gripper already holds a cube".into());
            }
            let pose = world.cube_pose(cube).ok_or("cube has no body")?;
            let c = pose.translation.vector;
            let rot = top_down(grasp_yaw(&pose) + p.grasp_yaw_deg.to_radians());
            let above =
                Isometry3::from_parts(Translation3::new(c.x, c.y, c.z + p.approach_height), rot);
            let grasp = Isometry3::from_parts(Translation3::new(c.x, c.y, c.z), rot);
            let lifted =
                Isometry3::from_parts(Translation3::new(c.x, c.y, c.z + p.lift_height), rot);
            let q_above = ik(&above, &q0, "approach")?;
            out.segments
                .push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
            out.segments.push(joint_move(&q0, &q_above, p.joint_speed_fraction, "approach"));
            let (down, q_grasp) = cartesian_move(&q_above, &grasp, p.cartesian_speed, "descend")?;
            out.segments.push(down);
            out.segments
                .push(Segment::Gripper { position: p.finger_closed, duration: p.gripper_time });
            out.segments.push(Segment::Attach { cube: cube.to_string() });
            let (up, _) = cartesian_move(&q_grasp, &lifted, p.cartesian_speed, "lift")?;
            out.segments.push(up);
        }
        SkillKind::Place => {
            let cube = need_cube()?;
            let platform = platform_name
                .and_then(|n| world.scene.platform(n))
                .ok_or_else(|| format!("no argument of {step} names a platform of the scene"))?;
            if world.attached.as_ref().map(|a| a.cube.as_str()) != Some(cube) {
                out.notes.push(format!("{cube} is not held; placing an empty gripper"));
            }
            let spec = world.scene.cube(cube).ok_or("unknown cube")?;
            let half = spec.size / 2.0;
            // The first slot with no other cube within one cube size.
            let slot = platform
                .slots
                .iter()
                .find(|s| {
                    world.scene.cubes.iter().filter(|o| o.name != cube).all(|o| {
                        world
                            .cube_pose(&o.name)
                            .map(|pp| {
                                let v = pp.translation.vector;
                                ((v.x - s[0]).powi(2) + (v.y - s[1]).powi(2)).sqrt()
                                    > spec.size * 1.5
                            })
                            .unwrap_or(true)
                    })
                })
                .ok_or_else(|| format!("no free slot on {}", platform.name))?;
            let tcp_now = kinematics::tcp_pose(&q0);
            // Keep the cube's offset below the TCP (measured on the simulated hand).
            let offset = world
                .cube_pose(cube)
                .filter(|_| world.attached.is_some())
                .map(|cp| cp.translation.vector - world.tcp_pose().translation.vector)
                .unwrap_or_else(Vector3::zeros);
            let rot = tcp_now.rotation;
            let release_z = platform.top() + half + 0.004 - offset.z;
            let x = slot[0] - offset.x;
            let y = slot[1] - offset.y;
            let above =
                Isometry3::from_parts(Translation3::new(x, y, release_z + p.approach_height), rot);
            let down_pose = Isometry3::from_parts(Translation3::new(x, y, release_z), rot);
            let q_above = ik(&above, &q0, "move")?;
            out.segments.push(joint_move(&q0, &q_above, p.joint_speed_fraction, "move"));
            let (down, q_down) =
                cartesian_move(&q_above, &down_pose, p.cartesian_speed, "descend")?;
            out.segments.push(down);
            out.segments.push(Segment::Release);
            out.segments
                .push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
            let (up, _) = cartesian_move(&q_down, &above, p.cartesian_speed, "retreat")?;
            out.segments.push(up);
        }
        SkillKind::Rotate => {
            let cube = need_cube()?;
            let spec = world.scene.cube(cube).ok_or("unknown cube")?;
            let side = resolve_last(step, |a| spec.face_normal(a).is_some())
                .ok_or_else(|| format!("no argument of {step} names a side of {cube}"))?;
            if world.attached.as_ref().map(|a| a.cube.as_str()) != Some(cube) {
                return Err(format!("rotate-cube needs {cube} in the gripper"));
            }
            let pose = world.cube_pose(cube).ok_or("cube has no body")?;
            let n = spec.face_normal(side).ok_or("unknown side")?;
            let wn = pose.rotation * Vector3::new(n[0], n[1], n[2]);
            let plan_axis = resolve(step, |a| matches!(a, "x" | "y" | "z"));
            for (axis, turns) in quarter_turns(&wn) {
                let label = format!("{}{}", axis_name(&axis), turns);
                if let Some(pa) = plan_axis {
                    if !axis_name(&axis).eq_ignore_ascii_case(pa) {
                        out.notes.push(format!(
                            "the plan turns about {pa}; the cube needs a turn about {}",
                            axis_name(&axis)
                        ));
                    }
                }
                let angle = turns as f64 * FRAC_PI_2;
                out.segments.push(Segment::TurnHeld {
                    axis,
                    angle,
                    duration: p.quarter_turn_time * turns.unsigned_abs() as f64,
                    label,
                });
            }
            if out.segments.is_empty() {
                out.notes.push(format!("{side} of {cube} is already up"));
            }
            out.segments.push(Segment::Dwell { duration: p.dwell_time });
        }
        SkillKind::Inspect => {
            let cube = need_cube()?;
            let pose = world.cube_pose(cube).ok_or("cube has no body")?;
            let c = pose.translation.vector;
            let cam = Isometry3::from_parts(
                Translation3::new(c.x, c.y, c.z + p.inspect_height),
                top_down(grasp_yaw(&pose)),
            );
            let q_cam = ik(&cam, &q0, "camera pose")?;
            out.segments.push(joint_move(&q0, &q_cam, p.joint_speed_fraction, "camera"));
            out.segments.push(Segment::Dwell { duration: p.dwell_time });
            out.segments
                .push(Segment::Look { cube: cube.to_string(), camera: cam.translation.vector });
            // Then from the front and the back (45° down), for the sides.
            let mut q = q_cam;
            for dy in [-1.0, 1.0] {
                let eye =
                    c + Vector3::new(0.0, dy * p.inspect_height * 0.7, p.inspect_height * 0.7);
                let view = Isometry3::from_parts(Translation3::from(eye), looking(&(c - eye)));
                let q_view = ik(&view, &q, "side view")?;
                out.segments.push(joint_move(&q, &q_view, p.joint_speed_fraction, "camera"));
                out.segments.push(Segment::Dwell { duration: p.dwell_time });
                out.segments.push(Segment::Look { cube: cube.to_string(), camera: eye });
                q = q_view;
            }
            out.notes.push(format!("{cube}: looked from above, the front and the back"));
        }
        SkillKind::Perceive => {
            out.segments.push(Segment::Dwell { duration: p.dwell_time });
            if let Some(cube) = cube_name {
                out.notes.push(look_note(world, cube));
            }
        }
        _ => return super::household::compile(kind, None, step, world, p),
    }
    Ok(out)
}

/// "cube-a shows side-red up; the camera has seen the black dot on side-yellow".
fn look_note(world: &SimWorld, cube: &str) -> String {
    let up = perception::side_up(world, cube).unwrap_or_else(|| "an unnamed side".into());
    let dot = world.scene.cube(cube).and_then(|c| c.black_dot.clone());
    match dot.filter(|d| world.observed.contains(&(cube.to_string(), d.clone()))) {
        Some(d) => format!("{cube} shows {up} up; the camera has seen the black dot on {d}"),
        None => format!("{cube} shows {up} up; no black dot seen"),
    }
}

fn axis_name(a: &Unit<Vector3<f64>>) -> &'static str {
    let v = a.into_inner();
    if v.x.abs() > 0.9 {
        "X"
    } else if v.y.abs() > 0.9 {
        "Y"
    } else {
        "Z"
    }
}

/// Quarter turns about world X or Y that bring the world normal `n` to +z:
/// none if it is up, one if it is horizontal, two if it points down.
pub fn quarter_turns(n: &Vector3<f64>) -> Vec<(Unit<Vector3<f64>>, i32)> {
    if n.z > 0.7 {
        return Vec::new();
    }
    if n.z < -0.7 {
        return vec![(Vector3::x_axis(), 2)];
    }
    // Horizontal: rotate about the world axis perpendicular to it.
    if n.x.abs() >= n.y.abs() {
        // n ≈ ±x: about Y by -sign(x) quarter turns (R_y(-π/2) takes +x to +z).
        vec![(Vector3::y_axis(), if n.x > 0.0 { -1 } else { 1 })]
    } else {
        // n ≈ ±y: R_x(π/2) takes +y to +z.
        vec![(Vector3::x_axis(), if n.y > 0.0 { 1 } else { -1 })]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn quarter_turns_bring_each_face_up() {
        for n in
            [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), -Vector3::z(), Vector3::z()]
        {
            let mut v = n;
            for (axis, turns) in quarter_turns(&n) {
                v = UnitQuaternion::from_axis_angle(&axis, turns as f64 * FRAC_PI_2) * v;
            }
            assert!((v - Vector3::z()).norm() < 1e-9, "{n} ended at {v}");
        }
    }

    #[test]
    fn bundled_table_maps_every_cube_domain_action() {
        let t = match SkillTable::cube_black_dot() {
            Ok(t) => t,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(t.skill("pick-up"), Some(SkillKind::Pick));
        assert_eq!(t.skill("discover-black-dot"), Some(SkillKind::Perceive));
        assert_eq!(t.skill("fly"), None);
    }
}
