//! h_FF: the cost of a relaxed plan extracted from h_add best supporters. Each task operator
//! is counted once however many of its relaxed operators (conditional effects) the plan uses.
//! Preferred operators: relaxed-plan operators whose relaxed precondition (for a conditional
//! effect, the operator's precondition plus the effect's condition) holds in the state.

use crate::task::{FactId, OpId, State, Task};

use super::relaxation::{Combine, Exploration, RelaxedTask, NO_OP};
use super::Heuristic;

/// The FF heuristic (not admissible).
#[derive(Clone, Debug)]
pub struct Ff {
    rt: RelaxedTask,
    ex: Exploration,
    op_cost: Vec<u64>,
    stamp: u32,
    fact_mark: Vec<u32>,
    rel_mark: Vec<u32>,
    op_mark: Vec<u32>,
    pref_mark: Vec<u32>,
    stack: Vec<FactId>,
    preferred: Vec<OpId>,
}

impl Ff {
    pub fn new(task: &Task) -> Self {
        let rt = RelaxedTask::new(task);
        let ex = Exploration::new(&rt);
        Ff {
            ex,
            op_cost: task.operators.iter().map(|o| o.cost).collect(),
            stamp: 0,
            fact_mark: vec![0; rt.num_facts],
            rel_mark: vec![0; rt.num_ops()],
            op_mark: vec![0; task.operators.len()],
            pref_mark: vec![0; task.operators.len()],
            stack: Vec::new(),
            preferred: Vec::new(),
            rt,
        }
    }

    fn next_stamp(&mut self) -> u32 {
        if self.stamp == u32::MAX {
            self.stamp = 0;
            self.fact_mark.fill(0);
            self.rel_mark.fill(0);
            self.op_mark.fill(0);
            self.pref_mark.fill(0);
        }
        self.stamp += 1;
        self.stamp
    }
}

impl Heuristic for Ff {
    fn evaluate(&mut self, state: &State) -> Option<u64> {
        self.preferred.clear();
        self.ex.run(&self.rt, state, Combine::Sum)?;
        let stamp = self.next_stamp();
        let mut h: u64 = 0;
        self.stack.clear();
        self.stack.extend(self.rt.goal.iter().copied());
        while let Some(f) = self.stack.pop() {
            let fi = f as usize;
            if self.fact_mark[fi] == stamp {
                continue;
            }
            self.fact_mark[fi] = stamp;
            if state.get(f) {
                continue;
            }
            let o = self.ex.supporter[fi];
            if o == NO_OP {
                // Cannot happen for a reached fact; treat as a dead end to stay safe.
                return None;
            }
            if self.rel_mark[o as usize] == stamp {
                continue;
            }
            self.rel_mark[o as usize] = stamp;
            let real = self.rt.op_of[o as usize];
            if self.op_mark[real as usize] != stamp {
                self.op_mark[real as usize] = stamp;
                h = h.saturating_add(self.op_cost[real as usize]);
            }
            let pre = self.rt.pre(o);
            if pre.iter().all(|&p| state.get(p)) && self.pref_mark[real as usize] != stamp {
                self.pref_mark[real as usize] = stamp;
                self.preferred.push(real);
            }
            self.stack.extend(pre.iter().copied().filter(|&p| !state.get(p)));
        }
        Some(h)
    }

    fn preferred_operators(&self) -> &[OpId] {
        &self.preferred
    }

    fn is_admissible(&self) -> bool {
        false
    }
}
