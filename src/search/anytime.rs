//! Anytime improvement, as LAMA does it: a first plan from the satisficing search, then
//! restarting weighted A* with weights 5, 3, 2 and 1, each pruning every node whose g reaches
//! the best cost so far, until the time limit. The weighted searches use h_FF with
//! cost-type plus-one (each operator costs one more inside the heuristic), so zero-cost
//! operators do not make plateaus. A restart that runs out of nodes under the bound proves
//! the best plan optimal (pruning is by g alone and closed nodes are reopened), which ends
//! the run early.

use std::time::Instant;

use crate::task::{OpId, Task};

use super::best_first::{BestFirst, Ordering};
use super::heuristic;
use super::{
    drive, make_engine, mutex, CancelToken, CostType, Counters, Engine, HeuristicKind, LimitKind,
    Limits, Outcome, Progress, SearchConfig, SearchResult, H2_BUDGET,
};

/// The weights of the restarts after the first plan.
pub const WEIGHTS: [u64; 4] = [5, 3, 2, 1];

/// One better plan found during an anytime run.
#[derive(Clone, Debug, PartialEq)]
pub struct Improvement {
    /// In the task's own operator ids.
    pub plan: Vec<OpId>,
    pub cost: u64,
    /// Which search found it: `first` or `wastar(w=5)`, ...
    pub by: String,
    /// Seconds since the run started.
    pub seconds: f64,
}

/// The end of an anytime run.
#[derive(Clone, Debug, PartialEq)]
pub struct AnytimeResult {
    /// The best plan's outcome (`Solved` with the cheapest plan), or how the first search
    /// ended when it found none.
    pub result: SearchResult,
    /// Every improvement, first plan included, in order.
    pub improvements: Vec<Improvement>,
    /// True when a restart proved the best plan optimal.
    pub proved_optimal: bool,
}

/// Runs the first search with `first`, then the weighted-A* restarts, within `limits`;
/// `on_improvement` sees each better plan as it is found.
pub fn anytime(
    task: &Task,
    first: &SearchConfig,
    limits: &Limits,
    cancel: &CancelToken,
    on_improvement: &mut dyn FnMut(&Improvement),
) -> AnytimeResult {
    anytime_bounded(task, first, limits, None, cancel, on_improvement)
}

/// The fewest heuristic evaluations a bounded improvement phase gets (tiny first searches
/// would leave the restarts almost nothing).
pub const MIN_IMPROVE_EVALUATIONS: u64 = 1000;

/// An engine that stops once it has evaluated `max` states (deterministic, unlike a time
/// limit).
struct Budgeted<'e> {
    inner: &'e mut dyn Engine,
    max: u64,
}

impl Engine for Budgeted<'_> {
    fn step(&mut self) -> Option<Outcome> {
        if self.inner.counters().evaluated >= self.max {
            return Some(Outcome::LimitReached(LimitKind::Nodes));
        }
        self.inner.step()
    }

    fn counters(&self) -> &Counters {
        self.inner.counters()
    }
}

/// [`anytime`] with, for `factor` K, a bounded improvement phase: the restarts together
/// evaluate at most K times as many states as the first search did (at least
/// [`MIN_IMPROVE_EVALUATIONS`]), within `limits` still. Counting evaluations, not time, keeps
/// the result the same from run to run.
pub fn anytime_bounded(
    task: &Task,
    first: &SearchConfig,
    limits: &Limits,
    factor: Option<u32>,
    cancel: &CancelToken,
    on_improvement: &mut dyn FnMut(&Improvement),
) -> AnytimeResult {
    let start = Instant::now();
    let budget = limits.time.map_or(H2_BUDGET, |t| H2_BUDGET.min(t / 4));
    let pruned = mutex::prune(task, budget);
    let stats0 = || Progress { elapsed: start.elapsed(), ..Progress::default() };
    if pruned.as_ref().is_some_and(|p| p.goal_unreachable) {
        let result = SearchResult { outcome: Outcome::ProvedUnsolvable, stats: stats0() };
        return AnytimeResult { result, improvements: Vec::new(), proved_optimal: false };
    }
    let t = pruned.as_ref().map_or(task, |p| &p.task);
    let original = |plan: &[OpId]| pruned.as_ref().map_or(plan.to_vec(), |p| p.map_plan(plan));
    let mut improvements = Vec::new();
    let mut engine = make_engine(t, first);
    let mut result = drive(engine.as_mut(), limits, cancel, &mut |_| {}, start);
    drop(engine);
    let Outcome::Solved { plan, cost } = &result.outcome else {
        return AnytimeResult { result, improvements, proved_optimal: false };
    };
    let mut best = (plan.clone(), *cost);
    let found = Improvement {
        plan: original(plan),
        cost: *cost,
        by: "first".into(),
        seconds: start.elapsed().as_secs_f64(),
    };
    on_improvement(&found);
    improvements.push(found);
    // Evaluations the restarts may still make (`None`: no bound).
    let mut left = factor.map(|k| {
        (result.stats.evaluated.saturating_mul(u64::from(k))).max(MIN_IMPROVE_EVALUATIONS)
    });
    let costed = CostType::PlusOne.adapt_task(t);
    let costed = costed.as_ref().unwrap_or(t);
    let mut proved_optimal = best.1 == 0;
    for w in WEIGHTS {
        if proved_optimal || cancel.is_cancelled() {
            break;
        }
        if limits.time.is_some_and(|l| start.elapsed() >= l) || left == Some(0) {
            break;
        }
        let h = heuristic::make(HeuristicKind::Ff, costed);
        let order = if w == 1 { Ordering::Astar } else { Ordering::Weighted(w) };
        let mut engine = BestFirst::new(t, h, order, false).with_bound(best.1);
        let r = match left {
            None => drive(&mut engine, limits, cancel, &mut |_| {}, start),
            Some(max) => {
                let mut budgeted = Budgeted { inner: &mut engine, max };
                let r = drive(&mut budgeted, limits, cancel, &mut |_| {}, start);
                left = Some(max.saturating_sub(r.stats.evaluated));
                if r.outcome == Outcome::LimitReached(LimitKind::Nodes) {
                    left = Some(0);
                }
                r
            }
        };
        result.stats = r.stats.clone();
        match r.outcome {
            Outcome::Solved { plan, cost } if cost < best.1 => {
                let found = Improvement {
                    plan: original(&plan),
                    cost,
                    by: format!("wastar(ff plus-one, w={w})"),
                    seconds: start.elapsed().as_secs_f64(),
                };
                on_improvement(&found);
                improvements.push(found);
                best = (plan, cost);
            }
            Outcome::ProvedUnsolvable => proved_optimal = true,
            _ => {}
        }
    }
    result.outcome = Outcome::Solved { plan: original(&best.0), cost: best.1 };
    AnytimeResult { result, improvements, proved_optimal }
}
