//! Acceptance of the hybrid loop with the offline provider: beer review, microwave
//! repair, both again from the cache with no LLM call, and a task with nothing to fix.

use std::path::Path;
use std::sync::Mutex;

use cogent::cache::{Cache, EntryKind};
use cogent::commonsense::Offline;
use cogent::hybrid::approve::{ApproveAll, ApproveNone};
use cogent::hybrid::{self, Approver, Branch, Context, Decision, Event, Input, Options, Outcome};
use cogent::llm::{LlmError, LlmRequest, LlmResponse, Mode, Provider};
use cogent::pddl::Plan;
use cogent::search::CancelToken;
use cogent::validate::{parse_plan, validate};

#[path = "support/gripper.rs"]
mod gripper;

fn input(dir: &str, problem: &str) -> Input {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains").join(dir);
    let (domain, problem) =
        cogent::pddl::load_files(&root.join("domain.pddl"), &root.join(problem))
            .expect("bundled domain loads");
    Input { domain, problem, label: dir.to_string() }
}

fn run(
    input: &Input,
    provider: &dyn Provider,
    cache: Option<&Cache>,
    approver: &mut dyn Approver,
) -> (Outcome, Vec<Event>) {
    let mut events = Vec::new();
    let mut sink = |e: &Event| events.push(e.clone());
    let mut ctx = Context {
        provider,
        cache,
        approver,
        events: &mut sink,
        cancel: CancelToken::new(),
        memory: hybrid::Memory::default(),
    };
    let out = hybrid::get_plan(input, &Options::default(), &mut ctx).expect("the loop runs");
    (out, events)
}

fn assert_valid(input: &Input, plan: &Plan) {
    let v = validate(&input.domain, &input.problem, plan);
    assert!(v.valid, "plan must validate: {:?}", v.failure);
}

#[test]
fn beer_review_flags_the_open_fridge_and_the_fixed_plan_closes_it() {
    let beer = input("beer", "problem.pddl");
    let cache = Cache::open_in_memory().unwrap();
    let (out, events) = run(&beer, &Offline::new(), Some(&cache), &mut ApproveAll);
    assert_eq!(out.branch, Branch::ReviewedFixed);
    assert_eq!(out.original_plan.len(), 7, "the classical plan has the seed's 7 steps");
    assert!(!out.original_plan.lines().iter().any(|s| s.contains("close-fridge")));
    assert_eq!(out.feedback.len(), 1, "{:?}", out.feedback);
    assert!(out.feedback[0].literal.contains("fridge-closed"), "{:?}", out.feedback);
    assert_eq!(out.plan.len(), 8, "the seed's 8-step plan: {:?}", out.plan);
    assert!(out.plan.lines().iter().any(|s| s == "(close-fridge robot)"));
    let close = out.plan.lines().iter().position(|s| s == "(close-fridge robot)").unwrap();
    let pick = out.plan.lines().iter().position(|s| s.starts_with("(pick-up-beer")).unwrap();
    assert!(close > pick, "the fridge is closed after the beer is taken");
    assert!(out.validated);
    assert_valid(&beer, &out.plan);
    assert!(out.cached);
    assert!(events.iter().any(|e| matches!(e, Event::CacheWrite { table: EntryKind::Plan, .. })));
    // Again: branch 1, no LLM call.
    let (again, _) = run(&beer, &Offline::new(), Some(&cache), &mut ApproveAll);
    assert_eq!(again.branch, Branch::CachedPlan);
    assert_eq!(again.llm_calls, 0);
    assert!(again.cache_hit);
    assert_eq!(again.plan, out.plan);
}

#[test]
fn flawed_microwave_is_repaired_with_an_action_that_turns_it_on() {
    let mw = input("microwave-flawed", "problem.pddl");
    let cache = Cache::open_in_memory().unwrap();
    let (out, _) = run(&mw, &Offline::new(), Some(&cache), &mut ApproveAll);
    assert_eq!(out.branch, Branch::Repaired);
    let expl = out.explanation.as_ref().expect("an explanation");
    assert!(expl.to_string().contains("microwave-on"), "{expl}");
    assert_eq!(out.fixes.len(), 1);
    let fix = &out.fixes[0];
    assert!(fix.resolves);
    let json = serde_json::to_string(&fix.fixes).unwrap();
    assert!(json.contains("add-action") && json.contains("(microwave-on ?m)"), "{json}");
    // Opening the door stops the microwave, so the new action starts it only with the door
    // closed (what the seed's removed start-microwave required).
    assert!(json.contains("(door-closed ?m)"), "{json}");
    assert!(fix.diff.contains("+  (:action"), "{}", fix.diff);
    assert!(out.validated);
    // The plan is valid on the patched domain, and uses the new action.
    let (d2, p2) = cogent::pddl::patch::apply(&mw.domain, &mw.problem, &fix.fixes).unwrap();
    assert!(validate(&d2, &p2, &out.plan).valid);
    assert!(out.plan.lines().iter().any(|s| s.starts_with("(turn-on-microwave")), "{:?}", out.plan);
    // Again: branch 2 with the cached fix, no LLM call.
    let (again, _) = run(&mw, &Offline::new(), Some(&cache), &mut ApproveAll);
    assert_eq!(again.branch, Branch::KnownFlaw);
    assert_eq!(again.llm_calls, 0);
    assert!(again.validated);
    assert_eq!(again.plan, out.plan);
}

/// A lost add effect whose predicate other actions still add: the task stays relaxed-reachable
/// (no predicate is unreachable), so the explanation blames nothing; the repairer finds the
/// predicate that more actions use up than give back and restores the exact effect.
#[test]
fn a_lost_effect_that_leaves_the_task_relaxed_reachable_is_restored() {
    let mut kitchen = input("kitchen", "problem.pddl");
    let put_in = kitchen.domain.actions.iter_mut().find(|a| a.name.as_str() == "put-in").unwrap();
    let cogent::pddl::Effect::And(parts) = &mut put_in.effect else { panic!("an and-effect") };
    let before = parts.len();
    parts.retain(
        |e| !matches!(e, cogent::pddl::Effect::Add(a) if a.predicate.as_str() == "hand-empty"),
    );
    assert_eq!(parts.len() + 1, before, "the effect was there to remove");
    let (out, _) = run(&kitchen, &Offline::new(), None, &mut ApproveAll);
    assert_eq!(out.branch, Branch::Repaired, "{:?}", out.warnings);
    let json = serde_json::to_string(&out.fixes[0].fixes).unwrap();
    assert!(
        json.contains("add-effect") && json.contains("put-in") && json.contains("(hand-empty ?r)"),
        "{json}"
    );
    assert!(out.validated);
}

/// The repaired plan is reviewed like any other: the offline repair's microwave plan leaves the
/// door open, the review of the patched task flags it, and the plan the operator gets (and the
/// cache keeps for the patched domain) closes it. A second run reuses both with no LLM call.
#[test]
fn a_repaired_plan_is_reviewed_and_the_door_is_closed() {
    let mw = input("microwave-flawed", "problem.pddl");
    let cache = Cache::open_in_memory().unwrap();
    let (out, events) = run(&mw, &Offline::new(), Some(&cache), &mut ApproveAll);
    assert_eq!(out.branch, Branch::Repaired);
    let closes = |plan: &[String]| {
        let last_open = plan.iter().rposition(|s| s.starts_with("(open-door"));
        let last_close = plan.iter().rposition(|s| s.starts_with("(close-door"));
        matches!((last_open, last_close), (Some(o), Some(c)) if c > o)
    };
    assert!(
        !closes(&out.original_plan.lines()),
        "the repaired plan leaves the door open: {:?}",
        out.original_plan
    );
    assert!(closes(&out.plan.lines()), "the reviewed plan closes it: {:?}", out.plan);
    assert!(out.feedback.iter().any(|f| f.literal.contains("door-closed")), "{:?}", out.feedback);
    assert_eq!(out.llm_calls, 3, "gap analysis, review, fixed plan");
    // One branch event: the run's branch, not the nested review's.
    let branches: Vec<_> = events
        .iter()
        .filter_map(|e| if let Event::Branch { branch } = e { Some(*branch) } else { None })
        .collect();
    assert_eq!(branches, vec![Branch::Repaired]);
    // Valid on the patched task.
    let (d2, p2) =
        cogent::pddl::patch::apply(&mw.domain, &mw.problem, &out.fixes[0].fixes).unwrap();
    assert!(validate(&d2, &p2, &out.plan).valid);
    let again = run(&mw, &Offline::new(), Some(&cache), &mut ApproveAll).0;
    assert_eq!(again.branch, Branch::KnownFlaw);
    assert_eq!(again.llm_calls, 0);
    assert_eq!(again.plan, out.plan, "the reviewed plan comes back from the cache");
}

/// A review that fails after a good repair: the repaired plan is shown, validated but unreviewed,
/// with a warning; the approved fix is a known flaw, and no plan is cached.
#[test]
fn a_failed_review_of_a_repaired_plan_caches_the_fix_but_no_plan() {
    let mw = input("microwave-flawed", "problem.pddl");
    let offline_fix = {
        let cache = Cache::open_in_memory().unwrap();
        let (out, _) = run(&mw, &Offline::new(), Some(&cache), &mut ApproveAll);
        out.fixes[0].fixes.clone()
    };
    let gap = serde_json::json!({
        "missing_actions": ["turn-on-microwave"],
        "missing_preconditions": [],
        "suggested_plan": [],
        "rationale": "nothing turns the microwave on",
        "fixes": offline_fix,
    });
    let p = Scripted {
        replies: Mutex::new(vec![gap.to_string(), "I think the plan looks fine!".to_string()]),
        seen: Mutex::new(Vec::new()),
    };
    let cache = Cache::open_in_memory().unwrap();
    let (out, _) = run(&mw, &p, Some(&cache), &mut ApproveAll);
    assert_eq!(out.branch, Branch::Repaired);
    assert!(out.validated && !out.plan.is_empty());
    assert!(out.warnings.iter().any(|w| w.contains("unreviewed")), "{:?}", out.warnings);
    let export = cache.export().unwrap();
    assert_eq!(export.flaws.len(), 1, "the approved fix is known");
    assert!(export.plans.is_empty(), "an unreviewed plan is not cached: {:?}", export.plans);
    let seen = p.seen.lock().unwrap();
    assert_eq!(seen[0].mode, Mode::GapAnalysisForDomain);
    assert!(seen[1..].iter().all(|r| r.mode == Mode::ReviewCommonsense), "then only the review");
}

/// A lost initial fact the explanation does not blame: with cube-a on no platform the dot is
/// undiscoverable, so the explanation blames `dot-on`; the repairer's last resort adds one
/// placement of cube-a and nothing else.
#[test]
fn a_lost_initial_fact_off_the_blamed_chain_is_found() {
    let mut cube = input("cube-black-dot", "problem.pddl");
    let before = cube.problem.init.len();
    cube.problem.init.retain(|i| {
        !matches!(i, cogent::pddl::InitItem::Atom(a)
            if a.predicate.as_str() == "on-platform" && a.args[0].name().text == "cube-a")
    });
    assert_eq!(cube.problem.init.len() + 1, before, "the placement was there to remove");
    let (out, _) = run(&cube, &Offline::new(), None, &mut ApproveAll);
    assert_eq!(out.branch, Branch::Repaired, "{:?}", out.warnings);
    let fixes = &out.fixes[0].fixes.fixes;
    assert_eq!(fixes.len(), 1, "{fixes:?}");
    let json = serde_json::to_string(fixes).unwrap();
    assert!(
        json.contains("add-init-fact") && json.contains("(on-platform cube-a platform-"),
        "{json}"
    );
    assert!(out.validated);
}

#[test]
fn a_task_with_nothing_to_fix_is_reviewed_ok() {
    let tidy = input("tidy-table", "problem.pddl");
    let cache = Cache::open_in_memory().unwrap();
    let (out, _) = run(&tidy, &Offline::new(), Some(&cache), &mut ApproveAll);
    assert_eq!(out.branch, Branch::ReviewedOk, "no false flag: {:?}", out.feedback);
    assert!(out.feedback.is_empty());
    assert!(out.validated);
    assert_valid(&tidy, &out.plan);
}

#[test]
fn nothing_enters_the_cache_without_approval() {
    let cache = Cache::open_in_memory().unwrap();
    for (dir, p) in [
        ("beer", "problem.pddl"),
        ("microwave-flawed", "problem.pddl"),
        ("tidy-table", "problem.pddl"),
    ] {
        let t = input(dir, p);
        let (out, _) = run(&t, &Offline::new(), Some(&cache), &mut ApproveNone);
        assert!(!out.cached, "{dir}");
    }
    assert!(cache.list().unwrap().is_empty());
}

/// A provider that answers from a script, recording every request it was sent: the boundary
/// where a language model would be.
struct Scripted {
    replies: Mutex<Vec<String>>,
    seen: Mutex<Vec<LlmRequest>>,
}

impl Provider for Scripted {
    fn name(&self) -> &str {
        "scripted"
    }
    fn model(&self) -> &str {
        "script"
    }
    fn complete(&self, req: &LlmRequest) -> Result<LlmResponse, LlmError> {
        self.seen.lock().unwrap().push(req.clone());
        let mut r = self.replies.lock().unwrap();
        let text = if r.len() > 1 { r.remove(0) } else { r[0].clone() };
        Ok(LlmResponse { text, model: "script".into(), usage: None, raw: None })
    }
}

/// The seed's published gap-analysis reply (section 4.1): a name, no schema.
const SEED_REPLY: &str = r#"{
  "missing_actions": ["turn-on-microwave"],
  "missing_preconditions": [{"action": "wait-finish", "atom": "microwave-on(microwave1)", "why": "There is no action to turn on the microwave"}],
  "suggested_plan": ["move(robot1, kitchen-counter, microwave-loc)", "open-door(robot1, microwave1, microwave-loc)",
    "put-in(robot1, soup-bowl, microwave1, microwave-loc)", "turn-on-microwave(robot1, microwave1, microwave-loc)",
    "wait-finish(robot1, microwave1, soup-bowl, microwave-loc)", "close-door(robot1, microwave1, microwave-loc)"],
  "rationale": "The main issue is that there is no action to turn the microwave on."
}"#;

#[test]
fn a_seed_shaped_reply_without_a_schema_is_followed_up_then_rejected() {
    let mw = input("microwave-flawed", "problem.pddl");
    let cache = Cache::open_in_memory().unwrap();
    let p = Scripted {
        replies: Mutex::new(vec![SEED_REPLY.to_string()]),
        seen: Mutex::new(Vec::new()),
    };
    let (out, events) = run(&mw, &p, Some(&cache), &mut ApproveAll);
    assert_eq!(out.branch, Branch::Unsolvable);
    assert!(out.plan.is_empty() && !out.validated);
    let seen = p.seen.lock().unwrap();
    assert!(seen.len() >= 2, "a follow-up request was sent");
    assert_eq!(seen[0].mode, Mode::GapAnalysisForDomain);
    assert!(seen[1].prompt.contains("gives no schema"), "the follow-up asks for the schema");
    assert!(events.iter().any(|e| matches!(e, Event::LlmRejected { .. })));
    assert!(cache.list().unwrap().is_empty(), "nothing cached");
}

#[test]
fn the_seed_suggested_plan_does_not_validate_even_with_the_action_added() {
    // The seed's plan never picks the bowl up and never brings it back.
    let mw = input("microwave-flawed", "problem.pddl");
    let cache = Cache::open_in_memory().unwrap();
    let (out, _) = run(&mw, &Offline::new(), Some(&cache), &mut ApproveAll);
    let (d2, p2) =
        cogent::pddl::patch::apply(&mw.domain, &mw.problem, &out.fixes[0].fixes).unwrap();
    let seed_plan = "(move robot1 kitchen-counter microwave-loc)\n(open-door robot1 microwave1 microwave-loc)\n(put-in robot1 soup-bowl microwave1 microwave-loc)\n(turn-on-microwave robot1 microwave1 soup-bowl microwave-loc)\n(wait-finish robot1 microwave1 soup-bowl microwave-loc)\n(close-door robot1 microwave1 microwave-loc)";
    let v = validate(&d2, &p2, &parse_plan(seed_plan).unwrap());
    assert!(!v.valid);
    let f = v.failure.unwrap();
    assert_eq!(f.step, Some(3), "put-in fails: the robot never picked the bowl up: {f:?}");
}

/// An approver that rejects feedback once, then would accept it.
struct RejectFeedback(u32);
impl Approver for RejectFeedback {
    fn feedback(&mut self, _: &hybrid::Feedback, _: &Plan, _: &Plan) -> Decision {
        self.0 += 1;
        Decision::Reject
    }
    fn patch(&mut self, _: &hybrid::PatchProposal) -> Decision {
        Decision::Accept
    }
    fn plan(&mut self, _: &Plan, _: Branch) -> Decision {
        Decision::Reject
    }
    fn who(&self) -> String {
        "test".into()
    }
}

#[test]
fn rejected_feedback_is_not_proposed_again_in_the_session() {
    let beer = input("beer", "problem.pddl");
    let provider = Offline::new();
    let mut approver = RejectFeedback(0);
    let mut events = Vec::new();
    let mut sink = |e: &Event| events.push(e.clone());
    let mut ctx = Context {
        provider: &provider,
        cache: None,
        approver: &mut approver,
        events: &mut sink,
        cancel: CancelToken::new(),
        memory: hybrid::Memory::default(),
    };
    let first = hybrid::get_plan(&beer, &Options::default(), &mut ctx).unwrap();
    assert_eq!(first.branch, Branch::ReviewedOk);
    assert_eq!(first.plan.len(), 7, "the original plan stands");
    let second = hybrid::get_plan(&beer, &Options::default(), &mut ctx).unwrap();
    assert!(second.feedback.is_empty(), "not proposed again");
    drop(ctx);
    assert_eq!(approver.0, 1, "asked once");
}

/// Runs the loop with `options`, collecting its events (everything approved, no cache).
fn run_with(input: &Input, options: &Options) -> (Outcome, Vec<Event>) {
    run_approved_by(input, options, &mut ApproveAll)
}

/// [`run_with`] with `approver` answering.
fn run_approved_by(
    input: &Input,
    options: &Options,
    approver: &mut dyn Approver,
) -> (Outcome, Vec<Event>) {
    let provider = Offline::new();
    let mut events = Vec::new();
    let mut sink = |e: &Event| events.push(e.clone());
    let mut ctx = Context {
        provider: &provider,
        cache: None,
        approver,
        events: &mut sink,
        cancel: CancelToken::new(),
        memory: hybrid::Memory::default(),
    };
    let out = hybrid::get_plan(input, options, &mut ctx).expect("the loop runs");
    drop(ctx);
    (out, events)
}

#[test]
fn subgoals_rescue_a_search_that_hits_its_limit_and_the_plan_validates() {
    let cube = input("cube-black-dot-large", "problem.pddl");
    // Breadth-first search with a budget too small for the whole task (not an optimal
    // configuration, so the loop does not hand over to the satisficing default).
    let options = Options {
        search: cogent::search::SearchConfig {
            algorithm: cogent::search::Algorithm::Bfs,
            heuristic: cogent::search::HeuristicKind::Blind,
            ..Default::default()
        },
        limits: cogent::search::Limits { time: None, nodes: Some(3000) },
        ..Options::default()
    };
    let (out, events) = run_with(&cube, &options);
    let asked =
        events.iter().any(|e| matches!(e, Event::LlmRequest { mode: Mode::SuggestSubgoals, .. }));
    assert!(asked, "the limit led to a subgoal request");
    println!("branch {:?}, {} steps", out.branch, out.plan.len());
    assert!(
        out.validated,
        "the subgoal plan validates against the original task: {:?}",
        out.branch
    );
    assert_eq!(out.plan.len(), 15, "the stages add up to the shortest plan here");
    assert_valid(&cube, &out.plan);
}

/// The searches a run started and how each ended, in order.
fn solver_runs(events: &[Event]) -> Vec<(String, String, Option<cogent::planner::Status>)> {
    let mut runs: Vec<(String, String, Option<cogent::planner::Status>)> = Vec::new();
    for e in events {
        match e {
            Event::SolverStarted { purpose, search } => {
                runs.push((purpose.clone(), search.clone(), None))
            }
            Event::SolverFinished { status, .. } => {
                if let Some(last) = runs.last_mut() {
                    last.2 = Some(*status);
                }
            }
            _ => {}
        }
    }
    runs
}

/// A node budget A*+LM-cut cannot finish gripper with 12 balls in, but lazy GBFS can: the
/// loop hands over to the satisficing planner (anytime) before asking for subgoals, and the
/// outcome says which search found the plan.
#[test]
fn an_optimal_search_that_runs_out_hands_over_to_the_satisficing_planner() {
    use cogent::planner::Status;
    let (d, p) = gripper::pddl(12);
    let task = Input {
        domain: cogent::pddl::parse_domain(&d).expect("gripper domain"),
        problem: cogent::pddl::parse_problem(&p).expect("gripper problem"),
        label: "gripper-12".into(),
    };
    let options = Options {
        limits: cogent::search::Limits { time: None, nodes: Some(2000) },
        ..Options::default()
    };
    let (out, events) = run_with(&task, &options);
    let runs = solver_runs(&events);
    assert!(runs.len() >= 2, "{runs:?}");
    assert_eq!(runs[0].0, "initial");
    assert_eq!(runs[0].1, "astar(lmcut)");
    assert_eq!(runs[0].2, Some(Status::Limit), "the optimal search runs out: {runs:?}");
    assert_eq!(runs[1].0, "initial", "the fallback is the same solver run's: {runs:?}");
    assert!(runs[1].1.starts_with("lazy-gbfs(ff"), "{runs:?}");
    assert_eq!(runs[1].2, Some(Status::Solved), "{runs:?}");
    let asked =
        events.iter().any(|e| matches!(e, Event::LlmRequest { mode: Mode::SuggestSubgoals, .. }));
    assert!(!asked, "no subgoals were needed");
    assert!(out.validated, "{:?}", out.branch);
    assert_eq!(out.search, Some(hybrid::SearchKind::Satisficing));
    assert_valid(&task, &out.plan);
    assert!(out.plan.len() >= 3 * 12 - 1, "not below the optimum: {}", out.plan.len());
    if let Some(a) = out.anytime {
        assert!(a.final_cost < a.first_cost && a.improvements >= 1, "{a:?}");
        assert_eq!(Some(a.final_cost), out.cost, "the final plan is the anytime run's best");
    }

    // Within its budget, the optimal search's plan is reported as such.
    let cube = input("cube-black-dot-large", "problem.pddl");
    let (out, _) = run_with(&cube, &Options::default());
    assert_eq!(out.search, Some(hybrid::SearchKind::Optimal));
    assert_eq!(out.anytime, None);
}

/// The kitchen under a 200-node budget: A*+LM-cut needs 689 expansions, so the anytime
/// satisficing planner takes over; its first plan costs 23 (25 before landmark counting joined
/// the default), the lazy restarts (LAMA's) find two cheaper ones, the last of 20 (the optimum
/// is 19), and the outcome reports the first and the final cost. The review's feedback is rejected, so
/// the fallback's plan is the final one.
#[test]
fn the_anytime_fallback_reports_its_first_and_final_cost() {
    let kitchen = input("kitchen", "problem.pddl");
    let options = Options {
        limits: cogent::search::Limits { time: None, nodes: Some(200) },
        ..Options::default()
    };
    let (out, events) = run_approved_by(&kitchen, &options, &mut ApproveNone);
    let runs = solver_runs(&events);
    assert_eq!(runs[0].2, Some(cogent::planner::Status::Limit), "{runs:?}");
    assert_eq!(out.branch, Branch::ReviewedOk, "{:?}", out.feedback);
    assert_eq!(out.search, Some(hybrid::SearchKind::Satisficing));
    let a = out.anytime.expect("the anytime run improved");
    assert_eq!((a.first_cost, a.final_cost, a.improvements), (23, 20, 2), "{a:?}");
    assert_eq!(out.cost, Some(20));
    assert_valid(&kitchen, &out.plan);
}

/// Both searches run out: the subgoal stages are searched the satisficing way and each is
/// named in the log (the original goal last).
#[test]
fn subgoal_stages_are_satisficing_and_named() {
    let cube = input("cube-black-dot-large", "problem.pddl");
    let options = Options {
        limits: cogent::search::Limits { time: None, nodes: Some(3) },
        ..Options::default()
    };
    let (_, events) = run_with(&cube, &options);
    let runs = solver_runs(&events);
    let stages: Vec<_> = runs.iter().filter(|r| r.0 == "subgoal").collect();
    assert!(!stages.is_empty(), "the limit led to subgoal stages: {runs:?}");
    assert!(stages.iter().all(|r| r.1.starts_with("lazy-gbfs(ff")), "{stages:?}");
    let logs: Vec<&str> = events
        .iter()
        .filter_map(|e| match e {
            Event::Log { message } => Some(message.as_str()),
            _ => None,
        })
        .collect();
    let solving: Vec<&&str> = logs.iter().filter(|l| l.starts_with("solving ")).collect();
    assert_eq!(solving.len(), stages.len(), "{logs:?}");
    assert!(solving[0].starts_with("solving subgoal 1 of "), "{logs:?}");
    assert!(solving.iter().all(|l| !l.contains("  ")), "a stage without a name: {logs:?}");
    if let Some(failed) = logs.iter().find(|l| l.contains("could not be reached")) {
        assert!(
            failed.starts_with("subgoal ") || failed.starts_with("the original goal (stage "),
            "{failed}"
        );
    }
}

fn family(name: &str, problem: &str) -> Input {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/families").join(name);
    let (domain, problem) =
        cogent::pddl::load_files(&root.join("domain.pddl"), &root.join(problem))
            .expect("family domain loads");
    Input { domain, problem, label: name.to_string() }
}

/// A robot in a house where every action names the room it happens in: the room is a place,
/// not the agent, so the light it switched on in the dark pantry is flagged.
#[test]
fn the_light_left_on_in_the_dark_pantry_is_flagged() {
    let house = family("house", "problem-pantry-light.pddl");
    let (out, _) = run(&house, &Offline::new(), None, &mut ApproveAll);
    assert_eq!(out.branch, Branch::ReviewedFixed, "{:?}", out.feedback);
    let literals: Vec<&str> = out.feedback.iter().map(|f| f.literal.as_str()).collect();
    assert_eq!(literals, vec!["(not (light-on pantry))"]);
    assert!(out.plan.lines().iter().any(|s| s == "(switch-off robot1 pantry)"), "{:?}", out.plan);
    assert_valid(&house, &out.plan);
}

/// The alarm disarmed to step outside is flagged beside the front door (its name holds "arm",
/// which no longer matters), and the door comes first: it must be closed before the alarm can
/// be armed again.
#[test]
fn the_alarm_left_disarmed_is_flagged_after_the_front_door() {
    let house = family("house", "problem-alarm.pddl");
    let (out, _) = run(&house, &Offline::new(), None, &mut ApproveAll);
    assert_eq!(out.branch, Branch::ReviewedFixed, "{:?}", out.feedback);
    let literals: Vec<&str> = out.feedback.iter().map(|f| f.literal.as_str()).collect();
    assert_eq!(literals, vec!["(not (door-open front-door))", "(alarm-armed house-alarm)"]);
    // The explanation says whose state was left alone, and why: the robot ends in the garden.
    assert!(out.feedback[0].reason.contains("robot1 (it moves itself"), "{:?}", out.feedback);
    let close =
        out.plan.lines().iter().position(|s| s.starts_with("(close-door robot1 front-door"));
    let arm = out.plan.lines().iter().position(|s| s.starts_with("(arm robot1 house-alarm"));
    assert!(matches!((close, arm), (Some(c), Some(a)) if c < a), "{:?}", out.plan);
    assert_valid(&house, &out.plan);
}

/// `;; cogent: agent NAME` replaces the structural analysis, and it reaches the offline
/// reviewer through the canonical PDDL the loop sends: declaring the rooms the agent makes the
/// pantry's light the agent's own state, so nothing is flagged.
#[test]
fn the_agent_comment_overrides_the_analysis() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/families/house");
    let text = std::fs::read_to_string(root.join("domain.pddl")).unwrap();
    let mut house = family("house", "problem-pantry-light.pddl");
    house.domain = cogent::pddl::parse_domain(&format!(";; cogent: agent room\n{text}")).unwrap();
    assert_eq!(house.domain.agent_hints, vec!["room"]);
    let (out, _) = run(&house, &Offline::new(), None, &mut ApproveAll);
    assert_eq!(out.branch, Branch::ReviewedOk, "{:?}", out.feedback);
    // Without the comment the same task is flagged (see the pantry test): the comment decided.
    let analysis =
        cogent::commonsense::agent::AgentAnalysis::of(&house.domain, &house.problem, &[]);
    assert!(analysis.owns("(light-on pantry)"));
    assert!(!analysis.owns("(carrying robot1 honey)"));
}

/// The `agents` entry of `config.toml`'s `[commonsense]` table overrides the analysis as the
/// comment does, for every task that has such a type or object; a name the task lacks leaves
/// the structural analysis in charge.
#[test]
fn the_config_entry_overrides_the_analysis() {
    use cogent::commonsense::config::CommonsenseConfig;
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("config.toml");
    let house = family("house", "problem-pantry-light.pddl");
    std::fs::write(&path, "provider = \"offline\"\n[commonsense]\nagents = [\"room\"]\n").unwrap();
    let cfg = CommonsenseConfig::load(Some(&path)).expect("loads");
    let offline = Offline::configured(cogent::search::CancelToken::new(), &cfg);
    let (out, _) = run(&house, &offline, None, &mut ApproveAll);
    assert_eq!(out.branch, Branch::ReviewedOk, "{:?}", out.feedback);
    std::fs::write(&path, "[commonsense]\nagents = [\"porter\"]\n").unwrap();
    let cfg = CommonsenseConfig::load(Some(&path)).expect("loads");
    let offline = Offline::configured(cogent::search::CancelToken::new(), &cfg);
    let (out, _) = run(&house, &offline, None, &mut ApproveAll);
    assert_eq!(out.branch, Branch::ReviewedFixed, "{:?}", out.feedback);
    assert_eq!(out.feedback[0].literal, "(not (light-on pantry))");
}

/// A deleted `close-container` is repaired with its sibling's mirror: the same parameters,
/// `open-container`'s preconditions turned over, its effects undone, and named after it.
#[test]
fn a_lost_action_is_repaired_with_the_mirror_of_its_sibling() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/kitchen");
    let d = std::fs::read_to_string(root.join("domain.pddl")).unwrap();
    let (from, to) =
        (d.find("  (:action close-container").unwrap(), d.find("  (:action pick-up").unwrap());
    let d = format!("{}{}", &d[..from], &d[to..]);
    // Every container starts open, and only a closed microwave starts: the lost action is needed.
    let p =
        std::fs::read_to_string(root.join("problem.pddl")).unwrap().replace("(closed ", "(open ");
    let kitchen = Input {
        domain: cogent::pddl::parse_domain(&d).unwrap(),
        problem: cogent::pddl::parse_problem(&p).unwrap(),
        label: "kitchen".into(),
    };
    let (out, _) = run(&kitchen, &Offline::new(), None, &mut ApproveAll);
    assert_eq!(out.branch, Branch::Repaired, "{:?} {:?}", out.warnings, out.fixes);
    let json = serde_json::to_string(&out.fixes[0].fixes).unwrap();
    assert!(json.contains("add-action") && json.contains("close-container"), "{json}");
    assert!(json.contains("(closed ?c)") && json.contains("(not (open ?c))"), "{json}");
    assert!(out.validated);
}

/// The review benchmark's families at a size `cargo test` affords: each family's problem files
/// and one generated task, three variants each; precision and recall at least 90% in every
/// family, and every family has omissions to find.
#[test]
fn the_reviewer_meets_its_targets_in_every_family() {
    let domains = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains");
    let r = cogent::bench::seeded_review::family_benchmark(&domains, 1, 1).expect("runs");
    let table = r.table();
    let families = r.per_family();
    assert_eq!(families.len(), cogent::bench::seeded_review::FAMILIES.len(), "{table}");
    for (name, cases, tp, fp, fneg) in families {
        assert!(cases >= 2 && tp >= 1, "{name}: too little to measure\n{table}");
        let precision = tp as f64 / (tp + fp) as f64;
        let recall = tp as f64 / (tp + fneg) as f64;
        assert!(precision >= 0.9 && recall >= 0.9, "{name}: {precision} {recall}\n{table}");
    }
}

/// The branch events of a run (there is exactly one per run: the outcome's).
fn branches(events: &[Event]) -> Vec<Branch> {
    events
        .iter()
        .filter_map(|e| if let Event::Branch { branch } = e { Some(*branch) } else { None })
        .collect()
}

#[test]
fn the_branch_event_is_the_outcomes_branch_when_all_feedback_is_rejected() {
    // Rejecting every piece of feedback falls back to the original plan: the outcome is
    // reviewed-ok, and the one branch event must say so (it once said reviewed-fixed).
    let beer = input("beer", "problem.pddl");
    let mut approver = RejectFeedback(0);
    let (out, events) = run(&beer, &Offline::new(), None, &mut approver);
    assert_eq!(out.branch, Branch::ReviewedOk);
    assert!(!out.feedback.is_empty(), "the review flagged something to reject");
    assert_eq!(approver.0 as usize, out.feedback.len(), "every item was put to the approver");
    assert_eq!(branches(&events), vec![Branch::ReviewedOk]);
}

#[test]
fn every_branch_reports_one_event_equal_to_its_outcome() {
    let cache = Cache::open_in_memory().unwrap();
    let provider = Offline::new();
    for (domain, problem, expected) in [
        ("beer", "problem.pddl", Branch::ReviewedFixed),
        ("beer", "problem.pddl", Branch::CachedPlan),
        ("microwave-flawed", "problem.pddl", Branch::Repaired),
        ("microwave-flawed", "problem.pddl", Branch::KnownFlaw),
    ] {
        let task = input(domain, problem);
        let (out, events) = run(&task, &provider, Some(&cache), &mut ApproveAll);
        assert_eq!(out.branch, expected, "{domain}/{problem}");
        assert_eq!(branches(&events), vec![expected], "{domain}/{problem}");
    }
}

#[test]
fn solver_statuses_have_one_name_for_display_parse_and_json() {
    use cogent::planner::Status;
    assert_eq!(Status::ALL.len(), 4);
    for &s in Status::ALL {
        assert_eq!(s.to_string(), s.as_str());
        assert_eq!(s.as_str().parse::<Status>().ok(), Some(s));
        assert_eq!(serde_json::to_value(s).ok(), Some(serde_json::json!(s.as_str())));
    }
    assert_eq!(Status::Limit.as_str(), "limit");
    assert!("LIMIT".parse::<Status>().is_err());
}

#[test]
fn branches_have_one_name_for_display_and_json() {
    use strum::VariantArray;
    assert_eq!(Branch::VARIANTS.len(), 7);
    for &b in Branch::VARIANTS {
        assert_eq!(serde_json::to_value(b).ok(), Some(serde_json::json!(b.to_string())));
    }
    assert_eq!(Branch::LimitReached.to_string(), "limit-reached");
}

/// PARSE_GOAL with readings to avoid: the offline parser gives its next reading, never one it
/// was told to pass over, and a reply that only repeats an avoided reading is refused.
#[test]
fn parse_goal_avoiding_gives_the_next_reading() {
    let (domain, problem) = cogent::pddl::load_files(
        Path::new("domains/beer/domain.pddl"),
        Path::new("domains/beer/problem.pddl"),
    )
    .expect("bundled beer");
    let provider = Offline::default();
    let mut approver = ApproveNone;
    let mut sink = |_: &Event| {};
    let mut ctx = Context {
        provider: &provider,
        cache: None,
        approver: &mut approver,
        events: &mut sink,
        cancel: CancelToken::new(),
        memory: hybrid::Memory::default(),
    };
    let text = "bring me a beer";
    let first = hybrid::goal::parse_goal(&domain, &problem, text, 3, &mut ctx).expect("parsed");
    assert_eq!(first.atoms, vec!["(holding robot beer-bottle)"], "not what already holds");
    let next =
        hybrid::goal::parse_goal_avoiding(&domain, &problem, text, &first.atoms, 3, &mut ctx)
            .expect("a next reading");
    assert_eq!(next.atoms, vec!["(in-fridge beer-bottle)"]);
    let none = hybrid::goal::parse_goal_avoiding(
        &domain,
        &problem,
        text,
        &[first.atoms[0].clone(), next.atoms[0].clone()],
        3,
        &mut ctx,
    );
    assert!(none.is_err(), "no third reading: {:?}", none.map(|g| g.atoms));
}
