//! The blind heuristic: 0 in goal states, the cheapest operator cost elsewhere.

use crate::task::{FactId, State, Task};

use super::Heuristic;

/// Blind heuristic (admissible; never reports dead ends).
#[derive(Clone, Debug)]
pub struct Blind {
    goal: Vec<FactId>,
    min_cost: u64,
}

impl Blind {
    pub fn new(task: &Task) -> Self {
        let min_cost = task.operators.iter().map(|o| o.cost).min().unwrap_or(0);
        Blind { goal: task.goal.clone(), min_cost }
    }
}

impl Heuristic for Blind {
    fn evaluate(&mut self, state: &State) -> Option<u64> {
        if self.goal.iter().all(|&f| state.get(f)) {
            Some(0)
        } else {
            Some(self.min_cost)
        }
    }
    fn is_admissible(&self) -> bool {
        true
    }
}
