//! The offline commonsense reviewer: side effects.
//!
//! A *side effect* of a plan is a fact that the plan changed from the initial state, that the
//! goal does not mention, and that can be restored: a plan exists that reaches the goal and
//! leaves the fact as it was. Those are the omissions an operator cares about (the fridge left
//! open, the microwave door left open). What the goal forces (the beer is no longer in the
//! fridge), what cannot be undone (knowledge gained, food heated, a cup filled, a tool that
//! cannot be put back), what restoring would undo the goal, and the agent's own state (its
//! position, its grip, its load: see [`super::agent`]) are not flagged.
//!
//! Flags come in the order a person would restore them: an object's own state first (close the
//! door, switch off the light), then what was moved out of its place (the pump back in its
//! drawer), each cheapest first.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use super::agent::AgentAnalysis;
use crate::pddl::patch::{self, Fix, FixSet};
use crate::pddl::{Condition, Domain, Effect, Problem};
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

/// Every atom a goal or preference mentions, whatever its polarity.
fn goal_atoms(c: &Condition, out: &mut BTreeSet<String>) {
    for l in c.literals() {
        let a = l.atom;
        out.insert(format_atom(&a.predicate.text, a.args.iter().map(|t| t.name().text.as_str())));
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
    /// At most this many candidates are checked (an object's own state first).
    pub max_candidates: usize,
    /// Types or objects that are the acting agent, replacing the structural analysis (as a
    /// `;; cogent: agent NAME` comment in the domain does).
    pub agents: Vec<String>,
    /// The review ends by then: each check gets at most what is left, and the candidates not
    /// checked by then are counted in [`Review::unchecked`].
    pub deadline: Option<Instant>,
}

impl Default for ReviewOptions {
    fn default() -> Self {
        ReviewOptions {
            check_time: Duration::from_secs(2),
            max_candidates: 32,
            agents: Vec::new(),
            deadline: None,
        }
    }
}

/// What the reviewer found, and what it left alone as the agent's.
#[derive(Clone, Debug, Default)]
pub struct Review {
    /// Confirmed side effects, in the order a person would restore them.
    pub effects: Vec<SideEffect>,
    /// Who the agents are, and why.
    pub agents: AgentAnalysis,
    /// Facts the plan changed that were not reviewed because they are the agent's own state
    /// (as literals that would restore them).
    pub agent_facts: Vec<String>,
    /// Candidates left unchecked because the deadline passed (the review was cut short).
    pub unchecked: usize,
}

impl Review {
    /// Which changed facts were treated as the agent's, and why (none: `None`).
    pub fn agent_note(&self) -> Option<String> {
        self.agents.explain(&self.agent_facts)
    }
}

/// Can some action change `pred` in this direction at all (add it, or delete it)?
fn changeable(domain: &Domain, pred: &str, add: bool) -> bool {
    domain.actions.iter().filter(|a| !a.internal).any(|a| changes(&a.effect, pred, add))
}

/// The (predicate, holds) pairs the actions that could restore `literal` require: restoring an
/// alarm needs the door closed first.
fn restorer_needs(domain: &Domain, literal: &str) -> BTreeSet<(String, bool)> {
    let add = !literal.starts_with("(not ");
    let pred = atom_args(atom_of(literal)).into_iter().next().unwrap_or_default();
    let mut out = BTreeSet::new();
    for a in domain.actions.iter().filter(|a| !a.internal) {
        if changes(&a.effect, &pred, add) {
            out.extend(
                a.precondition
                    .literals()
                    .iter()
                    .filter(|l| l.top_level)
                    .map(|l| (l.atom.predicate.text.clone(), l.positive)),
            );
        }
    }
    out
}

fn changes(e: &Effect, pred: &str, add: bool) -> bool {
    e.literals().iter().any(|l| l.positive == add && l.atom.predicate.as_str() == pred)
}

/// For each candidate, how many other candidates must be restored before it can be (the door
/// is closed before the alarm is armed).
fn waits_for(domain: &Domain, candidates: &[String]) -> BTreeMap<String, usize> {
    let states: Vec<(String, bool)> = candidates
        .iter()
        .map(|c| {
            let pred = atom_args(atom_of(c)).into_iter().next().unwrap_or_default();
            (pred, !c.starts_with("(not "))
        })
        .collect();
    candidates
        .iter()
        .map(|c| {
            let needs = restorer_needs(domain, c);
            let n = candidates
                .iter()
                .zip(&states)
                .filter(|(o, st)| *o != c && needs.contains(st))
                .count();
            (c.clone(), n)
        })
        .collect()
}

/// How natural a restoration reads (lower first): an object's own state (one argument or
/// none: a door, a light, a tap) before a relation between objects (an item in a drawer).
fn naturalness(literal: &str, agents: &AgentAnalysis) -> usize {
    let args = atom_args(atom_of(literal));
    let objects = args.iter().skip(1).filter(|a| !agents.agents.contains_key(a.as_str())).count();
    usize::from(objects > 1)
}

/// Finds the side effects of `plan` (which must be valid for `problem`).
pub fn side_effects(
    domain: &Domain,
    problem: &Problem,
    plan: &[PlanStep],
    options: &ReviewOptions,
    cancel: &CancelToken,
) -> Result<Review, ReviewError> {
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
    let agents = AgentAnalysis::of(domain, problem, &options.agents);
    let mut agent_facts = Vec::new();
    // Every changed fact as the literal that restores it; what the goal mentions, what no action
    // can change back (heated, baked, full) and the agent's own state are never candidates.
    let mut candidates: Vec<String> = Vec::new();
    let changed = init
        .difference(&fin)
        .map(|a| (a.clone(), true))
        .chain(fin.difference(&init).map(|a| (a.clone(), false)));
    for (atom, restore_by_adding) in changed {
        if mentioned.contains(&atom) {
            continue;
        }
        let literal = if restore_by_adding { atom.clone() } else { format!("(not {atom})") };
        if agents.owns(&atom) {
            agent_facts.push(literal);
            continue;
        }
        let pred = atom_args(&atom).into_iter().next().unwrap_or_default();
        if changeable(domain, &pred, restore_by_adding) {
            candidates.push(literal);
        }
    }
    // Restore an object's state first, what others wait for before them, deleted facts before
    // added ones ("close the fridge" reads better than "the fridge is no longer open").
    let waits = waits_for(domain, &candidates);
    let order = |c: &String| (naturalness(c, &agents), waits.get(c).copied().unwrap_or(0));
    candidates.sort_by_key(|c| (order(c), c.starts_with("(not ")));
    candidates.truncate(options.max_candidates);
    let trace = validate::trace(domain, problem, plan).ok();
    let mut found: Vec<SideEffect> = Vec::new();
    let mut covered: BTreeSet<String> = BTreeSet::new();
    let mut unchecked = 0;
    for lit in &candidates {
        if covered.contains(lit) || cancel.is_cancelled() {
            continue;
        }
        let left = options.deadline.map(|d| d.saturating_duration_since(Instant::now()));
        if left.is_some_and(|l| l.is_zero()) {
            unchecked += 1;
            continue;
        }
        let fixes = FixSet::new(vec![Fix::AddGoal { literal: lit.clone() }]);
        let (d2, p2) = patch::apply(domain, problem, &fixes)?;
        // Optimal first, so the extra cost is the true price of restoring; satisficing when
        // that runs out of time.
        let half =
            left.map_or(options.check_time, |l| l.min(options.check_time)).as_secs_f64() / 2.0;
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
    found.sort_by_key(|e| (order(&e.literal), e.extra_cost));
    Ok(Review { effects: found, agents, agent_facts, unchecked })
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
