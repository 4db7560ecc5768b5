//! Grounder tests: the IPC suite grounds, with stable counts and no unreachable preconditions;
//! hand-checked counts on tiny tasks; the unsolvability explanation.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cogent::ground::{explain, ground};
use cogent::pddl::{parse_domain, parse_problem};
use cogent::task::Task;

/// `../shared` from the repository root; from a worktree under `/work/wt/NAME`, `../../shared`.
fn shared_dir(sub: &str) -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let candidates = [root.join("../shared").join(sub), root.join("../../shared").join(sub)];
    let found = candidates.iter().find(|d| d.is_dir()).cloned();
    if found.is_none() {
        println!("skipping: {} is absent", candidates[0].display());
    }
    found
}

/// (domain folder, domain file, problem file) for every IPC problem, sorted.
fn ipc_problems(dir: &Path) -> Vec<(String, PathBuf, PathBuf)> {
    let mut out = Vec::new();
    let mut folders: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("readable benchmark dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    for f in folders {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let mut files: Vec<PathBuf> = std::fs::read_dir(&f)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "pddl"))
            .collect();
        files.sort();
        for p in files {
            let fname = p.file_name().unwrap().to_string_lossy().to_string();
            if fname.contains("domain") {
                continue;
            }
            out.push((name.clone(), f.join("domain.pddl"), p));
        }
    }
    out
}

fn load(domain: &Path, problem: &Path) -> (cogent::pddl::Domain, cogent::pddl::Problem) {
    let d = std::fs::read_to_string(domain).unwrap();
    let p = std::fs::read_to_string(problem).unwrap();
    let d = parse_domain(&d).unwrap_or_else(|e| panic!("{}: {e:?}", domain.display()));
    let p = parse_problem(&p).unwrap_or_else(|e| panic!("{}: {e:?}", problem.display()));
    (d, p)
}

/// Facts reachable from init ignoring deletes (on the grounded task itself).
fn relaxed_reachable(task: &Task) -> Vec<bool> {
    let mut r = vec![false; task.facts.len()];
    for &f in &task.init {
        r[f as usize] = true;
    }
    loop {
        let mut changed = false;
        for o in &task.operators {
            if !o.pre.iter().all(|&f| r[f as usize]) {
                continue;
            }
            for &f in &o.add {
                if !r[f as usize] {
                    r[f as usize] = true;
                    changed = true;
                }
            }
            for ce in &o.cond_effects {
                if ce.condition.iter().all(|&f| r[f as usize]) {
                    for &f in &ce.add {
                        if !r[f as usize] {
                            r[f as usize] = true;
                            changed = true;
                        }
                    }
                }
            }
        }
        if !changed {
            return r;
        }
    }
}

/// Structural invariants every grounded task must satisfy.
fn check_task(label: &str, task: &Task) {
    let n = task.facts.len() as u32;
    let sorted = |v: &[u32]| v.windows(2).all(|w| w[0] < w[1]) && v.iter().all(|&f| f < n);
    assert!(sorted(&task.init), "{label}: init sorted and in range");
    assert!(sorted(&task.goal), "{label}: goal sorted and in range");
    let reach = relaxed_reachable(task);
    for o in &task.operators {
        assert!(o.name.starts_with('(') && o.name.ends_with(')'), "{label}: op name {}", o.name);
        assert_eq!(o.name, o.name.to_lowercase(), "{label}: lower-case name");
        assert!(sorted(&o.pre) && sorted(&o.add) && sorted(&o.del), "{label}: {} sorted", o.name);
        assert!(
            o.del.iter().all(|d| !o.add.contains(d)),
            "{label}: {} add and del overlap",
            o.name
        );
        for &f in &o.pre {
            assert!(
                reach[f as usize],
                "{label}: {} needs unreachable {}",
                o.name, task.facts[f as usize]
            );
        }
        for ce in &o.cond_effects {
            assert!(!ce.condition.is_empty(), "{label}: {} empty condition", o.name);
            assert!(sorted(&ce.condition), "{label}: {} condition sorted", o.name);
        }
    }
}

/// Expected (operators, facts) per IPC problem, regenerated with `COGENT_BLESS=1`.
const COUNTS: &str = "tests/ground/ipc_counts.tsv";
/// Tasks with more recorded operators than this are skipped by unoptimised test builds.
const HEAVY_OPS: usize = 20_000;

#[test]
fn ipc_suite_grounds() {
    let Some(dir) = shared_dir("benchmarks/ipc") else { return };
    let counts_path = Path::new(env!("CARGO_MANIFEST_DIR")).join(COUNTS);
    let expected: BTreeMap<String, (usize, usize)> = std::fs::read_to_string(&counts_path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| {
            let c: Vec<&str> = l.split('\t').collect();
            Some((c.first()?.to_string(), (c.get(1)?.parse().ok()?, c.get(2)?.parse().ok()?)))
        })
        .collect();
    let bless = std::env::var("COGENT_BLESS").is_ok();
    let mut got = BTreeMap::new();
    let mut slowest: Vec<(f64, String, usize)> = Vec::new();
    let only = std::env::var("COGENT_GROUND_ONLY").ok();
    let mut failures: Vec<String> = Vec::new();
    let mut skipped: Vec<String> = Vec::new();
    for (dom, dfile, pfile) in ipc_problems(&dir) {
        let key = format!("{dom}/{}", pfile.file_name().unwrap().to_string_lossy());
        if only.as_ref().is_some_and(|o| !key.contains(o.as_str())) {
            continue;
        }
        // Unoptimised builds skip the heaviest tasks (set COGENT_GROUND_ALL=1 to include them).
        let heavy = expected.get(&key).is_some_and(|&(ops, _)| ops > HEAVY_OPS);
        if heavy && cfg!(debug_assertions) && std::env::var("COGENT_GROUND_ALL").is_err() {
            skipped.push(key);
            continue;
        }
        let (d, p) = load(&dfile, &pfile);
        let g = match ground(&d, &p) {
            Ok(g) => g,
            Err(e) => {
                failures.push(format!("{key}: {e}"));
                continue;
            }
        };
        if g.stats.ms > 300.0 {
            println!("slow: {key} {:.0} ms {} ops", g.stats.ms, g.stats.operators);
        }
        if std::env::var("COGENT_GROUND_DUMP").is_ok() {
            for o in &g.task.operators {
                println!("op {}", o.name);
            }
        }
        check_task(&key, &g.task);
        assert!(
            !g.task.goal.is_empty()
                || matches!(p.goal, cogent::pddl::Condition::And(ref v) if v.is_empty()),
            "{key}: empty goal"
        );
        slowest.push((g.stats.ms, key.clone(), g.stats.operators));
        got.insert(key, (g.stats.operators, g.stats.facts));
    }
    if !skipped.is_empty() {
        println!(
            "skipped {} tasks with more than {HEAVY_OPS} operators in this unoptimised build (COGENT_GROUND_ALL=1 includes them)",
            skipped.len()
        );
    }
    assert!(failures.is_empty(), "grounding failed:\n{}", failures.join("\n"));
    slowest.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (ms, k, ops) in slowest.iter().take(15) {
        println!("ground {k}: {ms:.1} ms, {ops} operators");
    }
    if bless {
        // Skipped (heavy) tasks keep their recorded counts.
        let mut all = expected.clone();
        all.extend(got.iter().map(|(k, v)| (k.clone(), *v)));
        let mut s = String::new();
        for (k, (o, f)) in &all {
            s.push_str(&format!("{k}\t{o}\t{f}\n"));
        }
        std::fs::write(&counts_path, s).unwrap();
        return;
    }
    let mut mismatches = Vec::new();
    for (k, v) in &got {
        match expected.get(k) {
            Some(e) if e != v => mismatches.push(format!("{k}: expected {e:?}, got {v:?}")),
            Some(_) => {}
            None => println!("no recorded counts for {k} (bless with COGENT_BLESS=1)"),
        }
    }
    assert!(
        mismatches.is_empty(),
        "count changes (re-bless with COGENT_BLESS=1 if intended):\n{}",
        mismatches.join("\n")
    );
}

fn bundled(name: &str) -> (cogent::pddl::Domain, cogent::pddl::Problem) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains").join(name);
    load(&root.join("domain.pddl"), &root.join("problem.pddl"))
}

#[test]
fn flawed_microwave_explanation_points_at_microwave_on_and_wait_finish() {
    let (d, p) = bundled("microwave-flawed");
    let e = explain(&d, &p);
    println!("{e}\n{}", serde_json::to_string_pretty(&e).unwrap());
    assert!(!e.relaxed_reachable);
    assert_eq!(e.unreachable_goals, vec!["(food-hot soup-bowl)"]);
    assert_eq!(e.root_causes, vec!["microwave-on"]);
    let first = e.blocked_actions.first().expect("a blocked action");
    assert_eq!(first.action, "wait-finish");
    assert_eq!(first.blamed_preconditions, vec!["(microwave-on ?m)"]);
    assert!(first.reason.contains("no action adds microwave-on"), "{}", first.reason);
    assert_eq!(first.root_causes, vec!["microwave-on"]);
    let mo =
        e.unachievable_predicates.iter().find(|p| p.predicate == "microwave-on").expect("listed");
    assert_eq!(mo.init_atoms, 0);
    assert_eq!(mo.needed_by, vec!["wait-finish"]);
    assert!(
        e.unachievable_predicates.iter().all(|p| p.predicate != "food-hot"),
        "wait-finish adds it"
    );
    assert!(e.undeletable_predicates.contains(&"food-hot".to_string()));
    let shown = e.to_string();
    assert!(shown.contains("microwave-on") && shown.contains("wait-finish"), "{shown}");
    assert!(shown.lines().count() <= 6, "a few short lines: {shown}");
    // JSON with stable field names, and it round-trips.
    let json = serde_json::to_value(&e).unwrap();
    for k in [
        "unreachable_goals",
        "unachievable_predicates",
        "blocked_actions",
        "relaxed_reachable",
        "summary",
    ] {
        assert!(json.get(k).is_some(), "field {k}");
    }
    let b = &json["blocked_actions"][0];
    for k in ["action", "blamed_preconditions", "reason"] {
        assert!(b.get(k).is_some(), "blocked action field {k}");
    }
    let back: cogent::ground::Explanation = serde_json::from_value(json).unwrap();
    assert_eq!(back, e);
    // The grounded task keeps the unreachable goal atom, with nothing adding it.
    let t = ground(&d, &p).unwrap().task;
    let hot = t.facts.iter().position(|f| f == "(food-hot soup-bowl)").expect("goal fact") as u32;
    assert!(t.goal.contains(&hot));
    assert!(t
        .operators
        .iter()
        .all(|o| !o.add.contains(&hot) && o.cond_effects.iter().all(|c| !c.add.contains(&hot))));
}

#[test]
fn full_microwave_is_relaxed_reachable() {
    let (d, p) = bundled("microwave");
    let e = explain(&d, &p);
    assert!(e.relaxed_reachable, "{e}");
    assert!(e.unreachable_goals.is_empty() && e.root_causes.is_empty());
    assert!(e.blocked_actions.is_empty(), "{:?}", e.blocked_actions);
    assert!(e.summary.contains("relaxed-reachable"));
}

#[test]
fn blame_chains_through_blocked_adders() {
    // c needs (b), only added by mk-b, which needs (a), which nothing adds.
    let d = "(define (domain chain) (:requirements :strips)
      (:predicates (a) (b) (c) (s))
      (:action mk-b :parameters () :precondition (and (s) (a)) :effect (b))
      (:action mk-c :parameters () :precondition (b) :effect (c)))";
    let p = "(define (problem chain) (:domain chain) (:init (s)) (:goal (c)))";
    let e = explain(&parse_domain(d).unwrap(), &parse_problem(p).unwrap());
    assert_eq!(e.unreachable_goals, vec!["(c)"]);
    assert_eq!(e.root_causes, vec!["a"]);
    let acts: Vec<&str> = e.blocked_actions.iter().map(|b| b.action.as_str()).collect();
    assert_eq!(acts, vec!["mk-c", "mk-b"]);
    assert_eq!(e.blocked_actions[0].blamed_preconditions, vec!["(b)"]);
    assert!(
        e.blocked_actions[0].reason.contains("only added by mk-b"),
        "{}",
        e.blocked_actions[0].reason
    );
    assert_eq!(
        e.blocked_actions[1].blamed_preconditions,
        vec!["(a)"],
        "(s) holds, so only (a) is blamed"
    );
    assert_eq!(e.blocked_actions[0].root_causes, vec!["a"]);
}

#[test]
fn gripper_prob01_matches_fast_downward_operator_count() {
    let Some(dir) = shared_dir("benchmarks/ipc") else { return };
    let (d, p) = load(&dir.join("gripper/domain.pddl"), &dir.join("gripper/prob01.pddl"));
    let g = ground(&d, &p).unwrap();
    // FD's translator: "Translator operators: 34" (2 rooms, 4 balls, 2 grippers:
    // 2 moves + 16 picks + 16 drops).
    assert_eq!(g.task.operators.len(), 34);
    assert!(g.task.operators.iter().any(|o| o.name == "(pick ball1 rooma left)"));
    assert!(!g.task.general_cost);
    assert_eq!(g.task.goal.len(), 4);
}

/// End to end: the first two problems of every IPC domain are planned with the default
/// satisficing configuration and every plan found passes the independent validator (the
/// planner refuses to return a plan that does not), so a grounding bug shows up here.
#[test]
fn ipc_plans_from_the_grounded_task_validate() {
    use cogent::planner::{plan, PlanOptions, PlannerError, Status};
    use cogent::search::CancelToken;
    let Some(dir) = shared_dir("benchmarks/ipc") else { return };
    let mut per_domain: BTreeMap<String, usize> = BTreeMap::new();
    let mut solved = 0;
    let mut tried = 0;
    let mut bad = Vec::new();
    for (dom, dfile, pfile) in ipc_problems(&dir) {
        let n = per_domain.entry(dom.clone()).or_default();
        if *n >= 2 {
            continue;
        }
        *n += 1;
        let (d, p) = load(&dfile, &pfile);
        tried += 1;
        let options = PlanOptions::default().with_time_limit(5.0);
        match plan(&d, &p, &options, &CancelToken::new(), &mut |_| {}) {
            Ok(r) if r.status == Status::Solved => solved += 1,
            Ok(r) => println!("{dom}/{}: {}", pfile.display(), r.status.as_str()),
            Err(e @ PlannerError::InvalidPlan(_)) | Err(e @ PlannerError::BadOperatorName(_)) => {
                bad.push(format!("{dom}/{}: {e}", pfile.display()))
            }
            Err(e) => bad.push(format!("{dom}/{}: {e}", pfile.display())),
        }
    }
    println!("solved {solved} of {tried}");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert!(solved * 10 >= tried * 8, "solved only {solved} of {tried}");
}
