//! Scene bindings: which scene and skill table execute a domain, as data
//! (`assets/scenes/*.binding.toml`, compiled in). A domain without a binding is refused by
//! name (`cogent sim` exits 13); it never runs in another domain's scene.

use super::scene::Scene;
use super::skills::SkillTable;
use super::SimError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The bundled binding files (name, text).
const BINDINGS: &[(&str, &str)] = &[
    (
        "cube-black-dot.binding.toml",
        include_str!("../../assets/scenes/cube-black-dot.binding.toml"),
    ),
    ("cube-tabletop.binding.toml", include_str!("../../assets/scenes/cube-tabletop.binding.toml")),
    ("beer.binding.toml", include_str!("../../assets/scenes/beer.binding.toml")),
    (
        "glass-of-water.binding.toml",
        include_str!("../../assets/scenes/glass-of-water.binding.toml"),
    ),
    ("kitchen.binding.toml", include_str!("../../assets/scenes/kitchen.binding.toml")),
    ("microwave.binding.toml", include_str!("../../assets/scenes/microwave.binding.toml")),
    ("tidy-table.binding.toml", include_str!("../../assets/scenes/tidy-table.binding.toml")),
];

/// The bundled scene files (name, text).
const SCENES: &[(&str, &str)] = &[
    ("cube-tabletop.toml", super::scene::CUBE_TABLETOP_TOML),
    ("kitchen.toml", include_str!("../../assets/scenes/kitchen.toml")),
];

/// The bundled skill tables (name, text).
const SKILLS: &[(&str, &str)] = &[
    ("cube-black-dot.skills.toml", super::skills::CUBE_SKILLS_TOML),
    ("household.skills.toml", include_str!("../../assets/scenes/household.skills.toml")),
];

/// One domain's binding.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Binding {
    /// The PDDL domain name it binds.
    pub domain: String,
    /// Scene file name (bundled).
    pub scene: String,
    /// Skill table file name (bundled).
    pub skills: String,
    /// The domain's robot object (kitchen scenes).
    #[serde(default)]
    pub robot: Option<String>,
    /// The station the base starts at (where the domain's problems put the robot); the
    /// scene's own start when absent.
    #[serde(default)]
    pub base: Option<String>,
    /// Domain locations → scene stations (where the base stands; a location may have
    /// several work poses, the first is where `move` drives).
    #[serde(default)]
    pub stations: BTreeMap<String, Vec<String>>,
    /// Start positions (bottom centre) of scene items for this domain's problem.
    #[serde(default)]
    pub start: BTreeMap<String, [f64; 3]>,
    /// Domain locations → scene surfaces (where items stand).
    #[serde(default)]
    pub surfaces: BTreeMap<String, String>,
    /// Domain items → scene items.
    #[serde(default)]
    pub items: BTreeMap<String, String>,
    /// Domain objects → their scene parts by role (`door`, `knob`, `lever`, `button`,
    /// `volume`, `appliance`, `tap`).
    #[serde(default)]
    pub parts: BTreeMap<String, BTreeMap<String, String>>,
    /// How each perceivable predicate is read off the scene.
    #[serde(default)]
    pub facts: Vec<FactRule>,
}

/// What a perception rule reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RuleKind {
    /// `(P robot station)`: the base stands at the station (within 5 cm and 0.1 rad).
    BaseAt,
    /// `(P robot item)`: the item is in the fingers or on the tool mount.
    Holding,
    /// `(P robot)`: nothing is in the fingers.
    HandEmpty,
    /// `(P item location)`: the item stands on the location's surface, not held.
    OnSurface,
    /// `(P item object)` over objects with a `volume` part, or `(P item)` with `volume`:
    /// the item's centre is inside the volume.
    Inside,
    /// `(P object)` over objects with `part`, or `(P)` with `fixture`: the joint value is above
    /// `threshold`.
    Above,
    /// The same, below `threshold`.
    Below,
    /// `(P object)` over objects with an `appliance` part: its cycle runs.
    Running,
    /// `(P item)`: the item has been heated at least `threshold` seconds.
    Heated,
    /// `(P item)`: the vessel holds at least `threshold` of its capacity.
    Full,
    /// `(P item)`: the bottle's cap is off.
    CapOff,
}

impl RuleKind {
    /// Whether a camera can read this rule's facts: a running cycle, the heat an item took
    /// and the water in a vessel do not show in a colour and depth image.
    pub fn from_pixels(self) -> bool {
        !matches!(self, RuleKind::Running | RuleKind::Heated | RuleKind::Full)
    }
}

/// One perceivable predicate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FactRule {
    pub predicate: String,
    pub rule: RuleKind,
    #[serde(default)]
    pub part: Option<String>,
    #[serde(default)]
    pub fixture: Option<String>,
    #[serde(default)]
    pub volume: Option<String>,
    #[serde(default)]
    pub threshold: f64,
}

fn lookup<'a>(table: &'a [(&str, &str)], name: &str, what: &str) -> Result<&'a str, SimError> {
    table.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).ok_or_else(|| SimError::Data {
        what: "scene binding".into(),
        message: format!("no bundled {what} {name}"),
    })
}

impl Binding {
    /// Every bundled binding, checked.
    pub fn bundled() -> Result<Vec<Binding>, SimError> {
        BINDINGS
            .iter()
            .map(|(name, text)| {
                toml::from_str::<Binding>(text).map_err(|e| SimError::Data {
                    what: format!("scene binding {name}"),
                    message: e.to_string(),
                })
            })
            .collect()
    }

    /// The binding of `domain`, if one is bundled.
    pub fn for_domain(domain: &str) -> Result<Option<Binding>, SimError> {
        Ok(Binding::bundled()?.into_iter().find(|b| b.domain.eq_ignore_ascii_case(domain)))
    }

    /// The names of the domains that have a binding, sorted.
    pub fn domains() -> Result<Vec<String>, SimError> {
        let mut v: Vec<String> = Binding::bundled()?.into_iter().map(|b| b.domain).collect();
        v.sort();
        Ok(v)
    }

    /// The bound scene, with this domain's item start positions.
    pub fn scene(&self) -> Result<Scene, SimError> {
        let mut scene = Scene::from_toml(lookup(SCENES, &self.scene, "scene")?)?;
        if let Some(k) = &mut scene.kitchen {
            if let Some(st) = &self.base {
                k.base.start = k.station(st).map(|s| s.pose).ok_or_else(|| SimError::Data {
                    what: format!("scene binding of {}", self.domain),
                    message: format!("base start at unknown station {st}"),
                })?;
            }
            for (item, at) in &self.start {
                match k.items.iter_mut().find(|i| &i.name == item) {
                    Some(i) => i.position = *at,
                    None => {
                        return Err(SimError::Data {
                            what: format!("scene binding of {}", self.domain),
                            message: format!("start of unknown item {item}"),
                        })
                    }
                }
            }
        }
        Ok(scene)
    }

    /// A world for this binding (`seed`: `--randomize`), perceiving through it.
    pub fn world(&self, seed: Option<u64>) -> Result<super::world::SimWorld, SimError> {
        let scene = self.scene()?;
        let scene = match seed {
            Some(s) => super::randomize::perturb_scene(&scene, s),
            None => scene,
        };
        let mut world = super::world::SimWorld::new(scene)?;
        if world.scene.kitchen.is_some() {
            world.binding = Some(self.clone());
        }
        Ok(world)
    }

    /// The scene part of `object` in `role`.
    pub fn part(&self, object: &str, role: &str) -> Option<&str> {
        self.parts.get(object).and_then(|p| p.get(role)).map(|s| s.as_str())
    }

    /// The predicates it perceives.
    pub fn predicates(&self) -> Vec<&str> {
        self.facts.iter().map(|f| f.predicate.as_str()).collect()
    }

    /// The bound skill table.
    pub fn skills(&self) -> Result<SkillTable, SimError> {
        SkillTable::from_toml(lookup(SKILLS, &self.skills, "skill table")?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bundled_binding_loads_its_scene_and_skills() {
        let all = Binding::bundled().unwrap_or_else(|e| panic!("{e}"));
        assert!(all.len() >= 2);
        for b in &all {
            b.scene().unwrap_or_else(|e| panic!("{}: {e}", b.domain));
            b.skills().unwrap_or_else(|e| panic!("{}: {e}", b.domain));
        }
        assert!(matches!(Binding::for_domain("beer-pong"), Ok(None)));
    }
}
