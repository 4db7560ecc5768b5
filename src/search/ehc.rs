//! Enforced hill-climbing (Hoffmann & Nebel's FF): from the current state, a breadth-first
//! search for a strictly better state (lower h, or a goal), then commit to it. With
//! preferred operators the breadth-first search first uses helpful actions only and, if
//! that fails, all operators. Incomplete: when the breadth-first search from a committed
//! state fails it returns `Exhausted`; only a failure from the initial state with all
//! operators proves unsolvability.

use std::collections::VecDeque;

use crate::task::{OpId, State, Task};

use super::heuristic::Heuristic;
use super::registry::{StateId, StateRegistry};
use super::successor::{apply_into, SuccessorGenerator};
use super::{holds, solved, trace_plan, Counters, Engine, Outcome};

/// Enforced hill-climbing.
pub struct Ehc<'a> {
    task: &'a Task,
    h: Box<dyn Heuristic>,
    succ: SuccessorGenerator,
    reg: StateRegistry,
    use_pref: bool,
    helpful_only: bool,
    cur: StateId,
    cur_h: u64,
    plan: Vec<OpId>,
    phase: u32,
    seen: Vec<u32>,
    parent: Vec<(StateId, OpId)>,
    queue: VecDeque<StateId>,
    started: bool,
    counters: Counters,
    words: Vec<u64>,
    next: Vec<u64>,
    ops: Vec<OpId>,
    pref_mark: Vec<u64>,
    stamp: u64,
}

impl<'a> Ehc<'a> {
    pub fn new(task: &'a Task, h: Box<dyn Heuristic>, preferred: bool) -> Self {
        let words = task.initial_state().words().len();
        Ehc {
            task,
            h,
            succ: SuccessorGenerator::new(task),
            reg: StateRegistry::new(words),
            use_pref: preferred,
            helpful_only: preferred,
            cur: 0,
            cur_h: 0,
            plan: Vec::new(),
            phase: 0,
            seen: Vec::new(),
            parent: Vec::new(),
            queue: VecDeque::new(),
            started: false,
            counters: Counters::default(),
            words: Vec::new(),
            next: Vec::new(),
            ops: Vec::new(),
            pref_mark: vec![0; task.operators.len()],
            stamp: 0,
        }
    }

    /// Starts a breadth-first search from `self.cur`; the heuristic's preferred operators
    /// must be those of `self.cur` when helpful actions are used.
    fn begin_phase(&mut self) {
        self.phase += 1;
        self.queue.clear();
        let cur = self.cur;
        self.seen[cur as usize] = self.phase;
        self.expand(cur);
    }

    /// Expands `id`, with the heuristic's current preferred operators if helpful-only.
    fn expand(&mut self, id: StateId) {
        self.counters.expanded += 1;
        self.stamp += 1;
        let stamp = self.stamp;
        if self.helpful_only {
            for &op in self.h.preferred_operators() {
                self.pref_mark[op as usize] = stamp;
            }
        }
        let mut words = std::mem::take(&mut self.words);
        words.clear();
        words.extend_from_slice(self.reg.get(id));
        let mut ops = std::mem::take(&mut self.ops);
        self.succ.applicable(&words, &mut ops);
        let mut next = std::mem::take(&mut self.next);
        for &op in &ops {
            if self.helpful_only && self.pref_mark[op as usize] != stamp {
                continue;
            }
            apply_into(self.task, op, &words, &mut next);
            self.counters.generated += 1;
            let (sid, is_new) = self.reg.insert(&next);
            if is_new {
                self.seen.push(0);
                self.parent.push((id, op));
            }
            if self.seen[sid as usize] != self.phase {
                self.seen[sid as usize] = self.phase;
                self.parent[sid as usize] = (id, op);
                self.queue.push_back(sid);
            }
        }
        self.words = words;
        self.ops = ops;
        self.next = next;
    }

    /// Appends the phase's path from `self.cur` to `id` to the plan.
    fn commit(&mut self, id: StateId) {
        let cur = self.cur;
        let segment = trace_plan(id, |s| (s != cur).then(|| self.parent[s as usize]));
        self.plan.extend(segment);
        self.cur = id;
    }
}

impl Engine for Ehc<'_> {
    fn step(&mut self) -> Option<Outcome> {
        if !self.started {
            self.started = true;
            let init = self.task.initial_state();
            let (id, _) = self.reg.insert(init.words());
            self.seen.push(0);
            self.parent.push((id, 0));
            self.counters.evaluated += 1;
            let h = match self.h.evaluate(&init) {
                None => return Some(Outcome::ProvedUnsolvable),
                Some(h) => h,
            };
            if holds(init.words(), &self.task.goal) {
                return Some(solved(self.task, Vec::new()));
            }
            self.counters.note_h(h);
            self.cur = id;
            self.cur_h = h;
            self.begin_phase();
            return None;
        }
        let Some(id) = self.queue.pop_front() else {
            if self.helpful_only {
                self.helpful_only = false;
                self.begin_phase();
                return None;
            }
            return Some(if self.cur == 0 {
                Outcome::ProvedUnsolvable
            } else {
                Outcome::Exhausted
            });
        };
        self.counters.evaluated += 1;
        // A dead end (`None`) is dropped.
        let h = self.h.evaluate(&State::from_words(self.reg.get(id).to_vec()))?;
        if holds(self.reg.get(id), &self.task.goal) {
            self.commit(id);
            return Some(solved(self.task, std::mem::take(&mut self.plan)));
        }
        if h < self.cur_h {
            self.counters.note_h(h);
            self.commit(id);
            self.cur_h = h;
            self.helpful_only = self.use_pref;
            self.begin_phase();
            return None;
        }
        self.expand(id);
        None
    }

    fn counters(&self) -> &Counters {
        &self.counters
    }
}
