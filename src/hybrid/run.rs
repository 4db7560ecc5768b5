//! GetPlan: the seed's Algorithm 1, with every answer validated and every cache write approved.
//!
//! This file holds the loop's state ([`Run`]), the helpers every branch is built on and the
//! dispatch; the branches live beside it: [`cached`](super::cached) (known plans and known
//! flaws), [`review`](super::review) (commonsense review and fixed plans),
//! [`repair`](super::repair) (gap analysis of an unsolvable task) and
//! [`subgoals`](super::subgoals) (a search that hit its limits). A branch returns a
//! [`Verdict`]; [`Run::finish`] turns it into the [`Outcome`] and emits the one
//! [`Event::Branch`] the run reports, so the event and the outcome cannot disagree.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use serde::Serialize;

use super::events::{Anytime, Approver, Branch, Event, Feedback, PatchProposal, SearchKind};
use super::signature::{domain_fingerprint, problem_signature};
use super::{cached, repair, review, subgoals};
use crate::cache::{
    now_rfc3339, Cache, CacheError, EntryKind, KnownFlaw, KnownPlan, PlanSource, Provenance,
};
use crate::llm::reply;
use crate::llm::{complete_typed_logged, Exchange, LlmError, LlmRequest, Mode, Provider};
use crate::pddl::printer::{print_domain, print_problem};
use crate::pddl::{Domain, Problem};
use crate::planner::{self, PlanOptions, PlanReport, RunControl, Status};
use crate::search::{CancelToken, Limits, SearchConfig};
use crate::validate::{self, Plan};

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
    /// Ask for subgoals when the first search (and its satisficing fallback) hits its limits.
    pub subgoals: bool,
    /// The search of each subgoal stage (satisficing: a stage needs a plan, not the cheapest).
    pub subgoal_search: SearchConfig,
    /// Review a repaired plan for commonsense omissions too (the seed's SolveAndCache does
    /// not: its repaired microwave plan leaves the door open).
    pub review_repaired: bool,
    /// The whole run ends by then: each search gets at most what is left (an optimal search
    /// that may hand over to the satisficing planner a third of it, the fallback three
    /// quarters of the rest, so the review keeps a share); `None`: only the per-search limits.
    pub deadline: Option<Instant>,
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
            subgoal_search: SearchConfig::default(),
            review_repaired: true,
            deadline: None,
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
    /// Forgets a rejection, so the item is proposed again (the operator reconsidered).
    pub fn forget(&mut self, signature: &str, item: &str) -> bool {
        self.rejected.remove(&Memory::key(signature, item))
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
    pub plan: Plan,
    pub cost: Option<i64>,
    /// Which search found the final plan: `optimal`, or `satisficing` when the optimal search
    /// ran out and the anytime satisficing planner took over (or the plan joins subgoal
    /// stages); `None` when no search of this run found it (a cached or LLM-written plan).
    pub search: Option<SearchKind>,
    /// The anytime fallback's first and final cost, when it improved on its first plan.
    pub anytime: Option<Anytime>,
    pub validated: bool,
    pub llm_calls: u32,
    pub cache_hit: bool,
    /// The plan the classical solver found first, when it found one.
    pub original_plan: Plan,
    /// Why the task is unsolvable (JSON of the planner's explanation).
    pub explanation: Option<serde_json::Value>,
    /// True when an approved result was written to a cache.
    pub cached: bool,
    /// What went wrong on the way without stopping the loop (e.g. a review that failed: the
    /// plan is valid but unreviewed, so it is shown and not cached).
    pub warnings: Vec<String>,
    /// The provider failed where the branch needed it (the gap analysis's call errored), so an
    /// `unsolvable` outcome is not a proof that no fix exists.
    pub provider_failed: bool,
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
    /// A value the loop sends to the model (or uses as a key) could not be encoded as JSON.
    #[error("cannot encode {what} as JSON: {source}")]
    Encode {
        what: &'static str,
        #[source]
        source: serde_json::Error,
    },
}

/// Encodes `value` as JSON, naming `what` on failure (nothing is silently sent as `""`).
pub(super) fn to_json<T: Serialize + ?Sized>(
    what: &'static str,
    value: &T,
) -> Result<serde_json::Value, HybridError> {
    serde_json::to_value(value).map_err(|source| HybridError::Encode { what, source })
}

/// Like [`to_json`], as text (`pretty` for prompts).
pub(super) fn to_json_text<T: Serialize + ?Sized>(
    what: &'static str,
    value: &T,
    pretty: bool,
) -> Result<String, HybridError> {
    let r = if pretty { serde_json::to_string_pretty(value) } else { serde_json::to_string(value) };
    r.map_err(|source| HybridError::Encode { what, source })
}

/// What a branch decided; [`Run::finish`] turns it into the [`Outcome`].
#[derive(Debug)]
pub(super) struct Verdict {
    pub branch: Branch,
    /// The final validated plan and its cost.
    pub plan: Option<(Plan, i64)>,
    pub original_plan: Plan,
    pub feedback: Vec<Feedback>,
    pub fixes: Vec<PatchProposal>,
    pub explanation: Option<serde_json::Value>,
    pub cache_hit: bool,
    pub cached: bool,
    pub warnings: Vec<String>,
    /// See [`Outcome::provider_failed`].
    pub provider_failed: bool,
}

impl Verdict {
    pub fn new(branch: Branch) -> Verdict {
        Verdict {
            branch,
            plan: None,
            original_plan: Plan::default(),
            feedback: Vec::new(),
            fixes: Vec::new(),
            explanation: None,
            cache_hit: false,
            cached: false,
            warnings: Vec::new(),
            provider_failed: false,
        }
    }

    /// The verdict with a validated plan.
    pub fn with_plan(mut self, plan: Plan, cost: i64) -> Verdict {
        self.plan = Some((plan, cost));
        self
    }
}

/// The model gave no usable reply (already reported as [`Event::LlmRejected`]).
#[derive(Debug)]
pub(super) struct Unanswered {
    pub reason: String,
}

/// The state of one GetPlan run, shared by the branches.
pub(super) struct Run<'a, 'b> {
    pub ctx: &'b mut Context<'a>,
    pub options: &'b Options,
    pub sig: String,
    pub fp: String,
    llm_calls: u32,
    exchanges: Vec<Exchange>,
    /// Every plan a solver run of this run found, and how (the final plan's search is looked
    /// up here).
    found: Vec<Found>,
    /// Why a cache write failed (the result is kept and shown, with one warning).
    cache_failure: Option<String>,
}

/// A plan a solver run found, and which search found it.
struct Found {
    plan: Plan,
    search: SearchKind,
    anytime: Option<Anytime>,
}

/// The model's view of a task: both files in canonical PDDL.
pub(super) fn context(domain: &Domain, problem: &Problem) -> serde_json::Value {
    serde_json::json!({
        "domain": print_domain(domain),
        "problem": print_problem(problem),
    })
}

impl<'a, 'b> Run<'a, 'b> {
    pub fn emit(&mut self, e: Event) {
        (self.ctx.events)(&e);
    }

    pub fn log(&mut self, message: impl Into<String>) {
        self.emit(Event::Log { message: message.into() });
    }

    /// Turns a branch's verdict into the run's outcome and reports the branch (the only place
    /// either is done).
    fn finish(&mut self, v: Verdict) -> Outcome {
        self.emit(Event::Branch { branch: v.branch });
        let (plan, cost) = match v.plan {
            Some((plan, cost)) => (plan, Some(cost)),
            None => (Plan::default(), None),
        };
        let found = cost.and_then(|_| self.found.iter().rev().find(|f| f.plan == plan));
        let (search, anytime) = found.map_or((None, None), |f| (Some(f.search), f.anytime));
        Outcome {
            branch: v.branch,
            feedback: v.feedback,
            fixes: v.fixes,
            validated: cost.is_some(),
            plan,
            cost,
            search,
            anytime,
            llm_calls: self.llm_calls,
            cache_hit: v.cache_hit,
            original_plan: v.original_plan,
            explanation: v.explanation,
            cached: v.cached && self.cache_failure.is_none(),
            warnings: {
                let mut w = v.warnings;
                if let Some(why) = self.cache_failure.take() {
                    w.push(format!("the result was not cached: {why}"));
                }
                w
            },
            provider_failed: v.provider_failed,
            signature: self.sig.clone(),
            domain_fp: self.fp.clone(),
            exchanges: std::mem::take(&mut self.exchanges),
        }
    }

    /// One solver run, reported as events. An optimal search that reaches its limit hands
    /// over to the satisficing planner, anytime, within the same limits (see
    /// [`Run::satisficing_fallback`]).
    pub fn solve(
        &mut self,
        domain: &Domain,
        problem: &Problem,
        search: &SearchConfig,
        limits: &Limits,
        purpose: &str,
    ) -> Result<PlanReport, HybridError> {
        // An optimal search that may hand over gets a third of what is left; its fallback
        // three quarters of the rest (a first satisficing plan is what a short budget needs
        // most); the review and the fixed plan keep the remainder.
        let first = self.within(limits, if search.is_optimal() { 1.0 / 3.0 } else { 1.0 });
        let mut report = self.search_once(domain, problem, search, &first, purpose, None)?;
        let mut kind =
            if search.is_optimal() { SearchKind::Optimal } else { SearchKind::Satisficing };
        let mut anytime = None;
        if let Some(fallback) = fallback_search(search, &report, &self.ctx.cancel) {
            let rest = self.within(limits, 0.75);
            (report, anytime) =
                self.satisficing_fallback(domain, problem, &fallback, &rest, purpose)?;
            kind = SearchKind::Satisficing;
        }
        if report.status == Status::Solved {
            self.found.push(Found { plan: report.plan.clone(), search: kind, anytime });
        }
        Ok(report)
    }

    /// `limits` cut to `share` of what is left before the deadline.
    fn within(&self, limits: &Limits, share: f64) -> Limits {
        let Some(deadline) = self.options.deadline else { return limits.clone() };
        let left = deadline.saturating_duration_since(Instant::now()).mul_f64(share);
        Limits { time: Some(limits.time.map_or(left, |t| t.min(left))), ..limits.clone() }
    }

    /// True once the deadline has passed.
    pub fn out_of_time(&self) -> bool {
        self.options.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// The optimal search ran out: the satisficing planner, made anytime (a first plan, then
    /// weighted-A* restarts that keep the cheapest), gets the same limits. Returns its report
    /// and, when it improved on its first plan, the first and final cost.
    fn satisficing_fallback(
        &mut self,
        domain: &Domain,
        problem: &Problem,
        search: &SearchConfig,
        limits: &Limits,
        purpose: &str,
    ) -> Result<(PlanReport, Option<Anytime>), HybridError> {
        self.log(format!(
            "the optimal search reached its limit ({purpose}); falling back to the satisficing \
             planner ({}, anytime) within the same limits",
            planner::describe(search)
        ));
        let mut costs = Vec::new();
        let report =
            self.search_once(domain, problem, search, limits, purpose, Some(&mut costs))?;
        let anytime = match (costs.first(), costs.last()) {
            (Some(&first), Some(&last)) if costs.len() > 1 => {
                self.log(format!(
                    "anytime search: first plan cost {first}, final {last} after {} \
                     improvement(s)",
                    costs.len() - 1
                ));
                Some(Anytime { first_cost: first, final_cost: last, improvements: costs.len() - 1 })
            }
            _ => None,
        };
        Ok((report, anytime))
    }

    /// One planner call, reported as events; with `improvements`, the search is anytime and
    /// the cost of each better plan is pushed there.
    fn search_once(
        &mut self,
        domain: &Domain,
        problem: &Problem,
        search: &SearchConfig,
        limits: &Limits,
        purpose: &str,
        improvements: Option<&mut Vec<i64>>,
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
        let report = match improvements {
            None => planner::plan(domain, problem, &options, &cancel, &mut progress)?,
            Some(costs) => {
                let mut on_improvement = |i: &crate::search::anytime::Improvement| {
                    costs.push(i.cost.min(i64::MAX as u64) as i64)
                };
                let mut control =
                    RunControl { on_improvement: Some(&mut on_improvement), ..Default::default() };
                planner::plan_phased(
                    domain,
                    problem,
                    &options,
                    &mut control,
                    &cancel,
                    &mut progress,
                )?
            }
        };
        self.emit(Event::SolverFinished {
            status: report.status,
            cost: report.cost.map(|c| c.max(0) as u64),
            plan_len: report.plan.len(),
            expanded: report.expanded,
            ms: report.total_ms as u64,
        });
        if report.status == Status::Solved {
            self.emit(Event::Validation {
                plan: report.plan.clone(),
                valid: true,
                detail: format!("valid, cost {}", report.cost.unwrap_or(0)),
            });
        }
        Ok(report)
    }

    /// Records that `plan` (one no single solver run returned, e.g. joined subgoal stages)
    /// was found by `search`.
    pub fn found_by(&mut self, plan: &Plan, search: SearchKind) {
        self.found.push(Found { plan: plan.clone(), search, anytime: None });
    }

    /// Validates a plan; emits the result.
    pub fn check_plan(&mut self, domain: &Domain, problem: &Problem, plan: &Plan) -> Option<i64> {
        let v = validate::validate(domain, problem, plan);
        let detail = match &v.failure {
            None => format!("valid, cost {}", v.metric),
            Some(f) => match f.step {
                Some(s) => format!("step {s}: {}", f.reason),
                None => f.reason.clone(),
            },
        };
        self.emit(Event::Validation { plan: plan.clone(), valid: v.valid, detail });
        v.valid.then_some(v.metric)
    }

    /// Renders the prompt of `mode` and reports the request.
    pub fn request(
        &mut self,
        mode: Mode,
        vars: &[(&str, &str)],
        context: serde_json::Value,
    ) -> Result<LlmRequest, HybridError> {
        let rendered = crate::llm::prompt::render(mode, vars).map_err(LlmError::from)?;
        let mut req = rendered.request();
        req.context = context;
        self.emit(Event::LlmRequest {
            mode,
            prompt_sha: req.prompt_sha.clone(),
            prompt: req.prompt.clone(),
        });
        Ok(req)
    }

    /// One typed LLM call with a semantic check; records exchanges and events.
    ///
    /// An error means the model gave no usable reply: the failure was already reported (see
    /// [`Run::llm_failed`]) and the branch goes on without it.
    pub fn ask<T, C>(&mut self, req: &LlmRequest, check: C) -> Result<T, Unanswered>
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
                        mode: ex.mode,
                        model: ex.model.clone(),
                        text: text.clone(),
                        ms: ex.millis,
                    };
                    (self.ctx.events)(&e);
                }
                (None, Some(err)) => {
                    let e = Event::LlmRejected { mode: ex.mode, reason: err.clone() };
                    (self.ctx.events)(&e);
                }
                (None, None) => {}
            }
        }
        self.exchanges.extend(log);
        match r {
            Ok(reply) => Ok(reply),
            Err(e) => {
                let reason = e.to_string();
                self.llm_failed(req.mode, &reason);
                Err(Unanswered { reason })
            }
        }
    }

    /// Reports a model answer the loop could not use (every LLM failure passes here).
    pub fn llm_failed(&mut self, mode: Mode, reason: &str) {
        self.emit(Event::LlmRejected { mode, reason: reason.to_string() });
    }

    pub fn model(&self) -> Option<String> {
        Some(format!("{}:{}", self.ctx.provider.name(), self.ctx.provider.model()))
    }

    /// A known-plans row for this run's signature and domain, approved by nobody yet; callers
    /// override what differs with struct-update syntax.
    pub fn known_plan(&self, plan: &Plan, cost: i64, source: PlanSource) -> KnownPlan {
        KnownPlan {
            signature: self.sig.clone(),
            domain_fp: self.fp.clone(),
            plan: plan.clone(),
            cost,
            source,
            review_feedback: Vec::new(),
            model: self.model(),
            prompt_sha: None,
            approved_by: String::new(),
            approved_at: now_rfc3339(),
            provenance: Provenance::proposed_by(self.ctx.provider.name()),
        }
    }

    /// Writes an approved plan to the cache, if there is one; `Ok(true)` when it is stored (a
    /// store that cannot be written leaves a warning instead, see `Cache::store_plan`).
    pub fn cache_plan(&mut self, row: KnownPlan) -> Result<bool, HybridError> {
        Ok(self.write_cache(EntryKind::Plan, |c| c.store_plan(&row).map(|s| s.stored())))
    }

    /// Writes an approved domain fix to the cache, if there is one; `Ok(true)` when stored.
    pub fn cache_flaw(&mut self, row: KnownFlaw) -> Result<bool, HybridError> {
        Ok(self.write_cache(EntryKind::Flaw, |c| c.store_flaw(&row).map(|s| s.stored())))
    }

    /// Writes to the cache and emits the write. A store that cannot be written (server gone,
    /// read-only file) reports it through `Cache::take_warnings`; any other failed write keeps the finished result: it is
    /// remembered for one warning on the outcome (naming "permission denied" when that is the
    /// cause) and reported as `false`.
    fn write_cache(
        &mut self,
        kind: EntryKind,
        write: impl FnOnce(&crate::cache::Cache) -> Result<bool, crate::cache::CacheError>,
    ) -> bool {
        let Some(cache) = self.ctx.cache else { return false };
        match write(cache) {
            // Not stored: the store could not be written and left its own warning.
            Ok(false) => false,
            Ok(true) => {
                self.emit(Event::CacheWrite { table: kind, signature: self.sig.clone() });
                true
            }
            Err(e) => {
                let text = e.to_string();
                let lower = text.to_ascii_lowercase();
                let why = if lower.contains("readonly")
                    || lower.contains("read-only")
                    || lower.contains("permission denied")
                {
                    format!("permission denied ({text})")
                } else {
                    text
                };
                self.log(format!("writing {} failed: {why}", kind.table()));
                self.cache_failure.get_or_insert(why);
                false
            }
        }
    }
}

/// An optimal search that runs out of time hands over to the satisficing default.
fn fallback_search(
    search: &SearchConfig,
    report: &PlanReport,
    cancel: &CancelToken,
) -> Option<SearchConfig> {
    (search.is_optimal() && report.status == Status::Limit && !cancel.is_cancelled())
        .then(SearchConfig::default)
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
        found: Vec::new(),
        cache_failure: None,
    };
    run.emit(Event::Signature { signature: sig, domain_fp: fp });
    let verdict = dispatch(&mut run, input)?;
    let cache = run.ctx.cache;
    let mut out = run.finish(verdict);
    if let Some(cache) = cache {
        // Reads and writes the store could not make (server gone, read-only file): the loop ran
        // as without a cache for them, and says so once each.
        out.warnings.extend(cache.take_warnings());
    }
    Ok(out)
}

/// Picks the branch: the caches first, then the classical solver, then by its status.
fn dispatch(run: &mut Run, input: &Input) -> Result<Verdict, HybridError> {
    if let Some(v) = cached::lookup(run, input)? {
        return Ok(v);
    }
    let (domain, problem) = (&input.domain, &input.problem);
    let options = run.options;
    let report = run.solve(domain, problem, &options.search, &options.limits, "initial")?;
    match report.status {
        Status::Solved => {
            let cost = report.cost.unwrap_or(0);
            review::review(run, input, report.plan.clone(), cost)
        }
        Status::Unsolvable => repair::gap_analysis(run, input, report),
        Status::Exhausted | Status::Limit => subgoals::subgoals(run, input, report),
    }
}
