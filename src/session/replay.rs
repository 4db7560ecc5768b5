//! A recorded session as inputs for a deterministic re-run: per run, the task, the goal, the
//! LLM exchanges (for the `replay` provider) and the operator's decisions (for the
//! [`RecordedApprover`]), and the outcome to compare against.

use std::collections::VecDeque;

use crate::hybrid::{Approver, Branch, Decision, Event, Feedback, PatchProposal};
use crate::llm::{Exchange, Mode};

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
    pub exchanges: Vec<Exchange>,
    pub decisions: Vec<RecordedDecision>,
    /// The recorded outcome, or the recorded failure; `None` when the file ends mid-run.
    pub result: Option<Result<OutcomeRecord, String>>,
}

/// Why a session cannot be replayed.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ReplayError {
    #[error("record of run {run} before that run started")]
    Orphan { run: u32 },
    #[error("run {run}: unknown LLM mode `{mode}` in the recording")]
    UnknownMode { run: u32, mode: String },
}

fn mode_of(run: u32, s: &str) -> Result<Mode, ReplayError> {
    Mode::from_name(s)
        .or_else(|| Mode::from_name(&s.to_ascii_lowercase()))
        .or_else(|| Mode::from_name(&s.to_ascii_lowercase().replace('_', "-")))
        .ok_or_else(|| ReplayError::UnknownMode { run, mode: s.to_string() })
}

/// The exchanges of a run's events: each request paired with the reply that followed it (a
/// request without a reply is a recorded failure).
pub fn exchanges_from_events<'a>(
    run: u32,
    events: impl IntoIterator<Item = &'a Event>,
    provider: &str,
) -> Result<Vec<Exchange>, ReplayError> {
    let mut out: Vec<Exchange> = Vec::new();
    let mut attempts: std::collections::HashMap<Mode, u32> = Default::default();
    for e in events {
        match e {
            Event::LlmRequest { mode, prompt_sha, prompt } => {
                let mode = mode_of(run, mode)?;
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
                let mode = mode_of(run, mode)?;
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
            } => {
                runs.push(RecordedRun {
                    run: *run,
                    label: label.clone(),
                    domain_path: domain_path.clone(),
                    problem_path: problem_path.clone(),
                    domain_pddl: domain_pddl.clone(),
                    problem_pddl: problem_pddl.clone(),
                    goal: goal.clone(),
                    exchanges: vec![],
                    decisions: vec![],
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
    for ((r, ev), ex) in runs.iter_mut().zip(events.iter()).zip(recorded) {
        r.exchanges = if ex.is_empty() {
            exchanges_from_events(r.run, ev, &session.header.provider)?
        } else {
            ex
        };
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
    fn feedback(
        &mut self,
        feedback: &Feedback,
        _original: &[String],
        _fixed: &[String],
    ) -> Decision {
        self.answer("feedback", format!("feedback {}", feedback.id))
    }

    fn patch(&mut self, patch: &PatchProposal) -> Decision {
        self.answer("patch", format!("patch {}", patch.id))
    }

    fn plan(&mut self, plan: &[String], _branch: Branch) -> Decision {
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
                recorded.plan.get(i).map(String::as_str).unwrap_or(""),
                replayed.plan.get(i).map(String::as_str).unwrap_or("")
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

/// The `replay` provider for a whole session: every run's exchanges, in order.
pub fn replay_provider(
    session: &Session,
) -> Result<crate::llm::replay::ReplayProvider, ReplayError> {
    let exchanges = recorded_runs(session)?.into_iter().flat_map(|r| r.exchanges).collect();
    Ok(crate::llm::replay::ReplayProvider::new(exchanges))
}
