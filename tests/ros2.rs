//! ROS 2 fidelity, checked with readers Cogent did not write: every run log (a completed
//! run, a failed run with a re-plan, a `--bag` directory) is opened with rosbags' AnyReader
//! and mcap-ros2-support by `tests/ros2/check_logs.py`, and the exported node is run against
//! the recording stand-in for rclpy in `tests/ros2/rclpy_stub.py`.
//!
//! The Python readers come from the virtualenv `.ci/run` makes (`COGENT_PYTHON`); without
//! it these tests skip loudly, and under `CI=true` they fail.

use cogent::sim::mcap_log::{
    camera_image_topic, camera_info_topic, read_run_log, LogOptions, RunEnd, RunRecorder,
};
use cogent::sim::{
    execute, CancelToken, Outcome, Perturbation, RunOptions, Scene, SimWorld, SkillTable,
};
use cogent::validate::PlanStep;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const CUBE_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/cube-black-dot");
const CHECKER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/ros2/check_logs.py");
const STUB: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/ros2/rclpy_stub.py");

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

/// The virtualenv's python with rosbags, mcap and mcap-ros2-support, if there is one.
fn reader_python() -> Option<PathBuf> {
    match std::env::var_os("COGENT_PYTHON").map(PathBuf::from) {
        Some(p) if p.exists() => Some(p),
        other => {
            let why = format!(
                "COGENT_PYTHON is {other:?}: the ROS 2 readers (rosbags, mcap-ros2-support) \
                 are installed by .ci/run into a virtualenv"
            );
            assert!(!in_ci(), "{why}");
            eprintln!("SKIP: {why}");
            None
        }
    }
}

/// Any python3 (the stub needs no packages).
fn plain_python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("COGENT_PYTHON").map(PathBuf::from) {
        if p.exists() {
            return Some(p);
        }
    }
    match Command::new("python3").arg("--version").output() {
        Ok(o) if o.status.success() => Some(PathBuf::from("python3")),
        _ => {
            assert!(!in_ci(), "python3 is needed to run the exported node against the stub");
            eprintln!("SKIP: no python3 to run the exported node");
            None
        }
    }
}

fn cogent(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cogent"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run cogent: {e}"));
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

fn cube(file: &str) -> String {
    format!("{CUBE_DIR}/{file}")
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{e}"))
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().to_string()))
        .collect();
    v.sort();
    v
}

/// A run that fails after a re-plan, recorded in one file through the same recorder API
/// the task runner uses: attempt 0 is perturbed (cube-b moved while cube-a is held), so the
/// kernel before its step 2 fails; attempt 1's goal expects cube-b where it no longer is.
fn failed_run_with_a_replan(path: &Path) -> String {
    let mut world = SimWorld::new(Scene::cube_tabletop().unwrap_or_else(|e| panic!("{e}")))
        .unwrap_or_else(|e| panic!("{e}"));
    let skills = SkillTable::cube_black_dot().unwrap_or_else(|e| panic!("{e}"));
    // Cameras at 1 Hz: rendering is the costly part of a recording in a debug build.
    let rec = RunRecorder::create_with(path, &world, LogOptions { camera_hz: 1.0 })
        .unwrap_or_else(|e| panic!("{e}"));
    let f = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let first = RunOptions {
        kernels: vec![vec![], f(&["(holding cube-a)", "(on-platform cube-b platform-a)"])],
        perturbations: vec![Perturbation {
            after_step: 0,
            cube: "cube-b".into(),
            position: [0.56, 0.25, 0.046],
        }],
        ..RunOptions::default()
    };
    let plan = vec![
        PlanStep::new("pick-up", ["cube-a", "platform-a"]),
        PlanStep::new("place", ["cube-a", "platform-b"]),
    ];
    let cancel = CancelToken::new();
    let r0 = execute(&mut world, &plan, &skills, &first, &cancel, Some(&rec), &mut |_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(r0.outcome, Outcome::Mismatch { step: 1, .. }), "{:?}", r0.outcome);
    let second = RunOptions {
        kernels: vec![
            vec![],
            f(&["(on-platform cube-a platform-b)", "(on-platform cube-b platform-a)"]),
        ],
        ..RunOptions::default()
    };
    let replan = vec![PlanStep::new("place", ["cube-a", "platform-b"])];
    let r1 = execute(&mut world, &replan, &skills, &second, &cancel, Some(&rec), &mut |_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(r1.outcome, Outcome::Mismatch { .. }), "{:?}", r1.outcome);
    let end = RunEnd::of_attempt(&r1);
    let recording = rec.finish(&world, &end).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(recording.outcome, "failed");
    assert!(rec.finish(&world, &end).is_err(), "a recorder finishes once");
    s(path)
}

#[test]
fn rosbags_and_mcap_ros2_read_every_log_whole() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (domain, problem, plan) =
        (cube("domain.pddl"), cube("problem.pddl"), cube("canonical.plan"));
    // A completed run into a directory: DIR/<timestamp>-<slug>.mcap.
    let runs = dir.path().join("runs");
    let (code, out, err) =
        cogent(&["sim", &domain, &problem, &plan, "--json", "--mcap", &format!("{}/", s(&runs))]);
    assert_eq!(code, 0, "{out}{err}");
    let run: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    let sim_s = run["sim_s"].as_f64().unwrap_or_else(|| panic!("no sim_s: {out}"));
    let names = files_in(&runs);
    assert_eq!(names.len(), 1, "{names:?}");
    assert!(names[0].ends_with("-cube-black-dot-2.mcap") && names[0].len() > 30, "{names:?}");
    let completed = s(&runs.join(&names[0]));
    // A bag directory, as `ros2 bag record -s mcap -o DIR`.
    let bag = dir.path().join("bag");
    let (code, out, err) =
        cogent(&["sim", &domain, &problem, &plan, "--bag", &s(&bag), "--camera-rate", "1"]);
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(files_in(&bag), vec!["bag_0.mcap".to_string(), "metadata.yaml".to_string()]);
    let (code, _, err) = cogent(&["sim", &domain, &problem, &plan, "--bag", &s(&bag)]);
    assert_eq!(code, 2, "an existing bag directory is refused: {err}");
    let (code, _, err) = cogent(&["sim", &domain, &problem, &plan, "--mcap", &plan]);
    assert_eq!(code, 2, "--mcap naming an input is refused: {err}");
    // A failed run with a re-plan, one file.
    let failed = failed_run_with_a_replan(&dir.path().join("failed.mcap"));
    let log = read_run_log(&std::fs::read(&failed).unwrap_or_else(|e| panic!("{e}")))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(log.outcome(), Some("failed"));
    assert_eq!(log.plan_events.last().map(|e| e.event.as_str()), Some("outcome"));
    // export-ros2 refuses a failed run.
    let py = dir.path().join("failed.py");
    let (code, _, err) = cogent(&["export-ros2", &failed, "--out", &s(&py)]);
    assert_eq!(code, 1, "{err}");
    assert!(!py.exists());

    let Some(python) = reader_python() else { return };
    let out = Command::new(&python)
        .arg(CHECKER)
        .arg(format!("{completed}=completed:1"))
        .arg(format!("{}=completed:1", s(&bag)))
        .arg(format!("{failed}=failed:2"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    eprintln!("{stdout}");
    let report: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    for (path, r) in report.as_object().unwrap_or_else(|| panic!("{stdout}")) {
        for t in cogent::sim::mcap_log::TOPICS {
            let n = r["counts"][t.name].as_u64().unwrap_or(0);
            assert!(n >= 1, "{path}: no {} messages", t.name);
        }
        assert_eq!(r["urdf_links"].as_u64(), Some(11), "{path}");
        // The cameras: PNGs of the intrinsics' size, a camera info with each, frames on the
        // tf tree (the hand camera under the hand).
        let scene = Scene::cube_tabletop().unwrap_or_else(|e| panic!("{e}"));
        for spec in scene.cameras() {
            let c = &r["cameras"][&spec.name];
            for topic in [camera_image_topic(&spec.name), camera_info_topic(&spec.name)] {
                assert!(r["counts"][&topic].as_u64() >= Some(2), "{path}: {topic}: {c}");
            }
            assert_eq!(c["width"].as_u64(), Some(spec.width as u64), "{path}: {c}");
            assert_eq!(c["height"].as_u64(), Some(spec.height as u64), "{path}: {c}");
            let frame = format!("camera_{}_optical", spec.name);
            assert_eq!(c["frame"].as_str(), Some(frame.as_str()), "{path}: {c}");
            let chain: Vec<&str> = c["chain"]
                .as_array()
                .map(|a| a.iter().filter_map(Value::as_str).collect())
                .unwrap_or_default();
            assert_eq!(chain.last(), Some(&"world"), "{path}: {c}");
            let under_hand = chain.contains(&"panda_hand");
            assert_eq!(under_hand, spec.name == "hand", "{path}: {chain:?}");
            // A rendered table, not a blank image (a uniform 640x480 PNG is about 1 kB).
            assert!(c["min_png_bytes"].as_u64() > Some(5000), "{path}: {c}");
            let period = c["period_s"].as_f64().unwrap_or(0.0);
            let want = if *path == completed { 0.2 } else { 1.0 };
            assert!((period - want).abs() < 0.3 * want, "{path}: camera period {period} s");
        }
    }
    assert_eq!(report[&failed]["attempts"].as_u64(), Some(2));
    // 100 Hz joint states over the cube plan's sim time.
    let js = report[&completed]["counts"]["/joint_states"].as_u64().unwrap_or(0) as f64;
    assert!(sim_s > 10.0 && (js - sim_s * 100.0).abs() < 10.0, "{js} joint states for {sim_s} s");
    // 5 Hz of sim time, plus the frame at the end.
    let images = report[&completed]["cameras"]["overview"]["images"].as_f64().unwrap_or(0.0);
    assert!((images - sim_s * 5.0).abs() <= 2.0, "{images} images for {sim_s} s");
}

#[test]
fn the_exported_node_waits_for_the_controller_and_keeps_the_recorded_times() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (domain, problem) = (cube("domain.pddl"), cube("problem.pddl"));
    let plan = dir.path().join("canonical.plan");
    std::fs::copy(cube("canonical.plan"), &plan).unwrap_or_else(|e| panic!("{e}"));
    let plan_text = std::fs::read_to_string(&plan).unwrap_or_else(|e| panic!("{e}"));
    let script = dir.path().join("replay.py");
    // Refusals: no domain to validate against, an --out that is an input, an invalid plan.
    let (code, _, err) = cogent(&["export-ros2", &s(&plan), "--out", &s(&script)]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = cogent(&[
        "export-ros2",
        &s(&plan),
        "--out",
        &s(&plan),
        "--domain",
        &domain,
        "--problem",
        &problem,
    ]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(std::fs::read_to_string(&plan).unwrap_or_default(), plan_text, "input kept");
    let bad = dir.path().join("bad.plan");
    std::fs::write(&bad, "(place cube-a platform-b)\n").unwrap_or_else(|e| panic!("{e}"));
    let (code, _, err) = cogent(&[
        "export-ros2",
        &s(&bad),
        "--out",
        &s(&script),
        "--domain",
        &domain,
        "--problem",
        &problem,
    ]);
    assert_eq!(code, 1, "an invalid plan is refused as sim refuses it: {err}");
    assert!(err.contains("not valid"), "{err}");
    std::fs::remove_file(&bad).unwrap_or_else(|e| panic!("{e}"));
    // The plan is simulated in memory: only the script is written.
    let (code, out, err) = cogent(&[
        "export-ros2",
        &s(&plan),
        "--out",
        &s(&script),
        "--domain",
        &domain,
        "--problem",
        &problem,
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(files_in(dir.path()), vec!["canonical.plan".to_string(), "replay.py".to_string()]);
    // The same run recorded to compare the node's goals with.
    let mcap = dir.path().join("run.mcap");
    let (code, out, err) =
        cogent(&["sim", &domain, &problem, &s(&plan), "--mcap", &s(&mcap), "--camera-rate", "0"]);
    assert_eq!(code, 0, "{out}{err}");
    let log = read_run_log(&std::fs::read(&mcap).unwrap_or_else(|e| panic!("{e}")))
        .unwrap_or_else(|e| panic!("{e}"));
    let (_, recorded) = cogent::sim::ros2_export::arm_trajectory(&log);
    assert!(recorded.len() > 1000);

    let Some(python) = plain_python() else { return };
    let run = |ready_after: &str, extra: &[&str]| -> (i32, Value, String) {
        let stub_log = dir.path().join("stub.json");
        let out = Command::new(&python)
            .arg(STUB)
            .arg(&script)
            .args(extra)
            .env("STUB_LOG", &stub_log)
            .env("STUB_READY_AFTER", ready_after)
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        let text = std::fs::read_to_string(&stub_log).unwrap_or_else(|e| panic!("{e}: {err}"));
        let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
        (out.status.code().unwrap_or(-1), v, err)
    };
    let (code, stub, err) = run("1.5", &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(stub["publishers"], Value::Array(vec![]), "the node publishes nothing: {err}");
    let goals: Vec<&Value> = stub["events"]
        .as_array()
        .unwrap_or_else(|| panic!("{stub}"))
        .iter()
        .filter(|e| e["kind"] == "goal")
        .collect();
    assert!(goals.iter().all(|g| g["server_ready"] == true && g["t"].as_f64() >= Some(1.5)));
    let arm: Vec<&&Value> = goals
        .iter()
        .filter(|g| g["action"] == "/panda_arm_controller/follow_joint_trajectory")
        .collect();
    assert_eq!(arm.len(), 2, "the start pose, then the trajectory");
    let start = &arm[0]["goal"]["trajectory"]["points"];
    assert_eq!(start.as_array().map(|a| a.len()), Some(1));
    let secs = |d: &Value| {
        d["sec"].as_f64().unwrap_or(f64::NAN) + d["nanosec"].as_f64().unwrap_or(f64::NAN) * 1e-9
    };
    assert!(secs(&start[0]["time_from_start"]) >= 1.0);
    let points = arm[1]["goal"]["trajectory"]["points"].as_array().unwrap_or_else(|| panic!());
    let moving: Vec<&(f64, Vec<f64>)> = recorded.iter().filter(|(t, _)| *t > 0.0).collect();
    assert_eq!(points.len(), moving.len());
    for (p, (t, q)) in points.iter().zip(&moving) {
        assert!((secs(&p["time_from_start"]) - t).abs() < 2e-9, "{p} vs {t}");
        let pos: Vec<f64> = p["positions"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default();
        assert_eq!(pos.len(), q.len());
        assert!(pos.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-12), "{pos:?} vs {q:?}");
    }
    // The gripper commands, in order, at their recorded times after the trajectory started.
    let accepted = arm[1]["t"].as_f64().unwrap_or(f64::NAN) + 0.01;
    let grip: Vec<&&Value> = goals.iter().filter(|g| g["action"] != arm[0]["action"]).collect();
    assert_eq!(grip.len(), log.gripper_commands.len());
    assert!(grip.len() >= 2);
    let t0 = log.joint_states[0].time;
    for (g, c) in grip.iter().zip(&log.gripper_commands) {
        let at = g["t"].as_f64().unwrap_or(f64::NAN) - accepted;
        assert!((at - (c.time - t0)).abs() <= 0.021, "gripper at {at} vs {}", c.time - t0);
        let kind = if g["action"] == "/panda_gripper/grasp" { "grasp" } else { "move" };
        if kind == "grasp" {
            assert!((g["goal"]["width"].as_f64().unwrap_or(0.0) - c.reached_width).abs() < 1e-9);
        } else {
            assert_eq!(g["goal"]["width"].as_f64(), Some(c.width));
        }
    }
    assert!(grip.iter().any(|g| g["action"] == "/panda_gripper/grasp"));
    // GripperCommand interface instead of franka's actions.
    let (code, stub, err) = run("0.5", &["--ros-args", "-p", "gripper_interface:=gripper_command"]);
    assert_eq!(code, 0, "{err}");
    let cmds = stub["events"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter(|e| e["action"] == "/panda_gripper/gripper_action" && e["kind"] == "goal")
                .count()
        })
        .unwrap_or(0);
    assert_eq!(cmds, log.gripper_commands.len());
    // No controller: nothing is sent, the node aborts with exit 1.
    let (code, stub, err) = run("1e9", &["--ros-args", "-p", "server_timeout:=2.0"]);
    assert_eq!(code, 1, "{err}");
    assert!(stub["events"].as_array().is_some_and(|a| a.iter().all(|e| e["kind"] != "goal")));
    assert!(err.contains("ABORT: no action server"), "{err}");
}
