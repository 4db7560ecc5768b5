//! The robot as ROS 2 sees it: the URDF published on `/robot_description` and the split of
//! link poses into `/tf_static` (the world-to-root mount and fixed joints) and `/tf` (one
//! parent-to-child transform per moving joint, as `robot_state_publisher` publishes them).
//!
//! The published URDF is the simulated model made standard: URDF has no capsule, so
//! capsules are written as cylinders of the same radius spanning the capsule's length, and
//! every link that has no visual gets its collision shapes as visuals (grey), so viewers
//! such as Foxglove draw the arm.

use crate::sim::SimError;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rapier3d_urdf::urdf_rs;
use std::collections::BTreeMap;

/// The frame every tree is rooted at.
pub const WORLD_FRAME: &str = "world";

/// One URDF joint, reduced to what `/tf` needs.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelJoint {
    pub name: String,
    pub parent: String,
    pub child: String,
    /// Fixed joints go to `/tf_static`.
    pub fixed: bool,
    /// The joint origin (parent to child at zero displacement).
    pub origin: Isometry3<f64>,
}

/// A transform `parent` → `child`.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTransform {
    pub parent: String,
    pub child: String,
    pub transform: Isometry3<f64>,
}

/// The robot model the run log publishes.
#[derive(Clone, Debug)]
pub struct RobotModel {
    /// The URDF text of `/robot_description`.
    pub urdf: String,
    /// The root link (mounted on `world`).
    pub root: String,
    /// Every link name.
    pub links: Vec<String>,
    pub joints: Vec<ModelJoint>,
}

fn urdf_err(message: impl Into<String>) -> SimError {
    SimError::Data { what: "URDF".into(), message: message.into() }
}

fn origin(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn standard(g: &urdf_rs::Geometry) -> urdf_rs::Geometry {
    match g {
        urdf_rs::Geometry::Capsule { radius, length } => {
            urdf_rs::Geometry::Cylinder { radius: *radius, length: length + 2.0 * radius }
        }
        other => other.clone(),
    }
}

impl RobotModel {
    /// Reads a URDF.
    pub fn from_urdf(text: &str) -> Result<RobotModel, SimError> {
        let mut robot = urdf_rs::read_from_string(text).map_err(|e| urdf_err(e.to_string()))?;
        let joints: Vec<ModelJoint> = robot
            .joints
            .iter()
            .map(|j| ModelJoint {
                name: j.name.clone(),
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                fixed: j.joint_type == urdf_rs::JointType::Fixed,
                origin: origin(&j.origin),
            })
            .collect();
        let links: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
        let roots: Vec<&String> =
            links.iter().filter(|l| !joints.iter().any(|j| &j.child == *l)).collect();
        let root = match roots.as_slice() {
            [one] => (*one).clone(),
            _ => return Err(urdf_err(format!("expected one root link, found {roots:?}"))),
        };
        if links.iter().any(|l| l == WORLD_FRAME) {
            return Err(urdf_err("a link is named `world`, the frame the log roots its tree at"));
        }
        let grey = urdf_rs::Material {
            name: "cogent_grey".into(),
            color: Some(urdf_rs::Color { rgba: urdf_rs::Vec4([0.75, 0.75, 0.78, 1.0]) }),
            texture: None,
        };
        for link in &mut robot.links {
            for c in &mut link.collision {
                c.geometry = standard(&c.geometry);
            }
            for v in &mut link.visual {
                v.geometry = standard(&v.geometry);
            }
            if link.visual.is_empty() {
                link.visual = link
                    .collision
                    .iter()
                    .map(|c| urdf_rs::Visual {
                        name: c.name.clone(),
                        origin: c.origin.clone(),
                        geometry: c.geometry.clone(),
                        material: Some(grey.clone()),
                    })
                    .collect();
            }
        }
        let urdf = urdf_rs::write_to_string(&robot).map_err(|e| urdf_err(e.to_string()))?;
        Ok(RobotModel { urdf, root, links, joints })
    }

    /// What `/tf_static` carries: `world` → root at `root_pose`, and every fixed joint.
    pub fn static_transforms(&self, root_pose: &Isometry3<f64>) -> Vec<FrameTransform> {
        let mut out = vec![FrameTransform {
            parent: WORLD_FRAME.into(),
            child: self.root.clone(),
            transform: *root_pose,
        }];
        out.extend(self.joints.iter().filter(|j| j.fixed).map(|j| FrameTransform {
            parent: j.parent.clone(),
            child: j.child.clone(),
            transform: j.origin,
        }));
        out
    }

    /// What `/tf` carries, from world poses of named frames: each moving joint's parent →
    /// child, and every frame that is not a link of the robot (cubes, fixtures) as a child
    /// of `world`. A link whose pose is not given is computed through its fixed joints.
    pub fn dynamic_transforms(&self, frames: &[(String, Isometry3<f64>)]) -> Vec<FrameTransform> {
        let mut poses: BTreeMap<&str, Isometry3<f64>> =
            frames.iter().map(|(n, p)| (n.as_str(), *p)).collect();
        // Fill in links given only through fixed joints (squeezed out by the physics).
        for j in self.joints.iter().filter(|j| j.fixed) {
            if !poses.contains_key(j.child.as_str()) {
                if let Some(p) = poses.get(j.parent.as_str()).copied() {
                    poses.insert(j.child.as_str(), p * j.origin);
                }
            }
        }
        let mut out = Vec::new();
        for j in self.joints.iter().filter(|j| !j.fixed) {
            if let (Some(p), Some(c)) = (poses.get(j.parent.as_str()), poses.get(j.child.as_str()))
            {
                out.push(FrameTransform {
                    parent: j.parent.clone(),
                    child: j.child.clone(),
                    transform: p.inverse() * c,
                });
            }
        }
        for (name, pose) in frames {
            if !self.links.iter().any(|l| l == name) {
                out.push(FrameTransform {
                    parent: WORLD_FRAME.into(),
                    child: name.clone(),
                    transform: *pose,
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scene::PANDA_URDF;

    #[test]
    fn the_panda_splits_into_static_and_moving_joints() {
        let model = match RobotModel::from_urdf(PANDA_URDF) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(model.root, "panda_link0");
        let st = model.static_transforms(&Isometry3::identity());
        assert!(st.iter().any(|t| t.parent == "panda_link7" && t.child == "panda_hand"));
        assert!(!model.urdf.contains("capsule"));
        assert!(model.urdf.contains("<visual"));
        // Two links in the world; the moving joint between them is their relative pose.
        let a = Isometry3::translation(0.0, 0.0, 0.333);
        let b = Isometry3::translation(0.1, 0.0, 0.333);
        let frames = vec![
            ("panda_link1".to_string(), a),
            ("panda_link2".to_string(), b),
            ("cube-a".to_string(), b),
        ];
        let dy = model.dynamic_transforms(&frames);
        let j2 = dy.iter().find(|t| t.child == "panda_link2");
        assert_eq!(j2.map(|t| t.parent.as_str()), Some("panda_link1"));
        assert!(j2.is_some_and(|t| (t.transform.translation.vector.x - 0.1).abs() < 1e-12));
        assert!(dy.iter().any(|t| t.parent == WORLD_FRAME && t.child == "cube-a"));
    }
}
