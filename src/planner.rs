//! The planner facade: PDDL in, validated plan out. It compiles soft goals away, grounds,
//! searches, maps the plan back to IPC steps, and runs every plan through the independent
//! validator on the *original* domain and problem before anyone sees it. An unsolvable task is
//! explained from relaxed reachability.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::ground::{self, explain::Explanation};
use crate::pddl::{Domain, Problem};
use crate::search::{self, CancelToken, LimitKind, Limits, Outcome, Progress, SearchConfig};
use crate::validate::{self, Plan, PlanStep, ValidationReport};

/// How a planner run ended (a contract: `cogent plan --json` prints these names).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    serde::Deserialize,
    strum::Display,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
pub enum Status {
    Solved,
    Unsolvable,
    Exhausted,
    Limit,
}

impl Status {
    /// Every status, in a fixed order.
    pub const ALL: &'static [Status] = <Status as strum::VariantArray>::VARIANTS;

    /// The kebab-case name, as serialised and displayed.
    pub fn as_str(&self) -> &'static str {
        self.into()
    }
}

/// The phases of a planner run, in order (named when a whole-run limit runs out).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    Parse = 0,
    Ground = 1,
    Search = 2,
    Validate = 3,
}

impl Phase {
    pub fn as_str(&self) -> &'static str {
        match self {
            Phase::Parse => "parse",
            Phase::Ground => "ground",
            Phase::Search => "search",
            Phase::Validate => "validate",
        }
    }

    /// The phase as a gerund, for messages ("ran out while grounding").
    pub fn doing(&self) -> &'static str {
        match self {
            Phase::Parse => "parsing",
            Phase::Ground => "grounding",
            Phase::Search => "searching",
            Phase::Validate => "validating",
        }
    }
}

/// The result of one planner run.
#[derive(Clone, Debug, Serialize)]
pub struct PlanReport {
    pub status: Status,
    /// The validated plan (empty unless solved).
    pub plan: Plan,
    /// The plan's metric value as computed by the validator (action costs plus violated
    /// preference weights); the search's own cost when not solved is absent.
    pub cost: Option<i64>,
    /// True when the task has action costs or a metric.
    pub general_cost: bool,
    pub expanded: u64,
    pub generated: u64,
    pub evaluated: u64,
    pub ground_ms: f64,
    pub search_ms: f64,
    pub total_ms: f64,
    /// Why the task is unsolvable (present when `status` is unsolvable).
    pub explanation: Option<Explanation>,
    /// Which limit stopped the search, when `status` is limit.
    pub limit: Option<String>,
    /// The validator's report on the plan (present when solved).
    pub validation: Option<ValidationReport>,
    pub facts: usize,
    pub operators: usize,
}

/// Errors that are not search outcomes.
#[derive(Debug, thiserror::Error)]
pub enum PlannerError {
    #[error("grounding failed: {0}")]
    Ground(#[from] ground::GroundError),
    /// A plan found by search did not pass the validator: a bug in grounding or search,
    /// reported rather than shown.
    #[error("internal error: the plan found by search failed validation: {0}")]
    InvalidPlan(String),
}

/// Everything a planner run needs besides the task.
#[derive(Clone, Debug, Default)]
pub struct PlanOptions {
    pub search: SearchConfig,
    pub limits: Limits,
}

impl PlanOptions {
    pub fn with_time_limit(mut self, seconds: f64) -> Self {
        self.limits.time = Some(Duration::from_secs_f64(seconds));
        self
    }
}

/// Plans for `problem` in `domain`: the whole pipeline, with live progress and cancellation.
pub fn plan(
    domain: &Domain,
    problem: &Problem,
    options: &PlanOptions,
    cancel: &CancelToken,
    progress: &mut dyn FnMut(&Progress),
) -> Result<PlanReport, PlannerError> {
    let mut control = RunControl::default();
    plan_phased(domain, problem, options, &mut control, cancel, progress)
}

/// How a whole run is bounded and watched, beyond [`PlanOptions`].
#[derive(Default)]
pub struct RunControl<'a> {
    /// When the whole run must end: grounding stops with [`ground::GroundError::TimeLimit`]
    /// and the search gets only the time that is left.
    pub deadline: Option<Instant>,
    /// Called as each phase starts.
    pub on_phase: Option<&'a mut dyn FnMut(Phase)>,
    /// When set, the search is anytime ([`search::anytime`]): after the first plan it keeps
    /// improving until the time limit, reporting each better plan here. The shown plan is the
    /// cheapest, validated like any other.
    pub on_improvement: Option<&'a mut dyn FnMut(&search::anytime::Improvement)>,
}

impl RunControl<'_> {
    fn enter(&mut self, phase: Phase) {
        if let Some(f) = self.on_phase.as_mut() {
            f(phase);
        }
    }
}

/// [`plan`] under a [`RunControl`].
pub fn plan_phased(
    domain: &Domain,
    problem: &Problem,
    options: &PlanOptions,
    control: &mut RunControl,
    cancel: &CancelToken,
    progress: &mut dyn FnMut(&Progress),
) -> Result<PlanReport, PlannerError> {
    let deadline = control.deadline;
    let start = Instant::now();
    control.enter(Phase::Ground);
    let (cd, cp) = crate::pddl::compile_soft_goals(domain, problem);
    let ground_limits = ground::GroundLimits { deadline, ..Default::default() };
    let grounded = ground::ground_with(&cd, &cp, &ground_limits)?;
    let ground_ms = ms(start.elapsed());
    let task = &grounded.task;
    control.enter(Phase::Search);
    let search_start = Instant::now();
    let mut limits = options.limits.clone();
    if let Some(d) = deadline {
        let left = d.saturating_duration_since(search_start);
        limits.time = Some(limits.time.map_or(left, |t| t.min(left)));
    }
    let result = match control.on_improvement.as_mut() {
        None => search::search(task, &options.search, &limits, cancel, progress),
        Some(report) => {
            // Leave a tenth of the time (at most 1 s) for validating the best plan.
            if let Some(t) = limits.time {
                limits.time = Some(t - (t / 10).min(Duration::from_secs(1)));
            }
            let r = search::anytime::anytime(task, &options.search, &limits, cancel, *report);
            r.result
        }
    };
    let search_ms = ms(search_start.elapsed());
    let stats = &result.stats;
    let mut report = PlanReport {
        status: Status::Exhausted,
        plan: Plan::default(),
        cost: None,
        general_cost: task.general_cost || problem.metric.is_some(),
        expanded: stats.expanded,
        generated: stats.generated,
        evaluated: stats.evaluated,
        ground_ms,
        search_ms,
        total_ms: 0.0,
        explanation: None,
        limit: None,
        validation: None,
        facts: task.num_facts(),
        operators: task.operators.len(),
    };
    match result.outcome {
        Outcome::Solved { plan, .. } => {
            let steps: Vec<PlanStep> = task
                .plan_steps(&plan)
                .into_iter()
                .map(|(action, args)| PlanStep {
                    action: action.to_string(),
                    args: args.into_iter().map(str::to_string).collect(),
                    line: 0,
                })
                .collect();
            control.enter(Phase::Validate);
            let v = validate::validate(domain, problem, &steps);
            if !v.valid {
                let why = v.failure.as_ref().map(|f| f.reason.clone()).unwrap_or_default();
                return Err(PlannerError::InvalidPlan(why));
            }
            report.status = Status::Solved;
            report.cost = Some(v.metric);
            report.plan = Plan::new(steps);
            report.validation = Some(v);
        }
        Outcome::ProvedUnsolvable => {
            report.status = Status::Unsolvable;
            report.explanation = Some(ground::explain::explain(domain, problem));
        }
        Outcome::Exhausted => report.status = Status::Exhausted,
        Outcome::LimitReached(kind) => {
            report.status = Status::Limit;
            report.limit = Some(
                match kind {
                    LimitKind::Time => "time",
                    LimitKind::Nodes => "nodes",
                    LimitKind::Cancelled => "cancelled",
                }
                .to_string(),
            );
        }
    }
    report.total_ms = ms(start.elapsed());
    Ok(report)
}

/// A short name for a search configuration, e.g. `astar(lmcut)` or `gbfs(ff, preferred)`.
pub fn describe(config: &SearchConfig) -> String {
    let mut s = format!("{}({}", config.algorithm, config.heuristic);
    if config.algorithm == search::Algorithm::WAstar {
        s.push_str(&format!(", w={}", config.weight));
    }
    if let Some(h) = config.alternate {
        s.push_str(&format!(", {h}"));
    }
    if config.preferred_operators {
        s.push_str(", preferred");
        if config.preferred_from_all && config.alternate.is_some() {
            s.push_str(" by both");
        }
    }
    let costs = config.heuristic_costs();
    if config.improve > 0
        && matches!(config.algorithm, search::Algorithm::Gbfs | search::Algorithm::LazyGbfs)
    {
        s.push_str(&format!(", improving for {}x", config.improve));
    }
    if costs != search::CostType::Normal {
        s.push_str(&format!(", {costs}"));
    }
    s.push(')');
    s
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}
