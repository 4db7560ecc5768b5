//! The session schema: one JSON object per line, tagged by `kind`. The first line is the
//! [`Header`] with the format version; a reader refuses other versions.

use serde::{Deserialize, Serialize};

use crate::hybrid::{Branch, Decision, Event};

/// The session format written by this build.
pub const SESSION_VERSION: u32 = 1;

/// The first line of every session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub version: u32,
    /// The Cogent version that wrote it.
    pub cogent: String,
    /// RFC 3339 UTC start time.
    pub started_at: String,
    /// Provider and model of the recorded run (`offline`, `anthropic`, ...).
    pub provider: String,
    pub model: String,
    /// Free text: what the session is about (`beer review`).
    pub label: String,
}

/// Which goal a run used.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "goal", rename_all = "kebab-case")]
pub enum GoalRecord {
    /// The problem file's own goal.
    Problem,
    /// Atoms parsed from the operator's text and confirmed.
    Atoms { text: String, atoms: Vec<String> },
}

/// What GetPlan returned, as recorded and compared on replay.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutcomeRecord {
    pub branch: Branch,
    pub plan: crate::pddl::Plan,
    pub cost: Option<i64>,
    pub validated: bool,
    pub llm_calls: u32,
    pub cache_hit: bool,
    /// Ids of the feedback items and patches the run produced.
    #[serde(default)]
    pub feedback: Vec<String>,
    #[serde(default)]
    pub fixes: Vec<String>,
}

/// One line of a session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Record {
    Header(Header),
    /// An operator input that is not a decision (scene chosen, goal typed, cache entry deleted,
    /// cancel, sim started).
    Input {
        what: String,
        detail: String,
    },
    /// A hybrid-loop run starts: the task exactly as solved (the PDDL text, so a replay does not
    /// depend on the files still being there) and the goal choice.
    RunStarted {
        run: u32,
        label: String,
        domain_path: String,
        problem_path: String,
        domain_pddl: String,
        problem_pddl: String,
        goal: GoalRecord,
        /// Whether the loop reviewed repaired plans (recordings made before it did lack it).
        #[serde(default)]
        review_repaired: bool,
    },
    /// The cache rows a run could read, as they were when it started: every known plan and
    /// known flaw of its signature. A replay rebuilds its isolated cache from these, so it
    /// never depends on the cache of the machine it runs on.
    CacheRead {
        run: u32,
        signature: String,
        plans: Vec<crate::cache::KnownPlan>,
        flaws: Vec<crate::cache::KnownFlaw>,
    },
    /// A hybrid-loop event of a run (LLM requests and replies with mode and prompt hash, solver
    /// progress summaries, validations, cache writes).
    Event {
        run: u32,
        event: Event,
    },
    /// One LLM exchange of a run (mode, prompt hash, prompt and reply text; never headers).
    Llm {
        run: u32,
        exchange: crate::llm::Exchange,
    },
    /// The operator's answer to an approval request, in the order asked.
    Decision {
        run: u32,
        item: String,
        decision: Decision,
    },
    /// The run's outcome.
    Outcome {
        run: u32,
        outcome: OutcomeRecord,
    },
    /// The run failed (or was cancelled).
    Failed {
        run: u32,
        error: String,
    },
    /// A simulation finished or failed.
    Sim {
        summary: String,
        mcap_path: Option<String>,
    },
}

/// The item kind of an approval, as recorded in [`Record::Decision`]: `feedback`, `patch`, `plan`.
pub fn item_kind(item: &str) -> &str {
    item.split_whitespace().next().unwrap_or("")
}

impl OutcomeRecord {
    /// The recorded form of a hybrid-loop outcome.
    pub fn from_outcome(o: &crate::hybrid::Outcome) -> Self {
        OutcomeRecord {
            branch: o.branch,
            plan: o.plan.clone(),
            cost: o.cost,
            validated: o.validated,
            llm_calls: o.llm_calls,
            cache_hit: o.cache_hit,
            feedback: o.feedback.iter().map(|f| f.id.clone()).collect(),
            fixes: o.fixes.iter().map(|p| p.id.clone()).collect(),
        }
    }
}
