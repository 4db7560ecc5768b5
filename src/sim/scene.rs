//! A scene as data: the table, platforms and cubes, where the robot starts, and which PDDL
//! predicates perception produces. Read from TOML (`assets/scenes/*.toml`); the bundled
//! cube tabletop is compiled in, so the binary runs from any directory.

use super::appearance::Appearance;
use super::camera::{default_cameras, CameraSpec};
use super::SimError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The bundled cube tabletop scene (TOML text).
pub const CUBE_TABLETOP_TOML: &str = include_str!("../../assets/scenes/cube-tabletop.toml");
/// The bundled Panda URDF (primitive shapes only).
pub const PANDA_URDF: &str = include_str!("../../assets/panda/panda.urdf");

/// A fixed box: the table top.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BoxSpec {
    pub center: [f64; 3],
    pub half_extents: [f64; 3],
}

/// A platform a cube can stand on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlatformSpec {
    pub name: String,
    pub center: [f64; 3],
    pub half_extents: [f64; 3],
    /// Standing places `(x, y)` on the platform.
    pub slots: Vec<[f64; 2]>,
}

impl PlatformSpec {
    /// Height of the top surface.
    pub fn top(&self) -> f64 {
        self.center[2] + self.half_extents[2]
    }
}

/// A cube with named sides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CubeSpec {
    pub name: String,
    /// Edge length (m).
    pub size: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Platform it starts on.
    pub platform: String,
    /// Slot index on that platform.
    pub slot: usize,
    /// The side that carries the black dot, if this cube has one.
    #[serde(default)]
    pub black_dot: Option<String>,
    /// Face normal in the cube frame (`+x`, `-x`, `+y`, `-y`, `+z`, `-z`) → side name.
    pub sides: BTreeMap<String, String>,
}

impl CubeSpec {
    /// The local outward normal of the face carrying `side`.
    pub fn face_normal(&self, side: &str) -> Option<[f64; 3]> {
        self.sides.iter().find(|(_, s)| s.as_str() == side).and_then(|(k, _)| face_key_normal(k))
    }
}

/// `+x` → (1,0,0) and so on.
pub fn face_key_normal(key: &str) -> Option<[f64; 3]> {
    Some(match key {
        "+x" => [1.0, 0.0, 0.0],
        "-x" => [-1.0, 0.0, 0.0],
        "+y" => [0.0, 1.0, 0.0],
        "-y" => [0.0, -1.0, 0.0],
        "+z" => [0.0, 0.0, 1.0],
        "-z" => [0.0, 0.0, -1.0],
        _ => return None,
    })
}

/// Which predicates perception emits, and its tolerances.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PerceptionSpec {
    /// `(on-platform ?cube ?platform)`.
    pub on_platform: String,
    /// `(holding ?cube)`.
    pub holding: String,
    /// `(cube-side-up ?cube ?side)`.
    pub side_up: String,
    /// `(hand-empty)`, or empty if the domain has none.
    #[serde(default)]
    pub hand_empty: String,
    /// `(dot-on ?cube ?side)`, or empty: where the black dot is. The monitor knows it once
    /// the camera has looked at the cube (`inspect`); the pixel reader emits it for a dot it
    /// sees (an unseen dot is not evidence of its absence). `black_dot` is read as a synonym.
    #[serde(default, alias = "black_dot")]
    pub dot_on: String,
    /// Horizontal slack beyond a platform's edge (m).
    pub position_tolerance: f64,
    /// Vertical slack of "standing on the top surface" (m).
    pub height_tolerance: f64,
    /// Largest tilt of a face normal from +z that still counts as "up" (degrees).
    pub angle_tolerance_deg: f64,
}

impl PerceptionSpec {
    /// The predicate names this scene can perceive.
    pub fn predicates(&self) -> Vec<&str> {
        [&self.on_platform, &self.holding, &self.side_up, &self.hand_empty, &self.dot_on]
            .into_iter()
            .filter(|s| !s.is_empty())
            .map(|s| s.as_str())
            .collect()
    }
}

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub name: String,
    /// URDF path relative to the assets folder (informational for the bundled scene).
    pub urdf: String,
    /// Arm start configuration (rad).
    pub start: [f64; 7],
    /// Finger start position (m, each).
    pub finger_start: f64,
    #[serde(default)]
    pub table: BoxSpec,
    #[serde(default)]
    pub platforms: Vec<PlatformSpec>,
    #[serde(default)]
    pub cubes: Vec<CubeSpec>,
    #[serde(default)]
    pub perception: PerceptionSpec,
    /// Cameras (`[[cameras]]`); a scene without any gets [`default_cameras`].
    #[serde(default)]
    pub cameras: Vec<CameraSpec>,
    /// Colours the renderer paints and the pixel reader segments by.
    #[serde(default)]
    pub appearance: Appearance,
    /// The articulated kitchen: mobile base, furniture, fixtures, items (absent for tabletops).
    #[serde(default)]
    pub kitchen: Option<super::kitchen::KitchenSpec>,
    /// Fixture start values (rad or m) other than 0, set by `--randomize`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub fixture_start: BTreeMap<String, f64>,
    /// Item start yaws (rad), set by `--randomize`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub item_yaw: BTreeMap<String, f64>,
}

impl Scene {
    /// Parses and checks a scene from TOML text.
    pub fn from_toml(text: &str) -> Result<Scene, SimError> {
        let scene: Scene = toml::from_str(text)
            .map_err(|e| SimError::Data { what: "scene".into(), message: e.to_string() })?;
        scene.check()?;
        Ok(scene)
    }

    /// Reads a scene file.
    pub fn from_file(path: &Path) -> Result<Scene, SimError> {
        let text = std::fs::read_to_string(path)
            .map_err(|reason| SimError::Io { path: path.to_path_buf(), reason })?;
        Scene::from_toml(&text)
    }

    /// The bundled cube tabletop.
    pub fn cube_tabletop() -> Result<Scene, SimError> {
        Scene::from_toml(CUBE_TABLETOP_TOML)
    }

    /// A platform by name.
    pub fn platform(&self, name: &str) -> Option<&PlatformSpec> {
        self.platforms.iter().find(|p| p.name == name)
    }

    /// The scene's cameras, or the default overview and hand cameras when it names none.
    pub fn cameras(&self) -> Vec<CameraSpec> {
        if self.cameras.is_empty() {
            default_cameras()
        } else {
            self.cameras.clone()
        }
    }

    /// A camera by name.
    pub fn camera(&self, name: &str) -> Option<CameraSpec> {
        self.cameras().into_iter().find(|c| c.name == name)
    }

    /// A cube by name.
    pub fn cube(&self, name: &str) -> Option<&CubeSpec> {
        self.cubes.iter().find(|c| c.name == name)
    }

    fn check(&self) -> Result<(), SimError> {
        let bad =
            |message: String| SimError::Data { what: format!("scene {}", self.name), message };
        for cam in &self.cameras {
            cam.check()?;
        }
        if let Some(k) = &self.kitchen {
            k.check().map_err(bad)?;
        }
        for c in &self.cubes {
            let Some(p) = self.platform(&c.platform) else {
                return Err(bad(format!(
                    "cube {} stands on unknown platform {}",
                    c.name, c.platform
                )));
            };
            if c.slot >= p.slots.len() {
                return Err(bad(format!(
                    "cube {} uses slot {} of {}, which has {}",
                    c.name,
                    c.slot,
                    p.name,
                    p.slots.len()
                )));
            }
            if !(c.size > 0.0 && c.mass > 0.0) {
                return Err(bad(format!("cube {} needs a positive size and mass", c.name)));
            }
            for key in c.sides.keys() {
                if face_key_normal(key).is_none() {
                    return Err(bad(format!(
                        "cube {}: face {key:?} is not one of +x -x +y -y +z -z",
                        c.name
                    )));
                }
            }
            if let Some(dot) = &c.black_dot {
                if c.face_normal(dot).is_none() {
                    return Err(bad(format!("cube {}: black dot on unnamed side {dot}", c.name)));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_scene_parses_and_names_its_objects() {
        let scene = match Scene::cube_tabletop() {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(scene.platforms.len(), 2);
        assert_eq!(scene.cubes.len(), 2);
        assert_eq!(
            scene.cube("cube-a").and_then(|c| c.face_normal("side-green")),
            Some([0.0, 1.0, 0.0])
        );
        assert!(scene.perception.predicates().contains(&"on-platform"));
    }

    #[test]
    fn rejects_a_cube_on_a_missing_platform() {
        let text =
            CUBE_TABLETOP_TOML.replacen("platform = \"platform-a\"", "platform = \"shelf\"", 1);
        assert!(matches!(Scene::from_toml(&text), Err(SimError::Data { .. })));
    }
}
