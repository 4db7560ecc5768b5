//! The kitchen from pixels: fixture angles, items and the binding's facts read off rendered
//! RGB-D images, checked against the physics truth for the camera on fixed seeds.

#[path = "support/run_cogent.rs"]
mod run_cogent;
use cogent::sim::randomize::perception_scene;
use cogent::sim::shoot::{capture_bound, shoot, Shot};
use cogent::sim::{state_guard, Binding, SimWorld};
use cogent::vision::{self, add_noise, CameraNoise, SceneModel};
use run_cogent::cogent;
use std::collections::BTreeSet;

fn binding(domain: &str) -> Binding {
    Binding::for_domain(domain)
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("no binding for {domain}"))
}

fn read(b: &Binding, shot: &Shot, noise: Option<u64>) -> vision::Perceived {
    let scene = b.scene().unwrap_or_else(|e| panic!("{e}"));
    let model = SceneModel::for_binding(&scene, b).unwrap_or_else(|e| panic!("{e}"));
    let frame = match noise {
        Some(seed) => add_noise(&shot.frame, &CameraNoise::default(), seed),
        None => shot.frame.clone(),
    };
    let _poison = state_guard::poison();
    vision::perceive_with_odometry(&frame, &shot.view, &model, shot.odometry)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn set(v: &[String]) -> BTreeSet<String> {
    v.iter().cloned().collect()
}

#[test]
fn the_bundled_beer_kitchen_is_read_from_pixels() {
    let b = binding("beer");
    let scene = b.scene().unwrap_or_else(|e| panic!("{e}"));
    let (_w, shot) = capture_bound(&b, &scene, None, "overview").unwrap_or_else(|e| panic!("{e}"));
    if let Ok(dir) = std::env::var("COGENT_VISION_DUMP") {
        let _ = shot.frame.rgb.save(format!("{dir}/kitchen-overview.png"));
    }
    let p = read(&b, &shot, None);
    assert_eq!(set(&p.facts), set(&shot.truth), "{p:#?}");
    // The fridge is closed: the bottle inside is hidden, unknown, not absent.
    assert!(p.facts.contains(&"(fridge-closed)".to_string()), "{p:#?}");
    assert!(shot.hidden.contains(&"(in-fridge beer-bottle)".to_string()), "{:?}", shot.hidden);
    assert!(!p.knows("(in-fridge beer-bottle)"));
    assert!(p.knows("(fridge-open)"));
    let door = p
        .kitchen
        .as_ref()
        .and_then(|k| k.fixtures.iter().find(|f| f.name == "fridge-door"))
        .unwrap_or_else(|| panic!("the fridge door was not measured: {p:#?}"));
    assert!(door.value.abs() < 0.03, "closed door read at {} rad", door.value);
}

#[test]
fn kitchen_perception_matches_the_physics_truth_on_fixed_seeds() {
    let b = binding("beer");
    let scene = b.scene().unwrap_or_else(|e| panic!("{e}"));
    for seed in [3u64, 5, 8, 13] {
        let (world, shot) =
            capture_bound(&b, &scene, Some(seed), "overview").unwrap_or_else(|e| panic!("{e}"));
        let p = read(&b, &shot, None);
        assert_eq!(set(&p.facts), set(&shot.truth), "seed {seed}: {p:#?}");
        // The door's angle is measured, not guessed: within 0.03 rad of the joint's.
        let truth = world.fixture_value("fridge-door").unwrap_or(f64::NAN);
        if let Some(seen) =
            p.kitchen.as_ref().and_then(|k| k.fixtures.iter().find(|f| f.name == "fridge-door"))
        {
            assert!((seen.value - truth).abs() < 0.03, "seed {seed}: {} vs {truth}", seen.value);
        }
        let p = read(&b, &shot, Some(seed));
        assert_eq!(set(&p.facts), set(&shot.truth), "seed {seed} with noise: {p:#?}");
    }
}

#[test]
fn an_open_fridge_shows_the_bottle_inside() {
    let b = binding("beer");
    let mut scene = b.scene().unwrap_or_else(|e| panic!("{e}"));
    scene.fixture_start.insert("fridge-door".into(), 1.7);
    let mut w = SimWorld::new(scene).unwrap_or_else(|e| panic!("{e}"));
    w.binding = Some(b.clone());
    let shot = shoot(&w, "overview").unwrap_or_else(|e| panic!("{e}"));
    let p = read(&b, &shot, None);
    for f in ["(fridge-open)", "(in-fridge beer-bottle)"] {
        assert!(shot.truth.contains(&f.to_string()), "{f} is not in the truth {:?}", shot.truth);
        assert!(p.facts.contains(&f.to_string()), "{f} was not seen: {p:#?}");
    }
    assert_eq!(set(&p.facts), set(&shot.truth), "{p:#?}");
}

#[test]
fn every_bound_kitchen_domain_reads_its_facts_on_a_seed() {
    for b in Binding::bundled().unwrap_or_else(|e| panic!("{e}")) {
        let scene = b.scene().unwrap_or_else(|e| panic!("{e}"));
        if scene.kitchen.is_none() {
            continue;
        }
        let s = perception_scene(&scene, &b, 21);
        let (_w, shot) = capture_bound(&b, &s, None, "overview").unwrap_or_else(|e| panic!("{e}"));
        let p = read(&b, &shot, None);
        let (got, want) = (set(&p.facts), set(&shot.truth));
        let wrong = got.symmetric_difference(&want).count();
        assert!(wrong <= 1, "{}: seen {got:?}, truth {want:?}", b.domain);
    }
}

const BEER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/beer/domain.pddl");
const BEER_PROBLEM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/beer/problem.pddl");

fn stage<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["stages"]
        .as_array()
        .and_then(|a| a.iter().find(|s| s["stage"] == name))
        .unwrap_or_else(|| panic!("no stage {name}: {report}"))
}

fn strings(v: &serde_json::Value) -> BTreeSet<String> {
    v.as_array()
        .map(|a| a.iter().filter_map(|s| s.as_str().map(String::from)).collect())
        .unwrap_or_default()
}

#[test]
fn cli_perceive_reads_the_beer_kitchen_and_keeps_the_hidden_bottle_as_assumed() {
    let (code, out, err) = cogent(&["perceive", BEER, BEER_PROBLEM, "--json"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["facts"], v["truth"], "{out}");
    let facts = strings(&v["facts"]);
    for f in ["(fridge-closed)", "(at robot table)", "(item-at bottle-opener table)"] {
        assert!(facts.contains(f), "{f} not seen: {out}");
    }
    // Inside the closed fridge: hidden from the camera, kept from the problem as assumed.
    assert!(strings(&v["hidden"]).contains("(in-fridge beer-bottle)"), "{out}");
    assert_eq!(strings(&v["assumed"]), ["(in-fridge beer-bottle)".to_string()].into(), "{out}");
    assert!(!facts.contains("(in-fridge beer-bottle)"), "{out}");
}

/// A fridge whose opening skill stops at 0.4 rad (below the binding's 0.5 for open): the
/// monitor finds `(fridge-open)` missing after `open-fridge`, and the next perception is a new
/// render of the changed scene, read from its pixels.
#[test]
fn run_scene_re_perceives_from_a_fresh_image_after_a_mismatch() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/kitchen.toml"))
            .unwrap_or_else(|e| panic!("{e}"));
    let weak = text.replacen("open_value = 1.75", "open_value = 0.4", 1);
    assert_ne!(weak, text);
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let scene = dir.path().join("kitchen.toml");
    std::fs::write(&scene, weak).unwrap_or_else(|e| panic!("{e}"));
    let scene_s = scene.display().to_string();
    let (code, out, err) = cogent(&[
        "run-scene",
        BEER,
        "--scene",
        &scene_s,
        "--goal",
        "open the beer bottle and put it on the table",
        "--no-cache",
        "--max-replans",
        "1",
        "--json",
    ]);
    let r: serde_json::Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    assert_ne!(code, 0, "the weak door cannot reach the goal: {r}");
    let first = stage(&r, "perceive");
    assert_eq!(first["reader"], "pixels");
    assert!(strings(&first["facts"]).contains("(fridge-closed)"), "{first}");
    assert!(strings(&first["assumed"]).contains("(in-fridge beer-bottle)"), "{first}");
    let exec = stage(&r, "execute");
    assert_eq!(exec["outcome"], "mismatch", "{exec}");
    assert!(exec["failure"].to_string().contains("fridge-open"), "{exec}");
    let again = stage(&r, "re-perceive");
    assert_eq!(again["outcome"], "ok", "{again}");
    // A second render, of a scene that has changed since the first.
    assert_eq!((first["render"].as_u64(), again["render"].as_u64()), (Some(1), Some(2)), "{r}");
    assert_ne!(again["frame"], first["frame"], "{r}");
    assert!(again["render_ms"].as_f64().is_some_and(|ms| ms > 0.0), "{again}");
    // What the new image shows: the robot at the fridge, the door neither closed nor open.
    let seen = strings(&again["facts"]);
    assert!(seen.contains("(at robot fridge)"), "{again}");
    assert!(!seen.contains("(fridge-closed)") && !seen.contains("(fridge-open)"), "{again}");
}
