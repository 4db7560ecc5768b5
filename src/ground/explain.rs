//! Why a task is unsolvable, from relaxed reachability.
//!
//! [`explain`] runs the grounder's normalisation and fixpoint and reports: the goal atoms that
//! are relaxed-unreachable; the predicates no action adds (only the initial state can have
//! them) and those no action deletes; every action schema with no reachable instance, with
//! the precondition literals to blame (a minimal set of literals, as written in the schema,
//! that no reachable atoms satisfy together), chained through the schemas that could have
//! added them down to root causes (predicates nothing adds). When everything is
//! relaxed-reachable it says so: any unsolvability then comes from delete effects.

use std::collections::BTreeSet;
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::pddl::ast::{Domain, Problem};

use super::normalize::{self, NLit, NormAction, NormGoal, Normalized, GOAL_ACTION};
use super::reach::{self, ground_args, Query, Reach, UNBOUND};
use super::{Map, Set};

/// A predicate no action can make true (or false).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PredicateInfo {
    pub predicate: String,
    /// How many atoms of it the initial state has.
    pub init_atoms: usize,
    /// Action schemas whose precondition needs it (positively).
    pub needed_by: Vec<String>,
}

/// An action schema with no relaxed-reachable instance.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BlockedAction {
    pub action: String,
    /// Precondition literals, as written in the schema, that together can never hold.
    pub blamed_preconditions: Vec<String>,
    pub reason: String,
    /// Predicates at the end of the blame chain (nothing adds them).
    pub root_causes: Vec<String>,
}

/// The relaxed-reachability explanation of (un)solvability.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Explanation {
    /// True when every goal atom is relaxed-reachable.
    pub relaxed_reachable: bool,
    /// Goal atoms (ground, IPC form) no sequence of actions can make true even ignoring deletes.
    pub unreachable_goals: Vec<String>,
    /// Predicates that appear in no add effect.
    pub unachievable_predicates: Vec<PredicateInfo>,
    /// Predicates that appear in no delete effect.
    pub undeletable_predicates: Vec<String>,
    /// Schemas that are never applicable; the ones behind unreachable goals come first.
    pub blocked_actions: Vec<BlockedAction>,
    /// Root-cause predicates behind the unreachable goals.
    pub root_causes: Vec<String>,
    pub summary: String,
    /// Set when the task could not even be normalised.
    pub error: Option<String>,
}

impl fmt::Display for Explanation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.summary)?;
        if !self.unreachable_goals.is_empty() {
            writeln!(f, "unreachable goal atoms: {}", self.unreachable_goals.join(" "))?;
        }
        for b in &self.blocked_actions {
            writeln!(
                f,
                "never applicable: {} — blamed {}: {}",
                b.action,
                b.blamed_preconditions.join(" "),
                b.reason
            )?;
        }
        let unach: Vec<String> = self
            .unachievable_predicates
            .iter()
            .filter(|p| {
                !p.needed_by.is_empty()
                    && (p.init_atoms == 0 || self.root_causes.contains(&p.predicate))
            })
            .map(|p| {
                format!(
                    "{} (init atoms: {}, needed by {})",
                    p.predicate,
                    p.init_atoms,
                    p.needed_by.join(", ")
                )
            })
            .collect();
        if !unach.is_empty() {
            writeln!(f, "no action adds: {}", unach.join("; "))?;
        }
        Ok(())
    }
}

impl Explanation {
    fn failed(error: String) -> Self {
        Explanation {
            relaxed_reachable: false,
            unreachable_goals: Vec::new(),
            unachievable_predicates: Vec::new(),
            undeletable_predicates: Vec::new(),
            blocked_actions: Vec::new(),
            root_causes: Vec::new(),
            summary: format!("the task could not be grounded: {error}"),
            error: Some(error),
        }
    }
}

/// Explains the task from relaxed reachability (never fails: errors are reported inside).
pub fn explain(domain: &Domain, problem: &Problem) -> Explanation {
    let n = match normalize::normalize(domain, problem) {
        Ok(n) => n,
        Err(e) => return Explanation::failed(e.to_string()),
    };
    let init = super::init_atoms(&n, problem);
    let limits = super::GroundLimits::default();
    let r = match reach::reach(&n, &init, limits.reach()) {
        Ok(r) => r,
        Err(e) => return Explanation::failed(super::reach_error(&n, e, &limits).to_string()),
    };
    Explainer::new(domain, &n, &r).run()
}

struct Explainer<'a> {
    domain: &'a Domain,
    n: &'a Normalized,
    r: &'a Reach,
    /// Schema name → normalised action indices (the goal action under GOAL_ACTION).
    by_schema: Map<String, Vec<usize>>,
    /// Predicate → schemas with an add effect on it.
    adders: Map<u32, BTreeSet<String>>,
    blocked: Map<String, BlockedAction>,
    /// Blamed literals per blocked schema, as (predicate, literal) for chaining.
    blamed_preds: Map<String, Vec<u32>>,
}

impl<'a> Explainer<'a> {
    fn new(domain: &'a Domain, n: &'a Normalized, r: &'a Reach) -> Self {
        let mut by_schema: Map<String, Vec<usize>> = Map::default();
        let mut adders: Map<u32, BTreeSet<String>> = Map::default();
        for (i, a) in n.actions.iter().enumerate() {
            by_schema.entry(a.schema.clone()).or_default().push(i);
            for e in &a.effects {
                if e.add {
                    adders.entry(e.atom.pred).or_default().insert(a.schema.clone());
                }
            }
        }
        Explainer {
            domain,
            n,
            r,
            by_schema,
            adders,
            blocked: Map::default(),
            blamed_preds: Map::default(),
        }
    }

    fn pred_name(&self, p: u32) -> &str {
        &self.n.predicates[p as usize]
    }

    fn run(mut self) -> Explanation {
        self.find_blocked_schemas();
        let (unreachable_goals, goal_preds) = self.unreachable_goals();
        let relaxed_reachable = unreachable_goals.is_empty();

        // Root causes behind the goals, and the schemas on those chains.
        let mut root_causes = BTreeSet::new();
        let mut on_path: Vec<String> = Vec::new();
        let mut visited = Set::default();
        for &p in &goal_preds {
            self.roots_of_pred(p, &mut visited, &mut root_causes, &mut on_path);
        }
        let (unachievable_predicates, undeletable_predicates) = self.predicate_infos();

        // Blocked actions: those on the goal's blame chains first, then the rest by name.
        let mut blocked_actions = Vec::new();
        for s in &on_path {
            if let Some(b) = self.blocked.remove(s) {
                blocked_actions.push(b);
            }
        }
        let mut rest: Vec<BlockedAction> = self.blocked.into_values().collect();
        rest.sort_by(|a, b| a.action.cmp(&b.action));
        blocked_actions.extend(rest);

        let root_causes: Vec<String> = root_causes.into_iter().collect();
        let summary = summary(&unreachable_goals, &root_causes, &blocked_actions, &on_path);
        Explanation {
            relaxed_reachable,
            unreachable_goals,
            unachievable_predicates,
            undeletable_predicates,
            blocked_actions,
            root_causes,
            summary,
            error: None,
        }
    }

    /// Records every schema (and the internal goal action) with no reachable instance, with
    /// its blamed preconditions and root causes.
    fn find_blocked_schemas(&mut self) {
        let mut schemas: Vec<String> =
            self.domain.actions.iter().map(|a| a.name.text.clone()).collect();
        if self.by_schema.contains_key(GOAL_ACTION) {
            schemas.push(GOAL_ACTION.to_string());
        }
        for s in &schemas {
            let idx = self.by_schema.get(s).cloned().unwrap_or_default();
            if idx.iter().all(|&i| self.r.instances[i].is_empty()) {
                let (blamed, preds, reason_parts) = self.blame(&idx);
                self.blamed_preds.insert(s.clone(), preds);
                self.blocked.insert(
                    s.clone(),
                    BlockedAction {
                        action: s.clone(),
                        blamed_preconditions: blamed,
                        reason: reason_parts,
                        root_causes: Vec::new(),
                    },
                );
            }
        }
        let names: Vec<String> = self.blocked.keys().cloned().collect();
        for s in names {
            let roots = self.roots_of_schema(&s, &mut Set::default());
            if let Some(b) = self.blocked.get_mut(&s) {
                b.root_causes = roots.into_iter().collect();
            }
        }
    }

    /// The goal atoms that are not relaxed-reachable (sorted), and their predicates.
    fn unreachable_goals(&self) -> (Vec<String>, Vec<u32>) {
        let mut unreachable_goals = Vec::new();
        let mut goal_preds: Vec<u32> = Vec::new();
        match &self.n.goal {
            NormGoal::False => unreachable_goals.push("(or)".to_string()),
            NormGoal::Literals(lits) => {
                for (atom, positive) in lits {
                    let Some(args) = ground_args(atom, &[]) else { continue };
                    let holds_possible = if *positive {
                        self.r.store.contains(atom.pred, &args)
                    } else {
                        !(self.r.is_static[atom.pred as usize]
                            && self.r.store.contains(atom.pred, &args))
                    };
                    if !holds_possible {
                        let name = self.n.atom_name(atom.pred, &args);
                        unreachable_goals.push(if *positive {
                            name
                        } else {
                            format!("(not {name})")
                        });
                        goal_preds.push(atom.pred);
                    }
                }
            }
            NormGoal::Compiled => {
                if let Some(gp) = self.n.goal_predicate {
                    if !self.r.store.contains(gp, &[]) {
                        for &i in self.by_schema.get(GOAL_ACTION).into_iter().flatten() {
                            for l in &self.n.actions[i].pre.lits {
                                if let Some(args) = ground_args(&l.atom, &[]) {
                                    if l.positive && !self.r.store.contains(l.atom.pred, &args) {
                                        unreachable_goals
                                            .push(self.n.atom_name(l.atom.pred, &args));
                                        goal_preds.push(l.atom.pred);
                                    }
                                }
                            }
                        }
                        if unreachable_goals.is_empty() {
                            unreachable_goals.push("(goal formula)".to_string());
                        }
                        goal_preds.extend(
                            self.blamed_preds.get(GOAL_ACTION).cloned().unwrap_or_default(),
                        );
                    }
                }
            }
        }
        unreachable_goals.sort();
        unreachable_goals.dedup();
        (unreachable_goals, goal_preds)
    }

    /// Predicates never added (with their initial atoms and the schemas needing them) and
    /// predicates never deleted, each sorted by name.
    fn predicate_infos(&self) -> (Vec<PredicateInfo>, Vec<String>) {
        let mut init_count: Map<u32, usize> = Map::default();
        for (p, rel) in self.r.store.rels.iter().enumerate() {
            init_count.insert(p as u32, rel.len());
        }
        let mut needed_by: Map<u32, BTreeSet<String>> = Map::default();
        let mut deleted: Set<u32> = Set::default();
        for a in &self.n.actions {
            if a.schema_index.is_none() {
                continue;
            }
            for l in &a.pre.lits {
                if l.positive && !self.n.is_type_pred(l.atom.pred) {
                    needed_by.entry(l.atom.pred).or_default().insert(a.schema.clone());
                }
            }
            for e in &a.effects {
                if !e.add {
                    deleted.insert(e.atom.pred);
                }
            }
        }
        let mut unachievable_predicates = Vec::new();
        let mut undeletable_predicates = Vec::new();
        for (pi, name) in self.n.predicates.iter().enumerate() {
            let p = pi as u32;
            if self.n.is_type_pred(p) || Some(p) == self.n.goal_predicate {
                continue;
            }
            if !self.r.ever_added[pi] {
                unachievable_predicates.push(PredicateInfo {
                    predicate: name.clone(),
                    // Never added, so every atom in the store came from the initial state.
                    init_atoms: init_count.get(&p).copied().unwrap_or(0),
                    needed_by: needed_by
                        .get(&p)
                        .map(|s| s.iter().cloned().collect())
                        .unwrap_or_default(),
                });
            }
            if !deleted.contains(&p) {
                undeletable_predicates.push(name.clone());
            }
        }
        unachievable_predicates.sort_by(|a, b| a.predicate.cmp(&b.predicate));
        undeletable_predicates.sort();
        (unachievable_predicates, undeletable_predicates)
    }

    /// Blamed literals (texts), their predicates, and the reason, over all disjuncts.
    fn blame(&self, idx: &[usize]) -> (Vec<String>, Vec<u32>, String) {
        let mut texts: Vec<String> = Vec::new();
        let mut preds: Vec<u32> = Vec::new();
        let mut reasons: Vec<String> = Vec::new();
        if idx.is_empty() {
            return (texts, preds, "its precondition is unsatisfiable (false)".into());
        }
        for &i in idx {
            let a = &self.n.actions[i];
            let mus = self.minimal_unsat(a);
            if mus.is_empty() {
                reasons.push("its precondition is contradictory".into());
                continue;
            }
            let lits: Vec<&NLit> = mus.iter().map(|&k| &a.pre.lits[k]).collect();
            if lits.len() == 1 {
                reasons.push(self.lit_reason(lits[0]));
            } else {
                reasons.push(format!(
                    "no reachable atoms satisfy {} together",
                    lits.iter().map(|l| l.text.as_str()).collect::<Vec<_>>().join(" and ")
                ));
            }
            for l in lits {
                if !texts.contains(&l.text) {
                    texts.push(l.text.clone());
                }
                if l.positive && !self.n.is_type_pred(l.atom.pred) && !preds.contains(&l.atom.pred)
                {
                    preds.push(l.atom.pred);
                }
            }
        }
        reasons.dedup();
        (texts, preds, reasons.join("; "))
    }

    fn lit_reason(&self, l: &NLit) -> String {
        let p = l.atom.pred;
        let name = self.pred_name(p);
        if self.n.is_type_pred(p) {
            return format!("{}: there is no object of that type", l.text);
        }
        if !l.positive {
            return format!("{} is false for every candidate: {} never changes", l.text, name);
        }
        let init_n = self.r.store.rels.get(p as usize).map_or(0, |r| r.len());
        match self.adders.get(&p) {
            None if init_n == 0 => format!(
                "{} never holds: no action adds {} and the initial state has no {} atom",
                l.text, name, name
            ),
            None => format!(
                "{} never holds: no action adds {} and none of its {} initial atom(s) match",
                l.text, name, init_n
            ),
            Some(adders) => {
                let blocked: Vec<&String> =
                    adders.iter().filter(|s| self.blocked_schema(s)).collect();
                let list = adders.iter().cloned().collect::<Vec<_>>().join(", ");
                if blocked.len() == adders.len() {
                    format!(
                        "{} never holds: {} is only added by {}, which never become(s) applicable",
                        l.text, name, list
                    )
                } else {
                    format!(
                        "{} never holds: {} is added by {}, but never with matching arguments",
                        l.text, name, list
                    )
                }
            }
        }
    }

    fn blocked_schema(&self, s: &str) -> bool {
        self.by_schema.get(s).is_some_and(|idx| idx.iter().all(|&i| self.r.instances[i].is_empty()))
    }

    /// Indices of a minimal set of precondition literals that is unsatisfiable in the relaxed
    /// reachable atoms (deletion-based; type literals are tried first so real preconditions
    /// get the blame).
    fn minimal_unsat(&self, a: &NormAction) -> Vec<usize> {
        let relevant: Vec<usize> = (0..a.pre.lits.len())
            .filter(|&k| {
                let l = &a.pre.lits[k];
                l.positive || self.r.is_static[l.atom.pred as usize]
            })
            .collect();
        let mut order: Vec<usize> = relevant.clone();
        order.sort_by_key(|&k| {
            let l = &a.pre.lits[k];
            (
                if self.n.is_type_pred(l.atom.pred) {
                    0
                } else if !l.positive {
                    1
                } else {
                    2
                },
                k,
            )
        });
        let mut keep: Vec<usize> = relevant;
        for k in order {
            let trial: Vec<usize> = keep.iter().copied().filter(|&x| x != k).collect();
            if !self.satisfiable(a, &trial) {
                keep = trial;
            }
        }
        keep
    }

    fn satisfiable(&self, a: &NormAction, lits: &[usize]) -> bool {
        let q =
            Query::new(lits.iter().map(|&k| &a.pre.lits[k]), &a.pre.constraints, &self.r.is_static);
        let mut binding = vec![UNBOUND; a.num_vars as usize];
        let mut found = false;
        q.run(&self.r.store, &mut binding, None, &mut |_| {
            found = true;
            false
        });
        found
    }

    fn roots_of_schema(&self, s: &str, visited: &mut Set<String>) -> BTreeSet<String> {
        let mut out = BTreeSet::new();
        let mut path = Vec::new();
        let mut vp = Set::default();
        if !visited.insert(s.to_string()) {
            return out;
        }
        for &p in self.blamed_preds.get(s).into_iter().flatten() {
            self.roots_of_pred(p, &mut vp, &mut out, &mut path);
        }
        out
    }

    /// Follows predicate `p` back through blocked adders to predicates nothing adds.
    fn roots_of_pred(
        &self,
        p: u32,
        visited: &mut Set<u32>,
        roots: &mut BTreeSet<String>,
        path: &mut Vec<String>,
    ) {
        if !visited.insert(p) {
            return;
        }
        match self.adders.get(&p) {
            None => {
                roots.insert(self.pred_name(p).to_string());
            }
            Some(adders) => {
                for s in adders {
                    if self.blamed_preds.contains_key(s) {
                        if !path.contains(s) {
                            path.push(s.clone());
                        }
                        for &q in self.blamed_preds.get(s).into_iter().flatten() {
                            self.roots_of_pred(q, visited, roots, path);
                        }
                    }
                }
            }
        }
    }
}

/// The one-paragraph summary: the unreachable goals and the blame chain to the root causes.
fn summary(
    unreachable_goals: &[String],
    root_causes: &[String],
    blocked_actions: &[BlockedAction],
    on_path: &[String],
) -> String {
    if unreachable_goals.is_empty() {
        return "All goal atoms are relaxed-reachable: if the task is unsolvable, it is because of delete effects (mutual exclusions), and only exhaustive search can prove it.".to_string();
    }
    let mut s = format!(
        "Unsolvable: {} goal atom(s) cannot be reached even ignoring delete effects: {}.",
        unreachable_goals.len(),
        unreachable_goals.join(" ")
    );
    if !root_causes.is_empty() {
        let chain: Vec<String> = blocked_actions
            .iter()
            .take_while(|b| on_path.contains(&b.action))
            .map(|b| format!("{} needs {}", b.action, b.blamed_preconditions.join(" ")))
            .collect();
        s.push_str(&format!(" Root cause: no action adds {}", root_causes.join(", ")));
        if !chain.is_empty() {
            s.push_str(&format!(" ({})", chain.join("; ")));
        }
        s.push('.');
    }
    s
}
