//! The Panda as a rapier multibody: loaded from URDF with `rapier3d-urdf`, driven by joint
//! motors (position PD on `AngX` / `LinX`), with limits and effort caps set here because the
//! loader ignores the URDF's `effort` and `velocity`.
//!
//! Motor gains (rapier's acceleration-based model, so mass-independent):
//! arm `stiffness = 1e5 s⁻²`, `damping = 600 s⁻¹` (≈ 50 Hz, critically damped), fingers
//! `stiffness = 1e4 s⁻²`, `damping = 200 s⁻¹`. Motor forces are capped at the effort limits.

use super::kinematics::{self, JointVector, ARM_DOF};
use super::SimError;
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use std::path::Path;

/// Arm position gain (s⁻², acceleration-based motor model).
pub const ARM_STIFFNESS: f32 = 1.0e5;
/// Arm velocity gain (s⁻¹).
pub const ARM_DAMPING: f32 = 600.0;
/// Finger position gain.
pub const FINGER_STIFFNESS: f32 = 1.0e4;
/// Finger velocity gain.
pub const FINGER_DAMPING: f32 = 200.0;
/// Finger force limit (N), the Franka hand's continuous grasp force is 70 N for both.
pub const FINGER_EFFORT: f64 = 20.0;
/// Finger velocity limit (m/s).
pub const FINGER_VELOCITY: f64 = 0.2;
/// Finger stroke (m, each).
pub const FINGER_MAX: f64 = 0.04;

/// Within this of a revolute joint's limit (rad) its limit constraint is on
/// ([`Robot::gate_limits`]): 20 steps at the Panda's fastest joint velocity.
pub const LIMIT_MARGIN: f64 = 0.05;
/// The same for the fingers (m): 25 steps at their velocity limit.
pub const LIMIT_MARGIN_LINEAR: f64 = 0.005;

/// Names of the controlled joints, arm first, in the order of every joint vector.
pub const JOINT_NAMES: [&str; 9] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
    "panda_finger_joint1",
    "panda_finger_joint2",
];

/// One controlled joint.
#[derive(Clone, Debug)]
pub struct JointRef {
    pub name: String,
    pub handle: MultibodyJointHandle,
    pub axis: JointAxis,
    pub lower: f64,
    pub upper: f64,
    pub velocity_limit: f64,
    pub effort_limit: f64,
    pub stiffness: f32,
    pub damping: f32,
}

/// A link body, for `/tf`.
#[derive(Clone, Debug)]
pub struct LinkRef {
    pub name: String,
    pub body: RigidBodyHandle,
}

/// The robot inside a physics world.
#[derive(Clone, Debug)]
pub struct Robot {
    pub joints: Vec<JointRef>,
    pub links: Vec<LinkRef>,
    pub hand: RigidBodyHandle,
    /// Colliders of the two fingers.
    pub finger_colliders: Vec<ColliderHandle>,
    /// Current motor targets (positions), same order as `joints`.
    pub target_q: Vec<f64>,
    /// Current motor target velocities.
    pub target_qd: Vec<f64>,
}

/// Joint state snapshot, same order as [`JOINT_NAMES`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointState {
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

fn robot_err(m: impl Into<String>) -> SimError {
    SimError::Robot(m.into())
}

impl Robot {
    /// Loads the URDF text into `world` as a multibody with a fixed base at `base`.
    pub fn load(
        world: &mut PhysicsWorld,
        urdf: &str,
        mesh_dir: &Path,
        base: Pose,
    ) -> Result<Robot, SimError> {
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            shift: base,
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            collider_blueprint: ColliderBuilder::default().density(0.0).friction(1.0),
            ..UrdfLoaderOptions::default()
        };
        let (urdf_robot, model) =
            UrdfRobot::from_str(urdf, options, mesh_dir).map_err(|e| robot_err(e.to_string()))?;
        let link_names: Vec<String> = urdf_robot
            .links
            .iter()
            .map(|l| model.links.get(l.urdf_link_index).map(|m| m.name.clone()).unwrap_or_default())
            .collect();
        let joint_sources: Vec<usize> =
            urdf_robot.joints.iter().map(|j| j.source_urdf_joint_index()).collect();
        let handles = urdf_robot.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );

        let mut links = Vec::new();
        let mut hand = None;
        let mut finger_colliders = Vec::new();
        for (name, lh) in link_names.iter().zip(&handles.links) {
            links.push(LinkRef { name: name.clone(), body: lh.body });
            let collides = name == "panda_hand" || name.ends_with("finger");
            if name == "panda_hand" {
                hand = Some(lh.body);
            }
            for ch in &lh.colliders {
                if name.ends_with("finger") {
                    finger_colliders.push(ch.handle);
                }
                if !collides {
                    // The arm's links are collision-free: only the hand and fingers touch the scene.
                    if let Some(c) = world.colliders.get_mut(ch.handle) {
                        c.set_collision_groups(InteractionGroups::none());
                    }
                }
            }
        }
        let hand = hand.ok_or_else(|| robot_err("URDF has no panda_hand link"))?;

        let mut joints = Vec::new();
        for (k, name) in JOINT_NAMES.iter().enumerate() {
            let pos = model
                .joints
                .iter()
                .position(|j| j.name == *name)
                .ok_or_else(|| robot_err(format!("URDF has no joint {name}")))?;
            let idx = joint_sources
                .iter()
                .position(|&s| s == pos)
                .ok_or_else(|| robot_err(format!("joint {name} was not loaded")))?;
            let handle = handles
                .joints
                .get(idx)
                .and_then(|j| j.joint)
                .ok_or_else(|| robot_err(format!("joint {name} is not a multibody joint")))?;
            let spec = &model.joints[pos];
            let arm = k < ARM_DOF;
            joints.push(JointRef {
                name: name.to_string(),
                handle,
                axis: if arm { JointAxis::AngX } else { JointAxis::LinX },
                lower: spec.limit.lower,
                upper: spec.limit.upper,
                // The loader ignores these URDF fields; we read and enforce them ourselves.
                velocity_limit: if spec.limit.velocity > 0.0 {
                    spec.limit.velocity
                } else if arm {
                    kinematics::QD_MAX[k]
                } else {
                    FINGER_VELOCITY
                },
                effort_limit: if spec.limit.effort > 0.0 {
                    spec.limit.effort
                } else if arm {
                    kinematics::TAU_MAX[k]
                } else {
                    FINGER_EFFORT
                },
                stiffness: if arm { ARM_STIFFNESS } else { FINGER_STIFFNESS },
                damping: if arm { ARM_DAMPING } else { FINGER_DAMPING },
            });
        }
        let n = joints.len();
        let robot = Robot {
            joints,
            links,
            hand,
            finger_colliders,
            target_q: vec![0.0; n],
            target_qd: vec![0.0; n],
        };
        robot.apply_motors(world);
        Ok(robot)
    }

    /// Teleports the robot to configuration `q` (arm 7 + fingers 2) at rest, and sets the motor
    /// targets there. The loader leaves every coordinate at 0, outside joint 4's range.
    pub fn set_configuration(
        &mut self,
        world: &mut PhysicsWorld,
        q: &[f64],
    ) -> Result<(), SimError> {
        if q.len() != self.joints.len() {
            return Err(robot_err(format!(
                "configuration has {} values, robot has {} joints",
                q.len(),
                self.joints.len()
            )));
        }
        let first = self.joints.first().map(|j| j.handle).ok_or_else(|| robot_err("no joints"))?;
        let (mb, _) =
            world.multibody_joints.get_mut(first).ok_or_else(|| robot_err("multibody missing"))?;
        let mut disp = vec![0.0f32; mb.ndofs()];
        for (j, &value) in self.joints.iter().zip(q) {
            let clamped = value.clamp(j.lower, j.upper);
            let Some((_, link_id)) = world.multibody_joints.get(j.handle) else { continue };
            let Some((mb, _)) = world.multibody_joints.get(first) else { continue };
            if let Some(link) = mb.link(link_id) {
                let current = link.joint.coords()[coord_index(j.axis)] as f64;
                if let Some(slot) = disp.get_mut(link.assembly_id()) {
                    *slot = (clamped - current) as f32;
                }
            }
        }
        let (mb, _) =
            world.multibody_joints.get_mut(first).ok_or_else(|| robot_err("multibody missing"))?;
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, false);
        mb.update_rigid_bodies(&mut world.bodies, true);
        for (i, &value) in q.iter().enumerate() {
            if let (Some(t), Some(j)) = (self.target_q.get_mut(i), self.joints.get(i)) {
                *t = value.clamp(j.lower, j.upper);
            }
        }
        self.target_qd.iter_mut().for_each(|v| *v = 0.0);
        self.apply_motors(world);
        Ok(())
    }

    /// Sets motor targets (positions clamped to the limits, velocities to the velocity limits).
    pub fn set_targets(&mut self, world: &mut PhysicsWorld, q: &[f64], qd: &[f64]) {
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(&v) = q.get(i) {
                self.target_q[i] = v.clamp(j.lower, j.upper);
            }
            self.target_qd[i] =
                qd.get(i).copied().unwrap_or(0.0).clamp(-j.velocity_limit, j.velocity_limit);
        }
        self.apply_motors(world);
    }

    fn apply_motors(&self, world: &mut PhysicsWorld) {
        for (i, j) in self.joints.iter().enumerate() {
            if let Some((mb, link_id)) = world.multibody_joints.get_mut(j.handle) {
                if let Some(link) = mb.link_mut(link_id) {
                    let data = &mut link.joint.data;
                    data.set_motor(
                        j.axis,
                        self.target_q[i] as f32,
                        self.target_qd[i] as f32,
                        j.stiffness,
                        j.damping,
                    );
                    data.set_motor_max_force(j.axis, j.effort_limit as f32);
                }
            }
        }
    }

    /// Enables each joint's limit constraint only while the joint is within [`LIMIT_MARGIN`]
    /// of a limit (or beyond it). rapier builds a limit row for every enabled limit at every
    /// step, but it pushes only beyond the limit (its impulse bounds are zero inside), and the
    /// motor clamps its target velocity by the limits only within one step's travel of them:
    /// far from its limits a joint's motion is the same with the limit disabled, at half the
    /// multibody's constraint rows. [`super::world::SimWorld::step`] calls it before every
    /// physics step.
    pub fn gate_limits(&self, world: &mut PhysicsWorld) {
        for j in &self.joints {
            let Some((mb, link_id)) = world.multibody_joints.get_mut(j.handle) else { continue };
            let Some(link) = mb.link_mut(link_id) else { continue };
            let q = link.joint.coords()[coord_index(j.axis)] as f64;
            let margin = match j.axis {
                JointAxis::LinX | JointAxis::LinY | JointAxis::LinZ => LIMIT_MARGIN_LINEAR,
                _ => LIMIT_MARGIN,
            };
            let near = q < j.lower + margin || q > j.upper - margin;
            let data = &mut link.joint.data;
            let on = data.limit_axes.contains(j.axis.into());
            if near && !on {
                data.set_limits(j.axis, [j.lower as f32, j.upper as f32]);
            } else if !near && on {
                data.limit_axes.remove(j.axis.into());
            }
        }
    }

    /// Joint positions and velocities, and the estimated motor efforts: the PD law times the
    /// joint-space inertia (what the acceleration-based motor applies), capped at the limits.
    /// `with_effort = false` skips the inertia computation (zeros).
    pub fn joint_state(&self, world: &mut PhysicsWorld, with_effort: bool) -> JointState {
        let mut st = JointState::default();
        let mut inv_inertia: Vec<f32> = Vec::new();
        if with_effort {
            if let Some(first) = self.joints.first() {
                if let Some((mb, _)) = world.multibody_joints.get_mut(first.handle) {
                    inv_inertia = mb.dof_inverse_inertia(&world.bodies).iter().copied().collect();
                }
            }
        }
        for (i, j) in self.joints.iter().enumerate() {
            let (q, qd, dof) = match world.multibody_joints.get(j.handle) {
                Some((mb, link_id)) => match mb.link(link_id) {
                    Some(link) => {
                        let qd = mb.joint_velocity(link).iter().next().copied().unwrap_or(0.0);
                        (
                            link.joint.coords()[coord_index(j.axis)] as f64,
                            qd as f64,
                            link.assembly_id(),
                        )
                    }
                    None => (0.0, 0.0, 0),
                },
                None => (0.0, 0.0, 0),
            };
            let effort = match inv_inertia.get(dof) {
                Some(&w) if w > 0.0 => {
                    let acc = j.stiffness as f64 * (self.target_q[i] - q)
                        + j.damping as f64 * (self.target_qd[i] - qd);
                    (acc / w as f64).clamp(-j.effort_limit, j.effort_limit)
                }
                _ => 0.0,
            };
            st.position.push(q);
            st.velocity.push(qd);
            st.effort.push(effort);
        }
        st
    }

    /// Arm joint positions only.
    pub fn arm_q(&self, world: &PhysicsWorld) -> JointVector {
        let mut q = [0.0; ARM_DOF];
        for (i, j) in self.joints.iter().take(ARM_DOF).enumerate() {
            if let Some((mb, link_id)) = world.multibody_joints.get(j.handle) {
                if let Some(link) = mb.link(link_id) {
                    q[i] = link.joint.coords()[coord_index(j.axis)] as f64;
                }
            }
        }
        q
    }

    /// The commanded arm configuration.
    pub fn arm_target(&self) -> JointVector {
        let mut q = [0.0; ARM_DOF];
        for (i, v) in self.target_q.iter().take(ARM_DOF).enumerate() {
            q[i] = *v;
        }
        q
    }

    /// World pose of the hand link.
    pub fn hand_pose(&self, world: &PhysicsWorld) -> Pose {
        world.bodies.get(self.hand).map(|b| *b.position()).unwrap_or(Pose::IDENTITY)
    }
}

/// Index into a multibody joint's 6 coordinates of a free axis.
fn coord_index(axis: JointAxis) -> usize {
    match axis {
        JointAxis::LinX => 0,
        JointAxis::LinY => 1,
        JointAxis::LinZ => 2,
        JointAxis::AngX => 3,
        JointAxis::AngY => 4,
        JointAxis::AngZ => 5,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scene::Scene;
    use crate::sim::world::SimWorld;

    fn limit_on(w: &SimWorld, j: &JointRef) -> bool {
        w.physics
            .multibody_joints
            .get(j.handle)
            .and_then(|(mb, id)| mb.link(id))
            .map(|l| l.joint.data.limit_axes.contains(j.axis.into()))
            .unwrap_or(false)
    }

    #[test]
    fn limit_rows_are_on_only_near_a_limit_and_hold_the_joint_there() {
        let scene = Scene::cube_tabletop().unwrap_or_else(|e| panic!("{e}"));
        let mut w = SimWorld::new(scene).unwrap_or_else(|e| panic!("{e}"));
        w.step();
        // The start pose is far from every arm limit: no limit rows.
        let arm: Vec<JointRef> = w.robot.joints.iter().take(ARM_DOF).cloned().collect();
        for j in &arm {
            assert!(!limit_on(&w, j), "{} has its limit row on at the start", j.name);
        }
        // Joint 4 0.2 rad below its upper limit (-0.0698 rad), its motor then driving it at
        // 1 rad/s into the limit, behind the clamp of `set_targets`: the limit row comes on as
        // the joint nears the limit and stops it there.
        let j4 = arm[3].clone();
        let mut q: Vec<f64> = w.robot.target_q.clone();
        q[3] = j4.upper - 0.2;
        w.robot.set_configuration(&mut w.physics, &q).unwrap_or_else(|e| panic!("{e}"));
        w.step();
        assert!(!limit_on(&w, &j4), "joint 4 at {:.4} with its limit row on", w.arm_q()[3]);
        if let Some((mb, id)) = w.physics.multibody_joints.get_mut(j4.handle) {
            if let Some(link) = mb.link_mut(id) {
                link.joint.data.set_motor(j4.axis, 0.0, 1.0, 0.0, j4.damping);
            }
        }
        let mut peak = f64::MIN;
        for _ in 0..1000 {
            w.step();
            peak = peak.max(w.arm_q()[3]);
        }
        assert!(limit_on(&w, &j4), "joint 4 at {:.4} without its limit row", w.arm_q()[3]);
        assert!(peak < j4.upper + 0.005, "joint 4 reached {peak:.4}, limit {:.4}", j4.upper);
        assert!(w.arm_q()[3] > j4.upper - LIMIT_MARGIN, "joint 4 at {:.4}", w.arm_q()[3]);
    }
}
