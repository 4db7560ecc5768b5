//! Skills of the household domains in the kitchen scene: base drives with a reach check,
//! opening and closing fixtures by their handles along the joint's path (differential IK at
//! every 10 ms sample), pressing buttons, picking items from surfaces and out of appliances
//! and placing them on surfaces and into appliances, the opener on the tool mount, filling at
//! the tap, waiting for appliances. Tabletop skills are passed on to [`super::skills`].
//!
//! Arguments are resolved through the domain's binding: the last argument bound to a
//! station is the drive's goal, the first bound to an item is the item, the first with the
//! entry's part (`door` by default) is the fixture, the last bound to a surface or a volume
//! is where a held item goes.

mod drive;
mod fixtures;
mod items;
mod sweep;
mod tools;

pub use self::drive::work_pose;
pub use self::items::{hands_full, pick_back, pick_back_pose, set_down, set_down_station};
use self::{drive::*, fixtures::*, items::*, sweep::*, tools::*};
use super::kinematics::{self, looking};
use super::kitchen::{handle_grasp, vec3, JointKind, KitchenSpec};
use super::skills::{
    ik, joint_move, min_jerk, ActionEntry, Compiled, Segment, SkillKind, SkillParams, SAMPLE_DT,
};
use super::timing::{Axis, Scaling};
use super::world::SimWorld;
use crate::sim::binding::Binding;
use crate::validate::PlanStep;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// How far in front of a handle or an item the hand waits before moving in (m).
const STANDOFF: f64 = 0.10;

/// Top speed (m/s) of a line that ends in contact or moves a held item onto its support:
/// a press, a lift, a set-down, the hand on or off a door's face.
const TOUCH: f64 = 0.05;
/// Top speed (m/s) of a line onto a handle, an item or a button, or into an opening.
const APPROACH: f64 = 0.1;
/// Top speed (m/s) of a line away from what the hand let go of or holds clear: backing out,
/// off a handle, round a door's edge.
const RETREAT: f64 = 0.25;

/// Differential IK along a path: continue from the last configuration, no random restarts
/// (a restart could jump to another arm configuration mid-path), millimetre tolerance.
fn follow_ik(
    target: &Isometry3<f64>,
    seed: &kinematics::JointVector,
    what: &str,
) -> Result<kinematics::JointVector, String> {
    let opts = kinematics::IkOptions {
        pos_tol: 6e-3,
        rot_tol: 4e-2,
        max_iters: 600,
        restarts: 0,
        ..kinematics::IkOptions::default()
    };
    kinematics::solve_ik(target, seed, &opts).map(|s| s.q).map_err(|e| format!("{what}: {e}"))
}

/// [`follow_ik`], and where it does not converge (a target a few millimetres past the arm's
/// reach), the nearest configuration within 2 cm and 0.1 rad, still continued from `seed`:
/// what straight-line moves and followed handles accept (the grasp's spring and the
/// fingers' opening take up the rest).
fn follow_ik_near(
    target: &Isometry3<f64>,
    seed: &kinematics::JointVector,
    what: &str,
) -> Result<kinematics::JointVector, String> {
    follow_ik(target, seed, what).or_else(|e| {
        let opts = kinematics::IkOptions {
            pos_tol: 2e-2,
            rot_tol: 1e-1,
            max_iters: 600,
            restarts: 0,
            ..kinematics::IkOptions::default()
        };
        kinematics::solve_ik(target, seed, &opts).map(|s| s.q).map_err(|_| e)
    })
}

/// A straight-line TCP move (timed by [`Scaling`] at `speed`) solved by differential IK at every sample.
fn line(
    seed: &kinematics::JointVector,
    to: &Isometry3<f64>,
    speed: f64,
    label: &'static str,
) -> Result<(Segment, kinematics::JointVector), String> {
    // Every sample to a millimetre where the arm reaches it, else [`follow_ik_near`]: with
    // only follow_ik's 6 mm the hand went along in 6 mm stair-steps up to 6 mm off the line,
    // and the open fingers (5 mm either side of the soup bowl) ran into the item.
    let mut samples = super::skills::line_samples(seed, to, speed, |pose, q| {
        refine_end(pose, q).ok_or(()).or_else(|_| follow_ik_near(pose, q, label))
    })?;
    let mut q = samples.last().copied().unwrap_or(*seed);
    // The end of the line to a millimetre where the arm reaches it (grasps, presses).
    if let (Some(end), Some(last)) = (refine_end(to, &q), samples.last_mut()) {
        q = end;
        *last = q;
    }
    Ok((Segment::Arm { samples, dt: SAMPLE_DT, label }, q))
}

/// `to` to a millimetre and 10 mrad, continued from `q`, where the arm reaches it: a path's
/// samples stop within [`follow_ik`]'s tolerance, 6 mm behind the target (at the tap lever's
/// 0.12 m that is 0.05 rad, its closed threshold).
fn refine_end(to: &Isometry3<f64>, q: &kinematics::JointVector) -> Option<kinematics::JointVector> {
    let fine = kinematics::IkOptions {
        pos_tol: 1e-3,
        rot_tol: 1e-2,
        max_iters: 300,
        restarts: 0,
        ..kinematics::IkOptions::default()
    };
    kinematics::solve_ik(to, q, &fine).ok().map(|s| s.q)
}

/// What a household skill compiles from: the step, the world, and what every skill reads of it.
#[derive(Clone, Copy)]
struct Cx<'a> {
    kind: SkillKind,
    entry: Option<&'a ActionEntry>,
    step: &'a PlanStep,
    world: &'a SimWorld,
    p: &'a SkillParams,
    spec: &'a KitchenSpec,
    b: &'a Binding,
    /// The base's pose (world); arm IK targets are taken in its mount frame.
    base: Isometry3<f64>,
    /// The arm's configuration when the step starts.
    q0: kinematics::JointVector,
    /// The arm's carry pose.
    carry: kinematics::JointVector,
}

impl Cx<'_> {
    /// The step's first argument bound to an item: the object and the item's body.
    fn item(&self) -> Option<(String, String)> {
        self.step.args.iter().find_map(|a| self.b.items.get(a).map(|i| (a.clone(), i.clone())))
    }
}

/// Compiles a step (household or tabletop skill).
pub fn compile(
    kind: SkillKind,
    entry: Option<&ActionEntry>,
    step: &PlanStep,
    world: &SimWorld,
    p: &SkillParams,
) -> Result<Compiled, String> {
    if matches!(
        kind,
        SkillKind::Pick
            | SkillKind::Place
            | SkillKind::Rotate
            | SkillKind::Inspect
            | SkillKind::Perceive
    ) {
        return super::skills::compile(kind, step, world, p);
    }
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let b = world.binding.as_ref().ok_or("this skill needs the domain's scene binding")?;
    let cx = Cx {
        kind,
        entry,
        step,
        world,
        p,
        spec,
        b,
        base: world.base_pose(),
        q0: world.robot.arm_target(),
        carry: spec.carry_at(&world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start)),
    };
    match kind {
        SkillKind::Drive => drive(&cx),
        SkillKind::Open | SkillKind::Close | SkillKind::Press => operate(&cx),
        SkillKind::PickItem | SkillKind::MountTool => pick(&cx),
        SkillKind::PlaceItem | SkillKind::PutIn => place(&cx),
        SkillKind::OpenBottle => open_bottle(&cx),
        SkillKind::Fill => fill(&cx),
        SkillKind::Wait => wait(&cx),
        _ => Err(format!("{kind:?} is not a household skill")),
    }
}

/// The fixture an open/close/press step works on: the entry's `fixture`, or the first argument
/// with the entry's part (`door` by default, `button` for a press).
fn fixture_of(
    kind: SkillKind,
    entry: Option<&ActionEntry>,
    step: &PlanStep,
    b: &super::binding::Binding,
) -> Result<String, String> {
    if let Some(f) = entry.and_then(|e| e.fixture()) {
        return Ok(f.to_string());
    }
    let role = entry.and_then(|e| e.part()).unwrap_or(match kind {
        SkillKind::Press => "button",
        _ => "door",
    });
    step.args
        .iter()
        .find_map(|a| b.part(a, role).map(str::to_string))
        .ok_or_else(|| format!("no argument of {step} has a {role}"))
}

/// The horizontal direction the base faces.
fn facing(world: &SimWorld) -> Vector3<f64> {
    let yaw = world.kitchen.as_ref().map(|k| k.base[2]).unwrap_or(0.0);
    Vector3::new(yaw.cos(), yaw.sin(), 0.0)
}
