//! The offline gap analysis: the smallest domain or problem repair that makes an unsolvable task
//! solvable, verified by re-solving.
//!
//! It starts from the unsolvability explanation (which predicates nothing can make true, which
//! preconditions block which actions, which goals are unreachable) and proposes, for each
//! predicate on the blocked chain, candidate repairs of three kinds:
//! - a new action that achieves the predicate, with preconditions drawn from the actions that
//!   need it (the microwave's missing `start-microwave`);
//! - an added effect on an existing action whose name or parameters fit (a deleted effect);
//! - added initial facts, minimised against the plan they enable (a deleted initial fact).
//!
//! Every candidate is applied, type-checked and re-solved; only candidates whose patched task has
//! a validated plan are returned, best first.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use super::agent::{AgentAnalysis, Why};
use crate::ground::explain::Explanation;
use crate::pddl::patch::{self, Fix, FixSet, ParamSpec};
use crate::pddl::{
    Condition, Domain, Effect, PredicateDecl, Problem, Term, TypeHierarchy, TypedName,
};
use crate::planner::{self, PlanOptions, PlanReport, Status};
use crate::search::{CancelToken, SearchConfig};
use crate::validate::{self, Plan};

/// A verified repair.
#[derive(Clone, Debug)]
pub struct Repair {
    pub fixes: FixSet,
    pub rationale: String,
    /// Names of actions the repair adds.
    pub missing_actions: Vec<String>,
    /// The validated plan on the patched task.
    pub plan: Plan,
    pub cost: Option<i64>,
}

/// Options of the repairer.
#[derive(Clone, Debug)]
pub struct RepairOptions {
    /// Time for each re-solve of a candidate.
    pub check_time: Duration,
    /// Overall budget.
    pub budget: Duration,
    /// Return at most this many verified repairs.
    pub max_repairs: usize,
    /// At most this many ground atoms are tried as initial facts per predicate.
    pub max_init_atoms: usize,
    /// How candidates are ranked before verification.
    pub scoring: Scoring,
    /// Types or objects that are the acting agent, replacing the structural analysis (see
    /// [`super::agent`]): initial facts that hand an agent a grip or a load rank last.
    pub agents: Vec<String>,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions {
            check_time: Duration::from_secs(2),
            budget: Duration::from_secs(20),
            max_repairs: 3,
            max_init_atoms: 400,
            scoring: Scoring::default(),
            agents: Vec::new(),
        }
    }
}

/// How the repairer ranks candidate fixes before verifying them, cheapest first: a person mends
/// the blocked chain where the diagnosis points, with the kind of fix the diagnosis suggests,
/// and prefers a fix that fits the domain's own structure (a sibling's mirror, an action whose
/// name fits) to one that merely type-checks. The weights are additive penalties; only their
/// order matters, and each band is wide enough that the one below never overtakes it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scoring {
    /// Per place of the predicate on the blocked chain (root causes first): mend the first
    /// link before a later one.
    pub per_target: u32,
    /// A fix that makes a goal predicate true directly explains nothing when other links of the
    /// chain are broken: it comes after all of them.
    pub conjures_goal: u32,
    /// Kind bands by diagnosis. A static predicate some object lacks: initial facts first.
    pub static_init: u32,
    pub static_effect: u32,
    pub static_action: u32,
    /// A fluent the domain can make true, but not from this start: initial facts first.
    pub reachable_init: u32,
    pub reachable_effect: u32,
    pub reachable_action: u32,
    /// Nothing makes the predicate true: a lost effect first, then a lost action, facts last.
    pub unachieved_effect: u32,
    pub unachieved_action: u32,
    pub unachieved_init: u32,
    /// Initial facts that fill a hole in a uniform pattern (every other hoist is `available`;
    /// this one is not) come before every other fix, this much apart per link.
    pub hole_per_target: u32,
    /// Initial facts that complete the pattern of their kind come first in their band; those
    /// no pattern judges this much later.
    pub init_unjudged: u32,
    /// Initial facts against the pattern (a robot in a second place, a crate made a truck)
    /// come after every new action and effect of their link.
    pub init_breaks_pattern: u32,
    /// Owner of a lost effect: an action that adds nothing at all (an action that only deletes
    /// has lost its add effect) ranks with the holes in uniform patterns, before every other
    /// fix, this far after them...
    pub owner_adds_nothing: u32,
    /// ...the others within the effect band: an action whose name shares a word with the predicate (the effect its name implies)...
    pub owner_name_fits: u32,
    /// ...an action that undoes one that needs the predicate and uses it up (drop undoes pick,
    /// which takes the ball out of the room)...
    pub owner_undoes_transfer: u32,
    /// ...an action that undoes one that deletes the predicate (a weaker hint: close-door undoes
    /// open-door, which stops the microwave)...
    pub owner_undoes_deleter: u32,
    /// ...any action whose parameters can carry the predicate's arguments.
    pub owner_params_fit: u32,
    /// A new action that mirrors a sibling with no inverse (`close-x` for an existing `open-x`:
    /// its parameters, its preconditions turned over, its effects undone) comes before new
    /// actions built from a consumer's preconditions, and before weak effect owners.
    pub mirrored_sibling: u32,
}

impl Default for Scoring {
    fn default() -> Self {
        Scoring {
            per_target: 1000,
            conjures_goal: 5000,
            static_init: 2,
            static_effect: 300,
            static_action: 500,
            reachable_init: 5,
            reachable_effect: 300,
            reachable_action: 500,
            unachieved_effect: 0,
            unachieved_action: 100,
            unachieved_init: 600,
            hole_per_target: 1,
            init_unjudged: 1,
            init_breaks_pattern: 700,
            owner_adds_nothing: 0,
            owner_name_fits: 30,
            owner_undoes_transfer: 40,
            owner_undoes_deleter: 150,
            owner_params_fit: 200,
            mirrored_sibling: 20,
        }
    }
}

/// A candidate before verification, with its rank (lower is better).
struct Candidate {
    rank: u32,
    fixes: Vec<Fix>,
    rationale: String,
    missing_actions: Vec<String>,
}

fn tokens(s: &str) -> BTreeSet<String> {
    s.split(|c: char| !c.is_alphanumeric()).filter(|t| t.len() > 1).map(str::to_lowercase).collect()
}

/// Does any action add `pred` (anywhere in its effect)?
fn adders<'a>(domain: &'a Domain, pred: &str) -> Vec<&'a str> {
    domain
        .actions
        .iter()
        .filter(|a| {
            a.effect.literals().iter().any(|l| l.positive && l.atom.predicate.as_str() == pred)
        })
        .map(|a| a.name.as_str())
        .collect()
}

/// Top-level precondition literals: (positive, atom) pairs; other conditions are skipped.
fn pre_literals(c: &Condition) -> Vec<(bool, crate::pddl::Atom)> {
    c.literals().into_iter().filter(|l| l.top_level).map(|l| (l.positive, l.atom.clone())).collect()
}

fn literal_text(positive: bool, a: &crate::pddl::Atom) -> String {
    let mut s = format!("({}", a.predicate);
    for t in &a.args {
        s.push(' ');
        s.push_str(t.name().as_str());
    }
    s.push(')');
    if positive {
        s
    } else {
        format!("(not {s})")
    }
}

/// A readable name for an action that makes `pred` true.
pub fn action_name_for(pred: &str, domain: &Domain) -> String {
    let base = if let Some(x) = pred.strip_suffix("-on") {
        format!("turn-on-{x}")
    } else if let Some(x) = pred.strip_suffix("-off") {
        format!("turn-off-{x}")
    } else if let Some(x) = pred.strip_suffix("-open") {
        format!("open-{x}")
    } else if let Some(x) = pred.strip_suffix("-closed") {
        format!("close-{x}")
    } else {
        format!("achieve-{pred}")
    };
    let mut name = base.clone();
    let mut n = 2;
    while domain.action(&name).is_some() {
        name = format!("{base}-{n}");
        n += 1;
    }
    name
}

fn type_of(params: &[TypedName], var: &str) -> String {
    params
        .iter()
        .find(|p| p.name.as_str() == var)
        .and_then(|p| p.ty.0.first())
        .map(|t| t.text.clone())
        .unwrap_or_else(|| "object".to_string())
}

/// Words that name an action's undoing, both ways; used only to name a mirrored action.
const UNDO_WORDS: &[(&str, &str)] = &[
    ("open", "close"),
    ("on", "off"),
    ("pick-up", "put-down"),
    ("take-out", "put-in"),
    ("take", "put"),
    ("pick", "drop"),
    ("lift", "drop"),
    ("load", "unload"),
    ("lock", "unlock"),
    ("start", "stop"),
    ("arm", "disarm"),
    ("raise", "lower"),
    ("mount", "dismount"),
    ("board", "depart"),
    ("push", "pull"),
];

/// A name for the action that undoes `sibling`: its verb's opposite, else `undo-SIBLING`.
fn mirror_name(sibling: &str, domain: &Domain) -> String {
    let mut base = format!("undo-{sibling}");
    'found: for (a, b) in UNDO_WORDS {
        for (from, to) in [(a, b), (b, a)] {
            let parts: Vec<&str> = sibling.split('-').collect();
            let words: Vec<&str> = from.split('-').collect();
            if let Some(i) = (0..parts.len()).find(|&i| parts[i..].starts_with(&words)) {
                let mut out: Vec<&str> = parts[..i].to_vec();
                out.extend(to.split('-'));
                out.extend(&parts[i + words.len()..]);
                base = out.join("-");
                break 'found;
            }
        }
    }
    let mut name = base.clone();
    let mut n = 2;
    while domain.action(&name).is_some() {
        name = format!("{base}-{n}");
        n += 1;
    }
    name
}

/// The (predicate, polarity) set of an action's top-level preconditions and its parameter types:
/// what makes two actions "the same action".
fn signature(
    params: &[TypedName],
    pre: &[(bool, crate::pddl::Atom)],
) -> (Vec<String>, BTreeSet<(String, bool)>) {
    let mut tys: Vec<String> = params.iter().map(|p| type_of(params, p.name.as_str())).collect();
    tys.sort();
    (tys, pre.iter().map(|(pos, a)| (a.predicate.text.clone(), *pos)).collect())
}

/// Candidate new actions that mirror an action deleting `pred` (`close-x` for `open-x`): the
/// sibling's parameters; its preconditions with what it changes turned over (what it adds must
/// hold); its effects undone. Only for a sibling with plain effects that nothing undoes already,
/// that does not make something for good (a mirror of heating would un-heat), and whose mirror
/// is not an existing action under another name (close-door is open-door's mirror minus the
/// `microwave-on` it stops).
fn mirror_candidates(domain: &Domain, decl: &PredicateDecl, rank: u32) -> Vec<Candidate> {
    let pred = decl.name.as_str();
    let actions: Vec<_> = domain.actions.iter().filter(|a| !a.internal).collect();
    let deleted_somewhere = |p: &str| {
        actions
            .iter()
            .any(|a| effect_literals(&a.effect, false).iter().any(|x| x.predicate.as_str() == p))
    };
    let signatures: Vec<_> =
        actions.iter().map(|a| signature(&a.params, &pre_literals(&a.precondition))).collect();
    let mut out = Vec::new();
    for s in &actions {
        let lits = s.effect.literals();
        if lits.iter().any(|l| !l.top_level) {
            continue;
        }
        let adds: Vec<&crate::pddl::Atom> =
            lits.iter().filter(|l| l.positive).map(|l| l.atom).collect();
        let dels: Vec<&crate::pddl::Atom> =
            lits.iter().filter(|l| !l.positive).map(|l| l.atom).collect();
        if adds.is_empty() || !dels.iter().any(|d| d.predicate.as_str() == pred) {
            continue;
        }
        // What it makes for good (heated, baked: never deleted, never required by an action)
        // is a product, not a state to turn back.
        let required = |p: &str| {
            actions.iter().any(|a| {
                pre_literals(&a.precondition).iter().any(|(_, q)| q.predicate.as_str() == p)
            })
        };
        if adds.iter().any(|a| {
            let p = a.predicate.as_str();
            !deleted_somewhere(p) && !required(p)
        }) {
            continue;
        }
        // Something undoes it already: it adds every predicate the sibling deletes and deletes
        // every one it adds.
        let undone = actions.iter().any(|t| {
            let (ta, td) = (effect_literals(&t.effect, true), effect_literals(&t.effect, false));
            t.name != s.name
                && dels.iter().all(|d| ta.iter().any(|x| x.predicate == d.predicate))
                && adds.iter().all(|a| td.iter().any(|x| x.predicate == a.predicate))
        });
        if undone {
            continue;
        }
        let changed: Vec<&crate::pddl::Atom> = adds.iter().chain(dels.iter()).copied().collect();
        let mut pre: Vec<(bool, crate::pddl::Atom)> = pre_literals(&s.precondition)
            .into_iter()
            .filter(|(_, a)| {
                !changed.iter().any(|c| c.predicate == a.predicate && c.args == a.args)
            })
            .collect();
        pre.extend(adds.iter().map(|a| (true, (*a).clone())));
        if signatures.contains(&signature(&s.params, &pre)) {
            continue;
        }
        let effect: Vec<String> = dels
            .iter()
            .map(|d| literal_text(true, d))
            .chain(adds.iter().map(|a| literal_text(false, a)))
            .collect();
        let name = mirror_name(s.name.as_str(), domain);
        let params: Vec<ParamSpec> = s
            .params
            .iter()
            .map(|p| ParamSpec {
                name: p.name.text.clone(),
                ty: type_of(&s.params, p.name.as_str()),
            })
            .collect();
        let precondition = format!(
            "(and {})",
            pre.iter().map(|(pos, a)| literal_text(*pos, a)).collect::<Vec<_>>().join(" ")
        );
        out.push(Candidate {
            rank: rank + out.len() as u32,
            fixes: vec![Fix::AddAction {
                name: name.clone(),
                parameters: params,
                precondition,
                effect: format!("(and {})", effect.join(" ")),
            }],
            rationale: format!(
                "No action makes `{pred}` true again, and nothing undoes `{}`. Added `{name}`, its mirror: the same parameters, what it adds required, its effects undone.",
                s.name
            ),
            missing_actions: vec![name],
        });
    }
    out
}

/// How an initial fact fits the pattern of the facts of its predicate, judged by its first
/// argument against the initial state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum InitFit {
    /// A hole in a uniform pattern: every other object of its kind has such a fact, and at
    /// least two do (every other hoist is `available`; this one is not).
    FillsHole,
    /// Its object lacks the fact that other objects of its kind have.
    Completes,
    /// No pattern to judge by: the predicate has no initial facts, or no arguments.
    Unknown,
    /// Against the pattern: objects of its kind never have such a fact while others do (a crate
    /// made a `truck`), its object already has the one such fact every object has at most
    /// (a robot in a second place), the domain's mutexes forbid it beside the initial state (a
    /// held glass beside an empty hand), or it hands the acting agent a state other than the
    /// place it lacks (the robot starts out holding the tool).
    Breaks,
}

/// Does `atom` contradict the initial state by the domain's own mutexes? An action that needs
/// `q`, deletes it and adds the atom's predicate says the two never hold together (picking up
/// needs the hand empty and empties it: holding something contradicts an empty hand).
fn contradicts_init(domain: &Domain, problem: &Problem, atom: &str) -> bool {
    let parts: Vec<&str> =
        atom.trim_start_matches('(').trim_end_matches(')').split_whitespace().collect();
    let Some((pred, args)) = parts.split_first() else { return false };
    let init: BTreeSet<String> = problem.init_atoms().map(|a| literal_text(true, a)).collect();
    for x in domain.actions.iter().filter(|a| !a.internal) {
        let lits = x.effect.literals();
        let pre = pre_literals(&x.precondition);
        for add in lits.iter().filter(|l| l.positive && l.top_level) {
            if add.atom.predicate.as_str() != *pred || add.atom.args.len() != args.len() {
                continue;
            }
            let bind: std::collections::BTreeMap<&str, &str> = add
                .atom
                .args
                .iter()
                .zip(args.iter())
                .map(|(t, a)| (t.name().as_str(), *a))
                .collect();
            for del in lits.iter().filter(|l| !l.positive && l.top_level) {
                // The same literal, wherever it is written (atoms carry their source span).
                let required = pre.iter().any(|(pos, q)| {
                    *pos && q.predicate == del.atom.predicate && q.args == del.atom.args
                });
                if !required {
                    continue;
                }
                let ground: Option<Vec<&str>> =
                    del.atom.args.iter().map(|t| bind.get(t.name().as_str()).copied()).collect();
                if let Some(g) = ground {
                    let q = if g.is_empty() {
                        format!("({})", del.atom.predicate)
                    } else {
                        format!("({} {})", del.atom.predicate, g.join(" "))
                    };
                    if init.contains(&q) {
                        return true;
                    }
                }
            }
        }
    }
    false
}

/// Does `atom` hand an agent (see [`AgentAnalysis`]) a state other than the place it lacks? An
/// agent's grip and load come from its own actions, not from a changed start; its position is
/// given in the initial state, so an agent that has none lacks exactly that fact.
fn gives_agent_state(agents: &AgentAnalysis, problem: &Problem, atom: &str) -> bool {
    if !agents.owns(atom) {
        return false;
    }
    let parts: Vec<&str> =
        atom.trim_start_matches('(').trim_end_matches(')').split_whitespace().collect();
    let Some((pred, args)) = parts.split_first() else { return false };
    let has_fact = |who: Option<&str>| {
        problem.init_atoms().any(|a| {
            a.predicate.as_str() == *pred
                && who.is_none_or(|w| a.args.iter().any(|t| t.name().as_str() == w))
        })
    };
    if agents.positions.contains_key(*pred) {
        return has_fact(None);
    }
    let lost_place = args.iter().any(|a| {
        matches!(agents.agents.get(*a), Some(Why::MovesItself { predicate, .. }) if predicate == pred)
            && !has_fact(Some(a))
    });
    !lost_place
}

fn init_fit(domain: &Domain, problem: &Problem, agents: &AgentAnalysis, atom: &str) -> InitFit {
    let parts: Vec<&str> =
        atom.trim_start_matches('(').trim_end_matches(')').split_whitespace().collect();
    if contradicts_init(domain, problem, atom) || gives_agent_state(agents, problem, atom) {
        return InitFit::Breaks;
    }
    let (Some(pred), Some(first)) = (parts.first(), parts.get(1)) else {
        return InitFit::Unknown;
    };
    // An object's kind: its declared types and the static one-argument facts it has (untyped
    // domains say `(truck t1)`), the predicate itself left out.
    let changed: BTreeSet<String> = domain
        .actions
        .iter()
        .flat_map(|a| a.effect.literals().into_iter().map(|l| l.atom.predicate.text.clone()))
        .collect();
    let kind = |o: &str| {
        let mut k: BTreeSet<String> = problem
            .objects
            .iter()
            .chain(domain.constants.iter())
            .filter(|x| x.name.as_str() == o)
            .flat_map(|x| x.ty.0.iter().map(|n| n.text.clone()))
            .collect();
        k.extend(
            problem
                .init_atoms()
                .filter(|a| a.args.len() == 1 && a.args[0].name().as_str() == o)
                .map(|a| a.predicate.text.clone())
                .filter(|p| p != pred && !changed.contains(p))
                .map(|p| format!("({p})")),
        );
        k
    };
    let firsts: Vec<&str> = problem
        .init_atoms()
        .filter(|a| a.predicate.as_str() == *pred)
        .filter_map(|a| a.args.first().map(|t| t.name().as_str()))
        .collect();
    if firsts.is_empty() {
        return InitFit::Unknown;
    }
    if firsts.contains(first) {
        let mut sorted = firsts.clone();
        sorted.sort();
        let functional = sorted.windows(2).all(|w| w[0] != w[1]);
        return if functional && parts.len() > 2 { InitFit::Breaks } else { InitFit::Unknown };
    }
    let k = kind(first);
    let kin: Vec<&str> = problem
        .objects
        .iter()
        .chain(domain.constants.iter())
        .map(|x| x.name.as_str())
        .filter(|o| o != first && kind(o) == k)
        .collect();
    let with: Vec<&&str> = kin.iter().filter(|o| firsts.contains(o)).collect();
    if with.len() >= 2 && with.len() == kin.len() {
        InitFit::FillsHole
    } else if !with.is_empty() {
        InitFit::Completes
    } else if kin.is_empty() {
        // The only object of its kind: nothing says what its kind has.
        InitFit::Unknown
    } else {
        InitFit::Breaks
    }
}

/// Candidate new actions achieving `pred`, built from each action that needs it.
fn new_action_candidates(domain: &Domain, decl: &PredicateDecl, rank: u32) -> Vec<Candidate> {
    let pred = decl.name.as_str();
    let name = action_name_for(pred, domain);
    let mut out = Vec::new();
    let mut seen = BTreeSet::new();
    for consumer in &domain.actions {
        let lits = pre_literals(&consumer.precondition);
        let Some((_, target)) = lits.iter().find(|(pos, a)| *pos && a.predicate.as_str() == pred)
        else {
            continue;
        };
        let target_vars: BTreeSet<String> = target
            .args
            .iter()
            .filter_map(|t| match t {
                Term::Var(v) => Some(v.text.clone()),
                Term::Const(_) => None,
            })
            .collect();
        // Literals of the consumer other than the target that do not talk about what the
        // consumer itself produces (those would be circular).
        let produced: BTreeSet<String> = effect_predicates(&consumer.effect);
        let others: Vec<&(bool, crate::pddl::Atom)> = lits
            .iter()
            .filter(|(_, a)| a.predicate.as_str() != pred)
            .filter(|(pos, a)| !(*pos && produced.contains(a.predicate.as_str())))
            .collect();
        let vars_of = |a: &crate::pddl::Atom| -> BTreeSet<String> {
            a.args
                .iter()
                .filter_map(|t| match t {
                    Term::Var(v) => Some(v.text.clone()),
                    Term::Const(_) => None,
                })
                .collect()
        };
        // Variants from richest to barest: all, those touching the target's variables, none.
        let touching: Vec<&(bool, crate::pddl::Atom)> =
            others.iter().copied().filter(|(_, a)| !vars_of(a).is_disjoint(&target_vars)).collect();
        let within: Vec<&(bool, crate::pddl::Atom)> =
            others.iter().copied().filter(|(_, a)| vars_of(a).is_subset(&target_vars)).collect();
        // What the domain says `pred` lasts for: an action that ends it by ending a condition of
        // its own (opening the door stops the microwave) means it should only start while that
        // condition holds. Each variant is tried with those guards first, then without.
        let guards = guards_for(domain, target);
        let mut variants: Vec<(String, Vec<(bool, crate::pddl::Atom)>)> = Vec::new();
        for (variant, chosen) in
            [("all", others.clone()), ("touching", touching), ("own", within), ("none", vec![])]
        {
            let chosen: Vec<(bool, crate::pddl::Atom)> = chosen.into_iter().cloned().collect();
            let missing: Vec<(bool, crate::pddl::Atom)> =
                guards.iter().filter(|g| !chosen.contains(g)).cloned().collect();
            if !missing.is_empty() {
                let mut with = chosen.clone();
                with.extend(missing.iter().cloned());
                let names: Vec<String> = missing.iter().map(|(p, a)| literal_text(*p, a)).collect();
                variants.push((format!("{variant}, and {}", names.join(" ")), with));
            }
            variants.push((variant.to_string(), chosen));
        }
        for (variant, chosen) in variants {
            let mut vars: BTreeSet<String> = target_vars.clone();
            for (_, a) in &chosen {
                vars.extend(vars_of(a));
            }
            let params: Vec<ParamSpec> = consumer
                .params
                .iter()
                .filter(|p| vars.contains(p.name.as_str()))
                .map(|p| ParamSpec {
                    name: p.name.text.clone(),
                    ty: type_of(&consumer.params, p.name.as_str()),
                })
                .collect();
            let pre: Vec<String> = chosen.iter().map(|(pos, a)| literal_text(*pos, a)).collect();
            let precondition = format!("(and {})", pre.join(" "));
            let variant = variant.as_str();
            let effect = format!("(and {})", literal_text(true, target));
            let key = (params.clone(), precondition.clone());
            if !seen.insert(format!("{key:?}")) {
                continue;
            }
            let rationale = format!(
                "No action makes `{pred}` true, but `{}` needs {}. Added `{name}`, which makes it true, with the preconditions of `{}` that fit ({variant}).",
                consumer.name,
                literal_text(true, target),
                consumer.name
            );
            out.push(Candidate {
                rank: rank + out.len() as u32,
                fixes: vec![Fix::AddAction {
                    name: name.clone(),
                    parameters: params,
                    precondition,
                    effect,
                }],
                rationale,
                missing_actions: vec![name.clone()],
            });
        }
    }
    out
}

/// Preconditions a new action achieving `target` should carry, in the target's variables: for
/// every action that deletes the target's predicate, its positive preconditions that it also
/// deletes (a condition whose end ends the target) and whose variables all map onto the target's.
fn guards_for(domain: &Domain, target: &crate::pddl::Atom) -> Vec<(bool, crate::pddl::Atom)> {
    let mut out: Vec<(bool, crate::pddl::Atom)> = Vec::new();
    for x in domain.actions.iter().filter(|a| !a.internal) {
        let deletes = effect_literals(&x.effect, false);
        let Some(ended) = deletes.iter().find(|d| d.predicate == target.predicate) else {
            continue;
        };
        // The deleter's variables, as the target names them.
        let mut map: std::collections::BTreeMap<String, Term> = Default::default();
        for (from, to) in ended.args.iter().zip(target.args.iter()) {
            if let Term::Var(v) = from {
                map.insert(v.text.clone(), to.clone());
            }
        }
        for (pos, q) in pre_literals(&x.precondition) {
            if !pos || q.predicate == target.predicate {
                continue;
            }
            if !deletes.iter().any(|d| d.predicate == q.predicate && d.args == q.args) {
                continue;
            }
            let mut args = Vec::new();
            for t in &q.args {
                match t {
                    Term::Var(v) => match map.get(&v.text) {
                        Some(m) => args.push(m.clone()),
                        None => break,
                    },
                    c => args.push(c.clone()),
                }
            }
            if args.len() != q.args.len() {
                continue;
            }
            let guard = crate::pddl::Atom { args, ..q.clone() };
            if !out.iter().any(|(_, g)| *g == guard) {
                out.push((true, guard));
            }
        }
    }
    out
}

fn effect_predicates(e: &Effect) -> BTreeSet<String> {
    e.literals().iter().map(|l| l.atom.predicate.text.clone()).collect()
}

/// The atoms an effect adds (`positive`) or deletes, conditional and quantified ones included.
fn effect_literals(e: &Effect, positive: bool) -> Vec<crate::pddl::Atom> {
    e.literals().into_iter().filter(|l| l.positive == positive).map(|l| l.atom.clone()).collect()
}

/// All injective assignments of the predicate's arguments to fitting terms (bounded): the
/// action's parameters first, then the constants it mentions.
fn mappings(
    domain: &Domain,
    decl: &PredicateDecl,
    params: &[TypedName],
    max: usize,
) -> Vec<Vec<String>> {
    let types = TypeHierarchy::new(domain);
    let mut out: Vec<Vec<String>> = vec![Vec::new()];
    for p in &decl.params {
        let mut next = Vec::new();
        for prefix in &out {
            for q in params {
                if prefix.contains(&q.name.text) || !types.fits(&q.ty, &p.ty) {
                    continue;
                }
                let mut v = prefix.clone();
                v.push(q.name.text.clone());
                next.push(v);
                if next.len() >= max {
                    break;
                }
            }
        }
        out = next;
    }
    out
}

/// Candidate added effects: an existing action whose parameters can carry the predicate's
/// arguments gets `(pred ...)` as an effect. What makes an action the likely owner of a lost
/// effect: it adds nothing at all (an action that only deletes), its name shares a word with the
/// predicate, or it undoes an action that deletes the predicate (the inverse of pick is drop).
/// `(broken, band)`: where the candidates of an owner that adds nothing start, and where the
/// others' band starts.
fn add_effect_candidates(
    domain: &Domain,
    decl: &PredicateDecl,
    (broken, band): (u32, u32),
    scoring: &Scoring,
) -> Vec<Candidate> {
    let pred = decl.name.as_str();
    let ptoks = tokens(pred);
    // Predicates added by actions that delete `pred` (their inverse deletes those), and those
    // added by actions that need `pred` and use it up: a transfer (picking up needs the ball in
    // the room and takes it out), whose inverse puts it back (drop).
    let mut inverse_marks: BTreeSet<String> = BTreeSet::new();
    let mut transfer_marks: BTreeSet<String> = BTreeSet::new();
    for b in &domain.actions {
        if effect_literals(&b.effect, false).iter().any(|a| a.predicate.as_str() == pred) {
            let adds = effect_literals(&b.effect, true);
            inverse_marks.extend(adds.iter().map(|a| a.predicate.text.clone()));
            let needs = pre_literals(&b.precondition)
                .iter()
                .any(|(pos, a)| *pos && a.predicate.as_str() == pred);
            if needs {
                transfer_marks.extend(adds.iter().map(|a| a.predicate.text.clone()));
            }
        }
    }
    let lack = if adders(domain, pred).is_empty() {
        format!("No action makes `{pred}` true.")
    } else {
        let users = domain
            .actions
            .iter()
            .filter(|b| {
                effect_literals(&b.effect, false).iter().any(|x| x.predicate.as_str() == pred)
            })
            .count();
        let givers = adders(domain, pred).len();
        format!("`{pred}` is used up by {users} action(s) and given back by only {givers}.")
    };
    let mut out = Vec::new();
    for a in domain.actions.iter().filter(|a| !a.internal) {
        let adds = effect_literals(&a.effect, true);
        let dels = effect_literals(&a.effect, false);
        let no_adds = adds.is_empty();
        let overlap = !tokens(a.name.as_str()).is_disjoint(&ptoks);
        let inverse = dels.iter().any(|d| inverse_marks.contains(d.predicate.as_str()));
        let transfer = dels.iter().any(|d| transfer_marks.contains(d.predicate.as_str()));
        let positive_pre: Vec<String> = pre_literals(&a.precondition)
            .iter()
            .filter(|(pos, _)| *pos)
            .map(|(_, x)| literal_text(true, x))
            .collect();
        // An action that adds nothing has lost its effect: that comes before any other fix of
        // the link. One whose name fits, or that undoes a transfer, beats a new action; one
        // that merely undoes a deleter is a weaker hint (close-door undoes open-door, which
        // stops the microwave) and comes after it.
        let rank_of = |bonus: u32| if no_adds { broken + bonus } else { band + bonus };
        let bonus = if no_adds {
            scoring.owner_adds_nothing
        } else if overlap {
            scoring.owner_name_fits
        } else if transfer {
            scoring.owner_undoes_transfer
        } else if inverse {
            scoring.owner_undoes_deleter
        } else {
            scoring.owner_params_fit
        };
        // The action's own terms: its parameters, then the constants it mentions.
        let mut terms = a.params.clone();
        let mut mentioned: Vec<&crate::pddl::Atom> =
            a.effect.literals().iter().map(|l| l.atom).collect();
        let pre_lits = a.precondition.literals();
        mentioned.extend(pre_lits.iter().map(|l| l.atom));
        for c in &domain.constants {
            let used = mentioned
                .iter()
                .any(|m| m.args.iter().any(|t| matches!(t, Term::Const(n) if *n == c.name)));
            if used && !terms.iter().any(|t| t.name == c.name) {
                terms.push(c.clone());
            }
        }
        for (k, args) in mappings(domain, decl, &terms, 12).into_iter().enumerate() {
            let literal = if args.is_empty() {
                format!("({pred})")
            } else {
                format!("({pred} {})", args.join(" "))
            };
            if positive_pre.contains(&literal) {
                continue; // adding what the action requires changes nothing
            }
            if dels.iter().any(|d| literal_text(true, d) == literal) {
                continue; // adding what it deletes undoes the action
            }
            let why = if no_adds {
                "it adds nothing at all"
            } else if overlap {
                "its name fits"
            } else if transfer {
                "it undoes an action that uses it up"
            } else if inverse {
                "it undoes an action that deletes it"
            } else {
                "its parameters fit"
            };
            out.push(Candidate {
                rank: rank_of(bonus) + (if no_adds { k as u32 } else { out.len() as u32 % 10 }),
                fixes: vec![Fix::AddEffect { action: a.name.text.clone(), literal: literal.clone() }],
                rationale: format!("{lack} `{}` is the likely owner of the lost effect ({why}); added the effect {literal}.", a.name),
                missing_actions: vec![],
            });
        }
    }
    out
}

/// All type-correct ground atoms of a predicate (bounded).
fn ground_atoms(
    domain: &Domain,
    problem: &Problem,
    decl: &PredicateDecl,
    max: usize,
) -> Vec<String> {
    let types = TypeHierarchy::new(domain);
    let objects: Vec<&TypedName> = problem.objects.iter().chain(domain.constants.iter()).collect();
    let per_arg: Vec<Vec<String>> = decl
        .params
        .iter()
        .map(|p| {
            objects
                .iter()
                .filter(|o| types.fits(&o.ty, &p.ty))
                .map(|o| o.name.text.clone())
                .collect()
        })
        .collect();
    let mut out = vec![Vec::<String>::new()];
    for choices in &per_arg {
        let mut next = Vec::new();
        for prefix in &out {
            for c in choices {
                let mut v = prefix.clone();
                v.push(c.clone());
                next.push(v);
                if next.len() > max {
                    return Vec::new();
                }
            }
        }
        out = next;
    }
    out.into_iter()
        .map(|args| {
            if args.is_empty() {
                format!("({})", decl.name)
            } else {
                format!("({} {})", decl.name, args.join(" "))
            }
        })
        .collect()
}

fn collect_atoms(c: &Condition, out: &mut BTreeSet<String>) {
    out.extend(c.literals().into_iter().map(|l| literal_text(true, l.atom)));
}

/// Proposes verified repairs for an unsolvable task, best first.
pub fn repair(
    domain: &Domain,
    problem: &Problem,
    explanation: &Explanation,
    options: &RepairOptions,
    cancel: &CancelToken,
) -> Vec<Repair> {
    let start = Instant::now();
    let scoring = &options.scoring;
    let targets = target_predicates(domain, problem, explanation);
    let init_preds: BTreeSet<String> =
        problem.init_atoms().map(|a| a.predicate.text.clone()).collect();
    let reachable: BTreeSet<String> = crate::ground::ground(domain, problem)
        .map(|g| g.task.facts.into_iter().collect())
        .unwrap_or_default();
    let goal_atoms: BTreeSet<String> = {
        let mut g = BTreeSet::new();
        collect_atoms(&problem.goal, &mut g);
        g
    };
    let mut candidates: Vec<Candidate> = Vec::new();
    let goal_preds: BTreeSet<String> = goal_atoms.iter().filter_map(|a| predicate_of(a)).collect();
    let agents = AgentAnalysis::of(domain, problem, &options.agents);
    let changed = |pred: &str| {
        domain
            .actions
            .iter()
            .any(|a| a.effect.literals().iter().any(|l| l.atom.predicate.as_str() == pred))
    };
    for (i, decl) in targets.iter().enumerate() {
        let pred = decl.name.as_str();
        // Repairs that make a goal predicate true directly come after those that mend the
        // chain leading to it (an action that conjures the goal explains nothing), when another
        // link of the chain can be mended: anything but the types of an untyped domain (static
        // one-argument predicates), which are no link.
        let other_link = targets
            .iter()
            .any(|d| d.name.as_str() != pred && (changed(d.name.as_str()) || d.params.len() > 1));
        let penalty =
            if goal_preds.contains(pred) && other_link { scoring.conjures_goal } else { 0 };
        let base = (i as u32) * scoring.per_target + penalty;
        let no_adder = adders(domain, pred).is_empty();
        let no_deleter = !domain.actions.iter().any(|a| {
            effect_literals(&a.effect, false).iter().any(|x| x.predicate.as_str() == pred)
        });
        // No action changes it: only the initial state can hold it, whether or not any of its
        // facts are left there (a lone satellite that lost its `(satellite s)`).
        let is_static = no_adder && no_deleter;
        let atoms = ground_atoms(domain, problem, decl, options.max_init_atoms);
        // Initial facts: never a goal atom (that would assume the goal), only atoms that are
        // unreachable now.
        let missing: Vec<String> = atoms
            .into_iter()
            .filter(|a| !reachable.contains(a) && !goal_atoms.contains(a))
            .collect();
        // The kind of repair that fits the diagnosis comes first: a static fact missing from
        // the initial state; some atoms of a fluent reachable but not these (a lost initial
        // fact); or nothing adds the fluent at all (a lost effect or a lost action).
        let (action_rank, effect_base, init_rank) = if is_static {
            (scoring.static_action, scoring.static_effect, scoring.static_init)
        } else if !no_adder {
            (scoring.reachable_action, scoring.reachable_effect, scoring.reachable_init)
        } else {
            (scoring.unachieved_action, scoring.unachieved_effect, scoring.unachieved_init)
        };
        // A static predicate has no deleter, so no mirror either.
        candidates.extend(mirror_candidates(
            domain,
            decl,
            base + effect_base + scoring.mirrored_sibling,
        ));
        candidates.extend(new_action_candidates(domain, decl, base + action_rank));
        candidates.extend(add_effect_candidates(
            domain,
            decl,
            (i as u32 * scoring.hole_per_target, base + effect_base),
            scoring,
        ));
        let ranks = InitRanks { target: i as u32, base, init_rank };
        candidates
            .extend(init_fact_candidates(domain, problem, &agents, pred, &missing, ranks, scoring));
    }
    candidates.sort_by_key(|c| c.rank);
    let mut out = verified(domain, problem, candidates, options, start, cancel);
    if out.is_empty() && start.elapsed() < options.budget && !cancel.is_cancelled() {
        out.extend(missing_facts_fallback(
            domain,
            problem,
            &init_preds,
            &reachable,
            &goal_atoms,
            options,
            start,
            cancel,
        ));
    }
    out
}

/// Where the initial-fact candidates of one blamed predicate rank: its place among the targets,
/// its base rank and the rank of initial facts for its kind of diagnosis.
#[derive(Clone, Copy)]
struct InitRanks {
    target: u32,
    base: u32,
    init_rank: u32,
}

/// Candidates that add `missing` facts of `pred` to the initial state, one set per pattern
/// judgement: facts that fill the one hole in a uniform pattern first, then those that
/// complete their type's pattern, those no pattern judges, and those against the pattern only
/// after new actions and effects.
fn init_fact_candidates(
    domain: &Domain,
    problem: &Problem,
    agents: &AgentAnalysis,
    pred: &str,
    missing: &[String],
    ranks: InitRanks,
    scoring: &Scoring,
) -> Vec<Candidate> {
    let mut out = Vec::new();
    let fits: Vec<InitFit> = missing.iter().map(|a| init_fit(domain, problem, agents, a)).collect();
    let upto = |worst: InitFit| -> Vec<String> {
        let allowed = |f: InitFit| match worst {
            InitFit::FillsHole => f == InitFit::FillsHole,
            InitFit::Completes => matches!(f, InitFit::FillsHole | InitFit::Completes),
            InitFit::Unknown => f != InitFit::Breaks,
            InitFit::Breaks => true,
        };
        missing.iter().zip(&fits).filter(|(_, f)| allowed(**f)).map(|(a, _)| a.clone()).collect()
    };
    let mut offered: Vec<usize> = Vec::new();
    for (worst, offset, why) in [
        (
            InitFit::FillsHole,
            0,
            ": the one object of its kind without the fact all the others have",
        ),
        (InitFit::Completes, 0, ": objects that lack the facts others of their type have"),
        (InitFit::Unknown, scoring.init_unjudged, ""),
        (InitFit::Breaks, scoring.init_breaks_pattern, ", against the pattern of the facts it has"),
    ] {
        let atoms = upto(worst);
        if atoms.is_empty() || offered.contains(&atoms.len()) {
            continue;
        }
        offered.push(atoms.len());
        // A hole in a uniform pattern is the clearest sign of a lost fact: it comes before
        // every other fix, in the order of the links.
        let rank = match worst {
            InitFit::FillsHole => ranks.target * scoring.hole_per_target,
            InitFit::Breaks => ranks.base + offset,
            _ => ranks.base + ranks.init_rank + offset,
        };
        out.push(Candidate {
            rank,
            fixes: atoms.into_iter().map(|atom| Fix::AddInitFact { atom }).collect(),
            rationale: format!(
                "`{pred}` facts the task needs are missing from the initial state{why}."
            ),
            missing_actions: vec![],
        });
    }
    out
}

/// Verifies the candidates best first (a set of initial facts is minimised and verified
/// again), until `max_repairs`, the budget or a cancel; the verified repairs in rank order.
fn verified(
    domain: &Domain,
    problem: &Problem,
    candidates: Vec<Candidate>,
    options: &RepairOptions,
    start: Instant,
    cancel: &CancelToken,
) -> Vec<Repair> {
    let mut out: Vec<Repair> = Vec::new();
    // The fix sets verified so far (two candidates can minimise to the same set).
    let mut seen: Vec<FixSet> = Vec::new();
    for c in candidates {
        if out.len() >= options.max_repairs
            || start.elapsed() > options.budget
            || cancel.is_cancelled()
        {
            break;
        }
        let is_init = c.fixes.iter().all(|f| matches!(f, Fix::AddInitFact { .. }));
        let Some((fixes, report)) = verify(domain, problem, FixSet::new(c.fixes), options, cancel)
        else {
            continue;
        };
        let fixes = if is_init { minimise_init(domain, problem, fixes, &report) } else { fixes };
        if seen.contains(&fixes) {
            continue;
        }
        seen.push(fixes.clone());
        // Re-verify a minimised set (it must still solve).
        let Some((fixes, report)) = verify(domain, problem, fixes, options, cancel) else {
            continue;
        };
        let rationale = if is_init {
            format!(
                "{} Added {} initial fact(s): {}.",
                c.rationale,
                fixes.fixes.len(),
                fixes.fixes.iter().map(Fix::summary).collect::<Vec<_>>().join(", ")
            )
        } else {
            c.rationale
        };
        out.push(Repair {
            fixes,
            rationale,
            missing_actions: c.missing_actions,
            plan: report.plan.clone(),
            cost: report.cost,
        });
    }
    out
}

/// The last resort when the blamed chain gave nothing (the explanation can blame what the lost
/// fact made unreachable rather than the fact: a cube that is on no platform makes the dot
/// undiscoverable): every unreachable, non-goal atom of a predicate the initial state uses,
/// added at once; if that solves, the facts the plan does not need are dropped, then each
/// remaining one whose removal still solves.
#[allow(clippy::too_many_arguments)]
fn missing_facts_fallback(
    domain: &Domain,
    problem: &Problem,
    init_preds: &BTreeSet<String>,
    reachable: &BTreeSet<String>,
    goal_atoms: &BTreeSet<String>,
    options: &RepairOptions,
    start: Instant,
    cancel: &CancelToken,
) -> Option<Repair> {
    let mut atoms: Vec<String> = Vec::new();
    for decl in domain.predicates.iter().filter(|d| init_preds.contains(d.name.as_str())) {
        for a in ground_atoms(domain, problem, decl, options.max_init_atoms) {
            if !reachable.contains(&a) && !goal_atoms.contains(&a) {
                atoms.push(a);
            }
        }
        if atoms.len() > options.max_init_atoms {
            return None;
        }
    }
    if atoms.is_empty() {
        return None;
    }
    let all = FixSet::new(atoms.into_iter().map(|atom| Fix::AddInitFact { atom }).collect());
    let (fixes, report) = verify(domain, problem, all, options, cancel)?;
    let mut kept = minimise_init(domain, problem, fixes, &report).fixes;
    let mut i = 0;
    while i < kept.len() && kept.len() > 1 {
        if start.elapsed() > options.budget || cancel.is_cancelled() {
            break;
        }
        let mut trial = kept.clone();
        trial.remove(i);
        if verify(domain, problem, FixSet::new(trial.clone()), options, cancel).is_some() {
            kept = trial;
        } else {
            i += 1;
        }
    }
    let (fixes, report) = verify(domain, problem, FixSet::new(kept), options, cancel)?;
    let rationale = format!(
        "The blamed chain gave no repair; the task needs {} initial fact(s) nothing can make true: {}.",
        fixes.fixes.len(),
        fixes.fixes.iter().map(Fix::summary).collect::<Vec<_>>().join(", ")
    );
    Some(Repair {
        fixes,
        rationale,
        missing_actions: vec![],
        plan: report.plan.clone(),
        cost: report.cost,
    })
}

fn verify(
    domain: &Domain,
    problem: &Problem,
    fixes: FixSet,
    options: &RepairOptions,
    cancel: &CancelToken,
) -> Option<(FixSet, PlanReport)> {
    let (d, p) = patch::apply(domain, problem, &fixes).ok()?;
    let opts = PlanOptions { search: SearchConfig::default(), ..Default::default() }
        .with_time_limit(options.check_time.as_secs_f64());
    let r = planner::plan(&d, &p, &opts, cancel, &mut |_| {}).ok()?;
    (r.status == Status::Solved).then_some((fixes, r))
}

/// Drops added initial facts that the found plan does not need (checked by the validator).
fn minimise_init(domain: &Domain, problem: &Problem, fixes: FixSet, report: &PlanReport) -> FixSet {
    let mut kept = fixes.fixes.clone();
    let mut i = 0;
    while i < kept.len() {
        let mut trial = kept.clone();
        trial.remove(i);
        let ok = patch::apply(domain, problem, &FixSet::new(trial.clone()))
            .map(|(d, p)| validate::validate(&d, &p, &report.plan).valid)
            .unwrap_or(false);
        if ok {
            kept = trial;
        } else {
            i += 1;
        }
    }
    FixSet::new(kept)
}

fn predicate_of(literal: &str) -> Option<String> {
    let t = literal.trim().strip_prefix("(not ").unwrap_or(literal.trim());
    let t = t.trim_start_matches('(');
    t.split(|c: char| c.is_whitespace() || c == ')')
        .next()
        .filter(|s| !s.is_empty())
        .map(str::to_lowercase)
}

/// (action, blamed literals, why) for every blocked action of the explanation.
pub fn blamed(explanation: &Explanation) -> Vec<(String, String, String)> {
    explanation
        .blocked_actions
        .iter()
        .map(|b| (b.action.clone(), b.blamed_preconditions.join(" "), b.reason.clone()))
        .collect()
}

/// The predicates on the blocked chain, most relevant first: the root causes (nothing adds
/// them), then the blamed preconditions of blocked actions, then the unreachable goals'.
fn target_predicates<'a>(
    domain: &'a Domain,
    _problem: &Problem,
    explanation: &Explanation,
) -> Vec<&'a PredicateDecl> {
    let mut ordered: Vec<String> = Vec::new();
    let mut push = |p: String| {
        if !ordered.contains(&p) {
            ordered.push(p);
        }
    };
    // An action that adds nothing has lost its add effect, most likely of what it uses up (a
    // drive that only leaves its place): those predicates first, when some action needs them.
    for a in domain.actions.iter().filter(|a| !a.internal) {
        if !effect_literals(&a.effect, true).is_empty() {
            continue;
        }
        for d in effect_literals(&a.effect, false) {
            let needed = domain.actions.iter().any(|b| {
                pre_literals(&b.precondition)
                    .iter()
                    .any(|(pos, q)| *pos && q.predicate == d.predicate)
            });
            if needed {
                push(d.predicate.text.to_lowercase());
            }
        }
    }
    for r in &explanation.root_causes {
        push(r.to_lowercase());
    }
    for b in &explanation.blocked_actions {
        for r in &b.root_causes {
            push(r.to_lowercase());
        }
    }
    for b in &explanation.blocked_actions {
        for l in &b.blamed_preconditions {
            if let Some(p) = predicate_of(l) {
                push(p);
            }
        }
    }
    for g in &explanation.unreachable_goals {
        if let Some(p) = predicate_of(g) {
            push(p);
        }
    }
    // Relaxed-reachable but unsolvable: predicates that nothing makes true again.
    for p in &explanation.unachievable_predicates {
        if !p.needed_by.is_empty() {
            push(p.predicate.to_lowercase());
        }
    }
    // Relaxed-reachable but unsolvable, and every predicate has an adder: a lost add effect
    // leaves its predicate with more actions that use it up than give it back (the robot's
    // hand is emptied by one action fewer than fill it). Most lopsided first.
    for p in lopsided_predicates(domain) {
        push(p);
    }
    ordered
        .iter()
        .filter_map(|name| domain.predicates.iter().find(|d| d.name.as_str() == name))
        .take(6)
        .collect()
}

/// Predicates that some action needs, some action adds, and more actions delete than add,
/// ordered by the surplus of deleters (then by name).
fn lopsided_predicates(domain: &Domain) -> Vec<String> {
    let actions: Vec<_> = domain.actions.iter().filter(|a| !a.internal).collect();
    let needed: BTreeSet<String> = actions
        .iter()
        .flat_map(|a| pre_literals(&a.precondition))
        .filter(|(pos, _)| *pos)
        .map(|(_, a)| a.predicate.text.to_lowercase())
        .collect();
    let count = |positive: bool, pred: &str| {
        actions
            .iter()
            .filter(|a| {
                effect_literals(&a.effect, positive)
                    .iter()
                    .any(|x| x.predicate.as_str().eq_ignore_ascii_case(pred))
            })
            .count()
    };
    let mut out: Vec<(usize, String)> = needed
        .into_iter()
        .filter_map(|p| {
            let (adds, dels) = (count(true, &p), count(false, &p));
            (adds > 0 && dels > adds).then(|| (dels - adds, p))
        })
        .collect();
    out.sort_by(|a, b| b.0.cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
    out.into_iter().map(|(_, p)| p).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task(domain: &str, problem: &str) -> (Domain, Problem) {
        let d = crate::pddl::parse_domain(domain).expect("domain parses");
        let p = crate::pddl::parse_problem(problem).expect("problem parses");
        (d, p)
    }

    const HAND: &str = "(define (domain hand) (:requirements :strips :typing)
      (:types bot item place hoist)
      (:predicates (at ?b - bot ?p - place) (on ?i - item ?p - place) (holding ?b - bot ?i - item)
                   (empty ?b - bot) (available ?h - hoist))
      (:action go :parameters (?b - bot ?from ?to - place)
        :precondition (at ?b ?from) :effect (and (at ?b ?to) (not (at ?b ?from))))
      (:action pick :parameters (?b - bot ?i - item ?p - place ?h - hoist)
        :precondition (and (at ?b ?p) (on ?i ?p) (empty ?b) (available ?h))
        :effect (and (holding ?b ?i) (not (on ?i ?p)) (not (empty ?b))))
      (:action drop :parameters (?b - bot ?i - item ?p - place)
        :precondition (and (at ?b ?p) (holding ?b ?i))
        :effect (and (on ?i ?p) (empty ?b) (not (holding ?b ?i)))))";
    const HAND_P: &str = "(define (problem p) (:domain hand)
      (:objects r - bot cup - item a b - place h0 h1 h2 - hoist)
      (:init (at r a) (empty r) (on cup a) (available h1) (available h2))
      (:goal (on cup b)))";

    #[test]
    fn initial_facts_are_judged_by_the_mutexes_the_agent_and_the_pattern() {
        let (d, p) = task(HAND, HAND_P);
        let agents = AgentAnalysis::of(&d, &p, &[]);
        // The mutex is found although the precondition and the delete are written apart.
        assert!(contradicts_init(&d, &p, "(holding r cup)"));
        assert_eq!(init_fit(&d, &p, &agents, "(holding r cup)"), InitFit::Breaks);
        // The one hoist without what both others have.
        assert_eq!(init_fit(&d, &p, &agents, "(available h0)"), InitFit::FillsHole);
        // The agent's lost place is its to have; a second place is not.
        let mut lost = p.clone();
        lost.init.retain(
            |i| !matches!(i, crate::pddl::InitItem::Atom(a) if a.predicate.as_str() == "at"),
        );
        assert!(!gives_agent_state(&agents, &lost, "(at r b)"));
        assert!(gives_agent_state(&agents, &p, "(at r b)"));
    }

    #[test]
    fn an_action_that_adds_nothing_gets_its_lost_effect_back_first() {
        let d = HAND.replace("(and (at ?b ?to) (not (at ?b ?from)))", "(not (at ?b ?from))");
        let (d, p) = task(&d, HAND_P);
        let explanation = crate::ground::explain::explain(&d, &p);
        let repairs = repair(&d, &p, &explanation, &RepairOptions::default(), &CancelToken::new());
        let first = repairs.first().expect("a repair");
        assert_eq!(
            first.fixes.fixes,
            vec![Fix::AddEffect { action: "go".into(), literal: "(at ?b ?to)".into() }],
            "{}",
            first.rationale
        );
    }
}
