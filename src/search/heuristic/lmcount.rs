//! Landmark counting (LAMA's h_LM, inadmissible): the cost of the landmarks still to reach.
//!
//! Along a path, a landmark is *accepted* once it has been true in some state of the path
//! (the initial state accepts those true in it). In a state, h is the summed cost of the
//! landmarks still *needed*: not accepted; or accepted but false now and either a goal or
//! greedy-necessarily ordered before a landmark not accepted; or reasonably ordered after a
//! landmark not accepted (reached too early, so it will be reached again). This is Fast
//! Downward's landmark progression. The accepted set is kept per search state id, so the value
//! depends on the path the search reached the state by; a state evaluated without its path
//! counts only the landmarks true in it as accepted.

use std::time::Duration;

use crate::task::{FactId, OpId, State, Task};

use super::landmarks::LandmarkGraph;
use super::Heuristic;

/// Most time spent finding landmarks.
pub const LANDMARK_BUDGET: Duration = Duration::from_secs(2);

const NONE: u32 = u32::MAX;

/// The landmark-count heuristic.
pub struct LmCount {
    graph: LandmarkGraph,
    /// Words of one accepted set.
    words: usize,
    /// Accepted sets, one after another.
    arena: Vec<u64>,
    /// Per state id, its set's index in `arena` (in sets), or `NONE`.
    slot: Vec<u32>,
    scratch: Vec<u64>,
    /// Per landmark, the operators that can make it true: (operator, its precondition plus the
    /// condition of the effect that adds a fact of the landmark).
    achievers: Vec<Vec<(OpId, Vec<FactId>)>>,
    /// Preferred operators of the state last evaluated (when `preferring`).
    preferred: Vec<OpId>,
    preferring: bool,
}

#[inline]
fn get(set: &[u64], i: usize) -> bool {
    set[i / 64] >> (i % 64) & 1 == 1
}

impl LmCount {
    pub fn new(task: &Task) -> Self {
        LmCount::with_graph(LandmarkGraph::new(task, LANDMARK_BUDGET))
    }

    /// The heuristic over landmarks found already (no preferred operators).
    pub fn with_graph(graph: LandmarkGraph) -> Self {
        let words = graph.len().div_ceil(64).max(1);
        LmCount {
            graph,
            words,
            arena: Vec::new(),
            slot: Vec::new(),
            scratch: vec![0; words],
            achievers: Vec::new(),
            preferred: Vec::new(),
            preferring: false,
        }
    }

    /// Landmark counting with preferred operators (LAMA's): in each state, the applicable
    /// operators that reach a single-fact landmark not yet accepted whose ordered predecessors
    /// all are (once every landmark is accepted: a goal that is false now). A disjunctive
    /// landmark's achievers are not preferred, not even where no single-fact landmark has
    /// one (Fast Downward's fallback): in childsnack the disjunctions `(at tray1 table) |
    /// (at tray2 table)` made every move of an empty tray preferred, and boosted by each, the
    /// search filled with empty trays carried between the tables.
    pub fn preferring(task: &Task) -> Self {
        let mut h = LmCount::new(task);
        let mut of_fact: Vec<Vec<u32>> = vec![Vec::new(); task.facts.len()];
        for (i, lm) in h.graph.landmarks.iter().enumerate() {
            for &f in &lm.facts {
                of_fact[f as usize].push(i as u32);
            }
        }
        let mut achievers: Vec<Vec<(OpId, Vec<FactId>)>> = vec![Vec::new(); h.graph.len()];
        for (o, op) in task.operators.iter().enumerate() {
            let mut lms: Vec<u32> =
                op.add.iter().flat_map(|&f| of_fact[f as usize].clone()).collect();
            lms.sort_unstable();
            lms.dedup();
            for &l in &lms {
                achievers[l as usize].push((o as OpId, op.pre.clone()));
            }
            for ce in &op.cond_effects {
                let mut pre: Vec<FactId> = op.pre.iter().chain(&ce.condition).copied().collect();
                pre.sort_unstable();
                pre.dedup();
                for &f in &ce.add {
                    for &l in &of_fact[f as usize] {
                        if !lms.contains(&l) {
                            achievers[l as usize].push((o as OpId, pre.clone()));
                        }
                    }
                }
            }
        }
        h.achievers = achievers;
        h.preferring = true;
        h
    }

    pub fn graph(&self) -> &LandmarkGraph {
        &self.graph
    }

    fn true_in(&self, i: usize, state: &State) -> bool {
        self.graph.landmarks[i].facts.iter().any(|&f| state.get(f))
    }

    /// Fills `scratch` with the landmarks accepted in `state` reached from a state whose
    /// accepted set is `from` (`None`: no history).
    fn progress(&mut self, from: Option<usize>, state: &State) {
        let mut next = std::mem::take(&mut self.scratch);
        match from {
            Some(p) => next.copy_from_slice(&self.arena[p * self.words..(p + 1) * self.words]),
            None => next.fill(0),
        }
        for i in 0..self.graph.len() {
            if !get(&next, i) && self.true_in(i, state) {
                next[i / 64] |= 1 << (i % 64);
            }
        }
        self.scratch = next;
    }

    /// The preferred operators of `state` with `scratch` as its accepted set.
    fn prefer(&mut self, state: &State) {
        let (graph, acc) = (&self.graph, &self.scratch);
        let all = (0..graph.len()).all(|i| get(acc, i));
        let interesting = |i: usize| {
            if all {
                graph.landmarks[i].is_goal
                    && !graph.landmarks[i].facts.iter().any(|&f| state.get(f))
            } else {
                !get(acc, i)
                    && graph.gn_parents[i].iter().all(|&p| get(acc, p as usize))
                    && graph.reasonable_parents[i].iter().all(|&p| get(acc, p as usize))
            }
        };
        let mut simple = std::mem::take(&mut self.preferred);
        simple.clear();
        for (i, lm) in graph.landmarks.iter().enumerate() {
            if !interesting(i) || lm.facts.len() != 1 {
                continue;
            }
            for (op, pre) in &self.achievers[i] {
                if pre.iter().all(|&f| state.get(f)) {
                    simple.push(*op);
                }
            }
        }
        simple.sort_unstable();
        simple.dedup();
        self.preferred = simple;
    }

    /// h of `state` with `scratch` as its accepted set.
    fn value(&self, state: &State) -> u64 {
        let acc = &self.scratch;
        let mut h: u64 = 0;
        for (i, lm) in self.graph.landmarks.iter().enumerate() {
            let counted = !get(acc, i)
                || self.graph.reasonable_parents[i].iter().any(|&p| !get(acc, p as usize))
                || (!self.true_in(i, state)
                    && (lm.is_goal
                        || self.graph.gn_children[i].iter().any(|&c| !get(acc, c as usize))));
            if counted && lm.cost != u64::MAX {
                h = h.saturating_add(lm.cost);
            }
        }
        h
    }
}

impl Heuristic for LmCount {
    fn evaluate(&mut self, state: &State) -> Option<u64> {
        self.progress(None, state);
        if self.preferring {
            self.prefer(state);
        }
        Some(self.value(state))
    }

    fn evaluate_reached(&mut self, parent: Option<u32>, id: u32, state: &State) -> Option<u64> {
        let from = parent
            .and_then(|p| self.slot.get(p as usize).copied())
            .filter(|&s| s != NONE)
            .map(|s| s as usize);
        self.progress(from, state);
        if self.preferring {
            self.prefer(state);
        }
        let h = self.value(state);
        let id = id as usize;
        if self.slot.len() <= id {
            self.slot.resize(id + 1, NONE);
        }
        if self.slot[id] == NONE {
            self.slot[id] = (self.arena.len() / self.words) as u32;
            self.arena.extend_from_slice(&self.scratch);
        } else {
            let s = self.slot[id] as usize * self.words;
            self.arena[s..s + self.words].copy_from_slice(&self.scratch);
        }
        Some(h)
    }

    fn preferred_operators(&self) -> &[OpId] {
        &self.preferred
    }

    fn is_admissible(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::Operator;

    fn op(name: &str, pre: &[u32], add: &[u32], del: &[u32]) -> Operator {
        Operator {
            name: name.into(),
            schema: 0,
            args: Vec::new(),
            pre: pre.to_vec(),
            add: add.to_vec(),
            del: del.to_vec(),
            cond_effects: Vec::new(),
            cost: 1,
            internal: false,
        }
    }

    /// Pick up a at the start, carry it to b, drop it (at-b and holding are landmarks), with
    /// `extra` operators after these three.
    fn delivery(extra: Vec<Operator>) -> Task {
        let facts = ["(at-start)", "(holding)", "(at-b)", "(delivered)", "(free)"];
        let mut operators = vec![
            op("(pick)", &[0, 4], &[1], &[4]),
            op("(go)", &[0], &[2], &[0]),
            op("(drop)", &[1, 2], &[3, 4], &[1]),
        ];
        operators.extend(extra);
        Task {
            facts: facts.iter().map(|s| s.to_string()).collect(),
            operators,
            init: vec![0, 4],
            goal: vec![3],
            general_cost: false,
            ..Task::default()
        }
    }

    #[test]
    fn accepted_landmarks_progress_along_the_path() {
        let task = delivery(Vec::new());
        let mut h = LmCount::new(&task);
        let names: Vec<Vec<u32>> = h.graph().landmarks.iter().map(|l| l.facts.clone()).collect();
        assert!(names.contains(&vec![1]) && names.contains(&vec![2]), "{names:?}");
        let s0 = task.initial_state();
        let h0 = h.evaluate_reached(None, 0, &s0).unwrap();
        // Not accepted: delivered, holding, at-b (at-start and free are true initially).
        assert_eq!(h0, 3);
        let s1 = task.apply(0, &s0);
        assert_eq!(h.evaluate_reached(Some(0), 1, &s1), Some(2), "holding accepted");
        let s2 = task.apply(1, &s1);
        assert_eq!(h.evaluate_reached(Some(1), 2, &s2), Some(1), "at-b accepted");
        let s3 = task.apply(2, &s2);
        // Holding is false again but only ordered before delivered, which is now accepted.
        assert_eq!(h.evaluate_reached(Some(2), 3, &s3), Some(0));
        // Without the path, the landmarks true in s2 are all that count as accepted.
        // (delivered and free; at-start has no achiever, so it costs nothing).
        assert_eq!(h.evaluate(&s2), Some(1 + 1), "delivered and free");
    }

    #[test]
    fn preferred_operators_reach_the_next_landmarks() {
        // Two landmarks on the way: at-b (by go) and holding (by pick); drop needs both.
        let task = delivery(vec![op("(wait)", &[0], &[0], &[])]);
        let mut plain = LmCount::new(&task);
        let s0 = task.initial_state();
        plain.evaluate_reached(None, 0, &s0);
        assert!(plain.preferred_operators().is_empty(), "only the preferring variant prefers");
        let mut h = LmCount::preferring(&task);
        h.evaluate_reached(None, 0, &s0);
        // Pick reaches holding; go reaches at-b, but at-b is reasonably after holding (pick
        // needs at-start, which never holds with at-b); wait reaches nothing.
        assert!(h.graph().reasonable_parents[2].contains(&1), "{:?}", h.graph());
        assert_eq!(h.preferred_operators(), &[0]);
        let s1 = task.apply(0, &s0);
        h.evaluate_reached(Some(0), 1, &s1);
        assert_eq!(h.preferred_operators(), &[1], "holding is accepted: go is left");
        let s2 = task.apply(1, &s1);
        h.evaluate_reached(Some(1), 2, &s2);
        assert_eq!(h.preferred_operators(), &[2], "then drop, for the goal");
    }
}
