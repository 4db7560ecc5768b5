//! Heuristic search over the grounded [`Task`]: one driver loop ([`search`]) runs an engine
//! step by step, checking the time and node limits, cancellation, and reporting progress.
//!
//! Engines (one file each): eager best-first ([`best_first`]: A*, weighted A*, GBFS), lazy
//! GBFS ([`lazy`]), breadth-first ([`bfs`]), IDA* ([`idastar`]) and enforced hill-climbing
//! ([`ehc`]). Heuristics live in [`heuristic`]. States are interned in a [`registry`]; the
//! applicable operators come from a [`successor`] generator.

pub mod anytime;
pub mod best_first;
pub mod bfs;
pub mod ehc;
pub mod heuristic;
pub mod idastar;
pub mod lazy;
pub mod mutex;
pub mod preferred;
pub mod registry;
pub mod successor;

use std::str::FromStr;
use std::time::{Duration, Instant};

use serde::Serialize;

pub use crate::cancel::CancelToken;
use crate::task::{FactId, OpId, Task};

/// Most wall time spent on h² operator pruning before a search.
pub const H2_BUDGET: Duration = Duration::from_secs(1);

/// How often (at most) the progress callback is called during a search.
pub const PROGRESS_INTERVAL: Duration = Duration::from_millis(50);

/// A search algorithm. Its name (`astar`, `lazy-gbfs`, ...) is the CLI's, serde's and
/// `Display`'s.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    strum::Display,
    strum::IntoStaticStr,
    strum::VariantArray,
)]
#[serde(rename_all = "lowercase")]
#[strum(serialize_all = "lowercase")]
pub enum Algorithm {
    /// A*: order by g + h, ties on lower h; reopens closed nodes.
    Astar,
    /// Weighted A*: order by g + W·h, ties on lower h; reopens closed nodes.
    WAstar,
    /// Eager greedy best-first search: order by h.
    Gbfs,
    /// Lazy greedy best-first search (deferred evaluation).
    #[serde(rename = "lazy-gbfs")]
    #[strum(serialize = "lazy-gbfs")]
    LazyGbfs,
    /// Breadth-first search (blind; optimal for unit costs).
    Bfs,
    /// Iterative-deepening A*.
    IdaStar,
    /// Enforced hill-climbing with helpful actions.
    Ehc,
}

impl Algorithm {
    /// Every algorithm, in CLI order.
    pub const ALL: &'static [Algorithm] = <Algorithm as strum::VariantArray>::VARIANTS;

    /// The CLI name (`astar`, `lazy-gbfs`, ...).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// True for methods that explore the whole (non-dead-end) reachable space before giving
    /// up, so that an empty frontier proves unsolvability.
    pub fn is_complete(self) -> bool {
        !matches!(self, Algorithm::Ehc)
    }
}

/// A name that is not a known algorithm or heuristic.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseConfigError {
    #[error("unknown search algorithm `{value}` (expected one of: {expected})")]
    UnknownAlgorithm { value: String, expected: String },
    #[error("unknown heuristic `{value}` (expected one of: {expected})")]
    UnknownHeuristic { value: String, expected: String },
    #[error("unknown cost type `{value}` (expected one of: {expected})")]
    UnknownCostType { value: String, expected: String },
}

/// The variant of `T` named `s` (its CLI name), or the error `unknown` makes of the value and
/// every name joined as the messages list them (`astar|wastar|...`).
fn by_name<T>(
    s: &str,
    unknown: fn(String, String) -> ParseConfigError,
) -> Result<T, ParseConfigError>
where
    T: strum::VariantArray + Copy + Into<&'static str>,
{
    T::VARIANTS.iter().copied().find(|v| Into::<&str>::into(*v) == s).ok_or_else(|| {
        let expected: Vec<&str> = T::VARIANTS.iter().map(|&v| v.into()).collect();
        unknown(s.to_string(), expected.join("|"))
    })
}

impl FromStr for Algorithm {
    type Err = ParseConfigError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        by_name(s, |value, expected| ParseConfigError::UnknownAlgorithm { value, expected })
    }
}

/// A heuristic function. Its name (`blind`, `lmcut`, ...) is the CLI's, serde's and
/// `Display`'s.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    strum::Display,
    strum::IntoStaticStr,
    strum::VariantArray,
)]
#[serde(rename_all = "lowercase")]
#[strum(serialize_all = "lowercase")]
pub enum HeuristicKind {
    /// 0 in goal states, the cheapest operator cost elsewhere (admissible).
    Blind,
    /// Number of unsatisfied goal facts (not admissible).
    GoalCount,
    /// h_max (admissible).
    HMax,
    /// h_add (not admissible).
    HAdd,
    /// h_FF: cost of a relaxed plan from h_add best supporters, with preferred operators.
    Ff,
    /// LM-cut (admissible, also with conditional effects).
    LmCut,
    /// Landmark counting (not admissible): the cost of the RHW landmarks not yet accepted
    /// along the path, or accepted but needed again; path-dependent.
    LmCount,
}

impl HeuristicKind {
    /// Every heuristic, in CLI order.
    pub const ALL: &'static [HeuristicKind] = <HeuristicKind as strum::VariantArray>::VARIANTS;

    /// The CLI name (`blind`, `lmcut`, ...).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// True when the heuristic never overestimates the optimal cost.
    pub fn is_admissible(self) -> bool {
        matches!(self, HeuristicKind::Blind | HeuristicKind::HMax | HeuristicKind::LmCut)
    }
}

impl FromStr for HeuristicKind {
    type Err = ParseConfigError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        by_name(s, |value, expected| ParseConfigError::UnknownHeuristic { value, expected })
    }
}

/// Which operator costs the heuristics see (Fast Downward's `cost_type`); the search and the
/// plan's cost always use the real costs.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    strum::Display,
    strum::IntoStaticStr,
    strum::VariantArray,
)]
#[serde(rename_all = "lowercase")]
#[strum(serialize_all = "lowercase")]
pub enum CostType {
    /// The operators' own costs.
    Normal,
    /// Every operator costs 1 (plan length).
    One,
    /// Every operator costs one more than its own cost, so zero-cost operators do not make
    /// plateaus while costs still count.
    PlusOne,
}

impl CostType {
    /// Every cost type, in CLI order.
    pub const ALL: &'static [CostType] = <CostType as strum::VariantArray>::VARIANTS;

    /// The CLI name (`normal`, `one`, `plusone`).
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// The cost the heuristics see for an operator of cost `cost`.
    pub fn adapt(self, cost: u64) -> u64 {
        match self {
            CostType::Normal => cost,
            CostType::One => 1,
            CostType::PlusOne => cost.saturating_add(1),
        }
    }

    /// `task` with its operator costs adapted; `None` for [`CostType::Normal`] (use `task`).
    pub fn adapt_task(self, task: &Task) -> Option<Task> {
        if self == CostType::Normal {
            return None;
        }
        let mut t = task.clone();
        for o in &mut t.operators {
            o.cost = self.adapt(o.cost);
        }
        Some(t)
    }
}

impl FromStr for CostType {
    type Err = ParseConfigError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        by_name(s, |value, expected| ParseConfigError::UnknownCostType { value, expected })
    }
}

/// What to run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct SearchConfig {
    pub algorithm: Algorithm,
    pub heuristic: HeuristicKind,
    /// The weight W of weighted A* (values below 1 count as 1); ignored by other engines.
    pub weight: u32,
    /// Use the heuristic's preferred operators (GBFS, lazy GBFS: alternation with a boosted
    /// preferred open list; EHC: helpful actions first).
    pub preferred_operators: bool,
    /// The operator costs the heuristics see; A*, IDA* and breadth-first search (and weighted
    /// A* with W ≤ 1) always use the real costs, which their optimality needs (see
    /// [`SearchConfig::heuristic_costs`]).
    pub cost_type: CostType,
    /// A second heuristic for the greedy searches (GBFS, lazy GBFS), with its own open lists
    /// alternated with the first heuristic's (LAMA: h_FF with landmark counting). Preferred
    /// operators come from the first heuristic, and from this one too with
    /// `preferred_from_all`.
    pub alternate: Option<HeuristicKind>,
    /// Lazy GBFS: an operator is preferred when any heuristic prefers it (LAMA-2011 as
    /// published: landmark counting prefers the operators reaching its next single-fact
    /// landmarks; the default); else only the first heuristic's count (Fast Downward's
    /// `lama-first`, whose landmark sum has `pref=false`).
    pub preferred_from_all: bool,
    /// The greedy searches (GBFS, lazy GBFS): after the first plan, anytime weighted-A* restarts
    /// ([`anytime::anytime_bounded`]) that together evaluate at most `improve` times as many
    /// states as the first search did (within the limits); 0: the first plan is the result.
    pub improve: u32,
}

impl Default for SearchConfig {
    /// Satisficing, LAMA-2011's first iteration: lazy GBFS with h_FF and landmark counting
    /// alternated, preferred operators from both (landmark counting's of single-fact
    /// landmarks; a preferred list per heuristic), boosted, the heuristics under cost-type
    /// one; then a bounded improvement phase (the lazy restarts of [`anytime`] with 4 times
    /// the first search's evaluations).
    fn default() -> Self {
        SearchConfig {
            algorithm: Algorithm::LazyGbfs,
            heuristic: HeuristicKind::Ff,
            weight: 5,
            preferred_operators: true,
            cost_type: CostType::One,
            alternate: Some(HeuristicKind::LmCount),
            preferred_from_all: true,
            improve: 4,
        }
    }
}

impl SearchConfig {
    /// Cost-optimal: A* with LM-cut.
    pub fn optimal() -> Self {
        SearchConfig {
            algorithm: Algorithm::Astar,
            heuristic: HeuristicKind::LmCut,
            weight: 1,
            preferred_operators: false,
            cost_type: CostType::Normal,
            alternate: None,
            preferred_from_all: false,
            improve: 0,
        }
    }

    /// True when a returned plan is guaranteed cost-optimal: A* or IDA* (or weighted A* with
    /// W ≤ 1) with an admissible heuristic.
    pub fn is_optimal(&self) -> bool {
        let engine_ok = match self.algorithm {
            Algorithm::Astar | Algorithm::IdaStar => true,
            Algorithm::WAstar => self.weight <= 1,
            _ => false,
        };
        engine_ok && self.heuristic.is_admissible()
    }

    /// The cost type the heuristics actually use: [`CostType::Normal`] for the optimal
    /// engines, `cost_type` for the others.
    pub fn heuristic_costs(&self) -> CostType {
        match self.algorithm {
            Algorithm::Astar | Algorithm::IdaStar | Algorithm::Bfs => CostType::Normal,
            Algorithm::WAstar if self.weight <= 1 => CostType::Normal,
            _ => self.cost_type,
        }
    }
}

/// Resource limits of one search; `None` means unlimited.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Limits {
    /// Wall-clock limit on the search (heuristic set-up included).
    pub time: Option<Duration>,
    /// Limit on expanded nodes.
    pub nodes: Option<u64>,
}

/// Search statistics, reported live and at the end.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Progress {
    pub expanded: u64,
    pub generated: u64,
    /// Heuristic evaluations.
    pub evaluated: u64,
    /// Lowest heuristic value seen so far.
    pub best_h: Option<u64>,
    /// Current f bound (A*: highest f expanded; IDA*: the iteration's bound).
    pub f_layer: Option<u64>,
    pub elapsed: Duration,
}

/// Which limit stopped a search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum LimitKind {
    Time,
    Nodes,
    Cancelled,
}

/// How a search ended.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub enum Outcome {
    /// A plan (operator ids, internal operators included) and its cost.
    Solved {
        plan: Vec<OpId>,
        cost: u64,
    },
    /// A complete method exhausted the reachable, non-dead-end space.
    ProvedUnsolvable,
    /// An incomplete method gave up.
    Exhausted,
    LimitReached(LimitKind),
}

/// The outcome and the final statistics.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct SearchResult {
    pub outcome: Outcome,
    pub stats: Progress,
}

/// Counters every engine keeps; the driver turns them into [`Progress`].
#[derive(Clone, Debug, Default)]
pub struct Counters {
    pub expanded: u64,
    pub generated: u64,
    pub evaluated: u64,
    pub best_h: Option<u64>,
    pub f_layer: Option<u64>,
}

impl Counters {
    /// Records a heuristic value; true when it is a new best.
    pub fn note_h(&mut self, h: u64) -> bool {
        if self.best_h.is_none_or(|b| h < b) {
            self.best_h = Some(h);
            true
        } else {
            false
        }
    }

    fn progress(&self, elapsed: Duration) -> Progress {
        Progress {
            expanded: self.expanded,
            generated: self.generated,
            evaluated: self.evaluated,
            best_h: self.best_h,
            f_layer: self.f_layer,
            elapsed,
        }
    }
}

/// A search engine run by [`search`]'s driver loop.
pub trait Engine {
    /// One unit of work (usually one expansion); `Some` when the search is over.
    fn step(&mut self) -> Option<Outcome>;
    fn counters(&self) -> &Counters;
}

/// Builds the engine for `config` (heuristic construction included).
pub fn make_engine<'a>(task: &'a Task, config: &SearchConfig) -> Box<dyn Engine + 'a> {
    let costed = config.heuristic_costs().adapt_task(task);
    let h_task = costed.as_ref().unwrap_or(task);
    let h = heuristic::make(config.heuristic, h_task);
    let pref = config.preferred_operators;
    match config.algorithm {
        Algorithm::Astar => {
            Box::new(best_first::BestFirst::new(task, h, best_first::Ordering::Astar, false))
        }
        Algorithm::WAstar => Box::new(best_first::BestFirst::new(
            task,
            h,
            best_first::Ordering::Weighted(u64::from(config.weight.max(1))),
            false,
        )),
        Algorithm::Gbfs => {
            Box::new(best_first::BestFirst::new(task, h, best_first::Ordering::Greedy, pref))
        }
        Algorithm::LazyGbfs => {
            let all = pref && config.preferred_from_all;
            let h = if all { heuristic::make_preferring(config.heuristic, h_task) } else { h };
            let mut hs = vec![h];
            if let Some(kind) = config.alternate {
                hs.push(if all {
                    heuristic::make_preferring(kind, h_task)
                } else {
                    heuristic::make(kind, h_task)
                });
            }
            Box::new(lazy::LazyGbfs::new(task, hs, pref, all))
        }
        Algorithm::Bfs => Box::new(bfs::BreadthFirst::new(task)),
        Algorithm::IdaStar => Box::new(idastar::IdaStar::new(task, h)),
        Algorithm::Ehc => Box::new(ehc::Ehc::new(task, h, pref)),
    }
}

/// Runs one search to its end or to a limit. `progress` is called at most every
/// [`PROGRESS_INTERVAL`] and once at the end with the final statistics.
///
/// The task is first pruned with h² mutexes ([`mutex::prune`]: operators that can never be
/// applied are dropped, within [`H2_BUDGET`]); plans are reported in the original
/// operator ids.
pub fn search(
    task: &Task,
    config: &SearchConfig,
    limits: &Limits,
    cancel: &CancelToken,
    progress: &mut dyn FnMut(&Progress),
) -> SearchResult {
    if config.improve > 0 && matches!(config.algorithm, Algorithm::Gbfs | Algorithm::LazyGbfs) {
        let first = SearchConfig { improve: 0, ..config.clone() };
        let factor = Some(config.improve);
        let r = anytime::anytime_bounded(task, &first, limits, factor, cancel, &mut |_| {});
        progress(&r.result.stats);
        return r.result;
    }
    let start = Instant::now();
    let budget = limits.time.map_or(H2_BUDGET, |t| H2_BUDGET.min(t / 4));
    let pruned = mutex::prune(task, budget);
    if pruned.as_ref().is_some_and(|p| p.goal_unreachable) {
        let stats = Progress { elapsed: start.elapsed(), ..Progress::default() };
        progress(&stats);
        return SearchResult { outcome: Outcome::ProvedUnsolvable, stats };
    }
    let mut result = search_task(
        pruned.as_ref().map_or(task, |p| &p.task),
        config,
        limits,
        cancel,
        progress,
        start,
    );
    if let (Some(p), Outcome::Solved { plan, .. }) = (&pruned, &mut result.outcome) {
        *plan = p.map_plan(plan);
    }
    result
}

/// [`search`] without pruning; `start` is when the limits started counting.
pub fn search_task(
    task: &Task,
    config: &SearchConfig,
    limits: &Limits,
    cancel: &CancelToken,
    progress: &mut dyn FnMut(&Progress),
    start: Instant,
) -> SearchResult {
    let mut engine = make_engine(task, config);
    drive(engine.as_mut(), limits, cancel, progress, start)
}

/// The driver loop: steps `engine` until it ends or a limit is reached (the limits count
/// from `start`).
pub(crate) fn drive(
    engine: &mut dyn Engine,
    limits: &Limits,
    cancel: &CancelToken,
    progress: &mut dyn FnMut(&Progress),
    start: Instant,
) -> SearchResult {
    let mut last_report = start;
    let outcome = loop {
        if cancel.is_cancelled() {
            break Outcome::LimitReached(LimitKind::Cancelled);
        }
        let now = Instant::now();
        let elapsed = now - start;
        if limits.time.is_some_and(|t| elapsed >= t) {
            break Outcome::LimitReached(LimitKind::Time);
        }
        if limits.nodes.is_some_and(|n| engine.counters().expanded >= n) {
            break Outcome::LimitReached(LimitKind::Nodes);
        }
        if now - last_report >= PROGRESS_INTERVAL {
            progress(&engine.counters().progress(elapsed));
            last_report = now;
        }
        if let Some(outcome) = engine.step() {
            break outcome;
        }
    };
    let stats = engine.counters().progress(start.elapsed());
    progress(&stats);
    SearchResult { outcome, stats }
}

/// True when every fact of `facts` is set in the packed state `words`.
#[inline]
pub(crate) fn holds(words: &[u64], facts: &[FactId]) -> bool {
    facts.iter().all(|&f| words[f as usize / 64] >> (f % 64) & 1 == 1)
}

/// A solved outcome for `plan`, with its cost.
pub(crate) fn solved(task: &Task, plan: Vec<OpId>) -> Outcome {
    let cost = task.plan_cost(&plan);
    Outcome::Solved { plan, cost }
}

/// Follows parent pointers back from `id` to the root (`parent` returns `None` there) and
/// returns the operators in order.
pub(crate) fn trace_plan(mut id: u32, parent: impl Fn(u32) -> Option<(u32, OpId)>) -> Vec<OpId> {
    let mut plan = Vec::new();
    while let Some((p, op)) = parent(id) {
        plan.push(op);
        id = p;
    }
    plan.reverse();
    plan
}
