//! Validator tests, data-driven from `tests/validate/cases.toml` (reference plans of the bundled
//! domains and fixtures, with expected outcomes), `tests/validate/bad-plans.toml` (plan files
//! that must not parse) and `tests/validate/ipc-plans/` (Fast Downward's plans for IPC problems
//! in `../shared/benchmarks/ipc`, skipped when that folder is absent).
//!
//! Corrupted plans are derived here from every known-optimal reference plan: a dropped step, two
//! dependent steps swapped, an unknown, a wrongly typed or another object as an argument.

use cogent::pddl::{load_files, Condition, Domain, Problem, Term, TypedName};
use cogent::validate::{
    format_plan, parse_plan, trace, trace_steps, validate, PlanStep, ValidationReport,
};
use serde::Deserialize;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn path(rel: &str) -> PathBuf {
    Path::new(ROOT).join(rel)
}

#[derive(Deserialize)]
struct Cases {
    case: Vec<Case>,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct Case {
    domain: String,
    problem: String,
    plan: String,
    expect: String,
    cost: Option<i64>,
    metric: Option<i64>,
    unit_cost: Option<bool>,
    #[serde(default)]
    optimal: bool,
    #[serde(default)]
    unsatisfied: Vec<String>,
    #[serde(default)]
    reason_has: Vec<String>,
    #[serde(default)]
    advice_has: Vec<String>,
    #[serde(default)]
    state_has: Vec<String>,
    #[serde(default)]
    state_lacks: Vec<String>,
    violated: Option<Vec<String>>,
}

impl Case {
    fn name(&self) -> String {
        format!("{} on {}", self.plan, self.problem)
    }

    fn load(&self) -> (Domain, Problem, Vec<PlanStep>) {
        let (d, p) = load_files(&path(&self.domain), &path(&self.problem))
            .unwrap_or_else(|e| panic!("{}: {e}", self.name()));
        let text = std::fs::read_to_string(path(&self.plan)).expect("plan file");
        let plan = parse_plan(&text).unwrap_or_else(|e| panic!("{}: {e}", self.plan));
        (d, p, plan)
    }
}

fn cases() -> Vec<Case> {
    let text = std::fs::read_to_string(path("tests/validate/cases.toml")).expect("cases.toml");
    toml::from_str::<Cases>(&text).expect("cases.toml parses").case
}

/// Checks one report against a case; returns the mismatches.
fn check(case: &Case, r: &ValidationReport) -> Vec<String> {
    let mut bad = Vec::new();
    let f = r.failure.as_ref();
    let got = match f {
        None => "valid".to_string(),
        Some(f) => match f.step {
            Some(n) => format!("step {n}"),
            None => "goal".to_string(),
        },
    };
    if got != case.expect {
        bad.push(format!("expected {}, got {got}: {:?}", case.expect, r.failure));
    }
    if r.valid != (case.expect == "valid") {
        bad.push(format!("valid = {}", r.valid));
    }
    if let Some(c) = case.cost {
        if r.action_cost != c {
            bad.push(format!("cost {} != {c}", r.action_cost));
        }
    }
    if let Some(m) = case.metric {
        if r.metric != m {
            bad.push(format!("metric {} != {m}", r.metric));
        }
    }
    if let Some(u) = case.unit_cost {
        if r.unit_cost != u {
            bad.push(format!("unit_cost {} != {u}", r.unit_cost));
        }
    }
    if let Some(v) = &case.violated {
        if &r.violated_preferences != v {
            bad.push(format!("violated {:?} != {v:?}", r.violated_preferences));
        }
    }
    let empty = Vec::new();
    let (unsat, reason, advice) = match f {
        Some(f) => (&f.unsatisfied, f.reason.as_str(), &f.advice),
        None => (&empty, "", &empty),
    };
    for u in &case.unsatisfied {
        if !unsat.contains(u) {
            bad.push(format!("unsatisfied lacks {u}: {unsat:?}"));
        }
    }
    for s in &case.reason_has {
        if !reason.contains(s.as_str()) {
            bad.push(format!("reason lacks `{s}`: {reason}"));
        }
    }
    for s in &case.advice_has {
        if !advice.iter().any(|a| a.contains(s.as_str())) {
            bad.push(format!("advice lacks `{s}`: {advice:?}"));
        }
    }
    for a in &case.state_has {
        if !r.final_state.contains(a) {
            bad.push(format!("final state lacks {a}"));
        }
    }
    for a in &case.state_lacks {
        if r.final_state.contains(a) {
            bad.push(format!("final state has {a}"));
        }
    }
    bad
}

#[test]
fn reference_cases() {
    let cases = cases();
    assert!(cases.len() >= 25, "cases.toml has {} cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let (d, p, plan) = case.load();
        let r = validate(&d, &p, &plan);
        for b in check(case, &r) {
            failures.push(format!("{}: {b}", case.name()));
        }
        // A failing step is named by its position and its text.
        if let Some(f) = &r.failure {
            if let Some(n) = f.step {
                let want = plan.get(n - 1).map(|s| s.to_string());
                if f.action != want {
                    failures.push(format!("{}: action {:?} != {want:?}", case.name(), f.action));
                }
                if r.steps != n - 1 {
                    failures.push(format!(
                        "{}: {} steps applied before step {n}",
                        case.name(),
                        r.steps
                    ));
                }
            }
        } else if r.steps != plan.len() {
            failures.push(format!("{}: steps {} != {}", case.name(), r.steps, plan.len()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Every bundled domain folder with a problem file has at least one reference plan in
/// cases.toml that validates. A folder without a `domain.pddl` (`domains/families/`) is a
/// collection: its sub-folders are checked the same way; a domain with no problem file is a
/// template the benchmarks generate problems for.
#[test]
fn every_bundled_domain_has_a_valid_reference_plan() {
    let valid: HashSet<String> = cases()
        .iter()
        .filter(|c| c.expect == "valid" && c.domain.starts_with("domains/"))
        .map(|c| c.domain.clone())
        .collect();
    let mut missing = Vec::new();
    let mut checked = 0;
    let mut dirs = vec![path("domains")];
    while let Some(d) = dirs.pop() {
        for entry in std::fs::read_dir(&d).expect("domains/") {
            let dir = entry.expect("entry").path();
            if !dir.is_dir() {
                continue;
            }
            let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
            if name == "microwave-flawed" {
                continue; // unsolvable by design
            }
            if !dir.join("domain.pddl").exists() {
                dirs.push(dir);
                continue;
            }
            let has_problem = std::fs::read_dir(&dir).expect("folder").flatten().any(|e| {
                let n = e.file_name().to_string_lossy().to_string();
                n.starts_with("problem") && n.ends_with(".pddl")
            });
            if !has_problem {
                continue;
            }
            checked += 1;
            let rel = dir.strip_prefix(path("")).expect("under the crate").display().to_string();
            if !valid.contains(&format!("{rel}/domain.pddl")) {
                missing.push(rel);
            }
        }
    }
    assert!(checked >= 8, "only {checked} domain folders were found");
    assert!(missing.is_empty(), "no valid reference plan for {missing:?}");
}

/// The beer plans of the seed's table: 7 steps leave the fridge open, the LLM's 8 close it.
#[test]
fn beer_seed_table() {
    let (d, p) = load_files(&path("domains/beer/domain.pddl"), &path("domains/beer/problem.pddl"))
        .expect("beer loads");
    let read =
        |f: &str| parse_plan(&std::fs::read_to_string(path(f)).expect("plan")).expect("parses");
    let fd = read("domains/beer/fast-downward.plan");
    let llm = read("domains/beer/llm-close-fridge.plan");
    assert_eq!(fd.len(), 7);
    assert_eq!(llm.len(), 8);
    assert_eq!(llm.get(3).map(|s| s.to_string()).as_deref(), Some("(close-fridge robot)"));
    let states = trace(&d, &p, &fd).expect("fd plan applies");
    let last = states.last().expect("7 states");
    assert!(
        last.contains(&"(fridge-open)".to_string())
            && !last.contains(&"(fridge-closed)".to_string())
    );
    // The fridge is opened by step 3 and never closed again.
    for (i, s) in states.iter().enumerate().skip(2) {
        assert!(s.contains(&"(fridge-open)".to_string()), "after step {}: {s:?}", i + 1);
    }
    // No action puts the opener back: it is held to the end.
    assert!(d.actions.iter().all(|a| a.name.as_str() != "put-down-tool"));
    assert!(last.contains(&"(holding robot bottle-opener)".to_string()));
}

// ---------------------------------------------------------------------------------------------
// Corruptions derived from the optimal reference plans.

/// The declared types of every object and constant.
fn object_types(d: &Domain, p: &Problem) -> HashMap<String, Vec<String>> {
    let mut m: HashMap<String, Vec<String>> = HashMap::new();
    for o in d.constants.iter().chain(&p.objects) {
        m.entry(o.name.text.clone()).or_default().extend(o.ty.0.iter().map(|t| t.text.clone()));
    }
    m
}

/// True iff type `t` is `want` or a descendant of it (a second, independent walk of the
/// hierarchy, so the test does not trust the validator's).
fn is_subtype(d: &Domain, t: &str, want: &str) -> bool {
    let mut seen = HashSet::new();
    let mut stack = vec![t.to_string()];
    while let Some(x) = stack.pop() {
        if x == want || want == "object" {
            return true;
        }
        if seen.insert(x.clone()) {
            for decl in d.types.iter().filter(|decl| decl.name.as_str() == x) {
                stack.extend(decl.parent.0.iter().map(|n| n.text.clone()));
            }
        }
    }
    false
}

fn fits(d: &Domain, types: &HashMap<String, Vec<String>>, obj: &str, param: &TypedName) -> bool {
    let have = types.get(obj).cloned().unwrap_or_default();
    param.ty.0.iter().any(|w| have.iter().any(|h| is_subtype(d, h, w.as_str())))
}

/// The positive atoms of a step's top-level precondition conjunction, ground.
fn positive_preconditions(d: &Domain, step: &PlanStep) -> Vec<String> {
    let Some(a) = d.action(&step.action) else { return Vec::new() };
    let binding: HashMap<&str, &str> = a
        .params
        .iter()
        .map(|p| p.name.as_str())
        .zip(step.args.iter().map(|s| s.as_str()))
        .collect();
    let mut out = Vec::new();
    let mut stack = vec![&a.precondition];
    while let Some(c) = stack.pop() {
        match c {
            Condition::And(cs) => stack.extend(cs.iter()),
            Condition::Atom(atom) => {
                let args: Vec<&str> = atom
                    .args
                    .iter()
                    .map(|t| match t {
                        Term::Var(v) => binding.get(v.as_str()).copied().unwrap_or("?"),
                        Term::Const(c) => c.as_str(),
                    })
                    .collect();
                let mut s = format!("({}", atom.predicate);
                for x in args {
                    s.push(' ');
                    s.push_str(x);
                }
                s.push(')');
                out.push(s);
            }
            _ => {}
        }
    }
    out
}

fn failing_step(r: &ValidationReport) -> Option<Option<usize>> {
    r.failure.as_ref().map(|f| f.step)
}

/// Corruptions that break any valid plan at a known step: two adjacent steps swapped where the
/// second needs an atom the first adds, and an unknown or wrongly typed argument. Only the first
/// `limit` steps are corrupted.
fn check_swaps_and_bad_arguments(
    d: &Domain,
    p: &Problem,
    plan: &[PlanStep],
    name: &str,
    limit: usize,
    problems: &mut Vec<String>,
    counts: &mut (usize, usize, usize, usize),
) {
    let plan = plan.to_vec();
    // Two adjacent steps swapped, where the second needs an atom the first adds: the
    //    swapped plan must fail exactly there, naming that atom.
    let traces = trace_steps(d, p, &plan).expect("a valid plan traces");
    let init = cogent::validate::initial_state(d, p).expect("initial state");
    for i in 0..plan.len().saturating_sub(1).min(limit) {
        let before = if i == 0 { &init } else { &traces[i - 1].state };
        let (Some(first), Some(second)) = (plan.get(i), plan.get(i + 1)) else { continue };
        let needed: Vec<String> = positive_preconditions(d, second)
            .into_iter()
            .filter(|a| traces[i].added.contains(a) && !before.contains(a))
            .collect();
        if needed.is_empty() {
            continue;
        }
        let mut c = plan.clone();
        c.swap(i, i + 1);
        let r = validate(d, p, &c);
        counts.1 += 1;
        let f = r.failure.as_ref();
        if f.and_then(|f| f.step) != Some(i + 1) {
            problems.push(format!("{name}: swap {first} / {second}: {:?}", r.failure));
        } else if !needed.iter().any(|a| f.is_some_and(|f| f.unsatisfied.contains(a))) {
            problems.push(format!("{name}: swap {}: unsatisfied should name {needed:?}", i + 1));
        }
    }

    // Wrong arguments.
    let types = object_types(d, p);
    for (i, step) in plan.iter().enumerate().take(limit) {
        let Some(schema) = d.action(&step.action) else { continue };
        for (j, param) in schema.params.iter().enumerate() {
            // An unknown object.
            let mut c = plan.clone();
            c[i].args[j] = "no-such-object".to_string();
            let r = validate(d, p, &c);
            counts.2 += 1;
            let ok = r.failure.as_ref().is_some_and(|f| {
                f.step == Some(i + 1) && f.reason.contains("unknown object `no-such-object`")
            });
            if !ok {
                problems.push(format!(
                    "{name}: unknown object at {}.{}: {:?}",
                    i + 1,
                    j + 1,
                    r.failure
                ));
            }
            // A wrongly typed object (the first one that does not fit), if there is one.
            if let Some(wrong) = types.keys().filter(|o| !fits(d, &types, o, param)).min() {
                let mut c = plan.clone();
                c[i].args[j] = wrong.clone();
                let r = validate(d, p, &c);
                counts.3 += 1;
                let ok = r
                    .failure
                    .as_ref()
                    .is_some_and(|f| f.step == Some(i + 1) && f.reason.contains("must be of type"));
                if !ok {
                    problems.push(format!(
                        "{name}: wrong type {wrong} at {}.{}: {:?}",
                        i + 1,
                        j + 1,
                        r.failure
                    ));
                }
            }
        }
    }
}

#[test]
fn corrupted_optimal_plans_are_rejected_at_the_right_step() {
    let mut problems = Vec::new();
    let mut counts = (0, 0, 0, 0);
    for case in cases().iter().filter(|c| c.optimal) {
        let (d, p, plan) = case.load();
        let name = case.name();
        assert!(validate(&d, &p, &plan).valid, "{name} is valid");

        // 1. A dropped step: a shorter plan than an optimal one cannot be valid; the prefix
        //    before the dropped step still applies.
        for i in 0..plan.len() {
            let mut c = plan.clone();
            c.remove(i);
            let r = validate(&d, &p, &c);
            counts.0 += 1;
            match failing_step(&r) {
                None => problems.push(format!("{name}: dropping step {} still valid", i + 1)),
                Some(Some(k)) if k <= i => {
                    problems.push(format!("{name}: dropping step {} fails early at {k}", i + 1))
                }
                _ => {}
            }
            if let Some(Some(k)) = failing_step(&r) {
                let want = c.get(k - 1).map(|s| s.to_string());
                if r.failure.as_ref().and_then(|f| f.action.clone()) != want {
                    problems.push(format!("{name}: drop {}: wrong action named", i + 1));
                }
            }
        }

        check_swaps_and_bad_arguments(&d, &p, &plan, &name, usize::MAX, &mut problems, &mut counts);

        // 3. Another object of the right type. No two objects of these tasks are
        //    interchangeable, so the plan must still be rejected, never before the changed step.
        let types = object_types(&d, &p);
        for (i, step) in plan.iter().enumerate() {
            let Some(schema) = d.action(&step.action) else { continue };
            for (j, param) in schema.params.iter().enumerate() {
                let current = &step.args[j];
                for other in types.keys().filter(|o| *o != current && fits(&d, &types, o, param)) {
                    let mut c = plan.clone();
                    c[i].args[j] = other.clone();
                    let r = validate(&d, &p, &c);
                    match failing_step(&r) {
                        None => problems.push(format!("{name}: {} with {other} still valid", c[i])),
                        Some(Some(k)) if k <= i => {
                            problems.push(format!("{name}: {} fails early", c[i]))
                        }
                        _ => {}
                    }
                }
            }
        }
    }
    println!(
        "corruptions checked: {} drops, {} swaps, {} unknown objects, {} wrong types",
        counts.0, counts.1, counts.2, counts.3
    );
    assert!(counts.0 > 50 && counts.1 > 20 && counts.2 > 50 && counts.3 > 30, "{counts:?}");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Plan steps and the action an unknown name resembles.
#[test]
fn unknown_action_and_wrong_arity_are_clear_failures() {
    let (d, p) = load_files(&path("domains/beer/domain.pddl"), &path("domains/beer/problem.pddl"))
        .expect("beer loads");
    let r = validate(&d, &p, &[PlanStep::new("mvoe", ["robot", "table", "fridge"])]);
    let f = r.failure.expect("fails");
    assert_eq!(f.step, Some(1));
    assert_eq!(f.reason, "unknown action `mvoe`");
    assert!(f.advice.iter().any(|a| a == "did you mean `move`?"), "{:?}", f.advice);
    let r = validate(&d, &p, &[PlanStep::new("move", ["robot", "table"])]);
    let f = r.failure.expect("fails");
    assert_eq!(f.reason, "`move` takes 3 argument(s), 2 given");
    assert!(
        f.advice.iter().any(|a| a.contains("(move ?r - robot ?from - location ?to - location)")),
        "{:?}",
        f.advice
    );
}

// ---------------------------------------------------------------------------------------------
// Traces.

#[test]
fn traces_agree_with_validation() {
    for case in cases() {
        let (d, p, plan) = case.load();
        let r = validate(&d, &p, &plan);
        let steps = trace_steps(&d, &p, &plan);
        let name = case.name();
        match (&r.failure, steps) {
            (Some(f), Err(e)) => {
                let cogent::validate::TraceError::StepFailed { failure, applied } = e;
                assert_eq!(f.step, failure.step, "{name}");
                assert_eq!(applied.len(), r.steps, "{name}");
            }
            (_, Ok(ts)) => {
                assert_eq!(ts.len(), plan.len(), "{name}");
                let mut state: HashSet<String> =
                    cogent::validate::initial_state(&d, &p).expect("init").into_iter().collect();
                for t in &ts {
                    for x in &t.deleted {
                        assert!(state.remove(x), "{name}: step {} deletes absent {x}", t.step);
                    }
                    for x in &t.added {
                        assert!(
                            state.insert(x.clone()),
                            "{name}: step {} adds present {x}",
                            t.step
                        );
                    }
                    let mut sorted: Vec<String> = state.iter().cloned().collect();
                    sorted.sort();
                    assert_eq!(sorted, t.state, "{name}: step {}", t.step);
                }
                assert_eq!(
                    ts.last().map(|t| &t.state).unwrap_or(&Vec::new()),
                    &r.final_state,
                    "{name}"
                );
            }
            (None, Err(e)) => panic!("{name}: valid but trace fails: {e}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Plan files.

#[derive(Deserialize)]
struct BadPlans {
    case: Vec<BadPlan>,
}

#[derive(Deserialize)]
struct BadPlan {
    file: String,
    line: usize,
    column: usize,
    message: String,
}

#[test]
fn bad_plan_files_give_line_numbered_errors() {
    let text =
        std::fs::read_to_string(path("tests/validate/bad-plans.toml")).expect("bad-plans.toml");
    let cases: BadPlans = toml::from_str(&text).expect("parses");
    assert!(cases.case.len() >= 6);
    for c in cases.case {
        let plan = std::fs::read_to_string(path(&format!("tests/validate/bad-plans/{}", c.file)))
            .expect("file");
        let e = parse_plan(&plan).expect_err(&c.file);
        let msg = e.to_string();
        assert_eq!(e.line(), c.line, "{}: {msg}", c.file);
        assert!(
            msg.starts_with(&format!("line {}, column {}:", c.line, c.column)),
            "{}: {msg}",
            c.file
        );
        assert!(msg.contains(&c.message), "{}: {msg}", c.file);
    }
}

#[test]
fn reference_plan_files_round_trip_and_declare_the_right_cost() {
    for case in cases().iter().filter(|c| c.expect == "valid") {
        let (d, p, plan) = case.load();
        let r = validate(&d, &p, &plan);
        let text = format_plan(&plan, r.action_cost, !r.unit_cost);
        assert_eq!(
            parse_plan(&text).expect("reparses").iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            plan.iter().map(|s| s.to_string()).collect::<Vec<_>>()
        );
        // A cost line in the file must agree with the validator.
        let original = std::fs::read_to_string(path(&case.plan)).expect("plan");
        if let Some(line) = original.lines().find(|l| l.trim_start().starts_with("; cost =")) {
            let last = text.lines().last().unwrap_or("");
            assert_eq!(line.trim(), last, "{}", case.plan);
        }
    }
}

/// Random plans over the domain's own action and object names never panic and always either
/// validate or name a step within the plan.
#[test]
fn random_plans_never_panic() {
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move |n: usize| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % n.max(1) as u64) as usize
    };
    let mut seen = HashSet::new();
    for case in cases() {
        if !seen.insert((case.domain.clone(), case.problem.clone())) {
            continue;
        }
        let (d, p, _) = case.load();
        let mut names: Vec<String> =
            p.objects.iter().chain(&d.constants).map(|o| o.name.text.clone()).collect();
        names.push("unknown-thing".into());
        let mut actions: Vec<String> = d.actions.iter().map(|a| a.name.text.clone()).collect();
        actions.push("no-such-action".into());
        for _ in 0..200 {
            let len = next(8);
            let plan: Vec<PlanStep> = (0..len)
                .map(|_| {
                    let a = actions[next(actions.len())].clone();
                    let arity =
                        d.action(&a).map_or(2, |s| s.params.len()) + usize::from(next(10) == 0);
                    PlanStep::new(a, (0..arity).map(|_| names[next(names.len())].clone()))
                })
                .collect();
            let r = validate(&d, &p, &plan);
            match r.failure.as_ref().and_then(|f| f.step) {
                Some(k) => assert!(k >= 1 && k <= plan.len() && r.steps == k - 1),
                None => assert_eq!(r.steps, plan.len()),
            }
        }
    }
}

/// A long plan validates quickly (interned atoms, bitset states).
#[test]
fn long_plan_is_fast() {
    let (d, p) = load_files(
        &path("domains/tidy-table/domain.pddl"),
        &path("domains/tidy-table/problem.pddl"),
    )
    .expect("tidy-table loads");
    let mut plan = Vec::new();
    for _ in 0..10_000 {
        plan.push(PlanStep::new("move", ["robot1", "dining-table", "kitchen-shelf"]));
        plan.push(PlanStep::new("move", ["robot1", "kitchen-shelf", "dining-table"]));
    }
    let optimal = parse_plan(
        &std::fs::read_to_string(path("domains/tidy-table/optimal.plan")).expect("plan"),
    )
    .expect("parses");
    plan.extend(optimal);
    let start = std::time::Instant::now();
    let r = validate(&d, &p, &plan);
    let elapsed = start.elapsed();
    println!("validated {} steps in {elapsed:?}", plan.len());
    assert!(r.valid, "{:?}", r.failure);
    assert_eq!(r.action_cost, 20_007);
    // About 0.1 s unoptimised; a per-step recompilation or state copy of the whole task would
    // take minutes. The bound is loose for two loaded cores.
    assert!(elapsed.as_secs_f64() < 20.0, "{} steps took {elapsed:?}", plan.len());
}

/// 50,000 actions compile in linear time (collecting each predicate's adders scanned the list
/// of adders so far per action: 18.6 s optimised).
#[test]
fn fifty_thousand_actions_compile_in_linear_time() {
    let n = 50_000;
    let mut d = String::from("(define (domain wide) (:requirements :strips) (:predicates (p) (q))");
    for i in 0..n {
        d.push_str(&format!(
            "(:action a{i} :parameters () :precondition (q) :effect (and (p) (not (q))))"
        ));
    }
    d.push(')');
    let p = "(define (problem wide) (:domain wide) (:init (q)) (:goal (p)))";
    let d = cogent::pddl::parse_domain(&d).expect("parses");
    let p = cogent::pddl::parse_problem(p).expect("parses");
    let start = std::time::Instant::now();
    let r = validate(&d, &p, &[PlanStep::new("a49999", [] as [&str; 0])]);
    let elapsed = start.elapsed();
    println!("validated against {n} actions in {elapsed:?}");
    assert!(r.valid, "{:?}", r.failure);
    assert!(elapsed.as_secs_f64() < 30.0, "{elapsed:?} for {n} actions");
}

// ---------------------------------------------------------------------------------------------
// IPC plans (Fast Downward's) on the shared benchmarks.

#[test]
fn fast_downward_plans_on_ipc_problems_validate() {
    // `../shared` from the repository root; COGENT_SHARED overrides it (for worktrees that do
    // not sit beside it).
    let shared = match std::env::var_os("COGENT_SHARED") {
        Some(dir) => PathBuf::from(dir).join("benchmarks/ipc"),
        None => PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/benchmarks/ipc")),
    };
    let shared = shared.as_path();
    if !shared.is_dir() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{} is absent under CI=true",
            shared.display()
        );
        println!("SKIP: {} is absent", shared.display());
        return;
    }
    let dir = path("tests/validate/ipc-plans");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        panic!("{} is missing", dir.display());
    };
    let mut checked = 0;
    let mut problems = Vec::new();
    let mut counts = (0, 0, 0, 0);
    for entry in entries {
        let file = entry.expect("entry").path();
        if file.extension().and_then(|e| e.to_str()) != Some("plan") {
            continue;
        }
        let text = std::fs::read_to_string(&file).expect("plan");
        // Header: `; ipc: DOMAIN_DIR PROBLEM DOMAIN_FILE`
        let header = text.lines().find_map(|l| l.strip_prefix("; ipc: ")).expect("ipc header");
        let parts: Vec<&str> = header.split_whitespace().collect();
        let [domain_dir, problem, domain_file] = parts[..] else { panic!("bad header {header}") };
        let base = shared.join(domain_dir);
        let (d, p) = load_files(&base.join(domain_file), &base.join(problem))
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let plan = parse_plan(&text).expect("parses");
        let r = validate(&d, &p, &plan);
        assert!(r.valid, "{}: {:?}", file.display(), r.failure);
        let declared: i64 = text
            .lines()
            .find_map(|l| l.strip_prefix("; cost = "))
            .and_then(|l| l.split_whitespace().next())
            .and_then(|n| n.parse().ok())
            .expect("cost line");
        assert_eq!(r.action_cost, declared, "{}", file.display());
        check_swaps_and_bad_arguments(
            &d,
            &p,
            &plan,
            &file.display().to_string(),
            10,
            &mut problems,
            &mut counts,
        );
        // Dropping the last step breaks an FD plan (its last step is always needed).
        let mut short = plan.clone();
        short.pop();
        assert!(
            !validate(&d, &p, &short).valid,
            "{}: plan minus its last step is still valid",
            file.display()
        );
        checked += 1;
    }
    assert!(checked >= 20, "only {checked} IPC plans");
    println!(
        "IPC corruptions: {} swaps, {} unknown objects, {} wrong types",
        counts.1, counts.2, counts.3
    );
    assert!(counts.1 > 100 && counts.2 > 500 && counts.3 > 100, "{counts:?}");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// The CLI.

fn cogent(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cogent"))
        .args(args)
        .current_dir(ROOT)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_exit_codes_and_json() {
    let beer = ["validate", "domains/beer/domain.pddl", "domains/beer/problem.pddl"];
    let with = |plan: &str, extra: &[&str]| {
        let mut v: Vec<&str> = beer.to_vec();
        v.push(plan);
        v.extend_from_slice(extra);
        cogent(&v)
    };
    let (code, out, _) = with("domains/beer/fast-downward.plan", &[]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("Plan valid: 7 steps, cost 7 (unit cost)"), "{out}");

    let (code, out, _) = with("domains/beer/fast-downward.plan", &["--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["valid"], true);
    assert_eq!(v["steps"], 7);
    assert_eq!(v["action_cost"], 7);
    assert!(v["final_state"].as_array().is_some_and(|a| a.iter().any(|x| x == "(fridge-open)")));

    let mw = [
        "validate",
        "tests/validate/microwave-turn-on/domain.pddl",
        "domains/microwave/problem.pddl",
        "tests/validate/microwave-turn-on/seed-suggested.plan",
    ];
    let (code, out, _) = cogent(&mw);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("step 3 (put-in robot1 soup-bowl microwave1 microwave-loc) (line 5)"),
        "{out}"
    );
    assert!(out.contains("Set (holding robot1 soup-bowl) to true"), "{out}");
    let mut mwj = mw.to_vec();
    mwj.push("--json");
    let (code, out, _) = cogent(&mwj);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    // The JSON is exactly the library's report.
    let report: ValidationReport = serde_json::from_value(v.clone()).expect("a report");
    let (d, p) = load_files(&path(mw[1]), &path(mw[2])).expect("loads");
    let plan = parse_plan(&std::fs::read_to_string(path(mw[3])).expect("plan")).expect("parses");
    assert_eq!(report, validate(&d, &p, &plan));
    assert_eq!(v["failure"]["step"], 3);
    assert_eq!(v["failure"]["unsatisfied"][0], "(holding robot1 soup-bowl)");

    let (code, _, err) = with("tests/validate/bad-plans/garbage.plan", &[]);
    assert_eq!(code, 2);
    assert!(err.contains("garbage.plan: line 3, column 1"), "{err}");
    let (code, _, err) = with("no/such/file.plan", &[]);
    assert_eq!(code, 2);
    assert!(err.contains("cannot read"), "{err}");
    // A PDDL error is an input error, shown with the parser's diagnostic.
    let (code, _, err) = cogent(&[
        "validate",
        "tests/validate/bad-plans/garbage.plan",
        "domains/beer/problem.pddl",
        "domains/beer/fast-downward.plan",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("garbage.plan:"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// The bundled domains have the properties their READMEs claim (solved with Cogent's planner;
// every plan it returns has passed the validator).

fn solve(
    domain: &str,
    problem: &str,
    algorithm: cogent::search::Algorithm,
    heuristic: cogent::search::HeuristicKind,
    nodes: Option<u64>,
) -> cogent::planner::PlanReport {
    let (d, p) = load_files(&path(domain), &path(problem)).expect("loads");
    let mut options = cogent::planner::PlanOptions::default().with_time_limit(60.0);
    options.search.algorithm = algorithm;
    options.search.heuristic = heuristic;
    options.limits.nodes = nodes;
    cogent::planner::plan(&d, &p, &options, &cogent::search::CancelToken::new(), &mut |_| {})
        .expect("plans")
}

#[test]
fn bundled_domains_have_their_stated_properties() {
    use cogent::planner::Status;
    use cogent::search::{Algorithm::Astar, HeuristicKind::*};
    let optimal = |dir: &str, problem: &str| {
        solve(
            &format!("domains/{dir}/domain.pddl"),
            &format!("domains/{dir}/{problem}"),
            Astar,
            LmCut,
            None,
        )
    };
    let final_state = |r: &cogent::planner::PlanReport| {
        r.validation.as_ref().map(|v| v.final_state.clone()).unwrap_or_default()
    };
    // (domain, problem, optimal cost, facts true at the end, facts false at the end).
    // Every optimal cost here was checked once with Fast Downward's A* + LM-cut
    // (`../shared/tools/fast-downward DOMAIN PROBLEM --search "astar(lmcut())"`, 2026-12-16):
    // beer 7 and fridge-closed 8, microwave 11 and door-closed 12, cube-black-dot 7,
    // cube-black-dot-large 15 and three-dots 23, tidy-table 7, glass-of-water 5 (and kitchen
    // 19, bake 12, stated in domains/README.md).
    type Expectation =
        (&'static str, &'static str, i64, &'static [&'static str], &'static [&'static str]);
    let expectations: &[Expectation] = &[
        ("beer", "problem.pddl", 7, &["(fridge-open)"], &["(fridge-closed)"]),
        ("beer", "problem-fridge-closed.pddl", 8, &["(fridge-closed)"], &[]),
        (
            "microwave",
            "problem.pddl",
            11,
            &["(door-open microwave1)", "(food-hot soup-bowl)"],
            &["(door-closed microwave1)"],
        ),
        ("microwave", "problem-door-closed.pddl", 12, &["(door-closed microwave1)"], &[]),
        (
            "cube-black-dot",
            "problem.pddl",
            7,
            &["(correct-cube-on-platform cube-a platform-b)"],
            &[],
        ),
        ("cube-black-dot-large", "problem.pddl", 15, &[], &[]),
        ("cube-black-dot-large", "problem-three-dots.pddl", 23, &[], &[]),
        ("tidy-table", "problem.pddl", 7, &["(hand-empty robot1)"], &[]),
        (
            "glass-of-water",
            "problem.pddl",
            5,
            &["(tap-open kitchen-tap)"],
            &["(tap-closed kitchen-tap)"],
        ),
    ];
    for (dir, problem, cost, has, lacks) in expectations {
        let r = optimal(dir, problem);
        assert_eq!(r.status, Status::Solved, "{dir}/{problem}");
        assert_eq!(r.cost, Some(*cost), "{dir}/{problem}: {:?}", r.plan.lines());
        assert_eq!(r.plan.len() as i64, *cost, "{dir}/{problem}: unit cost");
        let state = final_state(&r);
        for a in *has {
            assert!(
                state.contains(&a.to_string()),
                "{dir}/{problem}: optimal plan should end with {a}"
            );
        }
        for a in *lacks {
            assert!(
                !state.contains(&a.to_string()),
                "{dir}/{problem}: optimal plan should end without {a}"
            );
        }
    }
    // With the closed fridge as a soft goal (the seed's ablation) the optimal plan closes it.
    let r = optimal("beer", "problem-soft-goal.pddl");
    assert_eq!(r.status, Status::Solved);
    assert_eq!(r.plan.len(), 8, "{:?}", r.plan.lines());
    assert!(r.plan.lines().contains(&"(close-fridge robot)".to_string()));
    assert_eq!(r.validation.as_ref().map(|v| v.violated_preferences.len()), Some(0));
    // The flawed microwave is unsolvable, and the explanation points at microwave-on.
    let r = optimal("microwave-flawed", "problem.pddl");
    assert_eq!(r.status, Status::Unsolvable);
    let why = serde_json::to_string(&r.explanation).expect("json");
    assert!(why.contains("microwave-on"), "{why}");
    // The large cube task is hard for blind search and easy for LM-cut and h_FF.
    let large =
        ("domains/cube-black-dot-large/domain.pddl", "domains/cube-black-dot-large/problem.pddl");
    let blind = solve(large.0, large.1, Astar, Blind, Some(20_000));
    assert_eq!(blind.status, Status::Limit, "blind A* should need more than 20,000 expansions");
    for h in [LmCut, Ff] {
        let r = solve(large.0, large.1, Astar, h, None);
        assert_eq!(r.status, Status::Solved);
        assert!(r.expanded < 100, "{h:?}: {} expansions", r.expanded);
    }
}

/// Tasks the type checker would reject (parsed without it) still give clean failures.
#[test]
fn unchecked_inputs_fail_cleanly() {
    use cogent::pddl::{parse_domain, parse_problem};
    let d = parse_domain(
        "(define (domain d) (:requirements :strips :typing) (:types box)
           (:predicates (p ?x - box))
           (:action good :parameters (?x - box) :precondition (p ?x) :effect (not (p ?x)))
           (:action bad-arity :parameters (?x - box) :precondition (p ?x ?x) :effect (p ?x))
           (:action unbound :parameters () :precondition (p ?y) :effect (and))
           (:action undeclared :parameters (?x - box) :precondition (q ?x) :effect (and)))",
    )
    .expect("parses");
    let p = parse_problem(
        "(define (problem q) (:domain d) (:objects b1 - box) (:init (p b1)) (:goal (p b1)))",
    )
    .expect("parses");
    let expect = |step: &str, reason: &str| {
        let plan = parse_plan(step).expect("plan");
        let r = validate(&d, &p, &plan);
        let f = r.failure.unwrap_or_else(|| panic!("{step} should fail"));
        assert_eq!(f.step, Some(1), "{step}");
        assert!(f.reason.contains(reason), "{step}: {}", f.reason);
    };
    expect("(bad-arity b1)", "predicate `p` takes 1 argument(s), 2 given");
    expect("(unbound)", "unbound variable ?y");
    expect("(undeclared b1)", "unknown predicate `q`");
    // A broken action does not spoil the others.
    let r = validate(&d, &p, &parse_plan("(good b1)").expect("plan"));
    assert_eq!(
        (r.steps, r.failure.map(|f| f.step)),
        (1, Some(None)),
        "good applies, then the goal fails"
    );
    assert!(validate(&d, &p, &[]).valid);

    // An initial state naming an undeclared object: no step can run.
    let p2 = parse_problem(
        "(define (problem q) (:domain d) (:objects b1 - box) (:init (p ghost)) (:goal (p b1)))",
    )
    .expect("parses");
    let r = validate(&d, &p2, &[]);
    let f = r.failure.expect("fails");
    assert_eq!(f.step, None);
    assert!(f.reason.contains("initial state: unknown object or constant `ghost`"), "{}", f.reason);
    assert!(trace(&d, &p2, &[]).is_err());
}
