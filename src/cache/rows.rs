//! The cache's own row types: what a stored row holds, column by column, and how its JSON
//! columns decode. Stored rows never go through the LLM reply schema, so a change to that schema
//! (a new field, a stricter parser) cannot turn old rows into unreadable ones: unknown JSON
//! fields in a stored column are ignored, and fields added later have defaults.

use serde::{Deserialize, Serialize};

use super::{CacheError, KnownFlaw, KnownPlan, PlanSource, Provenance};
use crate::pddl::patch::FixSet;
use crate::pddl::Plan;

/// One item of review feedback a cached plan answers, as stored.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReviewNote {
    /// What is wrong, in words.
    #[serde(default)]
    pub issue: String,
    /// The literal that should (not) hold, e.g. `(fridge-closed)`.
    #[serde(default)]
    pub literal: String,
    /// Why it matters.
    #[serde(default)]
    pub reason: String,
    /// Soft-goal weight, when one was given.
    #[serde(default)]
    pub weight: Option<i64>,
}

/// The eight provenance columns both tables end with, in [`PROVENANCE_COLS`] order: which
/// model and prompt proposed the entry, who approved it and when, and where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProvenanceRow {
    pub model: Option<String>,
    pub prompt_sha: Option<String>,
    pub approved_by: String,
    pub approved_at: String,
    pub operator: String,
    pub host: String,
    /// Empty when no robot id was set.
    pub robot: String,
    /// Empty on rows from before provenance.
    pub provider: String,
}

/// The columns of a `known_plans` row, as both backends store them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanRow {
    pub signature: String,
    pub domain_fp: String,
    /// JSON array of steps.
    pub plan: String,
    pub cost: i64,
    pub source: String,
    /// JSON array of [`ReviewNote`].
    pub review_feedback: String,
    pub provenance: ProvenanceRow,
}

/// The columns of a `known_flaws` row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FlawRow {
    pub signature: String,
    pub domain_fp: String,
    /// JSON [`FixSet`].
    pub fixes: String,
    pub rationale: String,
    pub provenance: ProvenanceRow,
}

/// The [`ProvenanceRow`] columns, in its order (the last eight of both tables).
macro_rules! provenance_cols {
    () => {
        "model, prompt_sha, approved_by, approved_at, operator, host, robot, provider"
    };
}
/// The [`ProvenanceRow`] columns, in its order.
pub const PROVENANCE_COLS: &str = provenance_cols!();
/// The `known_plans` columns in [`PlanRow`] order.
pub const PLAN_COLS: &str =
    concat!("signature, domain_fp, plan, cost, source, review_feedback, ", provenance_cols!());
/// The `known_flaws` columns in [`FlawRow`] order.
pub const FLAW_COLS: &str = concat!("signature, domain_fp, fixes, rationale, ", provenance_cols!());
/// The `confirmations` columns in [`Confirmation`](super::Confirmation) order.
pub const CONFIRM_COLS: &str =
    "kind, signature, domain_fp, operator, host, robot, approved_by, approved_at, provider, model, same";

/// A result row of `SELECT {PLAN_COLS}` or `SELECT {FLAW_COLS}`, read by column index: each
/// backend implements it for its own row type, so the column order is written once, here.
pub trait Columns {
    type Error;
    fn text(&self, i: usize) -> Result<String, Self::Error>;
    fn maybe_text(&self, i: usize) -> Result<Option<String>, Self::Error>;
    fn int(&self, i: usize) -> Result<i64, Self::Error>;
}

impl ProvenanceRow {
    /// The provenance columns of a result row, starting at column `first`.
    pub fn read<C: Columns>(r: &C, first: usize) -> Result<ProvenanceRow, C::Error> {
        Ok(ProvenanceRow {
            model: r.maybe_text(first)?,
            prompt_sha: r.maybe_text(first + 1)?,
            approved_by: r.text(first + 2)?,
            approved_at: r.text(first + 3)?,
            operator: r.text(first + 4)?,
            host: r.text(first + 5)?,
            robot: r.text(first + 6)?,
            provider: r.text(first + 7)?,
        })
    }

    /// The columns that store an entry's model, prompt, approval and provenance.
    pub fn encode(
        model: &Option<String>,
        prompt_sha: &Option<String>,
        approved_by: &str,
        approved_at: &str,
        p: &Provenance,
    ) -> ProvenanceRow {
        ProvenanceRow {
            model: model.clone(),
            prompt_sha: prompt_sha.clone(),
            approved_by: approved_by.to_string(),
            approved_at: approved_at.to_string(),
            operator: p.operator.clone(),
            host: p.host.clone(),
            robot: p.robot.clone().unwrap_or_default(),
            provider: p.provider.clone().unwrap_or_default(),
        }
    }

    /// Who, where and with which provider (an empty robot or provider column is none).
    pub fn provenance(&self) -> Provenance {
        Provenance {
            operator: self.operator.clone(),
            host: self.host.clone(),
            robot: opt(self.robot.clone()),
            provider: opt(self.provider.clone()),
        }
    }
}

impl PlanRow {
    /// The row of a `SELECT {PLAN_COLS}` result.
    pub fn read<C: Columns>(r: &C) -> Result<PlanRow, C::Error> {
        Ok(PlanRow {
            signature: r.text(0)?,
            domain_fp: r.text(1)?,
            plan: r.text(2)?,
            cost: r.int(3)?,
            source: r.text(4)?,
            review_feedback: r.text(5)?,
            provenance: ProvenanceRow::read(r, 6)?,
        })
    }
}

impl FlawRow {
    /// The row of a `SELECT {FLAW_COLS}` result.
    pub fn read<C: Columns>(r: &C) -> Result<FlawRow, C::Error> {
        Ok(FlawRow {
            signature: r.text(0)?,
            domain_fp: r.text(1)?,
            fixes: r.text(2)?,
            rationale: r.text(3)?,
            provenance: ProvenanceRow::read(r, 4)?,
        })
    }
}

fn opt(s: String) -> Option<String> {
    Some(s).filter(|s| !s.is_empty())
}

fn to_json<T: Serialize>(
    signature: &str,
    field: &'static str,
    v: &T,
) -> Result<String, CacheError> {
    serde_json::to_string(v).map_err(|e| CacheError::Corrupt {
        signature: signature.to_string(),
        field,
        what: e.to_string(),
    })
}

impl PlanRow {
    /// The row that stores `p`.
    pub fn encode(p: &KnownPlan) -> Result<PlanRow, CacheError> {
        Ok(PlanRow {
            signature: p.signature.clone(),
            domain_fp: p.domain_fp.clone(),
            plan: to_json(&p.signature, "plan", &p.plan)?,
            cost: p.cost,
            source: p.source.as_str().to_string(),
            review_feedback: to_json(&p.signature, "review_feedback", &p.review_feedback)?,
            provenance: ProvenanceRow::encode(
                &p.model,
                &p.prompt_sha,
                &p.approved_by,
                &p.approved_at,
                &p.provenance,
            ),
        })
    }

    /// The plan this row stores.
    pub fn decode(self) -> Result<KnownPlan, CacheError> {
        let corrupt = |field: &'static str, what: String| CacheError::Corrupt {
            signature: self.signature.clone(),
            field,
            what,
        };
        let plan: Plan =
            serde_json::from_str(&self.plan).map_err(|e| corrupt("plan", e.to_string()))?;
        let review_feedback: Vec<ReviewNote> = serde_json::from_str(&self.review_feedback)
            .map_err(|e| corrupt("review_feedback", e.to_string()))?;
        let source = PlanSource::parse(&self.source)
            .ok_or_else(|| corrupt("source", self.source.clone()))?;
        Ok(KnownPlan {
            signature: self.signature,
            domain_fp: self.domain_fp,
            plan,
            cost: self.cost,
            source,
            review_feedback,
            provenance: self.provenance.provenance(),
            model: self.provenance.model,
            prompt_sha: self.provenance.prompt_sha,
            approved_by: self.provenance.approved_by,
            approved_at: self.provenance.approved_at,
        })
    }
}

impl FlawRow {
    /// The row that stores `f`.
    pub fn encode(f: &KnownFlaw) -> Result<FlawRow, CacheError> {
        Ok(FlawRow {
            signature: f.signature.clone(),
            domain_fp: f.domain_fp.clone(),
            fixes: to_json(&f.signature, "fixes", &f.fixes)?,
            rationale: f.rationale.clone(),
            provenance: ProvenanceRow::encode(
                &f.model,
                &f.prompt_sha,
                &f.approved_by,
                &f.approved_at,
                &f.provenance,
            ),
        })
    }

    /// The fix set this row stores.
    pub fn decode(self) -> Result<KnownFlaw, CacheError> {
        let fixes: FixSet = serde_json::from_str(&self.fixes).map_err(|e| CacheError::Corrupt {
            signature: self.signature.clone(),
            field: "fixes",
            what: e.to_string(),
        })?;
        Ok(KnownFlaw {
            signature: self.signature,
            domain_fp: self.domain_fp,
            fixes,
            rationale: self.rationale,
            provenance: self.provenance.provenance(),
            model: self.provenance.model,
            prompt_sha: self.provenance.prompt_sha,
            approved_by: self.provenance.approved_by,
            approved_at: self.provenance.approved_at,
        })
    }
}
