//! Heuristic functions: one trait, one file per implementation.

pub mod blind;
pub mod ff;
pub mod goal_count;
pub mod landmarks;
pub mod lmcount;
pub mod lmcut;
pub mod queue;
pub mod relaxation;

use crate::task::{OpId, State, Task};

use super::HeuristicKind;

/// A state evaluator.
pub trait Heuristic {
    /// The heuristic value of `state`, or `None` when `state` is a dead end (no plan from
    /// it exists). Dead ends reported by every heuristic here are relaxed-reachability dead
    /// ends, hence safe: pruning them keeps a search complete.
    fn evaluate(&mut self, state: &State) -> Option<u64>;
    /// The value of `state` (the search's state `id`) reached from the state `parent` (`None`
    /// for the initial state). Path-dependent heuristics (landmark counting) keep what they
    /// need per id; the others ignore the path. A search calls it once per `id`, after the
    /// parent's own call, and again when it reaches the state more cheaply and reopens it
    /// (lazy weighted A*: what was kept for `id` is then replaced).
    fn evaluate_reached(&mut self, parent: Option<u32>, id: u32, state: &State) -> Option<u64> {
        let _ = (parent, id);
        self.evaluate(state)
    }
    /// Operators worth trying first in the last evaluated state (applicable there).
    fn preferred_operators(&self) -> &[OpId] {
        &[]
    }
    /// True when the value never exceeds the optimal cost from the state.
    fn is_admissible(&self) -> bool;
}

/// Builds the heuristic `kind` for `task`.
pub fn make(kind: HeuristicKind, task: &Task) -> Box<dyn Heuristic> {
    match kind {
        HeuristicKind::Blind => Box::new(blind::Blind::new(task)),
        HeuristicKind::GoalCount => Box::new(goal_count::GoalCount::new(task)),
        HeuristicKind::HMax => {
            Box::new(relaxation::Relaxation::new(task, relaxation::Combine::Max))
        }
        HeuristicKind::HAdd => {
            Box::new(relaxation::Relaxation::new(task, relaxation::Combine::Sum))
        }
        HeuristicKind::Ff => Box::new(ff::Ff::new(task)),
        HeuristicKind::LmCut => Box::new(lmcut::LmCut::new(task)),
        HeuristicKind::LmCount => Box::new(lmcount::LmCount::new(task)),
    }
}

/// [`make`], with the preferred operators a heuristic can give but does not by default
/// (landmark counting's).
pub fn make_preferring(kind: HeuristicKind, task: &Task) -> Box<dyn Heuristic> {
    match kind {
        HeuristicKind::LmCount => Box::new(lmcount::LmCount::preferring(task)),
        other => make(other, task),
    }
}
