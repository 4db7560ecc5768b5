//! How a scene looks: the colours the renderer paints and the pixel reader segments by.
//!
//! Colours are sRGB triples. Objects (platforms, cube bodies, fixtures) are looked up by name
//! in `objects`; cube faces that carry a named side show that side's colour (`sides`) as a
//! square inside a border of the cube's own colour, so the cube can be told apart whichever
//! side is up; the black dot is a disc in the middle of its face.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub type Rgb = [u8; 3];

/// Fraction of a face's half-width covered by the side-colour square.
pub const SIDE_SQUARE: f64 = 0.6;
/// Radius of the black dot as a fraction of a face's half-width.
pub const DOT_RADIUS: f64 = 0.22;

/// The scene's colours (`[appearance]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Appearance {
    pub table: Rgb,
    pub robot: Rgb,
    pub dot: Rgb,
    /// Where the camera sees nothing.
    pub background: Rgb,
    /// Anything not named below.
    pub other: Rgb,
    /// Object name → colour (platforms, cube bodies, fixtures).
    pub objects: BTreeMap<String, Rgb>,
    /// Side name → colour.
    pub sides: BTreeMap<String, Rgb>,
}

impl Default for Appearance {
    fn default() -> Self {
        Appearance {
            table: [128, 128, 128],
            robot: [232, 232, 232],
            dot: [12, 12, 12],
            background: [48, 52, 60],
            other: [160, 160, 160],
            objects: BTreeMap::new(),
            sides: BTreeMap::new(),
        }
    }
}

impl Appearance {
    /// The colour of a named object, or `other`.
    pub fn object(&self, name: &str) -> Rgb {
        self.objects.get(name).copied().unwrap_or(self.other)
    }
}

/// Marks a collider's `user_data` as carrying a colour (bit 127 set, colour in the low 24 bits),
/// for scene parts the renderer cannot name otherwise (fixtures, props).
pub fn colour_tag(rgb: Rgb) -> u128 {
    (1u128 << 127) | ((rgb[0] as u128) << 16) | ((rgb[1] as u128) << 8) | rgb[2] as u128
}

/// The colour a `user_data` carries, if it was made by [`colour_tag`].
pub fn tagged_colour(user_data: u128) -> Option<Rgb> {
    (user_data >> 127 == 1).then_some([
        (user_data >> 16) as u8,
        (user_data >> 8) as u8,
        user_data as u8,
    ])
}
