//! The public vocabulary of the hybrid loop: branches, events, feedback, patches, decisions.
//! The TUI and the session recorder consume exactly these types.

use serde::{Deserialize, Serialize};

use crate::cache::EntryKind;
use crate::llm::Mode;
use crate::pddl::Plan;
use crate::planner::Status;

/// Cache tables travel in events by their table names (`known_plans`, `known_flaws`).
mod table {
    use crate::cache::EntryKind;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(kind: &EntryKind, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(kind.table())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<EntryKind, D::Error> {
        let name = String::deserialize(d)?;
        EntryKind::from_table(&name).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown cache table `{name}` (expected known_plans or known_flaws)"
            ))
        })
    }
}

/// Which branch of GetPlan produced the result (a contract: `cogent solve --json` prints it).
/// Its kebab-case name is the one spelling for JSON, `Display` and the text output.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, strum::Display, strum::VariantArray,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
pub enum Branch {
    /// Branch 1: the signature was in known-plans and the plan re-validated.
    CachedPlan,
    /// Branch 2: the signature was in known-flaws; the cached fixes were applied and re-solved.
    KnownFlaw,
    /// Branch 3A: solved, and the review found nothing to fix.
    ReviewedOk,
    /// Branch 3A: solved, the review found omissions, and a fixed plan was produced and validated.
    ReviewedFixed,
    /// Branch 3B: proved unsolvable, and a domain repair made it solvable.
    Repaired,
    /// Branch 3B: proved unsolvable and no fix was found (or none was approved).
    Unsolvable,
    /// The search hit its limits and no subgoals helped.
    LimitReached,
}

/// Which search found a plan (a contract: `cogent solve --json` prints it as `search`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, strum::Display)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
pub enum SearchKind {
    /// A cost-optimal configuration (A* with an admissible heuristic) finished.
    Optimal,
    /// The satisficing planner found it: the optimal search ran out (anytime fallback) or
    /// the stage was searched that way from the start (subgoal stages).
    Satisficing,
}

/// The anytime fallback improved on its first plan: the costs of the first and the final one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Anytime {
    pub first_cost: i64,
    pub final_cost: i64,
    /// How many better plans followed the first.
    pub improvements: usize,
}

/// One piece of commonsense feedback from the review (e.g. "the fridge is left open").
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Feedback {
    /// Stable id within one run (`f1`, `f2`, ...).
    pub id: String,
    /// One-line description for the operator.
    pub issue: String,
    /// Why it matters.
    pub reason: String,
    /// The PDDL literal that should hold at the end, e.g. `(fridge-closed)` or `(not (fridge-open))`.
    pub literal: String,
    /// Weight as a soft goal; `None` means a hard goal.
    pub weight: Option<i64>,
}

/// A proposed domain/problem patch from the gap analysis (or the review's compiled goals).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PatchProposal {
    pub id: String,
    pub fixes: crate::pddl::patch::FixSet,
    pub rationale: String,
    /// Unified diff of the canonical PDDL (domain, then problem).
    pub diff: String,
    /// True when the patched task was re-solved and its plan validated.
    pub resolves: bool,
    /// The validated plan on the patched task, when `resolves`.
    pub plan: Plan,
}

/// The operator's answer to a proposal.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "decision")]
pub enum Decision {
    Accept,
    Reject,
    /// Accept with an edited literal / weight (feedback only).
    Edit {
        literal: String,
        weight: Option<i64>,
    },
}

/// Who approves. The TUI asks the operator; the CLI asks on stdin or answers by flag; the
/// replayer answers from the recording. Calls block the hybrid loop until answered.
pub trait Approver: Send {
    /// One piece of review feedback, with the original plan and the fixed plan it leads to.
    fn feedback(&mut self, feedback: &Feedback, original: &Plan, fixed: &Plan) -> Decision;
    /// A domain patch that was type-checked and (if `resolves`) re-solved and validated.
    fn patch(&mut self, patch: &PatchProposal) -> Decision;
    /// A plan about to be cached (review found nothing): approve caching it.
    fn plan(&mut self, plan: &Plan, branch: Branch) -> Decision;
    /// The name recorded as `approved_by` (e.g. `operator:alice`, `cli:--approve=all`).
    fn who(&self) -> String;
    /// The review's items, before they are put one by one (a screen can say "2 of 4").
    fn review_items(&mut self, _items: &[Feedback]) {}
    /// The edit of `feedback` to `literal` does not type-check (`error` says why): ask again.
    /// `None` (the default, for approvers that never edit) drops the item.
    fn edit_refused(
        &mut self,
        _feedback: &Feedback,
        _original: &Plan,
        _fixed: &Plan,
        _literal: &str,
        _error: &str,
    ) -> Option<Decision> {
        None
    }
}

/// What the loop reports as it goes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum Event {
    /// The problem signature and domain fingerprint were computed.
    Signature { signature: String, domain_fp: String },
    /// A cache lookup.
    CacheLookup {
        #[serde(with = "table")]
        table: EntryKind,
        hit: bool,
    },
    /// A cached entry did not re-validate against the current domain and was skipped.
    StaleCacheEntry {
        #[serde(with = "table")]
        table: EntryKind,
        reason: String,
    },
    /// The loop entered a branch.
    Branch { branch: Branch },
    /// A solver run starts (`purpose`: "initial", "fixed-plan", "repair", "known-flaw", "subgoal").
    SolverStarted { purpose: String, search: String },
    /// Live search statistics.
    SolverProgress {
        expanded: u64,
        generated: u64,
        evaluated: u64,
        best_h: Option<u64>,
        f_layer: Option<u64>,
        elapsed_ms: u64,
    },
    /// A solver run ended (`status`: solved / unsolvable / exhausted / limit).
    SolverFinished { status: Status, cost: Option<u64>, plan_len: usize, expanded: u64, ms: u64 },
    /// A request to the language model (or the offline provider).
    LlmRequest { mode: Mode, prompt_sha: String, prompt: String },
    /// Its reply (raw text, as received).
    LlmResponse { mode: Mode, model: String, text: String, ms: u64 },
    /// An LLM reply was rejected (schema, names, validation) and maybe retried.
    LlmRejected { mode: Mode, reason: String },
    /// A plan went through the validator.
    Validation { plan: Plan, valid: bool, detail: String },
    /// Review feedback produced.
    FeedbackProposed { feedback: Feedback, fixed_plan: Plan },
    /// A patch produced.
    PatchProposed { patch: PatchProposal },
    /// The approver answered.
    Approval { item: String, decision: Decision, by: String },
    /// Something was written to a cache.
    CacheWrite {
        #[serde(with = "table")]
        table: EntryKind,
        signature: String,
    },
    /// Free-form progress note.
    Log { message: String },
}
