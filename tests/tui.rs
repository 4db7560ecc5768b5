//! Snapshot tests of every TUI screen in its states, rendered into ratatui's `TestBackend`.
//! States are reached by feeding messages through `update` (the same path the runtime takes),
//! never by a fake planner. Snapshots live in the top-level `snapshots/` folder.

use std::ffi::OsStr;
use std::path::PathBuf;
use std::time::Instant;

use cogent::hybrid::{Branch, Decision, Event, Feedback, PatchProposal};
use cogent::pddl::Plan;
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

/// A real run of the hybrid loop with the offline provider on a bundled task (no cache): the
/// events it reported, with the clock taken out (every duration reads 0 ms) so the screens are
/// the same on every machine; the approvals it asked for, each with the number of events
/// reported before it; and its outcome.
struct Recorded {
    domain: &'static str,
    events: Vec<Event>,
    asked: Vec<(usize, ApprovalItem)>,
    outcome: cogent::hybrid::Outcome,
}

/// Answers every approval with `decision` and records what was asked, and when.
struct Recorder {
    decision: Decision,
    events: std::sync::Arc<std::sync::Mutex<Vec<Event>>>,
    asked: std::sync::Arc<std::sync::Mutex<Vec<(usize, ApprovalItem)>>>,
}

impl Recorder {
    fn ask(&mut self, item: ApprovalItem) -> Decision {
        let n = self.events.lock().map(|e| e.len()).unwrap_or(0);
        if let Ok(mut a) = self.asked.lock() {
            a.push((n, item));
        }
        self.decision.clone()
    }
}

impl cogent::hybrid::Approver for Recorder {
    fn feedback(&mut self, feedback: &Feedback, original: &Plan, fixed: &Plan) -> Decision {
        self.ask(ApprovalItem::Feedback {
            feedback: feedback.clone(),
            original: original.clone(),
            fixed: fixed.clone(),
        })
    }
    fn patch(&mut self, patch: &PatchProposal) -> Decision {
        self.ask(ApprovalItem::Patch { patch: patch.clone() })
    }
    fn plan(&mut self, plan: &Plan, branch: Branch) -> Decision {
        self.ask(ApprovalItem::Plan { plan: plan.clone(), branch })
    }
    fn who(&self) -> String {
        "operator:tui".into()
    }
}

/// Durations are the clock's, not the program's: zero them.
fn without_clock(e: &Event) -> Event {
    let mut e = e.clone();
    match &mut e {
        Event::SolverProgress { elapsed_ms, .. } => *elapsed_ms = 0,
        Event::SolverFinished { ms, .. } | Event::LlmResponse { ms, .. } => *ms = 0,
        _ => {}
    }
    e
}

/// Runs the loop on `domains/DOMAIN/problem.pddl`, answering every approval with `decision`.
fn record(domain: &'static str, decision: Decision) -> Recorded {
    record_in(domain, decision, None)
}

/// [`record`] with a cache (a solved plan the review accepts is then put to the operator).
fn record_in(
    domain: &'static str,
    decision: Decision,
    cache: Option<&cogent::cache::Cache>,
) -> Recorded {
    let dir = PathBuf::from("domains").join(domain);
    let (d, p) = cogent::pddl::load_files(&dir.join("domain.pddl"), &dir.join("problem.pddl"))
        .expect("bundled task");
    let events = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let asked = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut approver = Recorder { decision, events: events.clone(), asked: asked.clone() };
    let sink_events = events.clone();
    let mut sink = move |e: &Event| {
        if let Ok(mut v) = sink_events.lock() {
            v.push(without_clock(e));
        }
    };
    let provider = cogent::commonsense::Offline::new();
    let mut ctx = cogent::hybrid::Context {
        provider: &provider,
        cache,
        approver: &mut approver,
        events: &mut sink,
        cancel: cogent::search::CancelToken::new(),
        memory: cogent::hybrid::Memory::default(),
    };
    let input = cogent::hybrid::Input { domain: d, problem: p, label: format!("{domain}/problem") };
    let outcome = cogent::hybrid::get_plan(&input, &cogent::hybrid::Options::default(), &mut ctx)
        .expect("the loop runs");
    drop(ctx);
    let events = events.lock().map(|e| e.clone()).unwrap_or_default();
    let asked = std::mem::take(&mut *asked.lock().expect("asked"));
    Recorded { domain, events, asked, outcome }
}

/// beer/problem: the review flags the fridge left open, the operator accepts the fix.
fn beer() -> &'static Recorded {
    static RUN: std::sync::OnceLock<Recorded> = std::sync::OnceLock::new();
    RUN.get_or_init(|| record("beer", Decision::Accept))
}

/// microwave-flawed/problem: unsolvable; the gap analysis proposes a repair.
fn microwave(decision: Decision) -> Recorded {
    record("microwave-flawed", decision)
}

/// The first feedback item of the beer run, with the plan it was found on and the fixed plan.
fn beer_review() -> (Feedback, Plan, Plan) {
    beer()
        .asked
        .iter()
        .find_map(|(_, item)| match item {
            ApprovalItem::Feedback { feedback, original, fixed } => {
                Some((feedback.clone(), original.clone(), fixed.clone()))
            }
            _ => None,
        })
        .expect("the beer review asks about the fridge")
}

fn beer_feedback() -> Feedback {
    beer_review().0
}

fn beer_plan() -> Plan {
    beer_review().1
}

fn beer_fixed() -> Plan {
    beer_review().2
}

/// The microwave repair the gap analysis proposed.
fn microwave_patch() -> PatchProposal {
    let run = microwave(Decision::Reject);
    run.asked
        .iter()
        .find_map(|(_, item)| match item {
            ApprovalItem::Patch { patch } => Some(patch.clone()),
            _ => None,
        })
        .expect("the flawed microwave gets a patch")
}

/// The bundled domains, as the picker loads them.
fn catalogue() -> Vec<DomainEntry> {
    cogent::tui::scenes::load_catalogue(std::path::Path::new("domains")).expect("domains/ reads")
}

fn fresh() -> Model {
    let mut m = Model::new(PathBuf::from("domains"), "offline");
    update(&mut m, Msg::Scenes(Ok(catalogue())));
    m
}

/// Highlights `domain` in the picker, chooses its `problem` and presses `r`.
fn start(m: &mut Model, domain: &str) {
    for _ in 0..m.scenes.domains.len() {
        if m.scenes.domains.get(m.scenes.selected_domain).is_some_and(|d| d.name == domain) {
            break;
        }
        update(m, code(KeyCode::Down));
    }
    update(m, code(KeyCode::Right));
    update(m, code(KeyCode::Enter));
    let cmds = update(m, key('r'));
    match cmds.as_slice() {
        [Command::StartSolve { scene, .. }] => assert_eq!(scene.label, format!("{domain}/problem")),
        other => panic!("{other:?}"),
    }
}

/// Feeds the recorded events `from..to` to the model, as the runtime forwards them.
fn feed(m: &mut Model, run: &Recorded, from: usize, to: usize) {
    for e in &run.events[from..to] {
        update(m, Msg::Hybrid(e.clone()));
    }
}

/// The index just past the first solver run's progress (the search still running).
fn searching(run: &Recorded) -> usize {
    let started = run
        .events
        .iter()
        .position(|e| matches!(e, Event::SolverStarted { .. }))
        .expect("a solver run");
    started
        + 1
        + run.events[started + 1..]
            .iter()
            .take_while(|e| matches!(e, Event::SolverProgress { .. }))
            .count()
}

/// The run's approval `i` put to the model (as the runtime's approver does); returns where the
/// answer goes.
fn ask(m: &mut Model, run: &Recorded, i: usize) -> std::sync::mpsc::Receiver<Decision> {
    let (reply, rx) = Reply::channel();
    update(m, Msg::Approval { item: run.asked[i].1.clone(), reply });
    rx
}

/// The run's outcome as the runtime hands it to the model.
fn finish(m: &mut Model, run: &Recorded) {
    let mut summary = cogent::tui::runtime::summary(run.outcome.clone());
    summary.sim_unbound = cogent::tui::runtime::sim_unbound(run.domain, &summary.plan);
    update(m, Msg::SolveFinished(Ok(summary)));
}

/// The whole run fed to a model that chose its problem: events, each approval answered on
/// its screen as the run answered it (`a` accepts, `x` rejects), and the outcome.
fn play(m: &mut Model, run: &Recorded) {
    start(m, run.domain);
    let mut at = 0;
    for (i, (n, _)) in run.asked.iter().enumerate() {
        feed(m, run, at, *n);
        let rx = ask(m, run, i);
        let answer = if run_accepts(run) { 'a' } else { 'x' };
        run_cmds(update(m, key(answer)));
        assert!(rx.recv().is_ok(), "answered");
        at = *n;
    }
    feed(m, run, at, run.events.len());
    finish(m, run);
}

/// How the recorded run answered its approvals (its approval events say).
fn run_accepts(run: &Recorded) -> bool {
    run.events.iter().any(|e| matches!(e, Event::Approval { decision: Decision::Accept, .. }))
}

/// Goal atoms for `text` on beer/problem, parsed by the offline provider.
fn parse_beer_goal(text: &str) -> Vec<String> {
    let (d, p) = cogent::pddl::load_files(
        std::path::Path::new("domains/beer/domain.pddl"),
        std::path::Path::new("domains/beer/problem.pddl"),
    )
    .expect("bundled");
    let provider = cogent::commonsense::Offline::new();
    let mut approver = cogent::hybrid::approve::ApproveNone;
    let mut sink = |_: &Event| {};
    let mut ctx = cogent::hybrid::Context {
        provider: &provider,
        cache: None,
        approver: &mut approver,
        events: &mut sink,
        cancel: cogent::search::CancelToken::new(),
        memory: cogent::hybrid::Memory::default(),
    };
    cogent::hybrid::goal::parse_goal(&d, &p, text, 3, &mut ctx).expect("parsed").atoms
}

/// A model that chose beer/problem and started a run, fed the loop's events up to the first
/// search's progress.
fn solving() -> Model {
    let mut m = fresh();
    start(&mut m, "beer");
    feed(&mut m, beer(), 0, searching(beer()));
    m
}

fn review_pending() -> (Model, std::sync::mpsc::Receiver<Decision>) {
    let mut m = solving();
    let run = beer();
    feed(&mut m, run, searching(run), run.asked[0].0);
    let rx = ask(&mut m, run, 0);
    (m, rx)
}

fn run_cmds(cmds: Vec<Command>) {
    for c in cmds {
        if let Command::Reply { reply, decision, .. } = c {
            reply.send(decision);
        }
    }
}

/// The beer run to its end, the operator accepting the review's fix on the Review screen.
fn approved() -> Model {
    let mut m = fresh();
    play(&mut m, beer());
    m
}

/// The flawed microwave's run up to its patch, pending on the Patch screen.
fn patch_pending() -> Model {
    let run = microwave(Decision::Reject);
    let mut m = fresh();
    start(&mut m, "microwave-flawed");
    let i = run
        .asked
        .iter()
        .position(|(_, item)| matches!(item, ApprovalItem::Patch { .. }))
        .expect("a patch");
    feed(&mut m, &run, 0, run.asked[i].0);
    let _rx = ask(&mut m, &run, i);
    m
}

/// The cache after the beer run (fixed plan approved) and the flawed microwave's (repair
/// approved), as the browser lists it. Approval times and who approved where are set to fixed
/// values (they are the clock's and the machine's).
fn cache_rows() -> Vec<CacheRow> {
    let dir = tempfile::tempdir().expect("tempdir");
    let cache = cogent::cache::Cache::open(dir.path().join("cache.sqlite")).expect("cache");
    for domain in ["beer", "microwave-flawed"] {
        let dir = PathBuf::from("domains").join(domain);
        let (d, p) = cogent::pddl::load_files(&dir.join("domain.pddl"), &dir.join("problem.pddl"))
            .expect("bundled task");
        let provider = cogent::commonsense::Offline::new();
        let mut approver = cogent::hybrid::approve::ApproveAll;
        let mut sink = |_: &Event| {};
        let mut ctx = cogent::hybrid::Context {
            provider: &provider,
            cache: Some(&cache),
            approver: &mut approver,
            events: &mut sink,
            cancel: cogent::search::CancelToken::new(),
            memory: cogent::hybrid::Memory::default(),
        };
        let input =
            cogent::hybrid::Input { domain: d, problem: p, label: format!("{domain}/problem") };
        let out = cogent::hybrid::get_plan(&input, &cogent::hybrid::Options::default(), &mut ctx)
            .expect("the loop runs");
        assert!(out.cached, "{domain}: {:?}", out.branch);
    }
    let mut export = cache.export().expect("export");
    for p in &mut export.plans {
        p.approved_at = "2026-12-13T06:40:00Z".into();
        p.provenance.operator = "alice".into();
        p.provenance.host = "kitchen-lab".into();
    }
    for f in &mut export.flaws {
        f.approved_at = "2026-12-11T06:45:00Z".into();
        f.provenance.operator = "alice".into();
        f.provenance.host = "kitchen-lab".into();
    }
    let now = chrono::DateTime::parse_from_rfc3339("2026-12-13T06:45:00Z")
        .expect("time")
        .with_timezone(&chrono::Utc);
    cogent::tui::runtime::cache_rows(&export, now)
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
    // `cogent tui domains/beer/domain.pddl tests/tui/beer-unknown-object.pddl`.
    let mut m = Model::new(PathBuf::from("domains"), "offline");
    let broken = cogent::tui::scenes::single_scene(
        std::path::Path::new("domains/beer/domain.pddl"),
        std::path::Path::new("tests/tui/beer-unknown-object.pddl"),
    );
    update(&mut m, Msg::Scenes(Ok(vec![broken])));
    update(&mut m, code(KeyCode::Right));
    snap("scenes_unreadable_problem_80x24", &m, 80, 24);
}

#[test]
fn goal_entry_and_parse() {
    let mut m = fresh();
    update(&mut m, code(KeyCode::Right));
    update(&mut m, code(KeyCode::Enter));
    assert_eq!(m.screen, Screen::Goal);
    snap("goal_default_80x24", &m, 80, 24);
    for c in "open the beer bottle".chars() {
        update(&mut m, key(c));
    }
    snap("goal_typing_80x24", &m, 80, 24);
    let cmds = update(&mut m, code(KeyCode::Enter));
    let Some(Command::ParseGoal { text, .. }) = cmds.first() else { panic!("{cmds:?}") };
    assert_eq!(text, "open the beer bottle");
    let atoms = parse_beer_goal(text);
    assert!(atoms.contains(&"(bottle-open beer-bottle)".to_string()), "{atoms:?}");
    update(&mut m, Msg::GoalParsed { text: text.clone(), result: Ok(atoms) });
    update(&mut m, code(KeyCode::Enter));
    assert!(matches!(m.goal.confirmed, Some(GoalChoice::Atoms { .. })));
    snap("goal_confirmed_80x24", &m, 80, 24);
}

#[test]
fn solving_progress() {
    let m = solving();
    assert_eq!(m.run.status, RunStatus::Solving);
    let progress = beer().events[..searching(beer())]
        .iter()
        .filter(|e| matches!(e, Event::SolverProgress { .. }))
        .count();
    assert!(progress > 0, "the search reported its progress");
    assert_eq!(m.run.history.len(), progress);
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
    // The operator states the fix the other way round: the fridge not open.
    let f = beer_feedback();
    update(&mut m, key('e'));
    update(&mut m, ctrl_key('u'));
    for c in "(not (fridge-open))".chars() {
        update(&mut m, key(c));
    }
    snap("review_editing_80x24", &m, 80, 24);
    let cmds = update(&mut m, code(KeyCode::Enter));
    let Some(Command::Reply { decision, .. }) = cmds.first() else { panic!("{cmds:?}") };
    assert_eq!(
        decision,
        &Decision::Edit { literal: "(not (fridge-open))".into(), weight: f.weight }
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
    // The cube tabletop's plan has nothing to fix; with a cache, caching it is put first.
    let dir = tempfile::tempdir().expect("tempdir");
    let cache = cogent::cache::Cache::open(dir.path().join("cache.sqlite")).expect("cache");
    let run = record_in("cube-tabletop", Decision::Reject, Some(&cache));
    let i = run
        .asked
        .iter()
        .position(|(_, item)| matches!(item, ApprovalItem::Plan { branch: Branch::ReviewedOk, .. }))
        .expect("the plan is put to the operator");
    let mut m = fresh();
    start(&mut m, "cube-tabletop");
    feed(&mut m, &run, 0, run.asked[i].0);
    let _rx = ask(&mut m, &run, i);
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
    // The real repair only adds lines: an added action under one hunk header.
    let diff = microwave_patch().diff;
    let added = diff.lines().find(|l| l.starts_with("+ ")).expect("an added line");
    let hunk = diff.lines().find(|l| l.starts_with("@@")).expect("a hunk header");
    let (x, y) = find(added).expect("added line on screen");
    assert_eq!(buf[(x, y)].fg, Color::Green, "added lines are green");
    let (x, y) = find(hunk).expect("hunk header on screen");
    assert_eq!(buf[(x, y)].fg, Color::Cyan, "hunk headers are cyan");
    // Removed lines (a repair that changes an effect has them) are red.
    use cogent::tui::view::patch::diff_style;
    assert_eq!(diff_style("-      (microwave-on ?m)))").fg, Some(Color::Red));
    assert_eq!(diff_style("--- a/domain.pddl").fg, None, "file headers are bold, not red");
}

#[test]
fn error_state() {
    // The problem file was changed after the picker read it: the run cannot load it.
    let error = cogent::pddl::load_files(
        std::path::Path::new("domains/beer/domain.pddl"),
        std::path::Path::new("tests/tui/beer-unknown-object.pddl"),
    )
    .expect_err("unreadable")
    .to_string();
    let mut m = solving();
    update(&mut m, Msg::SolveFinished(Err(error)));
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
    // The flawed microwave, its repair rejected: the loop ends unsolvable with the planner's
    // explanation.
    let run = microwave(Decision::Reject);
    assert_eq!(run.outcome.branch, Branch::Unsolvable);
    assert_eq!(run.outcome.explanation, Some(microwave_explanation()));
    let mut m = fresh();
    play(&mut m, &run);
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
    // The entry is named by its scene and goal, its age and who proposed it.
    let rows = cache_rows();
    let at = |table: &str, summary: &str| {
        rows.iter()
            .position(|r| r.table == table && r.summary.contains(summary))
            .unwrap_or_else(|| panic!("no {table} row {summary}: {rows:?}"))
    };
    let (beer_row, flaw_row) = (at("known_plans", "8 steps"), at("known_flaws", "fix"));
    for _ in 0..beer_row {
        update(&mut m, code(KeyCode::Down));
    }
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("beer/problem"), "{t}");
    assert!(t.contains("goal        (and (bottle-open beer-bottle) (item-at beer-bottle"), "{t}");
    assert!(t.contains("5 min ago"), "{t}");
    assert!(t.contains("proposed by offline (symbolic-1)"), "{t}");
    for _ in beer_row..flaw_row {
        update(&mut m, code(KeyCode::Down));
    }
    // The flawed microwave's problem has the microwave's signature: the row's domain decides.
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("scene       microwave-flawed/problem"), "{t}");
    update(&mut m, code(KeyCode::Enter));
    snap("cache_inspect_flaw_120x40", &m, 120, 40);
    assert!(update(&mut m, key('d')).is_empty());
    snap("cache_confirm_delete_80x24", &m, 80, 24);
    let cmds = update(&mut m, key('y'));
    let Some(Command::DeleteCacheEntry { table, signature }) = cmds.first() else {
        panic!("{cmds:?}")
    };
    let (_, flawed) = cogent::pddl::load_files(
        std::path::Path::new("domains/microwave-flawed/domain.pddl"),
        std::path::Path::new("domains/microwave-flawed/problem.pddl"),
    )
    .expect("bundled");
    let sig = cogent::hybrid::signature::problem_signature(&flawed);
    assert_eq!((table.as_str(), signature.as_str()), ("known_flaws", sig.as_str()));
    // Any other key keeps the entry.
    update(&mut m, key('d'));
    assert!(update(&mut m, key('n')).is_empty());
    assert_eq!(m.cache.confirm_delete, None);
}

/// The MCAP file the runtime names for a run (`cogent-STAMP.mcap` in the temp folder), at a
/// fixed stamp.
fn mcap_path() -> String {
    std::env::temp_dir().join("cogent-20261216T120000Z.mcap").display().to_string()
}

/// The kitchen world of the beer domain's binding, at its start.
fn beer_world() -> cogent::sim::SimWorld {
    let binding = cogent::sim::Binding::for_domain("beer").expect("bindings").expect("beer bound");
    binding.world(None).expect("the kitchen world")
}

/// A joint sample as the runtime makes it while `plan`'s step `step` runs: the real Panda's
/// joints and limits (named without the `panda_` prefix, the fingers summed into the
/// gripper), from the world's start pose moving a little with `t`.
fn sim_sample(world: &mut cogent::sim::SimWorld, plan: &Plan, step: usize, t: f64) -> SimSample {
    let st = world.robot.joint_state(&mut world.physics, false);
    let mut joints = Vec::new();
    let mut fingers = Vec::new();
    for (i, j) in world.robot.joints.iter().enumerate() {
        let q = st.position.get(i).copied().unwrap_or(0.0);
        let swing = 0.02 * ((i as f64 + t) * 0.7).sin();
        let s = JointSample {
            name: j.name.trim_start_matches("panda_").to_string(),
            position: (q + swing).clamp(j.lower, j.upper),
            min: j.lower,
            max: j.upper,
            velocity: 0.2 * ((i as f64 + t) * 0.7).cos(),
            effort: 1.0,
        };
        if j.name.contains("finger") {
            fingers.push(s);
        } else {
            joints.push(s);
        }
    }
    assert!(!fingers.is_empty(), "the Panda has fingers");
    let gripper = JointSample {
        name: "gripper".into(),
        position: fingers.iter().map(|f| f.position).sum(),
        min: fingers.iter().map(|f| f.min).sum(),
        max: fingers.iter().map(|f| f.max).sum(),
        velocity: 0.0,
        effort: 0.0,
    };
    SimSample {
        joints,
        gripper: Some(gripper),
        step: Some(step),
        action: plan.get(step).map(|s| s.to_string()),
        progress: 0.42,
        sim_time: 12.5 + t * 0.01,
        real_time_factor: Some(0.98),
    }
}

#[test]
fn sim_running() {
    // The reviewed beer plan (8 steps) in the kitchen, at its fourth step.
    let mut m = approved();
    let plan = beer_fixed();
    assert_eq!(plan.len(), 8);
    let cmds = update(&mut m, key('s'));
    assert!(matches!(cmds.as_slice(), [Command::StartSim { plan: p }] if *p == plan));
    let mut world = beer_world();
    update(&mut m, Msg::Sim(SimUpdate::Started { mcap_path: Some(mcap_path()) }));
    let layout = cogent::tui::topdown::TopDown::of_world(&world);
    update(&mut m, Msg::Sim(SimUpdate::Layout(layout)));
    for t in 0..30 {
        update(&mut m, Msg::Sim(SimUpdate::Sample(sim_sample(&mut world, &plan, 3, t as f64))));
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

    /// The literal on the Review screen's `Fix` line.
    fn fix_literal(&self) -> String {
        let text = self.screen.text();
        let line = text.lines().find(|l| l.contains("Fix  (")).unwrap_or_default();
        let from = line.find("Fix  (").map_or(0, |i| i + 5);
        let rest = line.get(from..).unwrap_or_default();
        let end = rest.find("  (").unwrap_or(rest.len());
        let literal = rest.get(..end).unwrap_or_default().trim().to_string();
        assert!(literal.starts_with('(') && literal.ends_with(')'), "no Fix line: {text}");
        literal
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
    // The cache browser names the entry's scene, its typed goal, its age and its proposer.
    p.send("7");
    p.wait_for("plan beer/problem just now");
    p.wait_for(&format!("{:<12}(bottle-open beer-bottle)", "goal"));
    p.wait_for("fixed plan from offline (symbolic-1)");
    p.wait_for("(fridge-closed)");
    assert!(!p.screen.text().contains("llm-fixed") && !p.screen.text().contains("{\""));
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
            result: Ok(parse_beer_goal("open the beer")),
        },
    );
    update(&mut m, code(KeyCode::Enter));
    assert!(matches!(m.goal.confirmed, Some(GoalChoice::Atoms { .. })));
    update(&mut m, key('1'));
    update(&mut m, code(KeyCode::Down));
    let t = render(&m, 120, 40).backend().to_string();
    let status = t.lines().last().unwrap_or_default().to_string();
    assert!(status.contains("beer/problem-fridge-closed"), "{status}");
    let cmds = update(&mut m, key('r'));
    match cmds.as_slice() {
        [Command::StartSolve { scene, goal }] => {
            assert_eq!(scene.label, "beer/problem-fridge-closed");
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
    typed(&mut m, "the beer in the fridge");
    update(&mut m, code(KeyCode::Enter));
    let text = "the beer in the fridge".to_string();
    let atoms = parse_beer_goal(&text);
    assert_eq!(atoms, vec!["(in-fridge beer-bottle)".to_string()], "it holds at the start");
    update(&mut m, Msg::GoalParsed { text: text.clone(), result: Ok(atoms.clone()) });
    update(&mut m, Msg::GoalAlreadyHolds { text, atoms });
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

/// The TUI in a pseudo-terminal of `w`×`h` with the given arguments after `tui --domains
/// domains --llm offline`.
fn spawn_tui_args(args: &[&std::ffi::OsStr], w: u16, h: u16) -> Pty {
    use expectrl::Session;
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_cogent"));
    cmd.args(["tui", "--domains", "domains", "--llm", "offline"])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("TERM", "xterm-256color");
    let mut session = Session::spawn(cmd).expect("spawn in a pty");
    session.get_process_mut().set_window_size(w, h).expect("window size");
    Pty { session, screen: VtScreen::new(w as usize, h as usize) }
}

/// The kitchen's review has four items: the screen counts them ("2 of 4"), the fixed-plan
/// preview is planned again after a rejection (23 steps for all four, 22 without the first,
/// the final plan's length), and an edited literal that does not type-check is refused on the
/// edit field with the item still pending.
#[test]
fn pty_kitchen_review_counts_replans_and_refuses_a_bad_edit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cache = dir.path().join("cache.sqlite");
    let sessions = dir.path().join("sessions");
    let mut p = spawn_tui_args(
        &[OsStr::new("--cache"), cache.as_os_str(), OsStr::new("--sessions"), sessions.as_os_str()],
        120,
        40,
    );
    p.wait_for("Domains (9)");
    // beer, cube-black-dot, cube-black-dot-large, cube-tabletop, glass-of-water, kitchen.
    for _ in 0..5 {
        p.send("\x1b[B");
    }
    p.wait_for("▶ kitchen");
    p.send("r");
    p.wait_for("Review: commonsense feedback 1 of 4");
    p.wait_for("Fixed plan (23 steps");
    let rejected = p.fix_literal();
    p.send("x");
    p.wait_for("Review: commonsense feedback 2 of 4");
    p.wait_for("Fixed plan (22 steps");
    let second = p.fix_literal();
    assert_ne!(rejected, second);
    // Edit the literal into one that names no object of the task.
    p.send("e");
    p.wait_for("Edit ");
    p.send("\x15");
    p.send("(tap-closed moon)");
    p.wait_for("(tap-closed moon)");
    p.send("\r");
    p.wait_for("✗ feedback literal (tap-closed moon)");
    p.wait_for("Review: commonsense feedback 2 of 4");
    assert!(!p.screen.text().contains("found nothing to fix"), "{}", p.screen.text());
    // The item is still open: fix the edit back to the proposed literal and accept it.
    p.send("\x15");
    p.send(&second);
    p.send("\r");
    p.wait_for("Review: commonsense feedback 3 of 4");
    p.send("A");
    p.wait_for("Plan (22 steps)");
    p.wait_for("✓ validated");
    p.send("q");
    let status = p.wait_exit();
    assert!(matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 0)), "{status:?}");
    // The refused edit and its second answer are recorded, and the session replays.
    let files: Vec<_> =
        std::fs::read_dir(&sessions).expect("sessions").flatten().map(|e| e.path()).collect();
    assert_eq!(files.len(), 1);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cogent"))
        .arg("replay")
        .arg(&files[0])
        .output()
        .expect("replay");
    let so = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{so}{}", String::from_utf8_lossy(&out.stderr));
    let c = cogent::cache::Cache::open(&cache).expect("cache");
    let plans = c.export().expect("export").plans;
    assert_eq!(plans.len(), 1);
    assert_eq!(plans[0].plan.len(), 22, "the final plan is the last preview");
    let literals: Vec<&str> = plans[0].review_feedback.iter().map(|f| f.literal.as_str()).collect();
    assert_eq!(literals.len(), 3, "{literals:?}");
    assert!(literals.contains(&second.as_str()), "{literals:?}");
    assert!(!literals.contains(&rejected.as_str()), "{literals:?}");
    assert!(!literals.contains(&"(tap-closed moon)"), "{literals:?}");
}

/// At 80×24 the scene picker shows whole names: `cube-black-dot` and `cube-black-dot-large`
/// can be told apart, and so can the beer problems.
#[test]
fn pty_80x24_scene_names_are_whole() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cache = dir.path().join("cache.sqlite");
    let mut p = spawn_tui_args(
        &[OsStr::new("--cache"), cache.as_os_str(), OsStr::new("--no-record")],
        80,
        24,
    );
    p.wait_for("Domains (9)");
    p.wait_for("cube-black-dot-large");
    p.wait_for("problem-fridge-closed");
    let screen = p.screen.text();
    let lines_with = |needle: &str| screen.lines().filter(|l| l.contains(needle)).count();
    assert_eq!(lines_with("cube-black-dot"), 2, "{screen}");
    assert!(screen.contains("problem-soft-goal"), "{screen}");
    p.send("q");
    p.wait_exit();
    // A name wider than a third of the screen keeps its start and its end.
    assert_eq!(cogent::tui::view::middle_ellipsis("cube-black-dot-large", 12), "cube-b…large");
}

/// `--cache-optional` in the TUI: a cache that cannot be opened is a warning, the TUI runs
/// without it and says so (status bar, Cache screen); without the flag the TUI does not start,
/// and the error names the path.
#[test]
fn pty_cache_optional_runs_without_the_cache_and_says_so() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("file");
    std::fs::write(&file, "x").expect("write");
    // A path through a file: no user can create it.
    let cache = file.join("cache.sqlite");
    let sessions = dir.path().join("sessions");
    let mut p = spawn_tui_args(
        &[OsStr::new("--cache"), cache.as_os_str(), OsStr::new("--sessions"), sessions.as_os_str()],
        120,
        40,
    );
    p.wait_for(&format!("error: cannot create the cache folder {}", file.display()));
    let status = p.wait_exit();
    assert!(matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 2)), "{status:?}");
    assert!(!sessions.exists(), "nothing recorded when the TUI did not start");

    let mut p = spawn_tui_args(
        &[
            OsStr::new("--cache"),
            cache.as_os_str(),
            OsStr::new("--cache-optional"),
            OsStr::new("--sessions"),
            sessions.as_os_str(),
        ],
        120,
        40,
    );
    p.wait_for("Domains (9)");
    p.wait_for("⚠ no cache");
    p.send("7");
    p.wait_for("Running without the cache.");
    p.wait_for("approvals are not cached");
    // A run goes through without the cache: beer with its own goal, the review accepted.
    p.send("1");
    p.send("\r");
    p.send("\r");
    p.wait_for("Goal in plain words");
    p.send("r");
    p.wait_for("Review: commonsense feedback");
    p.send("a");
    p.wait_for("✓ validated");
    p.send("q");
    let status = p.wait_exit();
    assert!(matches!(status, expectrl::process::unix::WaitStatus::Exited(_, 0)), "{status:?}");
    assert!(!file.join("cache.sqlite").exists());
}

/// The browser's rows from a real export: feedback and fixes as text (no JSON), the proposer
/// named by provider and model, and the age against the time the rows were read.
#[test]
fn cache_rows_read_as_text_with_age_and_proposer() {
    use cogent::cache::{KnownFlaw, KnownPlan, PlanSource, Provenance, ReviewNote};
    let now = chrono::DateTime::parse_from_rfc3339("2026-12-13T07:00:00Z")
        .expect("time")
        .with_timezone(&chrono::Utc);
    let export = cogent::cache::CacheExport {
        schema_version: cogent::cache::SCHEMA_VERSION,
        plans: vec![KnownPlan {
            signature: "ab".repeat(32),
            domain_fp: "fp".into(),
            plan: beer_fixed(),
            cost: 7,
            source: PlanSource::LlmFixed,
            review_feedback: vec![ReviewNote {
                issue: "the fridge is left open".into(),
                literal: "(fridge-closed)".into(),
                reason: "food spoils".into(),
                weight: None,
            }],
            model: Some("symbolic-1".into()),
            prompt_sha: None,
            approved_by: "operator:tui".into(),
            approved_at: "2026-12-13T06:55:00Z".into(),
            provenance: Provenance::proposed_by("offline"),
        }],
        flaws: vec![KnownFlaw {
            signature: "cd".repeat(32),
            domain_fp: "fp".into(),
            fixes: microwave_patch().fixes,
            rationale: "nothing turns the microwave on".into(),
            model: Some("claude-x".into()),
            prompt_sha: None,
            approved_by: "operator:tui".into(),
            approved_at: "2026-12-11T07:00:00Z".into(),
            provenance: Provenance::proposed_by("anthropic"),
        }],
    };
    let rows = cogent::tui::runtime::cache_rows(&export, now);
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0].age, "5 min ago");
    assert_eq!(rows[0].proposed_by, "offline (symbolic-1)");
    assert_eq!(
        rows[0].summary,
        format!("{} steps, fixed plan from offline (symbolic-1)", beer_fixed().len())
    );
    assert!(
        rows[0].detail.iter().any(|l| l == "  (fridge-closed): the fridge is left open"),
        "{:?}",
        rows[0].detail
    );
    assert!(rows[0].detail.iter().any(|l| l == "    why: food spoils"), "{:?}", rows[0].detail);
    assert_eq!(rows[1].age, "2 d ago");
    assert_eq!(rows[1].proposed_by, "anthropic (claude-x)");
    assert!(
        rows[1].detail.iter().any(|l| l.contains("add action `turn-on-microwave`")),
        "{:?}",
        rows[1].detail
    );
    for r in &rows {
        assert!(r.detail.iter().all(|l| !l.contains('{')), "no JSON: {:?}", r.detail);
    }
}

/// "bring me a beer" no longer parses to what already holds (the bottle in the fridge): the
/// offline parser prefers a reading that changes something. A text whose best reading holds is
/// said to, the parser's next reading is offered, and Ctrl-N takes it.
#[test]
fn pty_goals_that_already_hold_are_said_and_the_next_reading_offered() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cache = dir.path().join("cache.sqlite");
    let mut p = spawn_tui_args(
        &[OsStr::new("--cache"), cache.as_os_str(), OsStr::new("--no-record")],
        120,
        40,
    );
    p.wait_for("Domains (9)");
    p.send("\r");
    p.send("\r");
    p.wait_for("Goal in plain words");
    p.send("bring me a beer");
    p.send("\r");
    p.wait_for("(holding robot beer-bottle)");
    assert!(!p.screen.text().contains("already holds"), "{}", p.screen.text());
    // Edit the text: a reading that holds already, and no other.
    p.send("\x15");
    p.send("keep the beer in the fridge");
    p.send("\r");
    p.wait_for("(in-fridge beer-bottle)");
    p.wait_for("This goal already holds in the initial state");
    p.wait_for("The parser's next reading: (fridge-open)");
    p.send("\x0e");
    p.wait_for("the next reading; Enter confirms it");
    assert!(!p.screen.text().contains("already holds"), "{}", p.screen.text());
    p.send("q");
    p.wait_exit();
}

/// The next reading, when there is one, is offered on the Goal screen and Ctrl-N takes it.
#[test]
fn ctrl_n_takes_the_next_reading() {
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
    update(
        &mut m,
        Msg::GoalAlreadyHolds { text: text.clone(), atoms: vec!["(in beer fridge)".into()] },
    );
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("Looking for another reading"), "{t}");
    update(&mut m, Msg::GoalNextReading { text, result: Ok(vec!["(holding robot beer)".into()]) });
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("The parser's next reading: (holding robot beer)"), "{t}");
    update(&mut m, ctrl_key('n'));
    assert_eq!(m.goal.parsed, Some(vec!["(holding robot beer)".to_string()]));
    assert!(m.goal.already_true.is_empty());
    update(&mut m, code(KeyCode::Enter));
    assert!(
        matches!(&m.goal.confirmed, Some(GoalChoice::Atoms { atoms, .. }) if atoms == &vec!["(holding robot beer)".to_string()])
    );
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
    let mut world = cogent::sim::SimWorld::new(cogent::sim::Scene::cube_tabletop().expect("scene"))
        .expect("world");
    let layout = cogent::tui::topdown::TopDown::of_world(&world);
    assert_eq!(layout.platforms.len(), 2);
    assert_eq!(layout.cubes.len(), 2);
    // The cube tabletop's own run (its plan has nothing to fix), simulated.
    let run = record("cube-tabletop", Decision::Accept);
    let plan = run.outcome.plan.clone();
    let (d, p) = cogent::pddl::load_files(
        std::path::Path::new("domains/cube-tabletop/domain.pddl"),
        std::path::Path::new("domains/cube-tabletop/problem.pddl"),
    )
    .expect("bundled");
    let kernels = cogent::sim::kernels(&d, &p, &plan).expect("kernels");
    let mut m = fresh();
    play(&mut m, &run);
    update(&mut m, key('s'));
    update(&mut m, Msg::Sim(SimUpdate::Started { mcap_path: Some(mcap_path()) }));
    update(&mut m, Msg::Sim(SimUpdate::Layout(layout)));
    for t in 0..10 {
        update(&mut m, Msg::Sim(SimUpdate::Sample(sim_sample(&mut world, &plan, 3, t as f64))));
    }
    let k = kernels[3].len();
    assert!(k > 0, "{kernels:?}");
    update(
        &mut m,
        Msg::Sim(SimUpdate::Checked {
            index: 3,
            goal: false,
            held: k,
            checked: k,
            missing: vec![],
        }),
    );
    update(&mut m, key('8'));
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("cube-tabletop from above"), "{t}");
    assert!(t.contains("platform-a") && t.contains("platform-b"), "{t}");
    assert!(t.contains(&format!("before step 4: {k} of {k} facts hold")), "{t}");
    let step4 = plan.get(3).expect("a fourth step").to_string();
    assert!(t.contains(&format!("step 4: {step4}")), "{t}");
    snap("sim_topdown_120x40", &m, 120, 40);
    let n = plan.len();
    let g = kernels[n].len();
    update(
        &mut m,
        Msg::Sim(SimUpdate::Checked { index: n, goal: true, held: g, checked: g, missing: vec![] }),
    );
    update(
        &mut m,
        Msg::Sim(SimUpdate::Finished { summary: "completed; goal held; 0 re-plans".into() }),
    );
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("finished — 100%"), "{t}");
    assert!(t.contains(&format!("the goal: {g} of {g} facts hold")), "{t}");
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
    let mut world = beer_world();
    let layout = cogent::tui::topdown::TopDown::of_world(&world);
    assert!(layout.furniture.iter().any(|f| f.name == "counter"), "{:?}", layout.furniture);
    let door = layout.fixtures.iter().find(|f| f.name == "fridge-door").expect("fridge door");
    let closed = door.corners();
    let mut m = approved();
    update(&mut m, key('s'));
    update(&mut m, Msg::Sim(SimUpdate::Started { mcap_path: Some(mcap_path()) }));
    update(&mut m, Msg::Sim(SimUpdate::Layout(layout.clone())));
    update(&mut m, Msg::Sim(SimUpdate::Sample(sim_sample(&mut world, &beer_fixed(), 0, 0.0))));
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

/// The beer kitchen through its scene binding, read by the same entry point as `cogent
/// perceive`: the seen facts are the physics truth, the bottle in the closed fridge is the
/// problem's fact assumed for what the image cannot tell, listed after the seen ones and marked
/// "assumed, not seen"; it needs approval like the rest. Accepting all gives the problem's own
/// :init; a rejected fact is left out.
#[test]
fn camera_on_the_beer_kitchen_marks_the_assumed_facts() {
    let mut m = Model::new(PathBuf::from("domains"), "offline");
    let beer = cogent::tui::scenes::single_scene(
        std::path::Path::new("domains/beer/domain.pddl"),
        std::path::Path::new("domains/beer/problem.pddl"),
    );
    update(&mut m, Msg::Scenes(Ok(vec![beer])));
    let cmds = update(&mut m, key('v'));
    let [Command::Perceive { scene, seed }] = cmds.as_slice() else { panic!("{cmds:?}") };
    let scene = scene.clone();
    let provider = cogent::commonsense::provider::Offline::new();
    let seen = cogent::tui::see::look(&scene, *seed, &provider).expect("the kitchen is read");
    let strings = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let seen_facts =
        strings(&["(at robot table)", "(fridge-closed)", "(item-at bottle-opener table)"]);
    assert_eq!(seen.facts, seen_facts);
    assert_eq!(seen.truth, seen_facts, "what the camera can see is read right");
    assert_eq!(seen.assumed, strings(&["(in-fridge beer-bottle)"]));
    assert!(
        seen.unknown.iter().any(|u| u.starts_with("(in-fridge beer-bottle")),
        "{:?}",
        seen.unknown
    );
    assert_eq!(seen.scene, "kitchen");
    update(&mut m, Msg::Seen(Box::new(Ok(seen))));
    let listed: Vec<(&str, bool)> =
        m.perception.facts.iter().map(|f| (f.atom.as_str(), f.assumed)).collect();
    assert_eq!(
        listed,
        [
            ("(at robot table)", false),
            ("(fridge-closed)", false),
            ("(item-at bottle-opener table)", false),
            ("(in-fridge beer-bottle)", true),
        ]
    );
    let t = render(&m, 120, 40).backend().to_string();
    assert!(t.contains("(in-fridge beer-bottle)  assumed, not seen"), "{t}");
    assert!(!t.contains("(fridge-closed)  assumed"), "{t}");
    assert!(!t.contains("could not be read"), "{t}");
    snap("camera_beer_kitchen_120x40", &m, 120, 40);

    // The assumed fact needs approval too: nothing is used while it is undecided.
    for _ in 0..3 {
        update(&mut m, key('a'));
    }
    assert_eq!(m.perception.counts(), (1, 3, 0));
    assert!(update(&mut m, code(KeyCode::Enter)).is_empty());
    assert!(m.flash.as_deref().unwrap_or("").contains("1 facts undecided"), "{:?}", m.flash);

    // All accepted: the perceived problem's :init is the problem file's.
    let init_of = |text: &str| {
        let written = cogent::tui::see::write_problem(&scene, text, None).expect("written");
        let (_, p) =
            cogent::pddl::load_files(&written.scene.domain_path, &written.scene.problem_path)
                .expect("the perceived problem loads");
        let mut v: Vec<String> = p.init_atoms().map(cogent::pddl::printer::print_atom).collect();
        v.sort();
        v
    };
    let (_, file) =
        cogent::pddl::load_files(&scene.domain_path, &scene.problem_path).expect("beer");
    let mut file_init: Vec<String> =
        file.init_atoms().map(cogent::pddl::printer::print_atom).collect();
    file_init.sort();
    update(&mut m, key('A'));
    let cmds = update(&mut m, code(KeyCode::Enter));
    let [Command::UsePerception { problem, .. }] = cmds.as_slice() else { panic!("{cmds:?}") };
    assert_eq!(init_of(problem), file_init);
    assert!(init_of(problem).contains(&"(in-fridge beer-bottle)".to_string()));

    // Rejecting the assumed fact leaves it out, and only it.
    m.perception.applying = false;
    update(&mut m, code(KeyCode::End));
    assert!(m.perception.facts[m.perception.selected].assumed);
    update(&mut m, key('x'));
    let cmds = update(&mut m, code(KeyCode::Enter));
    let [Command::UsePerception { problem, .. }] = cmds.as_slice() else { panic!("{cmds:?}") };
    let without: Vec<String> =
        file_init.iter().filter(|a| *a != "(in-fridge beer-bottle)").cloned().collect();
    assert_eq!(init_of(problem), without);
}
