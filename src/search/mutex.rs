//! h² reachability (Haslum & Geffner) and the operator pruning it allows.
//!
//! h² over-approximates the facts and fact pairs that can hold together in a reachable
//! state; a pair it never reaches is a mutex. An operator whose precondition contains an
//! unreachable fact or a mutex pair can never be applied, and a conditional effect whose
//! `pre ∪ condition` does can never fire: removing them changes no reachable behaviour but
//! removes relaxed shortcuts, which strengthens h_max, LM-cut and h_FF (Fast Downward's
//! translator gets the same effect from its invariants). Grounders that instantiate
//! parameters freely (`lift c from c`) produce many such operators.
//!
//! Conditional effects are handled conservatively (their adds pair with every reached fact
//! not deleted unconditionally), so the mutexes stay sound. The computation is bounded by a
//! work budget; when it would exceed it, no pruning is done.

use std::time::{Duration, Instant};

use crate::task::{FactId, OpId, Operator, Task};

/// Reachable facts and fact pairs by h².
#[derive(Clone, Debug)]
pub struct H2 {
    n: usize,
    reached: Vec<bool>,
    pairs: Vec<u64>,
}

impl H2 {
    #[inline]
    fn bit(&self, p: FactId, q: FactId) -> usize {
        p as usize * self.n + q as usize
    }

    /// True when `p` and `q` may hold together (`p == q`: `p` reachable).
    #[inline]
    pub fn pair(&self, p: FactId, q: FactId) -> bool {
        let b = self.bit(p, q);
        self.pairs[b / 64] >> (b % 64) & 1 == 1
    }

    #[inline]
    fn set(&mut self, p: FactId, q: FactId) -> bool {
        if self.pair(p, q) {
            return false;
        }
        for b in [self.bit(p, q), self.bit(q, p)] {
            self.pairs[b / 64] |= 1 << (b % 64);
        }
        true
    }

    /// True when `p` may be true in some reachable state.
    pub fn reachable(&self, p: FactId) -> bool {
        self.reached[p as usize]
    }

    /// True when all facts of `facts` may hold together (pairwise).
    pub fn consistent(&self, facts: &[FactId]) -> bool {
        facts.iter().enumerate().all(|(i, &p)| {
            self.reached[p as usize] && facts[i + 1..].iter().all(|&q| self.pair(p, q))
        })
    }

    /// Computes h² for `task`, or `None` if that would take more than `budget` (wall time)
    /// or the fact-pair table would be too large.
    pub fn compute(task: &Task, budget: Duration) -> Option<H2> {
        let n = task.num_facts();
        if n > 20_000 {
            return None;
        }
        let start = Instant::now();
        let mut h = H2 { n, reached: vec![false; n], pairs: vec![0; (n * n).div_ceil(64)] };
        for (i, &p) in task.init.iter().enumerate() {
            h.reached[p as usize] = true;
            for &q in &task.init[i..] {
                h.set(p, q);
            }
        }
        let mut reached_list: Vec<FactId> = task.init.clone();
        let adds: Vec<Vec<FactId>> = task
            .operators
            .iter()
            .map(|o| {
                let mut a: Vec<FactId> = o
                    .add
                    .iter()
                    .chain(o.cond_effects.iter().flat_map(|c| c.add.iter()))
                    .copied()
                    .collect();
                a.sort_unstable();
                a.dedup();
                a
            })
            .collect();
        let mut in_del = vec![false; n];
        let mut changed = true;
        let mut ops_done: u64 = 0;
        while changed {
            changed = false;
            for (oi, op) in task.operators.iter().enumerate() {
                ops_done += 1;
                if ops_done % 256 == 0 && start.elapsed() > budget {
                    return None;
                }
                if !h.consistent(&op.pre) {
                    continue;
                }
                let add = &adds[oi];
                for &p in add {
                    if !h.reached[p as usize] {
                        h.reached[p as usize] = true;
                        reached_list.push(p);
                        h.set(p, p);
                        changed = true;
                    }
                }
                for (i, &p) in add.iter().enumerate() {
                    for &q in &add[i + 1..] {
                        changed |= h.set(p, q);
                    }
                }
                let conservative = op.has_cond_effects();
                for &d in &op.del {
                    in_del[d as usize] = true;
                }
                for &p in add {
                    for &q in &reached_list {
                        if in_del[q as usize] || h.pair(p, q) {
                            continue;
                        }
                        if conservative || op.pre.iter().all(|&r| h.pair(q, r)) {
                            h.set(p, q);
                            changed = true;
                        }
                    }
                }
                for &d in &op.del {
                    in_del[d as usize] = false;
                }
            }
        }
        Some(h)
    }
}

/// A task with never-applicable operators (and never-firing conditional effects) removed.
#[derive(Clone, Debug)]
pub struct Pruned {
    pub task: Task,
    /// Original id of each kept operator.
    pub original: Vec<OpId>,
    /// The goal contains an unreachable fact or a mutex pair.
    pub goal_unreachable: bool,
}

impl Pruned {
    /// Maps a plan over `self.task` back to the original operator ids.
    pub fn map_plan(&self, plan: &[OpId]) -> Vec<OpId> {
        plan.iter().map(|&o| self.original[o as usize]).collect()
    }
}

/// Prunes `task` with h² mutexes; `None` when h² was over budget or nothing was pruned.
pub fn prune(task: &Task, budget: Duration) -> Option<Pruned> {
    let h2 = H2::compute(task, budget)?;
    let goal_unreachable = !h2.consistent(&task.goal);
    let mut operators = Vec::new();
    let mut original = Vec::new();
    let mut changed = false;
    for (i, op) in task.operators.iter().enumerate() {
        if !h2.consistent(&op.pre) {
            changed = true;
            continue;
        }
        let mut kept: Operator = op.clone();
        kept.cond_effects.retain(|ce| {
            let mut all: Vec<FactId> = op.pre.iter().chain(&ce.condition).copied().collect();
            all.sort_unstable();
            all.dedup();
            h2.consistent(&all)
        });
        changed |= kept.cond_effects.len() != op.cond_effects.len();
        operators.push(kept);
        original.push(i as OpId);
    }
    if !changed && !goal_unreachable {
        return None;
    }
    let pruned = Task {
        facts: task.facts.clone(),
        operators,
        init: task.init.clone(),
        goal: task.goal.clone(),
        general_cost: task.general_cost,
        schemas: task.schemas.clone(),
        objects: task.objects.clone(),
    };
    Some(Pruned { task: pruned, original, goal_unreachable })
}
