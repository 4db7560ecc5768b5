//! Successor generation: the applicable operators of a packed state without scanning every
//! operator. Each operator is filed under one of its precondition facts (the one shared with
//! the fewest other operators); a state only looks at the operators filed under its true
//! facts, plus the operators without preconditions.

use crate::task::{FactId, OpId, Task};

/// Finds applicable operators; built once per task.
#[derive(Clone, Debug)]
pub struct SuccessorGenerator {
    always: Vec<OpId>,
    bucket_start: Vec<u32>,
    bucket_ops: Vec<OpId>,
    /// Preconditions of each operator without its key fact (CSR).
    rest_start: Vec<u32>,
    rest: Vec<FactId>,
}

impl SuccessorGenerator {
    pub fn new(task: &Task) -> Self {
        let n = task.num_facts();
        let mut occurrences = vec![0u32; n];
        for op in &task.operators {
            for &f in &op.pre {
                occurrences[f as usize] += 1;
            }
        }
        let mut always = Vec::new();
        let mut keyed: Vec<Vec<OpId>> = vec![Vec::new(); n];
        let mut rest_start = Vec::with_capacity(task.operators.len() + 1);
        let mut rest = Vec::new();
        rest_start.push(0);
        for (i, op) in task.operators.iter().enumerate() {
            let key = op.pre.iter().copied().min_by_key(|&f| (occurrences[f as usize], f));
            match key {
                None => always.push(i as OpId),
                Some(k) => keyed[k as usize].push(i as OpId),
            }
            rest.extend(op.pre.iter().copied().filter(|&f| Some(f) != key));
            rest_start.push(rest.len() as u32);
        }
        let mut bucket_start = Vec::with_capacity(n + 1);
        let mut bucket_ops = Vec::new();
        bucket_start.push(0);
        for b in keyed {
            bucket_ops.extend(b);
            bucket_start.push(bucket_ops.len() as u32);
        }
        SuccessorGenerator { always, bucket_start, bucket_ops, rest_start, rest }
    }

    /// Appends the operators applicable in `state` to `out` (cleared first).
    pub fn applicable(&self, state: &[u64], out: &mut Vec<OpId>) {
        out.clear();
        out.extend_from_slice(&self.always);
        let buckets = self.bucket_start.len() - 1;
        for (wi, &word) in state.iter().enumerate() {
            let mut w = word;
            while w != 0 {
                let f = wi * 64 + w.trailing_zeros() as usize;
                w &= w - 1;
                if f >= buckets {
                    break;
                }
                let (s, e) = (self.bucket_start[f] as usize, self.bucket_start[f + 1] as usize);
                for &op in &self.bucket_ops[s..e] {
                    let (rs, re) = (
                        self.rest_start[op as usize] as usize,
                        self.rest_start[op as usize + 1] as usize,
                    );
                    if super::holds(state, &self.rest[rs..re]) {
                        out.push(op);
                    }
                }
            }
        }
    }
}

#[inline]
fn set(words: &mut [u64], f: FactId, value: bool) {
    let (i, b) = (f as usize / 64, f % 64);
    if value {
        words[i] |= 1 << b;
    } else {
        words[i] &= !(1 << b);
    }
}

/// Writes the successor of `src` under `op` (assumed applicable) into `dst`, with
/// [`Task::apply`]'s semantics: conditions read in `src`, deletes first, then adds.
pub fn apply_into(task: &Task, op: OpId, src: &[u64], dst: &mut Vec<u64>) {
    dst.clear();
    dst.extend_from_slice(src);
    let o = &task.operators[op as usize];
    for &f in &o.del {
        set(dst, f, false);
    }
    for ce in &o.cond_effects {
        if super::holds(src, &ce.condition) {
            for &f in &ce.del {
                set(dst, f, false);
            }
        }
    }
    for &f in &o.add {
        set(dst, f, true);
    }
    for ce in &o.cond_effects {
        if super::holds(src, &ce.condition) {
            for &f in &ce.add {
                set(dst, f, true);
            }
        }
    }
}
