//! Execution monitoring on the plan's kernels (triangle tables, Fikes, Hart & Nilsson 1972).
//!
//! The kernel before step `i` (`kernels(..)[i]`) is the set of facts the rest of the plan and
//! the goal still need: every precondition atom of a step `j ≥ i` that no step in `i..j` adds,
//! and every goal atom that no step from `i` on adds. `kernels(..)[n]` (after the last step)
//! is the goal. The executor checks kernel `i` on the perceived state *before* step `i` runs,
//! so a world that differs from `:init` is caught before step 1, and it never checks an add
//! effect for its own sake: the add-only (monotone) cube domain, whose model keeps a picked-up
//! cube "on" its platform, runs to the end when its plan works in the world.
//!
//! A fact of a predicate no action deletes ([`monotone_predicates`]) means "has held" in such a
//! model, and the executor credits it once perceived (the camera saw the cube on platform-a
//! before it was picked up); facts of every other predicate must be perceived when checked.
//!
//! Only positive atoms of conjunctive preconditions and unconditional add effects are used;
//! disjunctions, negations, quantifiers and conditional effects are left out (the check is
//! then weaker, never wrong).

use super::SimError;
use crate::pddl::{Atom, Condition, Domain, Effect, Problem, Term};
use crate::validate::PlanStep;
use std::collections::{BTreeMap, BTreeSet};

/// The positive atoms of a condition's top-level conjunction.
fn condition_atoms(c: &Condition) -> Vec<&Atom> {
    c.literals().into_iter().filter(|l| l.positive && l.top_level).map(|l| l.atom).collect()
}

/// The atoms an effect adds unconditionally.
fn effect_adds(e: &Effect) -> Vec<&Atom> {
    e.literals().into_iter().filter(|l| l.positive && l.top_level).map(|l| l.atom).collect()
}

fn ground(atom: &Atom, binding: &BTreeMap<String, String>) -> String {
    let mut s = format!("({}", atom.predicate.as_str());
    for t in &atom.args {
        s.push(' ');
        match t {
            Term::Var(v) => {
                s.push_str(binding.get(v.as_str()).map(|x| x.as_str()).unwrap_or(v.as_str()))
            }
            Term::Const(c) => s.push_str(c.as_str()),
        }
    }
    s.push(')');
    s
}

/// Ground precondition atoms and add effects of one step.
pub fn step_atoms(
    domain: &Domain,
    step: &PlanStep,
    index: usize,
) -> Result<(Vec<String>, Vec<String>), SimError> {
    let bad =
        |message: String| SimError::Skill { step: index, action: step.action.clone(), message };
    let schema = domain
        .action(&step.action)
        .ok_or_else(|| bad(format!("domain {} has no action {}", domain.name, step.action)))?;
    if schema.params.len() != step.args.len() {
        return Err(bad(format!(
            "takes {} arguments, the plan gives {}",
            schema.params.len(),
            step.args.len()
        )));
    }
    let binding: BTreeMap<String, String> = schema
        .params
        .iter()
        .zip(&step.args)
        .map(|(p, a)| (p.name.as_str().to_string(), a.clone()))
        .collect();
    let pre = condition_atoms(&schema.precondition);
    let add = effect_adds(&schema.effect);
    Ok((
        pre.iter().map(|a| ground(a, &binding)).collect(),
        add.iter().map(|a| ground(a, &binding)).collect(),
    ))
}

/// The domain's predicates that no action deletes (not even conditionally): in the model
/// their facts, once true, stay true, so they mean "has held".
pub fn monotone_predicates(domain: &Domain) -> Vec<String> {
    let deleted: BTreeSet<&str> = domain
        .actions
        .iter()
        .flat_map(|a| a.effect.literals())
        .filter(|l| !l.positive)
        .map(|l| l.atom.predicate.as_str())
        .collect();
    domain
        .predicates
        .iter()
        .map(|p| p.name.as_str().to_string())
        .filter(|p| !deleted.contains(p.as_str()))
        .collect()
}

/// Positive atoms of the problem's (hard) goal conjunction.
pub fn goal_atoms(problem: &Problem) -> Vec<String> {
    let none = BTreeMap::new();
    condition_atoms(&problem.goal).into_iter().map(|a| ground(a, &none)).collect()
}

/// The kernels of `plan`: `n + 1` sorted fact lists; entry `i < n` is checked before step `i`,
/// entry `n` (the goal) after the last step (see the module docs).
pub fn kernels(
    domain: &Domain,
    problem: &Problem,
    plan: &[PlanStep],
) -> Result<Vec<Vec<String>>, SimError> {
    let mut pres = Vec::new();
    let mut adds = Vec::new();
    for (i, s) in plan.iter().enumerate() {
        let (p, a) = step_atoms(domain, s, i)?;
        pres.push(p);
        adds.push(a);
    }
    let goal = goal_atoms(problem);
    let mut out = Vec::with_capacity(plan.len() + 1);
    for i in 0..plan.len() {
        let mut kernel: BTreeSet<String> = BTreeSet::new();
        let mut added_since: BTreeSet<&String> = BTreeSet::new();
        for j in i..plan.len() {
            for p in &pres[j] {
                if !added_since.contains(p) {
                    kernel.insert(p.clone());
                }
            }
            added_since.extend(adds[j].iter());
        }
        for g in &goal {
            if !added_since.contains(g) {
                kernel.insert(g.clone());
            }
        }
        out.push(kernel.into_iter().collect());
    }
    let goal: BTreeSet<String> = goal.into_iter().collect();
    out.push(goal.into_iter().collect());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pddl::{parse_domain, parse_problem};

    const DOMAIN: &str = "(define (domain d) (:requirements :strips :typing) (:types cube platform)
        (:predicates (on ?c - cube ?p - platform) (holding ?c - cube) (done))
        (:action pick :parameters (?c - cube ?p - platform) :precondition (on ?c ?p) :effect (holding ?c))
        (:action put :parameters (?c - cube ?p - platform) :precondition (holding ?c) :effect (on ?c ?p))
        (:action finish :parameters (?c - cube) :precondition (and (on ?c b) (on y a)) :effect (done)))";
    const PROBLEM: &str = "(define (problem p) (:domain d) (:objects x y - cube a b - platform)
        (:init (on x a) (on y a)) (:goal (and (done) (on y a))))";

    #[test]
    fn kernels_check_what_the_rest_of_the_plan_needs() {
        let (Ok(d), Ok(p)) = (parse_domain(DOMAIN), parse_problem(PROBLEM)) else {
            panic!("parse")
        };
        let plan = vec![
            PlanStep::new("pick", ["x", "a"]),
            PlanStep::new("put", ["x", "b"]),
            PlanStep::new("finish", ["x"]),
        ];
        let k = match kernels(&d, &p, &plan) {
            Ok(k) => k,
            Err(err) => panic!("{err}"),
        };
        assert_eq!(k.len(), 4);
        // Before pick: its own precondition and (on y a), which finish and the goal need;
        // (holding x) and (on x b) are added by the plan itself, so they are never checked
        // before the step that adds them has run.
        assert_eq!(k[0], vec!["(on x a)".to_string(), "(on y a)".to_string()]);
        // (on x a) is no longer needed once pick has run: the add-only model keeps it, the
        // world does not, and the monitor does not care.
        assert_eq!(k[1], vec!["(holding x)".to_string(), "(on y a)".to_string()]);
        assert_eq!(k[2], vec!["(on x b)".to_string(), "(on y a)".to_string()]);
        assert_eq!(k[3], vec!["(done)".to_string(), "(on y a)".to_string()]);
        assert_eq!(goal_atoms(&p), vec!["(done)".to_string(), "(on y a)".to_string()]);
    }

    #[test]
    fn predicates_no_action_deletes_are_monotone() {
        let Ok(d) = parse_domain(DOMAIN) else { panic!("parse") };
        assert_eq!(monotone_predicates(&d), vec!["on", "holding", "done"]);
        let with_delete =
            DOMAIN.replace(":effect (holding ?c))", ":effect (and (holding ?c) (not (on ?c ?p))))");
        let Ok(d) = parse_domain(&with_delete) else { panic!("parse") };
        assert_eq!(monotone_predicates(&d), vec!["holding", "done"]);
    }

    #[test]
    fn unknown_actions_and_wrong_arity_are_errors() {
        let (Ok(d), Ok(p)) = (parse_domain(DOMAIN), parse_problem(PROBLEM)) else {
            panic!("parse")
        };
        assert!(matches!(
            kernels(&d, &p, &[PlanStep::new("fly", ["x"])]),
            Err(SimError::Skill { step: 0, .. })
        ));
        assert!(matches!(
            kernels(&d, &p, &[PlanStep::new("pick", ["x"])]),
            Err(SimError::Skill { step: 0, .. })
        ));
    }
}
