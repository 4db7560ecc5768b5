//! Compiling PDDL3 soft goals away (Keyder & Geffner 2009), so search sees a classical
//! problem with action costs whose optimal `total-cost` equals the PDDL3 metric.
//!
//! For each preference `p` (condition φ, metric weight `w`):
//! - a fresh goal fact `(soft-done-p)`;
//! - an internal action `collect-p`: precondition `(end-mode) ∧ ¬(soft-done-p) ∧ φ`, cost 0;
//! - an internal action `forgo-p`: precondition `(end-mode) ∧ ¬(soft-done-p)`, cost `w`.
//!
//! Plus one internal action `end` (cost 0) that deletes `(normal-mode)` and adds
//! `(end-mode)`. Every original action requires `(normal-mode)`, which holds initially, so the
//! soft goals are settled once, in the final state of the original plan. Original costs are
//! multiplied by the metric's `(total-cost)` weight (integer initial values of cost functions
//! too), so `total-cost` of the compiled plan = `cost_weight·cost + Σ w·violated(p)`, and the
//! compiled metric keeps the original constant. A domain without action costs gets unit step
//! costs (`(increase (total-cost) max(cost_weight, 1))`): its metric cannot name `total-cost`,
//! so the search trades plan length, one per step, against the soft goals' weights.

use super::ast::*;
use super::check::TOTAL_COST;
use super::parser::expand_requirements;
use std::collections::HashSet;

/// The names the compilation introduced, for plan post-processing and explanations.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SoftGoalNames {
    pub normal_mode: String,
    pub end_mode: String,
    pub end_action: String,
    /// Per preference, in order: (preference name, goal fact, collect action, forgo action).
    pub preferences: Vec<(String, String, String, String)>,
}

/// Compiles the problem's preferences away. Without preferences, returns clones unchanged.
/// Assumes the pair passed `check_problem`.
pub fn compile_soft_goals(domain: &Domain, problem: &Problem) -> (Domain, Problem) {
    let (d, p, _) = compile_soft_goals_with_names(domain, problem);
    (d, p)
}

/// Like [`compile_soft_goals`], also returning the names it introduced.
pub fn compile_soft_goals_with_names(
    domain: &Domain,
    problem: &Problem,
) -> (Domain, Problem, SoftGoalNames) {
    if problem.preferences.is_empty() {
        return (domain.clone(), problem.clone(), SoftGoalNames::default());
    }
    let mut d = domain.clone();
    let mut p = problem.clone();
    let (cost_weight, constant) = match &problem.metric {
        Some(m) => (m.cost_weight, m.constant),
        None => (1, 0),
    };
    let mut predicates: HashSet<String> =
        d.predicates.iter().map(|x| x.name.text.clone()).collect();
    let mut actions: HashSet<String> = d.actions.iter().map(|x| x.name.text.clone()).collect();
    let mut names = SoftGoalNames {
        normal_mode: fresh("normal-mode", &mut predicates),
        end_mode: fresh("end-mode", &mut predicates),
        end_action: fresh("end", &mut actions),
        preferences: Vec::new(),
    };
    gate_original_actions(&mut d, &mut p, &names.normal_mode, cost_weight);
    d.predicates.push(decl(&names.normal_mode));
    d.predicates.push(decl(&names.end_mode));
    d.actions.push(internal(
        names.end_action.clone(),
        Condition::And(vec![Condition::Atom(atom(&names.normal_mode))]),
        Effect::And(vec![
            Effect::Delete(atom(&names.normal_mode)),
            Effect::Add(atom(&names.end_mode)),
            cost(0),
        ]),
    ));
    let new_goals = add_preference_actions(&mut d, problem, &mut names, predicates, actions);

    let mut reqs = d.requirements.clone();
    reqs.extend([Requirement::ActionCosts, Requirement::NegativePreconditions]);
    reqs.retain(|r| *r != Requirement::Preferences);
    d.requirements = expand_requirements(reqs);
    p.requirements.retain(|r| *r != Requirement::Preferences);

    p.init.push(InitItem::Atom(atom(&names.normal_mode)));
    p.goal = match std::mem::replace(&mut p.goal, Condition::truth()) {
        Condition::And(mut cs) => {
            cs.extend(new_goals);
            Condition::And(cs)
        }
        other => {
            let mut cs = vec![other];
            cs.extend(new_goals);
            Condition::And(cs)
        }
    };
    p.preferences.clear();
    p.metric = Some(Metric {
        minimize: true,
        cost_weight: 1,
        preference_weights: Default::default(),
        constant,
        span: Span::SYNTHETIC,
    });
    (d, p, names)
}

/// A nullary atom.
fn atom(name: &str) -> Atom {
    Atom { predicate: Name::synthetic(name), args: Vec::new(), span: Span::SYNTHETIC }
}

/// `(increase (total-cost) n)`.
fn cost(n: i64) -> Effect {
    Effect::IncreaseCost {
        function: total_cost(),
        amount: NumericExpr::Number(n),
        span: Span::SYNTHETIC,
    }
}

fn total_cost() -> FunctionTerm {
    FunctionTerm { name: Name::synthetic(TOTAL_COST), args: Vec::new(), span: Span::SYNTHETIC }
}

/// A nullary predicate declaration.
fn decl(name: &str) -> PredicateDecl {
    PredicateDecl { name: Name::synthetic(name), params: Vec::new(), span: Span::SYNTHETIC }
}

/// A parameterless internal action.
fn internal(name: String, precondition: Condition, effect: Effect) -> ActionSchema {
    ActionSchema {
        name: Name::synthetic(name),
        params: Vec::new(),
        precondition,
        effect,
        internal: true,
        span: Span::SYNTHETIC,
    }
}

/// The original actions get costs scaled by the metric's `total-cost` weight (unit costs
/// when the domain has none, declaring `total-cost`) and run only in normal mode.
fn gate_original_actions(d: &mut Domain, p: &mut Problem, normal_mode: &str, cost_weight: i64) {
    let had_costs = d.functions.iter().any(|f| f.name.as_str() == TOTAL_COST);
    for a in &mut d.actions {
        if had_costs {
            scale_costs(&mut a.effect, cost_weight);
        } else {
            // A unit-cost domain's metric cannot name `(total-cost)`, so its weight is 0; the
            // search still trades plan length against the soft goals' weights, one per step.
            add_to_effect(&mut a.effect, cost(cost_weight.max(1)));
        }
        let pre = std::mem::replace(&mut a.precondition, Condition::truth());
        a.precondition = match pre {
            Condition::And(mut cs) => {
                cs.insert(0, Condition::Atom(atom(normal_mode)));
                Condition::And(cs)
            }
            other => Condition::And(vec![Condition::Atom(atom(normal_mode)), other]),
        };
    }
    if had_costs {
        for item in &mut p.init {
            if let InitItem::Assign { value, .. } = item {
                *value = value.saturating_mul(cost_weight);
            }
        }
    } else {
        d.functions.push(FunctionDecl {
            name: Name::synthetic(TOTAL_COST),
            params: Vec::new(),
            span: Span::SYNTHETIC,
        });
        p.init.push(InitItem::Assign { function: total_cost(), value: 0, span: Span::SYNTHETIC });
    }
}

/// Per preference: its goal fact and its `collect` and `forgo` actions. Returns the new goals.
fn add_preference_actions(
    d: &mut Domain,
    problem: &Problem,
    names: &mut SoftGoalNames,
    mut predicates: HashSet<String>,
    mut actions: HashSet<String>,
) -> Vec<Condition> {
    let weight_of = |name: &str| {
        problem.metric.as_ref().and_then(|m| m.preference_weights.get(name).copied()).unwrap_or(0)
    };
    let mut new_goals = Vec::new();
    for pref in &problem.preferences {
        let base = sanitize(pref.name.as_str());
        let done = fresh(&format!("soft-done-{base}"), &mut predicates);
        let collect = fresh(&format!("collect-{base}"), &mut actions);
        let forgo = fresh(&format!("forgo-{base}"), &mut actions);
        d.predicates.push(decl(&done));
        let gate = || {
            vec![
                Condition::Atom(atom(&names.end_mode)),
                Condition::Not(Box::new(Condition::Atom(atom(&done)))),
            ]
        };
        let mut collect_pre = gate();
        collect_pre.push(pref.condition.clone());
        d.actions.push(internal(
            collect.clone(),
            Condition::And(collect_pre),
            Effect::And(vec![Effect::Add(atom(&done)), cost(0)]),
        ));
        d.actions.push(internal(
            forgo.clone(),
            Condition::And(gate()),
            Effect::And(vec![Effect::Add(atom(&done)), cost(weight_of(pref.name.as_str()))]),
        ));
        new_goals.push(Condition::Atom(atom(&done)));
        names.preferences.push((pref.name.text.clone(), done, collect, forgo));
    }
    new_goals
}

/// `base`, or `base-2`, `base-3`, ... : the first not in `taken` (which it is then added to).
fn fresh(base: &str, taken: &mut HashSet<String>) -> String {
    let mut name = base.to_string();
    let mut n = 2;
    while taken.contains(&name) {
        name = format!("{base}-{n}");
        n += 1;
    }
    taken.insert(name.clone());
    name
}

/// Keeps preference names usable inside identifiers.
fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '-' })
        .collect()
}

fn scale_costs(e: &mut Effect, k: i64) {
    match e {
        Effect::And(es) => es.iter_mut().for_each(|e| scale_costs(e, k)),
        Effect::Forall { body, .. } | Effect::When { body, .. } => scale_costs(body, k),
        Effect::IncreaseCost { amount: NumericExpr::Number(n), .. } => *n = n.saturating_mul(k),
        // Function-valued amounts are scaled through their initial values.
        Effect::IncreaseCost { .. } | Effect::Add(_) | Effect::Delete(_) => {}
    }
}

fn add_to_effect(e: &mut Effect, extra: Effect) {
    match e {
        Effect::And(es) => es.push(extra),
        other => {
            let old = std::mem::replace(other, Effect::And(Vec::new()));
            *other = Effect::And(vec![old, extra]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pddl::{
        check_domain, check_problem, parse_domain, parse_problem, print_domain, print_problem,
    };

    const DOMAIN: &str = "(define (domain d) (:requirements :strips :action-costs)
        (:predicates (a) (b)) (:functions (total-cost))
        (:action mk-a :parameters () :precondition (and) :effect (and (a) (increase (total-cost) 2)))
        (:action mk-b :parameters () :precondition (a) :effect (b)))";
    const PROBLEM: &str = "(define (problem p) (:domain d) (:init (= (total-cost) 0))
        (:goal (and (a) (preference pb (b)) (preference pa (a))))
        (:metric minimize (+ (* 3 (total-cost)) (* 7 (is-violated pb)) (is-violated pa) 4)))";

    #[test]
    fn compiles_preferences_into_collect_and_forgo_actions() {
        let d = parse_domain(DOMAIN).unwrap();
        let p = parse_problem(PROBLEM).unwrap();
        let (cd, cp, names) = compile_soft_goals_with_names(&d, &p);
        // The compiled pair is well-formed PDDL that parses back and checks clean.
        let cd2 = parse_domain(&print_domain(&cd)).unwrap();
        let cp2 = parse_problem(&print_problem(&cp)).unwrap();
        check_domain(&cd2).unwrap();
        check_problem(&cd2, &cp2).unwrap();
        assert!(cp.preferences.is_empty());
        assert_eq!(cp.metric.as_ref().map(|m| (m.cost_weight, m.constant)), Some((1, 4)));
        assert!(cd.has_requirement(Requirement::ActionCosts));
        assert_eq!(names.preferences.len(), 2);
        let (_, done, collect, forgo) = &names.preferences[0];
        assert_eq!(
            (done.as_str(), collect.as_str(), forgo.as_str()),
            ("soft-done-pb", "collect-pb", "forgo-pb")
        );
        let cost_of = |name: &str| -> Vec<i64> {
            let mut out = Vec::new();
            let Effect::And(es) = &cd.action(name).unwrap().effect else { panic!() };
            for e in es {
                if let Effect::IncreaseCost { amount: NumericExpr::Number(n), .. } = e {
                    out.push(*n);
                }
            }
            out
        };
        assert_eq!(cost_of("forgo-pb"), vec![7]);
        assert_eq!(cost_of("forgo-pa"), vec![1]);
        assert_eq!(cost_of("collect-pb"), vec![0]);
        assert_eq!(cost_of("mk-a"), vec![6], "original costs are scaled by the cost weight");
        assert!(cd.action("collect-pb").unwrap().internal && !cd.action("mk-a").unwrap().internal);
        let pre = print_condition(&cd.action("mk-b").unwrap().precondition);
        assert_eq!(pre, "(and (normal-mode) (a))");
        let goal = print_condition(&cp.goal);
        assert_eq!(goal, "(and (a) (soft-done-pb) (soft-done-pa))");
    }

    #[test]
    fn no_preferences_means_unchanged_and_unit_costs_without_action_costs() {
        let d = parse_domain(DOMAIN).unwrap();
        let p = parse_problem("(define (problem p) (:domain d) (:init) (:goal (a)))").unwrap();
        let (cd, cp) = compile_soft_goals(&d, &p);
        assert_eq!((cd, cp), (d, p));

        let d = parse_domain("(define (domain d) (:predicates (a) (normal-mode)) (:action mk :parameters () :effect (a)))").unwrap();
        let p =
            parse_problem("(define (problem p) (:domain d) (:init) (:goal (preference x (a))))")
                .unwrap();
        let (cd, cp, names) = compile_soft_goals_with_names(&d, &p);
        assert_eq!(names.normal_mode, "normal-mode-2", "fresh names avoid existing predicates");
        assert_eq!(
            print_effect(&cd.action("mk").unwrap().effect),
            "(and (a) (increase (total-cost) 1))"
        );
        check_domain(&cd).unwrap();
        check_problem(&cd, &cp).unwrap();
    }

    use crate::pddl::printer::{print_condition, print_effect};
}
