//! The scene seen from above, as the sim panel's canvas draws it: the table and the furniture,
//! the platforms, the cubes where the run starts, the doors and drawers at their joint values,
//! the robot's base and the reach of its arm. Read from the sim world by the runtime when a run
//! starts; the base pose and the fixture values follow the run, and the joints drawn on top
//! arrive with each sample.

use crate::sim::SimWorld;

/// The Panda's reach from its base axis (m), Franka's datasheet figure.
pub const PANDA_REACH: f64 = 0.855;

/// An axis-aligned rectangle in table coordinates (m): min x, min y, max x, max y.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rect2 {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect2 {
    fn around(center: [f64; 3], half: [f64; 3]) -> Rect2 {
        Rect2 {
            x0: center[0] - half[0],
            y0: center[1] - half[1],
            x1: center[0] + half[0],
            y1: center[1] + half[1],
        }
    }
}

/// A named thing on the table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Placed {
    pub name: String,
    pub rect: Rect2,
}

/// An articulated part (door, drawer, knob, button): its moving panel at joint value 0 and the
/// joint that moves it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FixtureView {
    pub name: String,
    /// Revolute (rotates `value` rad about `axis` through `origin`) or prismatic (moves `value`
    /// m along `axis`).
    pub revolute: bool,
    pub origin: [f64; 3],
    pub axis: [f64; 3],
    /// The panel box at value 0: centre relative to `origin`, half extents.
    pub panel_center: [f64; 3],
    pub panel_half: [f64; 3],
    /// The current joint value.
    pub value: f64,
    /// The value the skills open it to (for the "open" reading of the panel).
    pub open_value: f64,
}

impl FixtureView {
    /// The panel's eight corners at the current value (world, m).
    pub fn corners(&self) -> Vec<[f64; 3]> {
        use nalgebra::{Rotation3, Unit, Vector3};
        let o = Vector3::from(self.origin);
        let c = Vector3::from(self.panel_center);
        let h = self.panel_half;
        let axis = Unit::try_new(Vector3::from(self.axis), 1e-9);
        let mut out = Vec::with_capacity(8);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let rel = c + Vector3::new(sx * h[0], sy * h[1], sz * h[2]);
                    let p = match (self.revolute, axis) {
                        (true, Some(a)) => o + Rotation3::from_axis_angle(&a, self.value) * rel,
                        (false, Some(a)) => o + rel + a.into_inner() * self.value,
                        (_, None) => o + rel,
                    };
                    out.push([p.x, p.y, p.z]);
                }
            }
        }
        out
    }
}

/// The scene from above.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TopDown {
    pub scene: String,
    pub table: Rect2,
    /// Fixed furniture (the kitchen's counter, fridge walls, table...).
    pub furniture: Vec<Placed>,
    pub platforms: Vec<Placed>,
    /// Cubes where the run starts.
    pub cubes: Vec<Placed>,
    pub fixtures: Vec<FixtureView>,
    /// The arm's mount `(x, y, yaw)`: the world origin on a tabletop, the mobile base in a
    /// kitchen.
    pub base: [f64; 3],
    pub reach: f64,
}

impl TopDown {
    /// The layout of `world` as it stands.
    pub fn of_world(world: &SimWorld) -> TopDown {
        let s = &world.scene;
        let cubes = s
            .cubes
            .iter()
            .filter_map(|c| {
                let pose = world.cube_pose(&c.name)?;
                let t = pose.translation.vector;
                let h = c.size / 2.0;
                Some(Placed { name: c.name.clone(), rect: Rect2::around([t.x, t.y, t.z], [h; 3]) })
            })
            .collect();
        let kitchen = s.kitchen.as_ref();
        let furniture = kitchen
            .map(|k| {
                k.furniture
                    .iter()
                    .map(|f| Placed {
                        name: f.name.clone(),
                        rect: Rect2::around(f.center, f.half_extents),
                    })
                    .collect()
            })
            .unwrap_or_default();
        let fixtures = kitchen
            .map(|k| {
                k.fixtures
                    .iter()
                    .map(|f| FixtureView {
                        name: f.name.clone(),
                        revolute: f.joint == crate::sim::kitchen::JointKind::Revolute,
                        origin: f.origin,
                        axis: f.axis,
                        panel_center: f.panel_center,
                        panel_half: f.panel_half,
                        value: world.fixture_value(&f.name).unwrap_or(0.0),
                        open_value: f.open_value,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let base = world.kitchen.as_ref().map(|k| k.base).unwrap_or([0.0; 3]);
        TopDown {
            scene: s.name.clone(),
            table: Rect2::around(s.table.center, s.table.half_extents),
            furniture,
            fixtures,
            platforms: s
                .platforms
                .iter()
                .map(|p| Placed {
                    name: p.name.clone(),
                    rect: Rect2::around(p.center, p.half_extents),
                })
                .collect(),
            cubes,
            base,
            reach: PANDA_REACH,
        }
    }

    /// Follows the run: the base pose and the fixture values now.
    pub fn update(&mut self, base: [f64; 3], values: &[(String, f64)]) {
        self.base = base;
        for (name, v) in values {
            if let Some(f) = self.fixtures.iter_mut().find(|f| &f.name == name) {
                f.value = *v;
            }
        }
    }

    /// The bounds the canvas shows: the table, the furniture and the reach circle, with a
    /// margin.
    pub fn bounds(&self) -> Rect2 {
        let m = 0.05;
        let mut b = Rect2 {
            x0: self.table.x0.min(self.base[0] - self.reach),
            y0: self.table.y0.min(self.base[1] - self.reach),
            x1: self.table.x1.max(self.base[0] + self.reach),
            y1: self.table.y1.max(self.base[1] + self.reach),
        };
        for f in &self.furniture {
            b.x0 = b.x0.min(f.rect.x0);
            b.y0 = b.y0.min(f.rect.y0);
            b.x1 = b.x1.max(f.rect.x1);
            b.y1 = b.y1.max(f.rect.y1);
        }
        Rect2 { x0: b.x0 - m, y0: b.y0 - m, x1: b.x1 + m, y1: b.y1 + m }
    }
}

/// Where the arm's links are, seen from above: the mount at `base` `(x, y, yaw)`, each joint
/// frame's origin in turn, and the tool centre point last (x, y in m). `None` without the seven
/// arm joints.
pub fn arm_outline(joints: &[f64], base: [f64; 3]) -> Option<Vec<[f64; 2]>> {
    let q: [f64; crate::sim::kinematics::ARM_DOF] = joints.get(..7)?.try_into().ok()?;
    let (s, c) = base[2].sin_cos();
    let place = |x: f64, y: f64| [base[0] + c * x - s * y, base[1] + s * x + c * y];
    let mut pts = vec![place(0.0, 0.0)];
    for f in crate::sim::kinematics::link_frames(&q) {
        let t = f.translation.vector;
        pts.push(place(t.x, t.y));
    }
    let tcp = crate::sim::kinematics::tcp_pose(&q).translation.vector;
    pts.push(place(tcp.x, tcp.y));
    Some(pts)
}
