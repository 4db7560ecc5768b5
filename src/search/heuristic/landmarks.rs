//! Landmarks (facts, or small disjunctions of facts, that are true at some point of every
//! plan) with orderings, found by back-chaining from the goal as Richter, Helmert and Westphal
//! (RHW, 2008) do on the delete relaxation.
//!
//! A goal fact is a landmark. For a landmark `L` false in the initial state, the relaxed
//! exploration from the initial state with every relaxed operator that adds a fact of `L` left
//! out gives the operators that can first achieve `L` (their preconditions are reachable
//! before `L`). A fact in the precondition of every first achiever is a landmark, ordered
//! greedy-necessarily before `L`; when every first achiever needs some fact of one predicate
//! (the name's first word) but not the same one, the set of those facts (at most
//! [`MAX_DISJUNCTION`]) is a disjunctive landmark ordered the same way. Where every first
//! achiever needs a fact of one *group* (one predicate and one first argument, as a finite
//! domain variable would hold them: a stone's cells, a truck's places), each fact of the group
//! is tested (at most [`MAX_VERIFIED`], within a quarter of the budget): it is a landmark when
//! the landmark is unreachable in the relaxation without the operators that add it, as the
//! cells of a corridor every way passes are (Hoffmann, Porteous and Sebastia 2004 verify
//! landmarks so; RHW's domain transition graphs find them in SAS+). Reasonable orderings
//! are approximated as Fast Downward's `lm_reasonable_orders_hps` does (see
//! [`LandmarkGraph::reasonable_orderings`]: `a` before `b` when `a` interferes with `b`, by
//! h² mutexes or deletes) and added when they make no cycle. A conditional effect counts as an achiever with the operator's
//! precondition plus its condition.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use crate::task::{FactId, Task};

use super::super::mutex::H2;
use super::relaxation::RelaxedTask;

/// Most facts in a disjunctive landmark.
pub const MAX_DISJUNCTION: usize = 4;

/// Most facts of a group tested per landmark by relaxed reachability.
pub const MAX_VERIFIED: usize = 256;

/// Most landmarks generated (the back-chaining stops there; every landmark found is valid).
pub const MAX_LANDMARKS: usize = 5000;

/// One landmark: a fact, or a disjunction of facts (one of them must become true).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Landmark {
    /// Sorted; more than one for a disjunctive landmark.
    pub facts: Vec<FactId>,
    /// True for a goal fact (needed again whenever it is false).
    pub is_goal: bool,
    /// The cheapest achiever's cost (in the task given to [`LandmarkGraph::new`]); `u64::MAX`
    /// when nothing achieves it (then it must hold initially).
    pub cost: u64,
    /// True when some fact of it holds in the initial state.
    pub initially_true: bool,
}

/// The landmarks of a task and their orderings.
#[derive(Clone, Debug, Default)]
pub struct LandmarkGraph {
    pub landmarks: Vec<Landmark>,
    /// Per landmark, the landmarks greedy-necessarily ordered before it: each must be true
    /// the moment it first becomes true.
    pub gn_parents: Vec<Vec<u32>>,
    /// The reverse of `gn_parents`.
    pub gn_children: Vec<Vec<u32>>,
    /// Per landmark, the landmarks reasonably ordered before it: reaching it before them
    /// means reaching it again after.
    pub reasonable_parents: Vec<Vec<u32>>,
}

/// The relaxed exploration with some relaxed operators left out.
struct Reach {
    reached: Vec<bool>,
    unsat: Vec<u32>,
    stack: Vec<FactId>,
}

impl Reach {
    fn new(rt: &RelaxedTask) -> Self {
        Reach {
            reached: vec![false; rt.num_facts],
            unsat: vec![0; rt.num_ops()],
            stack: Vec::new(),
        }
    }

    /// Marks every fact reachable from `init` without the relaxed operators `excluded`.
    fn run(&mut self, rt: &RelaxedTask, init: &[FactId], excluded: &dyn Fn(u32) -> bool) {
        self.reached.fill(false);
        for o in 0..rt.num_ops() {
            self.unsat[o] = rt.pre(o as u32).len() as u32;
        }
        self.stack.clear();
        for &f in init {
            if !self.reached[f as usize] {
                self.reached[f as usize] = true;
                self.stack.push(f);
            }
        }
        let fire = |o: u32, reached: &mut Vec<bool>, stack: &mut Vec<FactId>| {
            if excluded(o) {
                return;
            }
            for &e in rt.eff(o) {
                if !reached[e as usize] {
                    reached[e as usize] = true;
                    stack.push(e);
                }
            }
        };
        for &o in &rt.no_pre {
            fire(o, &mut self.reached, &mut self.stack);
        }
        while let Some(f) = self.stack.pop() {
            for &o in rt.pre_of(f) {
                let u = &mut self.unsat[o as usize];
                *u -= 1;
                if *u == 0 {
                    fire(o, &mut self.reached, &mut self.stack);
                }
            }
        }
    }
}

/// The predicate of a fact's display name: `(at truck a)` → `at`; `(not (p a))` → `not p`.
fn predicate(name: &str) -> String {
    let t = name.trim_start_matches('(');
    if let Some(rest) = t.strip_prefix("not ") {
        let inner = rest.trim_start().trim_start_matches('(');
        let p = inner.split([' ', ')']).next().unwrap_or("");
        return format!("not {p}");
    }
    t.split([' ', ')']).next().unwrap_or("").to_string()
}

/// The first argument of a fact's display name: `(at truck a)` → `truck`; `(not (p a))` →
/// `a`; empty for none.
fn first_argument(name: &str) -> &str {
    let skip = if name.starts_with("(not ") { 2 } else { 1 };
    name.split(['(', ' ', ')']).filter(|w| !w.is_empty()).nth(skip).unwrap_or("")
}

/// Each fact's group (one predicate and one first argument, as a finite-domain variable
/// holds them) and each group's facts; `pred` is the facts' [`predicate`]s.
fn groups(pred: &[String], task: &Task) -> (Vec<u32>, Vec<Vec<FactId>>) {
    let mut ids: HashMap<(&str, &str), u32> = HashMap::new();
    let mut group = Vec::with_capacity(pred.len());
    let mut members: Vec<Vec<FactId>> = Vec::new();
    for (f, (p, name)) in pred.iter().zip(&task.facts).enumerate() {
        let next = ids.len() as u32;
        let id = *ids.entry((p.as_str(), first_argument(name))).or_insert(next);
        if id == next {
            members.push(Vec::new());
        }
        members[id as usize].push(f as FactId);
        group.push(id);
    }
    (group, members)
}

/// The graph being built, with its indexes.
struct Builder {
    g: LandmarkGraph,
    index: HashMap<Vec<FactId>, u32>,
    /// The simple landmark of each fact (`u32::MAX` for none).
    simple: Vec<u32>,
    /// Landmarks to back-chain from, in the order found.
    queue: Vec<u32>,
    init_true: Vec<bool>,
}

impl Builder {
    /// The landmark `facts` (sorted), added when new (and queued when false initially).
    fn add(&mut self, facts: Vec<FactId>, cost: u64) -> u32 {
        if let Some(&i) = self.index.get(&facts) {
            return i;
        }
        let i = self.g.landmarks.len() as u32;
        let initially_true = facts.iter().any(|&f| self.init_true[f as usize]);
        self.g.landmarks.push(Landmark {
            facts: facts.clone(),
            is_goal: false,
            cost,
            initially_true,
        });
        self.g.gn_parents.push(Vec::new());
        self.g.gn_children.push(Vec::new());
        self.g.reasonable_parents.push(Vec::new());
        if facts.len() == 1 {
            self.simple[facts[0] as usize] = i;
        }
        self.index.insert(facts, i);
        if !initially_true {
            self.queue.push(i);
        }
        i
    }
}

impl LandmarkGraph {
    /// The landmarks of `task` (costs from its operators), back-chaining for at most `budget`.
    pub fn new(task: &Task, budget: Duration) -> Self {
        let start = Instant::now();
        let rt = RelaxedTask::new(task);
        let nf = rt.num_facts;
        // fact -> relaxed operators adding it
        let mut achievers: Vec<Vec<u32>> = vec![Vec::new(); nf];
        for o in 0..rt.num_ops() as u32 {
            for &e in rt.eff(o) {
                achievers[e as usize].push(o);
            }
        }
        let mut init_true = vec![false; nf];
        for &f in &task.init {
            init_true[f as usize] = true;
        }
        let pred: Vec<String> = task.facts.iter().map(|n| predicate(n)).collect();
        let cost_of = |facts: &[FactId]| {
            facts
                .iter()
                .flat_map(|&f| achievers[f as usize].iter().map(|&o| rt.cost[o as usize]))
                .min()
                .unwrap_or(u64::MAX)
        };
        let mut b = Builder {
            g: LandmarkGraph::default(),
            index: HashMap::new(),
            simple: vec![u32::MAX; nf],
            queue: Vec::new(),
            init_true,
        };
        for &f in &rt.goal {
            let i = b.add(vec![f], cost_of(&[f]));
            b.g.landmarks[i as usize].is_goal = true;
        }
        let mut reach = Reach::new(&rt);
        let (group, members) = groups(&pred, task);
        // The relaxed test of group facts gets at most a quarter of the budget.
        let verify_budget = budget / 4;
        let mut in_lm = vec![false; nf];
        let mut count = vec![0u32; nf];
        let mut head = 0;
        while head < b.queue.len() {
            if start.elapsed() >= budget || b.g.landmarks.len() >= MAX_LANDMARKS {
                break;
            }
            let lm = b.queue[head];
            head += 1;
            let facts = b.g.landmarks[lm as usize].facts.clone();
            for &f in &facts {
                in_lm[f as usize] = true;
            }
            reach.run(&rt, &task.init, &|o| rt.eff(o).iter().any(|&e| in_lm[e as usize]));
            let first: Vec<u32> = facts
                .iter()
                .flat_map(|&f| achievers[f as usize].iter().copied())
                .filter(|&o| rt.pre(o).iter().all(|&p| reach.reached[p as usize]))
                .collect::<std::collections::BTreeSet<u32>>()
                .into_iter()
                .collect();
            for &f in &facts {
                in_lm[f as usize] = false;
            }
            if first.is_empty() {
                continue;
            }
            // Shared preconditions: counted over the first achievers.
            let mut touched: Vec<FactId> = Vec::new();
            for &o in &first {
                for &p in rt.pre(o) {
                    if count[p as usize] == 0 {
                        touched.push(p);
                    }
                    count[p as usize] += 1;
                }
            }
            let n = first.len() as u32;
            let mut shared: Vec<FactId> =
                touched.iter().copied().filter(|&p| count[p as usize] == n).collect();
            shared.sort_unstable();
            for &p in &touched {
                count[p as usize] = 0;
            }
            for p in shared.iter().copied().filter(|p| !facts.contains(p)) {
                let i = b.add(vec![p], cost_of(&[p]));
                b.g.order(i, lm, true);
            }
            // Disjunctive preconditions, grouped by predicate.
            let mut groups: HashMap<&str, (u32, Vec<FactId>)> = HashMap::new();
            for &o in &first {
                let mut seen: Vec<&str> = Vec::new();
                for &p in rt.pre(o) {
                    if shared.binary_search(&p).is_ok() {
                        continue;
                    }
                    let name = pred[p as usize].as_str();
                    let e = groups.entry(name).or_insert((0, Vec::new()));
                    if !seen.contains(&name) {
                        seen.push(name);
                        e.0 += 1;
                    }
                    e.1.push(p);
                }
            }
            let mut disjunctions: Vec<Vec<FactId>> = groups
                .into_values()
                .filter(|(k, _)| *k == n)
                .map(|(_, mut fs)| {
                    fs.sort_unstable();
                    fs.dedup();
                    fs
                })
                .filter(|fs| {
                    fs.len() > 1
                        && fs.len() <= MAX_DISJUNCTION
                        && fs.iter().all(|&f| b.simple[f as usize] == u32::MAX)
                })
                .collect();
            disjunctions.sort();
            for d in disjunctions {
                let c = cost_of(&d);
                let i = b.add(d, c);
                b.g.order(i, lm, true);
            }
            // Facts of a group (one predicate, one first argument: a stone's cells, a
            // truck's places) every first achiever needs one of: each is a landmark when
            // `lm` is unreachable in the relaxation without it (a cell a stone must pass on
            // every way to its goal). Relaxed unreachability holds for the real task too, so
            // every landmark found so is one. It is true before `lm` first is, but that
            // (natural) ordering is not kept: h and the preferred operators read only the
            // greedy-necessary and reasonable ones.
            if facts.len() != 1 || start.elapsed() >= verify_budget {
                continue;
            }
            let mut keys: Option<Vec<u32>> = None;
            for &o in &first {
                let mut ks: Vec<u32> = rt.pre(o).iter().map(|&p| group[p as usize]).collect();
                ks.sort_unstable();
                ks.dedup();
                keys = Some(match keys {
                    None => ks,
                    Some(k) => k.into_iter().filter(|x| ks.binary_search(x).is_ok()).collect(),
                });
            }
            let mut candidates: Vec<FactId> = keys
                .unwrap_or_default()
                .iter()
                .flat_map(|&k| members[k as usize].iter().copied())
                .filter(|&p| {
                    !b.init_true[p as usize]
                        && b.simple[p as usize] == u32::MAX
                        && !facts.contains(&p)
                        && !achievers[p as usize].is_empty()
                })
                .collect();
            candidates.truncate(MAX_VERIFIED);
            for p in candidates {
                if start.elapsed() >= verify_budget {
                    break;
                }
                let adders = &achievers[p as usize];
                reach.run(&rt, &task.init, &|o| adders.binary_search(&o).is_ok());
                if !reach.reached[facts[0] as usize] {
                    b.add(vec![p], cost_of(&[p]));
                }
            }
        }
        // h² for the interference test, within what is left of the budget (at most 1 s).
        let left = budget.saturating_sub(start.elapsed());
        let h2 = H2::compute(task, left.min(Duration::from_secs(1)));
        b.g.reasonable_orderings(task, &rt, &achievers, h2.as_ref(), start + budget);
        b.g
    }

    /// Adds the ordering `before` → `after` (greedy-necessary when `gn`, else reasonable).
    fn order(&mut self, before: u32, after: u32, gn: bool) {
        let (a, b) = (after as usize, before as usize);
        if before == after
            || self.gn_parents[a].contains(&before)
            || self.reasonable_parents[a].contains(&before)
        {
            return;
        }
        if gn {
            self.gn_parents[a].push(before);
            self.gn_children[b].push(after);
        } else {
            self.reasonable_parents[a].push(before);
        }
    }

    /// Reasonable orderings (Hoffmann, Porteous and Sebastia 2004, approximated as Fast
    /// Downward's `lm_reasonable_orders_hps` does): `a` before `b` when `a` *interferes* with
    /// `b`, so that reaching `b` first would mean deleting it again to reach `a`. Candidates:
    /// for a goal `b`, every other single-fact landmark; for another `b` false initially, the
    /// other greedy-necessary parents of `b`'s greedy-necessary children and their ancestors.
    /// `a` interferes with `b` when they are h²-mutex, when every achiever of `a` deletes `b`
    /// or adds a fact mutex with `b`, or when a greedy-necessary parent of `a` is mutex with
    /// `b` (without h², only the deletes count). Orderings that would close a cycle are left
    /// out; the whole pass stops at `deadline`.
    fn reasonable_orderings(
        &mut self,
        task: &Task,
        rt: &RelaxedTask,
        achievers: &[Vec<u32>],
        h2: Option<&H2>,
        deadline: Instant,
    ) {
        let n = self.landmarks.len();
        let single: Vec<Option<FactId>> =
            self.landmarks.iter().map(|l| (l.facts.len() == 1).then(|| l.facts[0])).collect();
        let mutex = |p: FactId, q: FactId| {
            h2.is_some_and(|h| h.reachable(p) && h.reachable(q) && !h.pair(p, q))
        };
        // Per single-fact landmark: the facts every achiever adds (itself excluded) and the
        // facts every achiever deletes (and does not add).
        let mut shared_add: Vec<Vec<FactId>> = vec![Vec::new(); n];
        let mut shared_del: Vec<Vec<FactId>> = vec![Vec::new(); n];
        for i in 0..n {
            let Some(f) = single[i] else { continue };
            let ach = &achievers[f as usize];
            let Some((&o0, rest)) = ach.split_first() else { continue };
            let op0 = &task.operators[rt.op_of[o0 as usize] as usize];
            let mut add: Vec<FactId> = rt.eff(o0).iter().copied().filter(|&e| e != f).collect();
            add.sort_unstable();
            add.dedup();
            let mut del: Vec<FactId> =
                op0.del.iter().copied().filter(|d| op0.add.binary_search(d).is_err()).collect();
            for &o in rest {
                let op = &task.operators[rt.op_of[o as usize] as usize];
                let eff = rt.eff(o);
                add.retain(|e| eff.contains(e));
                del.retain(|d| op.del.binary_search(d).is_ok() && op.add.binary_search(d).is_err());
            }
            shared_add[i] = add;
            shared_del[i] = del;
        }
        let interferes = |a: usize, b: usize| -> bool {
            let (Some(fa), Some(fb)) = (single[a], single[b]) else { return false };
            mutex(fa, fb)
                || shared_del[a].binary_search(&fb).is_ok()
                || shared_add[a].iter().any(|&e| mutex(e, fb))
                || self.gn_parents[a]
                    .iter()
                    .any(|&x| single[x as usize].is_some_and(|fx| mutex(fx, fb)))
        };
        let mut found: Vec<(u32, u32)> = Vec::new();
        let mut interesting = vec![false; n];
        let mut listed: Vec<u32> = Vec::new();
        for b in 0..n {
            if Instant::now() >= deadline {
                return;
            }
            if single[b].is_none()
                || (self.landmarks[b].initially_true && !self.landmarks[b].is_goal)
            {
                continue;
            }
            if self.landmarks[b].is_goal {
                if self.landmarks[b].initially_true {
                    continue;
                }
                for a in 0..n {
                    if a != b && interferes(a, b) {
                        found.push((a as u32, b as u32));
                    }
                }
                continue;
            }
            for &c in &self.gn_children[b] {
                for &x in &self.gn_parents[c as usize] {
                    if x as usize == b || single[x as usize].is_none() {
                        continue;
                    }
                    // x and its greedy-necessary ancestors.
                    let mut stack = vec![x];
                    while let Some(y) = stack.pop() {
                        if !std::mem::replace(&mut interesting[y as usize], true) {
                            listed.push(y);
                            stack.extend(self.gn_parents[y as usize].iter().copied());
                        }
                    }
                }
            }
            for &a in &listed {
                interesting[a as usize] = false;
                if a as usize != b && interferes(a as usize, b) {
                    found.push((a, b as u32));
                }
            }
            listed.clear();
        }
        // Children along every ordering so far, kept up to date, for the cycle test.
        let mut children: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (c, ps) in self.gn_parents.iter().zip(&self.reasonable_parents).enumerate() {
            for &p in ps.0.iter().chain(ps.1) {
                children[p as usize].push(c as u32);
            }
        }
        let mut seen = vec![0u32; n];
        let mut stamp = 0u32;
        for (a, b) in found {
            if Instant::now() >= deadline {
                return;
            }
            if self.gn_parents[b as usize].contains(&a)
                || self.reasonable_parents[b as usize].contains(&a)
            {
                continue;
            }
            // A cycle when a is reachable from b.
            stamp += 1;
            let mut stack = vec![b];
            let mut cycle = false;
            while let Some(x) = stack.pop() {
                if x == a {
                    cycle = true;
                    break;
                }
                if seen[x as usize] != stamp {
                    seen[x as usize] = stamp;
                    stack.extend(children[x as usize].iter().copied());
                }
            }
            if !cycle {
                self.order(a, b, false);
                children[a as usize].push(b);
            }
        }
    }

    pub fn len(&self) -> usize {
        self.landmarks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.landmarks.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::Operator;

    fn op(name: &str, pre: &[FactId], add: &[FactId], del: &[FactId]) -> Operator {
        Operator {
            name: name.into(),
            schema: 0,
            args: Vec::new(),
            pre: pre.to_vec(),
            add: add.to_vec(),
            del: del.to_vec(),
            cond_effects: Vec::new(),
            cost: 1,
            internal: false,
        }
    }

    /// A key opens a door to the goal room; the key lies in room a or b (two ways to get it).
    fn door_task() -> Task {
        let facts = ["(at a)", "(at b)", "(at c)", "(key)", "(open)", "(at goal)"];
        Task {
            facts: facts.iter().map(|s| s.to_string()).collect(),
            operators: vec![
                op("(go a b)", &[0], &[1], &[0]),
                op("(go a c)", &[0], &[2], &[0]),
                op("(take-key b)", &[1], &[3], &[]),
                op("(take-key c)", &[2], &[3], &[]),
                op("(unlock b)", &[1, 3], &[4], &[]),
                op("(unlock c)", &[2, 3], &[4], &[]),
                op("(enter b)", &[1, 4], &[5], &[1]),
                op("(enter c)", &[2, 4], &[5], &[2]),
            ],
            init: vec![0],
            goal: vec![5],
            general_cost: false,
            ..Task::default()
        }
    }

    #[test]
    fn back_chaining_finds_shared_and_disjunctive_landmarks() {
        let g = LandmarkGraph::new(&door_task(), Duration::from_secs(5));
        let find =
            |facts: &[FactId]| g.landmarks.iter().position(|l| l.facts == facts).map(|i| i as u32);
        let goal = find(&[5]).expect("the goal is a landmark");
        let open = find(&[4]).expect("(open) is needed by both ways in");
        let key = find(&[3]).expect("(key) is needed by both unlocks");
        let room = find(&[1, 2]).expect("at b or at c: a disjunctive landmark");
        assert!(g.landmarks[goal as usize].is_goal);
        assert!(g.gn_parents[goal as usize].contains(&open));
        assert!(g.gn_parents[open as usize].contains(&key));
        assert!(g.gn_children[key as usize].contains(&open));
        assert!(g.gn_parents[goal as usize].contains(&room));
        assert_eq!(g.landmarks[key as usize].cost, 1);
        assert!(find(&[1]).is_none() && find(&[2]).is_none(), "neither room alone is one");
    }

    #[test]
    fn a_place_every_way_passes_is_a_landmark() {
        // From a, the robot reaches the goal g from any of five rooms, each entered from b
        // only: too many rooms for a disjunction, so back-chaining alone misses (at r b).
        let mut facts = vec!["(at r a)".to_string(), "(at r b)".to_string()];
        facts.extend((1..=5).map(|i| format!("(at r c{i})")));
        facts.push("(at r g)".into());
        let mut operators = vec![op("(go a b)", &[0], &[1], &[0])];
        for i in 0..5u32 {
            operators.push(op("(go b c)", &[1], &[2 + i], &[1]));
            operators.push(op("(go c g)", &[2 + i], &[7], &[2 + i]));
        }
        let task = Task {
            facts,
            operators,
            init: vec![0],
            goal: vec![7],
            general_cost: false,
            ..Task::default()
        };
        let g = LandmarkGraph::new(&task, Duration::from_secs(5));
        let found: Vec<&[FactId]> = g.landmarks.iter().map(|l| l.facts.as_slice()).collect();
        assert!(found.contains(&&[1][..]), "(at r b) is a landmark: {found:?}");
        assert!((2..7).all(|c| !found.contains(&&[c][..])), "no single room is: {found:?}");
    }

    #[test]
    fn goal_orderings_follow_deletes() {
        // Achieving g0 always deletes g1: g0 must come first.
        let facts = ["(g0)", "(g1)", "(s)"];
        let task = Task {
            facts: facts.iter().map(|s| s.to_string()).collect(),
            operators: vec![op("(a)", &[2], &[0], &[1]), op("(b)", &[2], &[1], &[])],
            init: vec![2],
            goal: vec![0, 1],
            general_cost: false,
            ..Task::default()
        };
        let g = LandmarkGraph::new(&task, Duration::from_secs(5));
        let facts: Vec<&[FactId]> = g.landmarks.iter().map(|l| l.facts.as_slice()).collect();
        assert_eq!(facts, [&[0][..], &[1], &[2]], "the goals and their shared precondition");
        assert_eq!(g.reasonable_parents[1], vec![0], "g0 is reasonably ordered before g1");
        assert!(g.reasonable_parents[0].is_empty() && g.gn_children[0].is_empty());
        assert!(g.landmarks[2].initially_true && g.gn_children[2].len() == 2);
    }

    #[test]
    fn reasonable_orderings_follow_h2_mutexes() {
        // g2 needs x, and x never holds with g1 (making g1 uses x up, getting x deletes g1):
        // g2 must come before g1, not the other way round.
        let facts = ["(g1)", "(g2)", "(x)", "(s)"];
        let task = Task {
            facts: facts.iter().map(|s| s.to_string()).collect(),
            operators: vec![
                op("(make-g1)", &[2], &[0], &[2]),
                op("(get-x)", &[3], &[2], &[0]),
                op("(make-g2)", &[2], &[1], &[]),
            ],
            init: vec![3],
            goal: vec![0, 1],
            general_cost: false,
            ..Task::default()
        };
        let g = LandmarkGraph::new(&task, Duration::from_secs(5));
        let facts: Vec<&[FactId]> = g.landmarks.iter().map(|l| l.facts.as_slice()).collect();
        assert_eq!(&facts[..3], [&[0][..], &[1], &[2]], "the goals, then x");
        assert_eq!(g.reasonable_parents[0], vec![1], "g2 is reasonably ordered before g1");
        assert!(g.reasonable_parents[1].is_empty(), "and g1 not before g2");
        assert!(g.gn_parents[1].contains(&2), "x is greedy-necessary for g2");
    }
}
