//! Lazy greedy best-first search (deferred evaluation): open entries are (parent, operator)
//! pairs keyed by the parent's h; a successor is generated and evaluated only when its entry
//! is popped. With preferred operators, entries for preferred operators also go to a
//! preferred open list, alternated with the main one and boosted by 1000 pops on each
//! improvement of a best h. With a second heuristic (LAMA: h_FF and landmark counting), each
//! heuristic has its own main and preferred lists keyed by its own value, all alternated;
//! preferred operators come from the first heuristic, or from all of them
//! (`SearchConfig::preferred_from_all`). Greedy: states are never reopened.
//!
//! [`LazyGbfs::weighted`] makes it Fast Downward's lazy weighted A* (LAMA's restarts): an
//! entry is keyed by g(parent) + cost(operator) + W·h(parent), and a state reached again more
//! cheaply is reopened (re-evaluated along the new path and expanded again).
//! [`LazyGbfs::with_bound`] prunes every successor whose g reaches the bound.

use crate::task::{OpId, State, Task};

use super::heuristic::Heuristic;
use super::preferred::{Alternation, PreferredMarks};
use super::registry::{StateId, StateRegistry};
use super::successor::{apply_into, SuccessorGenerator};
use super::{holds, solved, trace_plan, Counters, Engine, Outcome};

const ROOT: u32 = u32::MAX;

/// (parent h, insertion order, parent, operator)
type Entry = (u64, u64, StateId, OpId);

enum Visit {
    DeadEnd,
    Expanded,
    Solved(Outcome),
}

/// Lazy GBFS.
pub struct LazyGbfs<'a> {
    task: &'a Task,
    /// The heuristics: the first gives the preferred operators.
    hs: Vec<Box<dyn Heuristic>>,
    /// The best value seen per heuristic (progress on any one boosts the preferred lists).
    best: Vec<Option<u64>>,
    values: Vec<u64>,
    succ: SuccessorGenerator,
    reg: StateRegistry,
    /// (g, parent, operator) per registered state.
    nodes: Vec<(u64, StateId, OpId)>,
    open: Alternation<Entry>,
    seq: u64,
    started: bool,
    counters: Counters,
    cur: Vec<u64>,
    next: Vec<u64>,
    ops: Vec<OpId>,
    marks: PreferredMarks,
    /// Preferred operators from every heuristic, not only the first.
    from_all: bool,
    /// `Some(W)`: lazy weighted A* (keys g + W·h, reopening); `None`: greedy (keys h).
    weight: Option<u64>,
    /// Successors reached with g ≥ bound are not generated.
    bound: u64,
    /// Per registered state: the heuristics proved it a dead end.
    dead: Vec<bool>,
}

impl<'a> LazyGbfs<'a> {
    /// `hs`: one or more heuristics (at least one), the first giving preferred operators (all
    /// of them with `from_all`).
    pub fn new(
        task: &'a Task,
        hs: Vec<Box<dyn Heuristic>>,
        preferred: bool,
        from_all: bool,
    ) -> Self {
        let words = task.initial_state().words().len();
        let n = hs.len();
        LazyGbfs {
            task,
            hs,
            best: vec![None; n],
            values: vec![0; n],
            succ: SuccessorGenerator::new(task),
            reg: StateRegistry::new(words),
            nodes: Vec::new(),
            open: Alternation::new(n, preferred),
            seq: 0,
            started: false,
            counters: Counters::default(),
            cur: Vec::new(),
            next: Vec::new(),
            ops: Vec::new(),
            marks: PreferredMarks::new(task.operators.len()),
            from_all,
            weight: None,
            bound: u64::MAX,
            dead: Vec::new(),
        }
    }

    /// Lazy weighted A* with weight `w` (≥ 1): entries keyed by the successor's g plus `w`
    /// times the parent's h, and states reached more cheaply reopened.
    pub fn weighted(mut self, w: u64) -> Self {
        self.weight = Some(w.max(1));
        self
    }

    /// Prunes every successor reached with g ≥ `bound` (real costs): the search then finds
    /// only plans cheaper than `bound`; with reopening ([`LazyGbfs::weighted`]) running out of
    /// entries proves there is none.
    pub fn with_bound(mut self, bound: u64) -> Self {
        self.bound = bound;
        self
    }

    /// The heuristics back (to reuse them in another search: path-dependent ones overwrite
    /// what they kept per state id, since every state is evaluated after its parent).
    pub fn into_heuristics(self) -> Vec<Box<dyn Heuristic>> {
        self.hs
    }

    fn plan_to(&self, id: StateId) -> Vec<OpId> {
        trace_plan(id, |s| {
            let (_, p, op) = self.nodes[s as usize];
            (p != ROOT).then_some((p, op))
        })
    }

    /// Evaluates the registered state `id` (packed as `words`, reached from `parent`) and
    /// expands it.
    fn visit(&mut self, parent: Option<StateId>, id: StateId, words: &[u64]) -> Visit {
        self.counters.evaluated += 1;
        let state = State::from_words(words.to_vec());
        for i in 0..self.hs.len() {
            let Some(h) = self.hs[i].evaluate_reached(parent, id, &state) else {
                self.dead[id as usize] = true;
                return Visit::DeadEnd;
            };
            self.values[i] = h;
        }
        if holds(words, &self.task.goal) {
            return Visit::Solved(solved(self.task, self.plan_to(id)));
        }
        let mut progress = self.counters.note_h(self.values[0]);
        for (best, &h) in self.best.iter_mut().zip(&self.values) {
            if best.is_none_or(|b| h < b) {
                *best = Some(h);
                progress = true;
            }
        }
        if progress {
            self.open.on_progress();
        }
        self.counters.expanded += 1;
        if self.open.enabled() {
            self.marks.mark(self.hs[0].preferred_operators());
            if self.from_all {
                for h in &self.hs[1..] {
                    self.marks.also(h.preferred_operators());
                }
            }
        }
        let mut ops = std::mem::take(&mut self.ops);
        self.succ.applicable(words, &mut ops);
        let g = self.nodes[id as usize].0;
        for &op in &ops {
            let succ_g = g.saturating_add(self.task.operators[op as usize].cost);
            if succ_g >= self.bound {
                continue;
            }
            self.seq += 1;
            self.counters.generated += 1;
            let preferred = self.marks.is_preferred(op);
            for (i, &h) in self.values.iter().enumerate() {
                let key = match self.weight {
                    None => h,
                    Some(w) => succ_g.saturating_add(w.saturating_mul(h)),
                };
                self.open.push(i, (key, self.seq, id, op), preferred);
            }
        }
        self.ops = ops;
        Visit::Expanded
    }

    fn pop(&mut self) -> Option<(StateId, OpId)> {
        self.open.pop().map(|(_, _, p, op)| (p, op))
    }
}

impl Engine for LazyGbfs<'_> {
    fn step(&mut self) -> Option<Outcome> {
        if !self.started {
            self.started = true;
            let init = self.task.initial_state();
            let (id, _) = self.reg.insert(init.words());
            self.nodes.push((0, ROOT, 0));
            self.dead.push(false);
            return match self.visit(None, id, init.words()) {
                Visit::DeadEnd => Some(Outcome::ProvedUnsolvable),
                Visit::Expanded => None,
                Visit::Solved(o) => Some(o),
            };
        }
        let Some((parent, op)) = self.pop() else {
            return Some(Outcome::ProvedUnsolvable);
        };
        let mut cur = std::mem::take(&mut self.cur);
        cur.clear();
        cur.extend_from_slice(self.reg.get(parent));
        let mut next = std::mem::take(&mut self.next);
        apply_into(self.task, op, &cur, &mut next);
        let (id, is_new) = self.reg.insert(&next);
        let g = self.nodes[parent as usize].0.saturating_add(self.task.operators[op as usize].cost);
        let reopen = !is_new
            && self.weight.is_some()
            && !self.dead[id as usize]
            && g < self.nodes[id as usize].0;
        if is_new {
            self.nodes.push((g, parent, op));
            self.dead.push(false);
        } else if reopen {
            self.nodes[id as usize] = (g, parent, op);
        }
        let r = if is_new || reopen {
            match self.visit(Some(parent), id, &next) {
                Visit::Solved(o) => Some(o),
                Visit::DeadEnd | Visit::Expanded => None,
            }
        } else {
            None
        };
        self.cur = cur;
        self.next = next;
        r
    }

    fn counters(&self) -> &Counters {
        &self.counters
    }
}
