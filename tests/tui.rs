//! Snapshot tests of every TUI screen in its states, rendered into ratatui's `TestBackend`.
//! States are reached by feeding messages through `update` (the same path the runtime takes),
//! never by a fake planner. Snapshots live in the top-level `snapshots/` folder.

use std::path::PathBuf;
use std::time::Instant;

use cogent::cache::EntryKind;
use cogent::hybrid::{Branch, Decision, Event, Feedback, PatchProposal};
use cogent::llm::Mode;
use cogent::pddl::patch::{Fix, FixSet, ParamSpec};
use cogent::pddl::Plan;
use cogent::planner::Status;
use cogent::tui::model::*;
use cogent::tui::msg::{JointSample, Msg, Reply, SimSample, SimUpdate};
use cogent::tui::update::{update, Command};
use cogent::tui::view::view;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::backend::TestBackend;
use ratatui::style::Color;
use ratatui::Terminal;

fn render(model: &Model, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("test backend");
    t.draw(|f| view(model, f)).expect("draw");
    t
}

fn snap(name: &str, model: &Model, w: u16, h: u16) {
    let t = render(model, w, h);
    insta::with_settings!({
        snapshot_path => concat!(env!("CARGO_MANIFEST_DIR"), "/snapshots"),
        prepend_module_to_snapshot => false,
        omit_expression => true,
    }, {
        insta::assert_snapshot!(name, t.backend().to_string());
    });
}

fn key(c: char) -> Msg {
    Msg::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
}

fn code(c: KeyCode) -> Msg {
    Msg::Key(KeyEvent::new(c, KeyModifiers::NONE))
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

fn plan(v: &[&str]) -> Plan {
    Plan::from_lines(v).expect("a plan")
}

fn beer_plan() -> Plan {
    plan(&[
        "(move robot counter fridge)",
        "(open-fridge robot fridge)",
        "(pick robot beer fridge)",
        "(move robot fridge counter)",
        "(pick robot opener counter)",
        "(open-beer robot beer opener)",
    ])
}

fn beer_fixed() -> Plan {
    plan(&[
        "(move robot counter fridge)",
        "(open-fridge robot fridge)",
        "(pick robot beer fridge)",
        "(close-fridge robot fridge)",
        "(move robot fridge counter)",
        "(pick robot opener counter)",
        "(open-beer robot beer opener)",
    ])
}

fn catalogue() -> Vec<DomainEntry> {
    let beer = SceneDetail {
        domain_name: "kitchen".into(),
        problem_name: "beer".into(),
        objects: s(&[
            "robot - robot",
            "fridge - fridge",
            "counter - location",
            "beer - bottle",
            "opener - tool",
            "a-very-long-object-name-that-has-to-wrap-somewhere - item",
        ]),
        init: s(&[
            "(at robot counter)",
            "(in beer fridge)",
            "(at opener counter)",
            "(fridge-closed fridge)",
            "(hand-empty robot)",
        ]),
        goal: "(and (holding robot beer) (beer-open beer))".into(),
    };
    vec![
        DomainEntry {
            name: "kitchen".into(),
            domain_path: PathBuf::from("domains/kitchen/domain.pddl"),
            problems: vec![
                ProblemEntry {
                    name: "beer".into(),
                    path: PathBuf::from("domains/kitchen/beer.pddl"),
                    detail: Ok(beer),
                },
                ProblemEntry {
                    name: "broken".into(),
                    path: PathBuf::from("domains/kitchen/broken.pddl"),
                    detail: Err("line 3: expected `(:objects`, found `(:init`".into()),
                },
            ],
        },
        DomainEntry {
            name: "microwave".into(),
            domain_path: PathBuf::from("domains/microwave/domain.pddl"),
            problems: vec![],
        },
    ]
}

fn fresh() -> Model {
    let mut m = Model::new(PathBuf::from("domains"), "offline");
    update(&mut m, Msg::Scenes(Ok(catalogue())));
    m
}

fn beer_feedback() -> Feedback {
    Feedback {
        id: "f1".into(),
        issue: "The fridge is left open".into(),
        reason: "An open fridge wastes energy and spoils food; the plan opened it and never closed it, although a plan exists that closes it and still serves the beer.".into(),
        literal: "(fridge-closed fridge)".into(),
        weight: Some(10),
    }
}

fn microwave_patch() -> PatchProposal {
    PatchProposal {
        id: "p1".into(),
        fixes: FixSet::new(vec![Fix::AddAction {
            name: "turn-on-microwave".into(),
            parameters: vec![
                ParamSpec { name: "?r".into(), ty: "robot".into() },
                ParamSpec { name: "?m".into(), ty: "microwave".into() },
            ],
            precondition: "(and (door-closed ?m) (at ?r microwave-area))".into(),
            effect: "(microwave-on ?m)".into(),
        }]),
        rationale: "Nothing achieves (microwave-on ?m), which heat-food requires: add an action that turns the microwave on.".into(),
        diff: "--- domain.pddl\n+++ domain.pddl (patched)\n@@ -40,6 +40,11 @@\n   (:action close-door\n     :parameters (?r - robot ?m - microwave)\n     :effect (and (door-closed ?m) (not (door-open ?m))))\n+  (:action turn-on-microwave\n+    :parameters (?r - robot ?m - microwave)\n+    :precondition (and (door-closed ?m) (at ?r microwave-area))\n+    :effect (microwave-on ?m))\n-  ; no way to turn it on\n )\n".into(),
        resolves: true,
        plan: plan(&["(open-door robot mw)", "(put robot bowl mw)", "(close-door robot mw)", "(turn-on-microwave robot mw)"]),
    }
}

/// A model that chose kitchen/beer and started a run, fed the loop's first events.
fn solving() -> Model {
    let mut m = fresh();
    update(&mut m, code(KeyCode::Right));
    update(&mut m, code(KeyCode::Enter));
    let cmds = update(&mut m, key('r'));
    assert!(matches!(cmds.as_slice(), [Command::StartSolve { .. }]), "{cmds:?}");
    for e in [
        Event::Signature { signature: "9f2c4e1a77b0d3e5aa01".into(), domain_fp: "fp1".into() },
        Event::CacheLookup { table: EntryKind::Plan, hit: false },
        Event::CacheLookup { table: EntryKind::Flaw, hit: false },
        Event::SolverStarted { purpose: "initial".into(), search: "astar(hmax)".into() },
    ] {
        update(&mut m, Msg::Hybrid(e));
    }
    for i in 0..40u64 {
        update(
            &mut m,
            Msg::Hybrid(Event::SolverProgress {
                expanded: i * 25,
                generated: i * 90,
                evaluated: i * 80,
                best_h: Some(12u64.saturating_sub(i / 4)),
                f_layer: Some(6 + i / 10),
                elapsed_ms: i * 5,
            }),
        );
    }
    m
}

fn finish_initial(m: &mut Model) {
    update(
        m,
        Msg::Hybrid(Event::SolverFinished {
            status: Status::Solved,
            cost: Some(6),
            plan_len: 6,
            expanded: 975,
            ms: 200,
        }),
    );
    update(m, Msg::Hybrid(Event::Branch { branch: Branch::ReviewedFixed }));
    update(
        m,
        Msg::Hybrid(Event::LlmRequest {
            mode: Mode::ReviewCommonsense,
            prompt_sha: "ab12cd34ef56ab12cd34".into(),
            prompt: "review".into(),
        }),
    );
    update(
        m,
        Msg::Hybrid(Event::LlmResponse {
            mode: Mode::ReviewCommonsense,
            model: "offline".into(),
            text: "{}".into(),
            ms: 3,
        }),
    );
}

fn review_pending() -> (Model, std::sync::mpsc::Receiver<Decision>) {
    let mut m = solving();
    finish_initial(&mut m);
    let (reply, rx) = Reply::channel();
    update(
        &mut m,
        Msg::Approval {
            item: ApprovalItem::Feedback {
                feedback: beer_feedback(),
                original: beer_plan(),
                fixed: beer_fixed(),
            },
            reply,
        },
    );
    (m, rx)
}

fn run_cmds(cmds: Vec<Command>) {
    for c in cmds {
        if let Command::Reply { reply, decision, .. } = c {
            reply.send(decision);
        }
    }
}

fn approved() -> Model {
    let (mut m, rx) = review_pending();
    run_cmds(update(&mut m, key('a')));
    assert_eq!(rx.recv().ok(), Some(Decision::Accept));
    update(
        &mut m,
        Msg::Hybrid(Event::Validation { plan: beer_fixed(), valid: true, detail: String::new() }),
    );
    update(
        &mut m,
        Msg::Hybrid(Event::CacheWrite {
            table: EntryKind::Plan,
            signature: "9f2c4e1a77b0d3e5aa01".into(),
        }),
    );
    update(
        &mut m,
        Msg::SolveFinished(Ok(RunSummary {
            branch: Some(Branch::ReviewedFixed),
            plan: beer_fixed(),
            cost: Some(7),
            validated: true,
            llm_calls: 2,
            cache_hit: false,
            explanation: None,
            feedback: vec!["f1".into()],
            fixes: vec![],
            exchanges: vec![],
            sim_unbound: None,
        })),
    );
    m
}

fn patch_pending() -> Model {
    let mut m = solving();
    update(
        &mut m,
        Msg::Hybrid(Event::SolverFinished {
            status: Status::Unsolvable,
            cost: None,
            plan_len: 0,
            expanded: 31,
            ms: 2,
        }),
    );
    update(&mut m, Msg::Hybrid(Event::Branch { branch: Branch::Repaired }));
    let (reply, _rx) = Reply::channel();
    update(&mut m, Msg::Approval { item: ApprovalItem::Patch { patch: microwave_patch() }, reply });
    m
}

fn cache_rows() -> Vec<CacheRow> {
    vec![
        CacheRow {
            table: "known_plans".into(),
            signature: "9f2c4e1a77b0d3e5aa01ffee".into(),
            domain_fp: "3b9d0c".into(),
            source: "llm-fixed".into(),
            model: "offline".into(),
            approved_by: "operator:tui".into(),
            approved_at: "2026-12-13T06:40:00Z".into(),
            summary: "7 steps".into(),
            detail: beer_fixed().lines(),
        },
        CacheRow {
            table: "known_flaws".into(),
            signature: "51aa0e9c3d2b7f10c0de".into(),
            domain_fp: "77ac01".into(),
            source: "gap-analysis".into(),
            model: "offline".into(),
            approved_by: "operator:tui".into(),
            approved_at: "2026-12-13T06:45:00Z".into(),
            summary: "1 fix: add turn-on-microwave".into(),
            detail: s(&[
                "rationale: nothing achieves (microwave-on ?m)",
                "{\"kind\":\"add-action\",\"name\":\"turn-on-microwave\"}",
            ]),
        },
    ]
}

#[test]
fn scenes_empty() {
    let m = Model::new(PathBuf::from("domains"), "offline");
    snap("scenes_empty_80x24", &m, 80, 24);
}

#[test]
fn scenes_picker() {
    let mut m = fresh();
    snap("scenes_domains_80x24", &m, 80, 24);
    update(&mut m, code(KeyCode::Right));
    snap("scenes_beer_120x40", &m, 120, 40);
    update(&mut m, code(KeyCode::Down));
    snap("scenes_unreadable_problem_80x24", &m, 80, 24);
}

#[test]
fn goal_entry_and_parse() {
    let mut m = fresh();
    update(&mut m, code(KeyCode::Right));
    update(&mut m, code(KeyCode::Enter));
    assert_eq!(m.screen, Screen::Goal);
    snap("goal_default_80x24", &m, 80, 24);
    for c in "bring me an open beer".chars() {
        update(&mut m, key(c));
    }
    snap("goal_typing_80x24", &m, 80, 24);
    let cmds = update(&mut m, code(KeyCode::Enter));
    let Some(Command::ParseGoal { text, .. }) = cmds.first() else { panic!("{cmds:?}") };
    assert_eq!(text, "bring me an open beer");
    update(
        &mut m,
        Msg::GoalParsed {
            text: text.clone(),
            result: Ok(s(&["(holding robot beer)", "(beer-open beer)"])),
        },
    );
    update(&mut m, code(KeyCode::Enter));
    assert!(matches!(m.goal.confirmed, Some(GoalChoice::Atoms { .. })));
    snap("goal_confirmed_80x24", &m, 80, 24);
}

#[test]
fn solving_progress() {
    let m = solving();
    assert_eq!(m.run.status, RunStatus::Solving);
    assert_eq!(m.run.history.len(), 40);
    snap("solve_running_80x24", &m, 80, 24);
    snap("solve_running_120x40", &m, 120, 40);
}

#[test]
fn cancel_rejects_pending_and_asks_the_loop_to_stop() {
    let (mut m, rx) = review_pending();
    let cmds = update(&mut m, key('c'));
    assert!(cmds.iter().any(|c| matches!(c, Command::CancelSolve)));
    run_cmds(cmds);
    assert_eq!(rx.recv().ok(), Some(Decision::Reject));
    assert_eq!(m.run.status, RunStatus::Cancelling);
}

#[test]
fn review_pane() {
    let (mut m, _rx) = review_pending();
    assert_eq!(m.screen, Screen::Review);
    snap("review_pending_80x24", &m, 80, 24);
    snap("review_pending_120x40", &m, 120, 40);
    update(&mut m, key('e'));
    for _ in 0.."fridge)".len() {
        update(&mut m, code(KeyCode::Backspace));
    }
    for c in "fridge1)".chars() {
        update(&mut m, key(c));
    }
    snap("review_editing_80x24", &m, 80, 24);
    let cmds = update(&mut m, code(KeyCode::Enter));
    let Some(Command::Reply { decision, .. }) = cmds.first() else { panic!("{cmds:?}") };
    assert_eq!(
        decision,
        &Decision::Edit { literal: "(fridge-closed fridge1)".into(), weight: Some(10) }
    );
}

#[test]
fn approved_plan() {
    let mut m = approved();
    assert_eq!(m.screen, Screen::Plan);
    snap("plan_approved_80x24", &m, 80, 24);
    update(&mut m, key('5'));
    snap("review_history_80x24", &m, 80, 24);
}

#[test]
fn plan_pending_approval() {
    let mut m = solving();
    let (reply, _rx) = Reply::channel();
    update(
        &mut m,
        Msg::Approval {
            item: ApprovalItem::Plan { plan: beer_fixed(), branch: Branch::ReviewedOk },
            reply,
        },
    );
    assert_eq!(m.screen, Screen::Plan);
    snap("plan_pending_80x24", &m, 80, 24);
}

#[test]
fn patch_pane() {
    let m = patch_pending();
    assert_eq!(m.screen, Screen::Patch);
    snap("patch_pending_80x24", &m, 80, 24);
    snap("patch_pending_120x40", &m, 120, 40);
}

#[test]
fn diff_is_coloured() {
    let m = patch_pending();
    let t = render(&m, 120, 40);
    let buf = t.backend().buffer();
    let find = |needle: &str| {
        (0..buf.area.height).find_map(|y| {
            let row: String =
                (0..buf.area.width).map(|x| buf[(x, y)].symbol().to_string()).collect();
            row.find(needle).map(|col| {
                let x = row[..col].chars().count() as u16;
                (x, y)
            })
        })
    };
    let (x, y) = find("+  (:action turn-on-microwave").expect("added line on screen");
    assert_eq!(buf[(x, y)].fg, Color::Green, "added lines are green");
    let (x, y) = find("-  ; no way").expect("removed line on screen");
    assert_eq!(buf[(x, y)].fg, Color::Red, "removed lines are red");
    let (x, y) = find("@@ -40,6").expect("hunk header on screen");
    assert_eq!(buf[(x, y)].fg, Color::Cyan, "hunk headers are cyan");
}

#[test]
fn error_state() {
    let mut m = solving();
    update(
        &mut m,
        Msg::SolveFinished(Err("problem.pddl:7:3: unknown object `fridge2` in (:init)".into())),
    );
    update(&mut m, key('4'));
    snap("plan_error_80x24", &m, 80, 24);
    update(&mut m, key('3'));
    snap("solve_error_80x24", &m, 80, 24);
}

fn microwave_explanation() -> serde_json::Value {
    let (d, p) = cogent::pddl::load_files(
        std::path::Path::new("domains/microwave-flawed/domain.pddl"),
        std::path::Path::new("domains/microwave-flawed/problem.pddl"),
    )
    .expect("bundled");
    serde_json::to_value(cogent::ground::explain::explain(&d, &p)).expect("json")
}

#[test]
fn unsolvable_with_explanation() {
    let mut m = solving();
    update(
        &mut m,
        Msg::SolveFinished(Ok(RunSummary {
            branch: Some(Branch::Unsolvable),
            plan: Plan::default(),
            cost: None,
            validated: false,
            llm_calls: 1,
            cache_hit: false,
            // The planner's real explanation of the bundled flawed microwave.
            explanation: Some(microwave_explanation()),
            ..Default::default()
        })),
    );
    snap("plan_unsolvable_80x24", &m, 80, 24);
}

#[test]
fn cache_browser() {
    let mut m = fresh();
    m.cache.path = Some("/tmp/cogent/cache.sqlite".into());
    let cmds = update(&mut m, key('7'));
    assert!(matches!(cmds.as_slice(), [Command::LoadCache]));
    snap("cache_loading_80x24", &m, 80, 24);
    update(&mut m, Msg::Cache(Ok(vec![])));
    snap("cache_empty_80x24", &m, 80, 24);
    update(&mut m, Msg::Cache(Ok(cache_rows())));
    snap("cache_browser_80x24", &m, 80, 24);
    update(&mut m, code(KeyCode::Down));
    update(&mut m, code(KeyCode::Enter));
    snap("cache_inspect_flaw_120x40", &m, 120, 40);
    assert!(update(&mut m, key('d')).is_empty());
    snap("cache_confirm_delete_80x24", &m, 80, 24);
    let cmds = update(&mut m, key('y'));
    let Some(Command::DeleteCacheEntry { table, signature }) = cmds.first() else {
        panic!("{cmds:?}")
    };
    assert_eq!((table.as_str(), signature.as_str()), ("known_flaws", "51aa0e9c3d2b7f10c0de"));
    // Any other key keeps the entry.
    update(&mut m, key('d'));
    assert!(update(&mut m, key('n')).is_empty());
    assert_eq!(m.cache.confirm_delete, None);
}

fn sim_sample(t: f64) -> SimSample {
    let names = [
        "panda_joint1",
        "panda_joint2",
        "panda_joint3",
        "panda_joint4",
        "panda_joint5",
        "panda_joint6",
        "panda_joint7",
    ];
    let limits = [
        (-2.8973, 2.8973),
        (-1.7628, 1.7628),
        (-2.8973, 2.8973),
        (-3.0718, -0.0698),
        (-2.8973, 2.8973),
        (-0.0175, 3.7525),
        (-2.8973, 2.8973),
    ];
    let joints = names
        .iter()
        .zip(limits)
        .enumerate()
        .map(|(i, (n, (lo, hi)))| JointSample {
            name: n.to_string(),
            position: lo + (hi - lo) * (0.1 + 0.12 * i as f64 + 0.001 * t),
            min: lo,
            max: hi,
            velocity: 0.2 * ((i as f64 + t) * 0.7).sin(),
            effort: 1.0,
        })
        .collect();
    SimSample {
        joints,
        gripper: Some(JointSample {
            name: "gripper".into(),
            position: 0.031,
            min: 0.0,
            max: 0.08,
            velocity: 0.01,
            effort: 0.0,
        }),
        step: Some(3),
        action: Some("(close-fridge robot fridge)".into()),
        progress: 0.42,
        sim_time: 12.5 + t * 0.01,
        real_time_factor: Some(0.98),
    }
}

#[test]
fn sim_running() {
    let mut m = approved();
    let cmds = update(&mut m, key('s'));
    assert!(matches!(cmds.as_slice(), [Command::StartSim { plan }] if plan.len() == 7));
    update(&mut m, Msg::Sim(SimUpdate::Started { mcap_path: Some("runs/beer-0001.mcap".into()) }));
    for t in 0..30 {
        update(&mut m, Msg::Sim(SimUpdate::Sample(sim_sample(t as f64))));
    }
    update(&mut m, key('8'));
    snap("sim_running_80x24", &m, 80, 24);
    snap("sim_running_120x40", &m, 120, 40);
    update(&mut m, key('4'));
    snap("plan_sim_step_80x24", &m, 80, 24);
}

#[test]
fn log_and_help() {
    let mut m = approved();
    update(&mut m, key('9'));
    snap("log_80x24", &m, 80, 24);
    update(&mut m, key('?'));
    assert!(m.help);
    snap("help_overlay_log_80x24", &m, 80, 24);
    update(&mut m, key('x'));
    assert!(!m.help, "any key closes the help");
}

#[test]
fn too_small_terminal() {
    let m = approved();
    snap("too_small_60x20", &m, 60, 20);
    let t = render(&m, 79, 24);
    assert!(t.backend().to_string().contains("Terminal too small"));
    let t = render(&m, 80, 24);
    assert!(!t.backend().to_string().contains("Terminal too small"));
}

#[test]
fn long_content_scrolls() {
    let mut m = approved();
    let long = Plan::from_lines(
        &(0..200).map(|i| format!("(move robot place-{i} place-{})", i + 1)).collect::<Vec<_>>(),
    )
    .expect("a plan");
    if let Some(s) = m.run.summary.as_mut() {
        s.plan = long;
    }
    let top = render(&m, 80, 24).backend().to_string();
    assert!(top.contains("place-0 "));
    for _ in 0..3 {
        update(&mut m, code(KeyCode::PageDown));
    }
    let down = render(&m, 80, 24).backend().to_string();
    assert!(!down.contains("place-0 ") && down.contains("place-30 "), "{down}");
    update(&mut m, code(KeyCode::End));
    let end = render(&m, 80, 24).backend().to_string();
    assert!(end.contains("place-199 "), "the last step stays reachable: {end}");
}

/// Frame time at 120×40 and the cost of handling a key (targets: < 5 ms, < 50 ms).
#[test]
fn performance() {
    let mut m = approved();
    let mut t = Terminal::new(TestBackend::new(120, 40)).expect("backend");
    let screens = ['1', '3', '4', '5', '6', '7', '8', '9'];
    let n = 200;
    let start = Instant::now();
    for i in 0..n {
        update(&mut m, key(screens[i % screens.len()]));
        t.draw(|f| view(&m, f)).expect("draw");
    }
    let per_frame = start.elapsed().as_secs_f64() * 1000.0 / n as f64;
    let start = Instant::now();
    for i in 0..10_000 {
        update(&mut m, key(screens[i % screens.len()]));
    }
    let per_key = start.elapsed().as_secs_f64() * 1000.0 / 10_000.0;
    println!("frame at 120x40: {per_frame:.3} ms; key handling: {per_key:.4} ms");
    // Debug builds are several times slower than release; the bounds are the targets × 10.
    assert!(per_frame < 50.0, "frame took {per_frame} ms");
    assert!(per_key < 5.0, "key took {per_key} ms");
}

#[test]
fn bundled_domains_load_into_the_picker() {
    // Tests run in the package root; a relative path keeps snapshots machine-independent.
    let root = PathBuf::from("domains");
    let domains = cogent::tui::scenes::load_catalogue(&root).expect("domains/ reads");
    let names: Vec<&str> = domains.iter().map(|d| d.name.as_str()).collect();
    assert!(names.contains(&"beer") && names.contains(&"microwave-flawed"), "{names:?}");
    for d in &domains {
        for p in &d.problems {
            assert!(p.detail.is_ok(), "{}/{}: {:?}", d.name, p.name, p.detail);
        }
    }
    let beer = domains.iter().find(|d| d.name == "beer").expect("beer");
    assert_eq!(beer.problems.first().map(|p| p.name.as_str()), Some("problem"));
    let mut m = Model::new(PathBuf::from("domains"), "offline");
    update(&mut m, Msg::Scenes(Ok(domains)));
    update(&mut m, key('R'));
    snap("scenes_bundled_80x24", &m, 80, 24);
    update(&mut m, code(KeyCode::Right));
    snap("scenes_bundled_beer_120x40", &m, 120, 40);
}

/// The real binary in a pseudo-terminal: it opens on the scene picker over the bundled domains,
/// answers keys, and quits cleanly with the terminal restored.
#[test]
fn pty_opens_the_picker_and_quits() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut p = spawn_tui(&dir.path().join("cache.sqlite"), dir.path());
    p.wait_for("Domains (9)");
    p.wait_for("beer-from-fridge");
    p.send("?");
    p.wait_for("Keys (any key closes)");
    p.send("x");
    p.send("q");
    let status = p.wait_exit();
    assert!(
        matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 0)),
        "exit status {status:?}"
    );
    // The run was recorded: one session file with a header and the quit input.
    let files: Vec<_> = std::fs::read_dir(dir.path())
        .expect("sessions")
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "jsonl"))
        .collect();
    assert_eq!(files.len(), 1, "one session file");
    let s = cogent::session::read_session(&files[0].path()).expect("readable session");
    assert!(s
        .records
        .iter()
        .any(|r| matches!(r, cogent::session::Record::Input { what, .. } if what == "quit")));
}

/// A minimal terminal screen for the pseudo-terminal tests: cursor moves, clears and text (what
/// ratatui's crossterm backend emits), so needles are matched against what is *shown*, not
/// against the byte stream (which only carries the cells that changed).
struct VtScreen {
    grid: Vec<Vec<char>>,
    row: usize,
    col: usize,
    pending: Vec<u8>,
}

impl VtScreen {
    fn new(w: usize, h: usize) -> Self {
        VtScreen { grid: vec![vec![' '; w]; h], row: 0, col: 0, pending: vec![] }
    }

    fn text(&self) -> String {
        self.grid.iter().map(|r| r.iter().collect::<String>()).collect::<Vec<_>>().join("\n")
    }

    fn put(&mut self, c: char) {
        if let Some(cell) = self.grid.get_mut(self.row).and_then(|r| r.get_mut(self.col)) {
            *cell = c;
        }
        self.col += 1;
    }

    fn feed(&mut self, bytes: &[u8]) {
        self.pending.extend_from_slice(bytes);
        let valid = match std::str::from_utf8(&self.pending) {
            Ok(s) => s.len(),
            Err(e) => e.valid_up_to(),
        };
        let text: String = String::from_utf8_lossy(&self.pending[..valid]).into_owned();
        let chars: Vec<char> = text.chars().collect();
        let mut i = 0;
        let mut consumed_chars = chars.len();
        while i < chars.len() {
            let c = chars[i];
            if c == '\x1b' {
                match chars.get(i + 1) {
                    None => {
                        consumed_chars = i;
                        break;
                    }
                    Some('[') => {
                        let mut j = i + 2;
                        while j < chars.len() && !('\x40'..='\x7e').contains(&chars[j]) {
                            j += 1;
                        }
                        if j >= chars.len() {
                            consumed_chars = i;
                            break;
                        }
                        let params: String = chars[i + 2..j].iter().collect();
                        self.csi(&params, chars[j]);
                        i = j + 1;
                    }
                    Some(_) => i += 2,
                }
                continue;
            }
            match c {
                '\r' => self.col = 0,
                '\n' => self.row += 1,
                c if !c.is_control() => self.put(c),
                _ => {}
            }
            i += 1;
        }
        let consumed_bytes: usize = chars[..consumed_chars].iter().map(|c| c.len_utf8()).sum();
        self.pending.drain(..consumed_bytes);
    }

    fn csi(&mut self, params: &str, fin: char) {
        let nums: Vec<usize> =
            params.trim_start_matches('?').split(';').map(|p| p.parse().unwrap_or(0)).collect();
        let n = |i: usize| nums.get(i).copied().filter(|v| *v > 0).unwrap_or(1);
        match fin {
            'H' | 'f' => {
                self.row = n(0) - 1;
                self.col = n(1) - 1;
            }
            'J' => {
                for r in self.grid.iter_mut() {
                    r.iter_mut().for_each(|c| *c = ' ');
                }
            }
            'K' => {
                let col = self.col;
                if let Some(r) = self.grid.get_mut(self.row) {
                    r.iter_mut().skip(col).for_each(|c| *c = ' ');
                }
            }
            'A' => self.row = self.row.saturating_sub(n(0)),
            'B' => self.row += n(0),
            'C' => self.col += n(0),
            'D' => self.col = self.col.saturating_sub(n(0)),
            'G' => self.col = n(0) - 1,
            _ => {}
        }
    }
}

/// The TUI in a pseudo-terminal with the screen it shows.
struct Pty {
    session: expectrl::session::OsSession,
    screen: VtScreen,
}

impl Pty {
    fn send(&mut self, s: &str) {
        use expectrl::Expect;
        self.session.send(s).expect("send to the pty");
    }

    /// Waits until `needle` is on screen (60 s), panicking with the screen otherwise.
    fn wait_for(&mut self, needle: &str) {
        let deadline = Instant::now() + std::time::Duration::from_secs(60);
        let mut buf = [0u8; 65536];
        loop {
            if self.screen.text().contains(needle) {
                return;
            }
            match self.session.try_read(&mut buf) {
                Ok(0) => std::thread::sleep(std::time::Duration::from_millis(20)),
                Ok(n) => self.screen.feed(&buf[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    std::thread::sleep(std::time::Duration::from_millis(20))
                }
                Err(e) => panic!("reading the pty: {e}\n{}", self.screen.text()),
            }
            assert!(
                Instant::now() < deadline,
                "`{needle}` never appeared; the screen:\n{}",
                self.screen.text()
            );
        }
    }

    fn wait_exit(&mut self) -> expectrl::process::unix::WaitStatus {
        self.session.get_process_mut().wait().expect("wait")
    }
}

fn spawn_tui(cache: &std::path::Path, sessions: &std::path::Path) -> Pty {
    use expectrl::Session;
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_cogent"));
    cmd.args(["tui", "--domains", "domains", "--llm", "offline", "--cache"])
        .arg(cache)
        .arg("--sessions")
        .arg(sessions)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("TERM", "xterm-256color");
    let mut session = Session::spawn(cmd).expect("spawn in a pty");
    session.get_process_mut().set_window_size(120, 40).expect("window size");
    Pty { session, screen: VtScreen::new(120, 40) }
}

fn type_goal_and_run(p: &mut Pty) {
    p.wait_for("Domains (9)");
    // beer is the first domain: Enter focuses its problems, Enter chooses `problem`.
    p.send("\r");
    p.send("\r");
    p.wait_for("Goal in plain words");
    p.send("open the beer bottle");
    p.wait_for("open the beer bottle");
    p.send("\r");
    p.wait_for("Parsed into 1 goal atom:");
    p.wait_for("  (bottle-open beer-bottle)  ");
    p.send("\r");
    p.wait_for("goal confirmed");
    p.send("r");
}

/// The real binary in a pseudo-terminal, end to end: pick beer, type a goal, run the hybrid loop
/// with the offline provider, accept the fridge feedback, see the validated plan and the cache
/// entry; reopen and the same task hits the cache with no LLM call.
#[test]
fn pty_beer_review_accept_then_cache_hit() {
    use cogent::session::replay::recorded_runs;
    let dir = tempfile::tempdir().expect("tempdir");
    let cache = dir.path().join("cache.sqlite");
    let sessions = dir.path().join("sessions");

    let mut p = spawn_tui(&cache, &sessions);
    type_goal_and_run(&mut p);
    p.wait_for("Review: commonsense feedback");
    p.wait_for("(fridge-closed)");
    p.send("a");
    p.wait_for("reviewed-fixed");
    p.wait_for("✓ validated");
    p.send("7");
    p.wait_for("llm-fixed");
    p.send("q");
    let status = p.wait_exit();
    assert!(matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 0)), "{status:?}");

    let c = cogent::cache::Cache::open(&cache).expect("cache");
    let export = c.export().expect("export");
    assert_eq!(export.plans.len(), 1, "one approved plan");
    let plan = &export.plans[0];
    assert!(plan.plan.iter().any(|s| s.action == "close-fridge"), "{:?}", plan.plan);
    assert!(plan.approved_by.starts_with("operator:"), "{}", plan.approved_by);

    // Reopen: the same task is answered from the cache.
    let mut p = spawn_tui(&cache, &sessions);
    type_goal_and_run(&mut p);
    p.wait_for("cached-plan");
    p.wait_for("0 LLM calls, cache hit");
    p.send("q");
    let status = p.wait_exit();
    assert!(matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 0)), "{status:?}");

    // Both runs were recorded.
    let mut files: Vec<_> =
        std::fs::read_dir(&sessions).expect("sessions").flatten().map(|e| e.path()).collect();
    files.sort();
    assert_eq!(files.len(), 2);
    // Names sort chronologically (millisecond timestamps).
    let first = cogent::session::read_session(&files[0]).expect("session");
    let runs = recorded_runs(&first).expect("runs");
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0].decisions.len(), 1);
    assert_eq!(runs[0].decisions[0].decision, Decision::Accept);
    assert!(runs[0].exchanges.len() >= 2, "review and fixed-plan exchanges");
    assert!(matches!(&runs[0].result, Some(Ok(o)) if o.branch == Branch::ReviewedFixed));

    // The second session was recorded on a populated cache: its run read the approved plan. It
    // records that read, and replays on an empty cache (replay never opens the user's).
    let second = cogent::session::read_session(&files[1]).expect("session");
    let runs = recorded_runs(&second).expect("runs");
    let read = runs[0].cache_read.as_ref().expect("the cache read is recorded");
    assert_eq!(read.plans.len(), 1, "the run read the approved plan");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cogent"))
        .arg("replay")
        .arg(&files[1])
        .env("COGENT_CACHE", dir.path().join("empty.sqlite"))
        .output()
        .expect("replay");
    let so = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{so}{}", String::from_utf8_lossy(&out.stderr));
    assert!(so.contains("cached-plan") && so.contains("every outcome matches"), "{so}");
    assert!(!dir.path().join("empty.sqlite").exists(), "replay touched no cache file");
}

/// The flawed microwave in the pseudo-terminal: proved unsolvable, the repair's diff is shown,
/// the operator accepts it, accepts the review's feedback on the repaired plan (the door), and
/// the known flaw and the reviewed plan are in the cache.
#[test]
fn pty_microwave_patch_accept_caches_the_flaw() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cache = dir.path().join("cache.sqlite");
    let mut p = spawn_tui(&cache, &dir.path().join("sessions"));
    p.wait_for("Domains (9)");
    p.wait_for("microwave-flawed");
    // beer, cube-black-dot, cube-black-dot-large, cube-tabletop, glass-of-water, kitchen,
    // microwave, microwave-flawed.
    for _ in 0..7 {
        p.send("\x1b[B");
    }
    p.wait_for("▶ microwave-flawed");
    p.send("r");
    p.wait_for("domain repair");
    p.wait_for("re-solved and validated");
    p.send("a");
    // The repaired plan is reviewed in turn: it leaves the microwave door open.
    p.wait_for("Review: commonsense feedback");
    p.wait_for("(door-closed microwave1)");
    p.send("a");
    p.wait_for("Branch repaired");
    p.wait_for("✓ validated");
    // w writes the final plan and the patched domain into a folder the operator names.
    let saved = dir.path().join("saved");
    p.send("w");
    p.wait_for("write to:");
    p.send("\x15");
    p.send(&saved.display().to_string());
    p.send("\r");
    let deadline = Instant::now() + std::time::Duration::from_secs(30);
    while !saved.join("problem.pddl").exists() && Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let domain = std::fs::read_to_string(saved.join("domain.pddl")).expect("patched domain");
    assert!(domain.contains("turn-on-microwave"), "{domain}");
    let plan = std::fs::read_to_string(saved.join("plan.ipc")).expect("plan");
    let (d, pr) = cogent::pddl::load_files(&saved.join("domain.pddl"), &saved.join("problem.pddl"))
        .expect("loads");
    let steps = cogent::validate::parse_plan(&plan).expect("plan parses");
    assert!(
        cogent::validate::validate(&d, &pr, &steps).valid,
        "the saved plan is valid on the saved domain"
    );
    p.send("q");
    let status = p.wait_exit();
    assert!(matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 0)), "{status:?}");
    let export = cogent::cache::Cache::open(&cache).expect("cache").export().expect("export");
    assert_eq!(export.flaws.len(), 1, "the approved repair is a known flaw");
    assert!(!export.flaws[0].fixes.fixes.is_empty());
    assert_eq!(export.plans.len(), 1, "the reviewed plan of the patched domain");
    assert!(export.plans[0].plan.iter().any(|s| s.action == "close-door"), "{:?}", export.plans);
}

/// Skips loudly in a user's copy; fails under `CI=true`, where the check must run.
fn skip_or_fail(why: &str) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("cannot run under CI: {why}");
    }
    eprintln!("SKIPPED: {why}");
}

/// The newcomer's first command, `cogent` with no flags in a checkout, then `git status`: the
/// TUI records into the user's data directory (`cogent/sessions/`), never into the checkout, so
/// the tree stays clean. Run in a fresh clone of this repository with a private home.
#[test]
fn pty_bare_cogent_leaves_the_checkout_clean() {
    use expectrl::Session;
    let tmp = tempfile::tempdir().expect("tempdir");
    let clone = tmp.path().join("clone");
    let git = |dir: &std::path::Path, args: &[&str]| {
        std::process::Command::new("git").args(args).current_dir(dir).output()
    };
    match git(std::path::Path::new(env!("CARGO_MANIFEST_DIR")), &["rev-parse", "--git-dir"]) {
        Ok(o) if o.status.success() => {}
        _ => return skip_or_fail("no git, or this copy is not a git checkout"),
    }
    let cloned = std::process::Command::new("git")
        .args(["clone", "--quiet", "--local", env!("CARGO_MANIFEST_DIR")])
        .arg(&clone)
        .output()
        .expect("git clone");
    assert!(cloned.status.success(), "{}", String::from_utf8_lossy(&cloned.stderr));
    let home = tmp.path().join("home");
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_cogent"));
    cmd.current_dir(&clone)
        .env("TERM", "xterm-256color")
        .env("HOME", &home)
        .env("XDG_DATA_HOME", home.join("data"))
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env_remove("COGENT_SESSIONS")
        .env_remove("COGENT_CACHE")
        .env_remove("COGENT_DOMAINS")
        .env_remove("COGENT_LLM");
    let mut session = Session::spawn(cmd).expect("spawn in a pty");
    session.get_process_mut().set_window_size(120, 40).expect("window size");
    let mut p = Pty { session, screen: VtScreen::new(120, 40) };
    p.wait_for("Domains (");
    // beer/problem with its own goal: the review proposes closing the fridge; accept, quit.
    p.send("\r");
    p.send("\r");
    p.wait_for("Goal in plain words");
    p.send("r");
    p.wait_for("Review: commonsense feedback");
    p.send("a");
    p.wait_for("✓ validated");
    // The kitchen binds the beer domain: the Plan screen offers the simulator (not run here).
    p.wait_for("s executes the plan in the simulator");
    p.send("8");
    p.wait_for("Sim");
    p.send("4");
    p.send("q");
    let status = p.wait_exit();
    assert!(matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 0)), "{status:?}");
    let porcelain = git(&clone, &["status", "--porcelain", "--untracked-files=all", "--ignored"])
        .expect("git status");
    let porcelain = String::from_utf8_lossy(&porcelain.stdout).into_owned();
    assert_eq!(porcelain, "", "running the TUI changed the checkout");
    let recorded: Vec<_> = std::fs::read_dir(home.join("data/cogent/sessions"))
        .expect("sessions in the data directory")
        .flatten()
        .collect();
    assert_eq!(recorded.len(), 1, "one session recorded in the data directory");
    let session = cogent::session::read_session(&recorded[0].path()).expect("session");
    assert!(
        !session
            .records
            .iter()
            .any(|r| matches!(r, cogent::session::Record::Input { what, .. } if what == "sim")),
        "s started no simulation"
    );
    assert!(home.join("data/cogent/cache.sqlite").exists(), "the cache in the data directory");
}

/// A model request in flight shows the transport's live wait line in the status bar until the
/// reply arrives.
#[test]
fn waiting_for_the_model_is_shown_live() {
    let mut m = solving();
    update(&mut m, Msg::Waiting("waiting for the model (attempt 2 of 3, 37 s)".into()));
    let t = render(&m, 120, 40);
    assert!(t.backend().to_string().contains("waiting for the model (attempt 2 of 3, 37 s)"));
    update(
        &mut m,
        Msg::Hybrid(Event::LlmResponse {
            mode: cogent::llm::Mode::ReviewCommonsense,
            model: "m".into(),
            text: "{}".into(),
            ms: 1,
        }),
    );
    let t = render(&m, 120, 40);
    assert!(!t.backend().to_string().contains("waiting for the model"));
}

fn ctrl_key(c: char) -> Msg {
    Msg::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::CONTROL))
}

fn typed(m: &mut Model, text: &str) {
    for c in text.chars() {
        update(m, key(c));
    }
}

/// On the Goal screen typing starts editing at once (the letters are not commands), and
/// Ctrl-U clears the field.
#[test]
fn goal_typing_starts_editing_and_ctrl_u_clears() {
    let mut m = fresh();
    update(&mut m, code(KeyCode::Right));
    update(&mut m, code(KeyCode::Enter));
    assert_eq!(m.screen, Screen::Goal);
    typed(&mut m, "put cube a on platform b");
    assert_eq!(m.goal.text, "put cube a on platform b");
    assert!(m.goal.editing);
    update(&mut m, ctrl_key('u'));
    assert_eq!(m.goal.text, "");
    // Esc stops typing; r then runs the problem's own goal.
    update(&mut m, code(KeyCode::Esc));
    let cmds = update(&mut m, key('r'));
    assert!(matches!(cmds.as_slice(), [Command::StartSolve { goal: GoalChoice::ProblemGoal, .. }]));
}

/// `r` on a newly highlighted scene runs it with its own goal, not the goal typed for another
/// scene, and the status bar names the highlighted scene.
#[test]
fn r_on_another_scene_uses_its_own_goal() {
    let mut m = fresh();
    update(&mut m, code(KeyCode::Right));
    update(&mut m, code(KeyCode::Enter));
    typed(&mut m, "open the beer");
    update(&mut m, code(KeyCode::Enter));
    update(
        &mut m,
        Msg::GoalParsed {
            text: "open the beer".into(),
            result: Ok(vec!["(beer-open beer)".into()]),
        },
    );
    update(&mut m, code(KeyCode::Enter));
    assert!(matches!(m.goal.confirmed, Some(GoalChoice::Atoms { .. })));
    update(&mut m, key('1'));
    update(&mut m, code(KeyCode::Down));
    let t = render(&m, 120, 40).backend().to_string();
    let status = t.lines().last().unwrap_or_default().to_string();
    assert!(status.contains("kitchen/broken"), "{status}");
    let cmds = update(&mut m, key('r'));
    match cmds.as_slice() {
        [Command::StartSolve { scene, goal }] => {
            assert_eq!(scene.label, "kitchen/broken");
            assert_eq!(goal, &GoalChoice::ProblemGoal);
        }
        other => panic!("{other:?}"),
    }
}

/// `q` asks first while an approval is pending; any other key stays; `q` again quits and the
/// pending item is rejected.
#[test]
fn q_asks_while_an_approval_is_pending() {
    let (mut m, rx) = review_pending();
    assert!(update(&mut m, key('q')).is_empty());
    assert!(!m.quit && m.pending.is_some());
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("awaits your answer"), "{t}");
    update(&mut m, key('x'));
    assert!(!m.quit && m.pending.is_some(), "x after q only cancels the question");
    update(&mut m, key('q'));
    let cmds = update(&mut m, key('q'));
    assert!(m.quit);
    run_cmds(cmds);
    assert_eq!(rx.try_recv().ok(), Some(Decision::Reject));
}

/// A rejected item can be offered again with `u`, and `A` accepts this and every further item.
#[test]
fn u_reoffers_a_rejected_item_and_accept_all_accepts_the_rest() {
    let (mut m, _rx) = review_pending();
    update(
        &mut m,
        Msg::Hybrid(Event::Signature { signature: "sig".into(), domain_fp: "fp".into() }),
    );
    let cmds = update(&mut m, key('x'));
    run_cmds(cmds);
    let cmds = update(&mut m, key('u'));
    match cmds.as_slice() {
        [Command::Unreject { signature, key }] => {
            assert_eq!(signature, "sig");
            assert_eq!(key, &beer_feedback().literal);
        }
        other => panic!("{other:?}"),
    }
    assert!(update(&mut m, key('u')).is_empty(), "offered once");
    // Accept all: the next approval is answered without asking.
    let (reply, rx) = Reply::channel();
    update(
        &mut m,
        Msg::Approval {
            item: ApprovalItem::Feedback {
                feedback: beer_feedback(),
                original: beer_plan(),
                fixed: beer_fixed(),
            },
            reply,
        },
    );
    run_cmds(update(&mut m, key('A')));
    assert_eq!(rx.try_recv().ok(), Some(Decision::Accept));
    let (reply, rx) = Reply::channel();
    let cmds = update(
        &mut m,
        Msg::Approval { item: ApprovalItem::Patch { patch: microwave_patch() }, reply },
    );
    run_cmds(cmds);
    assert_eq!(rx.try_recv().ok(), Some(Decision::Accept), "accepted without asking");
    assert!(m.pending.is_none());
}

/// The Log follows its tail even when lines wrap: the newest entry is on screen.
#[test]
fn log_follows_the_tail() {
    let mut m = fresh();
    for i in 0..80 {
        update(&mut m, Msg::Log(format!("entry {i} {}", "long words that wrap ".repeat(6))));
    }
    update(&mut m, Msg::Log("the newest entry".into()));
    update(&mut m, key('9'));
    let t = render(&m, 80, 24).backend().to_string();
    assert!(t.contains("the newest entry"), "{t}");
    update(&mut m, code(KeyCode::PageUp));
    update(&mut m, code(KeyCode::End));
    assert!(render(&m, 80, 24).backend().to_string().contains("the newest entry"));
}

/// Wording: one atom, one call; and a parsed goal that already holds is said to.
#[test]
fn wording_and_goals_that_already_hold() {
    let mut m = fresh();
    update(&mut m, code(KeyCode::Right));
    update(&mut m, code(KeyCode::Enter));
    typed(&mut m, "beer in the fridge");
    update(&mut m, code(KeyCode::Enter));
    let text = "beer in the fridge".to_string();
    update(
        &mut m,
        Msg::GoalParsed { text: text.clone(), result: Ok(vec!["(in beer fridge)".into()]) },
    );
    update(&mut m, Msg::GoalAlreadyHolds { text, atoms: vec!["(in beer fridge)".into()] });
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("Parsed into 1 goal atom:"), "{t}");
    assert!(t.contains("already holds in the initial state"), "{t}");
    let m = approved();
    let t = render(&m, 120, 40).backend().to_string();
    assert!(!t.contains("1 LLM calls") && !t.contains("1 goal atoms"), "{t}");
}

/// The Unsolvable screen shows the real explanation (from the planner, on the bundled flawed
/// microwave) as text, with the JSON one key away.
#[test]
fn unsolvable_explanation_is_text_with_json_on_j() {
    let (d, p) = cogent::pddl::load_files(
        std::path::Path::new("domains/microwave-flawed/domain.pddl"),
        std::path::Path::new("domains/microwave-flawed/problem.pddl"),
    )
    .expect("bundled");
    let e = cogent::ground::explain::explain(&d, &p);
    let mut m = solving();
    update(
        &mut m,
        Msg::SolveFinished(Ok(RunSummary {
            branch: Some(Branch::Unsolvable),
            explanation: Some(serde_json::to_value(&e).expect("json")),
            ..Default::default()
        })),
    );
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("Goal atoms that cannot be reached"), "{t}");
    assert!(t.contains("(food-hot soup-bowl)"), "{t}");
    assert!(t.contains("microwave-on  (needed by wait-finish)"), "{t}");
    assert!(!t.contains("\"blocked_actions\""), "{t}");
    update(&mut m, key('J'));
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("\"blocked_actions\""), "{t}");
}

// ---- The camera as a scene source --------------------------------------------------------

fn cube_catalogue() -> Vec<DomainEntry> {
    vec![cogent::tui::scenes::single_scene(
        std::path::Path::new("domains/cube-tabletop/domain.pddl"),
        std::path::Path::new("domains/cube-tabletop/problem.pddl"),
    )]
}

/// A look through the cube tabletop's overview camera with the offline pixel reader (the real
/// renderer and reader, as the runtime runs them).
fn look(scene: &SceneRef, seed: Option<u64>) -> cogent::tui::perception::Seen {
    let provider = cogent::commonsense::provider::Offline::new();
    cogent::tui::see::look(scene, seed, &provider).expect("the camera reads")
}

fn camera_model(rearrange: bool) -> Model {
    let mut m = Model::new(PathBuf::from("domains"), "offline");
    update(&mut m, Msg::Scenes(Ok(cube_catalogue())));
    let cmds = update(&mut m, key('v'));
    let scene = match cmds.as_slice() {
        [Command::Perceive { scene, seed: None }] => scene.clone(),
        other => panic!("v looks through the camera: {other:?}"),
    };
    assert_eq!(m.screen, Screen::Camera);
    update(&mut m, Msg::Seen(Box::new(Ok(look(&scene, None)))));
    if rearrange {
        // n draws the next arrangement: seed 1.
        let cmds = update(&mut m, key('n'));
        assert!(matches!(cmds.as_slice(), [Command::Perceive { seed: Some(1), .. }]), "{cmds:?}");
        update(&mut m, Msg::Seen(Box::new(Ok(look(&scene, Some(1))))));
    }
    m
}

/// The Camera screen: the image (half-blocks, so the snapshot is deterministic) beside the
/// perceived facts; an edit that does not fit the domain shows its error on the field; only
/// accepted facts become the initial state; the problem the operator runs is that problem, and
/// the same facts give the same signature (the cache works unchanged).
#[test]
fn camera_screen_accept_edit_and_use() {
    let mut m = camera_model(false);
    let facts: Vec<String> = m.perception.facts.iter().map(|f| f.atom.clone()).collect();
    assert!(facts.contains(&"(on-platform cube-a platform-a)".to_string()), "{facts:?}");
    assert!(facts.contains(&"(cube-side-up cube-b side-red)".to_string()), "{facts:?}");
    snap("camera_seen_80x24", &m, 80, 24);
    snap("camera_seen_120x40", &m, 120, 40);
    // The image is drawn: the left pane holds many coloured half-block cells.
    let t = render(&m, 80, 24);
    let buf = t.backend().buffer();
    let mut colours = std::collections::HashSet::new();
    let mut cells = 0;
    for y in 2..20 {
        for x in 1..39 {
            let c = &buf[(x, y)];
            if matches!(c.fg, Color::Rgb(..)) || matches!(c.bg, Color::Rgb(..)) {
                cells += 1;
                colours.insert(format!("{:?}{:?}", c.fg, c.bg));
            }
        }
    }
    assert!(cells > 300, "only {cells} image cells");
    assert!(colours.len() > 20, "only {} colours", colours.len());

    // Nothing is used while a fact is undecided.
    assert!(update(&mut m, code(KeyCode::Enter)).is_empty());
    assert!(m.flash.as_deref().unwrap_or("").contains("undecided"), "{:?}", m.flash);

    // Edit where cube-a stands into a place the domain does not have: the error is on the field.
    let at = facts.iter().position(|f| f == "(on-platform cube-a platform-a)").expect("seen");
    for _ in 0..at {
        update(&mut m, key('j'));
    }
    update(&mut m, key('e'));
    update(&mut m, ctrl_key('u'));
    typed(&mut m, "(on-platform cube-a nowhere)");
    update(&mut m, code(KeyCode::Enter));
    assert!(m.perception.edit.is_some(), "a bad edit stays open");
    let err = m.perception.facts[at].error.clone().expect("type error");
    assert!(err.contains("nowhere"), "{err}");
    snap("camera_edit_error_80x24", &m, 80, 24);
    // Escape keeps the fact as it was seen (with its error until fixed); fix it instead.
    update(&mut m, ctrl_key('u'));
    typed(&mut m, "(ON-PLATFORM  cube-a platform-b)");
    update(&mut m, code(KeyCode::Enter));
    assert!(m.perception.edit.is_none());
    let f = &m.perception.facts[at];
    assert_eq!(f.atom, "(on-platform cube-a platform-b)");
    assert!(f.error.is_none() && f.edited());
    assert_eq!(f.state, cogent::tui::perception::FactState::Accepted);
    // Reject the next undecided one, accept the rest.
    assert_ne!(m.perception.selected, at, "the selection moved on");
    let rejected = m.perception.facts[m.perception.selected].atom.clone();
    update(&mut m, key('x'));
    update(&mut m, key('A'));
    let (pending, accepted, rejected_n) = m.perception.counts();
    assert_eq!((pending, rejected_n), (0, 1));
    assert_eq!(accepted, facts.len() - 1);
    let cmds = update(&mut m, code(KeyCode::Enter));
    let (source, problem, seed) = match cmds.as_slice() {
        [Command::UsePerception { source, problem, seed }] => {
            (source.clone(), problem.clone(), *seed)
        }
        other => panic!("{other:?}"),
    };
    assert!(problem.contains("(on-platform cube-a platform-b)"), "{problem}");
    assert!(!problem.contains(&rejected), "the rejected {rejected} is left out:\n{problem}");
    assert!(!problem.contains("(on-platform cube-a platform-a)"), "{problem}");
    assert!(problem.contains("(quarter-turn x side-red side-green)"), "static facts stay");

    // The runtime writes it; the picker entry then runs it, with the goal typed next.
    let written = cogent::tui::see::write_problem(&source, &problem, seed).expect("written");
    update(&mut m, Msg::SeenApplied(Ok(written.scene.clone())));
    assert_eq!(m.screen, Screen::Goal);
    assert!(m.goal.editing, "the goal is typed next");
    let scene = m.selected_scene().expect("scene");
    assert_eq!(scene.label, "cube-tabletop/problem (seen)");
    assert_eq!(scene.problem_path, written.scene.problem_path);
    let cmds = update(&mut m, code(KeyCode::Esc));
    assert!(cmds.is_empty());
    let cmds = update(&mut m, key('r'));
    assert!(
        matches!(cmds.as_slice(), [Command::StartSolve { scene: s, .. }] if s.problem_path == written.scene.problem_path),
        "{cmds:?}"
    );

    // The same facts seen twice make the same problem signature.
    let again = cogent::tui::see::write_problem(&source, &problem, seed).expect("written");
    let sig = |s: &SceneRef| {
        let (_, p) = cogent::pddl::load_files(&s.domain_path, &s.problem_path).expect("loads");
        cogent::hybrid::signature::problem_signature(&p)
    };
    assert_eq!(sig(&written.scene), sig(&again.scene));
    assert_ne!(sig(&written.scene), sig(&source), "the perceived state differs from the file's");
}

/// A randomised arrangement (`n`) is read as what the physics says for that seed.
#[test]
fn camera_new_arrangement_matches_the_physics() {
    let m = camera_model(true);
    let seen = m.perception.seen.as_ref().expect("seen");
    assert_eq!(seen.seed, Some(1));
    let facts: Vec<&String> = seen.facts.iter().collect();
    let truth: Vec<&String> = seen.truth.iter().collect();
    assert_eq!(facts, truth);
    let listed: Vec<&String> = m.perception.facts.iter().map(|f| &f.atom).collect();
    assert_eq!(listed, facts, "the screen lists what was seen");
    assert_ne!(
        facts,
        ["(cube-side-up cube-a side-red)", "(cube-side-up cube-b side-red)"]
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .iter()
            .collect::<Vec<_>>(),
    );
    snap("camera_rearranged_80x24", &m, 80, 24);
}

/// The sim panel draws the scene from above (the real cube tabletop world) with the live arm,
/// shows each kernel check and the outcome, ends at 100 % "finished", and a new plan starts
/// from a clean panel (no step of the last run stays on screen).
#[test]
fn sim_panel_top_down_checks_and_outcome() {
    let world = cogent::sim::SimWorld::new(cogent::sim::Scene::cube_tabletop().expect("scene"))
        .expect("world");
    let layout = cogent::tui::topdown::TopDown::of_world(&world);
    assert_eq!(layout.platforms.len(), 2);
    assert_eq!(layout.cubes.len(), 2);
    let mut m = approved();
    update(&mut m, key('s'));
    update(&mut m, Msg::Sim(SimUpdate::Started { mcap_path: Some("runs/cube.mcap".into()) }));
    update(&mut m, Msg::Sim(SimUpdate::Layout(layout)));
    for t in 0..10 {
        update(&mut m, Msg::Sim(SimUpdate::Sample(sim_sample(t as f64))));
    }
    update(
        &mut m,
        Msg::Sim(SimUpdate::Checked {
            index: 3,
            goal: false,
            held: 2,
            checked: 2,
            missing: vec![],
        }),
    );
    update(&mut m, key('8'));
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("cube-tabletop from above"), "{t}");
    assert!(t.contains("platform-a") && t.contains("platform-b"), "{t}");
    assert!(t.contains("before step 4: 2 of 2 facts hold"), "{t}");
    assert!(t.contains("step 4: (close-fridge robot fridge)"), "{t}");
    snap("sim_topdown_120x40", &m, 120, 40);
    update(
        &mut m,
        Msg::Sim(SimUpdate::Checked { index: 7, goal: true, held: 1, checked: 1, missing: vec![] }),
    );
    update(
        &mut m,
        Msg::Sim(SimUpdate::Finished { summary: "completed; goal held; 0 re-plans".into() }),
    );
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("finished — 100%"), "{t}");
    assert!(t.contains("the goal: 1 of 1 facts hold"), "{t}");
    assert!(t.contains("Outcome  completed; goal held"), "{t}");
    assert!(!t.contains("action 42%"), "{t}");
    snap("sim_finished_80x24", &m, 80, 24);
    // The next plan: nothing of this run stays.
    update(&mut m, key('1'));
    update(&mut m, key('r'));
    assert_eq!(m.sim.step, None);
    assert_eq!(m.sim.status, SimStatus::Idle);
    assert!(m.sim.check.is_none() && m.sim.outcome.is_none() && m.sim.layout.is_none());
    update(&mut m, key('8'));
    let t = render(&m, 80, 24).backend().to_string();
    assert!(!t.contains("step 4") && !t.contains("finished"), "{t}");
}

/// The camera as a scene source in the real binary: pick the cube tabletop, look through its
/// camera (the offline pixel reader), accept all the facts, type a goal, and get a validated
/// plan of the perceived problem, cached under its signature.
#[test]
fn pty_camera_accept_all_goal_and_plan() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cache = dir.path().join("cache.sqlite");
    let mut p = spawn_tui(&cache, &dir.path().join("sessions"));
    p.wait_for("Domains (9)");
    // beer, cube-black-dot, cube-black-dot-large, cube-tabletop.
    for _ in 0..3 {
        p.send("\x1b[B");
    }
    p.wait_for("▶ cube-tabletop");
    p.send("v");
    p.wait_for("offline pixel reader");
    p.wait_for("? (on-platform cube-b platform-a)");
    // No graphics protocol answers in the pseudo-terminal: the image is drawn in half-blocks.
    p.wait_for("▀▀▀▀▀▀▀▀▀▀");
    p.send("A");
    p.wait_for("facts accepted; Enter uses them");
    p.send("\r");
    p.wait_for("type the goal");
    p.wait_for("cube-tabletop/problem (seen)");
    p.send("put the correct cube on platform b");
    p.wait_for("put the correct cube on platform b");
    p.send("\r");
    p.wait_for("Parsed into 1 goal atom:");
    p.wait_for("│  (correct-cube-on-platform cube-a platform-b)");
    p.send("\r");
    p.wait_for("goal confirmed");
    p.send("r");
    p.wait_for("Approve plan");
    p.wait_for("(place cube-a platform-b)");
    p.send("a");
    p.wait_for("✓ validated");
    p.send("q");
    let status = p.wait_exit();
    assert!(matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 0)), "{status:?}");
    // The camera saw what the problem file says (with the same goal typed): the perceived
    // problem's signature is that of its facts, so it is the file's, and the plan is cached
    // under it.
    let (_, file) = cogent::pddl::load_files(
        std::path::Path::new("domains/cube-tabletop/domain.pddl"),
        std::path::Path::new("domains/cube-tabletop/problem.pddl"),
    )
    .expect("bundled");
    let export = cogent::cache::Cache::open(&cache).expect("cache").export().expect("export");
    assert_eq!(export.plans.len(), 1, "{:?}", export.plans);
    assert_eq!(export.plans[0].signature, cogent::hybrid::signature::problem_signature(&file));
    assert!(export.plans[0]
        .plan
        .iter()
        .any(|s| s.to_string().contains("(place cube-a platform-b)")));
}

/// In the kitchen the canvas shows the furniture, the doors at their live angles (the fridge
/// door swings as the sim reports it) and the mobile base with the arm's reach where it stands.
#[test]
fn sim_panel_kitchen_from_above() {
    let binding = cogent::sim::Binding::for_domain("beer").expect("bindings").expect("beer bound");
    let world = cogent::sim::SimWorld::new(binding.scene().expect("kitchen")).expect("world");
    let layout = cogent::tui::topdown::TopDown::of_world(&world);
    assert!(layout.furniture.iter().any(|f| f.name == "counter"), "{:?}", layout.furniture);
    let door = layout.fixtures.iter().find(|f| f.name == "fridge-door").expect("fridge door");
    let closed = door.corners();
    let mut m = approved();
    update(&mut m, key('s'));
    update(&mut m, Msg::Sim(SimUpdate::Started { mcap_path: None }));
    update(&mut m, Msg::Sim(SimUpdate::Layout(layout.clone())));
    update(&mut m, Msg::Sim(SimUpdate::Sample(sim_sample(0.0))));
    let base = [-1.2, 0.1, std::f64::consts::FRAC_PI_2];
    update(
        &mut m,
        Msg::Sim(SimUpdate::Fixtures { base, values: vec![("fridge-door".into(), 1.1)] }),
    );
    let shown = m.sim.layout.as_ref().expect("layout");
    assert_eq!(shown.base, base);
    let open = shown.fixtures.iter().find(|f| f.name == "fridge-door").expect("door");
    assert_eq!(open.value, 1.1);
    let moved = open.corners().iter().zip(&closed).any(|(a, b)| (a[0] - b[0]).abs() > 0.1);
    assert!(moved, "the open door's panel is drawn elsewhere than the closed one");
    update(&mut m, key('8'));
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains(&format!("{} from above", layout.scene)), "{t}");
    snap("sim_kitchen_120x40", &m, 120, 40);
}

/// A scene the offline pixel reader cannot read (the kitchen) says so on the Camera screen,
/// naming what can; nothing is proposed.
#[test]
fn camera_on_the_kitchen_offline_names_what_can_read_it() {
    let mut m = Model::new(PathBuf::from("domains"), "offline");
    let beer = cogent::tui::scenes::single_scene(
        std::path::Path::new("domains/beer/domain.pddl"),
        std::path::Path::new("domains/beer/problem.pddl"),
    );
    update(&mut m, Msg::Scenes(Ok(vec![beer])));
    let cmds = update(&mut m, key('v'));
    let [Command::Perceive { scene, seed }] = cmds.as_slice() else { panic!("{cmds:?}") };
    let provider = cogent::commonsense::provider::Offline::new();
    let r = cogent::tui::see::look(scene, *seed, &provider);
    let e = r.as_ref().err().cloned().expect("the offline reader refuses the kitchen");
    assert!(e.contains("kitchen") && e.contains("--llm"), "{e}");
    update(&mut m, Msg::Seen(Box::new(r)));
    assert!(m.perception.facts.is_empty());
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("The camera could not be read."), "{t}");
    assert!(update(&mut m, code(KeyCode::Enter)).is_empty(), "nothing to use");
}
