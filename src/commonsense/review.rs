//! The offline commonsense reviewer: side effects.
//!
//! A *side effect* of a plan is a fact that the plan changed from the initial state, that the
//! goal does not mention, and that can be restored: a plan exists that reaches the goal and
//! leaves the fact as it was. Those are the omissions an operator cares about (the fridge left
//! open, the microwave door left open). What the goal forces (the beer is no longer in the
//! fridge), what cannot be undone (knowledge gained, a tool that cannot be put back) and the
//! robot's own state (its position, its grip) are not flagged.

use std::collections::BTreeSet;
use std::time::Duration;

use crate::pddl::patch::{self, Fix, FixSet};
use crate::pddl::{Condition, Domain, Problem};
use crate::planner::{self, PlanOptions, Status};
use crate::search::{CancelToken, SearchConfig};
use crate::validate::{self, PlanStep};

/// One confirmed side effect.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SideEffect {
    /// The literal to restore, e.g. `(fridge-closed)` or `(not (fridge-open))`.
    pub literal: String,
    /// Other changed facts that the restoring plan puts back as well (the other half of a
    /// toggle, e.g. `(not (fridge-open))` alongside `(fridge-closed)`).
    pub also_restores: Vec<String>,
    /// 1-based step of the reviewed plan that changed the fact last.
    pub changed_by: Option<(usize, String)>,
    /// How much longer (in metric cost) the cheapest restoring plan found is.
    pub extra_cost: i64,
}

impl SideEffect {
    /// One line for the operator.
    pub fn issue(&self) -> String {
        let (was, now) =
            if self.literal.starts_with("(not ") { ("false", "true") } else { ("true", "false") };
        let atom = atom_of(&self.literal);
        format!("{atom} was {was} before the plan and is {now} after it")
    }

    /// Why it is flagged.
    pub fn reason(&self) -> String {
        let by = match &self.changed_by {
            Some((i, s)) => format!("step {i} {s} changed it and nothing restores it"),
            None => "the plan changes it and nothing restores it".to_string(),
        };
        format!(
            "{by}; the goal does not need it changed, and a plan that restores it still reaches the goal (+{} cost)",
            self.extra_cost
        )
    }

    /// The soft-goal weight that makes restoring it worth its cost to an optimal planner.
    pub fn weight(&self) -> i64 {
        self.extra_cost.max(1) + 1
    }
}

fn atom_of(literal: &str) -> &str {
    literal.strip_prefix("(not ").and_then(|s| s.strip_suffix(')')).unwrap_or(literal)
}

/// Errors of the offline reviewer (the input it was handed is inconsistent).
#[derive(Debug, thiserror::Error)]
pub enum ReviewError {
    #[error("the plan to review is not valid: {0}")]
    InvalidPlan(String),
    #[error("planner error while checking a side effect: {0}")]
    Planner(#[from] planner::PlannerError),
    #[error("cannot add a goal to the problem: {0}")]
    Patch(#[from] patch::PatchError),
}

/// Predicate-name fragments that describe the robot's own grip and position.
const AGENT_WORDS: &[&str] = &["hold", "hand", "grip", "carry", "arm", "robot", "agent", "gripper"];

/// Types that every (non-internal) action takes a parameter of: the agent's type(s).
fn agent_objects(domain: &Domain, problem: &Problem) -> BTreeSet<String> {
    let actions: Vec<_> = domain.actions.iter().filter(|a| !a.internal).collect();
    if actions.is_empty() {
        return BTreeSet::new();
    }
    let mut common: Option<BTreeSet<String>> = None;
    for a in &actions {
        let tys: BTreeSet<String> =
            a.params.iter().flat_map(|p| p.ty.0.iter().map(|n| n.text.clone())).collect();
        common = Some(match common {
            None => tys,
            Some(c) => c.intersection(&tys).cloned().collect(),
        });
    }
    let common = common.unwrap_or_default();
    // `object` in every action says nothing about agents.
    let common: BTreeSet<String> = common.into_iter().filter(|t| t != "object").collect();
    problem
        .objects
        .iter()
        .chain(domain.constants.iter())
        .filter(|o| o.ty.0.iter().any(|t| common.contains(&t.text)))
        .map(|o| o.name.text.clone())
        .collect()
}

fn goal_atoms(c: &Condition, out: &mut BTreeSet<String>) {
    match c {
        Condition::And(v) | Condition::Or(v) => v.iter().for_each(|x| goal_atoms(x, out)),
        Condition::Not(b) => goal_atoms(b, out),
        Condition::Imply(a, b) => {
            goal_atoms(a, out);
            goal_atoms(b, out);
        }
        Condition::Atom(a) => {
            out.insert(format_atom(
                &a.predicate.text,
                a.args.iter().map(|t| t.name().text.as_str()),
            ));
        }
        Condition::Exists { body, .. } | Condition::Forall { body, .. } => goal_atoms(body, out),
        Condition::Equal { .. } => {}
    }
}

fn format_atom<'a>(pred: &str, args: impl Iterator<Item = &'a str>) -> String {
    let mut s = format!("({pred}");
    for a in args {
        s.push(' ');
        s.push_str(a);
    }
    s.push(')');
    s
}

fn atom_args(atom: &str) -> Vec<String> {
    atom.trim_start_matches('(')
        .trim_end_matches(')')
        .split_whitespace()
        .map(str::to_string)
        .collect()
}

/// Options of the reviewer.
#[derive(Clone, Debug)]
pub struct ReviewOptions {
    /// Time for each feasibility check ("can it be restored and the goal still reached?").
    pub check_time: Duration,
    /// At most this many candidates are checked (largest changes first).
    pub max_candidates: usize,
}

impl Default for ReviewOptions {
    fn default() -> Self {
        ReviewOptions { check_time: Duration::from_secs(2), max_candidates: 32 }
    }
}

/// Finds the side effects of `plan` (which must be valid for `problem`).
pub fn side_effects(
    domain: &Domain,
    problem: &Problem,
    plan: &[PlanStep],
    options: &ReviewOptions,
    cancel: &CancelToken,
) -> Result<Vec<SideEffect>, ReviewError> {
    let report = validate::validate(domain, problem, plan);
    if !report.valid {
        let why = report.failure.as_ref().map(|f| f.reason.clone()).unwrap_or_default();
        return Err(ReviewError::InvalidPlan(why));
    }
    let base_cost = report.metric;
    let init: BTreeSet<String> = validate::initial_state(domain, problem)
        .map_err(|f| ReviewError::InvalidPlan(f.reason))?
        .into_iter()
        .collect();
    let fin: BTreeSet<String> = report.final_state.iter().cloned().collect();
    let mut mentioned = BTreeSet::new();
    goal_atoms(&problem.goal, &mut mentioned);
    for p in &problem.preferences {
        goal_atoms(&p.condition, &mut mentioned);
    }
    let agents = agent_objects(domain, problem);
    let is_agent_fact = |atom: &str| {
        let parts = atom_args(atom);
        let pred = parts.first().map(String::as_str).unwrap_or("");
        AGENT_WORDS.iter().any(|w| pred.contains(w))
            || parts.iter().skip(1).any(|a| agents.contains(a))
    };
    // Restore deleted facts first (they read naturally: "close the fridge"), then added ones.
    let mut candidates: Vec<String> = Vec::new();
    for a in init.difference(&fin) {
        if !mentioned.contains(a) && !is_agent_fact(a) {
            candidates.push(a.clone());
        }
    }
    for a in fin.difference(&init) {
        if !mentioned.contains(a) && !is_agent_fact(a) {
            candidates.push(format!("(not {a})"));
        }
    }
    candidates.truncate(options.max_candidates);
    let trace = validate::trace(domain, problem, plan).ok();
    let mut found: Vec<SideEffect> = Vec::new();
    let mut covered: BTreeSet<String> = BTreeSet::new();
    for lit in &candidates {
        if covered.contains(lit) || cancel.is_cancelled() {
            continue;
        }
        let fixes = FixSet::new(vec![Fix::AddGoal { literal: lit.clone() }]);
        let (d2, p2) = patch::apply(domain, problem, &fixes)?;
        // Optimal first, so the extra cost is the true price of restoring; satisficing when
        // that runs out of time.
        let half = options.check_time.as_secs_f64() / 2.0;
        let opts = PlanOptions { search: SearchConfig::optimal(), ..Default::default() }
            .with_time_limit(half);
        let mut r = planner::plan(&d2, &p2, &opts, cancel, &mut |_| {})?;
        if r.status == Status::Limit {
            let opts = PlanOptions { search: SearchConfig::default(), ..Default::default() }
                .with_time_limit(half);
            r = planner::plan(&d2, &p2, &opts, cancel, &mut |_| {})?;
        }
        if r.status != Status::Solved {
            continue;
        }
        // What else does the restoring plan put back?
        let fin2: BTreeSet<String> = r
            .validation
            .as_ref()
            .map(|v| v.final_state.iter().cloned().collect())
            .unwrap_or_default();
        let also: Vec<String> = candidates
            .iter()
            .filter(|c| *c != lit && !covered.contains(*c))
            .filter(|c| {
                let atom = atom_of(c);
                if c.starts_with("(not ") {
                    !fin2.contains(atom)
                } else {
                    fin2.contains(atom)
                }
            })
            .cloned()
            .collect();
        covered.insert(lit.clone());
        covered.extend(also.iter().cloned());
        let atom = atom_of(lit).to_string();
        let changed_by = trace.as_ref().and_then(|states| last_change(&init, states, &atom, plan));
        found.push(SideEffect {
            literal: lit.clone(),
            also_restores: also,
            changed_by,
            extra_cost: r.cost.unwrap_or(base_cost) - base_cost,
        });
    }
    Ok(found)
}

/// The last step whose successor state differs from its predecessor on `atom`.
fn last_change(
    init: &BTreeSet<String>,
    states: &[Vec<String>],
    atom: &str,
    plan: &[PlanStep],
) -> Option<(usize, String)> {
    let mut prev = init.contains(atom);
    let mut last = None;
    for (i, s) in states.iter().enumerate() {
        let now = s.iter().any(|x| x == atom);
        if now != prev {
            last = plan.get(i).map(|st| (i + 1, st.to_string()));
        }
        prev = now;
    }
    last
}
