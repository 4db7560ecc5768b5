//! Anytime improvement, as LAMA-2011 does it: a first plan from the satisficing search, then
//! restarts that each prune every successor whose g reaches the best cost so far: lazy greedy
//! best-first search, then lazy weighted A* with weights 5, 3, 2 and 1 (Fast Downward's
//! `lazy_greedy` and `lazy_wastar`), over h_FF and the first search's second heuristic
//! (landmark counting in the default) alternated, with the first search's preferred operators,
//! the heuristics under cost-type plus-one (each operator costs one more inside them, so
//! zero-cost operators do not make plateaus) and g under the real costs. A weighted restart
//! that runs out of entries under the bound proves the best plan optimal (pruning is by g
//! alone and states reached more cheaply are reopened), which ends the run early.

use std::time::Instant;

use crate::task::{OpId, Task};

use super::heuristic::{self, Heuristic};
use super::lazy::LazyGbfs;
use super::{
    drive, make_engine, mutex, CancelToken, CostType, Counters, Engine, HeuristicKind, LimitKind,
    Limits, Outcome, Progress, SearchConfig, SearchResult, H2_BUDGET,
};

/// The weights of the lazy weighted-A* restarts, after the lazy greedy one.
pub const WEIGHTS: [u64; 4] = [5, 3, 2, 1];

/// The restarts in order: `None` for lazy greedy search, `Some(W)` for lazy weighted A*.
const RESTARTS: [Option<u64>; 5] =
    [None, Some(WEIGHTS[0]), Some(WEIGHTS[1]), Some(WEIGHTS[2]), Some(WEIGHTS[3])];

/// One better plan found during an anytime run.
#[derive(Clone, Debug, PartialEq)]
pub struct Improvement {
    /// In the task's own operator ids.
    pub plan: Vec<OpId>,
    pub cost: u64,
    /// Which search found it: `first`, `lazy-gbfs(plus-one)`, `lazy-wastar(plus-one, w=5)`, ...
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

/// Runs the first search with `first`, then the restarts, within `limits`;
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
    // h_FF and the first search's second heuristic, preferring as the first search did; built
    // once for all restarts.
    let pref = first.preferred_operators;
    let all = pref && first.preferred_from_all;
    let mut hs: Option<Vec<Box<dyn Heuristic>>> = None;
    let mut proved_optimal = best.1 == 0;
    for w in RESTARTS {
        if proved_optimal || cancel.is_cancelled() {
            break;
        }
        if limits.time.is_some_and(|l| start.elapsed() >= l) || left == Some(0) {
            break;
        }
        let hs_now = hs.take().unwrap_or_else(|| {
            let make = |k| {
                if all {
                    heuristic::make_preferring(k, costed)
                } else {
                    heuristic::make(k, costed)
                }
            };
            let mut v = vec![make(HeuristicKind::Ff)];
            v.extend(first.alternate.map(make));
            v
        });
        let mut engine = LazyGbfs::new(t, hs_now, pref, all).with_bound(best.1);
        if let Some(w) = w {
            engine = engine.weighted(w);
        }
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
        hs = Some(engine.into_heuristics());
        result.stats = r.stats.clone();
        match r.outcome {
            Outcome::Solved { plan, cost } if cost < best.1 => {
                let by = match w {
                    None => "lazy-gbfs(plus-one)".to_string(),
                    Some(w) => format!("lazy-wastar(plus-one, w={w})"),
                };
                let found = Improvement {
                    plan: original(&plan),
                    cost,
                    by,
                    seconds: start.elapsed().as_secs_f64(),
                };
                on_improvement(&found);
                improvements.push(found);
                best = (plan, cost);
            }
            // Only a search that reopens proves that no cheaper plan exists.
            Outcome::ProvedUnsolvable if w.is_some() => proved_optimal = true,
            _ => {}
        }
    }
    result.outcome = Outcome::Solved { plan: original(&best.0), cost: best.1 };
    AnytimeResult { result, improvements, proved_optimal }
}
