//! The one message enum: everything that can happen to the TUI, from the keyboard, the tick or
//! the background work (hybrid loop, approvals, cache, simulation), arrives as a [`Msg`].

use crossterm::event::KeyEvent;

use crate::hybrid::{Decision, Event};

use super::model::{ApprovalItem, CacheRow, DomainEntry, RunSummary, SceneRef};

/// Where the operator's answer to an approval goes: the hybrid loop's thread blocks on the
/// other end. Dropping it unanswered makes the approver see a rejection.
pub struct Reply(pub std::sync::mpsc::Sender<Decision>);

impl Reply {
    /// A reply channel and the receiver the approver blocks on.
    pub fn channel() -> (Reply, std::sync::mpsc::Receiver<Decision>) {
        let (tx, rx) = std::sync::mpsc::channel();
        (Reply(tx), rx)
    }

    /// Sends the decision; false when the asking side is gone.
    pub fn send(self, decision: Decision) -> bool {
        self.0.send(decision).is_ok()
    }
}

impl std::fmt::Debug for Reply {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Reply(..)")
    }
}

/// One joint sample from the simulation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointSample {
    pub name: String,
    pub position: f64,
    pub min: f64,
    pub max: f64,
    pub velocity: f64,
    pub effort: f64,
}

/// A snapshot of the simulated robot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimSample {
    pub joints: Vec<JointSample>,
    pub gripper: Option<JointSample>,
    /// Index of the plan step being executed.
    pub step: Option<usize>,
    pub action: Option<String>,
    /// Progress of the current action, 0..=1.
    pub progress: f64,
    pub sim_time: f64,
    pub real_time_factor: Option<f64>,
}

/// What the simulation task reports.
#[derive(Clone, Debug, PartialEq)]
pub enum SimUpdate {
    Started {
        mcap_path: Option<String>,
    },
    /// The scene from above, as the run starts.
    Layout(super::topdown::TopDown),
    /// The mobile base `(x, y, yaw)` and the fixtures' joint values now (kitchen scenes).
    Fixtures {
        base: [f64; 3],
        values: Vec<(String, f64)>,
    },
    /// A kernel was checked before step `index`, or the goal's (`goal`) after the last step.
    Checked {
        index: usize,
        goal: bool,
        held: usize,
        checked: usize,
        missing: Vec<String>,
    },
    Sample(SimSample),
    Finished {
        summary: String,
    },
    Failed {
        error: String,
    },
}

/// Everything that can happen.
#[derive(Debug)]
pub enum Msg {
    /// A key press.
    Key(KeyEvent),
    /// The terminal was resized (the next frame adapts; nothing to store).
    Resize(u16, u16),
    /// The periodic tick (spinner).
    Tick,
    /// The domains catalogue was (re)read.
    Scenes(Result<Vec<DomainEntry>, String>),
    /// A hybrid-loop event.
    Hybrid(Event),
    /// PARSE_GOAL answered for `text`.
    GoalParsed { text: String, result: Result<Vec<String>, String> },
    /// Parsed atoms of `text` that already hold in the problem's initial state.
    GoalAlreadyHolds { text: String, atoms: Vec<String> },
    /// The hybrid loop asks the operator.
    Approval { item: ApprovalItem, reply: Reply },
    /// A run started that the operator did not start here (a replay).
    RunStarted { scene: SceneRef },
    /// A replay answered the pending approval with the recorded decision.
    ReplayDecision(Decision),
    /// The cache rows the starting run can read (recorded so a replay rebuilds them).
    CacheRead {
        signature: String,
        plans: Vec<crate::cache::KnownPlan>,
        flaws: Vec<crate::cache::KnownFlaw>,
    },
    /// The hybrid loop returned.
    SolveFinished(Result<RunSummary, String>),
    /// The cache was read.
    Cache(Result<Vec<CacheRow>, String>),
    /// A cache entry was deleted (table, signature) or the deletion failed.
    CacheDeleted(Result<(String, String), String>),
    /// The simulation reported.
    Sim(SimUpdate),
    /// A look through a scene's camera finished.
    Seen(Box<Result<super::perception::Seen, String>>),
    /// The problem of accepted perceived facts was written (its scene) or could not be.
    SeenApplied(Result<SceneRef, String>),
    /// A background failure that is not tied to one request.
    Error(String),
    /// A request to the model is in flight: `waiting for the model (attempt 2 of 3, 37 s)`.
    Waiting(String),
    /// A note for the log pane.
    Log(String),
}
