//! The Model: everything the TUI shows, and nothing it does not. `update` is the only writer;
//! `view` only reads. No clock and no randomness live here: times arrive inside messages, so a
//! Model built in a test renders the same way every time.

use std::path::PathBuf;

use crate::hybrid::{Branch, Decision, Feedback, PatchProposal};
use crate::pddl::Plan;

use super::msg::Reply;

/// The screens, in tab order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Screen {
    #[default]
    Scenes,
    Goal,
    Solve,
    Plan,
    Review,
    Patch,
    Cache,
    Sim,
    Log,
    /// A scene's camera image and the facts perceived in it (opened from the picker with `v`;
    /// not a tab of its own: the Scenes tab stays marked).
    Camera,
}

impl Screen {
    /// Tab order.
    pub const ALL: [Screen; 9] = [
        Screen::Scenes,
        Screen::Goal,
        Screen::Solve,
        Screen::Plan,
        Screen::Review,
        Screen::Patch,
        Screen::Cache,
        Screen::Sim,
        Screen::Log,
    ];

    /// The tab title.
    pub fn title(self) -> &'static str {
        match self {
            Screen::Scenes => "Scenes",
            Screen::Goal => "Goal",
            Screen::Solve => "Solve",
            Screen::Plan => "Plan",
            Screen::Review => "Review",
            Screen::Patch => "Patch",
            Screen::Cache => "Cache",
            Screen::Sim => "Sim",
            Screen::Log => "Log",
            Screen::Camera => "Camera",
        }
    }

    /// Position in [`Screen::ALL`].
    pub fn index(self) -> usize {
        Screen::ALL.iter().position(|s| *s == self).unwrap_or(0)
    }

    /// The next (`+1`) or previous (`-1`) tab, wrapping.
    pub fn cycle(self, step: isize) -> Screen {
        let n = Screen::ALL.len() as isize;
        let i = (self.index() as isize + step).rem_euclid(n) as usize;
        Screen::ALL.get(i).copied().unwrap_or(Screen::Scenes)
    }
}

/// A problem file inside a domain directory, with what the scene picker shows about it.
#[derive(Clone, Debug, PartialEq)]
pub struct ProblemEntry {
    /// The problem's name (file stem).
    pub name: String,
    pub path: PathBuf,
    /// Objects, init and goal, or why the file could not be read.
    pub detail: Result<SceneDetail, String>,
}

/// What the scene picker shows about one problem.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneDetail {
    pub domain_name: String,
    pub problem_name: String,
    /// `name - type`, in declaration order.
    pub objects: Vec<String>,
    /// Initial facts, as PDDL.
    pub init: Vec<String>,
    /// The problem's own goal, as PDDL.
    pub goal: String,
    /// The problem's signature (the cache key of a run with its own goal).
    pub signature: String,
    /// The domain's fingerprint: problems of two domains can share a signature.
    pub domain_fp: String,
}

/// A domain directory with its problems.
#[derive(Clone, Debug, PartialEq)]
pub struct DomainEntry {
    pub name: String,
    pub domain_path: PathBuf,
    pub problems: Vec<ProblemEntry>,
}

/// Which list of the scene picker has the focus.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SceneFocus {
    #[default]
    Domains,
    Problems,
    Detail,
}

/// The scene picker.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScenesState {
    /// Where the domains were read from (shown in the title).
    pub root: PathBuf,
    pub domains: Vec<DomainEntry>,
    pub selected_domain: usize,
    pub selected_problem: usize,
    pub focus: SceneFocus,
    pub detail_scroll: u16,
    /// The catalogue could not be read.
    pub error: Option<String>,
}

impl ScenesState {
    /// The scene (`domain/problem`) and goal whose problem has `signature`, of the domain
    /// with fingerprint `domain_fp` when one is given.
    pub fn by_signature(
        &self,
        signature: &str,
        domain_fp: Option<&str>,
    ) -> Option<(String, String)> {
        self.domains.iter().find_map(|d| {
            d.problems.iter().find_map(|p| match &p.detail {
                Ok(det)
                    if det.signature == signature
                        && domain_fp.is_none_or(|fp| det.domain_fp == fp) =>
                {
                    Some((format!("{}/{}", d.name, p.name), det.goal.clone()))
                }
                _ => None,
            })
        })
    }

    /// The highlighted domain.
    pub fn domain(&self) -> Option<&DomainEntry> {
        self.domains.get(self.selected_domain)
    }

    /// The highlighted problem.
    pub fn problem(&self) -> Option<&ProblemEntry> {
        self.domain().and_then(|d| d.problems.get(self.selected_problem))
    }
}

/// The chosen task: files plus a display label.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneRef {
    pub domain_path: PathBuf,
    pub problem_path: PathBuf,
    /// `domain/problem`, for titles and session names.
    pub label: String,
}

/// Where the goal comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GoalChoice {
    /// The problem file's own goal.
    ProblemGoal,
    /// Atoms parsed from the operator's text (and confirmed).
    Atoms { text: String, atoms: Vec<String> },
}

/// The goal-entry screen.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GoalState {
    /// The operator's text.
    pub text: String,
    /// Cursor position in `text`, in chars.
    pub cursor: usize,
    /// Typing goes into `text`.
    pub editing: bool,
    /// A PARSE_GOAL request is running.
    pub parsing: bool,
    /// The atoms parsed from `text`, waiting for confirmation.
    pub parsed: Option<Vec<String>>,
    /// Why parsing failed.
    pub error: Option<String>,
    /// The goal that the next run will use.
    pub confirmed: Option<GoalChoice>,
    /// The scene (`domain/problem`) the typed goal belongs to: another scene runs its own goal.
    pub scene: Option<String>,
    /// Parsed atoms that already hold in the initial state (running them changes nothing).
    pub already_true: Vec<String>,
    /// The parser's next reading when the parsed goal already holds (`None` while it is
    /// looked for), or why there is none.
    pub next_reading: Option<Result<Vec<String>, String>>,
}

/// What the run is doing.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum RunStatus {
    #[default]
    Idle,
    Solving,
    /// Waiting for the operator (see [`Model::pending`]).
    AwaitingApproval,
    Cancelling,
    Done,
    Failed(String),
}

/// One point of the progress chart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProgressPoint {
    pub elapsed_ms: u64,
    pub expanded: u64,
    pub best_h: Option<u64>,
}

/// Live statistics of the current search.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SolverStats {
    pub purpose: String,
    pub search: String,
    pub expanded: u64,
    pub generated: u64,
    pub evaluated: u64,
    pub best_h: Option<u64>,
    pub f_layer: Option<u64>,
    pub elapsed_ms: u64,
}

/// A finished search run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SolverRun {
    pub purpose: String,
    pub status: String,
    pub cost: Option<u64>,
    pub plan_len: usize,
    pub expanded: u64,
    pub ms: u64,
}

/// One exchange with the language model (or the offline provider).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LlmCall {
    pub mode: String,
    pub prompt_sha: String,
    /// `None` while waiting.
    pub model: Option<String>,
    pub ms: Option<u64>,
    /// Set when the reply was rejected.
    pub rejected: Option<String>,
}

/// The result of GetPlan, as the TUI shows it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    pub branch: Option<Branch>,
    pub plan: Plan,
    pub cost: Option<i64>,
    pub validated: bool,
    pub llm_calls: u32,
    pub cache_hit: bool,
    /// The planner's unsolvability explanation (branch 3B with no fix).
    pub explanation: Option<serde_json::Value>,
    /// Ids of the feedback items and patches the run produced.
    pub feedback: Vec<String>,
    pub fixes: Vec<String>,
    /// Every LLM exchange of the run (recorded in the session; never keys or headers).
    pub exchanges: Vec<crate::llm::Exchange>,
    /// Why the simulator cannot execute this plan (no scene binds its domain); `None` when it can.
    pub sim_unbound: Option<String>,
}

/// The solver/hybrid-loop state of the current run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunState {
    pub scene: Option<SceneRef>,
    pub status: RunStatus,
    pub branch: Option<Branch>,
    pub signature: Option<String>,
    pub solver: Option<SolverStats>,
    /// Progress samples of the current search, for the chart.
    pub history: Vec<ProgressPoint>,
    pub runs: Vec<SolverRun>,
    pub llm: Vec<LlmCall>,
    /// The last validation result: (valid, detail).
    pub validation: Option<(bool, String)>,
    pub summary: Option<RunSummary>,
    /// Cache lookups: (table, hit).
    pub lookups: Vec<(String, bool)>,
    pub cache_writes: Vec<(String, String)>,
    /// The ids of the current review's items, in the order they are asked.
    pub review_ids: Vec<String>,
}

/// What the operator is asked to approve.
#[derive(Clone, Debug, PartialEq)]
pub enum ApprovalItem {
    Feedback { feedback: Feedback, original: Plan, fixed: Plan },
    Patch { patch: PatchProposal },
    Plan { plan: Plan, branch: Branch },
}

impl ApprovalItem {
    /// Short description for logs and the status bar.
    pub fn describe(&self) -> String {
        match self {
            ApprovalItem::Feedback { feedback, .. } => format!("feedback {}", feedback.id),
            ApprovalItem::Patch { patch } => format!("patch {}", patch.id),
            ApprovalItem::Plan { plan, .. } => format!("plan ({} steps)", plan.len()),
        }
    }
}

/// A pending approval: the item and where the answer goes.
#[derive(Debug)]
pub struct Pending {
    pub item: ApprovalItem,
    /// Taken when answered.
    pub reply: Option<Reply>,
    /// Editing the literal (feedback only): the buffer and cursor.
    pub edit: Option<TextBuffer>,
    /// Why the last edited literal was refused (it does not type-check against the task).
    pub edit_error: Option<String>,
}

/// A small single-line text buffer with a char cursor.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TextBuffer {
    pub text: String,
    pub cursor: usize,
}

impl TextBuffer {
    /// A buffer holding `text` with the cursor at its end.
    pub fn new(text: &str) -> Self {
        TextBuffer { text: text.to_string(), cursor: text.chars().count() }
    }

    fn byte_at(&self, char_idx: usize) -> usize {
        self.text.char_indices().nth(char_idx).map(|(b, _)| b).unwrap_or(self.text.len())
    }

    /// Inserts a char at the cursor.
    pub fn insert(&mut self, c: char) {
        let b = self.byte_at(self.cursor);
        self.text.insert(b, c);
        self.cursor += 1;
    }

    /// Deletes the char before the cursor.
    pub fn backspace(&mut self) {
        if self.cursor == 0 {
            return;
        }
        let b = self.byte_at(self.cursor - 1);
        self.text.remove(b);
        self.cursor -= 1;
    }

    /// Deletes the char under the cursor.
    pub fn delete(&mut self) {
        if self.cursor < self.text.chars().count() {
            let b = self.byte_at(self.cursor);
            self.text.remove(b);
        }
    }

    /// Moves the cursor by `step` chars, clamped.
    pub fn move_cursor(&mut self, step: isize) {
        let len = self.text.chars().count() as isize;
        self.cursor = (self.cursor as isize + step).clamp(0, len) as usize;
    }

    /// Cursor to the start (`false`) or the end (`true`).
    pub fn home_end(&mut self, end: bool) {
        self.cursor = if end { self.text.chars().count() } else { 0 };
    }
}

/// A decided review item, kept for the Review screen's history.
#[derive(Clone, Debug, PartialEq)]
pub struct Decided {
    pub item: ApprovalItem,
    pub decision: Decision,
    /// The signature of the run that asked (what the loop's memory of rejections is keyed by).
    pub signature: Option<String>,
    /// Offered again with `u` (the rejection was forgotten).
    pub reoffered: bool,
}

impl ApprovalItem {
    /// The key the hybrid loop remembers a rejection of this item by.
    pub fn memory_key(&self) -> Option<String> {
        match self {
            ApprovalItem::Feedback { feedback, .. } => Some(feedback.literal.clone()),
            ApprovalItem::Patch { patch } => serde_json::to_string(&patch.fixes).ok(),
            ApprovalItem::Plan { .. } => None,
        }
    }
}

/// One row of the cache browser.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CacheRow {
    /// `known_plans` or `known_flaws`.
    pub table: String,
    pub signature: String,
    pub domain_fp: String,
    /// `solver`, `llm-fixed`, `compiled`, `repaired` (plans) or `gap-analysis` (flaws).
    pub source: String,
    pub model: String,
    pub approved_by: String,
    pub approved_at: String,
    /// Who proposed it: `offline (symbolic-1)`, `anthropic (claude-…)`, or `planner`.
    pub proposed_by: String,
    /// How long ago it was approved (`5 min ago`), as of when the rows were read.
    pub age: String,
    /// One line: the plan length or the fix count.
    pub summary: String,
    /// Everything else, one line each (plan steps, fixes JSON, rationale, feedback).
    pub detail: Vec<String>,
}

/// The cache browser.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CacheState {
    /// Where the cache lives (shown in the title); `None` when running without a cache.
    pub path: Option<String>,
    pub rows: Vec<CacheRow>,
    pub selected: usize,
    /// The detail pane shows the selected row.
    pub inspecting: bool,
    pub detail_scroll: u16,
    /// `d` was pressed: waiting for `y` to delete this row.
    pub confirm_delete: Option<usize>,
    pub error: Option<String>,
    pub loaded: bool,
    /// Why runs go without the cache (it could not be opened and the cache is optional).
    pub warning: Option<String>,
    /// Typed goals of this session's runs: (signature, scene label, goal), so their entries
    /// can be named (the problem's own goals are found through the catalogue).
    pub known_goals: Vec<(String, String, String)>,
}

/// One joint of the arm as the sim panel shows it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointView {
    pub name: String,
    pub position: f64,
    pub min: f64,
    pub max: f64,
    pub velocity: f64,
    pub effort: f64,
    /// Recent |velocity| samples (newest last), for the sparkline.
    pub velocity_history: Vec<f64>,
}

/// Whether the simulation runs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum SimStatus {
    #[default]
    Idle,
    Running,
    Finished,
    Failed(String),
}

/// A kernel checked during the run, as the sim panel shows it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct KernelView {
    /// Checked before this step (index into the plan)...
    pub index: usize,
    /// ...or it is the goal's, after the last step.
    pub goal: bool,
    pub held: usize,
    pub checked: usize,
    pub missing: Vec<String>,
}

/// The sim panel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimState {
    pub status: SimStatus,
    /// Seven arm joints then the gripper fingers (the panel shows what arrives).
    pub joints: Vec<JointView>,
    /// Gripper opening (metres) against its range.
    pub gripper: Option<JointView>,
    /// The plan step being executed (index into the plan) and its text.
    pub step: Option<usize>,
    pub action: Option<String>,
    /// Progress of the current action, 0..=1.
    pub progress: f64,
    pub sim_time: f64,
    pub real_time_factor: Option<f64>,
    pub mcap_path: Option<String>,
    /// The scene from above (drawn on the panel's canvas).
    pub layout: Option<super::topdown::TopDown>,
    /// The last kernel check.
    pub check: Option<KernelView>,
    /// How the run ended, in words.
    pub outcome: Option<String>,
}

/// Log levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warn,
    Error,
}

/// One log line. No timestamp: the sequence number orders them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogLine {
    pub seq: u64,
    pub level: Level,
    pub text: String,
}

/// The most log lines kept.
pub const LOG_CAPACITY: usize = 2000;
/// The most progress samples kept for the chart.
pub const HISTORY_CAPACITY: usize = 512;
/// The most velocity samples per joint.
pub const VELOCITY_CAPACITY: usize = 64;

/// The whole TUI state.
#[derive(Debug, Default)]
pub struct Model {
    pub screen: Screen,
    pub help: bool,
    pub quit: bool,
    /// Ticks seen (spinner phase only; never rendered as a time).
    pub ticks: u64,
    pub scenes: ScenesState,
    pub goal: GoalState,
    pub run: RunState,
    pub pending: Option<Pending>,
    /// Decided approvals of this session, oldest first.
    pub decided: Vec<Decided>,
    pub cache: CacheState,
    pub sim: SimState,
    /// The camera as a scene source.
    pub perception: super::perception::PerceptionState,
    pub logs: Vec<LogLine>,
    pub log_seq: u64,
    /// Per-screen vertical scroll offsets (Solve, Plan, Review, Patch, Sim, Log).
    pub scroll: Scrolls,
    /// Shown in the status bar until the next key.
    pub flash: Option<String>,
    /// Provider name shown in the status bar (`offline`, `anthropic`, `replay`).
    pub provider: String,
    /// Session file being written, if any.
    pub session_path: Option<String>,
    /// A model request in flight, as the transport reports it once a second.
    pub waiting: Option<String>,
    /// `q` was pressed while an approval is pending: the next `q` or `y` quits.
    pub confirm_quit: bool,
    /// Accept every further approval of the current run without asking.
    pub accept_all: bool,
    /// The Plan screen shows the unsolvability explanation as JSON instead of text.
    pub show_json: bool,
    /// `w` was pressed: the folder to write the plan (and patched domain) into, being edited.
    pub save_to: Option<TextBuffer>,
    /// The default folder `w` offers (`<data dir>/cogent/saved`).
    pub save_root: String,
}

/// Vertical scroll offsets.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Scrolls {
    pub solve: u16,
    pub plan: u16,
    pub review: u16,
    pub patch: u16,
    pub sim: u16,
    /// Lines up from the bottom (0 = follow the tail).
    pub log: u16,
}

impl Model {
    /// An empty model for the given domains root and provider name.
    pub fn new(root: PathBuf, provider: &str) -> Self {
        Model {
            scenes: ScenesState { root, ..Default::default() },
            provider: provider.to_string(),
            ..Default::default()
        }
    }

    /// Appends a log line (bounded).
    pub fn log(&mut self, level: Level, text: impl Into<String>) {
        self.log_seq += 1;
        self.logs.push(LogLine { seq: self.log_seq, level, text: text.into() });
        if self.logs.len() > LOG_CAPACITY {
            let excess = self.logs.len() - LOG_CAPACITY;
            self.logs.drain(..excess);
        }
    }

    /// The selected scene as a reference the runtime can load.
    pub fn selected_scene(&self) -> Option<SceneRef> {
        let d = self.scenes.domain()?;
        let p = d.problems.get(self.scenes.selected_problem)?;
        let scene = SceneRef {
            domain_path: d.domain_path.clone(),
            problem_path: p.path.clone(),
            label: format!("{}/{}", d.name, p.name),
        };
        // A problem made of accepted perceived facts stands in for the entry it was seen for.
        match &self.perception.applied {
            Some((source, seen)) if *source == scene => Some(seen.clone()),
            _ => Some(scene),
        }
    }

    /// True while the hybrid loop runs (including while it waits for approval).
    pub fn busy(&self) -> bool {
        matches!(
            self.run.status,
            RunStatus::Solving | RunStatus::AwaitingApproval | RunStatus::Cancelling
        )
    }
}
