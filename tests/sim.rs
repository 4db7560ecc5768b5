//! Simulation tests: the rapier Panda against the DH model, holding under gravity, the cube
//! task end to end, execution monitoring with a perturbed world and a re-plan, the MCAP log,
//! and the ROS 2 export.

use cogent::sim::kinematics::{self, hand_pose, link_frames, JointVector};
use cogent::sim::mcap_log::{read_run_log, LogOptions, RunEnd, RunRecorder};
use cogent::sim::world::to_iso;
use cogent::sim::{
    run_plan, run_task, spawn_task, CancelToken, Outcome, Perturbation, RunConfig, RunOptions,
    RunOutcome, Scene, SimEvent, SimWorld, SkillTable,
};
use cogent::validate::PlanStep as Step;

fn world() -> SimWorld {
    let scene = Scene::cube_tabletop().unwrap_or_else(|e| panic!("scene: {e}"));
    SimWorld::new(scene).unwrap_or_else(|e| panic!("world: {e}"))
}

fn skills() -> SkillTable {
    SkillTable::cube_black_dot().unwrap_or_else(|e| panic!("skills: {e}"))
}

fn facts(atoms: &[&str]) -> Vec<String> {
    atoms.iter().map(|s| s.to_string()).collect()
}

/// Configurations inside the limits, spread over the workspace.
const CONFIGS: [JointVector; 5] = [
    kinematics::Q_READY,
    [0.0, 0.0, 0.0, -0.1, 0.0, 0.0, 0.0],
    [0.5, -0.3, 0.4, -1.8, 0.6, 1.2, -0.7],
    [-1.2, 0.8, -0.9, -2.5, -1.1, 2.8, 1.9],
    [2.0, 1.2, 2.2, -0.5, 2.5, 0.4, -2.4],
];

#[test]
fn rapier_model_matches_dh_forward_kinematics() {
    let mut w = world();
    for q in CONFIGS {
        let mut full = q.to_vec();
        full.extend([0.02, 0.02]);
        w.robot.set_configuration(&mut w.physics, &full).unwrap_or_else(|e| panic!("{e}"));
        let frames = link_frames(&q);
        for (i, name) in [
            "panda_link1",
            "panda_link2",
            "panda_link3",
            "panda_link4",
            "panda_link5",
            "panda_link6",
            "panda_link7",
        ]
        .iter()
        .enumerate()
        {
            let body = w
                .robot
                .links
                .iter()
                .find(|l| l.name == *name)
                .map(|l| l.body)
                .unwrap_or_else(|| panic!("no {name}"));
            let pose = to_iso(w.physics.bodies[body].position());
            let err = (pose.translation.vector - frames[i].translation.vector).norm();
            assert!(err < 1e-3, "{name} at {q:?}: {err:.5} m off");
        }
        let hand = to_iso(&w.robot.hand_pose(&w.physics));
        let expected = hand_pose(&q);
        let err = (hand.translation.vector - expected.translation.vector).norm();
        let ang = hand.rotation.angle_to(&expected.rotation);
        assert!(err < 1e-3 && ang < 1e-3, "hand at {q:?}: {err:.5} m, {ang:.5} rad off");
        // The joint coordinates read back are the ones set.
        let back = w.arm_q();
        for k in 0..7 {
            assert!((back[k] - q[k]).abs() < 1e-5, "joint {k}: {} vs {}", back[k], q[k]);
        }
    }
}

#[test]
fn arm_holds_a_pose_under_gravity() {
    let mut w = world();
    let q0 = w.arm_q();
    let tcp0 = w.tcp_pose().translation.vector;
    for _ in 0..2000 {
        w.step();
    }
    let q = w.arm_q();
    let drift = q.iter().zip(&q0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let tcp_drift = (w.tcp_pose().translation.vector - tcp0).norm();
    assert!(drift < 0.01, "joints drifted {drift} rad in 2 s");
    assert!(tcp_drift < 0.005, "TCP drifted {tcp_drift} m in 2 s");
    let st = w.robot.joint_state(&mut w.physics, true);
    // Holding the arm up takes effort at the shoulder (joint 2), within its limit.
    assert!(
        st.effort[1].abs() > 0.5 && st.effort[1].abs() <= 87.0,
        "joint 2 effort {}",
        st.effort[1]
    );
}

const CUBE_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/cube-black-dot");

fn cube_files() -> (cogent::pddl::Domain, cogent::pddl::Problem) {
    cogent::pddl::load_files(
        &std::path::Path::new(CUBE_DIR).join("domain.pddl"),
        &std::path::Path::new(CUBE_DIR).join("problem.pddl"),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The bundled domain, problem and canonical plan.
fn cube_task() -> (cogent::pddl::Domain, cogent::pddl::Problem, Vec<Step>) {
    let (domain, problem) = cube_files();
    let text = std::fs::read_to_string(std::path::Path::new(CUBE_DIR).join("canonical.plan"))
        .unwrap_or_else(|e| panic!("{e}"));
    let plan = cogent::validate::parse_plan(&text).unwrap_or_else(|e| panic!("{e}"));
    (domain, problem, plan)
}

#[test]
fn cube_task_runs_on_its_kernels_and_logs_mcap() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let path = dir.path().join("run.mcap");
    let mut w = world();
    let (domain, problem, plan) = cube_task();
    let kernels = cogent::sim::kernels(&domain, &problem, &plan).unwrap_or_else(|e| panic!("{e}"));
    // What the monitor checks: before step 1, the cube on platform-a (inspect's
    // precondition) and the dot's side; before the rotation, the held cube and its red side;
    // before the mark, what mark-correctly-placed needs. Never (on-platform cube-a platform-a)
    // after the pick-up, which the add-only model keeps and the world does not.
    assert!(kernels[0].contains(&"(on-platform cube-a platform-a)".to_string()));
    assert!(kernels[0].contains(&"(dot-on cube-a side-yellow)".to_string()));
    assert_eq!(
        kernels[4]
            .iter()
            .filter(|a| a.starts_with("(holding") || a.starts_with("(cube-side-up"))
            .count(),
        2,
        "{:?}",
        kernels[4]
    );
    assert!(kernels[4..]
        .iter()
        .all(|k| !k.contains(&"(on-platform cube-a platform-a)".to_string())));
    assert!(
        kernels[6].contains(&"(on-platform cube-a platform-b)".to_string())
            && kernels[6].contains(&"(cube-side-up cube-a side-green)".to_string())
    );
    let recorder = RunRecorder::create_with(&path, &w, LogOptions::without_cameras())
        .unwrap_or_else(|e| panic!("{e}"));
    let cfg = RunConfig { recorder: Some(recorder.clone()), ..RunConfig::default() };
    let report = run_task(
        &mut w,
        &domain,
        &problem,
        &plan,
        &skills(),
        &cfg,
        &CancelToken::new(),
        &mut |_| {},
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let recording = recorder.finish(&w, &RunEnd::from(&report)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(recording.outcome, "completed");
    for s in &report.steps {
        eprintln!("{} {:.2}s checks={:?} notes={:?}", s.action, s.sim_s, s.checks, s.notes);
    }
    assert_eq!(report.outcome, RunOutcome::Completed, "{:?}", report.failure);
    assert!(report.replans.is_empty());
    // The goal (correct-cube-on-platform ...) is not perceivable: it was made true by the
    // executed mark step.
    assert_eq!(report.goal_held, Some(true));
    assert_eq!(report.steps.len(), 7);
    // The dot's side is checked once the camera has seen the cube (before discover), and the
    // scene says it is on yellow.
    assert!(report.steps[0].checks.unchecked.contains(&"(dot-on cube-a side-yellow)".to_string()));
    assert!(report.steps[1]
        .checks
        .checked
        .iter()
        .any(|c| c.fact == "(dot-on cube-a side-yellow)" && c.held));
    for f in [
        "(on-platform cube-a platform-b)",
        "(cube-side-up cube-a side-green)",
        "(on-platform cube-b platform-a)",
    ] {
        assert!(report.perceived.contains(&f.to_string()), "{f}: {:?}", report.perceived);
    }
    assert!(
        report.steps[1].notes.iter().any(|n| n.contains("seen the black dot on side-yellow")),
        "the camera's front view shows the yellow side: {:?}",
        report.steps[1].notes
    );

    // The log reads back: schemas, channels, monotonic sim-time stamps.
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{e}"));
    let summary = mcap::Summary::read(&bytes)
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("no summary"));
    let mut topics: Vec<(String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            (
                c.topic.clone(),
                c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
                c.message_encoding.clone(),
            )
        })
        .collect();
    topics.sort();
    let mut want: Vec<(String, String, String)> = cogent::sim::mcap_log::TOPICS
        .iter()
        .map(|t| (t.name.to_string(), t.ros_type.to_string(), "cdr".to_string()))
        .collect();
    want.sort();
    assert_eq!(topics, want);
    assert!(summary.schemas.values().all(|s| s.encoding == "ros2msg"));
    for s in summary.schemas.values().filter(|s| s.encoding == "ros2msg") {
        let text = String::from_utf8_lossy(&s.data);
        assert!(
            text.contains("MSG: std_msgs/Header") || !text.contains("std_msgs/Header "),
            "{} schema lacks its dependencies",
            s.name
        );
    }
    let stats = summary.stats.unwrap_or_else(|| panic!("no statistics"));
    assert_eq!(stats.channel_count as usize, cogent::sim::mcap_log::TOPICS.len());
    let mut last = 0u64;
    let mut first = None;
    let mut count = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap_or_else(|e| panic!("{e}")) {
        let m = m.unwrap_or_else(|e| panic!("{e}"));
        assert!(m.log_time >= last, "timestamps go back: {} after {last}", m.log_time);
        last = m.log_time;
        first.get_or_insert(m.log_time);
        count += 1;
    }
    assert_eq!(count as u64, stats.message_count);
    let log = read_run_log(&bytes).unwrap_or_else(|e| panic!("{e}"));
    // 100 Hz joint states over the run's sim time.
    let expected_js = (report.sim_s * 100.0) as usize;
    assert!(
        log.joint_states.len() + 5 >= expected_js && log.joint_states.len() <= expected_js + 5,
        "{} joint states for {} s",
        log.joint_states.len(),
        report.sim_s
    );
    assert!(
        ((last - first.unwrap_or(0)) as f64 * 1e-9 - report.sim_s).abs() < 0.2,
        "stamps span {} s vs sim time {}",
        (last - first.unwrap_or(0)) as f64 * 1e-9,
        report.sim_s
    );
    assert_eq!(log.plan_events.iter().filter(|e| e.event == "start").count(), 7);
    assert_eq!(log.plan_events.last().map(|e| e.event.as_str()), Some("outcome"));
    assert_eq!(log.outcome(), Some("completed"));
    assert!(log.tf_messages > 10);

    // The ROS 2 export compiles as Python.
    let py = cogent::sim::ros2_export::rclpy_script(&log, "run.mcap");
    let script = dir.path().join("replay.py");
    std::fs::write(&script, &py).unwrap_or_else(|e| panic!("{e}"));
    match std::process::Command::new("python3").arg("-m").arg("py_compile").arg(&script).output() {
        Ok(out) => {
            assert!(out.status.success(), "py_compile: {}", String::from_utf8_lossy(&out.stderr))
        }
        Err(e) => eprintln!("SKIP py_compile: python3 not available ({e})"),
    }
    assert!(py.contains("(pick-up cube-a platform-a)"));
}

#[test]
fn perturbed_world_is_detected_and_a_replan_from_the_perceived_state_succeeds() {
    let mut w = world();
    let plan = vec![
        Step::new("pick-up", ["cube-a", "platform-a"]),
        Step::new("place", ["cube-a", "platform-b"]),
        Step::new("pick-up", ["cube-b", "platform-a"]),
        Step::new("place", ["cube-b", "platform-b"]),
    ];
    let goal = facts(&["(on-platform cube-a platform-b)", "(on-platform cube-b platform-b)"]);
    // The kernels before each step and after the last.
    let kernels = vec![
        facts(&["(on-platform cube-a platform-a)", "(on-platform cube-b platform-a)"]),
        facts(&["(holding cube-a)", "(on-platform cube-b platform-a)"]),
        facts(&["(on-platform cube-a platform-b)", "(on-platform cube-b platform-a)"]),
        facts(&["(holding cube-b)", "(on-platform cube-a platform-b)"]),
        goal.clone(),
    ];
    // Someone moves cube-b onto platform-b while cube-a is in the gripper.
    let opts = RunOptions {
        kernels,
        perturbations: vec![Perturbation {
            after_step: 0,
            cube: "cube-b".into(),
            position: [0.56, 0.25, 0.046],
        }],
        ..RunOptions::default()
    };
    let report = run_plan(&mut w, &plan, &skills(), &opts).unwrap_or_else(|e| panic!("{e}"));
    match &report.outcome {
        Outcome::Mismatch { step, missing } => {
            // Caught before step 2, naming only the failed kernel fact.
            assert_eq!(*step, 1);
            assert_eq!(missing, &facts(&["(on-platform cube-b platform-a)"]));
        }
        other => panic!("expected a mismatch, got {other:?}"),
    }
    assert!(
        report.final_facts.contains(&"(holding cube-a)".to_string()),
        "{:?}",
        report.final_facts
    );
    assert!(
        report.final_facts.contains(&"(on-platform cube-b platform-b)".to_string()),
        "{:?}",
        report.final_facts
    );

    // Re-plan from the perceived state: a tiny planner over this domain's two actions.
    let replan = replan_pick_place(&report.final_facts, &goal);
    assert_eq!(replan, vec![Step::new("place", ["cube-a", "platform-b"])]);
    let opts = RunOptions {
        kernels: vec![facts(&["(holding cube-a)"]), goal.clone()],
        ..RunOptions::default()
    };
    let report = run_plan(&mut w, &replan, &skills(), &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.outcome, Outcome::Completed, "{:?}", report.final_facts);
    assert!(report.last_check.holds() && report.last_check.checked.len() == 2);
}

/// Breadth-first search over pick-up/place on `(on-platform c p)` / `(holding c)` facts.
fn replan_pick_place(state: &[String], goal: &[String]) -> Vec<Step> {
    use std::collections::{BTreeSet, VecDeque};
    let cubes = ["cube-a", "cube-b"];
    let platforms = ["platform-a", "platform-b"];
    let start: BTreeSet<String> = state
        .iter()
        .filter(|f| f.starts_with("(on-platform") || f.starts_with("(holding"))
        .cloned()
        .collect();
    let mut seen = BTreeSet::new();
    let mut queue = VecDeque::from([(start, Vec::<Step>::new())]);
    while let Some((s, plan)) = queue.pop_front() {
        if goal.iter().all(|g| s.contains(g)) {
            return plan;
        }
        if !seen.insert(s.clone()) || plan.len() > 4 {
            continue;
        }
        let holding = cubes.iter().find(|c| s.contains(&format!("(holding {c})")));
        for c in cubes {
            for p in platforms {
                let on = format!("(on-platform {c} {p})");
                let mut next = s.clone();
                let step = match holding {
                    None if s.contains(&on) => {
                        next.remove(&on);
                        next.insert(format!("(holding {c})"));
                        Step::new("pick-up", [c, p])
                    }
                    Some(h) if *h == c => {
                        next.remove(&format!("(holding {c})"));
                        next.insert(on);
                        Step::new("place", [c, p])
                    }
                    _ => continue,
                };
                let mut plan2 = plan.clone();
                plan2.push(step);
                queue.push_back((next, plan2));
            }
        }
    }
    Vec::new()
}

#[test]
fn an_action_without_a_skill_is_reported_not_skipped() {
    let mut w = world();
    let plan = vec![
        Step::new("discover-black-dot", ["cube-a", "side-red"]),
        Step::new("teleport", ["cube-a"]),
    ];
    let report = run_plan(&mut w, &plan, &skills(), &RunOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.outcome, Outcome::NoSkill { step: 1, action: "teleport".into() });
    assert_eq!(report.steps.len(), 1);
}

#[test]
fn background_execution_streams_joint_states_and_can_be_cancelled() {
    let w = world();
    let (domain, problem, plan) = cube_task();
    let cancel = CancelToken::new();
    let (handle, events) =
        spawn_task(w, domain, problem, plan.into(), skills(), RunConfig::default(), cancel.clone());
    let mut done = false;
    let mut joints = 0;
    let mut last_time = -1.0;
    let mut progress_seen = false;
    for ev in events.iter() {
        match ev {
            SimEvent::Joints { sim_time, position, effort, .. } => {
                assert_eq!(position.len(), 9);
                assert_eq!(effort.len(), 9);
                assert!(sim_time > last_time);
                last_time = sim_time;
                joints += 1;
                if joints == 50 {
                    cancel.cancel();
                }
            }
            SimEvent::Progress { real_time_factor, .. } => {
                progress_seen = real_time_factor >= 0.0;
            }
            SimEvent::Finished(report) => {
                assert_eq!(report.outcome, Outcome::Cancelled { step: 0 });
            }
            SimEvent::TaskDone(report) => {
                assert_eq!(report.outcome, RunOutcome::Cancelled);
                done = true;
            }
            _ => {}
        }
    }
    let (_world, result) = handle.join().unwrap_or_else(|_| panic!("sim thread panicked"));
    let report = result.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.outcome, RunOutcome::Cancelled);
    assert!(joints >= 50 && progress_seen && done);
    // Cancelled after about 50 × 20 ms of sim time.
    assert!(report.sim_s < 1.5, "ran {} s after cancel", report.sim_s);
}

fn cogent(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cogent"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_sim_exit_codes_follow_the_perceived_outcome() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let domain = format!("{CUBE_DIR}/domain.pddl");
    let problem = format!("{CUBE_DIR}/problem.pddl");
    let plan = format!("{CUBE_DIR}/canonical.plan");

    // Without a plan file the planner plans; the seed's add-only domain runs to the end.
    let mcap = dir.path().join("run.mcap");
    let (code, out, err) =
        cogent(&["sim", &domain, &problem, "--json", "--mcap", mcap.to_str().unwrap_or_default()]);
    assert_eq!(code, 0, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["outcome"], serde_json::json!("completed"));
    assert_eq!(v["goal_held"], serde_json::json!(true));
    assert!(v["steps"].as_array().map(|a| !a.is_empty()).unwrap_or(false));
    for field in ["perceived", "steps", "replans", "sim_s", "wall_s"] {
        assert!(!v[field].is_null(), "no {field} in {out}");
    }
    let step = &v["steps"][0];
    assert!(step["action"].is_string() && step["sim_time"].is_number(), "{step}");
    assert!(step["checks"]["checked"].is_array(), "{step}");
    assert!(mcap.exists());

    // The dot is really on side-green: the plan's (discover-black-dot cube-a side-yellow) does
    // not pass. Without re-planning the run stops before it, naming only that kernel fact.
    let scene_text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenes/cube-tabletop.toml"
    ))
    .unwrap_or_else(|e| panic!("{e}"))
    .replacen("black_dot = \"side-yellow\"", "black_dot = \"side-green\"", 1);
    let scene = dir.path().join("green-dot.toml");
    std::fs::write(&scene, scene_text).unwrap_or_else(|e| panic!("{e}"));
    let skills = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/cube-black-dot.skills.toml");
    let (code, out, err) = cogent(&[
        "sim",
        &domain,
        &problem,
        &plan,
        "--json",
        "--max-replans",
        "0",
        "--scene",
        scene.to_str().unwrap_or_default(),
        "--skills",
        skills,
    ]);
    assert_eq!(code, 14, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["outcome"], serde_json::json!("mismatch"));
    assert_eq!(v["goal_held"], serde_json::json!(false));
    assert_eq!(v["steps"].as_array().map(|a| a.len()), Some(1), "stops before discover");
    assert_eq!(
        v["last_check"]["checked"]
            .as_array()
            .map(|c| c.iter().filter(|c| c["held"] == serde_json::json!(false)).count()),
        Some(1)
    );
    assert!(err.contains("(dot-on cube-a side-yellow)"), "{err}");

    // A domain without a scene binding is refused by name (exit 13), never run in the cubes.
    let large = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/cube-black-dot-large");
    let (code, out, err) = cogent(&[
        "sim",
        &format!("{large}/domain.pddl"),
        &format!("{large}/problem.pddl"),
        "--json",
    ]);
    assert_eq!(code, 13, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["outcome"], serde_json::json!("no-scene"));
    assert_eq!(v["goal_held"], serde_json::Value::Null);
    assert!(err.contains("cube-black-dot-large") && err.contains("cube-tabletop"), "{err}");

    // Without the pick-up, nothing adds (holding cube-a), which rotate-cube needs.
    let broken = dir.path().join("broken.plan");
    let text = std::fs::read_to_string(&plan)
        .unwrap_or_else(|e| panic!("{e}"))
        .replace("(pick-up cube-a platform-a)", "");
    std::fs::write(&broken, text).unwrap_or_else(|e| panic!("{e}"));
    // The validator refuses it first: only validated plans are executed (exit 1).
    let (code, out, err) = cogent(&["sim", &domain, &problem, broken.to_str().unwrap_or_default()]);
    assert_eq!(code, 1, "{out}");
    assert!(
        err.contains("not valid, so it is not executed") && err.contains("holding cube-a"),
        "{err}"
    );

    // A missing plan file is an input error.
    let (code, _, err) = cogent(&["sim", &domain, &problem, "/nonexistent.plan"]);
    assert_eq!(code, 2, "{err}");

    // export-ros2 from a plan validates and simulates it and writes a script that compiles,
    // and nothing beside it.
    let py = dir.path().join("replay.py");
    let (code, out, err) = cogent(&[
        "export-ros2",
        &plan,
        "--out",
        py.to_str().unwrap_or_default(),
        "--domain",
        &domain,
        "--problem",
        &problem,
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(!dir.path().join("replay.mcap").exists());
    match std::process::Command::new("python3").arg("-m").arg("py_compile").arg(&py).output() {
        Ok(o) => assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr)),
        Err(e) => eprintln!("SKIP py_compile: python3 not available ({e})"),
    }
}

/// The seed's beer pair in the kitchen, judged by the physics: the 7-step plan leaves the
/// fridge door perceived open, the reviewed 8-step plan (with `close-fridge`) leaves it closed.
/// The angles come from the run report's fixture values, the facts from the perceived state.
#[test]
fn beer_pair_leaves_the_fridge_door_open_then_closed() {
    let beer = concat!(env!("CARGO_MANIFEST_DIR"), "/domains/beer");
    let binding = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenes/beer.binding.toml"
    ))
    .unwrap_or_else(|e| panic!("{e}"));
    let binding: toml::Value = toml::from_str(&binding).unwrap_or_else(|e| panic!("{e}"));
    let threshold = |predicate: &str| {
        binding["facts"]
            .as_array()
            .and_then(|f| f.iter().find(|f| f["predicate"].as_str() == Some(predicate)))
            .and_then(|f| f["threshold"].as_float())
            .unwrap_or_else(|| panic!("no threshold for {predicate}"))
    };
    let (open_above, closed_below) = (threshold("fridge-open"), threshold("fridge-closed"));
    let run = |plan: &str| {
        let (code, out, err) = cogent(&[
            "sim",
            &format!("{beer}/domain.pddl"),
            &format!("{beer}/problem.pddl"),
            &format!("{beer}/{plan}"),
            "--json",
        ]);
        assert_eq!(code, 0, "{plan}: {out}\n{err}");
        let v: serde_json::Value =
            serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
        assert_eq!(v["outcome"], serde_json::json!("completed"), "{plan}");
        assert_eq!(v["goal_held"], serde_json::json!(true), "{plan}");
        let angle = v["fixtures"]["fridge-door"]
            .as_f64()
            .unwrap_or_else(|| panic!("{plan}: no fridge-door angle in {out}"));
        let perceived: Vec<String> = v["perceived"]
            .as_array()
            .map(|a| a.iter().filter_map(|f| f.as_str().map(str::to_owned)).collect())
            .unwrap_or_default();
        (angle, perceived)
    };
    let (angle, perceived) = run("enhsp.plan");
    assert!(angle > open_above, "7 steps: the door is at {angle} rad");
    assert!(perceived.iter().any(|f| f == "(fridge-open)"), "{perceived:?}");
    let (angle, perceived) = run("llm-close-fridge.plan");
    assert!(angle < closed_below, "8 steps: the door is at {angle} rad");
    assert!(perceived.iter().any(|f| f == "(fridge-closed)"), "{perceived:?}");
    assert!(!perceived.iter().any(|f| f == "(fridge-open)"), "{perceived:?}");
}

/// One `cogent sim --json` run of a bundled domain's plan that must complete with the goal
/// held: the report (`fixtures`, `items`, ...) and the perceived facts at the end.
fn sim_run(domain: &str, problem: &str, plan: &str) -> (serde_json::Value, Vec<String>) {
    let dir = format!("{}/domains/{domain}", env!("CARGO_MANIFEST_DIR"));
    let (code, out, err) = cogent(&[
        "sim",
        &format!("{dir}/domain.pddl"),
        &format!("{dir}/{problem}"),
        &format!("{dir}/{plan}"),
        "--json",
    ]);
    assert_eq!(code, 0, "{domain} {plan}: {out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["outcome"], serde_json::json!("completed"), "{domain} {plan}");
    assert_eq!(v["goal_held"], serde_json::json!(true), "{domain} {plan}");
    let perceived = v["perceived"]
        .as_array()
        .map(|a| a.iter().filter_map(|f| f.as_str().map(str::to_owned)).collect())
        .unwrap_or_default();
    (v, perceived)
}

/// Tidy-table in the kitchen: the cup and the plate carried from the dining table to the open
/// shelf, judged by where the physics leaves them (standing on the shelf's board, from the
/// report's item positions and the scene's sizes) and by what perception reads off it.
#[test]
fn tidy_table_puts_the_cup_and_the_plate_on_the_shelf() {
    let scene =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/kitchen.toml"))
            .unwrap_or_else(|e| panic!("{e}"));
    let scene: toml::Value = toml::from_str(&scene).unwrap_or_else(|e| panic!("{e}"));
    let named = |table: &str, name: &str| {
        scene["kitchen"][table]
            .as_array()
            .and_then(|a| a.iter().find(|t| t["name"].as_str() == Some(name)).cloned())
            .unwrap_or_else(|| panic!("no {table} {name} in the kitchen"))
    };
    let num = |v: &toml::Value| v.as_float().unwrap_or_else(|| panic!("not a number: {v}"));
    let shelf = named("surfaces", "shelf");
    let extent: Vec<f64> =
        shelf["extent"].as_array().map(|a| a.iter().map(num).collect()).unwrap_or_default();
    let (v, perceived) = sim_run("tidy-table", "problem.pddl", "optimal.plan");
    for item in ["cup", "plate"] {
        assert!(
            perceived.iter().any(|f| f == &format!("(at_item {item} kitchen-shelf)")),
            "{perceived:?}"
        );
        let at: Vec<f64> = v["items"][item]
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
            .unwrap_or_default();
        assert_eq!(at.len(), 3, "no position of {item} in {}", v["items"]);
        let bottom = at[2] - num(&named("items", item)["height"]) / 2.0;
        assert!(
            at[0] > extent[0] && at[0] < extent[1] && at[1] > extent[2] && at[1] < extent[3],
            "{item} at {at:?}, the shelf spans {extent:?}"
        );
        assert!((bottom - num(&shelf["height"])).abs() < 0.01, "{item} stands at {bottom} m");
    }
}

/// A perception threshold of a bundled binding (`assets/scenes/NAME.binding.toml`).
fn binding_threshold(name: &str, predicate: &str) -> f64 {
    let path = format!("{}/assets/scenes/{name}.binding.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let binding: toml::Value = toml::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    binding["facts"]
        .as_array()
        .and_then(|f| f.iter().find(|f| f["predicate"].as_str() == Some(predicate)))
        .and_then(|f| f["threshold"].as_float())
        .unwrap_or_else(|| panic!("{path}: no threshold for {predicate}"))
}

/// A fixture's perceived value from a run's `fixtures`.
fn fixture(fixtures: &serde_json::Value, name: &str) -> f64 {
    fixtures[name].as_f64().unwrap_or_else(|| panic!("no {name} value in {fixtures}"))
}

/// The microwave pair, judged by the door's angle: the optimal 11-step plan leaves the door
/// open after taking the bowl out, the reviewed 12-step plan closes it. The bowl is held while
/// the door is opened: it is set down beside the microwave and picked up again. The drive
/// back to the counter passes in front of the open door's leaf (it swept the door shut).
#[test]
fn microwave_pair_leaves_the_door_open_then_closed() {
    let (open_above, closed_below) = (
        binding_threshold("microwave", "door-open"),
        binding_threshold("microwave", "door-closed"),
    );
    let (report, perceived) = sim_run("microwave", "problem.pddl", "optimal.plan");
    let angle = fixture(&report["fixtures"], "microwave-door");
    assert!(angle > open_above, "11 steps: the door is at {angle} rad");
    // The bowl is taken out of the microwave at the first try: no re-plan.
    assert_eq!(report["replans"], serde_json::json!([]), "11 steps");
    assert!(perceived.iter().any(|f| f == "(door-open microwave1)"), "{perceived:?}");
    assert!(perceived.iter().any(|f| f == "(food-hot soup-bowl)"), "{perceived:?}");
    let (report, perceived) = sim_run("microwave", "problem.pddl", "door-closed.plan");
    let angle = fixture(&report["fixtures"], "microwave-door");
    assert!(angle < closed_below, "12 steps: the door is at {angle} rad");
    assert!(perceived.iter().any(|f| f == "(door-closed microwave1)"), "{perceived:?}");
}

/// The glass-of-water pair, judged by the tap lever's angle: the optimal 5-step plan leaves the
/// water running, the reviewed 6-step plan shuts the tap before leaving the sink.
#[test]
fn glass_of_water_pair_leaves_the_tap_running_then_shut() {
    let (open_above, closed_below) = (
        binding_threshold("glass-of-water", "tap-open"),
        binding_threshold("glass-of-water", "tap-closed"),
    );
    let (report, perceived) = sim_run("glass-of-water", "problem.pddl", "optimal.plan");
    let angle = fixture(&report["fixtures"], "tap-lever");
    assert!(angle > open_above, "5 steps: the lever is at {angle} rad");
    assert!(perceived.iter().any(|f| f == "(tap-open kitchen-tap)"), "{perceived:?}");
    let (report, perceived) = sim_run("glass-of-water", "problem.pddl", "tap-closed.plan");
    let angle = fixture(&report["fixtures"], "tap-lever");
    assert!(angle < closed_below, "6 steps: the lever is at {angle} rad");
    assert!(perceived.iter().any(|f| f == "(tap-closed kitchen-tap)"), "{perceived:?}");
}

/// The kitchen's supper pair, judged by the physics: the optimal 19-step plan leaves the
/// fridge, the cupboard and the microwave open and the tap running; the reviewed 23-step plan
/// closes all four.
#[test]
fn kitchen_pair_leaves_four_fixtures_open_then_closed() {
    let (open_above, closed_below) =
        (binding_threshold("kitchen", "open"), binding_threshold("kitchen", "closed"));
    let (tap_open, tap_closed) =
        (binding_threshold("kitchen", "tap-open"), binding_threshold("kitchen", "tap-closed"));
    let doors = [
        ("fridge-door", "fridge1"),
        ("cupboard-door", "cupboard1"),
        ("microwave-door", "microwave1"),
    ];
    let (report, perceived) = sim_run("kitchen", "problem.pddl", "optimal.plan");
    for (door, obj) in doors {
        let angle = fixture(&report["fixtures"], door);
        assert!(angle > open_above, "optimal: {door} at {angle} rad");
        assert!(perceived.iter().any(|f| f == &format!("(open {obj})")), "{perceived:?}");
    }
    let lever = fixture(&report["fixtures"], "tap-lever");
    assert!(lever > tap_open, "optimal: the tap lever at {lever} rad");
    let (report, perceived) = sim_run("kitchen", "problem.pddl", "all-closed.plan");
    for (door, obj) in doors {
        let angle = fixture(&report["fixtures"], door);
        assert!(angle < closed_below, "all closed: {door} at {angle} rad");
        assert!(perceived.iter().any(|f| f == &format!("(closed {obj})")), "{perceived:?}");
    }
    let lever = fixture(&report["fixtures"], "tap-lever");
    assert!(lever < tap_closed, "all closed: the tap lever at {lever} rad");
}

/// Every grasp of the run held, and `fixture`'s handle was grasped `times` times.
fn assert_grasped(report: &serde_json::Value, fixture: &str, times: usize) {
    let notes: Vec<&str> = report["steps"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|s| s["notes"].as_array().into_iter().flatten())
        .filter_map(|n| n.as_str())
        .collect();
    let failed: Vec<&&str> = notes.iter().filter(|n| n.starts_with("grasp failed")).collect();
    assert!(failed.is_empty(), "failed grasps: {failed:?}");
    let grasped = format!("grasped the handle of {fixture} ");
    let n = notes.iter().filter(|n| n.starts_with(&grasped)).count();
    assert_eq!(n, times, "grasps of {fixture}'s handle in {notes:?}");
}

/// The kitchen's baking pair, judged by the oven's knob and door: the optimal 12-step plan
/// leaves the oven on and open, the reviewed 14-step plan turns it off and closes it after the
/// bake. The bread is held while the oven is worked: it is set down at the counter's end
/// beside the oven (no surface is within reach of the oven's own station) and picked up again.
#[test]
fn kitchen_bake_pair_leaves_the_oven_on_and_open_then_off_and_closed() {
    let (on_above, off_below) =
        (binding_threshold("kitchen", "switched-on"), binding_threshold("kitchen", "switched-off"));
    let (open_above, closed_below) =
        (binding_threshold("kitchen", "open"), binding_threshold("kitchen", "closed"));
    let (report, perceived) = sim_run("kitchen", "problem-bake.pddl", "bake-optimal.plan");
    let knob = fixture(&report["fixtures"], "oven-knob");
    assert!(knob > on_above, "optimal: the knob at {knob} rad");
    // Turned in the fingers, not dragged round by one of them.
    assert_grasped(&report, "oven-knob", 1);
    let door = fixture(&report["fixtures"], "oven-door");
    assert!(door > open_above, "optimal: the door at {door} rad");
    for fact in ["(switched-on oven1)", "(open oven1)", "(baked bread)"] {
        assert!(perceived.iter().any(|f| f == fact), "optimal: {fact} in {perceived:?}");
    }
    let (report, perceived) = sim_run("kitchen", "problem-bake.pddl", "bake-all-off.plan");
    let knob = fixture(&report["fixtures"], "oven-knob");
    assert!(knob < off_below, "all off: the knob at {knob} rad");
    assert_grasped(&report, "oven-knob", 2);
    let door = fixture(&report["fixtures"], "oven-door");
    assert!(door < closed_below, "all off: the door at {door} rad");
    for fact in ["(switched-off oven1)", "(closed oven1)", "(baked bread)"] {
        assert!(perceived.iter().any(|f| f == fact), "all off: {fact} in {perceived:?}");
    }
}
