//! A priority queue for Dijkstra-style relaxed explorations: buckets while keys stay small
//! (unit and small costs), a binary heap once a large key shows up (sticky afterwards), as
//! Fast Downward's adaptive queue.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

const MAX_BUCKETS: u64 = 1 << 16;

/// Min-queue of `(key, item)`.
#[derive(Clone, Debug, Default)]
pub struct AdaptiveQueue {
    buckets: Vec<Vec<u32>>,
    /// No bucket below `current` is non-empty.
    current: usize,
    /// One past the highest bucket that may be non-empty.
    top: usize,
    len: usize,
    heap: BinaryHeap<Reverse<(u64, u32)>>,
    heap_mode: bool,
}

impl AdaptiveQueue {
    pub fn new() -> Self {
        AdaptiveQueue::default()
    }

    /// Empties the queue (keeps heap mode once entered).
    pub fn clear(&mut self) {
        for b in &mut self.buckets[self.current.min(self.top)..self.top] {
            b.clear();
        }
        self.current = 0;
        self.top = 0;
        self.len = 0;
        self.heap.clear();
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0 && self.heap.is_empty()
    }

    #[inline]
    pub fn push(&mut self, key: u64, item: u32) {
        if !self.heap_mode {
            if key < MAX_BUCKETS {
                let k = key as usize;
                if k >= self.buckets.len() {
                    self.buckets.resize_with(k + 1, Vec::new);
                }
                self.buckets[k].push(item);
                self.current = self.current.min(k);
                self.top = self.top.max(k + 1);
                self.len += 1;
                return;
            }
            self.switch_to_heap();
        }
        self.heap.push(Reverse((key, item)));
    }

    fn switch_to_heap(&mut self) {
        for k in self.current..self.top {
            for item in self.buckets[k].drain(..) {
                self.heap.push(Reverse((k as u64, item)));
            }
        }
        self.heap_mode = true;
        self.current = 0;
        self.top = 0;
        self.len = 0;
    }

    #[inline]
    pub fn pop(&mut self) -> Option<(u64, u32)> {
        if self.heap_mode {
            return self.heap.pop().map(|Reverse(x)| x);
        }
        if self.len == 0 {
            return None;
        }
        loop {
            if let Some(item) = self.buckets[self.current].pop() {
                self.len -= 1;
                return Some((self.current as u64, item));
            }
            self.current += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_key_order_across_modes() {
        for big in [false, true] {
            let mut q = AdaptiveQueue::new();
            let keys = [5u64, 3, 9, 3, 0, 7];
            for (i, &k) in keys.iter().enumerate() {
                q.push(k, i as u32);
            }
            if big {
                q.push(1 << 40, 99);
            }
            let mut out = Vec::new();
            while let Some((k, _)) = q.pop() {
                out.push(k);
            }
            let mut expected = keys.to_vec();
            if big {
                expected.push(1 << 40);
            }
            expected.sort();
            assert_eq!(out, expected);
            q.clear();
            assert!(q.is_empty());
        }
    }
}
