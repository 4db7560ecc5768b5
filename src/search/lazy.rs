//! Lazy greedy best-first search (deferred evaluation): open entries are (parent, operator)
//! pairs keyed by the parent's h; a successor is generated and evaluated only when its entry
//! is popped. With preferred operators, entries for preferred operators also go to a second
//! open list, alternated with the first and boosted by 1000 pops on each improvement of the
//! best h (LAMA-first style). States are never reopened.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::task::{OpId, State, Task};

use super::best_first::BOOST;
use super::heuristic::Heuristic;
use super::registry::{StateId, StateRegistry};
use super::successor::{apply_into, SuccessorGenerator};
use super::{holds, solved, trace_plan, Counters, Engine, Outcome};

const ROOT: u32 = u32::MAX;

/// (parent h, insertion order, parent, operator)
type Entry = Reverse<(u64, u64, StateId, OpId)>;

enum Visit {
    DeadEnd,
    Expanded,
    Solved(Outcome),
}

/// Lazy GBFS.
pub struct LazyGbfs<'a> {
    task: &'a Task,
    h: Box<dyn Heuristic>,
    succ: SuccessorGenerator,
    reg: StateRegistry,
    /// (g, parent, operator) per registered state.
    nodes: Vec<(u64, StateId, OpId)>,
    use_pref: bool,
    open: BinaryHeap<Entry>,
    pref_open: BinaryHeap<Entry>,
    boost: u32,
    pref_turn: bool,
    seq: u64,
    started: bool,
    counters: Counters,
    cur: Vec<u64>,
    next: Vec<u64>,
    ops: Vec<OpId>,
    pref_mark: Vec<u64>,
    stamp: u64,
}

impl<'a> LazyGbfs<'a> {
    pub fn new(task: &'a Task, h: Box<dyn Heuristic>, preferred: bool) -> Self {
        let words = task.initial_state().words().len();
        LazyGbfs {
            task,
            h,
            succ: SuccessorGenerator::new(task),
            reg: StateRegistry::new(words),
            nodes: Vec::new(),
            use_pref: preferred,
            open: BinaryHeap::new(),
            pref_open: BinaryHeap::new(),
            boost: 0,
            pref_turn: false,
            seq: 0,
            started: false,
            counters: Counters::default(),
            cur: Vec::new(),
            next: Vec::new(),
            ops: Vec::new(),
            pref_mark: vec![0; task.operators.len()],
            stamp: 0,
        }
    }

    fn plan_to(&self, id: StateId) -> Vec<OpId> {
        trace_plan(id, |s| {
            let (_, p, op) = self.nodes[s as usize];
            (p != ROOT).then_some((p, op))
        })
    }

    /// Evaluates the registered state `id` (packed as `words`) and expands it.
    fn visit(&mut self, id: StateId, words: &[u64]) -> Visit {
        self.counters.evaluated += 1;
        let Some(h) = self.h.evaluate(&State::from_words(words.to_vec())) else {
            return Visit::DeadEnd;
        };
        if holds(words, &self.task.goal) {
            return Visit::Solved(solved(self.task, self.plan_to(id)));
        }
        if self.counters.note_h(h) && self.use_pref {
            self.boost = BOOST;
        }
        self.counters.expanded += 1;
        self.stamp += 1;
        let stamp = self.stamp;
        if self.use_pref {
            for &op in self.h.preferred_operators() {
                self.pref_mark[op as usize] = stamp;
            }
        }
        let mut ops = std::mem::take(&mut self.ops);
        self.succ.applicable(words, &mut ops);
        for &op in &ops {
            self.seq += 1;
            self.counters.generated += 1;
            self.open.push(Reverse((h, self.seq, id, op)));
            if self.use_pref && self.pref_mark[op as usize] == stamp {
                self.pref_open.push(Reverse((h, self.seq, id, op)));
            }
        }
        self.ops = ops;
        Visit::Expanded
    }

    fn pop(&mut self) -> Option<(StateId, OpId)> {
        let from_pref = self.use_pref
            && !self.pref_open.is_empty()
            && (self.boost > 0 || self.pref_turn || self.open.is_empty());
        self.pref_turn = !self.pref_turn;
        let entry = if from_pref {
            self.boost = self.boost.saturating_sub(1);
            self.pref_open.pop()
        } else {
            self.open.pop()
        };
        entry.map(|Reverse((_, _, p, op))| (p, op))
    }
}

impl Engine for LazyGbfs<'_> {
    fn step(&mut self) -> Option<Outcome> {
        if !self.started {
            self.started = true;
            let init = self.task.initial_state();
            let (id, _) = self.reg.insert(init.words());
            self.nodes.push((0, ROOT, 0));
            return match self.visit(id, init.words()) {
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
        let r = if is_new {
            let g =
                self.nodes[parent as usize].0.saturating_add(self.task.operators[op as usize].cost);
            self.nodes.push((g, parent, op));
            match self.visit(id, &next) {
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
