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

/// One commonsense issue with a plan, as a review reports it and the known-flaws cache keeps
/// it: a literal that should hold at the end, compiled into a goal by [`FixSet::goals`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Feedback {
    /// What is wrong, in a few words ("the fridge is left open").
    pub issue: String,
    /// The PDDL literal that should hold at the end, e.g. `(fridge-closed)`.
    pub literal: String,
    /// Why an operator would care.
    pub reason: String,
    /// Suggested soft-goal weight (positive), if the model has an opinion.
    pub weight: Option<i64>,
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

    /// Goals that compile feedback into the problem: each `(name, literal, weight)` becomes a
    /// soft goal of that weight (at least 1), or a hard goal when the weight is `None`.
    pub fn goals<'a>(items: impl IntoIterator<Item = (String, &'a str, Option<i64>)>) -> Self {
        let fixes = items
            .into_iter()
            .map(|(name, literal, weight)| match weight {
                Some(w) => {
                    Fix::AddSoftGoal { name, literal: literal.to_string(), weight: w.max(1) }
                }
                None => Fix::AddGoal { literal: literal.to_string() },
            })
            .collect();
        FixSet::new(fixes)
    }
}

use super::ast::{ActionSchema, InitItem, TypeSpec, TypedName};
use super::ast::{Condition, Domain, Effect, Metric, Name, Preference, Problem, Requirement, Span};
use super::parser::{parse_condition, parse_effect, parse_literal};
use super::PddlError;

/// Why a fix set cannot be applied. Every variant names the fix (0-based index) and what is wrong.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PatchError {
    #[error("fix schema version {found} is not supported (this build reads version {expected})")]
    Version { found: u32, expected: u32 },
    #[error("fix {index} ({kind}): PDDL text `{text}` does not parse: {message}")]
    Syntax { index: usize, kind: &'static str, text: String, message: String },
    #[error("fix {index} ({kind}): no action named `{action}` in the domain")]
    UnknownAction { index: usize, kind: &'static str, action: String },
    #[error("fix {index} (add-action): an action named `{action}` already exists with a different schema")]
    ActionExists { index: usize, action: String },
    #[error("fix {index} (remove-precondition): `{literal}` is not in the top-level precondition of `{action}`")]
    NotInPrecondition { index: usize, action: String, literal: String },
    #[error("fix {index} ({kind}): `{text}` must be ground (no variables) in a problem edit")]
    NotGround { index: usize, kind: &'static str, text: String },
    #[error("fix {index} (add-soft-goal): weight {weight} must be positive")]
    BadWeight { index: usize, weight: i64 },
    #[error("fix {index} (add-soft-goal): a preference named `{name}` already exists with a different condition")]
    PreferenceExists { index: usize, name: String },
    #[error("the patched {what} does not type-check: {message}")]
    Check { what: &'static str, message: String },
}

impl Fix {
    /// The kebab-case kind, as in the JSON.
    pub fn kind(&self) -> &'static str {
        match self {
            Fix::AddAction { .. } => "add-action",
            Fix::AddPrecondition { .. } => "add-precondition",
            Fix::RemovePrecondition { .. } => "remove-precondition",
            Fix::AddEffect { .. } => "add-effect",
            Fix::AddInitFact { .. } => "add-init-fact",
            Fix::AddGoal { .. } => "add-goal",
            Fix::AddSoftGoal { .. } => "add-soft-goal",
        }
    }

    /// True when the fix edits the domain (else the problem).
    pub fn edits_domain(&self) -> bool {
        matches!(
            self,
            Fix::AddAction { .. }
                | Fix::AddPrecondition { .. }
                | Fix::RemovePrecondition { .. }
                | Fix::AddEffect { .. }
        )
    }

    /// A one-line human summary.
    pub fn summary(&self) -> String {
        match self {
            Fix::AddAction { name, .. } => format!("add action `{name}`"),
            Fix::AddPrecondition { action, literal } => {
                format!("add precondition {literal} to `{action}`")
            }
            Fix::RemovePrecondition { action, literal } => {
                format!("remove precondition {literal} from `{action}`")
            }
            Fix::AddEffect { action, literal } => format!("add effect {literal} to `{action}`"),
            Fix::AddInitFact { atom } => format!("add initial fact {atom}"),
            Fix::AddGoal { literal } => format!("add goal {literal}"),
            Fix::AddSoftGoal { name, literal, weight } => {
                format!("add soft goal `{name}`: {literal} (weight {weight})")
            }
        }
    }
}

fn syntax_err(index: usize, kind: &'static str, text: &str, e: PddlError) -> PatchError {
    PatchError::Syntax { index, kind, text: text.to_string(), message: e.message.clone() }
}

fn conjuncts(c: &Condition) -> Vec<Condition> {
    match c {
        Condition::And(items) => items.clone(),
        other => vec![other.clone()],
    }
}

fn effect_items(e: &Effect) -> Vec<Effect> {
    match e {
        Effect::And(items) => items.clone(),
        other => vec![other.clone()],
    }
}

fn action_mut<'a>(
    domain: &'a mut Domain,
    index: usize,
    kind: &'static str,
    action: &str,
) -> Result<&'a mut ActionSchema, PatchError> {
    let name = action.to_lowercase();
    domain.actions.iter_mut().find(|a| a.name.as_str() == name).ok_or(PatchError::UnknownAction {
        index,
        kind,
        action: action.to_string(),
    })
}

fn cond_is_ground(c: &Condition) -> bool {
    match c {
        Condition::And(v) | Condition::Or(v) => v.iter().all(cond_is_ground),
        Condition::Not(b) => cond_is_ground(b),
        Condition::Imply(a, b) => cond_is_ground(a) && cond_is_ground(b),
        Condition::Atom(a) => a.args.iter().all(|t| !t.name().is_variable()),
        Condition::Equal { left, right, .. } => {
            !left.name().is_variable() && !right.name().is_variable()
        }
        // Quantified variables are bound inside; the checker resolves them.
        Condition::Exists { .. } | Condition::Forall { .. } => true,
    }
}

/// Applies `fixes` to copies of `domain` and `problem`. Deterministic and idempotent: applying
/// the result's fixes again changes nothing. The result is type-checked; a fix that refers to
/// unknown names, has the wrong arity or wrong types is rejected with the checker's message.
pub fn apply(
    domain: &Domain,
    problem: &Problem,
    fixes: &FixSet,
) -> Result<(Domain, Problem), PatchError> {
    if fixes.version != FIX_SCHEMA_VERSION {
        return Err(PatchError::Version { found: fixes.version, expected: FIX_SCHEMA_VERSION });
    }
    let mut d = domain.clone();
    let mut p = problem.clone();
    for (index, fix) in fixes.fixes.iter().enumerate() {
        apply_one(&mut d, &mut p, index, fix)?;
    }
    super::check::check_domain(&d).map_err(|errs| PatchError::Check {
        what: "domain",
        message: errs.iter().map(|e| e.message.clone()).collect::<Vec<_>>().join("; "),
    })?;
    super::check::check_problem(&d, &p).map_err(|errs| PatchError::Check {
        what: "problem",
        message: errs.iter().map(|e| e.message.clone()).collect::<Vec<_>>().join("; "),
    })?;
    Ok((d, p))
}

fn apply_one(d: &mut Domain, p: &mut Problem, index: usize, fix: &Fix) -> Result<(), PatchError> {
    let kind = fix.kind();
    match fix {
        Fix::AddAction { name, parameters, precondition, effect } => {
            let pre = parse_condition(precondition)
                .map_err(|e| syntax_err(index, kind, precondition, e))?;
            let eff = parse_effect(effect).map_err(|e| syntax_err(index, kind, effect, e))?;
            let params = parameters
                .iter()
                .map(|ps| {
                    let mut n = ps.name.trim().to_string();
                    if !n.starts_with('?') {
                        n.insert(0, '?');
                    }
                    TypedName {
                        name: Name::synthetic(n),
                        ty: TypeSpec::single(Name::synthetic(ps.ty.trim())),
                    }
                })
                .collect();
            let schema = ActionSchema {
                name: Name::synthetic(name.trim()),
                params,
                precondition: pre,
                effect: eff,
                internal: false,
                span: Span::SYNTHETIC,
            };
            match d.actions.iter().find(|a| a.name == schema.name) {
                Some(existing) if same_action(existing, &schema) => {}
                Some(_) => {
                    return Err(PatchError::ActionExists { index, action: name.to_string() })
                }
                None => d.actions.push(schema),
            }
        }
        Fix::AddPrecondition { action, literal } => {
            let lit = parse_literal(literal).map_err(|e| syntax_err(index, kind, literal, e))?;
            let a = action_mut(d, index, kind, action)?;
            let mut items = conjuncts(&a.precondition);
            let c = lit.to_condition();
            if !items.contains(&c) {
                items.push(c);
            }
            a.precondition = Condition::And(items);
        }
        Fix::RemovePrecondition { action, literal } => {
            let lit = parse_literal(literal).map_err(|e| syntax_err(index, kind, literal, e))?;
            let a = action_mut(d, index, kind, action)?;
            let items = conjuncts(&a.precondition);
            let c = lit.to_condition();
            let kept: Vec<Condition> = items.iter().filter(|x| **x != c).cloned().collect();
            if kept.len() == items.len() && !a.internal {
                // Idempotence: a second application finds it gone. The first must find it.
                return Err(PatchError::NotInPrecondition {
                    index,
                    action: action.to_string(),
                    literal: literal.to_string(),
                });
            }
            a.precondition = Condition::And(kept);
        }
        Fix::AddEffect { action, literal } => {
            let lit = parse_literal(literal).map_err(|e| syntax_err(index, kind, literal, e))?;
            let a = action_mut(d, index, kind, action)?;
            let mut items = effect_items(&a.effect);
            let e = lit.to_effect();
            if !items.contains(&e) {
                items.push(e);
            }
            a.effect = Effect::And(items);
        }
        Fix::AddInitFact { atom } => {
            let lit = parse_literal(atom).map_err(|e| syntax_err(index, kind, atom, e))?;
            if !lit.positive || lit.atom.args.iter().any(|t| t.name().is_variable()) {
                return Err(PatchError::NotGround { index, kind, text: atom.to_string() });
            }
            let item = InitItem::Atom(lit.atom);
            if !p.init.contains(&item) {
                p.init.push(item);
            }
        }
        Fix::AddGoal { literal } => {
            let c = parse_condition(literal).map_err(|e| syntax_err(index, kind, literal, e))?;
            if !cond_is_ground(&c) {
                return Err(PatchError::NotGround { index, kind, text: literal.to_string() });
            }
            let mut items = conjuncts(&p.goal);
            if !items.contains(&c) {
                items.push(c);
            }
            p.goal = Condition::And(items);
        }
        Fix::AddSoftGoal { name, literal, weight } => {
            if *weight <= 0 {
                return Err(PatchError::BadWeight { index, weight: *weight });
            }
            let c = parse_condition(literal).map_err(|e| syntax_err(index, kind, literal, e))?;
            if !cond_is_ground(&c) {
                return Err(PatchError::NotGround { index, kind, text: literal.to_string() });
            }
            let pname = Name::synthetic(name.trim());
            match p.preferences.iter().find(|pr| pr.name == pname) {
                Some(existing) if existing.condition == c => {}
                Some(_) => {
                    return Err(PatchError::PreferenceExists { index, name: name.to_string() })
                }
                None => p.preferences.push(Preference {
                    name: pname.clone(),
                    condition: c,
                    span: Span::SYNTHETIC,
                }),
            }
            let metric = p.metric.get_or_insert_with(|| Metric {
                minimize: true,
                // A unit-cost domain has no `(total-cost)` to weigh (the compilation then
                // counts steps); a costed one keeps its costs in the metric.
                cost_weight: i64::from(d.functions.iter().any(|f| f.name.as_str() == "total-cost")),
                preference_weights: Default::default(),
                constant: 0,
                span: Span::SYNTHETIC,
            });
            metric.preference_weights.insert(pname.text.clone(), *weight);
            if !p.requirements.contains(&Requirement::Preferences) {
                p.requirements.push(Requirement::Preferences);
            }
        }
    }
    Ok(())
}

fn same_action(a: &ActionSchema, b: &ActionSchema) -> bool {
    a.name == b.name
        && a.params == b.params
        && a.precondition == b.precondition
        && a.effect == b.effect
}

/// A unified diff of the canonical PDDL of the domain and problem before and after a patch.
/// Empty when nothing changed.
pub fn diff(before: (&Domain, &Problem), after: (&Domain, &Problem)) -> String {
    let mut out = String::new();
    let pairs = [
        (
            "domain.pddl",
            super::printer::print_domain(before.0),
            super::printer::print_domain(after.0),
        ),
        (
            "problem.pddl",
            super::printer::print_problem(before.1),
            super::printer::print_problem(after.1),
        ),
    ];
    for (file, old, new) in pairs {
        if old == new {
            continue;
        }
        let d = similar::TextDiff::from_lines(&old, &new);
        out.push_str(
            &d.unified_diff()
                .context_radius(3)
                .header(&format!("a/{file}"), &format!("b/{file}"))
                .to_string(),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pddl::{parse_domain, parse_problem};

    const D: &str = "(define (domain k) (:requirements :strips :typing)
      (:types robot appliance)
      (:predicates (on ?a - appliance) (hot ?a - appliance) (near ?r - robot ?a - appliance))
      (:action wait :parameters (?r - robot ?a - appliance)
        :precondition (and (near ?r ?a) (on ?a)) :effect (hot ?a)))";
    const P: &str = "(define (problem p) (:domain k) (:objects r - robot m - appliance)
      (:init (near r m)) (:goal (hot m)))";

    fn add_switch() -> FixSet {
        FixSet::new(vec![Fix::AddAction {
            name: "switch-on".into(),
            parameters: vec![
                ParamSpec { name: "?r".into(), ty: "robot".into() },
                ParamSpec { name: "?a".into(), ty: "appliance".into() },
            ],
            precondition: "(near ?r ?a)".into(),
            effect: "(on ?a)".into(),
        }])
    }

    #[test]
    fn applying_is_idempotent_and_deterministic() {
        let (d, p) = (parse_domain(D).unwrap(), parse_problem(P).unwrap());
        let fixes = add_switch();
        let (d1, p1) = apply(&d, &p, &fixes).unwrap();
        let (d2, p2) = apply(&d1, &p1, &fixes).unwrap();
        assert_eq!(d1, d2);
        assert_eq!(p1, p2);
        assert_eq!(d1.actions.len(), 2);
        let text = diff((&d, &p), (&d1, &p1));
        assert!(text.contains("+  (:action switch-on"), "{text}");
        assert!(!text.contains("problem.pddl"), "the problem did not change: {text}");
    }

    #[test]
    fn unknown_names_and_wrong_arity_are_rejected() {
        let (d, p) = (parse_domain(D).unwrap(), parse_problem(P).unwrap());
        let bad_pred = FixSet::new(vec![Fix::AddEffect {
            action: "wait".into(),
            literal: "(cold ?a)".into(),
        }]);
        assert!(matches!(apply(&d, &p, &bad_pred), Err(PatchError::Check { .. })));
        let bad_arity = FixSet::new(vec![Fix::AddPrecondition {
            action: "wait".into(),
            literal: "(on ?a ?r)".into(),
        }]);
        assert!(matches!(apply(&d, &p, &bad_arity), Err(PatchError::Check { .. })));
        let bad_action = FixSet::new(vec![Fix::AddEffect {
            action: "teleport".into(),
            literal: "(on ?a)".into(),
        }]);
        assert!(matches!(apply(&d, &p, &bad_action), Err(PatchError::UnknownAction { .. })));
        let bad_type = FixSet::new(vec![Fix::AddInitFact { atom: "(on r)".into() }]);
        assert!(matches!(apply(&d, &p, &bad_type), Err(PatchError::Check { .. })));
        let not_ground = FixSet::new(vec![Fix::AddGoal { literal: "(on ?x)".into() }]);
        assert!(apply(&d, &p, &not_ground).is_err());
        let bad_version = FixSet { version: 99, fixes: vec![] };
        assert!(matches!(apply(&d, &p, &bad_version), Err(PatchError::Version { .. })));
    }

    #[test]
    fn json_round_trip_and_unknown_fields_refused() {
        let fixes = add_switch();
        let text = serde_json::to_string(&fixes).unwrap();
        assert!(text.contains("\"kind\":\"add-action\""));
        let back: FixSet = serde_json::from_str(&text).unwrap();
        assert_eq!(back, fixes);
        let extra =
            r#"{"version":1,"fixes":[{"kind":"add-goal","literal":"(hot m)","colour":"red"}]}"#;
        assert!(serde_json::from_str::<FixSet>(extra).is_err());
    }

    #[test]
    fn soft_goal_extends_the_metric() {
        let (d, p) = (parse_domain(D).unwrap(), parse_problem(P).unwrap());
        let fixes = FixSet::new(vec![Fix::AddSoftGoal {
            name: "keep-near".into(),
            literal: "(near r m)".into(),
            weight: 3,
        }]);
        let (_, p1) = apply(&d, &p, &fixes).unwrap();
        assert_eq!(p1.preferences.len(), 1);
        assert_eq!(p1.metric.as_ref().unwrap().preference_weights.get("keep-near"), Some(&3));
    }
}
