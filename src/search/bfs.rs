//! Breadth-first search (blind: no heuristic). States are registered in generation order,
//! so the registry itself is the FIFO queue. Goal test at generation; plans have the fewest
//! steps, hence are optimal for unit costs.

use crate::task::{OpId, Task};

use super::registry::{StateId, StateRegistry};
use super::successor::{apply_into, SuccessorGenerator};
use super::{holds, solved, trace_plan, Counters, Engine, Outcome};

const ROOT: u32 = u32::MAX;

/// Breadth-first search.
pub struct BreadthFirst<'a> {
    task: &'a Task,
    succ: SuccessorGenerator,
    reg: StateRegistry,
    parents: Vec<(StateId, OpId)>,
    next_id: StateId,
    started: bool,
    counters: Counters,
    cur: Vec<u64>,
    next: Vec<u64>,
    ops: Vec<OpId>,
}

impl<'a> BreadthFirst<'a> {
    pub fn new(task: &'a Task) -> Self {
        let words = task.initial_state().words().len();
        BreadthFirst {
            task,
            succ: SuccessorGenerator::new(task),
            reg: StateRegistry::new(words),
            parents: Vec::new(),
            next_id: 0,
            started: false,
            counters: Counters::default(),
            cur: Vec::new(),
            next: Vec::new(),
            ops: Vec::new(),
        }
    }

    fn plan_to(&self, id: StateId) -> Vec<OpId> {
        trace_plan(id, |s| {
            let (p, op) = self.parents[s as usize];
            (p != ROOT).then_some((p, op))
        })
    }
}

impl Engine for BreadthFirst<'_> {
    fn step(&mut self) -> Option<Outcome> {
        if !self.started {
            self.started = true;
            let init = self.task.initial_state();
            self.reg.insert(init.words());
            self.parents.push((ROOT, 0));
            if holds(init.words(), &self.task.goal) {
                return Some(solved(self.task, Vec::new()));
            }
            return None;
        }
        if self.next_id as usize >= self.reg.len() {
            return Some(Outcome::ProvedUnsolvable);
        }
        let id = self.next_id;
        self.next_id += 1;
        self.counters.expanded += 1;
        let mut cur = std::mem::take(&mut self.cur);
        cur.clear();
        cur.extend_from_slice(self.reg.get(id));
        let mut ops = std::mem::take(&mut self.ops);
        self.succ.applicable(&cur, &mut ops);
        let mut next = std::mem::take(&mut self.next);
        let mut result = None;
        for &op in &ops {
            apply_into(self.task, op, &cur, &mut next);
            self.counters.generated += 1;
            let (sid, is_new) = self.reg.insert(&next);
            if is_new {
                self.parents.push((id, op));
                if holds(&next, &self.task.goal) {
                    result = Some(solved(self.task, self.plan_to(sid)));
                    break;
                }
            }
        }
        self.cur = cur;
        self.ops = ops;
        self.next = next;
        result
    }

    fn counters(&self) -> &Counters {
        &self.counters
    }
}
