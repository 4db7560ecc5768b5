//! Subgoals: the fact landmarks of a grounded task with their relaxed levels, small steps a weak
//! search can take one at a time.

/// Relaxed reachability of the goal with the achievers of `without` removed.
fn goal_reachable_without(task: &crate::task::Task, without: Option<u32>) -> bool {
    let mut reached = vec![false; task.num_facts()];
    for &f in &task.init {
        reached[f as usize] = true;
    }
    loop {
        let mut changed = false;
        for op in &task.operators {
            if !op.pre.iter().all(|&f| reached[f as usize]) {
                continue;
            }
            let mut adds: Vec<u32> = op.add.clone();
            for ce in &op.cond_effects {
                if ce.condition.iter().all(|&f| reached[f as usize]) {
                    adds.extend(ce.add.iter().copied());
                }
            }
            if without.is_some_and(|w| adds.contains(&w)) {
                continue;
            }
            for f in adds {
                if !reached[f as usize] {
                    reached[f as usize] = true;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    task.goal.iter().all(|&f| reached[f as usize])
}

/// The fact landmarks of the task (facts every relaxed plan must achieve: removing their
/// achievers makes the goal unreachable), each with its relaxed level (h_max with unit costs).
pub fn landmark_levels(task: &crate::task::Task) -> Vec<(u32, u32)> {
    let n = task.num_facts();
    let mut level = vec![u32::MAX; n];
    for &f in &task.init {
        level[f as usize] = 0;
    }
    let mut l = 0;
    loop {
        let mut next = Vec::new();
        for op in &task.operators {
            if !op.pre.iter().all(|&f| level[f as usize] <= l) {
                continue;
            }
            next.extend(op.add.iter().copied());
            for ce in &op.cond_effects {
                if ce.condition.iter().all(|&f| level[f as usize] <= l) {
                    next.extend(ce.add.iter().copied());
                }
            }
        }
        let mut changed = false;
        for f in next {
            if level[f as usize] == u32::MAX {
                level[f as usize] = l + 1;
                changed = true;
            }
        }
        if !changed || l > 10_000 {
            break;
        }
        l += 1;
    }
    if !goal_reachable_without(task, None) || n > 20_000 {
        return Vec::new();
    }
    (0..n as u32)
        .filter(|&f| level[f as usize] != u32::MAX && level[f as usize] > 0)
        .filter(|&f| !goal_reachable_without(task, Some(f)))
        .map(|f| (f, level[f as usize]))
        .collect()
}
