//! GetPlan: the seed's Algorithm 1, with every answer validated and every cache write approved.

use std::collections::BTreeSet;
use std::time::Duration;

use serde::Serialize;

use super::events::{Approver, Branch, Decision, Event, Feedback, PatchProposal};
use super::signature::{domain_fingerprint, problem_signature};
use crate::cache::{
    now_rfc3339, Cache, CacheError, KnownFlaw, KnownPlan, PlanSource, Provenance, ReviewNote,
};
use crate::llm::reply::{self, FixedPlanReply, GapAnalysisReply, ReviewReply, SubgoalsReply};
use crate::llm::{complete_typed_logged, Exchange, LlmError, LlmRequest, Mode, Provider};
use crate::pddl::patch::{self, Fix, FixSet};
use crate::pddl::printer::{print_domain, print_problem};
use crate::pddl::{Domain, Problem};
use crate::planner::{self, PlanOptions, PlanReport, Status};
use crate::search::{CancelToken, Limits, SearchConfig};
use crate::validate::{self, PlanStep};

/// The task to plan for.
#[derive(Clone, Debug)]
pub struct Input {
    pub domain: Domain,
    pub problem: Problem,
    /// What to call it in logs (e.g. `beer/problem.pddl`).
    pub label: String,
}

/// Knobs of the loop.
#[derive(Clone, Debug)]
pub struct Options {
    /// The first, classical solver run.
    pub search: SearchConfig,
    pub limits: Limits,
    /// The solver run that compiles feedback into goals (optimal where it finishes in time).
    pub fixed_plan_search: SearchConfig,
    pub fixed_plan_limits: Limits,
    /// Attempts per LLM request (an invalid reply is retried with the error appended).
    pub max_llm_attempts: u32,
    /// Ask for subgoals when the first search hits its limits.
    pub subgoals: bool,
    /// Review a repaired plan for commonsense omissions too (the seed's SolveAndCache does
    /// not: its repaired microwave plan leaves the door open).
    pub review_repaired: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            // Optimal first (operators read short plans best); satisficing when it runs out.
            search: SearchConfig::optimal(),
            limits: Limits { time: Some(Duration::from_secs(10)), nodes: None },
            fixed_plan_search: SearchConfig::optimal(),
            fixed_plan_limits: Limits { time: Some(Duration::from_secs(10)), nodes: None },
            max_llm_attempts: 3,
            subgoals: true,
            review_repaired: true,
        }
    }
}

/// What the operator rejected in this session, so it is not proposed again.
#[derive(Clone, Debug, Default)]
pub struct Memory {
    rejected: BTreeSet<String>,
}

impl Memory {
    fn key(signature: &str, item: &str) -> String {
        format!("{signature}\u{1f}{item}")
    }
    pub fn reject(&mut self, signature: &str, item: &str) {
        self.rejected.insert(Memory::key(signature, item));
    }
    pub fn is_rejected(&self, signature: &str, item: &str) -> bool {
        self.rejected.contains(&Memory::key(signature, item))
    }
    pub fn len(&self) -> usize {
        self.rejected.len()
    }
    pub fn is_empty(&self) -> bool {
        self.rejected.is_empty()
    }
}

/// What the loop works with.
pub struct Context<'a> {
    pub provider: &'a dyn Provider,
    pub cache: Option<&'a Cache>,
    pub approver: &'a mut dyn Approver,
    pub events: &'a mut dyn FnMut(&Event),
    pub cancel: CancelToken,
    pub memory: Memory,
}

/// The loop's answer (a contract: `cogent solve --json` prints these fields).
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub branch: Branch,
    pub feedback: Vec<Feedback>,
    pub fixes: Vec<PatchProposal>,
    /// The final plan (validated when `validated`); empty when there is none.
    pub plan: Vec<String>,
    pub cost: Option<i64>,
    pub validated: bool,
    pub llm_calls: u32,
    pub cache_hit: bool,
    /// The plan the classical solver found first, when it found one.
    pub original_plan: Vec<String>,
    /// Why the task is unsolvable (JSON of the planner's explanation).
    pub explanation: Option<serde_json::Value>,
    /// True when an approved result was written to a cache.
    pub cached: bool,
    /// What went wrong on the way without stopping the loop (e.g. a review that failed: the
    /// plan is valid but unreviewed, so it is shown and not cached).
    pub warnings: Vec<String>,
    pub signature: String,
    pub domain_fp: String,
    /// Requests and replies of every LLM exchange (for sessions); never keys or headers.
    #[serde(skip)]
    pub exchanges: Vec<Exchange>,
}

/// Failures of the loop itself (search outcomes and rejected replies are not errors).
#[derive(Debug, thiserror::Error)]
pub enum HybridError {
    #[error(transparent)]
    Planner(#[from] planner::PlannerError),
    #[error("cache: {0}")]
    Cache(#[from] CacheError),
    #[error("language model: {0}")]
    Llm(#[from] LlmError),
    #[error("the request was cancelled")]
    Cancelled,
}

struct Run<'a, 'b> {
    ctx: &'b mut Context<'a>,
    options: &'b Options,
    sig: String,
    fp: String,
    llm_calls: u32,
    exchanges: Vec<Exchange>,
    /// While a repaired plan is reviewed, the review's branch events are not the run's branch.
    nested_review: bool,
}

fn steps_of(plan: &[String]) -> Option<Vec<PlanStep>> {
    let text = plan.join("\n");
    validate::parse_plan(&text).ok()
}

impl<'a, 'b> Run<'a, 'b> {
    fn emit(&mut self, e: Event) {
        if self.nested_review && matches!(e, Event::Branch { .. }) {
            return;
        }
        (self.ctx.events)(&e);
    }

    fn log(&mut self, message: impl Into<String>) {
        self.emit(Event::Log { message: message.into() });
    }

    fn solve(
        &mut self,
        domain: &Domain,
        problem: &Problem,
        search: &SearchConfig,
        limits: &Limits,
        purpose: &str,
    ) -> Result<PlanReport, HybridError> {
        self.emit(Event::SolverStarted {
            purpose: purpose.to_string(),
            search: planner::describe(search),
        });
        let cancel = self.ctx.cancel.clone();
        let events = &mut self.ctx.events;
        let mut progress = |p: &crate::search::Progress| {
            events(&Event::SolverProgress {
                expanded: p.expanded,
                generated: p.generated,
                evaluated: p.evaluated,
                best_h: p.best_h,
                f_layer: p.f_layer,
                elapsed_ms: p.elapsed.as_millis() as u64,
            })
        };
        let options = PlanOptions { search: search.clone(), limits: limits.clone() };
        let mut report = planner::plan(domain, problem, &options, &cancel, &mut progress)?;
        // An optimal search that runs out of time hands over to the satisficing default.
        if search.is_optimal() && report.status == Status::Limit && !cancel.is_cancelled() {
            let fallback = PlanOptions { search: SearchConfig::default(), limits: limits.clone() };
            report = planner::plan(domain, problem, &fallback, &cancel, &mut progress)?;
        }
        self.emit(Event::SolverFinished {
            status: report.status.as_str().to_string(),
            cost: report.cost.map(|c| c.max(0) as u64),
            plan_len: report.plan.len(),
            expanded: report.expanded,
            ms: report.total_ms as u64,
        });
        if report.status == Status::Solved {
            self.emit(Event::Validation {
                plan: report.plan_strings(),
                valid: true,
                detail: format!("valid, cost {}", report.cost.unwrap_or(0)),
            });
        }
        Ok(report)
    }

    /// Validates a plan given as strings; emits the result.
    fn check_plan(&mut self, domain: &Domain, problem: &Problem, plan: &[String]) -> Option<i64> {
        let Some(steps) = steps_of(plan) else {
            self.emit(Event::Validation {
                plan: plan.to_vec(),
                valid: false,
                detail: "the plan does not parse as IPC steps".into(),
            });
            return None;
        };
        let v = validate::validate(domain, problem, &steps);
        let detail = match &v.failure {
            None => format!("valid, cost {}", v.metric),
            Some(f) => match f.step {
                Some(s) => format!("step {s}: {}", f.reason),
                None => f.reason.clone(),
            },
        };
        self.emit(Event::Validation { plan: plan.to_vec(), valid: v.valid, detail });
        v.valid.then_some(v.metric)
    }

    fn request(
        &mut self,
        mode: Mode,
        vars: &[(&str, &str)],
        context: serde_json::Value,
    ) -> Result<LlmRequest, HybridError> {
        let rendered = crate::llm::prompt::render(mode, vars).map_err(|e| {
            HybridError::Llm(LlmError::Other { provider: "prompts".into(), what: e.to_string() })
        })?;
        let mut req = rendered.request();
        req.context = context;
        self.emit(Event::LlmRequest {
            mode: mode.name().to_string(),
            prompt_sha: req.prompt_sha.clone(),
            prompt: req.prompt.clone(),
        });
        Ok(req)
    }

    /// One typed LLM call with a semantic check; records exchanges and events.
    fn ask<T, C>(&mut self, req: &LlmRequest, check: C) -> Result<T, HybridError>
    where
        T: reply::Reply,
        C: Fn(&T) -> Result<(), String>,
    {
        let mut log = Vec::new();
        let r = complete_typed_logged(
            self.ctx.provider,
            req,
            self.options.max_llm_attempts,
            check,
            &mut log,
        );
        self.llm_calls += log.len() as u32;
        for ex in &log {
            match (&ex.response, &ex.error) {
                (Some(text), _) => {
                    let e = Event::LlmResponse {
                        mode: ex.mode.name().to_string(),
                        model: ex.model.clone(),
                        text: text.clone(),
                        ms: ex.millis,
                    };
                    (self.ctx.events)(&e);
                }
                (None, Some(err)) => {
                    let e = Event::LlmRejected {
                        mode: ex.mode.name().to_string(),
                        reason: err.clone(),
                    };
                    (self.ctx.events)(&e);
                }
                (None, None) => {}
            }
        }
        self.exchanges.extend(log);
        Ok(r?)
    }

    fn model(&self) -> Option<String> {
        Some(format!("{}:{}", self.ctx.provider.name(), self.ctx.provider.model()))
    }
}

fn context(domain: &Domain, problem: &Problem) -> serde_json::Value {
    serde_json::json!({
        "domain": print_domain(domain),
        "problem": print_problem(problem),
    })
}

fn outcome(run: &mut Run, branch: Branch) -> Outcome {
    Outcome {
        branch,
        feedback: Vec::new(),
        fixes: Vec::new(),
        plan: Vec::new(),
        cost: None,
        validated: false,
        llm_calls: run.llm_calls,
        cache_hit: false,
        original_plan: Vec::new(),
        explanation: None,
        cached: false,
        warnings: Vec::new(),
        signature: run.sig.clone(),
        domain_fp: run.fp.clone(),
        exchanges: Vec::new(),
    }
}

/// Runs GetPlan on `input`.
pub fn get_plan(
    input: &Input,
    options: &Options,
    ctx: &mut Context,
) -> Result<Outcome, HybridError> {
    let sig = problem_signature(&input.problem);
    let fp = domain_fingerprint(&input.domain);
    let mut run = Run {
        ctx,
        options,
        sig: sig.clone(),
        fp: fp.clone(),
        llm_calls: 0,
        exchanges: Vec::new(),
        nested_review: false,
    };
    run.emit(Event::Signature { signature: sig.clone(), domain_fp: fp.clone() });
    let mut out = get_plan_inner(&mut run, input)?;
    if let Some(cache) = run.ctx.cache {
        // Reads and writes the store could not make (server gone, read-only file): the loop ran
        // as without a cache for them, and says so once each.
        out.warnings.extend(cache.take_warnings());
    }
    out.llm_calls = run.llm_calls;
    out.exchanges = std::mem::take(&mut run.exchanges);
    Ok(out)
}

fn get_plan_inner(run: &mut Run, input: &Input) -> Result<Outcome, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    // Branch 1: a known plan for this signature and this very domain.
    if let Some(cache) = run.ctx.cache {
        let plans = cache.lookup_plans(&run.sig)?;
        let hit = plans.iter().find(|p| p.domain_fp == run.fp).cloned();
        run.emit(Event::CacheLookup { table: "known_plans".into(), hit: hit.is_some() });
        if let Some(entry) = hit {
            if let Some(cost) = run.check_plan(domain, problem, &entry.plan) {
                run.emit(Event::Branch { branch: Branch::CachedPlan });
                let mut o = outcome(run, Branch::CachedPlan);
                o.plan = entry.plan.clone();
                o.cost = Some(cost);
                o.validated = true;
                o.cache_hit = true;
                return Ok(o);
            }
            run.emit(Event::StaleCacheEntry {
                table: "known_plans".into(),
                reason: "the cached plan no longer validates against this domain and problem"
                    .into(),
            });
        }
        // Branch 2: a known flaw of this domain for this signature.
        let flaw = cache.lookup_flaw(&run.sig, &run.fp)?;
        run.emit(Event::CacheLookup { table: "known_flaws".into(), hit: flaw.is_some() });
        if let Some(flaw) = flaw {
            match patch::apply(domain, problem, &flaw.fixes) {
                Ok((d2, p2)) => {
                    run.emit(Event::Branch { branch: Branch::KnownFlaw });
                    return known_flaw(run, input, &flaw, &d2, &p2, &plans);
                }
                Err(e) => run.emit(Event::StaleCacheEntry {
                    table: "known_flaws".into(),
                    reason: format!("the cached fixes no longer apply: {e}"),
                }),
            }
        }
    }
    // Branch 3: the classical solver first.
    let options = run.options;
    let report = run.solve(domain, problem, &options.search, &options.limits, "initial")?;
    match report.status {
        Status::Solved => {
            let cost = report.cost.unwrap_or(0);
            review(run, input, report.plan_strings(), cost)
        }
        Status::Unsolvable => gap_analysis(run, input, report),
        Status::Exhausted | Status::Limit => subgoals(run, input, report),
    }
}

fn known_flaw(
    run: &mut Run,
    _input: &Input,
    flaw: &KnownFlaw,
    d2: &Domain,
    p2: &Problem,
    plans: &[KnownPlan],
) -> Result<Outcome, HybridError> {
    let fp2 = domain_fingerprint(d2);
    let before = (&_input.domain, &_input.problem);
    let proposal_diff = patch::diff(before, (d2, p2));
    // A plan cached for the patched domain is reused once it re-validates; else re-solve.
    let mut plan: Option<(Vec<String>, i64)> = None;
    if let Some(entry) = plans.iter().find(|p| p.domain_fp == fp2) {
        if let Some(cost) = run.check_plan(d2, p2, &entry.plan) {
            plan = Some((entry.plan.clone(), cost));
        }
    }
    let mut cached = false;
    // A re-solved plan of the patched task is reviewed before anything caches it.
    let mut to_review: Option<(Vec<String>, i64)> = None;
    if plan.is_none() {
        let options = run.options;
        let r = run.solve(d2, p2, &options.search, &options.limits, "known-flaw")?;
        if r.status == Status::Solved {
            let p = r.plan_strings();
            let cost = r.cost.unwrap_or(0);
            if options.review_repaired {
                to_review = Some((p.clone(), cost));
            } else if let Some(cache) = run.ctx.cache {
                let written = cache.store_plan(&KnownPlan {
                    signature: run.sig.clone(),
                    domain_fp: fp2.clone(),
                    plan: p.clone(),
                    cost,
                    source: PlanSource::Repaired,
                    review_feedback: Vec::new(),
                    model: flaw.model.clone(),
                    prompt_sha: flaw.prompt_sha.clone(),
                    approved_by: flaw.approved_by.clone(),
                    approved_at: now_rfc3339(),
                    provenance: Provenance {
                        provider: flaw.provenance.provider.clone(),
                        ..Provenance::default()
                    },
                })?;
                if written.stored() {
                    run.emit(Event::CacheWrite {
                        table: "known_plans".into(),
                        signature: run.sig.clone(),
                    });
                    cached = true;
                }
            }
            plan = Some((p, cost));
        }
    }
    let mut o = outcome(run, Branch::KnownFlaw);
    o.cache_hit = true;
    o.cached = cached;
    o.fixes = vec![PatchProposal {
        id: "cached".into(),
        fixes: flaw.fixes.clone(),
        rationale: flaw.rationale.clone(),
        diff: proposal_diff,
        resolves: plan.is_some(),
        plan: plan.as_ref().map(|p| p.0.clone()).unwrap_or_default(),
    }];
    if let Some((p, cost)) = plan {
        o.plan = p;
        o.cost = Some(cost);
        o.validated = true;
    }
    if let Some((p, cost)) = to_review {
        let patched =
            Input { domain: d2.clone(), problem: p2.clone(), label: _input.label.clone() };
        review_repaired(run, &patched, &mut o, p, cost)?;
    }
    Ok(o)
}

/// Checks that a feedback literal is a ground literal over the task's names.
fn feedback_literal_ok(domain: &Domain, problem: &Problem, literal: &str) -> Result<(), String> {
    let fixes = FixSet::new(vec![Fix::AddGoal { literal: literal.to_string() }]);
    patch::apply(domain, problem, &fixes)
        .map(|_| ())
        .map_err(|e| format!("feedback literal {literal}: {e}"))
}

/// The fixes that compile accepted feedback into goals.
fn feedback_fixes(items: &[Feedback]) -> FixSet {
    FixSet::goals(
        items.iter().map(|f| (format!("commonsense-{}", f.id), f.literal.as_str(), f.weight)),
    )
}

/// Does the plan leave every feedback literal satisfied at the end?
fn satisfies(domain: &Domain, problem: &Problem, plan: &[String], items: &[Feedback]) -> bool {
    let hard: Vec<Feedback> =
        items.iter().map(|f| Feedback { weight: None, ..f.clone() }).collect();
    match patch::apply(domain, problem, &feedback_fixes(&hard)) {
        Ok((d, p)) => steps_of(plan).is_some_and(|s| validate::validate(&d, &p, &s).valid),
        Err(_) => false,
    }
}

/// A validated fixed plan: steps, cost, where it came from, the prompt that produced it.
type FixedPlan = (Vec<String>, i64, PlanSource, Option<String>);

/// Produces a validated plan that satisfies the feedback: first the provider's fixed plan;
/// when it does not validate, the feedback compiled into (soft) goals and solved.
fn fixed_plan(
    run: &mut Run,
    input: &Input,
    original: &[String],
    items: &[Feedback],
    ask_llm: bool,
) -> Result<Option<FixedPlan>, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    if ask_llm {
        let fb_json = serde_json::to_string_pretty(items).unwrap_or_default();
        let plan_text = original.join("\n");
        let mut ctx = context(domain, problem);
        ctx["plan"] = serde_json::json!(original);
        ctx["feedback"] = serde_json::to_value(items).unwrap_or_default();
        let req = run.request(
            Mode::GenerateFixedPlan,
            &[
                ("domain", &print_domain(domain)),
                ("problem", &print_problem(problem)),
                ("plan", &plan_text),
                ("feedback", &fb_json),
            ],
            ctx,
        )?;
        let sha = req.prompt_sha.clone();
        let (d, p) = (domain.clone(), problem.clone());
        let its = items.to_vec();
        let checked: Result<FixedPlanReply, HybridError> =
            run.ask(&req, move |r: &FixedPlanReply| {
                let steps = steps_of(&r.plan)
                    .ok_or("the plan does not parse as `(action arg ...)` steps")?;
                let v = validate::validate(&d, &p, &steps);
                if let Some(f) = v.failure {
                    return Err(format!("the fixed plan is invalid: {}", f.reason));
                }
                if !satisfies(&d, &p, &r.plan, &its) {
                    return Err("the fixed plan does not address the feedback".into());
                }
                Ok(())
            });
        match checked {
            Ok(r) => {
                if let Some(cost) = run.check_plan(domain, problem, &r.plan) {
                    return Ok(Some((r.plan, cost, PlanSource::LlmFixed, Some(sha))));
                }
            }
            Err(HybridError::Llm(e)) => {
                let e = Event::LlmRejected {
                    mode: Mode::GenerateFixedPlan.name().into(),
                    reason: e.to_string(),
                };
                run.emit(e);
            }
            Err(e) => return Err(e),
        }
        run.log("compiling the feedback into goals for the classical planner");
    }
    let fixes = feedback_fixes(items);
    let (d2, p2) = match patch::apply(domain, problem, &fixes) {
        Ok(x) => x,
        Err(e) => {
            run.log(format!("cannot compile the feedback: {e}"));
            return Ok(None);
        }
    };
    let options = run.options;
    let mut r =
        run.solve(&d2, &p2, &options.fixed_plan_search, &options.fixed_plan_limits, "fixed-plan")?;
    if r.status == Status::Limit || r.status == Status::Exhausted {
        r = run.solve(&d2, &p2, &options.search, &options.limits, "fixed-plan")?;
    }
    if r.status != Status::Solved {
        return Ok(None);
    }
    let plan = r.plan_strings();
    // Valid for the original task too (goals were only added).
    match run.check_plan(domain, problem, &plan) {
        Some(cost) if satisfies(domain, problem, &plan, items) => {
            Ok(Some((plan, cost, PlanSource::Compiled, None)))
        }
        _ => Ok(None),
    }
}

fn review(
    run: &mut Run,
    input: &Input,
    original: Vec<String>,
    original_cost: i64,
) -> Result<Outcome, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let mut ctx = context(domain, problem);
    ctx["plan"] = serde_json::json!(original);
    let plan_text = original.join("\n");
    let req = run.request(
        Mode::ReviewCommonsense,
        &[
            ("domain", &print_domain(domain)),
            ("problem", &print_problem(problem)),
            ("plan", &plan_text),
        ],
        ctx,
    )?;
    let review_sha = req.prompt_sha.clone();
    let (d, p) = (domain.clone(), problem.clone());
    let reply: ReviewReply = match run.ask(&req, move |r: &ReviewReply| {
        for f in &r.feedback {
            feedback_literal_ok(&d, &p, &f.literal)?;
        }
        Ok(())
    }) {
        Ok(r) => r,
        Err(HybridError::Llm(e)) => {
            // The plan is valid but unreviewed: show it, cache nothing.
            let reason = e.to_string();
            run.emit(Event::LlmRejected {
                mode: Mode::ReviewCommonsense.name().into(),
                reason: reason.clone(),
            });
            run.emit(Event::Branch { branch: Branch::ReviewedOk });
            let mut o = outcome(run, Branch::ReviewedOk);
            o.original_plan = original.clone();
            o.plan = original;
            o.cost = Some(original_cost);
            o.validated = true;
            o.warnings.push(format!(
                "the review failed, so the plan is unreviewed and not cached: {reason}"
            ));
            return Ok(o);
        }
        Err(e) => return Err(e),
    };
    let mut items: Vec<Feedback> = Vec::new();
    for (i, f) in reply.feedback.iter().enumerate() {
        if run.ctx.memory.is_rejected(&run.sig, &f.literal) {
            run.log(format!(
                "feedback {} was rejected earlier in this session; not proposed again",
                f.literal
            ));
            continue;
        }
        items.push(Feedback {
            id: format!("f{}", i + 1),
            issue: f.issue.clone(),
            reason: f.reason.clone(),
            literal: f.literal.clone(),
            weight: f.weight,
        });
    }
    let mut o = outcome(run, Branch::ReviewedOk);
    o.original_plan = original.clone();
    if reply.is_good || items.is_empty() {
        run.emit(Event::Branch { branch: Branch::ReviewedOk });
        o.plan = original.clone();
        o.cost = Some(original_cost);
        o.validated = true;
        o.cached = approve_and_cache_plan(run, &original, original_cost, review_sha)?;
        return Ok(o);
    }
    // Branch 3A with feedback: a fixed plan for all of it, then the operator decides per item.
    run.emit(Event::Branch { branch: Branch::ReviewedFixed });
    let Some((fixed, _, fixed_source, _)) = fixed_plan(run, input, &original, &items, true)? else {
        run.log("no valid plan satisfies the feedback; keeping the original plan");
        o.feedback = items;
        o.plan = original.clone();
        o.cost = Some(original_cost);
        o.validated = true;
        return Ok(o);
    };
    let mut accepted: Vec<Feedback> = Vec::new();
    let mut edited = false;
    for f in &items {
        run.emit(Event::FeedbackProposed { feedback: f.clone(), fixed_plan: fixed.clone() });
        let decision = run.ctx.approver.feedback(f, &original, &fixed);
        let who = run.ctx.approver.who();
        run.emit(Event::Approval {
            item: format!("feedback {}", f.id),
            decision: decision.clone(),
            by: who,
        });
        match decision {
            Decision::Accept => accepted.push(f.clone()),
            Decision::Reject => run.ctx.memory.reject(&run.sig, &f.literal),
            Decision::Edit { literal, weight } => {
                if let Err(e) = feedback_literal_ok(domain, problem, &literal) {
                    run.log(format!("edited feedback rejected: {e}"));
                    continue;
                }
                edited = true;
                accepted.push(Feedback { literal, weight, ..f.clone() });
            }
        }
    }
    o.feedback = items.clone();
    if accepted.is_empty() {
        run.log("all feedback rejected; the original plan stands");
        o.plan = original.clone();
        o.cost = Some(original_cost);
        o.validated = true;
        o.cached = approve_and_cache_plan(run, &original, original_cost, review_sha)?;
        o.branch = Branch::ReviewedOk;
        return Ok(o);
    }
    // A subset or an edit needs a plan of its own (from the planner: no second LLM call).
    let final_plan = if accepted.len() == items.len() && !edited {
        run.check_plan(domain, problem, &fixed).map(|c| (fixed.clone(), c, fixed_source))
    } else {
        fixed_plan(run, input, &original, &accepted, false)?.map(|(p, c, s, _)| (p, c, s))
    };
    let Some((plan, cost, source)) = final_plan else {
        run.log("no valid plan satisfies the accepted feedback; keeping the original plan");
        o.plan = original;
        o.cost = Some(original_cost);
        o.validated = true;
        o.branch = Branch::ReviewedOk;
        return Ok(o);
    };
    let who = run.ctx.approver.who();
    let fb: Vec<reply::Feedback> = accepted
        .iter()
        .map(|f| reply::Feedback {
            issue: f.issue.clone(),
            literal: f.literal.clone(),
            reason: f.reason.clone(),
            weight: f.weight,
        })
        .collect();
    o.cached = cache_plan(run, &plan, cost, source, &fb, Some(review_sha), &who)?;
    o.branch = Branch::ReviewedFixed;
    o.plan = plan;
    o.cost = Some(cost);
    o.validated = true;
    Ok(o)
}

/// Asks the approver whether the (reviewed, unchanged) plan may be cached, and caches it if so.
fn approve_and_cache_plan(
    run: &mut Run,
    plan: &[String],
    cost: i64,
    review_sha: String,
) -> Result<bool, HybridError> {
    let decision = run.ctx.approver.plan(plan, Branch::ReviewedOk);
    let who = run.ctx.approver.who();
    run.emit(Event::Approval { item: "plan".into(), decision: decision.clone(), by: who.clone() });
    if decision == Decision::Reject {
        return Ok(false);
    }
    cache_plan(run, plan, cost, PlanSource::Solver, &[], Some(review_sha), &who)
}

fn cache_plan(
    run: &mut Run,
    plan: &[String],
    cost: i64,
    source: PlanSource,
    feedback: &[reply::Feedback],
    prompt_sha: Option<String>,
    who: &str,
) -> Result<bool, HybridError> {
    let Some(cache) = run.ctx.cache else { return Ok(false) };
    let written = cache.store_plan(&KnownPlan {
        signature: run.sig.clone(),
        domain_fp: run.fp.clone(),
        plan: plan.to_vec(),
        cost,
        source,
        review_feedback: feedback
            .iter()
            .map(|f| ReviewNote {
                issue: f.issue.clone(),
                literal: f.literal.clone(),
                reason: f.reason.clone(),
                weight: f.weight,
            })
            .collect(),
        model: run.model(),
        prompt_sha,
        approved_by: who.to_string(),
        approved_at: now_rfc3339(),
        provenance: Provenance::proposed_by(run.ctx.provider.name()),
    })?;
    if written.stored() {
        run.emit(Event::CacheWrite { table: "known_plans".into(), signature: run.sig.clone() });
    }
    Ok(written.stored())
}

fn gap_analysis(run: &mut Run, input: &Input, report: PlanReport) -> Result<Outcome, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let explanation = serde_json::to_value(&report.explanation).unwrap_or_default();
    let expl_text = report.explanation.as_ref().map(|e| e.to_string()).unwrap_or_default();
    let mut ctx = context(domain, problem);
    ctx["explanation"] = explanation.clone();
    let req = run.request(
        Mode::GapAnalysisForDomain,
        &[
            ("domain", &print_domain(domain)),
            ("problem", &print_problem(problem)),
            ("error", "the planner proved the task unsolvable"),
            ("explanation", &expl_text),
        ],
        ctx,
    )?;
    let sha = req.prompt_sha.clone();
    let (d, p) = (domain.clone(), problem.clone());
    // The semantic check: fixes present, applicable, type-correct. (Solvability is checked
    // below, so that a fix that does not help is reported rather than silently retried.)
    let check = move |r: &GapAnalysisReply| -> Result<(), String> {
        match &r.fixes {
            None if !r.missing_actions.is_empty() => Err(format!(
                "the reply names missing action(s) {} but gives no schema: give each as an add-action fix with parameters, precondition and effect",
                r.missing_actions.join(", ")
            )),
            None => Ok(()),
            Some(f) => patch::apply(&d, &p, f).map(|_| ()).map_err(|e| e.to_string()),
        }
    };
    let mut o = outcome(run, Branch::Unsolvable);
    o.explanation = Some(explanation);
    let reply: GapAnalysisReply = match run.ask(&req, check) {
        Ok(r) => r,
        Err(HybridError::Llm(e)) => {
            run.emit(Event::LlmRejected {
                mode: Mode::GapAnalysisForDomain.name().into(),
                reason: e.to_string(),
            });
            run.emit(Event::Branch { branch: Branch::Unsolvable });
            return Ok(o);
        }
        Err(e) => return Err(e),
    };
    let Some(fixes) = reply.fixes.clone().filter(|f| !f.fixes.is_empty()) else {
        run.log("the gap analysis found no fix: truly unsolvable");
        run.emit(Event::Branch { branch: Branch::Unsolvable });
        return Ok(o);
    };
    let key = serde_json::to_string(&fixes).unwrap_or_default();
    if run.ctx.memory.is_rejected(&run.sig, &key) {
        run.log("this fix was rejected earlier in this session; not proposed again");
        run.emit(Event::Branch { branch: Branch::Unsolvable });
        return Ok(o);
    }
    let (d2, p2) = match patch::apply(domain, problem, &fixes) {
        Ok(x) => x,
        Err(e) => {
            run.emit(Event::LlmRejected {
                mode: Mode::GapAnalysisForDomain.name().into(),
                reason: e.to_string(),
            });
            run.emit(Event::Branch { branch: Branch::Unsolvable });
            return Ok(o);
        }
    };
    let options = run.options;
    let r = run.solve(&d2, &p2, &options.search, &options.limits, "repair")?;
    let resolves = r.status == Status::Solved;
    let plan = r.plan_strings();
    let proposal = PatchProposal {
        id: "p1".into(),
        fixes: fixes.clone(),
        rationale: reply.rationale.clone(),
        diff: patch::diff((domain, problem), (&d2, &p2)),
        resolves,
        plan: plan.clone(),
    };
    run.emit(Event::PatchProposed { patch: proposal.clone() });
    o.fixes = vec![proposal.clone()];
    if !resolves {
        run.log(
            "the proposed fix does not make the task solvable; it is not offered as applicable",
        );
        run.emit(Event::Branch { branch: Branch::Unsolvable });
        return Ok(o);
    }
    let decision = run.ctx.approver.patch(&proposal);
    let who = run.ctx.approver.who();
    run.emit(Event::Approval {
        item: "patch p1".into(),
        decision: decision.clone(),
        by: who.clone(),
    });
    if decision == Decision::Reject {
        run.ctx.memory.reject(&run.sig, &key);
        run.emit(Event::Branch { branch: Branch::Unsolvable });
        return Ok(o);
    }
    o.branch = Branch::Repaired;
    o.plan = plan.clone();
    o.cost = r.cost;
    o.validated = true;
    if let Some(cache) = run.ctx.cache {
        let written = cache.store_flaw(&KnownFlaw {
            signature: run.sig.clone(),
            domain_fp: run.fp.clone(),
            fixes: fixes.clone(),
            rationale: reply.rationale.clone(),
            model: run.model(),
            prompt_sha: Some(sha.clone()),
            approved_by: who.clone(),
            approved_at: now_rfc3339(),
            provenance: Provenance::proposed_by(run.ctx.provider.name()),
        })?;
        if written.stored() {
            run.emit(Event::CacheWrite { table: "known_flaws".into(), signature: run.sig.clone() });
            o.cached = true;
        }
    }
    if run.options.review_repaired {
        // The repaired plan is a plan like any other: reviewed on the patched task, and cached
        // for the patched domain only as the operator approves it.
        let patched = Input { domain: d2, problem: p2, label: input.label.clone() };
        review_repaired(run, &patched, &mut o, plan, r.cost.unwrap_or(0))?;
    } else if let Some(cache) = run.ctx.cache {
        let written = cache.store_plan(&KnownPlan {
            signature: run.sig.clone(),
            domain_fp: domain_fingerprint(&d2),
            plan,
            cost: r.cost.unwrap_or(0),
            source: PlanSource::Repaired,
            review_feedback: Vec::new(),
            model: run.model(),
            prompt_sha: Some(sha),
            approved_by: who,
            approved_at: now_rfc3339(),
            provenance: Provenance::proposed_by(run.ctx.provider.name()),
        })?;
        if written.stored() {
            run.emit(Event::CacheWrite { table: "known_plans".into(), signature: run.sig.clone() });
        }
    }
    run.emit(Event::Branch { branch: Branch::Repaired });
    Ok(o)
}

/// Reviews the plan of a repaired (or known-flaw) task on the patched domain and folds the
/// result into `o`: the reviewed plan replaces the repaired one, which becomes the original.
fn review_repaired(
    run: &mut Run,
    patched: &Input,
    o: &mut Outcome,
    plan: Vec<String>,
    cost: i64,
) -> Result<(), HybridError> {
    let saved_fp = std::mem::replace(&mut run.fp, domain_fingerprint(&patched.domain));
    run.nested_review = true;
    let reviewed = review(run, patched, plan.clone(), cost);
    run.nested_review = false;
    run.fp = saved_fp;
    let reviewed = reviewed?;
    o.original_plan = plan;
    o.plan = reviewed.plan;
    o.cost = reviewed.cost;
    o.validated = reviewed.validated;
    o.feedback = reviewed.feedback;
    o.cached |= reviewed.cached;
    o.warnings.extend(reviewed.warnings);
    Ok(())
}

/// The search hit its limits: ask for ordered subgoals, solve them one after the other from the
/// state each reaches, and accept the concatenation only if it validates against the original
/// domain and goal.
fn subgoals(run: &mut Run, input: &Input, report: PlanReport) -> Result<Outcome, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let o = outcome(run, Branch::LimitReached);
    if !run.options.subgoals {
        run.emit(Event::Branch { branch: Branch::LimitReached });
        return Ok(o);
    }
    let mut ctx = context(domain, problem);
    ctx["status"] = serde_json::json!(report.status.as_str());
    let req = run.request(
        Mode::SuggestSubgoals,
        &[
            ("domain", &print_domain(domain)),
            ("problem", &print_problem(problem)),
            ("status", report.status.as_str()),
        ],
        ctx,
    )?;
    let (d, p) = (domain.clone(), problem.clone());
    let reply: SubgoalsReply = match run.ask(&req, move |r: &SubgoalsReply| {
        for s in &r.subgoals {
            feedback_literal_ok(&d, &p, s)?;
        }
        Ok(())
    }) {
        Ok(r) => r,
        Err(HybridError::Llm(e)) => {
            run.emit(Event::LlmRejected {
                mode: Mode::SuggestSubgoals.name().into(),
                reason: e.to_string(),
            });
            run.emit(Event::Branch { branch: Branch::LimitReached });
            return Ok(o);
        }
        Err(e) => return Err(e),
    };
    let mut plan: Vec<String> = Vec::new();
    let mut current = problem.clone();
    let mut stages: Vec<String> = reply.subgoals.clone();
    stages.push(String::new()); // the original goal last
    let options = run.options;
    for goal in stages {
        let mut stage = current.clone();
        if !goal.is_empty() {
            match crate::pddl::parse_condition(&goal) {
                Ok(c) => stage.goal = c,
                Err(_) => continue,
            }
        } else {
            stage.goal = problem.goal.clone();
        }
        let r = run.solve(domain, &stage, &options.search, &options.limits, "subgoal")?;
        if r.status != Status::Solved {
            run.log(format!("subgoal {goal} could not be reached; giving up on subgoals"));
            run.emit(Event::Branch { branch: Branch::LimitReached });
            return Ok(o);
        }
        let steps = r.plan.clone();
        let Some(v) = r.validation.as_ref() else { break };
        let next = crate::pddl::with_initial_state(&current, &v.final_state);
        plan.extend(steps.iter().map(|s| s.to_string()));
        current = next;
    }
    match run.check_plan(domain, problem, &plan) {
        Some(cost) => {
            run.log(format!(
                "the subgoals led to a valid plan of {} steps; reviewing it",
                plan.len()
            ));
            review(run, input, plan, cost)
        }
        None => {
            run.log("the subgoal plan does not validate against the original task");
            run.emit(Event::Branch { branch: Branch::LimitReached });
            Ok(o)
        }
    }
}
