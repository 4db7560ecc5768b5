//! Cameras, the rasteriser and the pixel reader, checked against the physics truth.

#[path = "support/run_cogent.rs"]
mod run_cogent;
use cogent::sim::camera::{CameraView, RgbdFrame};
use cogent::sim::randomize::randomize;
use cogent::sim::render::render;
use cogent::sim::{perception, state_guard, Scene, SimWorld};
use cogent::vision::{self, add_noise, CameraNoise, SceneModel};
use run_cogent::cogent;
use std::collections::BTreeSet;

fn world() -> SimWorld {
    let scene = Scene::cube_tabletop().unwrap_or_else(|e| panic!("scene: {e}"));
    SimWorld::new(scene).unwrap_or_else(|e| panic!("world: {e}"))
}

fn shot(world: &SimWorld, camera: &str) -> (RgbdFrame, CameraView) {
    let spec = world.scene.camera(camera).unwrap_or_else(|| panic!("no camera {camera}"));
    render(world, &spec).unwrap_or_else(|e| panic!("render: {e}"))
}

fn truth(world: &SimWorld) -> BTreeSet<String> {
    perception::perceive(world).into_iter().collect()
}

fn seen(world: &SimWorld, noise: Option<u64>) -> (BTreeSet<String>, vision::Perceived) {
    let (frame, view) = shot(world, "overview");
    let frame = match noise {
        Some(seed) => add_noise(&frame, &CameraNoise::default(), seed),
        None => frame,
    };
    let model = SceneModel::from_scene(&world.scene).unwrap_or_else(|e| panic!("{e}"));
    let p = vision::perceive(&frame, &view, &model).unwrap_or_else(|e| panic!("{e}"));
    let facts = p.facts.iter().filter(|f| !f.starts_with("(dot-on ")).cloned().collect();
    (facts, p)
}

#[test]
fn overview_render_has_the_scene_in_it() {
    let w = world();
    let (frame, view) = shot(&w, "overview");
    assert_eq!((frame.width(), frame.height()), (640, 480));
    let hits = frame.depth.iter().filter(|&&d| d > 0.0).count();
    assert!(hits > 640 * 480 / 2, "only {hits} pixels hit something");
    // The optical centre looks at the scene's look_at point on the table top.
    let spec = w.scene.camera("overview").unwrap_or_else(|| panic!("no overview camera"));
    let d = frame.depth_at(320, 240);
    let p = view.pose * view.intrinsics.back_project(319.5, 239.5, d as f64);
    let target = spec.look_at;
    assert!(
        (p.z - target[2]).abs() < 0.005
            && (p.x - target[0]).abs() < 0.01
            && (p.y - target[1]).abs() < 0.01,
        "centre ray hits {p}, expected {target:?}"
    );
    if let Ok(dir) = std::env::var("COGENT_VISION_DUMP") {
        let _ = frame.rgb.save(format!("{dir}/overview.png"));
        let (hand, _) = shot(&w, "hand");
        let _ = hand.rgb.save(format!("{dir}/hand.png"));
    }
}

#[test]
fn pixel_reader_matches_the_physics_truth_on_the_bundled_scene() {
    let w = world();
    let (facts, p) = seen(&w, None);
    assert_eq!(facts, truth(&w), "{p:#?}");
    assert!(p.facts.contains(&"(dot-on cube-a side-yellow)".to_string()), "{p:#?}");
}

#[test]
fn pixel_reader_matches_the_physics_truth_on_fixed_seeds() {
    for seed in [1u64, 2, 3, 4] {
        let mut w = world();
        randomize(&mut w, seed).unwrap_or_else(|e| panic!("{e}"));
        let (facts, p) = seen(&w, None);
        assert_eq!(facts, truth(&w), "seed {seed}: {p:#?}");
        let (facts, p) = seen(&w, Some(seed));
        assert_eq!(facts, truth(&w), "seed {seed} with noise: {p:#?}");
    }
}

#[test]
fn pixel_perception_reads_no_physics_state() {
    let mut w = world();
    randomize(&mut w, 11).unwrap_or_else(|e| panic!("{e}"));
    let want = truth(&w);
    let (frame, view) = shot(&w, "overview");
    let model = SceneModel::from_scene(&w.scene).unwrap_or_else(|e| panic!("{e}"));
    let got = {
        let _poison = state_guard::poison();
        // The tripwire is live: a physics read now panics.
        let tripped =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| w.cube_pose("cube-a")));
        assert!(tripped.is_err(), "the poisoned reader did not trip");
        vision::perceive(&frame, &view, &model).unwrap_or_else(|e| panic!("{e}"))
    };
    let got: BTreeSet<String> =
        got.facts.into_iter().filter(|f| !f.starts_with("(dot-on ")).collect();
    assert_eq!(got, want);
}

const DOMAIN: &str = "domains/cube-black-dot/domain.pddl";
const PROBLEM: &str = "domains/cube-black-dot/problem.pddl";

#[test]
fn cli_perceive_writes_the_image_and_reports_facts_truth_and_difference() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let png = dir.path().join("scene.png");
    let png_s = png.to_string_lossy().to_string();
    let (code, out, err) =
        cogent(&["perceive", DOMAIN, PROBLEM, "--randomize", "7", "--image", &png_s, "--json"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    for field in ["facts", "truth", "missing", "extra"] {
        assert!(v[field].is_array(), "no list {field} in {out}");
    }
    assert_eq!(v["facts"], v["truth"]);
    assert!(v["facts"].as_array().map(|a| a.len() >= 4).unwrap_or(false), "{out}");
    let img = image::open(&png).unwrap_or_else(|e| panic!("the PNG does not decode: {e}"));
    assert_eq!((img.width(), img.height()), (640, 480));
    // An input is never overwritten.
    let before = std::fs::read(PROBLEM).unwrap_or_default();
    let (code, _, err) = cogent(&["perceive", DOMAIN, PROBLEM, "--image", PROBLEM]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("refusing to overwrite"), "{err}");
    assert_eq!(std::fs::read(PROBLEM).unwrap_or_default(), before);
}

// ---------------------------------------------------------------------------------------------
// `cogent run-scene`: from the image to the robot.

const CUBE_DOMAIN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/cube-tabletop/domain.pddl");

fn run_scene(extra: &[&str]) -> (i32, serde_json::Value, String) {
    let mut args = vec!["run-scene", CUBE_DOMAIN, "--scene", "cube-tabletop"];
    args.extend_from_slice(extra);
    args.push("--json");
    let (code, out, err) = cogent(&args);
    let v = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    (code, v, err)
}

fn stage<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["stages"]
        .as_array()
        .and_then(|a| a.iter().find(|s| s["stage"] == name))
        .unwrap_or_else(|| panic!("no stage {name}: {report}"))
}

#[test]
fn run_scene_goes_from_the_image_to_the_goal_and_the_second_look_is_a_cache_hit() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let cache = dir.path().join("cache.sqlite");
    let mcap = dir.path().join("run.mcap");
    let node = dir.path().join("node.py");
    let p = |p: &std::path::Path| p.display().to_string();
    let common = ["--goal", "put cube-a on platform-b", "--randomize", "7", "--cache"];
    let mut first = common.to_vec();
    let (c, m, n) = (p(&cache), p(&mcap), p(&node));
    // Cameras at 1 Hz in the log: rendering is what a debug build is slow at.
    first.extend([c.as_str(), "--mcap", m.as_str(), "--camera-rate", "1", "--ros2", n.as_str()]);
    let (code, r, err) = run_scene(&first);
    assert_eq!(code, 0, "{r}\n{err}");
    let names: Vec<&str> = r["stages"]
        .as_array()
        .map(|a| a.iter().filter_map(|s| s["stage"].as_str()).collect())
        .unwrap_or_default();
    assert_eq!(
        names,
        [
            "render",
            "perceive",
            "approve-perception",
            "parse-goal",
            "plan",
            "execute",
            "final-perceive",
            "mcap",
            "export-ros2"
        ]
    );
    for s in r["stages"].as_array().into_iter().flatten() {
        assert!(s["ms"].as_f64().is_some_and(|ms| ms >= 0.0), "{s}");
        assert!(s["outcome"].is_string(), "{s}");
    }
    assert_eq!(stage(&r, "perceive")["reader"], "pixels");
    assert_eq!(stage(&r, "execute")["outcome"], "completed");
    assert_eq!(stage(&r, "final-perceive")["goal_held"], true);
    assert_eq!(r["goal"], serde_json::json!(["(on-platform cube-a platform-b)"]));
    assert_eq!((r["cache"].as_str(), r["cached"].as_bool()), (Some("miss"), Some(true)));
    // The cube was seen where the seed put it, and seen moved at the end.
    let facts = stage(&r, "perceive")["facts"].to_string();
    let last = stage(&r, "final-perceive")["facts"].to_string();
    assert!(last.contains("(on-platform cube-a platform-b)"), "{last}");
    assert!(!facts.contains("(on-platform cube-a platform-b)"), "{facts}");
    // The log carries the camera; the node is written.
    let bytes = std::fs::read(&mcap).unwrap_or_else(|e| panic!("{e}"));
    let images = mcap::MessageStream::new(&bytes)
        .unwrap_or_else(|e| panic!("{e}"))
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/camera/overview/image/compressed")
        .count();
    let sim_s = stage(&r, "execute")["sim_s"].as_f64().unwrap_or(0.0);
    assert!((images as f64 - sim_s).abs() <= 2.0, "{images} images in {sim_s} s");
    let py = std::fs::read_to_string(&node).unwrap_or_else(|e| panic!("{e}"));
    assert!(py.contains("FollowJointTrajectory"));

    // The same scene seen again: the same facts, the same signature, the cached plan.
    let mut second = common.to_vec();
    second.push(c.as_str());
    let (code, again, err) = run_scene(&second);
    assert_eq!(code, 0, "{again}\n{err}");
    assert_eq!(stage(&again, "perceive")["facts"], stage(&r, "perceive")["facts"]);
    assert_eq!(again["signature"], r["signature"]);
    assert_eq!(
        (again["branch"].as_str(), again["cache"].as_str()),
        (Some("cached-plan"), Some("hit"))
    );
    assert_eq!(again["plan"], r["plan"]);
}

#[test]
fn run_scene_refuses_bad_input_with_a_clear_error() {
    let cube = |extra: &[&str]| {
        let mut a = vec!["run-scene", CUBE_DOMAIN];
        a.extend_from_slice(extra);
        cogent(&a)
    };
    let goal = ["--goal", "put cube-a on platform-b"];
    let (code, _, err) = cube(&[&["--scene", "moon-base"][..], &goal].concat());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("moon-base") && err.contains("cube-tabletop"), "{err}");
    for seed in ["abc", "-1", "1.5", "99999999999999999999999"] {
        let flag = format!("--randomize={seed}");
        let (code, _, err) = cube(&[&["--scene", "cube-tabletop", &flag][..], &goal].concat());
        assert_eq!(code, 2, "--randomize {seed}: {err}");
        assert!(err.contains("--randomize"), "{err}");
    }
    let (code, _, err) = cube(&["--scene", "cube-tabletop"]);
    assert_eq!(code, 2, "no --goal: {err}");
    let (code, _, err) = cogent(&[
        "run-scene",
        "/nonexistent/domain.pddl",
        "--scene",
        "cube-tabletop",
        "--goal",
        "x",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/nonexistent"), "{err}");
    let microwave = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/microwave-flawed/domain.pddl");
    let (code, _, err) =
        cogent(&["run-scene", microwave, "--scene", "cube-tabletop", "--goal", "heat the soup"]);
    assert_eq!(code, 13, "a domain without a scene binding: {err}");
    assert!(err.contains("no scene binding"), "{err}");
    let beer = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/beer/domain.pddl");
    let (code, _, err) =
        cogent(&["run-scene", beer, "--scene", "cube-tabletop", "--goal", "get the beer"]);
    assert_eq!(code, 2, "another domain's scene: {err}");
    assert!(err.contains("runs in scene kitchen"), "{err}");
    // A kitchen is read through the domain's binding; a domain without one reads nothing there.
    let kitchen = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/kitchen.toml");
    let mw_problem = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/microwave-flawed/problem.pddl");
    let (code, _, err) = cogent(&["perceive", microwave, mw_problem, "--scene", kitchen]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nothing can be perceived"), "{err}");
    // `ask` needs a terminal; the test's stdin is not one.
    let (code, _, err) =
        cube(&[&["--scene", "cube-tabletop", "--approve", "ask"][..], &goal].concat());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("terminal"), "{err}");
    // An output that is an input is refused before anything runs.
    let (code, _, err) =
        cube(&[&["--scene", "cube-tabletop", "--mcap", CUBE_DOMAIN][..], &goal].concat());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("one of the inputs"), "{err}");
}
