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
    pub model: Option<String>,
    pub prompt_sha: Option<String>,
    pub approved_by: String,
    pub approved_at: String,
    pub operator: String,
    pub host: String,
    pub robot: String,
    pub provider: String,
}

/// The columns of a `known_flaws` row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FlawRow {
    pub signature: String,
    pub domain_fp: String,
    /// JSON [`FixSet`].
    pub fixes: String,
    pub rationale: String,
    pub model: Option<String>,
    pub prompt_sha: Option<String>,
    pub approved_by: String,
    pub approved_at: String,
    pub operator: String,
    pub host: String,
    pub robot: String,
    pub provider: String,
}

/// The `known_plans` columns in [`PlanRow`] order.
pub const PLAN_COLS: &str = "signature, domain_fp, plan, cost, source, review_feedback, model, \
     prompt_sha, approved_by, approved_at, operator, host, robot, provider";
/// The `known_flaws` columns in [`FlawRow`] order.
pub const FLAW_COLS: &str = "signature, domain_fp, fixes, rationale, model, prompt_sha, \
     approved_by, approved_at, operator, host, robot, provider";
/// The `confirmations` columns in [`Confirmation`](super::Confirmation) order.
pub const CONFIRM_COLS: &str =
    "kind, signature, domain_fp, operator, host, robot, approved_by, approved_at, provider, model, same";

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
            model: p.model.clone(),
            prompt_sha: p.prompt_sha.clone(),
            approved_by: p.approved_by.clone(),
            approved_at: p.approved_at.clone(),
            operator: p.provenance.operator.clone(),
            host: p.provenance.host.clone(),
            robot: p.provenance.robot.clone().unwrap_or_default(),
            provider: p.provenance.provider.clone().unwrap_or_default(),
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
            model: self.model,
            prompt_sha: self.prompt_sha,
            approved_by: self.approved_by,
            approved_at: self.approved_at,
            provenance: Provenance {
                operator: self.operator,
                host: self.host,
                robot: opt(self.robot),
                provider: opt(self.provider),
            },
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
            model: f.model.clone(),
            prompt_sha: f.prompt_sha.clone(),
            approved_by: f.approved_by.clone(),
            approved_at: f.approved_at.clone(),
            operator: f.provenance.operator.clone(),
            host: f.provenance.host.clone(),
            robot: f.provenance.robot.clone().unwrap_or_default(),
            provider: f.provenance.provider.clone().unwrap_or_default(),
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
            model: self.model,
            prompt_sha: self.prompt_sha,
            approved_by: self.approved_by,
            approved_at: self.approved_at,
            provenance: Provenance {
                operator: self.operator,
                host: self.host,
                robot: opt(self.robot),
                provider: opt(self.provider),
            },
        })
    }
}
