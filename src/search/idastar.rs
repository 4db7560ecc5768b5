//! Iterative-deepening A*: depth-first searches bounded by f = g + h, the bound raised to
//! the smallest f that exceeded it. States on the current path are not revisited (cycles),
//! which keeps zero-cost cycles finite. Memory is linear in the plan length. An iteration
//! in which no node exceeded the bound and no goal was found proves unsolvability.

use std::collections::HashSet;

use crate::task::{OpId, State, Task};

use super::heuristic::Heuristic;
use super::successor::{apply_into, SuccessorGenerator};
use super::{holds, solved, Counters, Engine, Outcome};

struct Frame {
    words: Vec<u64>,
    g: u64,
    /// Operator that led here (unused for the root).
    via: OpId,
    ops: Vec<OpId>,
    next: usize,
}

/// IDA*.
pub struct IdaStar<'a> {
    task: &'a Task,
    h: Box<dyn Heuristic>,
    succ: SuccessorGenerator,
    bound: u64,
    next_bound: u64,
    stack: Vec<Frame>,
    path: HashSet<Vec<u64>>,
    started: bool,
    counters: Counters,
    next: Vec<u64>,
}

impl<'a> IdaStar<'a> {
    pub fn new(task: &'a Task, h: Box<dyn Heuristic>) -> Self {
        IdaStar {
            task,
            h,
            succ: SuccessorGenerator::new(task),
            bound: 0,
            next_bound: u64::MAX,
            stack: Vec::new(),
            path: HashSet::new(),
            started: false,
            counters: Counters::default(),
            next: Vec::new(),
        }
    }

    fn push_frame(&mut self, words: Vec<u64>, g: u64, via: OpId) {
        let mut ops = Vec::new();
        self.succ.applicable(&words, &mut ops);
        self.counters.expanded += 1;
        self.path.insert(words.clone());
        self.stack.push(Frame { words, g, via, ops, next: 0 });
    }

    fn start_iteration(&mut self) {
        self.next_bound = u64::MAX;
        self.counters.f_layer = Some(self.bound);
        let init = self.task.initial_state();
        self.push_frame(init.words().to_vec(), 0, 0);
    }
}

impl Engine for IdaStar<'_> {
    fn step(&mut self) -> Option<Outcome> {
        if !self.started {
            self.started = true;
            let init = self.task.initial_state();
            if holds(init.words(), &self.task.goal) {
                return Some(solved(self.task, Vec::new()));
            }
            self.counters.evaluated += 1;
            let h = match self.h.evaluate(&init) {
                None => return Some(Outcome::ProvedUnsolvable),
                Some(h) => h,
            };
            self.counters.note_h(h);
            self.bound = h;
            self.start_iteration();
            return None;
        }
        let Some(top) = self.stack.last_mut() else {
            if self.next_bound == u64::MAX {
                return Some(Outcome::ProvedUnsolvable);
            }
            self.bound = self.next_bound;
            self.start_iteration();
            return None;
        };
        if top.next >= top.ops.len() {
            if let Some(frame) = self.stack.pop() {
                self.path.remove(&frame.words);
            }
            return None;
        }
        let op = top.ops[top.next];
        top.next += 1;
        let g = top.g.saturating_add(self.task.operators[op as usize].cost);
        let mut next = std::mem::take(&mut self.next);
        apply_into(self.task, op, &top.words, &mut next);
        self.counters.generated += 1;
        if self.path.contains(&next) {
            self.next = next;
            return None;
        }
        self.counters.evaluated += 1;
        let Some(h) = self.h.evaluate(&State::from_words(next.clone())) else {
            self.next = next;
            return None;
        };
        self.counters.note_h(h);
        let f = g.saturating_add(h);
        if f > self.bound {
            self.next_bound = self.next_bound.min(f);
            self.next = next;
            return None;
        }
        if holds(&next, &self.task.goal) {
            let mut plan: Vec<OpId> = self.stack.iter().skip(1).map(|fr| fr.via).collect();
            plan.push(op);
            return Some(solved(self.task, plan));
        }
        self.push_frame(next, g, op);
        None
    }

    fn counters(&self) -> &Counters {
        &self.counters
    }
}
