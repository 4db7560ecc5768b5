//! Colour segmentation: every pixel with a depth return gets the palette entry it matches best
//! once the shading is factored out (the best brightness scale within the renderer's lighting
//! range), or no label when even the best match is far off (edges, blur, noise).

use super::model::SceneModel;
use crate::sim::appearance::Rgb;

/// What a colour means.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Role {
    Table,
    Robot,
    Dot,
    Platform(usize),
    Cube(usize),
    Side(String),
    /// A kitchen fixture, item, item's cap (indices into the `KitchenModel`'s lists).
    Fixture(usize),
    Item(usize),
    Cap(usize),
}

/// Brightness range a surface can show (the renderer's shading 0.78-1.0, with slack).
const SCALE_MIN: f32 = 0.68;
const SCALE_MAX: f32 = 1.1;
/// Largest colour distance (sRGB units) of an accepted match.
const MAX_DISTANCE: f32 = 42.0;

/// The palette of a scene.
pub struct Palette {
    entries: Vec<([f32; 3], f32, Role)>,
}

impl Palette {
    pub fn new(model: &SceneModel) -> Palette {
        let mut entries = Vec::new();
        let mut push = |c: Rgb, role: Role| {
            let c = [c[0] as f32, c[1] as f32, c[2] as f32];
            let n2 = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).max(1.0);
            entries.push((c, n2, role));
        };
        push(model.table, Role::Table);
        push(model.robot, Role::Robot);
        push(model.dot, Role::Dot);
        for (i, (_, c)) in model.platforms.iter().enumerate() {
            push(*c, Role::Platform(i));
        }
        for (i, c) in model.cubes.iter().enumerate() {
            push(c.colour, Role::Cube(i));
        }
        let mut seen: Vec<&String> = Vec::new();
        for c in &model.cubes {
            for (side, colour) in &c.sides {
                if !seen.contains(&side) {
                    seen.push(side);
                    push(*colour, Role::Side(side.clone()));
                }
            }
        }
        if let Some(k) = &model.kitchen {
            for (i, (_, c)) in k.fixtures.iter().enumerate() {
                push(*c, Role::Fixture(i));
            }
            for (i, it) in k.items.iter().enumerate() {
                push(it.colour, Role::Item(i));
                if let Some(c) = it.cap {
                    push(c, Role::Cap(i));
                }
            }
        }
        Palette { entries }
    }

    pub fn role(&self, i: u8) -> Option<&Role> {
        self.entries.get(i as usize).map(|e| &e.2)
    }

    /// The index of the best palette entry for a pixel, if it is close enough.
    pub fn classify(&self, px: [u8; 3]) -> Option<u8> {
        let c = [px[0] as f32, px[1] as f32, px[2] as f32];
        let mut best = (f32::INFINITY, 0usize);
        for (i, (p, n2, _)) in self.entries.iter().enumerate() {
            let s = ((c[0] * p[0] + c[1] * p[1] + c[2] * p[2]) / n2).clamp(SCALE_MIN, SCALE_MAX);
            let d =
                (c[0] - s * p[0]).powi(2) + (c[1] - s * p[1]).powi(2) + (c[2] - s * p[2]).powi(2);
            if d < best.0 {
                best = (d, i);
            }
        }
        (best.0 <= MAX_DISTANCE * MAX_DISTANCE).then_some(best.1 as u8)
    }
}
