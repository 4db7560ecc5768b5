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
        // CI has `../shared`: a missing one there is a broken set-up, not a reason to pass.
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{} is absent under CI=true",
            candidates[0].display()
        );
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
            Err(e @ PlannerError::InvalidPlan(_)) => {
                bad.push(format!("{dom}/{}: {e}", pfile.display()))
            }
            Err(e) => bad.push(format!("{dom}/{}: {e}", pfile.display())),
        }
    }
    println!("solved {solved} of {tried}");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert!(solved * 10 >= tried * 8, "solved only {solved} of {tried}");
}

// ---------------------------------------------------------------------------------------------
// Pathological inputs (`tests/regressions/ground/`, or generated here): the grounder stops with
// "too large" while enumerating, the quadratic paths are gone, and `--time-limit` /
// `--memory-limit` bound the whole run. The bounds are loose (an unoptimised build on two
// loaded cores); the failures they guard against took minutes or gigabytes.

/// One run of the `cogent` binary: exit code, stdout, stderr, wall time, peak RSS in MB.
struct Measured {
    code: i32,
    stdout: String,
    stderr: String,
    secs: f64,
    peak_mb: f64,
}

/// Runs `cogent ARGS` under an address-space limit of `max_mb` (`RLIMIT_AS`, enforced by the
/// kernel: past it allocation fails and the run aborts), measuring wall time and peak resident
/// memory (`wait4`; it includes what the child inherited before `exec`, so it is printed, not
/// asserted); killed after `timeout` seconds.
fn cogent_measured(args: &[&str], timeout: f64, max_mb: u64) -> Measured {
    use std::io::Read;
    use std::os::unix::process::CommandExt;
    use std::process::{Command, Stdio};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let start = std::time::Instant::now();
    let mut command = Command::new(env!("CARGO_BIN_EXE_cogent"));
    command.args(args).stdout(Stdio::piped()).stderr(Stdio::piped());
    let limit = libc::rlimit { rlim_cur: max_mb << 20, rlim_max: max_mb << 20 };
    // SAFETY: `setrlimit` is async-signal-safe and touches only the child.
    unsafe {
        command.pre_exec(move || {
            if libc::setrlimit(libc::RLIMIT_AS, &limit) == 0 {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
    // Reaped by `wait4` below (which also gives its resource usage), not by `Child::wait`.
    #[allow(clippy::zombie_processes)]
    let mut child = command.spawn().expect("cogent runs");
    let pid = child.id() as libc::pid_t;
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let out_t = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let err_t = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let done = Arc::new(AtomicBool::new(false));
    let done2 = done.clone();
    std::thread::spawn(move || {
        let end = std::time::Instant::now() + std::time::Duration::from_secs_f64(timeout);
        while std::time::Instant::now() < end {
            if done2.load(Ordering::SeqCst) {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        if !done2.load(Ordering::SeqCst) {
            // SAFETY: signalling our own child, which has not been reaped yet.
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    });
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value for wait4 to fill in.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waiting for our own child with valid out-pointers.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    done.store(true, Ordering::SeqCst);
    assert_eq!(r, pid, "wait4");
    let secs = start.elapsed().as_secs_f64();
    let code = if libc::WIFEXITED(status) { libc::WEXITSTATUS(status) } else { -1 };
    Measured {
        code,
        stdout: out_t.join().unwrap(),
        stderr: err_t.join().unwrap(),
        secs,
        peak_mb: usage.ru_maxrss as f64 / 1024.0,
    }
}

fn regression(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/regressions/ground")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn twelve_parameter_action_over_30_objects_stops_while_enumerating() {
    let d = regression("twelve-params-domain.pddl");
    let p = regression("twelve-params-problem.pddl");
    let m = cogent_measured(&["plan", &d, &p], 120.0, 1024);
    println!("{:.1} s, {:.0} MB peak: {}", m.secs, m.peak_mb, m.stderr);
    assert_eq!(m.code, 2, "an input error within 1 GB, not an abort: {}", m.stderr);
    assert!(m.stderr.contains("too large") && m.stderr.contains("`wide`"), "{}", m.stderr);
    assert!(m.stderr.contains("?v0 - obj: 30 objects"), "names the domains: {}", m.stderr);
    assert!(m.secs < 30.0, "{:.1} s", m.secs);
}

#[test]
fn four_parameters_over_60_objects_say_too_large_fast() {
    let d = regression("four-params-domain.pddl");
    let p = regression("four-params-problem.pddl");
    let m = cogent_measured(&["plan", &d, &p], 120.0, 1024);
    println!("{:.1} s, {:.0} MB peak: {}", m.secs, m.peak_mb, m.stderr);
    assert_eq!(m.code, 2, "an input error within 1 GB (it took 1.7 GB): {}", m.stderr);
    assert!(m.stderr.contains("too large") && m.stderr.contains("`quad`"), "{}", m.stderr);
    assert!(m.stderr.contains("?a - obj: 60 objects"), "{}", m.stderr);
    assert!(m.secs < 30.0, "{:.1} s (it was 31 s optimised)", m.secs);
}

#[test]
fn memory_limit_ends_grounding_with_exit_12_naming_the_phase() {
    let dir = tempfile::tempdir().unwrap();
    let (d, p) = slow_grounding_task(dir.path());
    // The heap limit is 20 MB; the address space 1 GB (code, stacks and allocator arenas).
    let m = cogent_measured(&["plan", &d, &p, "--memory-limit", "20", "--json"], 120.0, 1024);
    println!("{:.1} s, {:.0} MB peak: {}", m.secs, m.peak_mb, m.stderr);
    assert_eq!(m.code, 12, "{}", m.stderr);
    assert!(m.stderr.contains("memory limit of 20 MB ran out while grounding"), "{}", m.stderr);
    let v: serde_json::Value = serde_json::from_str(m.stdout.trim()).expect("one JSON object");
    assert_eq!((v["status"].as_str(), v["phase"].as_str()), (Some("limit"), Some("ground")));
}

/// A task whose grounding takes seconds: `link` has 1,000 × 1,000 instances.
fn slow_grounding_task(dir: &Path) -> (String, String) {
    let d = "(define (domain slow) (:requirements :strips :typing) (:types obj)
      (:predicates (p ?x - obj) (q ?x ?y - obj) (done))
      (:action link :parameters (?a ?b - obj) :precondition (p ?a) :effect (q ?a ?b))
      (:action finish :parameters (?a - obj) :precondition (q ?a ?a) :effect (done)))";
    let objs: Vec<String> = (0..1000).map(|i| format!("o{i}")).collect();
    let p = format!(
        "(define (problem slow-1000) (:domain slow) (:objects {} - obj) (:init {}) (:goal (done)))",
        objs.join(" "),
        objs.iter().map(|o| format!("(p {o})")).collect::<Vec<_>>().join(" ")
    );
    let (df, pf) = (dir.join("domain.pddl"), dir.join("problem.pddl"));
    std::fs::write(&df, d).unwrap();
    std::fs::write(&pf, p).unwrap();
    (df.to_string_lossy().into_owned(), pf.to_string_lossy().into_owned())
}

#[test]
fn time_limit_bounds_grounding_too() {
    let dir = tempfile::tempdir().unwrap();
    let (d, p) = slow_grounding_task(dir.path());
    let m = cogent_measured(&["plan", &d, &p, "--time-limit", "0.5"], 120.0, 2048);
    println!("{:.1} s, {:.0} MB peak: {}", m.secs, m.peak_mb, m.stderr);
    assert_eq!(m.code, 12, "{}", m.stderr);
    assert!(m.stderr.contains("time limit of 0.5 s ran out while grounding"), "{}", m.stderr);
    assert!(m.secs < 10.0, "{:.1} s for a 0.5 s limit", m.secs);
}

#[test]
fn hundred_thousand_objects_normalise_in_linear_time() {
    // Each object has two types sharing an ancestor, the case that scanned the type's whole
    // object list per object.
    let d = "(define (domain many) (:requirements :strips :typing) (:types a b - t t)
      (:predicates (p ?x - t) (done))
      (:action go :parameters (?x - a) :precondition (p ?x) :effect (done)))";
    let n = 100_000;
    let objs: String = (0..n).map(|i| format!("o{i} ")).collect();
    let p = format!(
        "(define (problem many) (:domain many) (:objects {objs}- (either a b)) (:init (p o0)) (:goal (done)))"
    );
    let (d, p) = (parse_domain(d).unwrap(), parse_problem(&p).unwrap());
    let start = std::time::Instant::now();
    let g = ground(&d, &p).unwrap();
    let secs = start.elapsed().as_secs_f64();
    println!("grounded {n} objects in {secs:.2} s");
    assert_eq!(g.task.operators.len(), 1);
    assert!(secs < 30.0, "{secs:.1} s for {n} objects");
}

#[test]
fn plan_anytime_prints_each_improvement_and_the_best_plan() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/microwave");
    let (d, p) = (dir.join("domain.pddl"), dir.join("problem-door-closed.pddl"));
    let (d, p) = (d.to_string_lossy(), p.to_string_lossy());
    let m = cogent_measured(&["plan", &d, &p, "--anytime", "--time-limit", "20"], 120.0, 2048);
    assert_eq!(m.code, 0, "{}", m.stderr);
    let costs: Vec<u64> = m
        .stdout
        .lines()
        .filter_map(|l| l.strip_prefix("; improved: cost "))
        .filter_map(|l| l.split_whitespace().next()?.parse().ok())
        .collect();
    assert!(!costs.is_empty(), "{}", m.stdout);
    assert!(costs.windows(2).all(|w| w[1] < w[0]), "{costs:?}");
    // The optimum (checked with Fast Downward's A*+LM-cut) is 12; the best plan is printed.
    assert_eq!(costs.last(), Some(&12), "{}", m.stdout);
    assert!(m.stdout.contains("; cost = 12"), "{}", m.stdout);
    let m = cogent_measured(&["plan", &d, &p, "--anytime"], 120.0, 2048);
    assert_eq!(m.code, 2, "--anytime needs a time limit: {}", m.stderr);
}
