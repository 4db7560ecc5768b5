//! The runtime: a tokio loop merging the terminal's event stream, a tick and the background
//! work's channel into [`Msg`]s, feeding them to `update`, carrying out the returned
//! [`Command`]s off the UI thread, and drawing. A guard and a panic hook restore the terminal
//! on every exit path. Sessions are recorded here, from the messages and commands that pass.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use crossterm::event::{Event as TermEvent, EventStream, KeyEventKind};
use futures::StreamExt;
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver, UnboundedSender};

use crate::cache::{Cache, CacheExport};
use crate::hybrid::approve::ApproveNone;
use crate::hybrid::{
    get_plan, Approver, Branch, Context, Decision, Event, Feedback, Input, Memory, Options,
    Outcome, PatchProposal,
};
use crate::llm::Provider;
use crate::pddl::{load_files, Plan};
use crate::search::CancelToken;
use crate::session::record::Record;
use crate::session::{GoalRecord, OutcomeRecord, Recorder};

use super::model::{ApprovalItem, CacheRow, DomainEntry, GoalChoice, Model, RunSummary, SceneRef};
use super::msg::{Msg, Reply, SimUpdate};
use super::update::{update, Command};
use super::view::view;

/// Builds a provider whose long computations stop when the token fires.
pub type ProviderFactory = Arc<dyn Fn(&CancelToken) -> Arc<dyn Provider> + Send + Sync>;

/// Why the TUI stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum TuiError {
    #[error("terminal: {0}")]
    Terminal(#[from] std::io::Error),
    #[error("session: {0}")]
    Session(#[from] crate::session::SessionError),
}

/// What the TUI runs against.
pub struct TuiConfig {
    /// The domains folder shown in the picker.
    pub domains: PathBuf,
    /// Explicit scenes (from the command line) instead of scanning `domains`.
    pub catalogue: Option<Vec<DomainEntry>>,
    /// Builds the provider for one request or run; the token cancels its long computations.
    pub provider: ProviderFactory,
    /// The provider's name for the status bar.
    pub provider_name: String,
    /// The cache file; `None` runs without a cache.
    pub cache_path: Option<PathBuf>,
    /// A run whose cache cannot be opened runs without it (with a warning) instead of failing.
    pub cache_optional: bool,
    /// Why the TUI runs without the cache it was asked for (shown until it quits).
    pub cache_warning: Option<String>,
    /// Where the session is recorded; `None` records nothing.
    pub recorder: Option<Recorder>,
    /// Ticks per second (the spinner; input is handled as it arrives).
    pub tick: Duration,
}

/// The operator as the hybrid loop's [`Approver`]: each question becomes a [`Msg::Approval`]
/// for the UI, and the loop's thread blocks until the operator answers (or the UI goes away,
/// which counts as a rejection).
pub struct TuiApprover {
    tx: UnboundedSender<Msg>,
    who: String,
}

impl TuiApprover {
    /// An approver that asks through `tx`.
    pub fn new(tx: UnboundedSender<Msg>) -> Self {
        let user = std::env::var("USER").ok().filter(|u| !u.is_empty());
        TuiApprover { tx, who: format!("operator:{}", user.as_deref().unwrap_or("tui")) }
    }

    fn ask(&self, item: ApprovalItem) -> Decision {
        let (reply, rx) = Reply::channel();
        if self.tx.send(Msg::Approval { item, reply }).is_err() {
            return Decision::Reject;
        }
        rx.recv().unwrap_or(Decision::Reject)
    }
}

impl Approver for TuiApprover {
    fn feedback(&mut self, feedback: &Feedback, original: &Plan, fixed: &Plan) -> Decision {
        self.ask(ApprovalItem::Feedback {
            feedback: feedback.clone(),
            original: original.clone(),
            fixed: fixed.clone(),
        })
    }

    fn patch(&mut self, patch: &PatchProposal) -> Decision {
        self.ask(ApprovalItem::Patch { patch: patch.clone() })
    }

    fn plan(&mut self, plan: &Plan, branch: Branch) -> Decision {
        self.ask(ApprovalItem::Plan { plan: plan.clone(), branch })
    }

    fn who(&self) -> String {
        self.who.clone()
    }

    fn review_items(&mut self, items: &[Feedback]) {
        let _ = self.tx.send(Msg::ReviewItems(items.iter().map(|f| f.id.clone()).collect()));
    }

    fn edit_refused(
        &mut self,
        feedback: &Feedback,
        original: &Plan,
        fixed: &Plan,
        literal: &str,
        error: &str,
    ) -> Option<Decision> {
        let (reply, rx) = Reply::channel();
        let item = ApprovalItem::Feedback {
            feedback: feedback.clone(),
            original: original.clone(),
            fixed: fixed.clone(),
        };
        let msg =
            Msg::EditRefused { item, literal: literal.to_string(), error: error.into(), reply };
        if self.tx.send(msg).is_err() {
            return Some(Decision::Reject);
        }
        Some(rx.recv().unwrap_or(Decision::Reject))
    }
}

/// How long before `now` an RFC 3339 time was: `just now`, `5 min ago`, `3 h ago`, `2 d ago`.
pub fn age(at: &str, now: chrono::DateTime<chrono::Utc>) -> String {
    let Ok(t) = chrono::DateTime::parse_from_rfc3339(at) else {
        return "at an unreadable time".into();
    };
    let secs = (now - t.with_timezone(&chrono::Utc)).num_seconds();
    match secs {
        s if s < 0 => "in the future (clock skew)".into(),
        s if s < 60 => "just now".into(),
        s if s < 3600 => format!("{} min ago", s / 60),
        s if s < 86_400 => format!("{} h ago", s / 3600),
        s => format!("{} d ago", s / 86_400),
    }
}

/// Who proposed an entry: the provider and its model (`offline (symbolic-1)`), as recorded.
fn proposer(provider: Option<&str>, model: Option<&str>) -> String {
    match (provider.filter(|p| !p.is_empty()), model.filter(|m| !m.is_empty())) {
        // Models are recorded as `provider:model` or as the model alone.
        (Some(p), Some(m)) => format!("{p} ({})", m.strip_prefix(&format!("{p}:")).unwrap_or(m)),
        (Some(p), None) => p.to_string(),
        (None, Some(m)) => m.to_string(),
        (None, None) => "an unrecorded provider".into(),
    }
}

/// Cache rows for the browser, newest approval first; ages as of `now`.
pub fn cache_rows(export: &CacheExport, now: chrono::DateTime<chrono::Utc>) -> Vec<CacheRow> {
    use crate::cache::PlanSource;
    let mut rows: Vec<CacheRow> = Vec::new();
    for p in &export.plans {
        let by = proposer(p.provenance.provider.as_deref(), p.model.as_deref());
        let (proposed_by, how) = match p.source {
            PlanSource::Solver => ("the planner".to_string(), format!("planned, reviewed by {by}")),
            PlanSource::LlmFixed => (by.clone(), format!("fixed plan from {by}")),
            PlanSource::Compiled => {
                ("the planner".to_string(), format!("planned for {by}'s feedback"))
            }
            PlanSource::Repaired => {
                ("the planner".to_string(), format!("planned on {by}'s repair"))
            }
        };
        let mut detail: Vec<String> =
            vec![format!("plan ({} steps, cost {}):", p.plan.len(), p.cost)];
        detail.extend(p.plan.lines().iter().enumerate().map(|(i, s)| format!("{:>3}. {s}", i + 1)));
        if !p.review_feedback.is_empty() {
            detail.push(String::new());
            detail.push("review feedback it answers:".into());
            for f in &p.review_feedback {
                let weight = f.weight.map(|w| format!(" (soft, weight {w})")).unwrap_or_default();
                detail.push(format!("  {}{weight}: {}", f.literal, f.issue));
                if !f.reason.is_empty() {
                    detail.push(format!("    why: {}", f.reason));
                }
            }
        }
        if let Some(sha) = &p.prompt_sha {
            detail.push(format!("prompt sha: {sha}"));
        }
        rows.push(CacheRow {
            table: "known_plans".into(),
            signature: p.signature.clone(),
            domain_fp: p.domain_fp.clone(),
            source: how.clone(),
            model: p.model.clone().unwrap_or_else(|| "–".into()),
            approved_by: p.approved_by.clone(),
            approved_at: p.approved_at.clone(),
            proposed_by,
            age: age(&p.approved_at, now),
            summary: format!("{} steps, {how}", p.plan.len()),
            detail,
        });
    }
    for f in &export.flaws {
        let by = proposer(f.provenance.provider.as_deref(), f.model.as_deref());
        let mut detail =
            vec![format!("rationale: {}", f.rationale), String::new(), "fixes:".into()];
        detail.extend(f.fixes.fixes.iter().map(|x| format!("  {}", x.summary())));
        if let Some(sha) = &f.prompt_sha {
            detail.push(format!("prompt sha: {sha}"));
        }
        let n = f.fixes.fixes.len();
        rows.push(CacheRow {
            table: "known_flaws".into(),
            signature: f.signature.clone(),
            domain_fp: f.domain_fp.clone(),
            source: format!("domain repair from {by}"),
            model: f.model.clone().unwrap_or_else(|| "–".into()),
            approved_by: f.approved_by.clone(),
            approved_at: f.approved_at.clone(),
            proposed_by: by.clone(),
            age: age(&f.approved_at, now),
            summary: format!("{n} {} from {by}", if n == 1 { "fix" } else { "fixes" }),
            detail,
        });
    }
    rows.sort_by(|a, b| b.approved_at.cmp(&a.approved_at).then(a.signature.cmp(&b.signature)));
    rows
}

/// The outcome as the session records it.
pub fn outcome_record(s: &RunSummary) -> OutcomeRecord {
    OutcomeRecord {
        branch: s.branch.unwrap_or(Branch::Unsolvable),
        plan: s.plan.clone(),
        cost: s.cost,
        validated: s.validated,
        llm_calls: s.llm_calls,
        cache_hit: s.cache_hit,
        feedback: s.feedback.clone(),
        fixes: s.fixes.clone(),
    }
}

/// The goal choice as the session records it.
pub fn goal_record(g: &GoalChoice) -> GoalRecord {
    match g {
        GoalChoice::ProblemGoal => GoalRecord::Problem,
        GoalChoice::Atoms { text, atoms } => {
            GoalRecord::Atoms { text: text.clone(), atoms: atoms.clone() }
        }
    }
}

/// Restores the terminal when dropped (normal exit, error, or unwinding panic).
struct TerminalGuard;

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// Carries out commands and records the session.
struct Executor {
    tx: UnboundedSender<Msg>,
    provider: ProviderFactory,
    /// What the operator rejected, remembered across runs of this session.
    memory: Arc<std::sync::Mutex<Memory>>,
    cache_path: Option<PathBuf>,
    cache_optional: bool,
    domains: PathBuf,
    catalogue: Option<Vec<DomainEntry>>,
    recorder: Option<Recorder>,
    run: Option<u32>,
    cancel: Option<CancelToken>,
    /// Showing a replay: runs come from the recording, not from the operator.
    replaying: bool,
    /// The scene of the last run (what the simulator executes).
    last_scene: Option<SceneRef>,
    /// Stops the running simulation.
    sim_cancel: Option<crate::sim::CancelToken>,
    /// Problems written from accepted perceived facts (their folders go when the TUI exits).
    seen: Vec<super::see::SeenProblem>,
}

impl Executor {
    fn record(&mut self, r: Record) {
        if let Some(rec) = self.recorder.as_mut() {
            if let Err(e) = rec.write(&r) {
                let _ = self.tx.send(Msg::Error(format!("session recording stopped: {e}")));
                self.recorder = None;
            }
        }
    }

    /// Records what a message says about the run.
    fn observe(&mut self, msg: &Msg) {
        let Some(run) = self.run else {
            if let Msg::Sim(SimUpdate::Finished { summary }) = msg {
                self.record(Record::Sim { summary: summary.clone(), mcap_path: None });
            }
            return;
        };
        match msg {
            // Progress samples are many and replay does not need them.
            Msg::Hybrid(Event::SolverProgress { .. }) => {}
            Msg::Hybrid(e) => self.record(Record::Event { run, event: e.clone() }),
            Msg::CacheRead { signature, plans, flaws } => self.record(Record::CacheRead {
                run,
                signature: signature.clone(),
                plans: plans.clone(),
                flaws: flaws.clone(),
            }),
            Msg::SolveFinished(Ok(s)) => {
                for ex in &s.exchanges {
                    self.record(Record::Llm { run, exchange: ex.clone() });
                }
                self.record(Record::Outcome { run, outcome: outcome_record(s) });
                self.run = None;
                self.cancel = None;
            }
            Msg::SolveFinished(Err(e)) => {
                self.record(Record::Failed { run, error: e.clone() });
                self.run = None;
                self.cancel = None;
            }
            Msg::Sim(SimUpdate::Finished { summary }) => {
                self.record(Record::Sim { summary: summary.clone(), mcap_path: None })
            }
            Msg::Sim(SimUpdate::Failed { error }) => {
                self.record(Record::Sim { summary: format!("failed: {error}"), mcap_path: None })
            }
            _ => {}
        }
    }

    fn input(&mut self, what: &str, detail: String) {
        self.record(Record::Input { what: what.into(), detail });
    }

    fn exec(&mut self, cmd: Command) {
        match cmd {
            Command::StartSolve { .. } | Command::ParseGoal { .. } if self.replaying => {
                let _ = self
                    .tx
                    .send(Msg::Error("this is a replay: runs come from the recording".into()));
            }
            Command::Quit => {
                if let Some(c) = &self.sim_cancel {
                    c.cancel();
                }
                self.input("quit", String::new())
            }
            Command::LoadScenes => {
                let tx = self.tx.clone();
                let root = self.domains.clone();
                let fixed = self.catalogue.clone();
                tokio::task::spawn_blocking(move || {
                    let r = match fixed {
                        Some(c) => Ok(c),
                        None => super::scenes::load_catalogue(&root),
                    };
                    let _ = tx.send(Msg::Scenes(r));
                });
            }
            Command::LoadCache => {
                let tx = self.tx.clone();
                let Some(path) = self.cache_path.clone() else {
                    let _ = tx.send(Msg::Cache(Ok(vec![])));
                    return;
                };
                tokio::task::spawn_blocking(move || {
                    let r = Cache::open(&path)
                        .and_then(|c| c.export())
                        .map(|e| cache_rows(&e, chrono::Utc::now()))
                        .map_err(|e| e.to_string());
                    let _ = tx.send(Msg::Cache(r));
                });
            }
            Command::DeleteCacheEntry { table, signature } => {
                self.input("cache-delete", format!("{table} {signature}"));
                let tx = self.tx.clone();
                let Some(path) = self.cache_path.clone() else { return };
                tokio::task::spawn_blocking(move || {
                    let r = Cache::open(&path)
                        .and_then(|c| c.delete(&signature))
                        .map(|_| (table, signature))
                        .map_err(|e| e.to_string());
                    let _ = tx.send(Msg::CacheDeleted(r));
                });
            }
            Command::Reply { reply, item, decision } => {
                if let Some(run) = self.run {
                    self.record(Record::Decision {
                        run,
                        item: item.describe(),
                        decision: decision.clone(),
                    });
                }
                reply.send(decision);
            }
            Command::Save { dir, scene, plan, cost, fixes } => {
                self.input("save", dir.clone());
                let tx = self.tx.clone();
                tokio::task::spawn_blocking(move || {
                    let msg = match save_run(&dir, &scene, &plan, cost, fixes.as_ref()) {
                        Ok(files) => Msg::Log(format!("wrote {}", files.join(", "))),
                        Err(e) => Msg::Error(format!("saving to {dir} failed: {e}")),
                    };
                    let _ = tx.send(msg);
                });
            }
            Command::Unreject { signature, key } => {
                self.input("reoffer", key.clone());
                if let Ok(mut m) = self.memory.lock() {
                    m.forget(&signature, &key);
                }
            }
            Command::CancelSolve => {
                self.input("cancel", String::new());
                if let Some(c) = &self.cancel {
                    c.cancel();
                }
            }
            Command::ParseGoal { scene, text } => {
                self.input("parse-goal", text.clone());
                let tx = self.tx.clone();
                let provider = (self.provider)(&CancelToken::new());
                tokio::task::spawn_blocking(move || {
                    let result = parse_goal(provider.as_ref(), &scene, &text, &[], &tx);
                    let holding = match &result {
                        Ok(atoms) => already_true(&scene, atoms),
                        Err(_) => vec![],
                    };
                    let _ = tx.send(Msg::GoalParsed { text: text.clone(), result });
                    if holding.is_empty() {
                        return;
                    }
                    let _ = tx
                        .send(Msg::GoalAlreadyHolds { text: text.clone(), atoms: holding.clone() });
                    // The parser's next reading, passing over those that change nothing.
                    let mut avoid = holding;
                    let mut next = Err("no other reading".to_string());
                    for _ in 0..NEXT_READINGS {
                        next = parse_goal(provider.as_ref(), &scene, &text, &avoid, &tx);
                        match &next {
                            Ok(atoms) if already_true(&scene, atoms).is_empty() => break,
                            Ok(atoms) => {
                                avoid.extend(atoms.iter().cloned());
                                next = Err(format!(
                                    "every other reading holds already too ({})",
                                    atoms.join(" ")
                                ));
                            }
                            Err(_) => break,
                        }
                    }
                    let _ = tx.send(Msg::GoalNextReading { text, result: next });
                });
            }
            Command::StartSolve { scene, goal } => self.start_solve(scene, goal),
            Command::Perceive { scene, seed } => {
                self.input("perceive", scene.label.clone());
                let tx = self.tx.clone();
                let provider = (self.provider)(&CancelToken::new());
                tokio::task::spawn_blocking(move || {
                    let r = super::see::look(&scene, seed, provider.as_ref());
                    let _ = tx.send(Msg::Seen(Box::new(r)));
                });
            }
            Command::UsePerception { source, problem, seed } => {
                self.input("use-perception", source.label.clone());
                let r = super::see::write_problem(&source, &problem, seed).map(|seen| {
                    let scene = seen.scene.clone();
                    self.seen.push(seen);
                    scene
                });
                let _ = self.tx.send(Msg::SeenApplied(r));
            }
            Command::StartSim { plan } => {
                self.input("sim", format!("{} steps", plan.len()));
                let Some(scene) = self.last_scene.clone() else {
                    let _ = self
                        .tx
                        .send(Msg::Sim(SimUpdate::Failed { error: "run a scene first".into() }));
                    return;
                };
                if let Some(c) = self.sim_cancel.take() {
                    c.cancel();
                }
                let cancel = crate::sim::CancelToken::new();
                self.sim_cancel = Some(cancel.clone());
                let tx = self.tx.clone();
                // A problem seen in a perturbed scene runs in that scene.
                let seed = self
                    .seen
                    .iter()
                    .find(|s| s.scene.problem_path == scene.problem_path)
                    .and_then(|s| s.seed);
                std::thread::spawn(move || {
                    if let Err(error) = simulate(&scene, &plan, seed, cancel, &tx) {
                        let _ = tx.send(Msg::Sim(SimUpdate::Failed { error }));
                    }
                });
            }
        }
    }

    fn start_solve(&mut self, scene: SceneRef, goal: GoalChoice) {
        self.last_scene = Some(scene.clone());
        let read = |p: &std::path::Path| std::fs::read_to_string(p).unwrap_or_default();
        let run = self.recorder.as_mut().map(|r| r.next_run()).unwrap_or(1);
        self.run = Some(run);
        self.record(Record::RunStarted {
            run,
            label: scene.label.clone(),
            domain_path: scene.domain_path.display().to_string(),
            problem_path: scene.problem_path.display().to_string(),
            domain_pddl: read(&scene.domain_path),
            problem_pddl: read(&scene.problem_path),
            goal: goal_record(&goal),
            review_repaired: Options::default().review_repaired,
        });
        let cancel = CancelToken::new();
        self.cancel = Some(cancel.clone());
        let tx = self.tx.clone();
        let provider = (self.provider)(&cancel);
        let cache_path = self.cache_path.clone();
        let cache_optional = self.cache_optional;
        let memory = self.memory.clone();
        tokio::task::spawn_blocking(move || {
            let job = SolveJob {
                cache_path: cache_path.as_deref(),
                cache_optional,
                scene: &scene,
                goal: &goal,
            };
            let result = solve(provider.as_ref(), job, &tx, cancel, &memory);
            let _ = tx.send(Msg::SolveFinished(result));
        });
    }
}

/// How many further readings are tried when the parsed goal already holds.
const NEXT_READINGS: usize = 3;

/// PARSE_GOAL for the scene (runs on a blocking thread), passing over the readings `avoid`.
fn parse_goal(
    provider: &dyn Provider,
    scene: &SceneRef,
    text: &str,
    avoid: &[String],
    tx: &UnboundedSender<Msg>,
) -> Result<Vec<String>, String> {
    let (domain, problem) =
        load_files(&scene.domain_path, &scene.problem_path).map_err(|e| e.to_string())?;
    let mut approver = ApproveNone;
    let tx = tx.clone();
    let mut events = move |e: &Event| {
        let _ = tx.send(Msg::Hybrid(e.clone()));
    };
    let mut ctx = Context {
        provider,
        cache: None,
        approver: &mut approver,
        events: &mut events,
        cancel: CancelToken::new(),
        memory: Memory::default(),
    };
    let attempts = Options::default().max_llm_attempts;
    crate::hybrid::goal::parse_goal_avoiding(&domain, &problem, text, avoid, attempts, &mut ctx)
        .map(|g| g.atoms)
        .map_err(|e| match e {
            // Name the provider that failed (`offline` is not a language model).
            crate::hybrid::HybridError::Llm(e) => format!("{}: {e}", provider.name()),
            e => e.to_string(),
        })
}

/// Writes `plan.ipc` (and, with `fixes`, the patched `domain.pddl` and `problem.pddl`) into a
/// new folder `dir`; never replaces an existing file.
fn save_run(
    dir: &str,
    scene: &SceneRef,
    plan: &Plan,
    cost: i64,
    fixes: Option<&crate::pddl::patch::FixSet>,
) -> Result<Vec<String>, String> {
    use std::io::Write as _;
    let dir = std::path::Path::new(dir);
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    let mut files: Vec<(std::path::PathBuf, String)> = Vec::new();
    let mut text = plan.text();
    text.push_str(&format!("\n; cost = {cost} ({})\n", scene.label));
    files.push((dir.join("plan.ipc"), text));
    if let Some(f) = fixes {
        let (d, p) =
            load_files(&scene.domain_path, &scene.problem_path).map_err(|e| e.to_string())?;
        let (d2, p2) = crate::pddl::patch::apply(&d, &p, f).map_err(|e| e.to_string())?;
        files.push((dir.join("domain.pddl"), crate::pddl::printer::print_domain(&d2)));
        files.push((dir.join("problem.pddl"), crate::pddl::printer::print_problem(&p2)));
    }
    let mut written = Vec::new();
    for (path, body) in files {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        f.write_all(body.as_bytes())
            .and_then(|_| f.sync_all())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        written.push(path.display().to_string());
    }
    Ok(written)
}

/// The atoms of `atoms` that hold in the scene's initial state, when every one of them does
/// (such a goal is reached by the empty plan).
fn already_true(scene: &SceneRef, atoms: &[String]) -> Vec<String> {
    let Ok((domain, problem)) = load_files(&scene.domain_path, &scene.problem_path) else {
        return vec![];
    };
    let Ok(g) = crate::ground::ground(&domain, &problem) else { return vec![] };
    let init: std::collections::HashSet<&str> = g
        .task
        .init
        .iter()
        .filter_map(|f| g.task.facts.get(*f as usize))
        .map(String::as_str)
        .collect();
    if !atoms.is_empty() && atoms.iter().all(|a| init.contains(a.as_str())) {
        atoms.to_vec()
    } else {
        vec![]
    }
}

/// The goal condition of confirmed atoms.
pub use crate::session::replay::goal_condition;

/// The result of GetPlan as the TUI shows it.
pub fn summary(out: Outcome) -> RunSummary {
    RunSummary {
        branch: Some(out.branch),
        plan: out.plan,
        cost: out.cost,
        validated: out.validated,
        llm_calls: out.llm_calls,
        cache_hit: out.cache_hit,
        explanation: out.explanation,
        feedback: out.feedback.iter().map(|f| f.id.clone()).collect(),
        fixes: out.fixes.iter().map(|p| p.id.clone()).collect(),
        exchanges: out.exchanges,
        sim_unbound: None,
    }
}

/// What one solve works on.
struct SolveJob<'a> {
    cache_path: Option<&'a std::path::Path>,
    /// A cache that cannot be opened is a warning, and the run goes on without it.
    cache_optional: bool,
    scene: &'a SceneRef,
    goal: &'a GoalChoice,
}

/// Runs the hybrid loop (on a blocking thread), reporting events and approvals through `tx`.
fn solve(
    provider: &dyn Provider,
    job: SolveJob,
    tx: &UnboundedSender<Msg>,
    cancel: CancelToken,
    memory: &std::sync::Mutex<Memory>,
) -> Result<RunSummary, String> {
    let (domain, mut problem) =
        load_files(&job.scene.domain_path, &job.scene.problem_path).map_err(|e| e.to_string())?;
    if let GoalChoice::Atoms { atoms, .. } = job.goal {
        problem.goal = goal_condition(atoms)?;
    }
    let cache = match job.cache_path.map(Cache::open) {
        Some(Ok(c)) => Some(c),
        Some(Err(e)) if job.cache_optional => {
            let _ = tx.send(Msg::CacheUnavailable(format!("running without the cache: {e}")));
            None
        }
        Some(Err(e)) => return Err(e.to_string()),
        None => None,
    };
    if let Some(c) = &cache {
        let signature = crate::hybrid::signature::problem_signature(&problem);
        let read = |e: crate::cache::CacheError| format!("cache: {e}");
        let plans = c.plans_for(&signature).map_err(read)?;
        let flaws = c.flaws_for(&signature).map_err(read)?;
        let _ = tx.send(Msg::CacheRead { signature, plans, flaws });
    }
    let mut approver = TuiApprover::new(tx.clone());
    let events_tx = tx.clone();
    let mut events = move |e: &Event| {
        let _ = events_tx.send(Msg::Hybrid(e.clone()));
    };
    let remembered = memory.lock().map(|m| m.clone()).unwrap_or_default();
    let mut ctx = Context {
        provider,
        cache: cache.as_ref(),
        approver: &mut approver,
        events: &mut events,
        cancel,
        memory: remembered,
    };
    let input = Input { domain, problem, label: job.scene.label.clone() };
    let result = get_plan(&input, &Options::default(), &mut ctx);
    if let Ok(mut m) = memory.lock() {
        *m = ctx.memory.clone();
    }
    let domain_name = input.domain.name.to_string();
    result
        .map(summary)
        .map(|mut s| {
            s.sim_unbound = sim_unbound(&domain_name, &s.plan);
            s
        })
        .map_err(|e| e.to_string())
}

/// Why the domain's bound simulator scene cannot execute `plan`: no scene binds the domain, or
/// an action its skill table does not have. `None` when every step has a skill.
pub fn sim_unbound(domain: &str, plan: &Plan) -> Option<String> {
    let binding = match crate::sim::Binding::for_domain(domain) {
        Ok(Some(b)) => b,
        Ok(None) => {
            return Some(format!(
                "no simulator scene binds the {domain} domain (bound: {}), so s is not offered",
                crate::sim::Binding::domains().unwrap_or_default().join(", ")
            ))
        }
        Err(e) => return Some(format!("the simulator's scene bindings: {e}")),
    };
    let skills = match binding.skills() {
        Ok(s) => s,
        Err(e) => return Some(format!("the simulator's skill table: {e}")),
    };
    let missing = plan
        .iter()
        .find_map(|step| skills.skill(&step.action).is_none().then(|| step.action.clone()))?;
    Some(format!(
        "the {} scene has no skill for `{missing}` of the {domain} domain, so s is not offered",
        binding.scene
    ))
}

/// Executes `plan` on the simulated Panda in the domain's bound scene, paced to wall-clock
/// time with kernel monitoring and re-planning, streaming joint states and progress to the
/// UI; writes one MCAP log.
fn simulate(
    scene: &SceneRef,
    plan: &Plan,
    seed: Option<u64>,
    cancel: crate::sim::CancelToken,
    tx: &UnboundedSender<Msg>,
) -> Result<(), String> {
    use super::msg::{JointSample, SimSample};
    use crate::sim::{spawn_task, Binding, RunConfig, SimEvent};
    let (domain, problem) =
        load_files(&scene.domain_path, &scene.problem_path).map_err(|e| e.to_string())?;
    let binding =
        Binding::for_domain(domain.name.as_str()).map_err(|e| e.to_string())?.ok_or_else(|| {
            format!(
                "domain {} has no scene binding (bound: {})",
                domain.name,
                Binding::domains().unwrap_or_default().join(", ")
            )
        })?;
    let mut world = binding.world(None).map_err(|e| e.to_string())?;
    if let Some(seed) = seed {
        crate::sim::randomize::randomize(&mut world, seed).map_err(|e| e.to_string())?;
    }
    let skills = binding.skills().map_err(|e| e.to_string())?;
    let limits: std::collections::HashMap<String, (f64, f64)> =
        world.robot.joints.iter().map(|j| (j.name.clone(), (j.lower, j.upper))).collect();
    let stamp = chrono::Utc::now().format("%Y%m%dT%H%M%SZ");
    let mcap = std::env::temp_dir().join(format!("cogent-{stamp}.mcap"));
    let recorder = crate::sim::mcap_log::RunRecorder::create(&mcap, &world)
        .map_err(|e| format!("{}: {e}", mcap.display()))?;
    let cfg =
        RunConfig { realtime: true, recorder: Some(recorder.clone()), ..RunConfig::default() };
    let _ = tx.send(Msg::Sim(SimUpdate::Started { mcap_path: Some(mcap.display().to_string()) }));
    let _ = tx.send(Msg::Sim(SimUpdate::Layout(super::topdown::TopDown::of_world(&world))));
    let mut plan_len = plan.len();
    let (handle, rx) = spawn_task(world, domain, problem, plan.clone(), skills, cfg, cancel);
    let mut progress: (Option<usize>, Option<String>, f64, Option<f64>) = (None, None, 0.0, None);
    for ev in rx {
        match ev {
            SimEvent::Started { steps } => plan_len = steps.len(),
            SimEvent::Fixtures { base, values } => {
                let _ = tx.send(Msg::Sim(SimUpdate::Fixtures { base, values }));
            }
            SimEvent::Checked { index, check } => {
                let held = check.checked.iter().filter(|c| c.held).count();
                let _ = tx.send(Msg::Sim(SimUpdate::Checked {
                    index,
                    goal: index >= plan_len,
                    held,
                    checked: check.checked.len(),
                    missing: check.missing(),
                }));
            }
            SimEvent::StepDone(_) | SimEvent::Finished(_) | SimEvent::Replanned { .. } => {}
            SimEvent::Progress { index, step, progress: p, real_time_factor, .. } => {
                progress = (Some(index), Some(step), p, Some(real_time_factor));
            }
            SimEvent::Joints { sim_time, names, position, velocity, effort } => {
                let mut joints = Vec::new();
                let mut fingers: Vec<JointSample> = Vec::new();
                for (i, name) in names.iter().enumerate() {
                    let (min, max) = limits.get(name).copied().unwrap_or((0.0, 0.0));
                    let j = JointSample {
                        name: name.trim_start_matches("panda_").to_string(),
                        position: position.get(i).copied().unwrap_or(0.0),
                        min,
                        max,
                        velocity: velocity.get(i).copied().unwrap_or(0.0),
                        effort: effort.get(i).copied().unwrap_or(0.0),
                    };
                    if name.contains("finger") {
                        fingers.push(j);
                    } else {
                        joints.push(j);
                    }
                }
                // The gripper opening is the sum of the two finger joints.
                let gripper = (!fingers.is_empty()).then(|| JointSample {
                    name: "gripper".into(),
                    position: fingers.iter().map(|f| f.position).sum(),
                    min: fingers.iter().map(|f| f.min).sum(),
                    max: fingers.iter().map(|f| f.max).sum(),
                    velocity: fingers.iter().map(|f| f.velocity).sum(),
                    effort: fingers.iter().map(|f| f.effort).sum(),
                });
                let sample = SimSample {
                    joints,
                    gripper,
                    step: progress.0,
                    action: progress.1.clone(),
                    progress: progress.2,
                    sim_time,
                    real_time_factor: progress.3,
                };
                let _ = tx.send(Msg::Sim(SimUpdate::Sample(sample)));
            }
            SimEvent::TaskDone(report) => {
                let summary = format!(
                    "{}{}; goal {}; {} re-plans; {:.2} s sim, real-time factor {:.2}",
                    report.outcome.as_str(),
                    report.failure.as_ref().map(|f| format!(" ({f})")).unwrap_or_default(),
                    match report.goal_held {
                        Some(true) => "held",
                        Some(false) => "not held",
                        None => "not judged",
                    },
                    report.replans.len(),
                    report.sim_s,
                    report.real_time_factor
                );
                let _ = tx.send(Msg::Sim(SimUpdate::Finished { summary }));
            }
        }
    }
    match handle.join() {
        Ok((world, Ok(report))) => recorder
            .finish(&world, &crate::sim::mcap_log::RunEnd::from(&report))
            .map(|_| ())
            .map_err(|e| format!("{}: {e}", mcap.display())),
        Ok((_, Err(e))) => Err(e.to_string()),
        Err(_) => Err("the simulation thread panicked".into()),
    }
}

fn term_msg(ev: TermEvent) -> Option<Msg> {
    match ev {
        TermEvent::Key(k) if k.kind != KeyEventKind::Release => Some(Msg::Key(k)),
        TermEvent::Resize(w, h) => Some(Msg::Resize(w, h)),
        _ => None,
    }
}

async fn event_loop(
    model: &mut Model,
    exec: &mut Executor,
    rx: &mut UnboundedReceiver<Msg>,
    tick: Duration,
) -> Result<(), TuiError> {
    let mut terminal = ratatui::try_init()?;
    let _guard = TerminalGuard;
    let mut events = EventStream::new();
    let mut ticker = tokio::time::interval(tick);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    for cmd in [Command::LoadScenes, Command::LoadCache] {
        exec.exec(cmd);
    }
    loop {
        terminal.draw(|f| view(model, f))?;
        let first = tokio::select! {
            ev = events.next() => match ev {
                Some(Ok(e)) => match term_msg(e) { Some(m) => m, None => continue },
                Some(Err(e)) => return Err(TuiError::Terminal(e)),
                None => break,
            },
            _ = ticker.tick() => Msg::Tick,
            Some(m) = rx.recv() => m,
        };
        // Drain what else is waiting (bursts of progress events) before the next frame.
        let mut batch = vec![first];
        while batch.len() < 512 {
            match rx.try_recv() {
                Ok(m) => batch.push(m),
                Err(_) => break,
            }
        }
        for msg in batch {
            exec.observe(&msg);
            for cmd in update(model, msg) {
                exec.exec(cmd);
            }
        }
        if model.quit {
            break;
        }
    }
    Ok(())
}

/// How the terminal draws images: `COGENT_GRAPHICS=halfblocks` draws with half-blocks without
/// asking; otherwise the terminal is asked (before any input is read) which of kitty, sixel or
/// iTerm2 graphics it has, and half-blocks are used when it answers none.
fn image_picker() -> ratatui_image::picker::Picker {
    use ratatui_image::picker::{cap_parser::QueryStdioOptions, Picker};
    if std::env::var("COGENT_GRAPHICS").is_ok_and(|v| v == "halfblocks") {
        return Picker::halfblocks();
    }
    let options = QueryStdioOptions { timeout_ms: QUERY_TIMEOUT_MS, ..Default::default() };
    Picker::from_query_stdio_with_options(options).unwrap_or_else(|_| Picker::halfblocks())
}

/// How long the terminal has to answer the graphics query (a terminal answers in a few ms;
/// one that does not answer at all gets half-blocks after this).
const QUERY_TIMEOUT_MS: i32 = 1000;

/// Runs the TUI until the operator quits.
pub fn run(config: TuiConfig) -> Result<(), TuiError> {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let (tx, mut rx) = unbounded_channel();
    let mut model = Model::new(config.domains.clone(), &config.provider_name);
    // Shown without any password a postgres:// location holds.
    model.cache.path = config.cache_path.as_ref().map(|p| {
        crate::cache::Location::parse(p.as_os_str())
            .map_or_else(|e| e.to_string(), |l| l.to_string())
    });
    model.session_path = config.recorder.as_ref().map(|r| r.path().display().to_string());
    if let Some(w) = config.cache_warning {
        update(&mut model, Msg::CacheUnavailable(w));
    }
    model.perception.picker = Some(image_picker());
    model.save_root = directories::ProjectDirs::from("", "", "cogent")
        .map(|d| d.data_dir().join("saved").display().to_string())
        .unwrap_or_else(|| "cogent-saved".into());
    let mut exec = Executor {
        tx,
        provider: config.provider,
        memory: Default::default(),
        cache_path: config.cache_path,
        cache_optional: config.cache_optional,
        domains: config.domains,
        catalogue: config.catalogue,
        recorder: config.recorder,
        run: None,
        cancel: None,
        replaying: false,
        last_scene: None,
        sim_cancel: None,
        seen: Vec::new(),
    };
    let wait_tx = exec.tx.clone();
    crate::llm::transport::set_wait_observer(Some(Arc::new(move |n| {
        let _ = wait_tx.send(Msg::Waiting(n.message()));
    })));
    let result = rt.block_on(event_loop(&mut model, &mut exec, &mut rx, config.tick));
    crate::llm::transport::set_wait_observer(None);
    // Unblock a loop still waiting for an answer, and stop its search.
    if let Some(c) = &exec.cancel {
        c.cancel();
    }
    if let Some(p) = model.pending.take() {
        if let Some(r) = p.reply {
            r.send(Decision::Reject);
        }
    }
    drop(rx);
    rt.shutdown_timeout(Duration::from_secs(2));
    result
}

/// The TUI's view of a recorded outcome.
fn summary_of_record(o: &OutcomeRecord) -> RunSummary {
    RunSummary {
        branch: Some(o.branch),
        plan: o.plan.clone(),
        cost: o.cost,
        validated: o.validated,
        llm_calls: o.llm_calls,
        cache_hit: o.cache_hit,
        explanation: None,
        feedback: o.feedback.clone(),
        fixes: o.fixes.clone(),
        exchanges: vec![],
        sim_unbound: None,
    }
}

/// Replays `session` on screen: each recorded run re-runs with the replay provider and the
/// recorded decisions (on a fresh in-memory cache), paced by `speed`; divergences are shown as
/// errors. The operator watches, scrolls, and quits with q.
pub fn run_replay(session: crate::session::Session, speed: f64) -> Result<(), TuiError> {
    use crate::session::replay::{recorded_runs, replay_run, Asked, ReplayContext};
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let (tx, mut rx) = unbounded_channel();
    let mut model = Model::new(session.path.clone(), "replay");
    model.screen = super::model::Screen::Solve;
    model.log(super::model::Level::Info, format!("replaying {}", session.path.display()));
    let mut exec = Executor {
        tx: tx.clone(),
        provider: Arc::new(|_: &CancelToken| {
            Arc::new(crate::llm::replay::ReplayProvider::new(vec![])) as Arc<dyn Provider>
        }),
        memory: Default::default(),
        cache_path: None,
        cache_optional: false,
        domains: PathBuf::new(),
        catalogue: Some(vec![]),
        recorder: None,
        run: None,
        cancel: None,
        replaying: true,
        last_scene: None,
        sim_cancel: None,
        seen: Vec::new(),
    };
    let pace = Duration::from_secs_f64(0.05 / speed.max(0.01));
    let worker_tx = tx.clone();
    std::thread::spawn(move || {
        let tx = worker_tx;
        let runs = match recorded_runs(&session) {
            Ok(r) => r,
            Err(e) => {
                let _ = tx.send(Msg::Error(format!("replay: {e}")));
                return;
            }
        };
        let cache = match Cache::open_in_memory() {
            Ok(c) => c,
            Err(e) => {
                let _ = tx.send(Msg::Error(format!("replay cache: {e}")));
                return;
            }
        };
        let mut memory = Memory::default();
        let mut matched = 0;
        for run in &runs {
            let scene = SceneRef {
                domain_path: PathBuf::from(&run.domain_path),
                problem_path: PathBuf::from(&run.problem_path),
                label: run.label.clone(),
            };
            let _ = tx.send(Msg::RunStarted { scene });
            let ev_tx = tx.clone();
            let mut events = move |_run: u32, e: &Event| {
                let progress = matches!(e, Event::SolverProgress { .. });
                let _ = ev_tx.send(Msg::Hybrid(e.clone()));
                if !progress {
                    std::thread::sleep(pace);
                }
            };
            let d_tx = tx.clone();
            let mut on_decision = move |_run: u32, asked: Asked, d: &Decision| {
                let item = match asked {
                    Asked::Feedback { feedback, original, fixed } => ApprovalItem::Feedback {
                        feedback: feedback.clone(),
                        original: original.clone(),
                        fixed: fixed.clone(),
                    },
                    Asked::Patch { patch } => ApprovalItem::Patch { patch: patch.clone() },
                    Asked::Plan { plan, branch } => {
                        ApprovalItem::Plan { plan: plan.clone(), branch }
                    }
                };
                let (reply, _ignored) = Reply::channel();
                let _ = d_tx.send(Msg::Approval { item, reply });
                std::thread::sleep(pace * 40);
                let _ = d_tx.send(Msg::ReplayDecision(d.clone()));
            };
            let mut ctx = ReplayContext {
                cache: Some(&cache),
                options: Options::default(),
                events: &mut events,
                on_decision: Some(&mut on_decision),
            };
            match replay_run(run, &mut memory, &mut ctx) {
                Ok(r) => {
                    matched += 1;
                    let _ = tx.send(Msg::SolveFinished(
                        r.result.as_ref().map(summary_of_record).map_err(|e| e.clone()),
                    ));
                }
                Err(d) => {
                    let _ = tx.send(Msg::SolveFinished(Err(format!("divergence: {d}"))));
                    return;
                }
            }
            std::thread::sleep(pace * 40);
        }
        let _ = tx.send(Msg::Log(format!(
            "replay finished: {matched} of {} run(s) match the recording",
            runs.len()
        )));
    });
    let result =
        rt.block_on(event_loop(&mut model, &mut exec, &mut rx, Duration::from_millis(100)));
    drop(rx);
    rt.shutdown_timeout(Duration::from_secs(1));
    result
}
