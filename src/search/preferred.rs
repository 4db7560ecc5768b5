//! The open lists of a greedy search (LAMA style), shared by the eager and the lazy greedy
//! searches: one main list per heuristic and, with preferred operators, one preferred list per
//! heuristic holding only the entries reached by a preferred operator. Pops alternate between
//! the lists as in Fast Downward's alternation open list: the non-empty list with the lowest
//! priority is popped and its priority goes up by one; each improvement of a best heuristic
//! value lowers the preferred lists' priorities by [`BOOST`].

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::task::OpId;

/// How far the preferred lists' priorities drop after each heuristic improvement (that many
/// pops in a row from them).
pub const BOOST: i64 = 1000;

struct List<T: Ord> {
    heap: BinaryHeap<Reverse<T>>,
    priority: i64,
    preferred: bool,
}

/// Alternating min-queues: per heuristic a main list, and a preferred list when preferred
/// operators are used.
pub struct Alternation<T: Ord> {
    /// Heuristic `i`'s main list at `i * stride`, its preferred list right after.
    lists: Vec<List<T>>,
    stride: usize,
    enabled: bool,
}

impl<T: Ord> Alternation<T> {
    /// `heuristics` ≥ 1 lists of entries; `preferred`: whether preferred lists are used.
    pub fn new(heuristics: usize, preferred: bool) -> Self {
        let stride = if preferred { 2 } else { 1 };
        let lists = (0..heuristics.max(1) * stride)
            .map(|i| List { heap: BinaryHeap::new(), priority: 0, preferred: i % stride == 1 })
            .collect();
        Alternation { lists, stride, enabled: preferred }
    }

    /// Whether preferred lists are used.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Adds an entry keyed for heuristic `h` (to its preferred list too when it was reached by
    /// a preferred operator).
    pub fn push(&mut self, h: usize, entry: T, preferred: bool)
    where
        T: Clone,
    {
        let i = h * self.stride;
        if self.enabled && preferred {
            self.lists[i + 1].heap.push(Reverse(entry.clone()));
        }
        self.lists[i].heap.push(Reverse(entry));
    }

    /// The next entry, from the non-empty list of lowest priority (ties: the first list).
    /// Stale entries (an entry sits in several lists) are the caller's to skip.
    pub fn pop(&mut self) -> Option<T> {
        let list =
            self.lists.iter_mut().filter(|l| !l.heap.is_empty()).min_by_key(|l| l.priority)?;
        list.priority += 1;
        list.heap.pop().map(|Reverse(e)| e)
    }

    /// A best heuristic value improved: favour the preferred lists for a while.
    pub fn on_progress(&mut self) {
        for l in self.lists.iter_mut().filter(|l| l.preferred) {
            l.priority -= BOOST;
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

    /// More preferred operators of the state last marked.
    pub fn also(&mut self, ops: &[OpId]) {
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
        let mut q = Alternation::new(1, true);
        for (e, p) in [(5, false), (1, false), (7, true), (9, true)] {
            q.push(0, e, p);
        }
        // Main list first (its turn), then preferred, alternating.
        assert_eq!(q.pop(), Some(1));
        assert_eq!(q.pop(), Some(7));
        q.on_progress();
        assert_eq!(q.pop(), Some(9), "boosted: the preferred list again");
        assert_eq!(q.pop(), Some(5), "preferred list empty: the main list");
        let mut off = Alternation::new(1, false);
        off.push(0, 3, true);
        off.push(0, 2, false);
        assert_eq!((off.pop(), off.pop(), off.pop()), (Some(2), Some(3), None));
    }

    #[test]
    fn two_heuristics_take_turns() {
        // Entries keyed (h0, h1) by the two heuristics; no preferred lists.
        let mut q = Alternation::new(2, false);
        for (a, b) in [(1, 9), (2, 1), (3, 5)] {
            q.push(0, (a, b), false);
            q.push(1, (b, a), false);
        }
        // List 0 gives its best by h0, then list 1 its best by h1, and so on.
        assert_eq!(q.pop(), Some((1, 9)));
        assert_eq!(q.pop(), Some((1, 2)));
        assert_eq!(q.pop(), Some((2, 1)));
        assert_eq!(q.pop(), Some((5, 3)));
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
