//! The two open lists of a search with preferred operators (LAMA style), shared by the eager
//! and the lazy greedy searches: every entry goes to the main list, entries reached by a
//! preferred operator also to the preferred list; pops alternate between the two, and the
//! preferred list gets [`BOOST`] pops in a row after each improvement of the best h.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::task::OpId;

/// Pops the preferred open list gets after each heuristic improvement.
pub const BOOST: u32 = 1000;

/// A min-queue, or two alternating min-queues when preferred operators are used.
pub struct DualQueue<T: Ord> {
    open: BinaryHeap<Reverse<T>>,
    preferred: BinaryHeap<Reverse<T>>,
    enabled: bool,
    boost: u32,
    preferred_turn: bool,
}

impl<T: Ord + Clone> DualQueue<T> {
    /// `enabled`: whether the preferred list is used at all.
    pub fn new(enabled: bool) -> Self {
        DualQueue {
            open: BinaryHeap::new(),
            preferred: BinaryHeap::new(),
            enabled,
            boost: 0,
            preferred_turn: false,
        }
    }

    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Adds an entry (to both lists when it was reached by a preferred operator).
    pub fn push(&mut self, entry: T, preferred: bool) {
        if self.enabled && preferred {
            self.preferred.push(Reverse(entry.clone()));
        }
        self.open.push(Reverse(entry));
    }

    /// The next entry: from the preferred list while boosted or on its turn (or when the main
    /// list is empty), else from the main list. Stale entries are the caller's to skip.
    pub fn pop(&mut self) -> Option<T> {
        let from_preferred = self.enabled
            && !self.preferred.is_empty()
            && (self.boost > 0 || self.preferred_turn || self.open.is_empty());
        self.preferred_turn = !self.preferred_turn;
        let entry = if from_preferred {
            self.boost = self.boost.saturating_sub(1);
            self.preferred.pop()
        } else {
            self.open.pop()
        };
        entry.map(|Reverse(e)| e)
    }

    /// The best h improved: favour the preferred list for a while.
    pub fn on_progress(&mut self) {
        if self.enabled {
            self.boost = BOOST;
        }
    }
}

/// Which operators the heuristic preferred in the state being expanded (stamped, so marking a
/// new state costs only its preferred operators).
pub struct PreferredMarks {
    marks: Vec<u64>,
    stamp: u64,
}

impl PreferredMarks {
    pub fn new(operators: usize) -> Self {
        PreferredMarks { marks: vec![0; operators], stamp: 0 }
    }

    /// Starts a new state: `ops` are its preferred operators.
    pub fn mark(&mut self, ops: &[OpId]) {
        self.stamp += 1;
        for &op in ops {
            self.marks[op as usize] = self.stamp;
        }
    }

    /// Whether `op` is preferred in the state last marked.
    pub fn is_preferred(&self, op: OpId) -> bool {
        self.stamp > 0 && self.marks[op as usize] == self.stamp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preferred_entries_alternate_and_are_boosted() {
        let mut q = DualQueue::new(true);
        for (e, p) in [(5, false), (1, false), (7, true), (9, true)] {
            q.push(e, p);
        }
        // Main list first (its turn), then preferred, alternating.
        assert_eq!(q.pop(), Some(1));
        assert_eq!(q.pop(), Some(7));
        q.on_progress();
        assert_eq!(q.pop(), Some(9), "boosted: the preferred list again");
        assert_eq!(q.pop(), Some(5), "preferred list empty: the main list");
        let mut off = DualQueue::new(false);
        off.push(3, true);
        off.push(2, false);
        assert_eq!((off.pop(), off.pop(), off.pop()), (Some(2), Some(3), None));
    }

    #[test]
    fn marks_are_per_state() {
        let mut m = PreferredMarks::new(4);
        assert!(!m.is_preferred(0));
        m.mark(&[1, 2]);
        assert!(m.is_preferred(1) && m.is_preferred(2) && !m.is_preferred(3));
        m.mark(&[3]);
        assert!(!m.is_preferred(1) && m.is_preferred(3));
    }
}
