//! Scene markers for `/cogent/scene` (`visualization_msgs/msg/MarkerArray`), built from the
//! scene data: the table and platforms in `world`, each cube in its own `/tf` frame (its
//! faces coloured after the side names, the black dot as a disc), and articulated fixtures
//! (a body with a door on a hinge) at their joint angles. A scene kind adds its objects by
//! turning them into [`SceneShape`]s; [`marker_array`] does the rest.

use super::msgs::{
    marker_type, ColorRgbaMsg, HeaderMsg, MarkerArrayMsg, MarkerMsg, PoseMsg, QuaternionMsg,
    TimeMsg, Vector3Msg,
};
use super::robot_model::WORLD_FRAME;
use crate::sim::scene::{face_key_normal, Scene};
use crate::sim::world::SimWorld;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// A primitive shape, centred on its pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Full edge lengths (m).
    Box {
        size: [f64; 3],
    },
    /// Along the pose's z axis.
    Cylinder {
        diameter: f64,
        height: f64,
    },
    Sphere {
        diameter: f64,
    },
}

/// One thing to draw: a shape at a pose in a `/tf` frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneShape {
    /// Marker namespace (the object's name); ids count within it.
    pub ns: String,
    pub frame: String,
    pub pose: Isometry3<f64>,
    pub shape: Shape,
    /// RGBA in [0, 1].
    pub color: [f32; 4],
}

/// An articulated fixture (cabinet, fridge, microwave): a body box and a door turning about
/// a hinge line, drawn at the door's current joint angle.
#[derive(Clone, Debug, PartialEq)]
pub struct HingedFixture {
    pub name: String,
    /// The fixture's pose in `world`.
    pub pose: Isometry3<f64>,
    /// Body box size (m), centred on the fixture pose.
    pub body: [f64; 3],
    /// A point on the hinge line, in the fixture frame.
    pub hinge: [f64; 3],
    /// The hinge axis, in the fixture frame.
    pub axis: [f64; 3],
    /// Door centre relative to the hinge point at angle 0 (closed), in the fixture frame.
    pub door_offset: [f64; 3],
    /// Door box size (m).
    pub door: [f64; 3],
    /// The door's joint angle (rad).
    pub angle: f64,
    pub color: [f32; 4],
}

impl HingedFixture {
    /// The body and the door at the current angle, in `world`.
    pub fn shapes(&self) -> Vec<SceneShape> {
        let axis = Unit::new_normalize(Vector3::from(self.axis));
        let turn = UnitQuaternion::from_axis_angle(&axis, self.angle);
        let hinge = Vector3::from(self.hinge);
        let door_local = Isometry3::from_parts(
            Translation3::from(hinge + turn * Vector3::from(self.door_offset)),
            turn,
        );
        let darker = [self.color[0] * 0.8, self.color[1] * 0.8, self.color[2] * 0.8, self.color[3]];
        vec![
            SceneShape {
                ns: self.name.clone(),
                frame: WORLD_FRAME.into(),
                pose: self.pose,
                shape: Shape::Box { size: self.body },
                color: self.color,
            },
            SceneShape {
                ns: self.name.clone(),
                frame: WORLD_FRAME.into(),
                pose: self.pose * door_local,
                shape: Shape::Box { size: self.door },
                color: darker,
            },
        ]
    }
}

/// The colour a side name speaks of (`side-red` → red), grey when it names none.
pub fn side_color(name: &str) -> [f32; 4] {
    const COLORS: &[(&str, [f32; 4])] = &[
        ("red", [0.85, 0.1, 0.1, 1.0]),
        ("green", [0.1, 0.7, 0.2, 1.0]),
        ("blue", [0.1, 0.3, 0.9, 1.0]),
        ("yellow", [0.95, 0.85, 0.1, 1.0]),
        ("orange", [1.0, 0.55, 0.0, 1.0]),
        ("white", [0.97, 0.97, 0.97, 1.0]),
        ("black", [0.05, 0.05, 0.05, 1.0]),
        ("purple", [0.55, 0.2, 0.7, 1.0]),
    ];
    let lower = name.to_ascii_lowercase();
    COLORS.iter().find(|(w, _)| lower.contains(w)).map(|(_, c)| *c).unwrap_or([0.6, 0.6, 0.6, 1.0])
}

fn facing(normal: [f64; 3], offset: f64) -> Isometry3<f64> {
    let n = Vector3::from(normal);
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &n).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    Isometry3::from_parts(Translation3::from(n * offset), rot)
}

/// The table, the platforms and the cubes of a scene. Cubes are drawn in their own frames
/// (named after the cube, as on `/tf`), so the markers follow them.
pub fn scene_shapes(scene: &Scene) -> Vec<SceneShape> {
    let mut out = vec![SceneShape {
        ns: "table".into(),
        frame: WORLD_FRAME.into(),
        pose: Isometry3::translation(
            scene.table.center[0],
            scene.table.center[1],
            scene.table.center[2],
        ),
        shape: Shape::Box { size: scene.table.half_extents.map(|h| 2.0 * h) },
        color: [0.62, 0.48, 0.33, 1.0],
    }];
    for p in &scene.platforms {
        out.push(SceneShape {
            ns: p.name.clone(),
            frame: WORLD_FRAME.into(),
            pose: Isometry3::translation(p.center[0], p.center[1], p.center[2]),
            shape: Shape::Box { size: p.half_extents.map(|h| 2.0 * h) },
            color: [0.35, 0.4, 0.5, 1.0],
        });
    }
    const PLATE: f64 = 0.002;
    for c in &scene.cubes {
        out.push(SceneShape {
            ns: c.name.clone(),
            frame: c.name.clone(),
            pose: Isometry3::identity(),
            shape: Shape::Box { size: [c.size * 0.98; 3] },
            color: [0.85, 0.85, 0.85, 1.0],
        });
        for (key, side) in &c.sides {
            let Some(n) = face_key_normal(key) else { continue };
            out.push(SceneShape {
                ns: c.name.clone(),
                frame: c.name.clone(),
                pose: facing(n, c.size / 2.0 - PLATE / 2.0),
                shape: Shape::Box { size: [c.size * 0.96, c.size * 0.96, PLATE] },
                color: side_color(side),
            });
        }
        if let Some(n) = c.black_dot.as_deref().and_then(|d| c.face_normal(d)) {
            out.push(SceneShape {
                ns: c.name.clone(),
                frame: c.name.clone(),
                pose: facing(n, c.size / 2.0 + PLATE / 2.0),
                shape: Shape::Cylinder { diameter: c.size * 0.35, height: PLATE },
                color: [0.02, 0.02, 0.02, 1.0],
            });
        }
    }
    out
}

/// What `/cogent/scene` shows of a world: its scene's objects (cubes in their `/tf` frames).
/// A scene with articulated fixtures adds them here as [`HingedFixture`]s at the world's
/// joint angles.
pub fn world_shapes(world: &SimWorld) -> Vec<SceneShape> {
    scene_shapes(&world.scene)
}

/// The `MarkerArray` for `shapes`, stamped `stamp`; ids count within each namespace.
pub fn marker_array(shapes: &[SceneShape], stamp: TimeMsg) -> MarkerArrayMsg {
    let mut counts: std::collections::BTreeMap<&str, i32> = Default::default();
    let markers = shapes
        .iter()
        .map(|s| {
            let id = counts.entry(s.ns.as_str()).or_insert(0);
            *id += 1;
            let (kind, scale) = match s.shape {
                Shape::Box { size } => {
                    (marker_type::CUBE, Vector3Msg { x: size[0], y: size[1], z: size[2] })
                }
                Shape::Cylinder { diameter, height } => {
                    (marker_type::CYLINDER, Vector3Msg { x: diameter, y: diameter, z: height })
                }
                Shape::Sphere { diameter } => {
                    (marker_type::SPHERE, Vector3Msg { x: diameter, y: diameter, z: diameter })
                }
            };
            let t = s.pose.translation.vector;
            let q = s.pose.rotation.quaternion();
            MarkerMsg {
                header: HeaderMsg { stamp, frame_id: s.frame.clone() },
                ns: s.ns.clone(),
                id: *id - 1,
                kind,
                action: 0,
                pose: PoseMsg {
                    position: Vector3Msg { x: t.x, y: t.y, z: t.z },
                    orientation: QuaternionMsg { x: q.i, y: q.j, z: q.k, w: q.w },
                },
                scale,
                color: ColorRgbaMsg { r: s.color[0], g: s.color[1], b: s.color[2], a: s.color[3] },
                frame_locked: s.frame != WORLD_FRAME,
                ..MarkerMsg::default()
            }
        })
        .collect();
    MarkerArrayMsg { markers }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tabletop_shows_table_platforms_cubes_and_the_dot() {
        let scene = match Scene::cube_tabletop() {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        let shapes = scene_shapes(&scene);
        let arr = marker_array(&shapes, TimeMsg::default());
        assert!(arr.markers.iter().any(|m| m.ns == "table"));
        assert!(arr.markers.iter().any(|m| m.ns == "platform-b"));
        // cube-a: body, four coloured sides, the dot.
        let a: Vec<&MarkerMsg> = arr.markers.iter().filter(|m| m.ns == "cube-a").collect();
        assert_eq!(a.len(), 6);
        assert!(a.iter().all(|m| m.header.frame_id == "cube-a" && m.frame_locked));
        assert_eq!(a.iter().filter(|m| m.kind == marker_type::CYLINDER).count(), 1);
        assert_eq!(arr.markers.iter().filter(|m| m.ns == "cube-b").count(), 5);
    }

    #[test]
    fn a_hinged_door_turns_about_its_hinge() {
        let f = HingedFixture {
            name: "fridge".into(),
            pose: Isometry3::identity(),
            body: [0.6, 0.6, 1.6],
            hinge: [0.3, -0.3, 0.0],
            axis: [0.0, 0.0, 1.0],
            door_offset: [0.01, 0.3, 0.0],
            door: [0.02, 0.6, 1.6],
            angle: std::f64::consts::FRAC_PI_2,
            color: [1.0; 4],
        };
        let s = f.shapes();
        let door = s[1].pose.translation.vector;
        // Opened a quarter turn about z: the door centre swings from +y of the hinge to -x.
        assert!((door.x - (0.3 - 0.3)).abs() < 1e-9 && (door.y - (-0.3 + 0.01)).abs() < 1e-9);
    }
}
