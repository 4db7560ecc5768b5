//! The offline provider: the [`Provider`] over the symbolic reasoner, deterministic, the default
//! with no key and no network.
//!
//! It implements the same [`Provider`] trait as the HTTP clients and answers with the same JSON
//! replies, so its answers go through the same strict parsing, checks, approval, caching and
//! session recording as a language model's. It reads the structured `context` of the request
//! (the canonical PDDL of the domain and problem, the plan, the feedback, the explanation) rather
//! than the prose prompt.
//!
//! - review: [`review::side_effects`]: facts the plan changed that the goal does not need changed
//!   and that can be restored, each proposed as a soft goal;
//! - fixed plan: the feedback compiled into soft goals and solved optimally;
//! - gap analysis: [`repair::repair`]: the smallest verified repair;
//! - goal parsing: [`goal::parse_goal`]: lexical matching against reachable ground atoms;
//! - subgoals: [`subgoals::landmark_levels`]: the task's fact landmarks, in the order of their
//!   relaxed levels.

use std::time::{Duration, Instant};

use serde_json::{json, Value};

use super::config::CommonsenseConfig;
use super::{goal, repair, review, subgoals};
use crate::llm::{LlmError, LlmRequest, LlmResponse, Mode, Provider};
use crate::pddl::patch::{self, FixSet};
use crate::pddl::{parse_domain, parse_problem, Domain, Problem};
use crate::planner::{self, PlanOptions, Status};
use crate::search::{CancelToken, Limits, SearchConfig};
use crate::validate::Plan;

/// The offline provider.
#[derive(Clone, Debug)]
pub struct Offline {
    pub review: review::ReviewOptions,
    pub repair: repair::RepairOptions,
    /// Time for the optimal solve of a fixed plan (then a satisficing one).
    pub fixed_plan_time: Duration,
    /// Everything ends by then (see [`Offline::until`]).
    pub deadline: Option<Instant>,
    cancel: CancelToken,
}

impl Default for Offline {
    fn default() -> Self {
        Offline {
            review: review::ReviewOptions::default(),
            repair: repair::RepairOptions::default(),
            fixed_plan_time: Duration::from_secs(10),
            deadline: None,
            cancel: CancelToken::new(),
        }
    }
}

/// The model name the offline provider reports.
pub const OFFLINE_MODEL: &str = "symbolic-1";

fn bad(what: impl Into<String>) -> LlmError {
    LlmError::Other { provider: "offline".into(), what: what.into() }
}

impl Offline {
    pub fn new() -> Self {
        Offline::default()
    }

    /// A provider whose long computations stop when `cancel` fires.
    pub fn with_cancel(cancel: CancelToken) -> Self {
        Offline { cancel, ..Offline::default() }
    }

    /// The same provider with every computation ending by `deadline`: each review check, the
    /// fixed plan's solve and the repair get at most what is left then.
    pub fn until(mut self, deadline: Instant) -> Self {
        self.review.deadline = Some(deadline);
        self.deadline = Some(deadline);
        self
    }

    /// What is left of `limit` before the deadline.
    fn within(&self, limit: Duration) -> Duration {
        self.deadline.map_or(limit, |d| limit.min(d.saturating_duration_since(Instant::now())))
    }

    /// [`Offline::with_cancel`] with the `[commonsense]` settings of `config.toml` applied: the
    /// agents it names replace the structural analysis in review and repair.
    pub fn configured(cancel: CancelToken, config: &CommonsenseConfig) -> Self {
        let mut o = Offline::with_cancel(cancel);
        o.review.agents = config.agents.clone();
        o.repair.agents = config.agents.clone();
        o
    }

    fn task(&self, ctx: &Value) -> Result<(Domain, Problem), LlmError> {
        let d = ctx["domain"]
            .as_str()
            .ok_or_else(|| bad("the request has no domain in its context"))?;
        let p = ctx["problem"]
            .as_str()
            .ok_or_else(|| bad("the request has no problem in its context"))?;
        let domain = parse_domain(d).map_err(|e| bad(format!("domain: {}", e.message)))?;
        let problem = parse_problem(p).map_err(|e| bad(format!("problem: {}", e.message)))?;
        Ok((domain, problem))
    }

    fn plan(&self, ctx: &Value) -> Result<Plan, LlmError> {
        let lines: Vec<&str> = ctx["plan"]
            .as_array()
            .ok_or_else(|| bad("the request has no plan in its context"))?
            .iter()
            .filter_map(|s| s.as_str())
            .collect();
        Plan::from_lines(&lines).map_err(|e| bad(format!("plan: {e}")))
    }

    fn review(&self, ctx: &Value) -> Result<Value, LlmError> {
        let (domain, problem) = self.task(ctx)?;
        let plan = self.plan(ctx)?;
        let review = review::side_effects(&domain, &problem, &plan, &self.review, &self.cancel)
            .map_err(|e| bad(e.to_string()))?;
        let note = review.agent_note();
        let feedback: Vec<Value> = review
            .effects
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let mut reason = e.reason();
                if !e.also_restores.is_empty() {
                    reason.push_str(&format!("; restoring it also restores {}", e.also_restores.join(", ")));
                }
                if let (0, Some(n)) = (i, &note) {
                    reason.push_str(&format!("; {n}"));
                }
                json!({"issue": e.issue(), "literal": e.literal, "reason": reason, "weight": e.weight()})
            })
            .collect();
        Ok(json!({"is_good": feedback.is_empty(), "feedback": feedback}))
    }

    fn fixed_plan(&self, ctx: &Value) -> Result<Value, LlmError> {
        let (domain, problem) = self.task(ctx)?;
        let items = ctx["feedback"].as_array().cloned().unwrap_or_default();
        let mut goals = Vec::new();
        for (i, f) in items.iter().enumerate() {
            let literal = f["literal"].as_str().ok_or_else(|| bad("feedback without a literal"))?;
            goals.push((format!("feedback-{}", i + 1), literal, f["weight"].as_i64()));
        }
        let fixes = FixSet::goals(goals);
        let (d2, p2) = patch::apply(&domain, &problem, &fixes).map_err(|e| bad(e.to_string()))?;
        let mut plan = Plan::default();
        for search in [SearchConfig::optimal(), SearchConfig::default()] {
            let options = PlanOptions {
                search,
                limits: Limits { time: Some(self.within(self.fixed_plan_time)), nodes: None },
            };
            let r = planner::plan(&d2, &p2, &options, &self.cancel, &mut |_| {})
                .map_err(|e| bad(e.to_string()))?;
            if r.status == Status::Solved {
                plan = r.plan.clone();
                break;
            }
        }
        Ok(json!({ "plan": plan }))
    }

    fn gap_analysis(&self, ctx: &Value) -> Result<Value, LlmError> {
        let (domain, problem) = self.task(ctx)?;
        let explanation = match serde_json::from_value::<crate::ground::explain::Explanation>(
            ctx["explanation"].clone(),
        ) {
            Ok(e) => e,
            Err(_) => crate::ground::explain::explain(&domain, &problem),
        };
        let mut options = self.repair.clone();
        options.budget = self.within(options.budget);
        options.check_time = options.check_time.min(options.budget);
        let repairs = repair::repair(&domain, &problem, &explanation, &options, &self.cancel);
        let missing_preconditions: Vec<Value> = repair::blamed(&explanation)
            .into_iter()
            .map(|(action, atom, why)| json!({"action": action, "atom": atom, "why": why}))
            .collect();
        Ok(match repairs.first() {
            Some(r) => json!({
                "missing_actions": r.missing_actions,
                "missing_preconditions": missing_preconditions,
                "fixes": r.fixes,
                "suggested_plan": r.plan,
                "rationale": r.rationale,
            }),
            None => json!({
                "missing_actions": [],
                "missing_preconditions": missing_preconditions,
                "fixes": null,
                "suggested_plan": [],
                "rationale": "No single repair (a new action, an added effect, added initial facts) made the task solvable within the budget: it looks truly unsolvable.",
            }),
        })
    }

    fn parse_goal(&self, ctx: &Value) -> Result<Value, LlmError> {
        let (domain, problem) = self.task(ctx)?;
        let text = ctx["goal_text"].as_str().unwrap_or("");
        let atoms = reachable_atoms(&domain, &problem)?;
        let strings = |key: &str| -> std::collections::BTreeSet<String> {
            ctx[key]
                .as_array()
                .map(|a| a.iter().filter_map(|v| v.as_str().map(str::to_string)).collect())
                .unwrap_or_default()
        };
        let agents =
            crate::commonsense::agent::AgentAnalysis::of(&domain, &problem, &self.review.agents);
        let task = goal::GoalContext {
            holds: problem.init_atoms().map(crate::pddl::printer::print_atom).collect(),
            agents: agents.agents.keys().cloned().collect(),
            avoid: strings("avoid"),
        };
        let matches = goal::parse_goal_in(text, &atoms, &task);
        let atoms: Vec<String> = matches.into_iter().map(|m| m.atom).collect();
        Ok(json!({ "atoms": atoms }))
    }

    fn subgoals(&self, ctx: &Value) -> Result<Value, LlmError> {
        let (domain, problem) = self.task(ctx)?;
        let g = crate::ground::ground(&domain, &problem).map_err(|e| bad(e.to_string()))?;
        // One landmark per stage, in the order of their relaxed levels: small steps a weak
        // search can take one at a time.
        let mut levels = subgoals::landmark_levels(&g.task);
        levels.sort_by_key(|&(fact, level)| (level, fact));
        let subgoals: Vec<String> = levels
            .into_iter()
            .filter(|&(fact, level)| level > 0 && !g.task.goal.contains(&fact))
            .map(|(fact, _)| g.task.facts[fact as usize].clone())
            .filter(|name| !name.starts_with("(not "))
            .take(32)
            .collect();
        Ok(json!({ "subgoals": subgoals, "preconditions": [] }))
    }
}

/// The reachable ground atoms of a task (positive facts of the grounded task).
fn reachable_atoms(domain: &Domain, problem: &Problem) -> Result<Vec<String>, LlmError> {
    let g = crate::ground::ground(domain, problem).map_err(|e| bad(e.to_string()))?;
    Ok(g.task.facts.iter().filter(|f| !f.starts_with("(not ")).cloned().collect())
}

impl Provider for Offline {
    fn name(&self) -> &str {
        "offline"
    }

    fn model(&self) -> &str {
        OFFLINE_MODEL
    }

    fn complete(&self, req: &LlmRequest) -> Result<LlmResponse, LlmError> {
        let ctx = &req.context;
        let value =
            match req.mode {
                Mode::ReviewCommonsense => self.review(ctx)?,
                Mode::GenerateFixedPlan => self.fixed_plan(ctx)?,
                Mode::GapAnalysisForDomain => self.gap_analysis(ctx)?,
                Mode::ParseGoal => self.parse_goal(ctx)?,
                Mode::SuggestSubgoals => self.subgoals(ctx)?,
                // The offline way from pixels to facts is the pixel reader (`vision`), which needs
                // the depth image too; a PNG alone is not enough for it.
                Mode::PerceiveScene => return Err(bad(
                    "the offline provider reads no images: offline perception is the pixel reader",
                )),
            };
        Ok(LlmResponse {
            text: serde_json::to_string_pretty(&value).map_err(|e| bad(e.to_string()))?,
            model: OFFLINE_MODEL.to_string(),
            usage: None,
            raw: None,
        })
    }
}
