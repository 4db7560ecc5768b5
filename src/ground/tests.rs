//! Unit tests on tiny hand-written tasks, each checking grounded structure by fact names.

use super::*;
use crate::pddl::{parse_domain, parse_problem};
use crate::task::{FactId, Operator, State};

fn g(domain: &str, problem: &str) -> Task {
    let d = parse_domain(domain).expect("domain parses");
    let p = parse_problem(problem).expect("problem parses");
    ground(&d, &p).expect("grounds").task
}

fn fact(t: &Task, name: &str) -> FactId {
    t.facts
        .iter()
        .position(|f| f == name)
        .unwrap_or_else(|| panic!("no fact {name} in {:?}", t.facts)) as FactId
}

fn op<'a>(t: &'a Task, name: &str) -> &'a Operator {
    t.operators.iter().find(|o| o.name == name).unwrap_or_else(|| panic!("no operator {name}"))
}

fn names(t: &Task, fs: &[FactId]) -> Vec<String> {
    fs.iter().map(|&f| t.facts[f as usize].clone()).collect()
}

/// Applies a sequence of operators by name, checking applicability.
fn run(t: &Task, plan: &[&str]) -> State {
    let mut s = t.initial_state();
    for n in plan {
        let i = t.operators.iter().position(|o| o.name == *n).unwrap_or_else(|| panic!("no {n}"));
        assert!(t.is_applicable(i as u32, &s), "{n} not applicable");
        s = t.apply(i as u32, &s);
    }
    s
}

const SWITCH: &str = "(define (domain sw) (:requirements :strips :negative-preconditions :typing)
  (:types light)
  (:predicates (on ?l - light) (broken ?l - light))
  (:action turn-on :parameters (?l - light) :precondition (and (not (on ?l)) (not (broken ?l)))
     :effect (on ?l))
  (:action turn-off :parameters (?l - light) :precondition (on ?l) :effect (not (on ?l))))";

#[test]
fn negative_preconditions_become_maintained_complements() {
    let t = g(
        SWITCH,
        "(define (problem p) (:domain sw) (:objects a b - light)
        (:init (broken b)) (:goal (on a)))",
    );
    // broken is static: (not (broken a)) is folded away, turn-on b is impossible.
    assert!(t.operators.iter().all(|o| o.name != "(turn-on b)"));
    let on = op(&t, "(turn-on a)");
    let not_on = fact(&t, "(not (on a))");
    assert_eq!(names(&t, &on.pre), vec!["(not (on a))"]);
    assert_eq!(on.add, vec![fact(&t, "(on a)")]);
    assert_eq!(on.del, vec![not_on], "adding p deletes (not p)");
    let off = op(&t, "(turn-off a)");
    assert_eq!(off.add, vec![not_on], "deleting p adds (not p)");
    assert!(t.init.contains(&not_on), "(not (on a)) holds initially");
    assert!(!t.facts.iter().any(|f| f.contains("broken")), "static facts folded away");
    assert!(!t.general_cost);
    assert!(t.operators.iter().all(|o| o.cost == 1));
    let s = run(&t, &["(turn-on a)", "(turn-off a)", "(turn-on a)"]);
    assert!(t.is_goal(&s));
}

#[test]
fn costs_from_static_functions_and_unreachable_goal_facts() {
    let d = "(define (domain roads) (:requirements :typing :action-costs)
      (:types place)
      (:predicates (at ?p - place) (road ?a ?b - place) (visited ?p - place))
      (:functions (total-cost) - number (len ?a ?b - place) - number)
      (:action drive :parameters (?a ?b - place)
        :precondition (and (at ?a) (road ?a ?b))
        :effect (and (not (at ?a)) (at ?b) (visited ?b) (increase (total-cost) (len ?a ?b)))))";
    let p = "(define (problem r) (:domain roads) (:objects x y z w - place)
      (:init (at x) (road x y) (road y z) (= (len x y) 5) (= (len y z) 7) (= (total-cost) 0))
      (:goal (and (visited z) (visited w))) (:metric minimize (total-cost)))";
    let t = g(d, p);
    assert!(t.general_cost);
    assert_eq!(op(&t, "(drive x y)").cost, 5);
    assert_eq!(op(&t, "(drive y z)").cost, 7);
    assert_eq!(t.operators.len(), 2, "only reachable instances: {:?}", t.operators);
    // (visited w) is unreachable but stays in the goal, added by nothing.
    let w = fact(&t, "(visited w)");
    assert!(t.goal.contains(&w));
    assert!(t.operators.iter().all(|o| !o.add.contains(&w)));
}

#[test]
fn quantifiers_conditional_effects_and_add_wins() {
    let d = "(define (domain boxes) (:requirements :adl)
      (:types box)
      (:predicates (open ?b - box) (full ?b - box) (done) (flag))
      (:action open-all :parameters ()
        :precondition (exists (?b - box) (not (open ?b)))
        :effect (and (forall (?b - box) (when (not (open ?b)) (open ?b))) (flag) (not (flag))))
      (:action fill :parameters (?b - box) :precondition (open ?b) :effect (full ?b))
      (:action finish :parameters ()
        :precondition (forall (?b - box) (full ?b)) :effect (done)))";
    let p = "(define (problem b) (:domain boxes) (:objects b1 b2 - box) (:init (open b1))
      (:goal (done)))";
    let t = g(d, p);
    let oa: Vec<&Operator> = t.operators.iter().filter(|o| o.name == "(open-all)").collect();
    assert!(!oa.is_empty());
    for o in &oa {
        // add wins over delete of (flag)
        let flag = fact(&t, "(flag)");
        assert!(o.add.contains(&flag) && !o.del.contains(&flag));
        assert!(!o.cond_effects.is_empty() || o.add.contains(&fact(&t, "(open b2)")));
    }
    let fin = op(&t, "(finish)");
    assert_eq!(names(&t, &fin.pre), vec!["(full b1)", "(full b2)"]);
    let s = run(&t, &["(open-all)", "(fill b1)", "(fill b2)", "(finish)"]);
    assert!(t.is_goal(&s));
}

#[test]
fn complex_goal_compiles_to_internal_goal_operator() {
    let t = g(
        SWITCH,
        "(define (problem p) (:domain sw) (:objects a b - light) (:init)
        (:goal (or (on a) (on b))))",
    );
    let goal_ops: Vec<&Operator> = t.operators.iter().filter(|o| o.internal).collect();
    assert_eq!(goal_ops.len(), 2, "one goal operator per disjunct");
    assert!(goal_ops.iter().all(|o| o.cost == 0));
    assert_eq!(names(&t, &t.goal), vec!["(goal@reached)"]);
    let s = run(&t, &["(turn-on b)"]);
    let gi = t.operators.iter().position(|o| o.internal && o.pre == vec![fact(&t, "(on b)")]);
    let gi = gi.expect("goal operator for (on b)") as u32;
    assert!(t.is_applicable(gi, &s));
    assert!(t.is_goal(&t.apply(gi, &s)));
    assert!(t.plan_names(&[gi]).is_empty(), "internal operators are left out of plans");
}

#[test]
fn conditional_add_with_unconditional_delete_keeps_complement_exact() {
    // (toggle): deletes (lit) unless (keep) holds, in which case it re-adds it.
    let d = "(define (domain c) (:requirements :adl)
      (:predicates (lit) (keep) (seen))
      (:action toggle :parameters () :precondition (and)
        :effect (and (not (lit)) (when (keep) (lit)) (seen)))
      (:action set-keep :parameters () :precondition (not (keep)) :effect (keep))
      (:action light :parameters () :precondition (not (lit)) :effect (lit))
      (:action check :parameters () :precondition (and (seen) (not (lit))) :effect (keep)))";
    let p = "(define (problem c) (:domain c) (:init (lit)) (:goal (and (seen) (lit) (keep))))";
    let t = g(d, p);
    let lit = fact(&t, "(lit)");
    let not_lit = fact(&t, "(not (lit))");
    // With (keep): toggle leaves (lit) true, so (not (lit)) must stay false.
    let s = run(&t, &["(set-keep)", "(toggle)"]);
    assert!(s.get(lit) && !s.get(not_lit), "complement consistent under add-wins");
    // Without (keep): toggle makes (lit) false and (not (lit)) true.
    let s = run(&t, &["(toggle)"]);
    assert!(!s.get(lit) && s.get(not_lit));
}

#[test]
fn equality_and_existential_parameters() {
    let d = "(define (domain e) (:requirements :adl :equality)
      (:types obj)
      (:predicates (p ?x - obj) (q ?x ?y - obj) (r))
      (:action a :parameters (?x ?y - obj)
        :precondition (and (not (= ?x ?y)) (p ?x) (exists (?z - obj) (q ?y ?z)))
        :effect (r)))";
    let p = "(define (problem e) (:domain e) (:objects o1 o2 o3 - obj)
      (:init (p o1) (p o2) (q o2 o3) (q o1 o1)) (:goal (r)))";
    let t = g(d, p);
    let mut n: Vec<&str> = t.operators.iter().map(|o| o.name.as_str()).collect();
    n.sort();
    n.dedup();
    assert_eq!(n, vec!["(a o1 o2)", "(a o2 o1)"]);
}

#[test]
fn negated_existential_is_a_conjunction_of_negations() {
    let d = "(define (domain ne) (:requirements :adl)
      (:types box)
      (:predicates (full ?b - box) (done))
      (:action fill :parameters (?b - box) :precondition (and) :effect (full ?b))
      (:action finish :parameters ()
        :precondition (not (exists (?b - box) (full ?b))) :effect (done)))";
    let p = "(define (problem ne) (:domain ne) (:objects b1 b2 - box) (:init) (:goal (done)))";
    let t = g(d, p);
    let fin: Vec<&Operator> = t.operators.iter().filter(|o| o.name == "(finish)").collect();
    assert_eq!(fin.len(), 1);
    assert_eq!(names(&t, &fin[0].pre), vec!["(not (full b1))", "(not (full b2))"]);
}
