//! The scene seen from above, as the sim panel's canvas draws it: the table, the platforms, the
//! cubes where the run starts, the robot's base and the reach of its arm. Read from the sim
//! world by the runtime when a run starts; the joints drawn on top arrive with each sample.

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

/// The scene from above.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TopDown {
    pub scene: String,
    pub table: Rect2,
    pub platforms: Vec<Placed>,
    /// Cubes where the run starts.
    pub cubes: Vec<Placed>,
    /// The arm's base (the world origin) and its reach.
    pub base: [f64; 2],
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
        TopDown {
            scene: s.name.clone(),
            table: Rect2::around(s.table.center, s.table.half_extents),
            platforms: s
                .platforms
                .iter()
                .map(|p| Placed {
                    name: p.name.clone(),
                    rect: Rect2::around(p.center, p.half_extents),
                })
                .collect(),
            cubes,
            base: [0.0, 0.0],
            reach: PANDA_REACH,
        }
    }

    /// The bounds the canvas shows: the table and the reach circle, with a margin.
    pub fn bounds(&self) -> Rect2 {
        let m = 0.05;
        Rect2 {
            x0: self.table.x0.min(self.base[0] - self.reach) - m,
            y0: self.table.y0.min(self.base[1] - self.reach) - m,
            x1: self.table.x1.max(self.base[0] + self.reach) + m,
            y1: self.table.y1.max(self.base[1] + self.reach) + m,
        }
    }
}

/// Where the arm's links are, seen from above: the base, each joint frame's origin in turn, and
/// the tool centre point last (x, y in m). `None` without the seven arm joints.
pub fn arm_outline(joints: &[f64]) -> Option<Vec<[f64; 2]>> {
    let q: [f64; crate::sim::kinematics::ARM_DOF] = joints.get(..7)?.try_into().ok()?;
    let mut pts = vec![[0.0, 0.0]];
    for f in crate::sim::kinematics::link_frames(&q) {
        let t = f.translation.vector;
        pts.push([t.x, t.y]);
    }
    let tcp = crate::sim::kinematics::tcp_pose(&q).translation.vector;
    pts.push([tcp.x, tcp.y]);
    Some(pts)
}
