//! What the plan expects after each step, for execution monitoring, computed from the PDDL
//! domain the way triangle tables do (Fikes, Hart & Nilsson 1972):
//!
//! after step `i`, expect (a) the add effects of step `i`, and (b) the *kernel*: every
//! precondition atom of a later step `j` (and every goal atom) that no step between `i` and
//! `j` adds — it must already be true now, or the rest of the plan cannot work.
//!
//! This stays right for the add-only (monotone) cube domain, whose progressed states carry
//! stale facts (a picked-up cube is still "on" its platform): only facts the rest of the plan
//! relies on are checked. Only positive atoms of conjunctive preconditions and unconditional
//! add effects are used; disjunctions, negations, quantifiers and conditional effects are
//! left out (the check is then weaker, never wrong).

use super::plan_file::Step;
use super::SimError;
use crate::pddl::{Atom, Condition, Domain, Effect, Problem, Term};
use std::collections::{BTreeMap, BTreeSet};

fn collect_condition(c: &Condition, out: &mut Vec<Atom>) {
    match c {
        Condition::And(parts) => parts.iter().for_each(|p| collect_condition(p, out)),
        Condition::Atom(a) => out.push(a.clone()),
        _ => {}
    }
}

fn collect_adds(e: &Effect, out: &mut Vec<Atom>) {
    match e {
        Effect::And(parts) => parts.iter().for_each(|p| collect_adds(p, out)),
        Effect::Add(a) => out.push(a.clone()),
        _ => {}
    }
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
fn step_atoms(
    domain: &Domain,
    step: &Step,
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
    let mut pre = Vec::new();
    collect_condition(&schema.precondition, &mut pre);
    let mut add = Vec::new();
    collect_adds(&schema.effect, &mut add);
    Ok((
        pre.iter().map(|a| ground(a, &binding)).collect(),
        add.iter().map(|a| ground(a, &binding)).collect(),
    ))
}

/// Positive atoms of the problem's (hard) goal conjunction.
pub fn goal_atoms(problem: &Problem) -> Vec<String> {
    let mut atoms = Vec::new();
    collect_condition(&problem.goal, &mut atoms);
    let none = BTreeMap::new();
    atoms.iter().map(|a| ground(a, &none)).collect()
}

/// The facts expected after each step of `plan` (see the module docs).
pub fn expectations(
    domain: &Domain,
    problem: &Problem,
    plan: &[Step],
) -> Result<Vec<Vec<String>>, SimError> {
    let mut pres = Vec::new();
    let mut adds = Vec::new();
    for (i, s) in plan.iter().enumerate() {
        let (p, a) = step_atoms(domain, s, i)?;
        pres.push(p);
        adds.push(a);
    }
    let goal = goal_atoms(problem);
    let mut out = Vec::new();
    for i in 0..plan.len() {
        let mut expected: BTreeSet<String> = adds[i].iter().cloned().collect();
        let mut added_since: BTreeSet<&String> = BTreeSet::new();
        for j in i + 1..plan.len() {
            for p in &pres[j] {
                if !added_since.contains(p) {
                    expected.insert(p.clone());
                }
            }
            added_since.extend(adds[j].iter());
        }
        for g in &goal {
            if !added_since.contains(g) {
                expected.insert(g.clone());
            }
        }
        out.push(expected.into_iter().collect());
    }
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
            Step::new("pick", &["x", "a"]),
            Step::new("put", &["x", "b"]),
            Step::new("finish", &["x"]),
        ];
        let e = match expectations(&d, &p, &plan) {
            Ok(e) => e,
            Err(err) => panic!("{err}"),
        };
        // After pick: its effect, put's precondition, finish's (on y a) and the goal's (on y a);
        // (on x b) is added by put, so it is not expected yet.
        assert_eq!(e[0], vec!["(holding x)".to_string(), "(on y a)".to_string()]);
        assert_eq!(e[1], vec!["(on x b)".to_string(), "(on y a)".to_string()]);
        assert_eq!(e[2], vec!["(done)".to_string(), "(on y a)".to_string()]);
        assert_eq!(goal_atoms(&p), vec!["(done)".to_string(), "(on y a)".to_string()]);
    }

    #[test]
    fn unknown_actions_and_wrong_arity_are_errors() {
        let (Ok(d), Ok(p)) = (parse_domain(DOMAIN), parse_problem(PROBLEM)) else {
            panic!("parse")
        };
        assert!(matches!(
            expectations(&d, &p, &[Step::new("fly", &["x"])]),
            Err(SimError::Skill { step: 0, .. })
        ));
        assert!(matches!(
            expectations(&d, &p, &[Step::new("pick", &["x"])]),
            Err(SimError::Skill { step: 0, .. })
        ));
    }
}
