//! A perceived problem: the problem file's objects, goal and the facts no camera can see
//! (static knowledge such as `quarter-turn`), with the perceivable facts replaced by what was
//! perceived (and accepted). Every perceived atom is type-checked against the domain.

use crate::pddl::patch::{self, Fix, FixSet};
use crate::pddl::{Domain, InitItem, Problem};

/// `problem` with every init atom over `replaced` predicates dropped and `facts` added.
/// Errors name the atom that does not type-check.
pub fn perceived_problem(
    domain: &Domain,
    problem: &Problem,
    facts: &[String],
    replaced: &[&str],
) -> Result<Problem, String> {
    let mut base = problem.clone();
    base.init.retain(|item| match item {
        InitItem::Atom(a) => !replaced.iter().any(|p| a.predicate.as_str().eq_ignore_ascii_case(p)),
        InitItem::Assign { .. } => true,
    });
    let fixes = FixSet::new(facts.iter().map(|a| Fix::AddInitFact { atom: a.clone() }).collect());
    let (_, p) = patch::apply(domain, &base, &fixes).map_err(|e| e.to_string())?;
    Ok(p)
}

/// Checks each atom on its own; returns the errors by atom.
pub fn check_atoms(domain: &Domain, problem: &Problem, facts: &[String]) -> Vec<(String, String)> {
    facts
        .iter()
        .filter_map(|a| {
            let fixes = FixSet::new(vec![Fix::AddInitFact { atom: a.clone() }]);
            patch::apply(domain, problem, &fixes).err().map(|e| (a.clone(), e.to_string()))
        })
        .collect()
}

/// The problem's init atoms over `replaced` predicates that the image cannot tell (`knows`
/// false): the prior kept for what is unobserved (an item inside a closed fridge), reported
/// as assumed, never as seen.
pub fn assumed_facts(
    problem: &Problem,
    replaced: &[String],
    knows: impl Fn(&str) -> bool,
) -> Vec<String> {
    let mut out: Vec<String> = problem
        .init
        .iter()
        .filter_map(|item| match item {
            InitItem::Atom(a) => {
                let text = crate::pddl::printer::print_atom(a);
                let pred = a.predicate.as_str();
                (replaced.iter().any(|r| r.eq_ignore_ascii_case(pred)) && !knows(&text))
                    .then_some(text)
            }
            InitItem::Assign { .. } => None,
        })
        .collect();
    out.sort();
    out.dedup();
    out
}
