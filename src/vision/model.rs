//! What the pixel reader may know of a scene: names, sizes, colours and the perception
//! mapping, copied out of the scene data. Positions, poses and where the dot is are left out.

use super::VisionError;
use crate::sim::appearance::Rgb;
use crate::sim::scene::{PerceptionSpec, Scene};
use std::collections::BTreeMap;

/// A cube as the reader knows it: name, edge, colour and side names with their colours.
#[derive(Clone, Debug)]
pub struct CubeModel {
    pub name: String,
    pub size: f64,
    pub colour: Rgb,
    /// Side name → colour, for the sides this cube has.
    pub sides: BTreeMap<String, Rgb>,
}

/// The reader's knowledge of a scene.
#[derive(Clone, Debug)]
pub struct SceneModel {
    pub scene: String,
    pub platforms: Vec<(String, Rgb)>,
    pub cubes: Vec<CubeModel>,
    pub table: Rgb,
    pub robot: Rgb,
    pub dot: Rgb,
    pub perception: PerceptionSpec,
}

impl SceneModel {
    /// Copies the reader's part out of `scene`; every platform and cube needs a colour.
    pub fn from_scene(scene: &Scene) -> Result<SceneModel, VisionError> {
        let app = &scene.appearance;
        let need = |name: &str| {
            app.objects.get(name).copied().ok_or_else(|| VisionError::Scene {
                scene: scene.name.clone(),
                message: format!("[appearance.objects] has no colour for {name}"),
            })
        };
        let mut platforms = Vec::new();
        for p in &scene.platforms {
            platforms.push((p.name.clone(), need(&p.name)?));
        }
        let mut cubes = Vec::new();
        for c in &scene.cubes {
            let mut sides = BTreeMap::new();
            for side in c.sides.values() {
                let colour = app.sides.get(side).copied().ok_or_else(|| VisionError::Scene {
                    scene: scene.name.clone(),
                    message: format!("[appearance.sides] has no colour for {side}"),
                })?;
                sides.insert(side.clone(), colour);
            }
            cubes.push(CubeModel {
                name: c.name.clone(),
                size: c.size,
                colour: need(&c.name)?,
                sides,
            });
        }
        Ok(SceneModel {
            scene: scene.name.clone(),
            platforms,
            cubes,
            table: app.table,
            robot: app.robot,
            dot: app.dot,
            perception: scene.perception.clone(),
        })
    }
}
