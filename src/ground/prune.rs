//! Final clean-up on the ground task: relaxed reachability over the ground operators (exact
//! for complementary facts, which the lifted fixpoint relaxes away, and for preconditions the
//! fixpoint over-approximated), then removal of unreachable operators, conditional effects and
//! facts (goal facts are kept even when unreachable), with facts renumbered in order.

use crate::task::{FactId, Task};

/// Facts reachable from the initial state when delete effects are ignored.
pub fn relaxed_reachable_facts(task: &Task) -> Vec<bool> {
    let nf = task.facts.len();
    let mut reached = vec![false; nf];
    // Units: operators, then conditional effects (which also wait for their operator).
    let mut unit_pre: Vec<usize> = Vec::new();
    let mut unit_adds: Vec<&[FactId]> = Vec::new();
    let mut watchers: Vec<Vec<u32>> = vec![Vec::new(); nf];
    let mut op_units: Vec<Vec<u32>> = Vec::new(); // conditional-effect units per operator
    for o in &task.operators {
        let u = unit_pre.len() as u32;
        unit_pre.push(o.pre.len());
        unit_adds.push(&o.add);
        for &f in &o.pre {
            watchers[f as usize].push(u);
        }
        let mut ces = Vec::new();
        for ce in &o.cond_effects {
            let cu = unit_pre.len() as u32;
            // +1 for the operator itself becoming applicable.
            unit_pre.push(ce.condition.len() + 1);
            unit_adds.push(&ce.add);
            for &f in &ce.condition {
                watchers[f as usize].push(cu);
            }
            ces.push(cu);
        }
        op_units.push(ces);
    }
    // Map op unit ids to operator index (op units are not contiguous).
    let mut unit_op: Vec<Option<usize>> = vec![None; unit_pre.len()];
    {
        let mut u = 0usize;
        for (i, o) in task.operators.iter().enumerate() {
            unit_op[u] = Some(i);
            u += 1 + o.cond_effects.len();
        }
    }
    let mut queue: Vec<u32> = Vec::new();
    let mut fire_queue: Vec<u32> = Vec::new();
    for &f in &task.init {
        if !reached[f as usize] {
            reached[f as usize] = true;
            queue.push(f);
        }
    }
    for (u, &n) in unit_pre.iter().enumerate() {
        if n == 0 {
            fire_queue.push(u as u32);
        }
    }
    loop {
        while let Some(u) = fire_queue.pop() {
            for &f in unit_adds[u as usize] {
                if !reached[f as usize] {
                    reached[f as usize] = true;
                    queue.push(f);
                }
            }
            if let Some(op) = unit_op[u as usize] {
                for &cu in &op_units[op] {
                    let c = &mut unit_pre[cu as usize];
                    *c -= 1;
                    if *c == 0 {
                        fire_queue.push(cu);
                    }
                }
            }
        }
        let Some(f) = queue.pop() else { break };
        for &u in &watchers[f as usize] {
            let c = &mut unit_pre[u as usize];
            *c -= 1;
            if *c == 0 {
                fire_queue.push(u);
            }
        }
    }
    reached
}

/// Removes what relaxed reachability on the ground task shows can never happen.
pub fn prune(task: &mut Task) {
    let reached = relaxed_reachable_facts(task);
    let mut keep = reached.clone();
    for &g in &task.goal {
        keep[g as usize] = true;
    }
    let mut map: Vec<FactId> = vec![FactId::MAX; task.facts.len()];
    let mut facts = Vec::new();
    for (i, name) in std::mem::take(&mut task.facts).into_iter().enumerate() {
        if keep[i] {
            map[i] = facts.len() as FactId;
            facts.push(name);
        }
    }
    task.facts = facts;
    let m = |v: &mut Vec<FactId>| {
        v.retain(|&f| map[f as usize] != FactId::MAX);
        for f in v.iter_mut() {
            *f = map[*f as usize];
        }
    };
    task.operators.retain(|o| o.pre.iter().all(|&f| reached[f as usize]));
    for o in &mut task.operators {
        o.cond_effects.retain(|ce| ce.condition.iter().all(|&f| reached[f as usize]));
        m(&mut o.pre);
        m(&mut o.add);
        m(&mut o.del);
        for ce in &mut o.cond_effects {
            m(&mut ce.condition);
            m(&mut ce.add);
            m(&mut ce.del);
        }
        o.cond_effects.retain(|ce| !ce.add.is_empty() || !ce.del.is_empty());
    }
    m(&mut task.init);
    m(&mut task.goal);
}

/// Backward relevance (as Fast Downward's translator does): a fact is relevant when it is a
/// goal or a (condition of an effect adding a relevant fact or) precondition of an operator
/// that adds a relevant fact. Operators that add no relevant fact are removed: deleting facts
/// never helps (all conditions are positive), so every plan of the pruned task is a plan of
/// the original, and some optimal plan survives. Kept operators are left unchanged.
pub fn prune_irrelevant(task: &mut Task) {
    let nf = task.facts.len();
    let mut relevant = vec![false; nf];
    let mut stack: Vec<FactId> = Vec::new();
    for &g in &task.goal {
        if !relevant[g as usize] {
            relevant[g as usize] = true;
            stack.push(g);
        }
    }
    // adders[f] = (op, Some(ce) | None) adding f.
    let mut adders: Vec<Vec<(u32, u32)>> = vec![Vec::new(); nf];
    for (oi, o) in task.operators.iter().enumerate() {
        for &f in &o.add {
            adders[f as usize].push((oi as u32, u32::MAX));
        }
        for (ci, ce) in o.cond_effects.iter().enumerate() {
            for &f in &ce.add {
                adders[f as usize].push((oi as u32, ci as u32));
            }
        }
    }
    let mut op_done = vec![false; task.operators.len()];
    let mut ce_done: Vec<Vec<bool>> =
        task.operators.iter().map(|o| vec![false; o.cond_effects.len()]).collect();
    let mark = |f: FactId, relevant: &mut Vec<bool>, stack: &mut Vec<FactId>| {
        if !relevant[f as usize] {
            relevant[f as usize] = true;
            stack.push(f);
        }
    };
    while let Some(f) = stack.pop() {
        for &(oi, ci) in &adders[f as usize] {
            let o = &task.operators[oi as usize];
            if !op_done[oi as usize] {
                op_done[oi as usize] = true;
                for &p in &o.pre {
                    mark(p, &mut relevant, &mut stack);
                }
            }
            if ci != u32::MAX && !ce_done[oi as usize][ci as usize] {
                ce_done[oi as usize][ci as usize] = true;
                for &p in &o.cond_effects[ci as usize].condition {
                    mark(p, &mut relevant, &mut stack);
                }
            }
        }
    }
    let mut i = 0;
    task.operators.retain(|_| {
        i += 1;
        op_done[i - 1]
    });
}
