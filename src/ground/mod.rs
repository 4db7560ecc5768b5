//! Grounding: PDDL domain + problem → the integer [`Task`] that search works on.
//!
//! Pipeline: [`normalize`] (ADL → literal conjunctions, flat conditional effects) →
//! [`reach`] (relaxed-reachability fixpoint: only reachable atoms and action instances) →
//! `instantiate` (static facts folded away, costs resolved, negative literals compiled into
//! complementary facts `(not (p a))`, add-wins normalisation) → `simplify` (redundant effects,
//! dominated DNF copies) → [`prune`] (ground reachability and relevance). [`explain`] reuses
//! the fixpoint to say why a task is unsolvable in the relaxed sense.

use std::time::Instant;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::pddl::ast::{Domain, Problem, Requirement, Term};
use crate::task::Task;

/// Hash map with a fixed fast hasher (deterministic iteration, so grounding is reproducible).
pub(crate) type Map<K, V> = std::collections::HashMap<K, V, foldhash::fast::FixedState>;
/// Hash set with a fixed fast hasher.
pub(crate) type Set<T> = std::collections::HashSet<T, foldhash::fast::FixedState>;

pub mod explain;
mod instantiate;
pub mod normalize;
pub mod prune;
pub mod reach;
mod simplify;

pub use explain::{explain, BlockedAction, Explanation, PredicateInfo};

use instantiate::Instantiator;
use normalize::Normalized;

/// The most action instances grounding will produce before giving up.
pub const MAX_GROUND_ACTIONS: usize = 5_000_000;
/// The most join bindings (rule heads, duplicates included) the fixpoint enumerates.
pub const MAX_JOIN_BINDINGS: u64 = 200_000_000;
/// The most conditional effects one complementary fact may need (see `complement_effects`).
pub const MAX_COMPLEMENT_EFFECTS: usize = 4096;

/// Why grounding failed.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum GroundError {
    #[error("unknown type `{name}`")]
    UnknownType { name: String },
    #[error("unknown object or constant `{name}`")]
    UnknownObject { name: String },
    #[error("variable `{name}` is not bound by a parameter or quantifier")]
    UnboundVariable { name: String },
    #[error("the condition of `{action}` expands to {disjuncts} disjuncts (limit {limit})")]
    DnfTooLarge { action: String, disjuncts: usize, limit: usize },
    #[error("`{action}` changes numeric function `{function}`; only (increase (total-cost) ..) is supported")]
    UnsupportedNumeric { action: String, function: String },
    #[error("`{action}` increases total-cost inside a conditional effect, which is not supported")]
    ConditionalCost { action: String },
    #[error("no value for `{function}` in the initial state (needed by `{operator}`)")]
    UndefinedFunctionValue { function: String, operator: String },
    #[error("operator `{operator}` has negative cost {cost}")]
    NegativeCost { operator: String, cost: i64 },
    #[error("{what} is too large (more than {limit})")]
    TooLarge { what: String, limit: usize },
    #[error("grounding is too large: `{action}` has more than {limit} reachable instances (parameters {domains})")]
    TooManyInstances { action: String, domains: String, limit: usize },
    #[error("grounding is too large: the joins of `{action}` enumerate more than {limit} bindings (parameters {domains})")]
    TooManyBindings { action: String, domains: String, limit: u64 },
    #[error("the time limit ran out while grounding")]
    TimeLimit,
}

/// Bounds on one grounding run, checked while enumerating.
#[derive(Clone, Copy, Debug)]
pub struct GroundLimits {
    /// The most reachable action instances.
    pub max_instances: usize,
    /// The most join bindings the fixpoint may enumerate.
    pub max_bindings: u64,
    /// When to give up with [`GroundError::TimeLimit`].
    pub deadline: Option<Instant>,
}

impl Default for GroundLimits {
    fn default() -> Self {
        GroundLimits {
            max_instances: MAX_GROUND_ACTIONS,
            max_bindings: MAX_JOIN_BINDINGS,
            deadline: None,
        }
    }
}

impl GroundLimits {
    pub(crate) fn reach(&self) -> reach::ReachLimits {
        reach::ReachLimits {
            max_instances: self.max_instances,
            max_bindings: self.max_bindings,
            deadline: self.deadline,
        }
    }

    fn expired(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

/// The error for a fixpoint that stopped early, naming the action and its parameter domains.
pub(crate) fn reach_error(
    n: &Normalized,
    e: reach::ReachError,
    limits: &GroundLimits,
) -> GroundError {
    match e {
        reach::ReachError::Deadline => GroundError::TimeLimit,
        reach::ReachError::TooManyInstances { action } => GroundError::TooManyInstances {
            action: n.actions[action].schema.clone(),
            domains: n.parameter_domains(action),
            limit: limits.max_instances,
        },
        reach::ReachError::TooManyBindings { action } => GroundError::TooManyBindings {
            action: n.actions[action].schema.clone(),
            domains: n.parameter_domains(action),
            limit: limits.max_bindings,
        },
    }
}

/// Grounding statistics.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GroundStats {
    /// Action schemas in the domain.
    pub schemas: usize,
    /// Normalised actions (schemas split into DNF disjuncts, plus the goal action).
    pub normalized_actions: usize,
    /// Ground operators in the task.
    pub operators: usize,
    /// Facts in the task (complementary facts included).
    pub facts: usize,
    /// Of those, complementary `(not ..)` facts.
    pub negated_facts: usize,
    /// Wall time of grounding in milliseconds.
    pub ms: f64,
}

/// A grounded task plus statistics.
#[derive(Clone, Debug)]
pub struct Grounded {
    pub task: Task,
    pub stats: GroundStats,
}

/// Grounds `problem` against `domain` within the default limits.
pub fn ground(domain: &Domain, problem: &Problem) -> Result<Grounded, GroundError> {
    ground_with(domain, problem, &GroundLimits::default())
}

/// Grounds `problem` against `domain`, stopping with an error as soon as a limit is passed.
pub fn ground_with(
    domain: &Domain,
    problem: &Problem,
    limits: &GroundLimits,
) -> Result<Grounded, GroundError> {
    let start = Instant::now();
    let n = normalize::normalize(domain, problem)?;
    if limits.expired() {
        return Err(GroundError::TimeLimit);
    }
    let init = init_atoms(&n, problem);
    let r = reach::reach(&n, &init, limits.reach()).map_err(|e| reach_error(&n, e, limits))?;
    let general_cost = domain.has_requirement(Requirement::ActionCosts)
        || problem.requirements.contains(&Requirement::ActionCosts)
        || problem.metric.is_some();
    let mut task = Instantiator::new(&n, &r, problem, &init, general_cost).run(limits)?;
    prune::prune(&mut task);
    prune::prune_irrelevant(&mut task);
    let stats = GroundStats {
        schemas: domain.actions.len(),
        normalized_actions: n.actions.len(),
        operators: task.operators.len(),
        facts: task.facts.len(),
        negated_facts: task.facts.iter().filter(|f| f.starts_with("(not ")).count(),
        ms: start.elapsed().as_secs_f64() * 1000.0,
    };
    Ok(Grounded { task, stats })
}

/// The initial atoms as (predicate, objects); atoms over unknown objects are skipped (the
/// normaliser registers every init object, so this only drops malformed input).
pub(crate) fn init_atoms(n: &Normalized, problem: &Problem) -> Vec<(u32, Vec<u32>)> {
    let mut out = Vec::new();
    for a in problem.init_atoms() {
        let Some(&p) = n.predicate_index.get(a.predicate.as_str()) else {
            // A predicate nobody uses: still an atom of the initial state, but irrelevant.
            continue;
        };
        let args: Option<Vec<u32>> = a
            .args
            .iter()
            .map(|t| match t {
                Term::Const(c) | Term::Var(c) => n.object_index.get(c.as_str()).copied(),
            })
            .collect();
        if let Some(args) = args {
            out.push((p, args));
        }
    }
    out
}

/// Index of a reachable fluent atom.
pub(super) fn sort_dedup<T: Ord>(v: &mut Vec<T>) {
    v.sort_unstable();
    v.dedup();
}

pub(super) fn sorted<T: Ord>(mut v: Vec<T>) -> Vec<T> {
    sort_dedup(&mut v);
    v
}

#[cfg(test)]
mod tests;
