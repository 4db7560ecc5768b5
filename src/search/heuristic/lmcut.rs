//! LM-cut (Helmert & Domshlak 2009), extended soundly to conditional effects.
//!
//! [`LandmarkCut`] extracts disjunctive action landmarks with a cost partitioning;
//! [`LmCut`] is the heuristic that sums their costs. Other code (e.g. explanations or
//! landmark-based search) can call [`LandmarkCut::compute`] to get the landmarks themselves.
//!
//! Relaxed operators are built as in [`super::relaxation`]: one per operator for its
//! unconditional adds, one per conditional effect (precondition `pre ∪ condition`), plus an
//! artificial goal operator and an artificial always-true precondition for operators
//! without one. **Conditional effects**: the relaxed operators of one task operator share
//! a single cost (the cost partitioning is over task operators, not relaxed operators).
//! A cut's landmark is the set of task operators owning a cut relaxed operator; each
//! one's cost is reduced once per landmark. Every cut is a landmark of the relaxed task,
//! every real plan yields a relaxed plan over the same task operators, and no task
//! operator pays more than its cost in total, so the sum stays admissible. Sharing costs
//! can let the sum fall below h_max (a cheaper task operator lowers the cost of relaxed
//! operators outside the cut), so [`LmCut`] returns the max of the sum and h_max.
//!
//! Speed follows Fast Downward: an adaptive bucket queue, h_max recomputed incrementally
//! after each cut, zone membership kept with round stamps instead of resets.

use crate::task::{FactId, OpId, State, Task};

use super::queue::AdaptiveQueue;
use super::relaxation::union_sorted;
use super::Heuristic;

const INF: u64 = u64::MAX;
const NONE: u32 = u32::MAX;

/// LM-cut landmark extraction over a task's relaxation.
#[derive(Clone, Debug)]
pub struct LandmarkCut {
    num_facts: usize,
    true_fact: u32,
    goal_fact: u32,
    num_ops: usize,
    /// Relaxed operators, hot per-evaluation fields inline.
    rel: Vec<RelOp>,
    pre: Vec<u32>,
    eff: Vec<u32>,
    pre_of_start: Vec<u32>,
    pre_of: Vec<u32>,
    ach_start: Vec<u32>,
    ach: Vec<u32>,
    rel_of_start: Vec<u32>,
    rel_of: Vec<u32>,
    /// Per task operator, plus a final 0 slot for the artificial goal operator.
    base_cost: Vec<u64>,
    // per evaluation
    cost: Vec<u64>,
    hmax: Vec<u64>,
    zone: Vec<u32>,
    before: Vec<u32>,
    op_round: Vec<u32>,
    round: u32,
    queue: AdaptiveQueue,
    stack: Vec<u32>,
    cut: Vec<u32>,
    cut_ops: Vec<u32>,
    init: Vec<u32>,
    first_hmax: u64,
    /// h_max before any cut (tie-breaking of supporters).
    hmax0: Vec<u64>,
}

/// A relaxed operator (array-of-structs for locality).
#[derive(Clone, Copy, Debug)]
struct RelOp {
    supporter: u32,
    unsat: u32,
    supp_cost: u64,
    /// Task operator (index into `cost`; `num_ops` for the goal operator).
    op: u32,
    num_pre: u32,
    pre_start: u32,
    eff_start: u32,
    eff_end: u32,
}

/// Builds CSR `(start, items)` of `lists`.
fn csr(lists: Vec<Vec<u32>>) -> (Vec<u32>, Vec<u32>) {
    let mut start = Vec::with_capacity(lists.len() + 1);
    let mut items = Vec::new();
    start.push(0);
    for l in lists {
        items.extend(l);
        start.push(items.len() as u32);
    }
    (start, items)
}

#[inline]
fn slice<'a>(start: &[u32], items: &'a [u32], i: u32) -> &'a [u32] {
    &items[start[i as usize] as usize..start[i as usize + 1] as usize]
}

impl LandmarkCut {
    pub fn new(task: &Task) -> Self {
        let nf = task.num_facts();
        let true_fact = nf as u32;
        let goal_fact = nf as u32 + 1;
        let num_facts = nf + 2;
        let num_ops = task.operators.len();
        let mut rel_pre: Vec<Vec<u32>> = Vec::new();
        let mut rel_eff: Vec<Vec<u32>> = Vec::new();
        let mut op_of = Vec::new();
        // Internal fact ids are reversed (f ↦ n-1-f): ties between equally cheap facts are
        // then broken towards facts the grounder numbered late (found late in its
        // reachability analysis). On the IPC suite this gives markedly larger values (e.g.
        // depot p03: 17 instead of 14 at the root, as Fast Downward's encoding gets).
        let rev = |v: &[FactId]| -> Vec<u32> {
            let mut r: Vec<u32> = v.iter().map(|&f| true_fact - 1 - f).collect();
            r.sort_unstable();
            r.dedup();
            r
        };
        let mut add_rel = |op: u32, pre: Vec<FactId>, eff: &[FactId]| {
            op_of.push(op);
            rel_pre.push(if pre.is_empty() { vec![true_fact] } else { rev(&pre) });
            rel_eff.push(if eff == [goal_fact] { vec![goal_fact] } else { rev(eff) });
        };
        for (i, op) in task.operators.iter().enumerate() {
            if !op.add.is_empty() {
                add_rel(i as u32, union_sorted(&op.pre, &[]), &op.add);
            }
            for ce in &op.cond_effects {
                if !ce.add.is_empty() {
                    add_rel(i as u32, union_sorted(&op.pre, &ce.condition), &ce.add);
                }
            }
        }
        add_rel(num_ops as u32, union_sorted(&task.goal, &[]), &[goal_fact]);
        let num_rel = op_of.len();
        let mut pre_of = vec![Vec::new(); num_facts];
        let mut ach = vec![Vec::new(); num_facts];
        let mut rel_of = vec![Vec::new(); num_ops + 1];
        for r in 0..num_rel {
            for &f in &rel_pre[r] {
                pre_of[f as usize].push(r as u32);
            }
            for &f in &rel_eff[r] {
                ach[f as usize].push(r as u32);
            }
            rel_of[op_of[r] as usize].push(r as u32);
        }
        let num_pre: Vec<u32> = rel_pre.iter().map(|p| p.len() as u32).collect();
        let (pre_start, pre) = csr(rel_pre);
        let (eff_start, eff) = csr(rel_eff);
        let rel: Vec<RelOp> = (0..num_rel)
            .map(|r| RelOp {
                supporter: NONE,
                unsat: num_pre[r],
                supp_cost: 0,
                op: op_of[r],
                num_pre: num_pre[r],
                pre_start: pre_start[r],
                eff_start: eff_start[r],
                eff_end: eff_start[r + 1],
            })
            .collect();
        let (pre_of_start, pre_of) = csr(pre_of);
        let (ach_start, ach) = csr(ach);
        let (rel_of_start, rel_of) = csr(rel_of);
        let mut base_cost: Vec<u64> = task.operators.iter().map(|o| o.cost).collect();
        base_cost.push(0);
        LandmarkCut {
            num_facts,
            true_fact,
            goal_fact,
            num_ops,
            rel,
            pre,
            eff,
            pre_of_start,
            pre_of,
            ach_start,
            ach,
            rel_of_start,
            rel_of,
            cost: base_cost.clone(),
            base_cost,
            hmax: vec![INF; num_facts],
            zone: vec![0; num_facts],
            before: vec![0; num_facts],
            op_round: vec![0; num_ops + 1],
            round: 0,
            queue: AdaptiveQueue::new(),
            stack: Vec::new(),
            cut: Vec::new(),
            cut_ops: Vec::new(),
            init: Vec::new(),
            first_hmax: INF,
            hmax0: vec![INF; num_facts],
        }
    }

    #[inline]
    fn enqueue(&mut self, f: u32, c: u64) {
        if c < self.hmax[f as usize] {
            self.hmax[f as usize] = c;
            self.queue.push(c, f);
        }
    }

    /// Offers cost `v` to every effect of relaxed operator `o`.
    #[inline]
    fn enqueue_effects(&mut self, o: RelOp, v: u64) {
        for j in o.eff_start as usize..o.eff_end as usize {
            let g = self.eff[j];
            self.enqueue(g, v);
        }
    }

    fn first_exploration(&mut self) {
        self.hmax.fill(INF);
        for o in &mut self.rel {
            o.supporter = NONE;
            o.unsat = o.num_pre;
        }
        self.queue.clear();
        for i in 0..self.init.len() {
            let f = self.init[i];
            self.enqueue(f, 0);
        }
        while let Some((c, f)) = self.queue.pop() {
            if c > self.hmax[f as usize] {
                continue;
            }
            let (s, e) = (
                self.pre_of_start[f as usize] as usize,
                self.pre_of_start[f as usize + 1] as usize,
            );
            for k in s..e {
                let r = self.pre_of[k] as usize;
                let o = &mut self.rel[r];
                o.unsat -= 1;
                if o.unsat == 0 {
                    o.supporter = f;
                    o.supp_cost = c;
                    let o = *o;
                    self.enqueue_effects(o, c + self.cost[o.op as usize]);
                }
            }
        }
    }

    fn mark_goal_plateau(&mut self) {
        let round = self.round;
        self.stack.clear();
        self.stack.push(self.goal_fact);
        while let Some(f) = self.stack.pop() {
            if self.zone[f as usize] == round {
                continue;
            }
            self.zone[f as usize] = round;
            for &r in slice(&self.ach_start, &self.ach, f) {
                let o = &self.rel[r as usize];
                if self.cost[o.op as usize] == 0 && o.supporter != NONE {
                    let s = o.supporter;
                    if self.zone[s as usize] != round {
                        self.stack.push(s);
                    }
                }
            }
        }
    }

    fn second_exploration(&mut self) {
        let round = self.round;
        self.stack.clear();
        self.cut.clear();
        for &f in &self.init {
            self.before[f as usize] = round;
            self.stack.push(f);
        }
        while let Some(f) = self.stack.pop() {
            for &r in slice(&self.pre_of_start, &self.pre_of, f) {
                let o = &self.rel[r as usize];
                if o.supporter != f {
                    continue;
                }
                let effs = &self.eff[o.eff_start as usize..o.eff_end as usize];
                if effs.iter().any(|&e| self.zone[e as usize] == round) {
                    self.cut.push(r);
                } else {
                    for &e in effs {
                        if self.before[e as usize] != round {
                            self.before[e as usize] = round;
                            self.stack.push(e);
                        }
                    }
                }
            }
        }
    }

    fn incremental_exploration(&mut self) {
        self.queue.clear();
        for i in 0..self.cut_ops.len() {
            let o = self.cut_ops[i];
            let c = self.cost[o as usize];
            let (s, e) = (
                self.rel_of_start[o as usize] as usize,
                self.rel_of_start[o as usize + 1] as usize,
            );
            for k in s..e {
                let o = self.rel[self.rel_of[k] as usize];
                if o.supporter == NONE {
                    continue;
                }
                self.enqueue_effects(o, o.supp_cost + c);
            }
        }
        while let Some((c, f)) = self.queue.pop() {
            if c > self.hmax[f as usize] {
                continue;
            }
            let (s, e) = (
                self.pre_of_start[f as usize] as usize,
                self.pre_of_start[f as usize + 1] as usize,
            );
            for k in s..e {
                let r = self.pre_of[k] as usize;
                let o = self.rel[r];
                if o.supporter != f || o.supp_cost <= c {
                    continue;
                }
                let old = o.supp_cost;
                let (ps, pe) = (o.pre_start as usize, (o.pre_start + o.num_pre) as usize);
                // The first costliest precondition (keeping the old supporter on ties, as
                // Fast Downward does, expanded 1.75x more states on depot p03).
                let (mut best, mut best_cost) = (f, c);
                for j in ps..pe {
                    let p = self.pre[j];
                    let hp = self.hmax[p as usize];
                    if hp > best_cost
                        || (hp == best_cost && self.hmax0[p as usize] < self.hmax0[best as usize])
                    {
                        best = p;
                        best_cost = hp;
                    }
                }
                self.rel[r].supporter = best;
                self.rel[r].supp_cost = best_cost;
                if best_cost != old {
                    self.enqueue_effects(o, best_cost + self.cost[o.op as usize]);
                }
            }
        }
    }

    fn next_round(&mut self) {
        if self.round == u32::MAX {
            self.round = 0;
            self.zone.fill(0);
            self.before.fill(0);
            self.op_round.fill(0);
        }
        self.round += 1;
    }

    /// h_max of the goal in `state` (no cuts); `None` if the goal is relaxed-unreachable.
    pub fn hmax(&mut self, state: &State) -> Option<u64> {
        self.load(state);
        self.cost.copy_from_slice(&self.base_cost);
        self.first_exploration();
        let h = self.hmax[self.goal_fact as usize];
        (h != INF).then_some(h)
    }

    fn load(&mut self, state: &State) {
        self.init.clear();
        let limit = self.num_facts as u32 - 2;
        self.init.extend(state.facts().take_while(|&f| f < limit).map(|f| limit - 1 - f));
        self.init.reverse();
        self.init.push(self.true_fact);
    }

    /// Computes the LM-cut value of `state`, calling `on_landmark(ops, cost)` for each
    /// landmark found (a set of task operators, one of which every plan from `state`
    /// uses, and the cost assigned to it). `None` when `state` is a relaxed dead end.
    pub fn compute(
        &mut self,
        state: &State,
        mut on_landmark: impl FnMut(&[OpId], u64),
    ) -> Option<u64> {
        self.load(state);
        self.cost.copy_from_slice(&self.base_cost);
        self.first_exploration();
        let goal = self.goal_fact as usize;
        self.first_hmax = self.hmax[goal];
        self.hmax0.copy_from_slice(&self.hmax);
        if self.hmax[goal] == INF {
            return None;
        }
        let mut h: u64 = 0;
        while self.hmax[goal] != 0 {
            self.next_round();
            self.mark_goal_plateau();
            self.second_exploration();
            if self.cut.is_empty() {
                // Cannot happen (the goal zone is separated from the state facts); the
                // landmarks found so far still give an admissible value.
                debug_assert!(false, "empty LM-cut");
                break;
            }
            let round = self.round;
            self.cut_ops.clear();
            let mut min = INF;
            for i in 0..self.cut.len() {
                let o = self.rel[self.cut[i] as usize].op;
                if self.op_round[o as usize] != round {
                    self.op_round[o as usize] = round;
                    self.cut_ops.push(o);
                    min = min.min(self.cost[o as usize]);
                }
            }
            if min == 0 || min == INF {
                // Cannot happen (cut operators have positive cost); stop rather than loop.
                debug_assert!(false, "LM-cut with cost {min}");
                break;
            }
            h += min;
            for &o in &self.cut_ops {
                self.cost[o as usize] -= min;
            }
            on_landmark(&self.cut_ops, min);
            self.incremental_exploration();
        }
        Some(h)
    }

    /// h_max of the goal in the state of the last [`LandmarkCut::compute`] (before any cut).
    pub fn last_hmax(&self) -> Option<u64> {
        (self.first_hmax != INF).then_some(self.first_hmax)
    }

    /// Number of task operators.
    pub fn num_ops(&self) -> usize {
        self.num_ops
    }
}

/// The LM-cut heuristic (admissible).
#[derive(Clone, Debug)]
pub struct LmCut {
    cut: LandmarkCut,
}

impl LmCut {
    pub fn new(task: &Task) -> Self {
        LmCut { cut: LandmarkCut::new(task) }
    }
}

impl Heuristic for LmCut {
    fn evaluate(&mut self, state: &State) -> Option<u64> {
        let h = self.cut.compute(state, |_, _| {})?;
        // Without conditional effects the landmark sum is at least h_max; with them the
        // shared costs can make it smaller, and the max of two admissible values is
        // admissible.
        Some(h.max(self.cut.last_hmax().unwrap_or(0)))
    }
    fn is_admissible(&self) -> bool {
        true
    }
}
