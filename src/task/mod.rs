//! The grounded planning task: what search sees. No PDDL here: facts and operators are
//! integers with display names, so heuristics and engines work on flat arrays.
//!
//! Semantics of applying an operator in state `s` (PDDL's): all conditions (the precondition
//! and every conditional effect's condition) are evaluated in `s`; then every triggered delete
//! is applied, then every triggered add (so an add wins over a delete of the same fact).
//! Negative literals have already been compiled into complementary facts by the grounder, so
//! every condition here is a conjunction of facts that must be true.

use serde::Serialize;

pub mod state;

pub use state::State;

/// Index of a fact (ground atom) in `Task::facts`.
pub type FactId = u32;
/// Index of an operator in `Task::operators`.
pub type OpId = u32;

/// A conditional effect: when every fact of `condition` holds before the operator is applied,
/// `add` facts become true and `del` facts false.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CondEffect {
    pub condition: Vec<FactId>,
    pub add: Vec<FactId>,
    pub del: Vec<FactId>,
}

/// A ground action.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Operator {
    /// IPC plan form: `(move robot1 a b)`.
    pub name: String,
    /// The step this operator is in a plan, as ids: its schema (into [`Task::schemas`]) and
    /// its arguments (into [`Task::objects`]), so plans are built without reading names back.
    pub schema: u32,
    pub args: Vec<u32>,
    /// Facts that must hold (sorted, deduplicated).
    pub pre: Vec<FactId>,
    /// Unconditional adds and deletes (sorted, deduplicated).
    pub add: Vec<FactId>,
    pub del: Vec<FactId>,
    /// Effects with non-empty conditions.
    pub cond_effects: Vec<CondEffect>,
    pub cost: u64,
    /// Made by a compilation (complex goals, soft goals): applied by search, left out of plans.
    pub internal: bool,
}

impl Operator {
    pub fn has_cond_effects(&self) -> bool {
        !self.cond_effects.is_empty()
    }
}

/// A STRIPS task with conditional effects and non-negative integer costs.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Task {
    /// Display names of facts: `(at robot kitchen)`; compiled negations are `(not (p a))`.
    pub facts: Vec<String>,
    pub operators: Vec<Operator>,
    /// Facts true in the initial state (sorted); all others are false.
    pub init: Vec<FactId>,
    /// Facts that must all hold in a goal state (sorted).
    pub goal: Vec<FactId>,
    /// True when the problem has action costs (`:action-costs` or a metric); plans then print
    /// `(general cost)`, else `(unit cost)`.
    pub general_cost: bool,
    /// Names of the schemas operators are instances of ([`Operator::schema`]).
    pub schemas: Vec<String>,
    /// Names of the objects operators take as arguments ([`Operator::args`]).
    pub objects: Vec<String>,
}

impl Task {
    pub fn num_facts(&self) -> usize {
        self.facts.len()
    }

    pub fn initial_state(&self) -> State {
        State::from_facts(self.num_facts(), &self.init)
    }

    pub fn is_goal(&self, state: &State) -> bool {
        self.goal.iter().all(|&f| state.get(f))
    }

    pub fn is_applicable(&self, op: OpId, state: &State) -> bool {
        self.operators[op as usize].pre.iter().all(|&f| state.get(f))
    }

    /// The successor of `state` under `op` (assumed applicable).
    pub fn apply(&self, op: OpId, state: &State) -> State {
        let o = &self.operators[op as usize];
        let mut next = state.clone();
        if o.cond_effects.is_empty() {
            for &f in &o.del {
                next.set(f, false);
            }
            for &f in &o.add {
                next.set(f, true);
            }
            return next;
        }
        let fired: Vec<&CondEffect> =
            o.cond_effects.iter().filter(|ce| ce.condition.iter().all(|&f| state.get(f))).collect();
        for &f in o.del.iter().chain(fired.iter().flat_map(|ce| ce.del.iter())) {
            next.set(f, false);
        }
        for &f in o.add.iter().chain(fired.iter().flat_map(|ce| ce.add.iter())) {
            next.set(f, true);
        }
        next
    }

    /// Names of the non-internal operators of a plan, in order.
    pub fn plan_names(&self, plan: &[OpId]) -> Vec<String> {
        plan.iter()
            .map(|&o| &self.operators[o as usize])
            .filter(|o| !o.internal)
            .map(|o| o.name.clone())
            .collect()
    }

    /// The non-internal operators of a plan as steps, in order: the schema's name and the
    /// arguments' names (`?` for an id the tables do not have).
    pub fn plan_steps(&self, plan: &[OpId]) -> Vec<(&str, Vec<&str>)> {
        fn name(names: &[String], id: u32) -> &str {
            names.get(id as usize).map_or("?", |s| s.as_str())
        }
        plan.iter()
            .map(|&o| &self.operators[o as usize])
            .filter(|o| !o.internal)
            .map(|o| {
                let args = o.args.iter().map(|&a| name(&self.objects, a)).collect();
                (name(&self.schemas, o.schema), args)
            })
            .collect()
    }

    pub fn plan_cost(&self, plan: &[OpId]) -> u64 {
        plan.iter().map(|&o| self.operators[o as usize].cost).sum()
    }
}
