//! Eager best-first search, one engine for A*, weighted A* and GBFS: states are evaluated
//! when generated and expanded in the order of an [`Ordering`].
//!
//! A* and weighted A* reopen closed states when a cheaper path is found (LM-cut is not
//! consistent), so A* with an admissible heuristic returns optimal plans. GBFS never reopens.
//! With preferred operators (GBFS), successors reached by a preferred operator also go to a
//! second open list; the two lists alternate, the preferred one boosted by 1000 expansions
//! whenever the best h improves (as in LAMA).

use crate::task::{OpId, State, Task};

use super::heuristic::Heuristic;
use super::preferred::{Alternation, PreferredMarks};
use super::registry::{StateId, StateRegistry};
use super::successor::{apply_into, SuccessorGenerator};
use super::{holds, solved, trace_plan, Counters, Engine, Outcome};

/// The expansion order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ordering {
    /// g + h, ties on lower h.
    Astar,
    /// g + W·h, ties on lower h.
    Weighted(u64),
    /// h (ties first-in first-out).
    Greedy,
}

impl Ordering {
    #[inline]
    fn key(self, g: u64, h: u64) -> (u64, u64) {
        match self {
            Ordering::Astar => (g.saturating_add(h), h),
            Ordering::Weighted(w) => (g.saturating_add(w.saturating_mul(h)), h),
            Ordering::Greedy => (h, 0),
        }
    }
}

/// Where a search node is (Fast Downward's `SearchNode` statuses).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    /// Registered, not yet evaluated.
    New,
    /// In the open list.
    Open,
    /// Expanded.
    Closed,
    /// The heuristic proved that no plan goes through it.
    DeadEnd,
}

const ROOT: u32 = u32::MAX;

#[derive(Clone, Copy, Debug)]
struct Node {
    g: u64,
    h: u64,
    parent: StateId,
    op: OpId,
    status: Status,
}

/// An open-list entry, ordered field by field: the ordering's key, its tie-breaker, then
/// insertion order (FIFO among equals).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Entry {
    key: u64,
    tie: u64,
    seq: u64,
    /// The node's g when it was pushed: an entry whose node has since been reached more
    /// cheaply is stale.
    g: u64,
    state: StateId,
}

/// Eager best-first search.
pub struct BestFirst<'a> {
    task: &'a Task,
    h: Box<dyn Heuristic>,
    succ: SuccessorGenerator,
    reg: StateRegistry,
    nodes: Vec<Node>,
    order: Ordering,
    reopen: bool,
    pathmax: bool,
    open: Alternation<Entry>,
    seq: u64,
    started: bool,
    counters: Counters,
    cur: Vec<u64>,
    next: Vec<u64>,
    ops: Vec<OpId>,
    marks: PreferredMarks,
    /// Successors reached with g ≥ bound are pruned (anytime search: the best cost so far).
    bound: u64,
}

impl<'a> BestFirst<'a> {
    /// `preferred` only matters for [`Ordering::Greedy`].
    pub fn new(task: &'a Task, h: Box<dyn Heuristic>, order: Ordering, preferred: bool) -> Self {
        let words = task.initial_state().words().len();
        let admissible = h.is_admissible();
        BestFirst {
            task,
            h,
            succ: SuccessorGenerator::new(task),
            reg: StateRegistry::new(words),
            nodes: Vec::new(),
            order,
            reopen: order != Ordering::Greedy,
            pathmax: order != Ordering::Greedy && admissible,
            open: Alternation::new(1, preferred && order == Ordering::Greedy),
            seq: 0,
            started: false,
            counters: Counters::default(),
            cur: Vec::new(),
            next: Vec::new(),
            ops: Vec::new(),
            marks: PreferredMarks::new(task.operators.len()),
            bound: u64::MAX,
        }
    }

    /// Prunes every node reached with g ≥ `bound`: the search then finds only plans cheaper
    /// than `bound`, and running out of nodes proves there is none.
    pub fn with_bound(mut self, bound: u64) -> Self {
        self.bound = bound;
        self
    }

    fn push(&mut self, id: StateId, preferred: bool) {
        let n = self.nodes[id as usize];
        let (k, tie) = self.order.key(n.g, n.h);
        self.seq += 1;
        self.open.push(0, Entry { key: k, tie, seq: self.seq, g: n.g, state: id }, preferred);
    }

    fn pop(&mut self) -> Option<StateId> {
        loop {
            let e = self.open.pop()?;
            let n = &self.nodes[e.state as usize];
            if n.status == Status::Open && n.g == e.g {
                return Some(e.state);
            }
        }
    }

    /// Evaluates the state `id` (packed as `words`), reached from `parent`.
    fn evaluate(&mut self, parent: Option<StateId>, id: StateId, words: &[u64]) -> Option<u64> {
        self.counters.evaluated += 1;
        self.h.evaluate_reached(parent, id, &State::from_words(words.to_vec()))
    }

    fn start(&mut self) -> Option<Outcome> {
        self.started = true;
        let init = self.task.initial_state();
        let (id, _) = self.reg.insert(init.words());
        let h = self.evaluate(None, id, init.words());
        self.nodes.push(Node {
            g: 0,
            h: h.unwrap_or(0),
            parent: ROOT,
            op: 0,
            status: Status::Open,
        });
        match h {
            None => Some(Outcome::ProvedUnsolvable),
            Some(h) => {
                self.counters.note_h(h);
                self.push(id, false);
                None
            }
        }
    }

    fn plan_to(&self, id: StateId) -> Vec<OpId> {
        trace_plan(id, |s| {
            let n = &self.nodes[s as usize];
            (n.parent != ROOT).then_some((n.parent, n.op))
        })
    }
}

impl Engine for BestFirst<'_> {
    fn step(&mut self) -> Option<Outcome> {
        if !self.started {
            return self.start();
        }
        let Some(id) = self.pop() else {
            return Some(Outcome::ProvedUnsolvable);
        };
        let node = self.nodes[id as usize];
        self.nodes[id as usize].status = Status::Closed;
        self.counters.expanded += 1;
        if self.order != Ordering::Greedy {
            let (f, _) = self.order.key(node.g, node.h);
            if self.counters.f_layer.is_none_or(|l| f > l) {
                self.counters.f_layer = Some(f);
            }
        }
        let mut cur = std::mem::take(&mut self.cur);
        cur.clear();
        cur.extend_from_slice(self.reg.get(id));
        if holds(&cur, &self.task.goal) {
            self.cur = cur;
            return Some(solved(self.task, self.plan_to(id)));
        }
        let mut ops = std::mem::take(&mut self.ops);
        self.succ.applicable(&cur, &mut ops);
        if self.open.enabled() {
            // Preferred operators are not stored per node: re-evaluate at expansion.
            self.h.evaluate(&State::from_words(cur.clone()));
            self.marks.mark(self.h.preferred_operators());
        }
        let mut next = std::mem::take(&mut self.next);
        for &op in &ops {
            if node.g.saturating_add(self.task.operators[op as usize].cost) >= self.bound {
                continue;
            }
            apply_into(self.task, op, &cur, &mut next);
            self.counters.generated += 1;
            let (sid, is_new) = self.reg.insert(&next);
            let g = node.g.saturating_add(self.task.operators[op as usize].cost);
            let preferred = self.marks.is_preferred(op);
            if is_new {
                self.nodes.push(Node { g, h: 0, parent: id, op, status: Status::New });
                match self.evaluate(Some(id), sid, &next) {
                    None => self.nodes[sid as usize].status = Status::DeadEnd,
                    Some(h) => {
                        // Pathmax: h(s) ≤ h*(s) ≤ c + h*(s'), so h(s) - c bounds h*(s') too;
                        // it only lifts inconsistent admissible values (LM-cut's).
                        let cost = self.task.operators[op as usize].cost;
                        let h = if self.pathmax { h.max(node.h.saturating_sub(cost)) } else { h };
                        if self.counters.note_h(h) {
                            self.open.on_progress();
                        }
                        let n = &mut self.nodes[sid as usize];
                        n.h = h;
                        n.status = Status::Open;
                        self.push(sid, preferred);
                    }
                }
            } else {
                let n = &mut self.nodes[sid as usize];
                if n.status == Status::DeadEnd
                    || g >= n.g
                    || (n.status == Status::Closed && !self.reopen)
                {
                    continue;
                }
                n.g = g;
                n.parent = id;
                n.op = op;
                n.status = Status::Open;
                self.push(sid, preferred);
            }
        }
        self.cur = cur;
        self.ops = ops;
        self.next = next;
        None
    }

    fn counters(&self) -> &Counters {
        &self.counters
    }
}
