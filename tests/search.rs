//! Integration tests of `cogent::search` on generated tasks: gripper, blocks, costed grids,
//! a briefcase world with conditional effects, random small tasks (conditional effects and
//! zero-cost operators included) and unsolvable tasks.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use cogent::search::heuristic;
use cogent::search::heuristic::lmcut::LandmarkCut;
use cogent::search::mutex::{prune, H2};
use cogent::search::{
    search, Algorithm, CancelToken, CostType, HeuristicKind, LimitKind, Limits, Outcome, Progress,
    SearchConfig, SearchResult,
};
use cogent::task::{CondEffect, FactId, OpId, Operator, Task};

// ---------------------------------------------------------------------------------------
// Task building

#[derive(Default)]
struct Builder {
    facts: Vec<String>,
    index: HashMap<String, FactId>,
    ops: Vec<Operator>,
    init: Vec<FactId>,
    goal: Vec<FactId>,
}

fn sorted(mut v: Vec<FactId>) -> Vec<FactId> {
    v.sort_unstable();
    v.dedup();
    v
}

impl Builder {
    fn f(&mut self, name: &str) -> FactId {
        if let Some(&id) = self.index.get(name) {
            return id;
        }
        let id = self.facts.len() as FactId;
        self.facts.push(name.to_string());
        self.index.insert(name.to_string(), id);
        id
    }

    fn op(&mut self, name: &str, pre: &[&str], add: &[&str], del: &[&str], cost: u64) -> usize {
        let pre = sorted(pre.iter().map(|n| self.f(n)).collect());
        let add = sorted(add.iter().map(|n| self.f(n)).collect());
        let del = sorted(del.iter().map(|n| self.f(n)).collect());
        self.ops.push(Operator {
            name: format!("({name})"),
            schema: 0,
            args: Vec::new(),
            pre,
            add,
            del,
            cond_effects: Vec::new(),
            cost,
            internal: false,
        });
        self.ops.len() - 1
    }

    fn cond(&mut self, op: usize, condition: &[&str], add: &[&str], del: &[&str]) {
        let ce = CondEffect {
            condition: sorted(condition.iter().map(|n| self.f(n)).collect()),
            add: sorted(add.iter().map(|n| self.f(n)).collect()),
            del: sorted(del.iter().map(|n| self.f(n)).collect()),
        };
        self.ops[op].cond_effects.push(ce);
    }

    fn init(&mut self, facts: &[&str]) {
        let v: Vec<FactId> = facts.iter().map(|n| self.f(n)).collect();
        self.init = sorted(v);
    }

    fn goal(&mut self, facts: &[&str]) {
        let v: Vec<FactId> = facts.iter().map(|n| self.f(n)).collect();
        self.goal = sorted(v);
    }

    fn build(self, general_cost: bool) -> Task {
        Task {
            facts: self.facts,
            operators: self.ops,
            init: self.init,
            goal: self.goal,
            general_cost,
            ..Task::default()
        }
    }
}

/// Gripper with `n` balls in room a, to be carried to room b. Optimal cost 3n - 1 (n even).
fn gripper(n: usize) -> Task {
    let mut b = Builder::default();
    let rooms = ["a", "b"];
    let grippers = ["left", "right"];
    for r1 in rooms {
        for r2 in rooms {
            if r1 != r2 {
                b.op(
                    &format!("move {r1} {r2}"),
                    &[&format!("at-robby {r1}")],
                    &[&format!("at-robby {r2}")],
                    &[&format!("at-robby {r1}")],
                    1,
                );
            }
        }
    }
    for i in 0..n {
        for r in rooms {
            for g in grippers {
                let at = format!("at ball{i} {r}");
                let robby = format!("at-robby {r}");
                let free = format!("free {g}");
                let carry = format!("carry ball{i} {g}");
                b.op(
                    &format!("pick ball{i} {r} {g}"),
                    &[&at, &robby, &free],
                    &[&carry],
                    &[&at, &free],
                    1,
                );
                b.op(
                    &format!("drop ball{i} {r} {g}"),
                    &[&carry, &robby],
                    &[&at, &free],
                    &[&carry],
                    1,
                );
            }
        }
    }
    let mut init = vec!["at-robby a".to_string(), "free left".into(), "free right".into()];
    init.extend((0..n).map(|i| format!("at ball{i} a")));
    let init: Vec<&str> = init.iter().map(String::as_str).collect();
    b.init(&init);
    let goal: Vec<String> = (0..n).map(|i| format!("at ball{i} b")).collect();
    let goal: Vec<&str> = goal.iter().map(String::as_str).collect();
    b.goal(&goal);
    b.build(false)
}

/// Four-operator blocksworld: `init` and `goal` as towers (bottom first).
fn blocks(n: usize, init: &[Vec<usize>], goal: &[Vec<usize>]) -> Task {
    let mut b = Builder::default();
    let name = |i: usize| format!("b{i}");
    for x in 0..n {
        let (bx, on_table, clear, holding) = (
            name(x),
            format!("ontable {}", name(x)),
            format!("clear {}", name(x)),
            format!("holding {}", name(x)),
        );
        b.op(
            &format!("pick-up {bx}"),
            &[&clear, &on_table, "handempty"],
            &[&holding],
            &[&clear, &on_table, "handempty"],
            1,
        );
        b.op(
            &format!("put-down {bx}"),
            &[&holding],
            &[&clear, &on_table, "handempty"],
            &[&holding],
            1,
        );
        for y in 0..n {
            if x == y {
                continue;
            }
            let on = format!("on {} {}", name(x), name(y));
            let clear_y = format!("clear {}", name(y));
            b.op(
                &format!("stack {bx} {}", name(y)),
                &[&holding, &clear_y],
                &[&on, &clear, "handempty"],
                &[&holding, &clear_y],
                1,
            );
            b.op(
                &format!("unstack {bx} {}", name(y)),
                &[&on, &clear, "handempty"],
                &[&holding, &clear_y],
                &[&on, &clear, "handempty"],
                1,
            );
        }
    }
    let towers = |towers: &[Vec<usize>], with_clear: bool| {
        let mut facts = Vec::new();
        for t in towers {
            for (k, &x) in t.iter().enumerate() {
                if k == 0 {
                    facts.push(format!("ontable {}", name(x)));
                } else {
                    facts.push(format!("on {} {}", name(x), name(t[k - 1])));
                }
            }
            if with_clear {
                if let Some(&top) = t.last() {
                    facts.push(format!("clear {}", name(top)));
                }
            }
        }
        facts
    };
    let mut init_facts = towers(init, true);
    init_facts.push("handempty".into());
    let init_facts: Vec<&str> = init_facts.iter().map(String::as_str).collect();
    b.init(&init_facts);
    let goal_facts = towers(goal, false);
    let goal_facts: Vec<&str> = goal_facts.iter().map(String::as_str).collect();
    b.goal(&goal_facts);
    b.build(false)
}

/// A `w`×`h` grid with walls and random entry costs in 1..=5 (some 0 with `zero`); the
/// robot goes from (0,0) to the opposite corner.
fn grid(w: usize, h: usize, seed: u64, zero: bool) -> Task {
    let mut rng = Rng(seed);
    let mut b = Builder::default();
    let cell = |x: usize, y: usize| format!("at {x} {y}");
    let wall: Vec<bool> =
        (0..w * h).map(|i| i != 0 && i != w * h - 1 && rng.below(5) == 0).collect();
    let cost: Vec<u64> =
        (0..w * h).map(|_| if zero { rng.below(3) } else { 1 + rng.below(5) }).collect();
    for y in 0..h {
        for x in 0..w {
            if wall[y * w + x] {
                continue;
            }
            let mut nbrs = Vec::new();
            if x + 1 < w {
                nbrs.push((x + 1, y));
            }
            if x > 0 {
                nbrs.push((x - 1, y));
            }
            if y + 1 < h {
                nbrs.push((x, y + 1));
            }
            if y > 0 {
                nbrs.push((x, y - 1));
            }
            for (nx, ny) in nbrs {
                if wall[ny * w + nx] {
                    continue;
                }
                b.op(
                    &format!("move c{x}-{y} c{nx}-{ny}"),
                    &[&cell(x, y)],
                    &[&cell(nx, ny)],
                    &[&cell(x, y)],
                    cost[ny * w + nx],
                );
            }
        }
    }
    b.init(&[&cell(0, 0)]);
    b.goal(&[&cell(w - 1, h - 1)]);
    b.build(true)
}

/// Briefcase world: moving the briefcase moves the objects inside (conditional effects).
/// Objects start at l0 and must reach their target locations; the briefcase must return.
fn briefcase(objects: usize, locations: usize, seed: u64) -> Task {
    let mut rng = Rng(seed);
    let mut b = Builder::default();
    for l1 in 0..locations {
        for l2 in 0..locations {
            if l1 == l2 {
                continue;
            }
            let (a1, a2) = (format!("bc-at l{l1}"), format!("bc-at l{l2}"));
            let op = b.op(&format!("move l{l1} l{l2}"), &[&a1], &[&a2], &[&a1], 1 + rng.below(4));
            for o in 0..objects {
                let (in_o, o1, o2) =
                    (format!("in o{o}"), format!("at o{o} l{l1}"), format!("at o{o} l{l2}"));
                b.cond(op, &[&in_o, &o1], &[&o2], &[&o1]);
            }
        }
    }
    for o in 0..objects {
        let (in_o, out_o) = (format!("in o{o}"), format!("not-in o{o}"));
        for l in 0..locations {
            let (at, bc) = (format!("at o{o} l{l}"), format!("bc-at l{l}"));
            b.op(&format!("put-in o{o} l{l}"), &[&at, &bc, &out_o], &[&in_o], &[&out_o], 1);
        }
        b.op(&format!("take-out o{o}"), &[&in_o], &[&out_o], &[&in_o], 1);
    }
    let mut init = vec!["bc-at l0".to_string()];
    for o in 0..objects {
        init.push(format!("at o{o} l0"));
        init.push(format!("not-in o{o}"));
    }
    let init: Vec<&str> = init.iter().map(String::as_str).collect();
    b.init(&init);
    let mut goal = vec!["bc-at l0".to_string()];
    for o in 0..objects {
        goal.push(format!("at o{o} l{}", 1 + (o % (locations - 1))));
        goal.push(format!("not-in o{o}"));
    }
    let goal: Vec<&str> = goal.iter().map(String::as_str).collect();
    b.goal(&goal);
    b.build(true)
}

/// A random small task (at most 2^facts states). Costs in 0..=3 when `costs`, else 1.
fn random_task(seed: u64, costs: bool, cond: bool) -> Task {
    let mut rng = Rng(seed);
    let n = 5 + rng.below(5) as usize;
    let m = 4 + rng.below(10) as usize;
    let facts: Vec<String> = (0..n).map(|i| format!("(p{i})")).collect();
    // `lo + below(span)` random facts
    let pick = |rng: &mut Rng, lo: u64, span: u64| -> Vec<FactId> {
        let k = lo + rng.below(span);
        sorted((0..k).map(|_| rng.below(n as u64) as FactId).collect())
    };
    let mut operators = Vec::new();
    for i in 0..m {
        let pre = pick(&mut rng, 0, 3);
        let add = pick(&mut rng, 1, 2);
        let del: Vec<FactId> =
            pick(&mut rng, 0, 3).into_iter().filter(|f| !add.contains(f)).collect();
        let mut cond_effects = Vec::new();
        if cond && rng.below(3) == 0 {
            for _ in 0..1 + rng.below(2) {
                let condition = pick(&mut rng, 1, 2);
                let cadd = pick(&mut rng, 0, 2);
                let cdel: Vec<FactId> =
                    pick(&mut rng, 0, 2).into_iter().filter(|f| !cadd.contains(f)).collect();
                cond_effects.push(CondEffect { condition, add: cadd, del: cdel });
            }
        }
        operators.push(Operator {
            name: format!("(op{i})"),
            schema: 0,
            args: Vec::new(),
            pre,
            add,
            del,
            cond_effects,
            cost: if costs { rng.below(4) } else { 1 },
            internal: false,
        });
    }
    let init = pick(&mut rng, 1, 3);
    let goal = pick(&mut rng, 1, 3);
    Task { facts, operators, init, goal, general_cost: costs, ..Task::default() }
}

/// Two doors, one key that is used up: relaxed-solvable, really unsolvable.
fn one_key_two_doors() -> Task {
    let mut b = Builder::default();
    b.op("open door1", &["key"], &["open1"], &["key"], 1);
    b.op("open door2", &["key"], &["open2"], &["key"], 1);
    b.op("wander", &["here"], &["there"], &["here"], 1);
    b.op("wander back", &["there"], &["here"], &["there"], 1);
    b.init(&["key", "here"]);
    b.goal(&["open1", "open2"]);
    b.build(false)
}

/// A goal fact no operator adds (relaxed-unreachable).
fn unreachable_goal() -> Task {
    let mut b = Builder::default();
    b.op("a", &["p"], &["q"], &["p"], 1);
    b.op("b", &["q"], &["p"], &["q"], 1);
    b.f("never");
    b.init(&["p"]);
    b.goal(&["q", "never"]);
    b.build(false)
}

/// xorshift64*: deterministic test randomness.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        let mut x = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
}

// ---------------------------------------------------------------------------------------
// Helpers

/// One engine with one heuristic (no second heuristic, no improvement phase), the heuristic
/// under cost-type plus-one.
fn config(algorithm: Algorithm, heuristic: HeuristicKind) -> SearchConfig {
    SearchConfig { algorithm, heuristic, weight: 2, preferred_operators: true, ..single() }
}

/// The default search with h_FF alone: no landmark counting, no improvement phase, cost-type
/// plus-one (the engines' tests were written against it).
fn single() -> SearchConfig {
    SearchConfig {
        cost_type: CostType::PlusOne,
        alternate: None,
        preferred_from_all: false,
        improve: 0,
        ..SearchConfig::default()
    }
}

fn run(task: &Task, config: &SearchConfig) -> SearchResult {
    // IDA* re-expands; on small tasks with cycles its tree can still be large.
    let nodes = if config.algorithm == Algorithm::IdaStar { 100_000 } else { 2_000_000 };
    let limits = Limits { time: Some(Duration::from_secs(60)), nodes: Some(nodes) };
    search(task, config, &limits, &CancelToken::new(), &mut |_| {})
}

/// Checks a plan step by step with `Task::apply`; returns its cost.
fn check_plan(task: &Task, plan: &[OpId], cost: u64, what: &str) -> u64 {
    let mut s = task.initial_state();
    for (i, &op) in plan.iter().enumerate() {
        assert!(
            task.is_applicable(op, &s),
            "{what}: step {i} ({}) not applicable",
            task.operators[op as usize].name
        );
        s = task.apply(op, &s);
    }
    assert!(task.is_goal(&s), "{what}: plan does not reach the goal");
    assert_eq!(task.plan_cost(plan), cost, "{what}: reported cost differs from the plan's");
    cost
}

/// The optimal cost by brute force, independent of the search engines: Dijkstra over the
/// explicit state space (breadth-first for unit costs), states expanded with `Task::apply`,
/// on the unpruned task (so it also checks the h² pruning `search` does); `None` if unsolvable.
fn optimal_cost(task: &Task) -> Option<u64> {
    use std::cmp::Reverse;
    use std::collections::{BinaryHeap, HashMap};
    let init = task.initial_state();
    let mut best: HashMap<cogent::task::State, u64> = HashMap::from([(init.clone(), 0)]);
    let mut open = BinaryHeap::from([Reverse((0u64, init))]);
    while let Some(Reverse((g, s))) = open.pop() {
        if best.get(&s).is_some_and(|&b| b < g) {
            continue;
        }
        if task.is_goal(&s) {
            return Some(g);
        }
        assert!(best.len() < 2_000_000, "brute force: state space too large for the oracle");
        for op in 0..task.operators.len() as OpId {
            if !task.is_applicable(op, &s) {
                continue;
            }
            let t = task.apply(op, &s);
            let c = g + task.operators[op as usize].cost;
            if best.get(&t).is_none_or(|&b| c < b) {
                best.insert(t.clone(), c);
                open.push(Reverse((c, t)));
            }
        }
    }
    None
}

fn solved_cost(task: &Task, cfg: &SearchConfig, what: &str) -> Option<u64> {
    match run(task, cfg).outcome {
        Outcome::Solved { plan, cost } => Some(check_plan(task, &plan, cost, what)),
        _ => None,
    }
}

fn named_tasks() -> Vec<(&'static str, Task, bool)> {
    // (name, task, unit cost)
    vec![
        ("gripper-2", gripper(2), true),
        ("gripper-4", gripper(4), true),
        ("blocks-4", blocks(4, &[vec![0, 1, 2, 3]], &[vec![3, 2, 1, 0]]), true),
        ("blocks-5", blocks(5, &[vec![2, 0], vec![4, 1, 3]], &[vec![0, 1, 2, 3, 4]]), true),
        ("grid-6x6", grid(6, 6, 7, false), false),
        ("grid-7x5-zero", grid(7, 5, 3, true), false),
        ("briefcase-2x3", briefcase(2, 3, 11), false),
        ("briefcase-3x3", briefcase(3, 3, 5), false),
    ]
}

// ---------------------------------------------------------------------------------------
// Tests

#[test]
fn gripper_optimal_cost_is_known() {
    for n in [2usize, 4] {
        let task = gripper(n);
        let cost = solved_cost(&task, &SearchConfig::optimal(), "gripper A*+LM-cut");
        assert_eq!(cost, Some(3 * n as u64 - 1), "gripper {n}");
    }
}

#[test]
fn admissible_astar_and_idastar_agree_with_brute_force_search() {
    for (name, task, unit) in named_tasks() {
        let opt = optimal_cost(&task);
        assert!(opt.is_some(), "{name} should be solvable");
        for h in [HeuristicKind::Blind, HeuristicKind::HMax, HeuristicKind::LmCut] {
            let got = solved_cost(&task, &config(Algorithm::Astar, h), name);
            assert_eq!(got, opt, "{name}: A* with {h}");
        }
        if task.operators.len() < 200 {
            let got = solved_cost(&task, &config(Algorithm::IdaStar, HeuristicKind::LmCut), name);
            assert_eq!(got, opt, "{name}: IDA* with lmcut");
        }
        if unit {
            let got = solved_cost(&task, &config(Algorithm::Bfs, HeuristicKind::Blind), name);
            assert_eq!(got, opt, "{name}: BFS");
        }
    }
}

#[test]
fn satisficing_engines_find_valid_plans() {
    for (name, task, _) in named_tasks() {
        let opt = optimal_cost(&task).unwrap_or(0);
        for alg in [Algorithm::Gbfs, Algorithm::LazyGbfs, Algorithm::WAstar, Algorithm::Ehc] {
            for h in [HeuristicKind::Ff, HeuristicKind::HAdd, HeuristicKind::GoalCount] {
                for pref in [true, false] {
                    let cfg = SearchConfig {
                        algorithm: alg,
                        heuristic: h,
                        weight: 3,
                        preferred_operators: pref,
                        ..single()
                    };
                    let what = format!("{name} {alg} {h} pref={pref}");
                    let cost = solved_cost(&task, &cfg, &what);
                    if alg != Algorithm::Ehc {
                        let cost = cost.unwrap_or_else(|| panic!("{what}: no plan"));
                        assert!(cost >= opt, "{what}: cost {cost} below optimal {opt}");
                    }
                }
            }
        }
        let default = solved_cost(&task, &SearchConfig::default(), name);
        assert!(default.is_some(), "{name}: default config found no plan");
    }
}

#[test]
fn ehc_with_ff_solves_gripper_and_blocks() {
    for (name, task, _) in named_tasks()
        .into_iter()
        .filter(|(n, _, _)| n.starts_with("gripper") || n.starts_with("blocks"))
    {
        let cfg = config(Algorithm::Ehc, HeuristicKind::Ff);
        assert!(solved_cost(&task, &cfg, name).is_some(), "{name}: EHC failed");
    }
}

#[test]
fn random_tasks_all_admissible_methods_agree() {
    let mut solvable = 0;
    for seed in 0..300u64 {
        let costs = seed % 2 == 0;
        let cond = seed % 3 != 0;
        let task = random_task(seed, costs, cond);
        let opt = optimal_cost(&task);
        solvable += usize::from(opt.is_some());
        for h in [HeuristicKind::HMax, HeuristicKind::LmCut, HeuristicKind::Blind] {
            for alg in [Algorithm::Astar, Algorithm::IdaStar] {
                if alg == Algorithm::IdaStar && h == HeuristicKind::Blind {
                    continue; // exponential tree with zero-cost operators
                }
                let r = run(&task, &config(alg, h));
                match (r.outcome, opt) {
                    // IDA*'s tree search may blow up on unsolvable tasks with cycles.
                    (Outcome::LimitReached(LimitKind::Nodes), None)
                        if alg == Algorithm::IdaStar => {}
                    (Outcome::Solved { plan, cost }, Some(o)) => {
                        check_plan(&task, &plan, cost, "random");
                        assert_eq!(cost, o, "seed {seed}: {alg} {h} not optimal");
                    }
                    (Outcome::ProvedUnsolvable, None) => {}
                    (other, o) => panic!("seed {seed}: {alg} {h} gave {other:?}, optimal {o:?}"),
                }
            }
        }
        for alg in [Algorithm::Gbfs, Algorithm::LazyGbfs, Algorithm::Bfs] {
            let r = run(&task, &config(alg, HeuristicKind::Ff));
            match (r.outcome, opt) {
                (Outcome::Solved { plan, cost }, Some(o)) => {
                    check_plan(&task, &plan, cost, "random");
                    assert!(cost >= o);
                }
                (Outcome::ProvedUnsolvable, None) => {}
                (other, o) => panic!("seed {seed}: {alg} gave {other:?}, optimal {o:?}"),
            }
        }
        if let (Outcome::Solved { plan, cost }, _) =
            (run(&task, &config(Algorithm::Ehc, HeuristicKind::Ff)).outcome, ())
        {
            check_plan(&task, &plan, cost, "random EHC");
        }
    }
    assert!(solvable > 100, "too few solvable random tasks ({solvable}) for the test to mean much");
}

#[test]
fn hmax_le_lmcut_le_hstar_and_landmarks_hit_optimal_plans() {
    let mut strict = 0;
    for seed in 1000..1400u64 {
        let task = random_task(seed, seed % 2 == 0, seed % 4 != 1);
        let init = task.initial_state();
        let hmax = heuristic::make(HeuristicKind::HMax, &task).evaluate(&init);
        let lmcut = heuristic::make(HeuristicKind::LmCut, &task).evaluate(&init);
        let mut cut = LandmarkCut::new(&task);
        assert_eq!(cut.hmax(&init), hmax, "seed {seed}: LM-cut's h_max differs from h_max");
        let mut landmarks = Vec::new();
        let total = cut.compute(&init, |ops, c| landmarks.push((ops.to_vec(), c)));
        assert_eq!(total.is_some(), lmcut.is_some());
        let r = run(&task, &config(Algorithm::Astar, HeuristicKind::Blind));
        match r.outcome {
            Outcome::Solved { plan, cost } => {
                let (hm, lc) = (
                    hmax.expect("solvable ⇒ not a dead end"),
                    lmcut.expect("solvable ⇒ not a dead end"),
                );
                let has_ce = task.operators.iter().any(|o| o.has_cond_effects());
                assert!(hm <= lc, "seed {seed}: hmax {hm} > lmcut {lc} (cond effects: {has_ce})");
                assert!(lc <= cost, "seed {seed}: lmcut {lc} > h* {cost}");
                strict += usize::from(hm < lc);
                let sum = landmarks.iter().map(|(_, c)| c).sum::<u64>();
                assert_eq!(sum.max(hm), lc, "seed {seed}: LM-cut is max(landmark sum, h_max)");
                if !has_ce {
                    assert!(
                        sum >= hm,
                        "seed {seed}: without conditional effects the sum dominates h_max"
                    );
                }
                for (ops, _) in &landmarks {
                    assert!(
                        plan.iter().any(|o| ops.contains(o)),
                        "seed {seed}: landmark {ops:?} missed by optimal plan {plan:?}"
                    );
                }
            }
            Outcome::ProvedUnsolvable => assert_eq!(hmax.is_none(), lmcut.is_none(), "seed {seed}"),
            other => panic!("{other:?}"),
        }
    }
    assert!(strict > 10, "LM-cut should beat h_max on some tasks (only {strict})");
}

#[test]
fn lmcut_is_admissible_with_conditional_effects_on_briefcase() {
    for (objects, seed) in [(2usize, 1u64), (3, 2), (3, 9)] {
        let task = briefcase(objects, 3, seed);
        let opt = optimal_cost(&task).expect("briefcase is solvable");
        let h = heuristic::make(HeuristicKind::LmCut, &task).evaluate(&task.initial_state());
        let h = h.expect("not a dead end");
        assert!(h <= opt, "lmcut {h} > h* {opt}");
        assert!(h > 0);
    }
}

#[test]
fn ff_prefers_applicable_relaxed_plan_operators() {
    // gripper-4 from its initial state: the relaxed plan picks each ball once (with one
    // gripper), moves to b once and drops each ball once, so h_FF = 9, and its operators
    // applicable now are the 4 picks and the move. Applicable operators outside it (the second
    // gripper's picks) must not be preferred.
    let task = gripper(4);
    let mut ff = heuristic::make(HeuristicKind::Ff, &task);
    let init = task.initial_state();
    let h = ff.evaluate(&init).expect("solvable");
    assert_eq!(h, 9, "4 picks + 1 move + 4 drops");
    let mut pref: Vec<&str> = ff
        .preferred_operators()
        .iter()
        .map(|&o| task.operators[o as usize].name.as_str())
        .collect();
    pref.sort_unstable();
    let applicable = (0..task.operators.len() as OpId).filter(|&o| task.is_applicable(o, &init));
    assert_eq!(applicable.count(), 9, "8 picks and 1 move are applicable");
    assert_eq!(pref.len(), 5, "{pref:?}");
    assert!(pref.contains(&"(move a b)"), "{pref:?}");
    for i in 0..4 {
        let picks = pref.iter().filter(|n| n.starts_with(&format!("(pick ball{i} a "))).count();
        assert_eq!(picks, 1, "ball{i} is picked once in the relaxed plan: {pref:?}");
    }
}

#[test]
fn unsolvable_tasks_are_proved_unsolvable_by_complete_methods() {
    for (name, task) in [("one-key", one_key_two_doors()), ("unreachable-goal", unreachable_goal())]
    {
        for alg in [
            Algorithm::Astar,
            Algorithm::WAstar,
            Algorithm::Gbfs,
            Algorithm::LazyGbfs,
            Algorithm::Bfs,
            Algorithm::IdaStar,
        ] {
            for &h in HeuristicKind::ALL {
                let r = run(&task, &config(alg, h));
                assert_eq!(r.outcome, Outcome::ProvedUnsolvable, "{name}: {alg} {h}");
            }
        }
        let r = run(&task, &config(Algorithm::Ehc, HeuristicKind::Ff));
        assert!(
            matches!(r.outcome, Outcome::ProvedUnsolvable | Outcome::Exhausted),
            "{name}: EHC gave {:?}",
            r.outcome
        );
    }
}

#[test]
fn h2_finds_blocks_mutexes_and_prunes_impossible_operators() {
    let task = blocks(3, &[vec![0, 1, 2]], &[vec![2, 1, 0]]);
    let id = |name: &str| task.facts.iter().position(|f| f == name).expect(name) as FactId;
    let h2 = H2::compute(&task, Duration::from_secs(5)).expect("small task");
    assert!(!h2.pair(id("holding b0"), id("handempty")));
    assert!(!h2.pair(id("on b0 b1"), id("on b1 b0")));
    assert!(!h2.pair(id("clear b1"), id("on b0 b1")));
    assert!(h2.pair(id("on b0 b1"), id("handempty")));
    // An operator that needs two mutex facts is removed; plans map back to original ids.
    let mut b = Builder::default();
    b.op("flip a", &["a"], &["b"], &["a"], 1);
    b.op("flip b", &["b"], &["a"], &["b"], 1);
    b.op("impossible", &["a", "b"], &["goal"], &[], 1);
    b.op("honest", &["b"], &["goal"], &[], 5);
    b.init(&["a"]);
    b.goal(&["goal"]);
    let task = b.build(true);
    let pruned = prune(&task, Duration::from_secs(5)).expect("something to prune");
    assert_eq!(pruned.task.operators.len(), 3);
    assert!(pruned.task.operators.iter().all(|o| o.name != "(impossible)"));
    let r = run(&task, &SearchConfig::optimal());
    let Outcome::Solved { plan, cost } = r.outcome else { panic!("{:?}", r.outcome) };
    assert_eq!(task.plan_names(&plan), vec!["(flip a)", "(honest)"]);
    assert_eq!(check_plan(&task, &plan, cost, "pruned"), 6);
    // Without pruning h_max would count the impossible shortcut.
    let h = heuristic::make(HeuristicKind::HMax, &task).evaluate(&task.initial_state());
    let hp = heuristic::make(HeuristicKind::HMax, &pruned.task).evaluate(&task.initial_state());
    assert_eq!((h, hp), (Some(2), Some(6)));
}

#[test]
fn zero_cost_cycles_do_not_break_searches() {
    let mut b = Builder::default();
    b.op("spin a b", &["a"], &["b"], &["a"], 0);
    b.op("spin b a", &["b"], &["a"], &["b"], 0);
    b.op("finish", &["b"], &["done"], &[], 3);
    b.op("shortcut", &["a"], &["done"], &[], 5);
    b.init(&["a"]);
    b.goal(&["done"]);
    let task = b.build(true);
    for &alg in Algorithm::ALL {
        for &h in HeuristicKind::ALL {
            let cost = solved_cost(&task, &config(alg, h), "zero-cost")
                .unwrap_or_else(|| panic!("{alg} {h}: no plan"));
            if config(alg, h).is_optimal() {
                assert_eq!(cost, 3, "{alg} {h}");
            }
        }
    }
}

#[test]
fn node_and_time_limits_stop_the_search() {
    let task = gripper(12);
    let cfg = config(Algorithm::Astar, HeuristicKind::Blind);
    let limits = Limits { time: None, nodes: Some(500) };
    let r = search(&task, &cfg, &limits, &CancelToken::new(), &mut |_| {});
    assert_eq!(r.outcome, Outcome::LimitReached(LimitKind::Nodes));
    assert_eq!(r.stats.expanded, 500);
    let limits = Limits { time: Some(Duration::from_millis(200)), nodes: None };
    let t = Instant::now();
    let r = search(&task, &cfg, &limits, &CancelToken::new(), &mut |_| {});
    assert_eq!(r.outcome, Outcome::LimitReached(LimitKind::Time));
    // Generous for two loaded cores: the engine checks the clock before every expansion, so
    // a broken check runs for the whole (exponential) search instead.
    assert!(t.elapsed() < Duration::from_secs(10), "time limit overrun: {:?}", t.elapsed());
}

#[test]
fn cancel_from_another_thread_stops_quickly_and_progress_is_reported() {
    let task = gripper(14);
    let cancel = CancelToken::new();
    let remote = cancel.clone();
    let cfg = config(Algorithm::Astar, HeuristicKind::Blind);
    let started = Instant::now();
    let canceller = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        remote.cancel();
        Instant::now()
    });
    let mut reports: Vec<Progress> = Vec::new();
    let r = search(&task, &cfg, &Limits::default(), &cancel, &mut |p| reports.push(p.clone()));
    let stopped = Instant::now();
    let cancelled_at = canceller.join().expect("canceller thread");
    assert_eq!(r.outcome, Outcome::LimitReached(LimitKind::Cancelled));
    // Generous for two loaded cores (it stops within one expansion; blind A* on gripper-14
    // would otherwise run for minutes).
    assert!(stopped.duration_since(cancelled_at) < Duration::from_secs(5), "slow to stop");
    assert!(reports.len() >= 2, "progress reported during the search, got {}", reports.len());
    assert_eq!(reports.last(), Some(&r.stats), "final report is the final statistics");
    for w in reports.windows(2) {
        assert!(w[0].expanded <= w[1].expanded);
        assert!(w[1].elapsed >= w[0].elapsed);
    }
    let gaps: Vec<Duration> = reports.windows(2).map(|w| w[1].elapsed - w[0].elapsed).collect();
    assert!(
        gaps[..gaps.len() - 1].iter().all(|&g| g >= Duration::from_millis(45)),
        "reports too frequent: {gaps:?}"
    );
    assert!(started.elapsed() < Duration::from_secs(30));
}

#[test]
fn names_round_trip_and_configs_classify() {
    for &a in Algorithm::ALL {
        assert_eq!(a.to_string().parse::<Algorithm>(), Ok(a));
    }
    for &h in HeuristicKind::ALL {
        assert_eq!(h.to_string().parse::<HeuristicKind>(), Ok(h));
    }
    assert!("dfs".parse::<Algorithm>().is_err());
    assert!("lm-cut".parse::<HeuristicKind>().is_err());
    assert!(SearchConfig::optimal().is_optimal());
    assert!(!SearchConfig::default().is_optimal());
    assert_eq!("lazy-gbfs".parse::<Algorithm>(), Ok(Algorithm::LazyGbfs));
    // The names are a contract (CLI values, --json, benchmark tables): the same for the CLI,
    // Display and serde, in CLI order.
    let names: Vec<&str> = Algorithm::ALL.iter().map(|a| a.name()).collect();
    assert_eq!(names, ["astar", "wastar", "gbfs", "lazy-gbfs", "bfs", "idastar", "ehc"]);
    let names: Vec<&str> = HeuristicKind::ALL.iter().map(|h| h.name()).collect();
    assert_eq!(names, ["blind", "goalcount", "hmax", "hadd", "ff", "lmcut", "lmcount"]);
    for &a in Algorithm::ALL {
        assert_eq!(serde_json::to_value(a).ok(), Some(serde_json::json!(a.name())));
    }
    for &h in HeuristicKind::ALL {
        assert_eq!(serde_json::to_value(h).ok(), Some(serde_json::json!(h.to_string())));
    }
    let e = "dfs".parse::<Algorithm>().unwrap_err().to_string();
    assert!(e.contains("astar|wastar|gbfs|lazy-gbfs|bfs|idastar|ehc"), "{e}");
}

// ---------------------------------------------------------------------------------------
// IPC suite (needs ../shared/benchmarks/ipc and the grounder)

mod ipc {
    use super::*;
    use cogent::ground::ground;
    use cogent::pddl::{parse_domain, parse_problem};
    use std::path::{Path, PathBuf};

    pub struct Row {
        pub domain: String,
        pub problem: String,
        pub domain_file: String,
        pub fd_opt_cost: Option<u64>,
        pub fd_opt_expanded: Option<u64>,
    }

    /// `../shared/benchmarks/ipc` from the repository root (`../../shared` from a worktree
    /// under `wt/`).
    pub fn suite_dir() -> Option<PathBuf> {
        let main = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/benchmarks/ipc"));
        let wt = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/benchmarks/ipc"));
        let found = [main, wt].into_iter().find(|d| d.join("reference.tsv").is_file());
        if found.is_none() {
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "{} is absent under CI=true",
                main.display()
            );
            println!("skipping: {} not found", main.display());
        }
        found.map(Path::to_path_buf)
    }

    pub fn rows(dir: &Path) -> Vec<Row> {
        let text = std::fs::read_to_string(dir.join("reference.tsv")).expect("reference.tsv");
        text.lines()
            .skip(1)
            .filter_map(|l| {
                let c: Vec<&str> = l.split('\t').collect();
                (c.len() >= 5).then(|| Row {
                    domain: c[0].into(),
                    problem: c[1].into(),
                    domain_file: c[2].into(),
                    fd_opt_cost: c[3].parse().ok(),
                    fd_opt_expanded: c[4].parse().ok(),
                })
            })
            .collect()
    }

    /// Parses and grounds one problem; `Err` carries a message.
    pub fn load(dir: &Path, row: &Row) -> Result<(Task, f64), String> {
        let d = dir.join(&row.domain);
        let dt = std::fs::read_to_string(d.join(&row.domain_file)).map_err(|e| e.to_string())?;
        let pt = std::fs::read_to_string(d.join(&row.problem)).map_err(|e| e.to_string())?;
        let domain = parse_domain(&dt).map_err(|e| format!("domain: {e:?}"))?;
        let problem = parse_problem(&pt).map_err(|e| format!("problem: {e:?}"))?;
        let g = ground(&domain, &problem).map_err(|e| format!("ground: {e}"))?;
        Ok((g.task, g.stats.ms))
    }
}

/// A fast subset of the IPC suite: A*+LM-cut must match Fast Downward's optimal cost.
#[test]
fn ipc_fast_subset_matches_fd_optimal_costs() {
    let Some(dir) = ipc::suite_dir() else { return };
    let picks = [
        ("gripper", "prob01.pddl"),
        ("miconic", "s2-0.pddl"),
        ("miconic-simpleadl", "s2-1.pddl"),
        ("miconic-fulladl", "f2-1.pddl"),
        ("logistics00", "probLOGISTICS-5-2.pddl"),
        ("driverlog", "p01.pddl"),
        ("rovers", "p04.pddl"),
        ("depot", "p01.pddl"),
    ];
    let rows = ipc::rows(&dir);
    let mut checked = 0;
    for (dom, prob) in picks {
        let row = rows
            .iter()
            .find(|r| r.domain == dom && r.problem == prob)
            .unwrap_or_else(|| panic!("{dom}/{prob} is not in reference.tsv"));
        let fd_cost = row.fd_opt_cost.unwrap_or_else(|| panic!("{dom}/{prob}: no FD cost"));
        let (task, _) = ipc::load(&dir, row).unwrap_or_else(|e| panic!("{dom}/{prob}: {e}"));
        let limits = Limits { time: Some(Duration::from_secs(120)), nodes: None };
        let r = search(&task, &SearchConfig::optimal(), &limits, &CancelToken::new(), &mut |_| {});
        match r.outcome {
            Outcome::Solved { plan, cost } => {
                check_plan(&task, &plan, cost, dom);
                assert_eq!(cost, fd_cost, "{dom}/{prob}: cost differs from FD's optimum");
                checked += 1;
            }
            other => panic!("{dom}/{prob}: not solved within 120 s ({other:?})"),
        }
    }
    assert_eq!(checked, picks.len(), "every picked problem is checked");
    println!("checked {checked} IPC problems against FD optimal costs");
}

/// The whole IPC suite with one configuration (benchmark, not a timed test):
/// `COGENT_IPC_CONFIG=astar:lmcut COGENT_IPC_LIMIT=30 COGENT_IPC_FILTER=gripper
///  cargo test --test search ipc_suite -- --ignored --nocapture`
#[test]
#[ignore]
fn ipc_suite() {
    let Some(dir) = ipc::suite_dir() else { return };
    let cfg_s = std::env::var("COGENT_IPC_CONFIG").unwrap_or_else(|_| "astar:lmcut".into());
    let (a, h) = cfg_s.split_once(':').unwrap_or((cfg_s.as_str(), "lmcut"));
    let cfg = SearchConfig {
        algorithm: a.parse().expect("algorithm"),
        heuristic: h.parse().expect("heuristic"),
        weight: 5,
        preferred_operators: std::env::var("COGENT_IPC_NOPREF").is_err(),
        ..Default::default()
    };
    let limit: u64 =
        std::env::var("COGENT_IPC_LIMIT").ok().and_then(|s| s.parse().ok()).unwrap_or(30);
    let filter = std::env::var("COGENT_IPC_FILTER").unwrap_or_default();
    println!("config {cfg:?}, limit {limit}s");
    println!("domain\tproblem\tstatus\tcost\tfd_cost\texpanded\tfd_expanded\tground_ms\tsearch_ms");
    let (mut solved, mut fd_solved, mut mismatches) = (0, 0, 0);
    for row in ipc::rows(&dir) {
        if !format!("{}/{}", row.domain, row.problem).contains(&filter) {
            continue;
        }
        fd_solved += usize::from(row.fd_opt_cost.is_some());
        let fmt = |v: Option<u64>| v.map_or("-".to_string(), |v| v.to_string());
        let (task, gms) = match ipc::load(&dir, &row) {
            Ok(t) => t,
            Err(e) => {
                println!(
                    "{}\t{}\terror\t-\t{}\t-\t{}\t-\t-\t{e}",
                    row.domain,
                    row.problem,
                    fmt(row.fd_opt_cost),
                    fmt(row.fd_opt_expanded)
                );
                continue;
            }
        };
        let nodes = std::env::var("COGENT_IPC_NODES").ok().and_then(|s| s.parse().ok());
        let limits = Limits { time: Some(Duration::from_secs(limit)), nodes };
        let verbose = std::env::var("COGENT_IPC_VERBOSE").is_ok();
        if verbose {
            let h0 = heuristic::make(cfg.heuristic, &task).evaluate(&task.initial_state());
            if let Some(p) = prune(&task, Duration::from_secs(5)) {
                let hp = heuristic::make(cfg.heuristic, &p.task).evaluate(&task.initial_state());
                println!("# h2-pruned: {} operators, h(init) = {hp:?}", p.task.operators.len());
            }
            let ce = task.operators.iter().filter(|o| o.has_cond_effects()).count();
            println!(
                "# {} facts, {} operators ({ce} with conditional effects), h(init) = {h0:?}",
                task.facts.len(),
                task.operators.len()
            );
            if let Ok(path) = std::env::var("COGENT_IPC_DUMP") {
                let names: Vec<String> = task.operators.iter().map(|o| o.name.clone()).collect();
                std::fs::write(path, names.join("\n")).expect("dump operators");
            }
        }
        let mut layer = None;
        let t = Instant::now();
        let r = search(&task, &cfg, &limits, &CancelToken::new(), &mut |p| {
            if verbose && p.f_layer != layer {
                layer = p.f_layer;
                println!(
                    "# f = {layer:?}: {} expanded, {} evaluated, {:?}",
                    p.expanded, p.evaluated, p.elapsed
                );
            }
        });
        let ms = t.elapsed().as_secs_f64() * 1000.0;
        let (status, cost) = match &r.outcome {
            Outcome::Solved { plan, cost } => {
                check_plan(&task, plan, *cost, &row.problem);
                solved += 1;
                if cfg.is_optimal() && row.fd_opt_cost.is_some_and(|c| c != *cost) {
                    mismatches += 1;
                }
                ("solved", Some(*cost))
            }
            Outcome::ProvedUnsolvable => ("unsolvable", None),
            Outcome::Exhausted => ("exhausted", None),
            Outcome::LimitReached(_) => ("limit", None),
        };
        println!(
            "{}\t{}\t{status}\t{}\t{}\t{}\t{}\t{gms:.1}\t{ms:.1}",
            row.domain,
            row.problem,
            fmt(cost),
            fmt(row.fd_opt_cost),
            r.stats.expanded,
            fmt(row.fd_opt_expanded),
        );
    }
    println!("solved {solved}, FD optimal solved {fd_solved}, cost mismatches {mismatches}");
    assert_eq!(mismatches, 0, "optimal costs must equal FD's");
}

/// Anytime improvement: costs strictly decrease, every plan is valid, and with time enough
/// the restarts reach the brute-force optimum and prove it.
#[test]
fn anytime_improves_to_the_optimum_and_proves_it() {
    use cogent::search::anytime::anytime;
    let mut improved_somewhere = false;
    for (name, task, _) in named_tasks() {
        let opt = optimal_cost(&task).expect("solvable");
        let limits = Limits { time: Some(Duration::from_secs(60)), nodes: None };
        let mut seen = Vec::new();
        let r = anytime(&task, &SearchConfig::default(), &limits, &CancelToken::new(), &mut |i| {
            seen.push(i.cost)
        });
        for i in &r.improvements {
            check_plan(&task, &i.plan, i.cost, name);
        }
        assert_eq!(seen, r.improvements.iter().map(|i| i.cost).collect::<Vec<_>>());
        assert!(seen.windows(2).all(|w| w[1] < w[0]), "{name}: costs decrease: {seen:?}");
        let Outcome::Solved { plan, cost } = &r.result.outcome else {
            panic!("{name}: {:?}", r.result.outcome)
        };
        check_plan(&task, plan, *cost, name);
        assert_eq!(*cost, opt, "{name}: the restarts reach the optimum ({seen:?})");
        assert!(r.proved_optimal, "{name}: the last restart exhausts under the bound");
        improved_somewhere |= seen.len() > 1;
    }
    assert!(improved_somewhere, "some first plan was improved on");
}

/// The default's bounded improvement phase (restarts with at most 4 times the first search's
/// evaluations): never dearer than the first plan, the same plan on every run (it counts
/// evaluations, not time), and cheaper than the first plan somewhere.
#[test]
fn bounded_improvement_is_deterministic_and_never_dearer() {
    let mut cheaper = 0;
    for (name, task, _) in named_tasks() {
        let limits = Limits { time: Some(Duration::from_secs(60)), nodes: None };
        let solve = |cfg: &SearchConfig| match search(
            &task,
            cfg,
            &limits,
            &CancelToken::new(),
            &mut |_| {},
        )
        .outcome
        {
            Outcome::Solved { plan, cost } => {
                check_plan(&task, &plan, cost, name);
                (plan, cost)
            }
            other => panic!("{name}: {other:?}"),
        };
        let first = SearchConfig { improve: 0, ..SearchConfig::default() };
        let (_, c0) = solve(&first);
        let (p1, c1) = solve(&SearchConfig::default());
        let (p2, _) = solve(&SearchConfig::default());
        assert!(c1 <= c0, "{name}: improved {c1} > first {c0}");
        assert_eq!(p1, p2, "{name}: the same plan on every run");
        cheaper += usize::from(c1 < c0);
    }
    assert!(cheaper > 0, "some first plan was improved on");
}

/// Lazy weighted A* (the restarts' engine) with h_FF and landmark counting under cost-type
/// plus-one, pruned by a bound: with the optimal cost as the bound it runs out of entries
/// (reopening makes that a proof), one above it only a plan of the optimal cost remains, and
/// without a bound every weight finds a valid plan.
#[test]
fn bounded_lazy_weighted_astar_finds_only_cheaper_plans() {
    use cogent::search::lazy::LazyGbfs;
    use cogent::search::Engine;
    let drive = |engine: &mut LazyGbfs, name: &str| {
        for _ in 0..2_000_000 {
            if let Some(o) = engine.step() {
                return o;
            }
        }
        panic!("{name}: no end within 2M steps")
    };
    for (name, task, _) in named_tasks() {
        let opt = optimal_cost(&task).expect("solvable");
        let costed = CostType::PlusOne.adapt_task(&task).expect("adapted");
        let hs = || {
            vec![
                heuristic::make_preferring(HeuristicKind::Ff, &costed),
                heuristic::make_preferring(HeuristicKind::LmCount, &costed),
            ]
        };
        for w in [5, 3, 2, 1] {
            let mut free = LazyGbfs::new(&task, hs(), true, true).weighted(w);
            match drive(&mut free, name) {
                Outcome::Solved { plan, cost } => {
                    let c = check_plan(&task, &plan, cost, name);
                    assert!(c >= opt, "{name}: w={w} below the optimum");
                }
                other => panic!("{name}: w={w}: {other:?}"),
            }
            let mut at = LazyGbfs::new(&task, hs(), true, true).weighted(w).with_bound(opt);
            assert_eq!(drive(&mut at, name), Outcome::ProvedUnsolvable, "{name}: w={w}");
            let mut above = LazyGbfs::new(&task, hs(), true, true).weighted(w).with_bound(opt + 1);
            match drive(&mut above, name) {
                Outcome::Solved { plan, cost } => {
                    assert_eq!(check_plan(&task, &plan, cost, name), opt, "{name}: w={w}")
                }
                other => panic!("{name}: w={w} with bound {}: {other:?}", opt + 1),
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Cost types and landmark counting

/// A chain of `n` zero-cost steps and a last step of cost 1, beside `k` zero-cost switches
/// that change nothing that matters: with the real costs h_FF is 1 on the whole chain (a
/// plateau of 2^k·n states); with cost-type plus-one it counts the steps left.
fn zero_cost_plateau(n: usize, k: usize) -> Task {
    let mut b = Builder::default();
    for i in 0..n {
        b.op(
            &format!("step {i}"),
            &[&format!("c{i}")],
            &[&format!("c{}", i + 1)],
            &[&format!("c{i}")],
            0,
        );
    }
    b.op("finish", &[&format!("c{n}")], &["done"], &[], 1);
    for j in 0..k {
        b.op(
            &format!("on {j}"),
            &[&format!("off{j}")],
            &[&format!("on{j}")],
            &[&format!("off{j}")],
            0,
        );
        b.op(
            &format!("off {j}"),
            &[&format!("on{j}")],
            &[&format!("off{j}")],
            &[&format!("on{j}")],
            0,
        );
    }
    let init: Vec<String> =
        std::iter::once("c0".to_string()).chain((0..k).map(|j| format!("off{j}"))).collect();
    b.init(&init.iter().map(String::as_str).collect::<Vec<_>>());
    b.goal(&["done"]);
    b.build(true)
}

#[test]
fn cost_type_plus_one_removes_the_zero_cost_plateau() {
    let task = zero_cost_plateau(12, 8);
    let run_with = |cost_type| {
        // Without preferred operators, so the heuristic alone has to guide the search.
        let cfg = SearchConfig { cost_type, preferred_operators: false, ..single() };
        let r = run(&task, &cfg);
        let Outcome::Solved { plan, cost } = &r.outcome else {
            panic!("{cost_type}: {:?}", r.outcome)
        };
        check_plan(&task, plan, *cost, "plateau");
        assert_eq!(*cost, 1);
        r.stats.expanded
    };
    let normal = run_with(CostType::Normal);
    let plus_one = run_with(CostType::PlusOne);
    eprintln!("expansions: normal {normal}, plus-one {plus_one}");
    assert!(plus_one <= 14, "plus-one walks the chain: {plus_one} expansions");
    assert!(normal > 2 * plus_one, "the real costs leave a plateau: {normal} vs {plus_one}");
    // The default (LAMA's first iteration) has the heuristics count every operator as 1.
    assert_eq!(SearchConfig::default().cost_type, CostType::One, "the default");
    assert_eq!(SearchConfig::default().alternate, Some(HeuristicKind::LmCount));
    // The optimal engines keep the real costs whatever the cost type.
    let astar = SearchConfig { cost_type: CostType::PlusOne, ..SearchConfig::optimal() };
    assert_eq!(astar.heuristic_costs(), CostType::Normal);
    assert!(astar.is_optimal());
}

#[test]
fn landmark_alternation_finds_valid_plans_and_proves_unsolvability() {
    let lama = |cost_type| SearchConfig {
        alternate: Some(HeuristicKind::LmCount),
        cost_type,
        ..SearchConfig::default()
    };
    for (name, task, _) in named_tasks() {
        let opt = optimal_cost(&task).expect("named tasks are solvable");
        for &ct in CostType::ALL {
            let what = format!("{name} ff+lmcount {ct}");
            let cost =
                solved_cost(&task, &lama(ct), &what).unwrap_or_else(|| panic!("{what}: no plan"));
            assert!(cost >= opt, "{what}: cost {cost} below optimal {opt}");
        }
        let alone = SearchConfig { heuristic: HeuristicKind::LmCount, ..single() };
        assert!(solved_cost(&task, &alone, name).is_some(), "{name}: lmcount alone");
    }
    let (mut solved, mut unsolvable) = (0, 0);
    for seed in 0..120u64 {
        let task = random_task(seed, seed % 2 == 0, seed % 3 != 0);
        let what = format!("random {seed}");
        match (optimal_cost(&task), run(&task, &lama(CostType::PlusOne)).outcome) {
            (Some(opt), Outcome::Solved { plan, cost }) => {
                assert!(check_plan(&task, &plan, cost, &what) >= opt);
                solved += 1;
            }
            (None, Outcome::ProvedUnsolvable) => unsolvable += 1,
            (opt, got) => panic!("{what}: optimal {opt:?}, search {got:?}"),
        }
    }
    assert!(
        solved > 20 && unsolvable > 5,
        "both kinds checked: {solved} solved, {unsolvable} unsolvable"
    );
}
