//! Problem signatures and domain fingerprints (the cache keys).
//!
//! The signature is the seed's: SHA-256 of the canonical, normalised initial state and goal
//! (atoms sorted, lower-cased, whitespace normalised). The fingerprint is SHA-256 of the canonical
//! print of the domain; it is stored beside every cache entry, so editing the domain invalidates
//! what depended on it.

use sha2::{Digest, Sha256};

use crate::pddl::printer::{print_atom, print_condition, print_domain};
use crate::pddl::{Domain, InitItem, Problem};

fn sha(text: &str) -> String {
    hex::encode(Sha256::digest(text.as_bytes()))
}

/// The canonical text the signature hashes: one init item per line (sorted), then the goal,
/// then soft goals and the metric.
pub fn canonical_state_and_goal(problem: &Problem) -> String {
    let mut init: Vec<String> = problem
        .init
        .iter()
        .map(|i| match i {
            InitItem::Atom(a) => print_atom(a),
            InitItem::Assign { function, value, .. } => {
                let mut s = format!("(= ({}", function.name);
                for t in &function.args {
                    s.push(' ');
                    s.push_str(t.name().as_str());
                }
                s.push_str(&format!(") {value})"));
                s
            }
        })
        .map(|s| normalise_ws(&s))
        .collect();
    init.sort();
    init.dedup();
    let mut goal = conjuncts_sorted(&problem.goal);
    goal.dedup();
    let mut out = String::from("init\n");
    for i in init {
        out.push_str(&i);
        out.push('\n');
    }
    out.push_str("goal\n");
    for g in goal {
        out.push_str(&g);
        out.push('\n');
    }
    let mut prefs: Vec<String> = problem
        .preferences
        .iter()
        .map(|p| {
            let w = problem
                .metric
                .as_ref()
                .and_then(|m| m.preference_weights.get(p.name.as_str()))
                .copied()
                .unwrap_or(0);
            normalise_ws(&format!("{} {} {w}", p.name, print_condition(&p.condition)))
        })
        .collect();
    prefs.sort();
    if !prefs.is_empty() {
        out.push_str("preferences\n");
        for p in prefs {
            out.push_str(&p);
            out.push('\n');
        }
    }
    out
}

fn conjuncts_sorted(c: &crate::pddl::Condition) -> Vec<String> {
    let mut v: Vec<String> = match c {
        crate::pddl::Condition::And(items) => {
            items.iter().map(|x| normalise_ws(&print_condition(x))).collect()
        }
        other => vec![normalise_ws(&print_condition(other))],
    };
    v.sort();
    v
}

fn normalise_ws(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ").to_lowercase()
}

/// SHA-256 (hex) of the canonical initial state and goal.
pub fn problem_signature(problem: &Problem) -> String {
    sha(&canonical_state_and_goal(problem))
}

/// SHA-256 (hex) of the canonical domain print.
pub fn domain_fingerprint(domain: &Domain) -> String {
    sha(&print_domain(domain))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pddl::parse_problem;

    const P1: &str = "(define (problem p) (:domain d) (:objects a b) (:init (on a b) (clear a)) (:goal (and (on b a) (clear b))))";
    // Same state and goal: other order, case, whitespace, and problem name.
    const P2: &str = "(define (problem other) (:domain d) (:objects b a)\n (:init (CLEAR a)\n\t(on a   b)) (:goal (and (clear b) (on b a))))";
    const P3: &str = "(define (problem p) (:domain d) (:objects a b) (:init (on a b) (clear a)) (:goal (and (on b a))))";

    #[test]
    fn signature_ignores_order_case_and_whitespace() {
        let (p1, p2) = (parse_problem(P1).unwrap(), parse_problem(P2).unwrap());
        assert_eq!(problem_signature(&p1), problem_signature(&p2));
    }

    #[test]
    fn signature_sees_a_different_goal() {
        let (p1, p3) = (parse_problem(P1).unwrap(), parse_problem(P3).unwrap());
        assert_ne!(problem_signature(&p1), problem_signature(&p3));
        assert_eq!(problem_signature(&p1).len(), 64);
    }
}
