//! The delete relaxation shared by h_max, h_add and h_FF.
//!
//! Every operator becomes relaxed operators with several add effects and a precondition
//! counter: one for its unconditional adds (precondition `pre`) and one per conditional
//! effect (precondition `pre ∪ condition`). A generalised Dijkstra exploration from a state
//! computes the cost of every fact; h_max combines precondition costs by max, h_add by sum.

use crate::task::{FactId, OpId, State, Task};

use super::queue::AdaptiveQueue;
use super::Heuristic;

/// Cost of an unreachable fact.
pub const INF: u64 = u64::MAX;
/// No supporter (fact true in the state or unreached).
pub const NO_OP: u32 = u32::MAX;

/// Relaxed unary-effect-group operators in flat (CSR) arrays.
#[derive(Clone, Debug)]
pub struct RelaxedTask {
    pub num_facts: usize,
    /// The task operator of each relaxed operator.
    pub op_of: Vec<OpId>,
    pub cost: Vec<u64>,
    pre_start: Vec<u32>,
    pre: Vec<FactId>,
    eff_start: Vec<u32>,
    eff: Vec<FactId>,
    pre_of_start: Vec<u32>,
    pre_of: Vec<u32>,
    /// Relaxed operators without preconditions.
    pub no_pre: Vec<u32>,
    pub goal: Vec<FactId>,
    /// `is_goal[f]` iff `f` is a goal fact.
    pub is_goal: Vec<bool>,
}

/// Sorted union of two sorted fact lists, without duplicates.
pub fn union_sorted(a: &[FactId], b: &[FactId]) -> Vec<FactId> {
    let mut v: Vec<FactId> = a.iter().chain(b).copied().collect();
    v.sort_unstable();
    v.dedup();
    v
}

impl RelaxedTask {
    /// The relaxation of `task` with the operators' own costs.
    pub fn new(task: &Task) -> Self {
        let mut rt = RelaxedTask {
            num_facts: task.num_facts(),
            op_of: Vec::new(),
            cost: Vec::new(),
            pre_start: vec![0],
            pre: Vec::new(),
            eff_start: vec![0],
            eff: Vec::new(),
            pre_of_start: Vec::new(),
            pre_of: Vec::new(),
            no_pre: Vec::new(),
            goal: {
                let mut g = task.goal.clone();
                g.sort_unstable();
                g.dedup();
                g
            },
            is_goal: vec![false; task.num_facts()],
        };
        for &g in &task.goal {
            rt.is_goal[g as usize] = true;
        }
        for (i, op) in task.operators.iter().enumerate() {
            if !op.add.is_empty() {
                let mut pre = op.pre.clone();
                pre.sort_unstable();
                pre.dedup();
                rt.push(i as OpId, op.cost, &pre, &op.add);
            }
            for ce in &op.cond_effects {
                if !ce.add.is_empty() {
                    rt.push(i as OpId, op.cost, &union_sorted(&op.pre, &ce.condition), &ce.add);
                }
            }
        }
        // fact -> relaxed operators having it as precondition
        let mut count = vec![0u32; rt.num_facts + 1];
        for &f in &rt.pre {
            count[f as usize + 1] += 1;
        }
        for i in 0..rt.num_facts {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut pre_of = vec![0; rt.pre.len()];
        for o in 0..rt.num_ops() {
            for &f in rt.pre(o as u32) {
                pre_of[fill[f as usize] as usize] = o as u32;
                fill[f as usize] += 1;
            }
        }
        rt.pre_of = pre_of;
        rt.pre_of_start = count;
        rt
    }

    fn push(&mut self, op: OpId, cost: u64, pre: &[FactId], eff: &[FactId]) {
        let id = self.op_of.len() as u32;
        self.op_of.push(op);
        self.cost.push(cost);
        self.pre.extend_from_slice(pre);
        self.pre_start.push(self.pre.len() as u32);
        self.eff.extend_from_slice(eff);
        self.eff_start.push(self.eff.len() as u32);
        if pre.is_empty() {
            self.no_pre.push(id);
        }
    }

    pub fn num_ops(&self) -> usize {
        self.op_of.len()
    }

    /// Preconditions of relaxed operator `o`.
    #[inline]
    pub fn pre(&self, o: u32) -> &[FactId] {
        &self.pre[self.pre_start[o as usize] as usize..self.pre_start[o as usize + 1] as usize]
    }

    /// Add effects of relaxed operator `o`.
    #[inline]
    pub fn eff(&self, o: u32) -> &[FactId] {
        &self.eff[self.eff_start[o as usize] as usize..self.eff_start[o as usize + 1] as usize]
    }

    /// Relaxed operators with `f` among their preconditions.
    #[inline]
    pub fn pre_of(&self, f: FactId) -> &[u32] {
        &self.pre_of
            [self.pre_of_start[f as usize] as usize..self.pre_of_start[f as usize + 1] as usize]
    }

    #[inline]
    fn num_pre(&self, o: usize) -> u32 {
        self.pre_start[o + 1] - self.pre_start[o]
    }
}

/// How precondition costs combine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Combine {
    /// h_max.
    Max,
    /// h_add.
    Sum,
}

/// Scratch space of one relaxed exploration; `cost` and `supporter` hold the result.
#[derive(Clone, Debug)]
pub struct Exploration {
    /// Cost of each fact (`INF` when unreachable).
    pub cost: Vec<u64>,
    /// Relaxed operator that first reached each fact at its cost (`NO_OP` for state facts).
    pub supporter: Vec<u32>,
    acc: Vec<u64>,
    unsat: Vec<u32>,
    num_pre: Vec<u32>,
    queue: AdaptiveQueue,
}

impl Exploration {
    pub fn new(rt: &RelaxedTask) -> Self {
        let num_pre: Vec<u32> = (0..rt.num_ops()).map(|o| rt.num_pre(o)).collect();
        Exploration {
            cost: vec![INF; rt.num_facts],
            supporter: vec![NO_OP; rt.num_facts],
            acc: vec![0; rt.num_ops()],
            unsat: num_pre.clone(),
            num_pre,
            queue: AdaptiveQueue::new(),
        }
    }

    #[inline]
    fn reach(&mut self, rt: &RelaxedTask, o: u32, value: u64) {
        for &e in rt.eff(o) {
            if value < self.cost[e as usize] {
                self.cost[e as usize] = value;
                self.supporter[e as usize] = o;
                self.queue.push(value, e);
            }
        }
    }

    /// Explores from `state`; returns the combined cost of the goal (`None` if a goal fact
    /// is unreachable). Stops once every goal fact is settled: other facts' costs are then
    /// upper bounds only.
    pub fn run(&mut self, rt: &RelaxedTask, state: &State, combine: Combine) -> Option<u64> {
        self.cost.fill(INF);
        self.supporter.fill(NO_OP);
        self.acc.fill(0);
        self.unsat.copy_from_slice(&self.num_pre);
        self.queue.clear();
        for f in state.facts() {
            if (f as usize) < rt.num_facts {
                self.cost[f as usize] = 0;
                self.queue.push(0, f);
            }
        }
        for i in 0..rt.no_pre.len() {
            let o = rt.no_pre[i];
            self.reach(rt, o, rt.cost[o as usize]);
        }
        let mut goals_left = rt.goal.iter().filter(|&&g| !state.get(g)).count();
        while goals_left > 0 {
            let Some((c, f)) = self.queue.pop() else { break };
            if c > self.cost[f as usize] {
                continue;
            }
            if rt.is_goal[f as usize] && !state.get(f) {
                goals_left -= 1;
                if goals_left == 0 {
                    break;
                }
            }
            for &o in rt.pre_of(f) {
                let oi = o as usize;
                self.acc[oi] = match combine {
                    Combine::Max => self.acc[oi].max(c),
                    Combine::Sum => self.acc[oi].saturating_add(c),
                };
                self.unsat[oi] -= 1;
                if self.unsat[oi] == 0 {
                    let v = self.acc[oi].saturating_add(rt.cost[oi]);
                    self.reach(rt, o, v);
                }
            }
        }
        let mut h: u64 = 0;
        for &g in &rt.goal {
            let c = self.cost[g as usize];
            if c == INF {
                return None;
            }
            h = match combine {
                Combine::Max => h.max(c),
                Combine::Sum => h.saturating_add(c),
            };
        }
        Some(h)
    }
}

/// h_max or h_add.
#[derive(Clone, Debug)]
pub struct Relaxation {
    rt: RelaxedTask,
    ex: Exploration,
    combine: Combine,
}

impl Relaxation {
    pub fn new(task: &Task, combine: Combine) -> Self {
        let rt = RelaxedTask::new(task);
        let ex = Exploration::new(&rt);
        Relaxation { rt, ex, combine }
    }
}

impl Heuristic for Relaxation {
    fn evaluate(&mut self, state: &State) -> Option<u64> {
        self.ex.run(&self.rt, state, self.combine)
    }
    fn is_admissible(&self) -> bool {
        self.combine == Combine::Max
    }
}
