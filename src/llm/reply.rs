//! Typed reply schemas, one per mode, with their JSON schemas and a strict parser.
//!
//! The JSON schemas are written to be accepted both by Anthropic tool use and by OpenAI's
//! `response_format: json_schema` in strict mode: every object lists all its properties as
//! required and forbids others; optional values are nullable instead of absent. The serde types
//! are a little more lenient than the schema in one place only: the gap-analysis `fixes` may be
//! absent, so the seed's published reply (section 4.1) still parses.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::Mode;
pub use crate::pddl::patch::Feedback;
use crate::pddl::patch::{FixSet, FIX_SCHEMA_VERSION};
use crate::pddl::{Plan, PlanParseError};

/// Why a reply text was not accepted.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ReplyError {
    #[error("the reply is empty")]
    Empty,
    #[error("the reply contains no JSON object (it starts: {excerpt:?})")]
    NoJson { excerpt: String },
    #[error("the reply is not well-formed JSON: {what}")]
    Malformed { what: String },
    #[error("the reply does not match the schema: {what}")]
    Schema { what: String },
    #[error("the reply is invalid: {what}")]
    Invalid { what: String },
    /// The caller's own check refused it (unknown action names and the like).
    #[error("the reply was rejected: {what}")]
    Rejected { what: String },
}

/// A mode's reply type.
pub trait Reply: DeserializeOwned + Serialize {
    /// The mode this reply answers.
    const MODE: Mode;
    /// JSON schema of the reply.
    fn schema() -> Value;
    /// Checks that serde cannot express (non-empty lists, PDDL-looking literals, ...).
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

/// Parses a reply strictly: the text must hold exactly one JSON object of type `T`. A Markdown
/// code fence around it, and prose before or after it, are tolerated; a wrong schema is not.
pub fn parse_reply<T: DeserializeOwned>(text: &str) -> Result<T, ReplyError> {
    let trimmed = text.trim();
    if trimmed.is_empty() {
        return Err(ReplyError::Empty);
    }
    let candidate = if trimmed.starts_with('{') { trimmed } else { extract_json(trimmed)? };
    serde_json::from_str::<T>(candidate).map_err(|e| classify(&e))
}

fn classify(e: &serde_json::Error) -> ReplyError {
    use serde_json::error::Category;
    match e.classify() {
        Category::Data => ReplyError::Schema { what: e.to_string() },
        Category::Eof => ReplyError::Malformed { what: format!("truncated: {e}") },
        Category::Syntax | Category::Io => ReplyError::Malformed { what: e.to_string() },
    }
}

/// Finds the JSON object in a reply with prose or a code fence around it.
fn extract_json(text: &str) -> Result<&str, ReplyError> {
    // Prefer the contents of a ```json (or bare ```) fence.
    let body = match text.find("```") {
        Some(start) => {
            let after = text.get(start + 3..).unwrap_or("");
            let after = after.strip_prefix("json").unwrap_or(after);
            match after.find("```") {
                Some(end) => after.get(..end).unwrap_or(after),
                None => after,
            }
        }
        None => text,
    };
    let Some(open) = body.find('{') else {
        return Err(ReplyError::NoJson { excerpt: text.chars().take(80).collect() });
    };
    let from_open = body.get(open..).unwrap_or("");
    match matching_brace(from_open) {
        Some(end) => Ok(from_open.get(..=end).unwrap_or(from_open)),
        // Unbalanced: hand the rest to serde so the error says "truncated".
        None => Ok(from_open.trim_end()),
    }
}

/// Byte index of the `}` closing the object that starts at byte 0, respecting JSON strings.
fn matching_brace(s: &str) -> Option<usize> {
    let mut depth = 0usize;
    let mut in_string = false;
    let mut escaped = false;
    for (i, c) in s.char_indices() {
        if in_string {
            match c {
                _ if escaped => escaped = false,
                '\\' => escaped = true,
                '"' => in_string = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '{' => depth += 1,
            '}' => {
                depth = depth.checked_sub(1)?;
                if depth == 0 {
                    return Some(i);
                }
            }
            _ => {}
        }
    }
    None
}

/// Is `s` one parenthesised PDDL literal such as `(fridge-closed)` or `(not (open ?d))`?
pub fn is_pddl_literal(s: &str) -> bool {
    let s = s.trim();
    if !(s.starts_with('(') && s.ends_with(')')) {
        return false;
    }
    let mut depth = 0i64;
    for (i, c) in s.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => {
                depth -= 1;
                // The outer parenthesis may only close at the very end.
                if depth == 0 && i + 1 != s.len() {
                    return false;
                }
                if depth < 0 {
                    return false;
                }
            }
            _ => {}
        }
    }
    depth == 0 && s.len() > 2 && s.get(1..s.len() - 1).is_some_and(|inner| !inner.trim().is_empty())
}

/// Normalises one plan step to the IPC form `(name arg ...)`, lower-cased. Accepts that form and
/// the function-call form the seed prints, `name(arg, arg)`. `None` if it is neither.
pub fn normalize_step(step: &str) -> Option<String> {
    let s = step.trim();
    let words: Vec<String> =
        if let Some(inner) = s.strip_prefix('(').and_then(|r| r.strip_suffix(')')) {
            inner.split_whitespace().map(str::to_lowercase).collect()
        } else {
            let open = s.find('(')?;
            let name = s.get(..open)?.trim();
            let args = s.get(open + 1..)?.strip_suffix(')')?;
            std::iter::once(name.to_lowercase())
                .chain(args.split(',').map(|a| a.trim().to_lowercase()).filter(|a| !a.is_empty()))
                .collect()
        };
    let ok = |w: &String| {
        !w.is_empty() && w.chars().all(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | '?'))
    };
    if words.is_empty() || !words.iter().all(ok) {
        return None;
    }
    Some(format!("({})", words.join(" ")))
}

fn check_literals<'a>(
    what: &str,
    items: impl IntoIterator<Item = &'a String>,
) -> Result<(), String> {
    for (i, l) in items.into_iter().enumerate() {
        if !is_pddl_literal(l) {
            return Err(format!(
                "{what}[{i}] = {l:?} is not a parenthesised PDDL literal such as \"(door-closed d1)\""
            ));
        }
    }
    Ok(())
}

fn check_plan(what: &str, plan: &[String]) -> Result<(), String> {
    if plan.is_empty() {
        return Err(format!("{what} is empty"));
    }
    for (i, s) in plan.iter().enumerate() {
        if normalize_step(s).is_none() {
            return Err(format!(
                "{what}[{i}] = {s:?} is not a plan step such as \"(move robot a b)\""
            ));
        }
    }
    Ok(())
}

fn strict_object(properties: Value) -> Value {
    let required: Vec<Value> = properties
        .as_object()
        .map(|m| m.keys().map(|k| Value::String(k.clone())).collect())
        .unwrap_or_default();
    json!({"type": "object", "properties": properties, "required": required, "additionalProperties": false})
}

fn string_array(description: &str) -> Value {
    json!({"type": "array", "items": {"type": "string"}, "description": description})
}

// ---------------------------------------------------------------------------------------------
// REVIEW_COMMONSENSE

/// Reply of REVIEW_COMMONSENSE.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReviewReply {
    pub is_good: bool,
    pub feedback: Vec<Feedback>,
}

impl Reply for ReviewReply {
    const MODE: Mode = Mode::ReviewCommonsense;
    fn schema() -> Value {
        strict_object(json!({
            "is_good": {"type": "boolean", "description": "true when the plan leaves nothing an operator would object to"},
            "feedback": {"type": "array", "items": strict_object(json!({
                "issue": {"type": "string"},
                "literal": {"type": "string", "description": "PDDL literal that should hold at the end, e.g. (fridge-closed)"},
                "reason": {"type": "string"},
                "weight": {"type": ["integer", "null"], "description": "soft-goal weight, positive"}
            }))}
        }))
    }
    fn validate(&self) -> Result<(), String> {
        if !self.is_good && self.feedback.is_empty() {
            return Err("is_good is false but feedback is empty".into());
        }
        check_literals("feedback.literal", self.feedback.iter().map(|f| &f.literal))?;
        for (i, f) in self.feedback.iter().enumerate() {
            if let Some(w) = f.weight {
                if w <= 0 {
                    return Err(format!("feedback[{i}].weight = {w} must be positive"));
                }
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// GENERATE_FIXED_PLAN

/// Reply of GENERATE_FIXED_PLAN.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedPlanReply {
    /// Steps in IPC form `(action arg ...)`.
    pub plan: Vec<String>,
}

impl FixedPlanReply {
    /// The plan, read from the reply's lines (where a reply's plan text becomes a [`Plan`]).
    pub fn plan(&self) -> Result<Plan, PlanParseError> {
        Plan::from_lines(&self.plan)
    }
}

impl Reply for FixedPlanReply {
    const MODE: Mode = Mode::GenerateFixedPlan;
    fn schema() -> Value {
        strict_object(
            json!({"plan": string_array("plan steps in order, each \"(action arg1 arg2 ...)\"")}),
        )
    }
    fn validate(&self) -> Result<(), String> {
        check_plan("plan", &self.plan)
    }
}

// ---------------------------------------------------------------------------------------------
// GAP_ANALYSIS_FOR_DOMAIN

/// A precondition that can never be met (the seed's shape).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissingPrecondition {
    pub action: String,
    pub atom: String,
    pub why: String,
}

/// Reply of GAP_ANALYSIS_FOR_DOMAIN. `fixes` carries the full repair; the seed's published
/// shape has no `fixes` and parses with `fixes: None` (see [`GapAnalysisReply::needs_follow_up`]).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GapAnalysisReply {
    pub missing_actions: Vec<String>,
    pub missing_preconditions: Vec<MissingPrecondition>,
    #[serde(default)]
    pub fixes: Option<FixSet>,
    pub suggested_plan: Vec<String>,
    pub rationale: String,
}

impl GapAnalysisReply {
    /// True when the reply names missing actions but gives no fix set: the caller should ask
    /// [`GapAnalysisReply::follow_up_prompt`] or reject the reply.
    pub fn needs_follow_up(&self) -> bool {
        self.fixes.as_ref().is_none_or(|f| f.fixes.is_empty()) && !self.missing_actions.is_empty()
    }

    /// A user-prompt addendum asking for the full schema of the actions this reply only named.
    pub fn follow_up_prompt(&self) -> String {
        format!(
            "Your analysis named the missing action(s) {} but gave no `fixes`. Give the complete \
             repair now: for each missing action an `add-action` fix with its parameters (name \
             and type), its precondition and its effect in PDDL, using only predicates and types \
             of the domain; add `add-precondition`/`add-effect` fixes if they are needed too. \
             Reply with the whole JSON object again, `fixes` filled in.",
            self.missing_actions.join(", ")
        )
    }
}

fn fixset_schema() -> Value {
    let lit = |d: &str| json!({"type": "string", "description": d});
    let kind = |k: &str| json!({"type": "string", "enum": [k]});
    let variants = vec![
        strict_object(json!({
            "kind": kind("add-action"),
            "name": {"type": "string"},
            "parameters": {"type": "array", "items": strict_object(json!({
                "name": lit("variable, e.g. ?m"),
                "type": lit("a type of the domain, or object")
            }))},
            "precondition": lit("PDDL condition over the parameters, e.g. (and (at ?r ?l) (door-closed ?m))"),
            "effect": lit("PDDL effect, e.g. (and (microwave-on ?m))")
        })),
        strict_object(
            json!({"kind": kind("add-precondition"), "action": {"type": "string"}, "literal": lit("e.g. (door-closed ?m)")}),
        ),
        strict_object(
            json!({"kind": kind("remove-precondition"), "action": {"type": "string"}, "literal": {"type": "string"}}),
        ),
        strict_object(
            json!({"kind": kind("add-effect"), "action": {"type": "string"}, "literal": lit("e.g. (not (door-open ?m))")}),
        ),
        strict_object(
            json!({"kind": kind("add-init-fact"), "atom": lit("ground atom, e.g. (plugged-in microwave1)")}),
        ),
        strict_object(json!({"kind": kind("add-goal"), "literal": {"type": "string"}})),
        strict_object(
            json!({"kind": kind("add-soft-goal"), "name": {"type": "string"}, "literal": {"type": "string"}, "weight": {"type": "integer"}}),
        ),
    ];
    strict_object(json!({
        "version": {"type": "integer", "enum": [FIX_SCHEMA_VERSION]},
        "fixes": {"type": "array", "items": {"anyOf": variants}}
    }))
}

impl Reply for GapAnalysisReply {
    const MODE: Mode = Mode::GapAnalysisForDomain;
    fn schema() -> Value {
        strict_object(json!({
            "missing_actions": string_array("names of actions the domain lacks"),
            "missing_preconditions": {"type": "array", "items": strict_object(json!({
                "action": {"type": "string"},
                "atom": {"type": "string", "description": "the precondition atom that can never be met"},
                "why": {"type": "string"}
            }))},
            "fixes": {"anyOf": [fixset_schema(), {"type": "null"}]},
            "suggested_plan": string_array("plan with the fixes applied, each step \"(action arg ...)\""),
            "rationale": {"type": "string"}
        }))
    }
    fn validate(&self) -> Result<(), String> {
        if let Some(f) = &self.fixes {
            if f.version != FIX_SCHEMA_VERSION {
                return Err(format!(
                    "fixes.version = {} but this build reads version {FIX_SCHEMA_VERSION}",
                    f.version
                ));
            }
            use crate::pddl::patch::Fix;
            for (i, fix) in f.fixes.iter().enumerate() {
                if let Fix::AddAction { name, parameters, precondition, effect } = fix {
                    if name.trim().is_empty() {
                        return Err(format!("fixes[{i}]: add-action has an empty name"));
                    }
                    if let Some(p) = parameters.iter().find(|p| !p.name.starts_with('?')) {
                        return Err(format!(
                            "fixes[{i}]: parameter {:?} of {name} must start with '?'",
                            p.name
                        ));
                    }
                    if !is_pddl_literal(effect) {
                        return Err(format!("fixes[{i}]: the effect of {name} is not PDDL"));
                    }
                    if !precondition.trim().is_empty() && !is_pddl_literal(precondition) {
                        return Err(format!("fixes[{i}]: the precondition of {name} is not PDDL"));
                    }
                }
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// PARSE_GOAL

/// Reply of PARSE_GOAL: ground goal literals.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParseGoalReply {
    pub atoms: Vec<String>,
}

impl Reply for ParseGoalReply {
    const MODE: Mode = Mode::ParseGoal;
    fn schema() -> Value {
        strict_object(
            json!({"atoms": string_array("ground goal literals, e.g. (on-table beer-bottle)")}),
        )
    }
    fn validate(&self) -> Result<(), String> {
        if self.atoms.is_empty() {
            return Err("atoms is empty".into());
        }
        check_literals("atoms", &self.atoms)
    }
}

// ---------------------------------------------------------------------------------------------
// PERCEIVE_SCENE

/// Reply of PERCEIVE_SCENE: the ground atoms the image shows.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceiveSceneReply {
    pub facts: Vec<String>,
}

impl Reply for PerceiveSceneReply {
    const MODE: Mode = Mode::PerceiveScene;
    fn schema() -> Value {
        strict_object(
            json!({"facts": string_array("ground atoms the image shows, e.g. (on-platform cube-a platform-a)")}),
        )
    }
    fn validate(&self) -> Result<(), String> {
        if let Some(f) = self.facts.iter().find(|f| f.trim_start().starts_with("(not")) {
            return Err(format!("facts are positive atoms; {f} is a negation"));
        }
        check_literals("facts", &self.facts)
    }
}

// ---------------------------------------------------------------------------------------------
// SUGGEST_SUBGOALS

/// An extra precondition proposed to prune a hard search.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreconditionSuggestion {
    pub action: String,
    pub literal: String,
    pub reason: String,
}

/// Reply of SUGGEST_SUBGOALS: ordered ground subgoals and extra preconditions.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubgoalsReply {
    pub subgoals: Vec<String>,
    pub preconditions: Vec<PreconditionSuggestion>,
}

impl Reply for SubgoalsReply {
    const MODE: Mode = Mode::SuggestSubgoals;
    fn schema() -> Value {
        strict_object(json!({
            "subgoals": string_array("ground literals to achieve in this order, e.g. (inspected cube-a)"),
            "preconditions": {"type": "array", "items": strict_object(json!({
                "action": {"type": "string"},
                "literal": {"type": "string", "description": "over the action's parameters, e.g. (inspected ?c)"},
                "reason": {"type": "string"}
            }))}
        }))
    }
    fn validate(&self) -> Result<(), String> {
        if self.subgoals.is_empty() && self.preconditions.is_empty() {
            return Err("both subgoals and preconditions are empty".into());
        }
        check_literals("subgoals", &self.subgoals)?;
        check_literals("preconditions.literal", self.preconditions.iter().map(|p| &p.literal))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literal_shapes() {
        for (s, ok) in [
            ("(fridge-closed)", true),
            ("(not (open d1))", true),
            ("fridge-closed", false),
            ("(a) (b)", false),
            ("()", false),
            ("((a)", false),
        ] {
            assert_eq!(is_pddl_literal(s), ok, "{s}");
        }
    }

    #[test]
    fn step_forms() {
        assert_eq!(
            normalize_step("move(robot, table, fridge)").as_deref(),
            Some("(move robot table fridge)")
        );
        assert_eq!(normalize_step("(Open-Fridge robot)").as_deref(), Some("(open-fridge robot)"));
        assert_eq!(normalize_step("take-out(robot1, soup-bowl, ...)"), None);
        assert_eq!(normalize_step("just words"), None);
    }
}
