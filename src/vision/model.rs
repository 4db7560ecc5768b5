//! What the pixel reader may know of a scene: names, sizes, colours and the perception
//! mapping, copied out of the scene data. Positions, poses and where the dot is are left out.

use super::VisionError;
use crate::sim::appearance::Rgb;
use crate::sim::binding::Binding;
use crate::sim::kitchen::{FixtureSpec, StationSpec, SurfaceSpec, VolumeSpec};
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
    /// A kitchen's static map and its binding's rules (kitchen scenes read through a binding).
    pub kitchen: Option<KitchenModel>,
}

/// An item as the reader knows it: size and colours, never where it is.
#[derive(Clone, Debug)]
pub struct ItemModel {
    pub name: String,
    pub radius: f64,
    pub height: f64,
    pub colour: Rgb,
    /// The cap's colour, for a capped bottle (`ITEM-cap` in `[appearance.objects]`).
    pub cap: Option<Rgb>,
}

/// What the reader knows of a kitchen: the static map (fixture geometry with hinges and
/// slides, surfaces, volumes, stations: furniture a robot's map holds, like the intrinsics
/// of its cameras), the items' sizes, the colours, and the binding's rules. No fixture
/// value, no item position.
#[derive(Clone, Debug)]
pub struct KitchenModel {
    /// Fixtures with a colour (the rest cannot be told in an image).
    pub fixtures: Vec<(FixtureSpec, Rgb)>,
    pub items: Vec<ItemModel>,
    pub surfaces: Vec<SurfaceSpec>,
    pub volumes: Vec<VolumeSpec>,
    pub stations: Vec<StationSpec>,
    pub binding: Binding,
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
            kitchen: None,
        })
    }

    /// The reader's knowledge of a kitchen scene read through `binding`: every bound item
    /// needs a colour.
    pub fn for_binding(scene: &Scene, binding: &Binding) -> Result<SceneModel, VisionError> {
        let mut m = SceneModel::from_scene(scene)?;
        let Some(k) = &scene.kitchen else { return Ok(m) };
        let app = &scene.appearance;
        let mut items = Vec::new();
        for it in &k.items {
            let Some(colour) = app.objects.get(&it.name).copied() else {
                if binding.items.values().any(|i| i == &it.name) {
                    return Err(VisionError::Scene {
                        scene: scene.name.clone(),
                        message: format!("[appearance.objects] has no colour for {}", it.name),
                    });
                }
                continue;
            };
            items.push(ItemModel {
                name: it.name.clone(),
                radius: it.radius,
                height: it.height,
                colour,
                cap: if it.cap {
                    app.objects.get(&format!("{}-cap", it.name)).copied()
                } else {
                    None
                },
            });
        }
        let fixtures = k
            .fixtures
            .iter()
            .filter_map(|f| app.objects.get(&f.name).map(|c| (f.clone(), *c)))
            .collect();
        m.kitchen = Some(KitchenModel {
            fixtures,
            items,
            surfaces: k.surfaces.clone(),
            volumes: k.volumes.clone(),
            stations: k.stations.clone(),
            binding: binding.clone(),
        });
        Ok(m)
    }
}
