//! The plan validator: executes a plan on the PDDL semantics of the AST, step by step.
//!
//! It is deliberately independent of the grounder and the grounded task (it never uses
//! `crate::ground` or `crate::task`): it compiles the domain's formulas straight from the AST,
//! binds each step's arguments, evaluates the full ADL precondition in the current state
//! (and/or/not/imply/exists/forall over typed objects and constants, equality), applies the
//! effects (conditional effects evaluated in the pre-state, forall effects, deletes before adds),
//! adds up the cost, then checks the goal and the preferences. A grounding bug therefore cannot
//! hide a bad plan.
//!
//! On failure it names the step, the unsatisfied ground literals and what would repair them,
//! in the manner of VAL's "plan repair advice".

mod compile;
mod explain;
mod world;

pub use crate::pddl::plan::{format_plan, parse_plan, Plan, PlanParseError, PlanStep};

use crate::pddl::{Domain, Problem};
use compile::{CompiledTask, StepError};
use serde::{Deserialize, Serialize};

/// The outcome of validating a plan.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ValidationReport {
    /// True iff every step applies and the hard goal holds at the end.
    pub valid: bool,
    /// The number of steps that were applied (the plan's length when valid).
    pub steps: usize,
    /// The summed cost of the applied steps: `increase (total-cost)` amounts, or 1 per step when
    /// the domain has no action costs.
    pub action_cost: i64,
    /// The metric value: `cost_weight * total-cost + Σ weight * (is-violated p) + constant`
    /// (the action cost when the problem has no metric).
    pub metric: i64,
    /// True when the cost is 1 per step (the domain has no `increase (total-cost)` effect).
    pub unit_cost: bool,
    /// Names of the preferences violated in the final state (one entry per violated instance;
    /// empty when a step failed).
    pub violated_preferences: Vec<String>,
    /// Why the plan is invalid; `None` when valid.
    pub failure: Option<Failure>,
    /// The state reached (sorted ground atoms `"(p a b)"`): after the last step, or the state in
    /// which the failing step was attempted.
    pub final_state: Vec<String>,
}

/// Why a plan is invalid.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Failure {
    /// The 1-based failing step; `None` when every step applied but the goal does not hold (or
    /// the initial state itself could not be built).
    pub step: Option<usize>,
    /// The failing step as written, `(action arg ...)`.
    pub action: Option<String>,
    /// One sentence saying what went wrong.
    pub reason: String,
    /// The unsatisfied ground literals, e.g. `(holding robot1 soup-bowl)`, `(not (door-open m))`.
    pub unsatisfied: Vec<String>,
    /// Repair advice, e.g. `Set (door-open microwave1) to true (achieved by: open-door)`.
    pub advice: Vec<String>,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.step, &self.action) {
            (Some(n), Some(a)) => write!(f, "step {n} {a}: {}", self.reason)?,
            (Some(n), None) => write!(f, "step {n}: {}", self.reason)?,
            (None, _) => f.write_str(&self.reason)?,
        }
        for a in &self.advice {
            write!(f, "\n  advice: {a}")?;
        }
        Ok(())
    }
}

/// The trace of one applied step.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepTrace {
    /// 1-based.
    pub step: usize,
    /// The step, `(action arg ...)`.
    pub action: String,
    /// Atoms that became true (sorted).
    pub added: Vec<String>,
    /// Atoms that became false (sorted).
    pub deleted: Vec<String>,
    /// The state after the step (sorted).
    pub state: Vec<String>,
}

/// Why a plan could not be traced.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TraceError {
    /// A step does not apply (or the task itself is inconsistent, `failure.step == None`).
    #[error("{failure}")]
    StepFailed {
        failure: Box<Failure>,
        /// The traces of the steps before the failing one.
        applied: Vec<StepTrace>,
    },
}

/// Validates `plan` for `problem` in `domain`. Never panics on bad plans or inconsistent tasks:
/// unknown actions or objects, wrong arity and wrong types are failures with a clear reason.
pub fn validate(domain: &Domain, problem: &Problem, plan: &[PlanStep]) -> ValidationReport {
    let mut task = match CompiledTask::new(domain, problem) {
        Ok(t) => t,
        Err(failure) => {
            return ValidationReport {
                valid: false,
                steps: 0,
                action_cost: 0,
                metric: 0,
                unit_cost: true,
                violated_preferences: Vec::new(),
                failure: Some(failure),
                final_state: Vec::new(),
            }
        }
    };
    let mut state = task.initial_state();
    let mut cost = 0i64;
    let mut applied = 0;
    let mut failure = None;
    for (i, step) in plan.iter().enumerate() {
        match task.apply(&state, step) {
            Ok(outcome) => {
                state = outcome.state;
                cost = cost.saturating_add(outcome.cost);
                applied += 1;
            }
            Err(e) => {
                failure = Some(step_failure(i + 1, step, e));
                break;
            }
        }
    }
    // Preferences are judged on the final state of a fully executed plan only.
    let violated = if failure.is_none() { task.violated_preferences(&state) } else { Vec::new() };
    if failure.is_none() {
        failure = task.check_goal(&state);
    }
    let metric = task.metric_value(cost, &violated);
    ValidationReport {
        valid: failure.is_none(),
        steps: applied,
        action_cost: cost,
        metric,
        unit_cost: task.unit_cost(),
        violated_preferences: violated,
        failure,
        final_state: task.render_state(&state),
    }
}

fn step_failure(n: usize, step: &PlanStep, e: StepError) -> Failure {
    Failure {
        step: Some(n),
        action: Some(step.to_string()),
        reason: e.reason,
        unsatisfied: e.unsatisfied,
        advice: e.advice,
    }
}

/// The state after each step (sorted ground atoms), for the reviewer and the simulator's expected
/// facts. The goal is not checked. Fails at the first step that does not apply.
pub fn trace(
    domain: &Domain,
    problem: &Problem,
    plan: &[PlanStep],
) -> Result<Vec<Vec<String>>, TraceError> {
    Ok(trace_steps(domain, problem, plan)?.into_iter().map(|t| t.state).collect())
}

/// Like [`trace`], with the atoms each step added and deleted.
pub fn trace_steps(
    domain: &Domain,
    problem: &Problem,
    plan: &[PlanStep],
) -> Result<Vec<StepTrace>, TraceError> {
    let mut task = CompiledTask::new(domain, problem).map_err(|failure| {
        TraceError::StepFailed { failure: Box::new(failure), applied: Vec::new() }
    })?;
    let mut state = task.initial_state();
    let mut out = Vec::with_capacity(plan.len());
    for (i, step) in plan.iter().enumerate() {
        match task.apply(&state, step) {
            Ok(outcome) => {
                let (added, deleted) = task.diff(&state, &outcome.state);
                state = outcome.state;
                out.push(StepTrace {
                    step: i + 1,
                    action: step.to_string(),
                    added,
                    deleted,
                    state: task.render_state(&state),
                });
            }
            Err(e) => {
                return Err(TraceError::StepFailed {
                    failure: Box::new(step_failure(i + 1, step, e)),
                    applied: out,
                })
            }
        }
    }
    Ok(out)
}

/// The initial state of `problem` as sorted ground atoms.
pub fn initial_state(domain: &Domain, problem: &Problem) -> Result<Vec<String>, Failure> {
    let task = CompiledTask::new(domain, problem)?;
    let state = task.initial_state();
    Ok(task.render_state(&state))
}
