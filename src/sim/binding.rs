//! Scene bindings: which scene and skill table execute a domain, as data
//! (`assets/scenes/*.binding.toml`, compiled in). A domain without a binding is refused by
//! name (`cogent sim` exits 13); it never runs in another domain's scene.

use super::scene::Scene;
use super::skills::SkillTable;
use super::SimError;
use serde::{Deserialize, Serialize};

/// The bundled binding files (name, text).
const BINDINGS: &[(&str, &str)] = &[
    (
        "cube-black-dot.binding.toml",
        include_str!("../../assets/scenes/cube-black-dot.binding.toml"),
    ),
    ("cube-tabletop.binding.toml", include_str!("../../assets/scenes/cube-tabletop.binding.toml")),
];

/// The bundled scene files (name, text).
const SCENES: &[(&str, &str)] = &[("cube-tabletop.toml", super::scene::CUBE_TABLETOP_TOML)];

/// The bundled skill tables (name, text).
const SKILLS: &[(&str, &str)] = &[("cube-black-dot.skills.toml", super::skills::CUBE_SKILLS_TOML)];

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

    /// The bound scene.
    pub fn scene(&self) -> Result<Scene, SimError> {
        Scene::from_toml(lookup(SCENES, &self.scene, "scene")?)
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
