//! The fix model: a versioned JSON schema of edits to a domain and problem, as proposed by the
//! gap analysis or the commonsense review and approved by the operator.
//!
//! Atoms, conditions and effects are written as PDDL text inside the JSON (`"(microwave-on ?m)"`,
//! `"(not (fridge-open))"`): that is what both people and language models write reliably. They are
//! parsed and type-checked against the domain before a fix set is ever shown as applicable.

use serde::{Deserialize, Serialize};

/// The version of the fix schema written by this build. Readers accept this version only.
pub const FIX_SCHEMA_VERSION: u32 = 1;

/// A parameter of a new action: `{"name": "?m", "type": "microwave"}`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ParamSpec {
    pub name: String,
    #[serde(rename = "type", default = "default_type")]
    pub ty: String,
}

fn default_type() -> String {
    "object".to_string()
}

/// One edit.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Fix {
    /// A whole new action schema.
    AddAction {
        name: String,
        parameters: Vec<ParamSpec>,
        /// A PDDL condition, e.g. `"(and (at ?r ?l) (door-closed ?m))"`.
        precondition: String,
        /// A PDDL effect, e.g. `"(and (microwave-on ?m))"`.
        effect: String,
    },
    /// Adds a literal to an action's precondition (over the action's parameters and constants).
    AddPrecondition { action: String, literal: String },
    /// Removes a literal from an action's top-level precondition conjunction.
    RemovePrecondition { action: String, literal: String },
    /// Adds an effect literal (`"(p ?x)"` or `"(not (p ?x))"`) to an action.
    AddEffect { action: String, literal: String },
    /// Adds a ground atom to the problem's initial state.
    AddInitFact { atom: String },
    /// Adds a ground literal to the problem's hard goal.
    AddGoal { literal: String },
    /// Adds a PDDL3 soft goal `(preference NAME literal)` with a weight in the metric.
    AddSoftGoal { name: String, literal: String, weight: i64 },
}

/// A set of fixes, applied in order. Applying a set is deterministic and idempotent.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixSet {
    pub version: u32,
    pub fixes: Vec<Fix>,
}

impl FixSet {
    pub fn new(fixes: Vec<Fix>) -> Self {
        FixSet { version: FIX_SCHEMA_VERSION, fixes }
    }
}
