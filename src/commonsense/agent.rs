//! Which facts are the acting agent's own state: its position, its grip, its load. A person does
//! not ask for those to be put back, so the reviewer leaves them alone.
//!
//! The analysis reads the domain's structure, never the words in its names:
//! - **It moves itself.** An action that replaces `(p x a)` with `(p x b)`, keeping `x`, and
//!   whose effects all concern `x`, moves `x` from `a` to `b` (`go`, `drive`, `fly`): `x` is an
//!   agent, and the types of `a` and `b` are *places*. The pattern is the mutex group "exactly
//!   one place per agent" of Fast Downward's invariant synthesis. When no argument stays fixed
//!   (`(at-robby ?to)` for `(at-robby ?from)`), the predicate is the position of an agent the
//!   domain leaves implicit.
//! - **It takes part in nearly every action.** A type that at least [`NEARLY_EVERY`] of the
//!   actions name as a parameter, and that is not a place: the performer (the robot in every
//!   kitchen action, a fixed arm with no location at all). Places are excluded because a domain
//!   where every action names the room it happens in makes the room as common as the robot.
//!
//! A fact is the agent's when an agent is one of its arguments or its predicate is an implicit
//! agent's position. The domain can say who the agent is instead: a `;; cogent: agent NAME`
//! comment (a type or an object; several names allowed), the `agents` entry of `config.toml`'s
//! `[commonsense]` table (see [`super::config`]), or [`super::review::ReviewOptions`]'s `agents`.
//! A declaration that names a type or object of the task replaces the structural analysis; one
//! that names nothing in it leaves the analysis in charge.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use crate::pddl::{ActionSchema, Atom, Domain, Problem, Term, TypeHierarchy, TypeSpec};

/// The share of actions a performer type must take part in.
pub const NEARLY_EVERY: f64 = 0.75;

/// Why an object is treated as an agent.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Why {
    /// Named by a `;; cogent: agent NAME` comment or the reviewer's options.
    Declared { name: String },
    /// `action` moves it: it replaces `(predicate x a)` with `(predicate x b)`.
    MovesItself { action: String, predicate: String },
    /// `actions` of the domain's `total` actions take a `ty`, and `ty` is not a place.
    TakesPart { ty: String, actions: usize, total: usize },
}

impl std::fmt::Display for Why {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Why::Declared { name } => write!(f, "declared the agent (`cogent: agent {name}`)"),
            Why::MovesItself { action, predicate } => {
                write!(f, "it moves itself: `{action}` changes its `{predicate}` place")
            }
            Why::TakesPart { ty, actions, total } => {
                write!(f, "it performs nearly every action: {actions} of {total} take a `{ty}`")
            }
        }
    }
}

/// The agents of a task and the reason for each.
#[derive(Clone, Debug, Default)]
pub struct AgentAnalysis {
    /// Agent objects, each with the first reason found.
    pub agents: BTreeMap<String, Why>,
    /// Predicates that are the position of an agent the domain leaves implicit, with the action
    /// that moves it.
    pub positions: BTreeMap<String, String>,
    /// Types that agents move between (never agents themselves).
    pub places: BTreeSet<String>,
}

fn param_type<'a>(action: &'a ActionSchema, term: &Term) -> Option<&'a TypeSpec> {
    match term {
        Term::Var(v) => action.params.iter().find(|p| p.name == *v).map(|p| &p.ty),
        Term::Const(_) => None,
    }
}

/// A move in `action`: an added and a deleted atom of one predicate that agree on some
/// arguments (the mover) and differ on the others (the places).
struct Move<'a> {
    predicate: String,
    movers: Vec<&'a Term>,
    places: Vec<&'a Term>,
}

fn moves(atoms: &[(bool, Atom)]) -> Vec<Move<'_>> {
    let mut out = Vec::new();
    for (_, a) in atoms.iter().filter(|x| x.0) {
        for (_, d) in atoms.iter().filter(|x| !x.0) {
            if d.predicate != a.predicate || d.args.len() != a.args.len() || a.args.is_empty() {
                continue;
            }
            let (same, differ): (Vec<_>, Vec<_>) =
                a.args.iter().zip(d.args.iter()).partition(|(x, y)| x == y);
            if differ.is_empty() {
                continue;
            }
            out.push(Move {
                predicate: a.predicate.text.clone(),
                movers: same.into_iter().map(|(x, _)| x).collect(),
                places: differ.into_iter().flat_map(|(x, y)| [x, y]).collect(),
            });
        }
    }
    out
}

impl AgentAnalysis {
    /// The agents of `problem` over `domain`: the declared ones when the domain (or `declared`)
    /// names any that the task has, else those its structure shows.
    pub fn of(domain: &Domain, problem: &Problem, declared: &[String]) -> AgentAnalysis {
        let types = TypeHierarchy::new(domain);
        let objects: Vec<_> = problem.objects.iter().chain(domain.constants.iter()).collect();
        let mut out = AgentAnalysis::default();
        let names: Vec<String> =
            domain.agent_hints.iter().chain(declared.iter()).map(|n| n.to_lowercase()).collect();
        if !names.is_empty() {
            for n in &names {
                let spec = TypeSpec(vec![crate::pddl::Name::synthetic(n)]);
                for o in &objects {
                    if o.name.as_str().eq_ignore_ascii_case(n) || types.fits(&o.ty, &spec) {
                        out.agents
                            .entry(o.name.text.clone())
                            .or_insert(Why::Declared { name: n.clone() });
                    }
                }
            }
            // Names that fit nothing in this task (a configured `robot` in a domain of
            // porters) leave the structural analysis in charge.
            if !out.agents.is_empty() {
                return out;
            }
        }
        let actions: Vec<&ActionSchema> = domain.actions.iter().filter(|a| !a.internal).collect();
        // Movers and places.
        let mut movers: Vec<(TypeSpec, Why)> = Vec::new();
        for a in &actions {
            let atoms: Vec<(bool, Atom)> =
                a.effect.literals().iter().map(|l| (l.positive, l.atom.clone())).collect();
            for m in moves(&atoms) {
                // It moves itself only if every effect of the action concerns the mover (a
                // hand-over moves the thing between porters, but the porters do it).
                let own = atoms.iter().all(|(_, x)| m.movers.iter().all(|v| x.args.contains(v)));
                if !own {
                    continue;
                }
                for p in &m.places {
                    if let Some(t) = param_type(a, p) {
                        out.places.extend(t.0.iter().map(|n| n.text.to_lowercase()));
                    }
                }
                if m.movers.is_empty() {
                    out.positions.entry(m.predicate.clone()).or_insert_with(|| a.name.text.clone());
                    continue;
                }
                for v in &m.movers {
                    match param_type(a, v) {
                        Some(t) if !t.0.iter().all(|n| n.as_str() == "object") => movers.push((
                            t.clone(),
                            Why::MovesItself {
                                action: a.name.text.clone(),
                                predicate: m.predicate.clone(),
                            },
                        )),
                        // An untyped mover says nothing about which objects move themselves.
                        _ => {}
                    }
                }
            }
        }
        let is_place = |t: &str| out.places.iter().any(|p| p == t || types.is_subtype(t, p));
        // Performers: types that nearly every action takes, other than places.
        let mut count: BTreeMap<String, usize> = BTreeMap::new();
        for a in &actions {
            let tys: BTreeSet<String> = a
                .params
                .iter()
                .flat_map(|p| p.ty.0.iter().map(|n| n.text.to_lowercase()))
                .collect();
            for t in tys {
                *count.entry(t).or_default() += 1;
            }
        }
        let total = actions.len();
        let mut performers: Vec<(TypeSpec, Why)> = Vec::new();
        for (t, n) in &count {
            if t == "object" || is_place(t) || (*n as f64) < NEARLY_EVERY * total as f64 {
                continue;
            }
            performers.push((
                TypeSpec(vec![crate::pddl::Name::synthetic(t)]),
                Why::TakesPart { ty: t.clone(), actions: *n, total },
            ));
        }
        for (spec, why) in movers.into_iter().chain(performers) {
            for o in &objects {
                if types.fits(&o.ty, &spec) {
                    out.agents.entry(o.name.text.clone()).or_insert_with(|| why.clone());
                }
            }
        }
        out
    }

    /// Is the ground atom `(p a b)` the agent's own state?
    pub fn owns(&self, atom: &str) -> bool {
        let inner = atom.trim_start_matches('(').trim_end_matches(')');
        let mut parts = inner.split_whitespace();
        let pred = parts.next().unwrap_or("");
        self.positions.contains_key(pred) || parts.any(|a| self.agents.contains_key(a))
    }

    /// One sentence for the operator: which of `facts` were treated as the agent's, and why.
    pub fn explain(&self, facts: &[String]) -> Option<String> {
        if facts.is_empty() {
            return None;
        }
        let mut groups: BTreeMap<String, Vec<&str>> = BTreeMap::new();
        for f in facts {
            let inner = f.trim_start_matches("(not ").trim_start_matches('(');
            let inner = inner.trim_end_matches(')');
            let mut parts = inner.split_whitespace();
            let pred = parts.next().unwrap_or("");
            let key = match parts.find(|a| self.agents.contains_key(*a)) {
                Some(a) => format!("{a} ({})", self.agents[a]),
                None => match self.positions.get(pred) {
                    Some(action) => {
                        format!("`{pred}` (the position of the agent `{action}` moves)")
                    }
                    None => continue,
                },
            };
            groups.entry(key).or_default().push(f);
        }
        let mut s = String::from("left alone as the agent's own state: ");
        for (i, (who, fs)) in groups.iter().enumerate() {
            if i > 0 {
                s.push_str("; ");
            }
            let _ = write!(s, "{} of {who}", fs.join(" "));
        }
        Some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn analyse(domain: &str, problem: &str) -> AgentAnalysis {
        let d = crate::pddl::parse_domain(domain).expect("domain parses");
        let p = crate::pddl::parse_problem(problem).expect("problem parses");
        AgentAnalysis::of(&d, &p, &[])
    }

    const ROOMS: &str = "(define (domain rooms) (:requirements :strips :typing)
      (:types bot room thing)
      (:predicates (in ?b - bot ?r - room) (lit ?r - room) (lies ?t - thing ?r - room)
                   (bears ?b - bot ?t - thing))
      (:action go :parameters (?b - bot ?from ?to - room)
        :precondition (in ?b ?from) :effect (and (in ?b ?to) (not (in ?b ?from))))
      (:action light :parameters (?b - bot ?r - room)
        :precondition (in ?b ?r) :effect (lit ?r))
      (:action take :parameters (?b - bot ?t - thing ?r - room)
        :precondition (and (in ?b ?r) (lit ?r) (lies ?t ?r))
        :effect (and (bears ?b ?t) (not (lies ?t ?r)))))";
    const ROOMS_P: &str = "(define (problem p) (:domain rooms)
      (:objects unit7 - bot hall pantry - room jar - thing)
      (:init (in unit7 hall) (lies jar pantry)) (:goal (bears unit7 jar)))";

    #[test]
    fn a_room_every_action_names_is_a_place_not_an_agent() {
        let a = analyse(ROOMS, ROOMS_P);
        assert_eq!(a.agents.keys().collect::<Vec<_>>(), vec!["unit7"]);
        assert!(a.places.contains("room"));
        assert!(a.owns("(in unit7 pantry)") && a.owns("(bears unit7 jar)"));
        assert!(!a.owns("(lit pantry)") && !a.owns("(lies jar pantry)"));
        let why = a.explain(&["(in unit7 pantry)".into()]).expect("explained");
        assert!(why.contains("unit7") && why.contains("`go`"), "{why}");
    }

    #[test]
    fn a_declared_agent_replaces_the_analysis() {
        let d = format!(";; cogent: agent thing\n{ROOMS}");
        let a = analyse(&d, ROOMS_P);
        assert_eq!(a.agents.keys().collect::<Vec<_>>(), vec!["jar"]);
        assert!(matches!(a.agents["jar"], Why::Declared { .. }));
        // The comment survives canonical printing.
        let printed = crate::pddl::print_domain(&crate::pddl::parse_domain(&d).unwrap());
        assert!(printed.starts_with(";; cogent: agent thing\n"), "{printed}");
    }

    #[test]
    fn a_declared_name_the_task_lacks_leaves_the_analysis_in_charge() {
        let d = crate::pddl::parse_domain(ROOMS).expect("domain parses");
        let p = crate::pddl::parse_problem(ROOMS_P).expect("problem parses");
        let a = AgentAnalysis::of(&d, &p, &["porter".to_string()]);
        assert_eq!(a.agents.keys().collect::<Vec<_>>(), vec!["unit7"]);
        assert!(matches!(a.agents["unit7"], Why::MovesItself { .. }));
        let a = AgentAnalysis::of(&d, &p, &["porter".to_string(), "jar".to_string()]);
        assert_eq!(a.agents.keys().collect::<Vec<_>>(), vec!["jar"]);
    }

    #[test]
    fn an_implicit_agent_position_and_a_fixed_performer() {
        let d = "(define (domain g) (:requirements :strips :typing) (:types room ball arm)
          (:predicates (at-robby ?r - room) (at ?b - ball ?r - room) (free ?a - arm)
                       (carry ?b - ball ?a - arm))
          (:action move :parameters (?from ?to - room) :precondition (at-robby ?from)
            :effect (and (at-robby ?to) (not (at-robby ?from))))
          (:action pick :parameters (?b - ball ?r - room ?a - arm)
            :precondition (and (at ?b ?r) (at-robby ?r) (free ?a))
            :effect (and (carry ?b ?a) (not (at ?b ?r)) (not (free ?a))))
          (:action drop :parameters (?b - ball ?r - room ?a - arm)
            :precondition (and (carry ?b ?a) (at-robby ?r))
            :effect (and (at ?b ?r) (free ?a) (not (carry ?b ?a)))))";
        let p = "(define (problem p) (:domain g) (:objects a b - room x - ball left - arm)
          (:init (at-robby a) (at x a) (free left)) (:goal (at x b)))";
        let a = analyse(d, p);
        assert!(a.owns("(at-robby b)"));
        assert!(!a.owns("(at x b)"));
        // Two of three actions take an arm: below "nearly every".
        assert!(!a.agents.contains_key("left"));
    }
}
