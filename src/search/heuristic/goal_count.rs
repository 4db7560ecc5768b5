//! The goal-count heuristic: the number of goal facts not yet true.

use crate::task::{FactId, State, Task};

use super::Heuristic;

/// Goal-count heuristic (not admissible: one operator may achieve several goals, and costs
/// are ignored).
#[derive(Clone, Debug)]
pub struct GoalCount {
    goal: Vec<FactId>,
}

impl GoalCount {
    pub fn new(task: &Task) -> Self {
        GoalCount { goal: task.goal.clone() }
    }
}

impl Heuristic for GoalCount {
    fn evaluate(&mut self, state: &State) -> Option<u64> {
        Some(self.goal.iter().filter(|&&f| !state.get(f)).count() as u64)
    }
    fn is_admissible(&self) -> bool {
        false
    }
}
