//! A recorded session as inputs for a deterministic re-run: per run, the task, the goal, the
//! LLM exchanges (for the `replay` provider) and the operator's decisions (for the
//! [`RecordedApprover`]), and the outcome to compare against.

use std::collections::VecDeque;

use crate::hybrid::{Approver, Branch, Decision, Event, Feedback, PatchProposal};
use crate::llm::{Exchange, Mode};
use crate::pddl::Plan;

use super::reader::Session;
use super::record::{item_kind, GoalRecord, OutcomeRecord, Record};

/// One decision as recorded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordedDecision {
    /// `feedback f1`, `patch p1`, `plan (7 steps)`.
    pub item: String,
    pub decision: Decision,
}

/// One recorded hybrid-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedRun {
    pub run: u32,
    pub label: String,
    pub domain_path: String,
    pub problem_path: String,
    pub domain_pddl: String,
    pub problem_pddl: String,
    pub goal: GoalRecord,
    /// The loop option the run was recorded with (replayed the same way).
    pub review_repaired: bool,
    pub exchanges: Vec<Exchange>,
    pub decisions: Vec<RecordedDecision>,
    /// Every recorded event of the run (solver progress samples are not recorded).
    pub events: Vec<Event>,
    /// The cache rows the run could read (signature, plans, flaws); `None` in recordings that
    /// predate them (those replay on a fresh cache).
    pub cache_read: Option<CacheRead>,
    /// The recorded outcome, or the recorded failure; `None` when the file ends mid-run.
    pub result: Option<Result<OutcomeRecord, String>>,
}

/// The cache rows a run could read when it started.
#[derive(Clone, Debug, PartialEq)]
pub struct CacheRead {
    pub signature: String,
    pub plans: Vec<crate::cache::KnownPlan>,
    pub flaws: Vec<crate::cache::KnownFlaw>,
}

/// Why a session cannot be replayed.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ReplayError {
    #[error("record of run {run} before that run started")]
    Orphan { run: u32 },
}

/// The exchanges of a run's events: each request paired with the reply that followed it (a
/// request without a reply is a recorded failure).
pub fn exchanges_from_events<'a>(
    _run: u32,
    events: impl IntoIterator<Item = &'a Event>,
    provider: &str,
) -> Result<Vec<Exchange>, ReplayError> {
    let mut out: Vec<Exchange> = Vec::new();
    let mut attempts: std::collections::HashMap<Mode, u32> = Default::default();
    for e in events {
        match e {
            Event::LlmRequest { mode, prompt_sha, prompt } => {
                let mode = *mode;
                let attempt = attempts.entry(mode).or_insert(0);
                *attempt += 1;
                out.push(Exchange {
                    mode,
                    provider: provider.to_string(),
                    model: String::new(),
                    prompt_sha: prompt_sha.clone(),
                    attempt: *attempt,
                    system: String::new(),
                    request: prompt.clone(),
                    response: None,
                    error: Some("no reply recorded".into()),
                    usage: None,
                    millis: 0,
                });
            }
            Event::LlmResponse { mode, model, text, ms } => {
                let mode = *mode;
                if let Some(ex) =
                    out.iter_mut().rev().find(|x| x.mode == mode && x.response.is_none())
                {
                    ex.model = model.clone();
                    ex.response = Some(text.clone());
                    ex.error = None;
                    ex.millis = *ms;
                }
            }
            _ => {}
        }
    }
    Ok(out)
}

/// The runs of a session, in order.
pub fn recorded_runs(session: &Session) -> Result<Vec<RecordedRun>, ReplayError> {
    let mut runs: Vec<RecordedRun> = Vec::new();
    let mut events: Vec<Vec<Event>> = Vec::new();
    let mut recorded: Vec<Vec<Exchange>> = Vec::new();
    let find = |runs: &mut Vec<RecordedRun>, run: u32| runs.iter().position(|r| r.run == run);
    for r in &session.records {
        match r {
            Record::RunStarted {
                run,
                label,
                domain_path,
                problem_path,
                domain_pddl,
                problem_pddl,
                goal,
                review_repaired,
            } => {
                runs.push(RecordedRun {
                    run: *run,
                    label: label.clone(),
                    domain_path: domain_path.clone(),
                    problem_path: problem_path.clone(),
                    domain_pddl: domain_pddl.clone(),
                    problem_pddl: problem_pddl.clone(),
                    goal: goal.clone(),
                    review_repaired: *review_repaired,
                    exchanges: vec![],
                    decisions: vec![],
                    events: vec![],
                    cache_read: None,
                    result: None,
                });
                events.push(vec![]);
                recorded.push(vec![]);
            }
            Record::Llm { run, exchange } => {
                let i = find(&mut runs, *run).ok_or(ReplayError::Orphan { run: *run })?;
                if let Some(ex) = recorded.get_mut(i) {
                    ex.push(exchange.clone());
                }
            }
            Record::CacheRead { run, signature, plans, flaws } => {
                let i = find(&mut runs, *run).ok_or(ReplayError::Orphan { run: *run })?;
                if let Some(r) = runs.get_mut(i) {
                    r.cache_read = Some(CacheRead {
                        signature: signature.clone(),
                        plans: plans.clone(),
                        flaws: flaws.clone(),
                    });
                }
            }
            Record::Event { run, event } => {
                let i = find(&mut runs, *run).ok_or(ReplayError::Orphan { run: *run })?;
                if let Some(ev) = events.get_mut(i) {
                    ev.push(event.clone());
                }
            }
            Record::Decision { run, item, decision } => {
                let i = find(&mut runs, *run).ok_or(ReplayError::Orphan { run: *run })?;
                if let Some(r) = runs.get_mut(i) {
                    r.decisions
                        .push(RecordedDecision { item: item.clone(), decision: decision.clone() });
                }
            }
            Record::Outcome { run, outcome } => {
                let i = find(&mut runs, *run).ok_or(ReplayError::Orphan { run: *run })?;
                if let Some(r) = runs.get_mut(i) {
                    r.result = Some(Ok(outcome.clone()));
                }
            }
            Record::Failed { run, error } => {
                let i = find(&mut runs, *run).ok_or(ReplayError::Orphan { run: *run })?;
                if let Some(r) = runs.get_mut(i) {
                    r.result = Some(Err(error.clone()));
                }
            }
            Record::Header(_) | Record::Input { .. } | Record::Sim { .. } => {}
        }
    }
    // The exchanges as recorded when there are any; else rebuilt from the events.
    for ((r, ev), ex) in runs.iter_mut().zip(events).zip(recorded) {
        r.exchanges = if ex.is_empty() {
            exchanges_from_events(r.run, &ev, &session.header.provider)?
        } else {
            ex
        };
        r.events = ev;
    }
    Ok(runs)
}

/// An [`Approver`] answering from recorded decisions, in order. A request of another kind than
/// the next recorded decision, or one past the end, is a divergence: it is noted and answered
/// with a rejection (which caches nothing).
pub struct RecordedApprover {
    queue: VecDeque<RecordedDecision>,
    asked: usize,
    /// Every divergence seen, in order.
    pub divergences: Vec<String>,
    /// The decisions given, in order: (item kind, decision).
    pub given: Vec<(String, Decision)>,
}

impl RecordedApprover {
    /// An approver that will answer with `decisions`.
    pub fn new(decisions: Vec<RecordedDecision>) -> Self {
        RecordedApprover { queue: decisions.into(), asked: 0, divergences: vec![], given: vec![] }
    }

    /// Recorded decisions never asked for.
    pub fn unused(&self) -> usize {
        self.queue.len()
    }

    fn answer(&mut self, kind: &str, what: String) -> Decision {
        self.asked += 1;
        let d = match self.queue.front() {
            Some(next) if item_kind(&next.item) == kind => {
                self.queue.pop_front().map(|d| d.decision).unwrap_or(Decision::Reject)
            }
            Some(next) => {
                self.divergences.push(format!(
                    "approval {}: the run asked about {what} but the recording answered `{}`",
                    self.asked, next.item
                ));
                Decision::Reject
            }
            None => {
                self.divergences.push(format!(
                    "approval {}: the run asked about {what} but the recording has no more decisions",
                    self.asked
                ));
                Decision::Reject
            }
        };
        self.given.push((kind.to_string(), d.clone()));
        d
    }
}

impl Approver for RecordedApprover {
    fn feedback(&mut self, feedback: &Feedback, _original: &Plan, _fixed: &Plan) -> Decision {
        self.answer("feedback", format!("feedback {}", feedback.id))
    }

    fn patch(&mut self, patch: &PatchProposal) -> Decision {
        self.answer("patch", format!("patch {}", patch.id))
    }

    fn plan(&mut self, plan: &Plan, _branch: Branch) -> Decision {
        self.answer("plan", format!("plan ({} steps)", plan.len()))
    }

    fn who(&self) -> String {
        "replay".into()
    }
}

/// The first difference between a recorded and a replayed outcome, named field by field.
pub fn compare_outcomes(recorded: &OutcomeRecord, replayed: &OutcomeRecord) -> Option<String> {
    if recorded.branch != replayed.branch {
        return Some(format!("branch: recorded {}, replayed {}", recorded.branch, replayed.branch));
    }
    if recorded.plan != replayed.plan {
        let i = recorded.plan.iter().zip(&replayed.plan).position(|(a, b)| a != b);
        return Some(match i {
            Some(i) => format!(
                "plan step {}: recorded {}, replayed {}",
                i + 1,
                recorded.plan.get(i).map(|s| s.to_string()).unwrap_or_default(),
                replayed.plan.get(i).map(|s| s.to_string()).unwrap_or_default()
            ),
            None => format!(
                "plan length: recorded {}, replayed {}",
                recorded.plan.len(),
                replayed.plan.len()
            ),
        });
    }
    if recorded.validated != replayed.validated {
        return Some(format!(
            "validated: recorded {}, replayed {}",
            recorded.validated, replayed.validated
        ));
    }
    if recorded.cost != replayed.cost {
        return Some(format!("cost: recorded {:?}, replayed {:?}", recorded.cost, replayed.cost));
    }
    if recorded.llm_calls != replayed.llm_calls {
        return Some(format!(
            "LLM calls: recorded {}, replayed {}",
            recorded.llm_calls, replayed.llm_calls
        ));
    }
    if recorded.cache_hit != replayed.cache_hit {
        return Some(format!(
            "cache hit: recorded {}, replayed {}",
            recorded.cache_hit, replayed.cache_hit
        ));
    }
    if recorded.feedback != replayed.feedback {
        return Some(format!(
            "feedback: recorded {:?}, replayed {:?}",
            recorded.feedback, replayed.feedback
        ));
    }
    if recorded.fixes != replayed.fixes {
        return Some(format!(
            "fixes: recorded {:?}, replayed {:?}",
            recorded.fixes, replayed.fixes
        ));
    }
    None
}

/// An event with what legitimately differs between a recording and its replay blanked out:
/// durations, who approved, and prompt text (an edited template changes the prompt while the
/// recorded reply still answers it; counted as a prompt mismatch instead).
fn comparable(e: &Event) -> Event {
    let mut e = e.clone();
    match &mut e {
        Event::SolverFinished { ms, .. } => *ms = 0,
        Event::LlmResponse { ms, .. } => *ms = 0,
        Event::LlmRequest { prompt, prompt_sha, .. } => {
            prompt.clear();
            prompt_sha.clear();
        }
        Event::Approval { by, .. } => by.clear(),
        _ => {}
    }
    e
}

/// The first difference between the recorded and the replayed events of a run (solver progress
/// samples are not recorded and not compared).
pub fn compare_events(recorded: &[Event], replayed: &[Event]) -> Option<String> {
    let replayed: Vec<&Event> =
        replayed.iter().filter(|e| !matches!(e, Event::SolverProgress { .. })).collect();
    let recorded: Vec<&Event> =
        recorded.iter().filter(|e| !matches!(e, Event::SolverProgress { .. })).collect();
    let show = |e: &Event| {
        crate::pddl::input::echo_at(&serde_json::to_string(&comparable(e)).unwrap_or_default(), 300)
    };
    for (i, (a, b)) in recorded.iter().zip(&replayed).enumerate() {
        if comparable(a) != comparable(b) {
            return Some(format!("event {}: recorded {}, replayed {}", i + 1, show(a), show(b)));
        }
    }
    match recorded.len().cmp(&replayed.len()) {
        std::cmp::Ordering::Equal => None,
        std::cmp::Ordering::Less => Some(format!(
            "event {}: the recording ends, the replay goes on with {}",
            recorded.len() + 1,
            replayed.get(recorded.len()).map(|e| show(e)).unwrap_or_default()
        )),
        std::cmp::Ordering::Greater => Some(format!(
            "event {}: the replay ends, the recording goes on with {}",
            replayed.len() + 1,
            recorded.get(replayed.len()).map(|e| show(e)).unwrap_or_default()
        )),
    }
}

/// Makes `cache` hold exactly the rows the run read for its signature.
fn seed_cache(cache: &crate::cache::Cache, read: &CacheRead) -> Result<(), String> {
    cache.delete(&read.signature).map_err(|e| e.to_string())?;
    for p in &read.plans {
        cache.put_plan(p).map_err(|e| e.to_string())?;
    }
    for f in &read.flaws {
        cache.put_flaw(f).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The `replay` provider for a whole session: every run's exchanges, in order.
pub fn replay_provider(
    session: &Session,
) -> Result<crate::llm::replay::ReplayProvider, ReplayError> {
    let exchanges = recorded_runs(session)?.into_iter().flat_map(|r| r.exchanges).collect();
    Ok(crate::llm::replay::ReplayProvider::new(exchanges))
}

/// The goal condition of confirmed goal atoms.
pub fn goal_condition(atoms: &[String]) -> Result<crate::pddl::Condition, String> {
    let items = atoms
        .iter()
        .map(|a| {
            crate::pddl::parse_condition(a).map_err(|e| format!("goal atom {a}: {}", e.message))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(crate::pddl::Condition::And(items))
}

/// The first difference between the recording and the replay.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("run {run} ({label}): {what}")]
pub struct Divergence {
    pub run: u32,
    pub label: String,
    pub what: String,
}

/// One replayed run that matched.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayedRun {
    pub run: u32,
    pub label: String,
    /// The outcome (equal to the recorded one), or the recorded failure that recurred.
    pub result: Result<OutcomeRecord, String>,
    /// Prompts that hashed differently from the recording (edited templates): not a divergence,
    /// since the replies are the recorded ones, but worth a warning.
    pub prompt_mismatches: usize,
    /// False when the recording ends before the run's outcome (nothing to compare).
    pub complete: bool,
}

/// What a replay needs besides the session.
pub struct ReplayContext<'a> {
    /// The isolated cache the runs share; before each run it is made to hold the rows the run
    /// read when recorded (a fresh one for recordings that predate those records).
    pub cache: Option<&'a crate::cache::Cache>,
    pub options: crate::hybrid::Options,
    /// Sees every event of every run (the `--tui` view, progress printing).
    pub events: &'a mut dyn FnMut(u32, &Event),
    /// Sees every approval question and the recorded answer, before the loop gets it.
    pub on_decision: Option<&'a mut DecisionHook>,
}

/// Sees each approval question of a run and the recorded answer.
pub type DecisionHook = dyn FnMut(u32, Asked, &Decision) + Send;

/// An approval question, as the loop asked it.
#[derive(Clone, Copy, Debug)]
pub enum Asked<'x> {
    Feedback { feedback: &'x Feedback, original: &'x Plan, fixed: &'x Plan },
    Patch { patch: &'x PatchProposal },
    Plan { plan: &'x Plan, branch: Branch },
}

/// The recorded approver with a hook that sees each question and answer.
struct Observed<'x, 'h> {
    inner: &'x mut RecordedApprover,
    run: u32,
    hook: &'x mut (dyn FnMut(u32, Asked, &Decision) + Send + 'h),
}

impl Approver for Observed<'_, '_> {
    fn feedback(&mut self, feedback: &Feedback, original: &Plan, fixed: &Plan) -> Decision {
        let d = self.inner.feedback(feedback, original, fixed);
        (self.hook)(self.run, Asked::Feedback { feedback, original, fixed }, &d);
        d
    }
    fn patch(&mut self, patch: &PatchProposal) -> Decision {
        let d = self.inner.patch(patch);
        (self.hook)(self.run, Asked::Patch { patch }, &d);
        d
    }
    fn plan(&mut self, plan: &Plan, branch: Branch) -> Decision {
        let d = self.inner.plan(plan, branch);
        (self.hook)(self.run, Asked::Plan { plan, branch }, &d);
        d
    }
    fn who(&self) -> String {
        self.inner.who()
    }
}

fn load_task(run: &RecordedRun) -> Result<(crate::pddl::Domain, crate::pddl::Problem), String> {
    use crate::pddl::load::{load_sources, SourceFile};
    let d = SourceFile::from_bytes(run.domain_path.as_ref(), run.domain_pddl.clone().into_bytes());
    let p =
        SourceFile::from_bytes(run.problem_path.as_ref(), run.problem_pddl.clone().into_bytes());
    let (domain, mut problem) = load_sources(&d, &p).map_err(|e| e.to_string())?;
    if let GoalRecord::Atoms { atoms, .. } = &run.goal {
        problem.goal = goal_condition(atoms)?;
    }
    Ok((domain, problem))
}

/// Re-runs one recorded run with the replay provider and the recorded decisions, and compares.
pub fn replay_run(
    run: &RecordedRun,
    memory: &mut crate::hybrid::Memory,
    ctx: &mut ReplayContext,
) -> Result<ReplayedRun, Divergence> {
    use crate::hybrid::{get_plan, Context, Input};
    let diverge = |what: String| Divergence { run: run.run, label: run.label.clone(), what };
    let (domain, problem) =
        load_task(run).map_err(|e| diverge(format!("the recorded task: {e}")))?;
    // In recorded order; a request of another mode than the next recorded one fails.
    let provider = crate::llm::replay::ReplayProvider::new(run.exchanges.clone());
    let mut recorded = RecordedApprover::new(run.decisions.clone());
    if let (Some(read), Some(cache)) = (&run.cache_read, ctx.cache) {
        seed_cache(cache, read)
            .map_err(|e| diverge(format!("rebuilding the recorded cache: {e}")))?;
    }
    let run_no = run.run;
    let events = &mut *ctx.events;
    let mut seen: Vec<Event> = Vec::new();
    let mut sink = |e: &Event| {
        if !matches!(e, Event::SolverProgress { .. }) {
            seen.push(e.clone());
        }
        events(run_no, e)
    };
    let result = {
        let mut observed;
        let approver: &mut dyn Approver = match ctx.on_decision.as_mut() {
            Some(hook) => {
                observed = Observed { inner: &mut recorded, run: run_no, hook: &mut **hook };
                &mut observed
            }
            None => &mut recorded,
        };
        let mut hctx = Context {
            provider: &provider,
            cache: ctx.cache,
            approver,
            events: &mut sink,
            cancel: crate::search::CancelToken::new(),
            memory: std::mem::take(memory),
        };
        let input = Input { domain, problem, label: run.label.clone() };
        let options =
            crate::hybrid::Options { review_repaired: run.review_repaired, ..ctx.options.clone() };
        let r = get_plan(&input, &options, &mut hctx);
        *memory = std::mem::take(&mut hctx.memory);
        r
    };
    if let Some(d) = recorded.divergences.first() {
        return Err(diverge(d.clone()));
    }
    if run.result.is_some() {
        if let Some(d) = compare_events(&run.events, &seen) {
            return Err(diverge(d));
        }
    }
    let replayed = result.map(|o| OutcomeRecord::from_outcome(&o)).map_err(|e| e.to_string());
    let mismatches = provider.prompt_mismatches().len();
    let Some(expected) = &run.result else {
        return Ok(ReplayedRun {
            run: run.run,
            label: run.label.clone(),
            result: replayed,
            prompt_mismatches: mismatches,
            complete: false,
        });
    };
    match (expected, &replayed) {
        (Ok(a), Ok(b)) => {
            if let Some(d) = compare_outcomes(a, b) {
                return Err(diverge(d));
            }
        }
        (Ok(_), Err(e)) => {
            return Err(diverge(format!("the recording succeeded, the replay failed: {e}")))
        }
        (Err(e), Ok(o)) => {
            return Err(diverge(format!(
                "the recording failed ({e}), the replay succeeded ({})",
                o.branch
            )))
        }
        (Err(_), Err(_)) => {}
    }
    if recorded.unused() > 0 {
        return Err(diverge(format!(
            "{} recorded decision(s) were never asked for",
            recorded.unused()
        )));
    }
    if provider.remaining() > 0 {
        return Err(diverge(format!(
            "{} recorded LLM exchange(s) were never requested",
            provider.remaining()
        )));
    }
    Ok(ReplayedRun {
        run: run.run,
        label: run.label.clone(),
        result: replayed,
        prompt_mismatches: mismatches,
        complete: true,
    })
}

/// Replays every run of `session` in order; stops at the first divergence.
pub fn replay_session(
    session: &Session,
    ctx: &mut ReplayContext,
) -> Result<Vec<ReplayedRun>, Divergence> {
    let runs = recorded_runs(session).map_err(|e| Divergence {
        run: 0,
        label: session.path.display().to_string(),
        what: e.to_string(),
    })?;
    let mut memory = crate::hybrid::Memory::default();
    let mut out = Vec::new();
    for run in &runs {
        out.push(replay_run(run, &mut memory, ctx)?);
    }
    Ok(out)
}
