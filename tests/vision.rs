//! Cameras, the rasteriser and the pixel reader, checked against the physics truth.

use cogent::sim::camera::{CameraView, RgbdFrame};
use cogent::sim::randomize::randomize;
use cogent::sim::render::render;
use cogent::sim::{perception, state_guard, Scene, SimWorld};
use cogent::vision::{self, add_noise, CameraNoise, SceneModel};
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
