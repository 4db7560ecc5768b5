//! Instantiation: the reachable action instances of the fixpoint become operators over fact
//! ids (static literals folded away, residual formulas multiplied out per instance, costs
//! resolved, negative literals compiled into complementary facts `(not (p a))`, add-wins
//! normalisation), as Fast Downward's `instantiate.py` with its translation to facts.

use std::collections::BTreeMap;

use super::normalize::{self, Arg, Constraint, CostTerm, NLit, NormGoal, Normalized, F};
use super::reach::{ground_args, Query, Reach, UNBOUND};
use super::simplify::{remove_dominated, simplify_redundant};
use super::{sort_dedup, sorted, GroundError, GroundLimits, Map, Set, MAX_COMPLEMENT_EFFECTS};
use crate::pddl::ast::{InitItem, Problem};
use crate::task::{CondEffect, FactId, Operator, Task};

type AtomId = u32;

/// A literal over atom ids: `(atom, positive)`.
type Lit = (AtomId, bool);

#[derive(Clone, Debug, Default)]
struct ProtoCond {
    cond: Vec<Lit>,
    add: Vec<AtomId>,
    del: Vec<AtomId>,
}

#[derive(Clone, Debug)]
struct ProtoOp {
    name: String,
    schema: u32,
    args: Vec<u32>,
    pre: Vec<Lit>,
    add: Vec<AtomId>,
    del: Vec<AtomId>,
    conds: Vec<ProtoCond>,
    cost: u64,
    internal: bool,
}

/// A condition literal under a binding.
enum LitValue {
    /// It holds in every state (a true static atom, or the negation of an unreachable one).
    Always,
    /// It holds in no state, so the instance or effect is dropped.
    Never,
    Lit(Lit),
}

/// Turns the fixpoint's reachable action instances into operators over fact ids.
pub(super) struct Instantiator<'a> {
    n: &'a Normalized,
    r: &'a Reach,
    init: &'a [(u32, Vec<u32>)],
    general_cost: bool,
    atoms: Vec<(u32, Box<[u32]>)>,
    /// Per predicate: arguments → atom id.
    atom_index: Vec<Map<Box<[u32]>, AtomId>>,
    /// Atoms whose complement is needed.
    negated: Set<AtomId>,
    /// Facts nothing can achieve (unreachable goal atoms).
    extra_goal_facts: Vec<String>,
    functions: Map<(String, Vec<u32>), i64>,
}

impl<'a> Instantiator<'a> {
    pub(super) fn new(
        n: &'a Normalized,
        r: &'a Reach,
        problem: &'a Problem,
        init: &'a [(u32, Vec<u32>)],
        general_cost: bool,
    ) -> Self {
        let mut functions = Map::default();
        for i in &problem.init {
            if let InitItem::Assign { function, value, .. } = i {
                let args: Option<Vec<u32>> = function
                    .args
                    .iter()
                    .map(|t| n.object_index.get(t.name().as_str()).copied())
                    .collect();
                if let Some(args) = args {
                    functions.insert((function.name.text.clone(), args), *value);
                }
            }
        }
        let mut atoms = Vec::new();
        let mut atom_index: Vec<Map<Box<[u32]>, AtomId>> = vec![Map::default(); r.store.rels.len()];
        for (p, rel) in r.store.rels.iter().enumerate() {
            if r.is_static[p] {
                continue;
            }
            for t in &rel.tuples {
                let id = atoms.len() as AtomId;
                atoms.push((p as u32, t.clone()));
                atom_index[p].insert(t.clone(), id);
            }
        }
        Instantiator {
            n,
            r,
            init,
            general_cost,
            atoms,
            atom_index,
            negated: Set::default(),
            extra_goal_facts: Vec::new(),
            functions,
        }
    }

    fn atom_id(&self, pred: u32, args: &[u32]) -> Option<AtomId> {
        self.atom_index.get(pred as usize).and_then(|m| m.get(args)).copied()
    }

    /// A condition literal under a binding: always true (static, or a negated atom that is
    /// never true), never true, or a literal over a reachable fluent atom.
    fn lit(&self, l: &NLit, binding: &[u32]) -> LitValue {
        let Some(args) = ground_args(&l.atom, binding) else {
            return LitValue::Always;
        };
        if self.r.is_static[l.atom.pred as usize] {
            let holds = self.r.store.contains(l.atom.pred, &args) == l.positive;
            return if holds { LitValue::Always } else { LitValue::Never };
        }
        match self.atom_id(l.atom.pred, &args) {
            Some(id) => LitValue::Lit((id, l.positive)),
            None if l.positive => LitValue::Never,
            None => LitValue::Always,
        }
    }

    pub(super) fn run(mut self, limits: &GroundLimits) -> Result<Task, GroundError> {
        let mut ops = Vec::new();
        for (ai, a) in self.n.actions.iter().enumerate() {
            for (i, binding) in self.r.instances[ai].iter().enumerate() {
                if i % 4096 == 4095 && limits.expired() {
                    return Err(GroundError::TimeLimit);
                }
                let extras = match &a.residual {
                    None => vec![Vec::new()],
                    Some(f) => self.residual(f, binding, &a.schema)?,
                };
                for extra in extras {
                    if let Some(op) = self.instantiate(ai as u32, a, binding, &extra)? {
                        ops.push(op);
                    }
                }
            }
        }
        let goal_lits = self.goal_lits();
        for op in &ops {
            for &(a, pos) in op.pre.iter().chain(op.conds.iter().flat_map(|c| c.cond.iter())) {
                if !pos {
                    self.negated.insert(a);
                }
            }
        }
        for &(a, pos) in &goal_lits {
            if !pos {
                self.negated.insert(a);
            }
        }
        // Complements needed to resolve add/delete conflicts may need further complements.
        loop {
            let mut needed = Vec::new();
            for op in &ops {
                for a in touched(op) {
                    if self.negated.contains(&a) {
                        let (_, need) = complement_effects(op, a)?;
                        needed.extend(need.into_iter().filter(|x| !self.negated.contains(x)));
                    }
                }
            }
            if needed.is_empty() {
                break;
            }
            self.negated.extend(needed);
        }
        self.build(ops, goal_lits)
    }

    /// The disjuncts of a residual formula under a binding (empty: it never holds).
    fn residual(&self, f: &F, binding: &[u32], what: &str) -> Result<Vec<Vec<Lit>>, GroundError> {
        let mut b = binding.to_vec();
        let g = self.eval(f, &mut b);
        g_dnf(g).map_err(|n| GroundError::DnfTooLarge {
            action: what.to_string(),
            disjuncts: n,
            limit: normalize::MAX_DISJUNCTS,
        })
    }

    /// Simplifies a formula under a binding: static literals and equalities decided,
    /// existentials expanded over their type's objects.
    fn eval(&self, f: &F, binding: &mut Vec<u32>) -> G {
        match f {
            F::True => G::True,
            F::False => G::False,
            F::Lit(l) => match self.lit(l, binding) {
                LitValue::Lit(x) => G::Lit(x),
                LitValue::Always => G::True,
                LitValue::Never => G::False,
            },
            F::Cons(c) => {
                let v = |a: Arg| match a {
                    Arg::Obj(o) => o,
                    Arg::Var(v) => binding.get(v as usize).copied().unwrap_or(UNBOUND),
                };
                let (x, y, eq) = match *c {
                    Constraint::Eq(a, b) => (v(a), v(b), true),
                    Constraint::Neq(a, b) => (v(a), v(b), false),
                };
                if (x == y) == eq {
                    G::True
                } else {
                    G::False
                }
            }
            F::And(fs) => {
                let mut parts = Vec::new();
                for x in fs {
                    match self.eval(x, binding) {
                        G::True => {}
                        G::False => return G::False,
                        g => parts.push(g),
                    }
                }
                if parts.is_empty() {
                    G::True
                } else {
                    G::And(parts)
                }
            }
            F::Or(fs) => {
                let mut parts = Vec::new();
                for x in fs {
                    match self.eval(x, binding) {
                        G::False => {}
                        G::True => return G::True,
                        g => parts.push(g),
                    }
                }
                if parts.is_empty() {
                    G::False
                } else {
                    G::Or(parts)
                }
            }
            F::Exists(vars, body) => {
                let mut parts = Vec::new();
                let holds = self.eval_exists(vars, body, binding, &mut parts);
                for &(v, _) in vars {
                    if let Some(x) = binding.get_mut(v as usize) {
                        *x = UNBOUND;
                    }
                }
                if holds {
                    G::True
                } else if parts.is_empty() {
                    G::False
                } else {
                    G::Or(parts)
                }
            }
        }
    }

    /// Expands an existential; true when some instance is trivially true.
    fn eval_exists(
        &self,
        vars: &[(u32, u32)],
        body: &F,
        binding: &mut Vec<u32>,
        out: &mut Vec<G>,
    ) -> bool {
        let Some(((v, tp), rest)) = vars.split_first() else {
            match self.eval(body, binding) {
                G::True => return true,
                G::False => {}
                g => out.push(g),
            }
            return false;
        };
        let objs = self.n.type_objects.get(tp).map(|v| v.as_slice()).unwrap_or(&[]);
        for &o in objs {
            if let Some(x) = binding.get_mut(*v as usize) {
                *x = o;
            }
            if self.eval_exists(rest, body, binding, out) {
                return true;
            }
        }
        false
    }

    fn instantiate(
        &self,
        schema: u32,
        a: &normalize::NormAction,
        binding: &[u32],
        extra_pre: &[Lit],
    ) -> Result<Option<ProtoOp>, GroundError> {
        let args: Vec<u32> =
            a.params.iter().map(|&v| binding.get(v as usize).copied().unwrap_or(UNBOUND)).collect();
        let mut name = String::from("(");
        name.push_str(&a.schema);
        for &o in &args {
            name.push(' ');
            name.push_str(self.n.objects.get(o as usize).map_or("?", |s| s.as_str()));
        }
        name.push(')');
        let mut pre = Vec::new();
        for l in &a.pre.lits {
            match self.lit(l, binding) {
                LitValue::Lit(x) => pre.push(x),
                LitValue::Always => {}
                LitValue::Never => return Ok(None),
            }
        }
        pre.extend_from_slice(extra_pre);
        pre.sort_unstable();
        pre.dedup();
        if pre.windows(2).any(|w| w[0].0 == w[1].0) {
            return Ok(None); // p and (not p)
        }
        let cost = self.cost(a, binding, &name)?;
        let mut op = ProtoOp {
            name,
            schema,
            args,
            pre,
            add: Vec::new(),
            del: Vec::new(),
            conds: Vec::new(),
            cost,
            internal: a.internal,
        };
        let mut conds: BTreeMap<Vec<Lit>, ProtoCond> = BTreeMap::new();
        for e in &a.effects {
            if e.is_simple() {
                if let Some(args) = ground_args(&e.atom, binding) {
                    if let Some(id) = self.atom_id(e.atom.pred, &args) {
                        if e.add {
                            op.add.push(id);
                        } else {
                            op.del.push(id);
                        }
                    }
                }
                continue;
            }
            let q = Query::new(&e.cond.lits, &e.cond.constraints, &self.r.is_static);
            let mut b = binding.to_vec();
            for &v in &e.vars {
                if let Some(x) = b.get_mut(v as usize) {
                    *x = UNBOUND;
                }
            }
            let mut found: Vec<Vec<u32>> = Vec::new();
            q.run(&self.r.store, &mut b, None, &mut |full| {
                found.push(full.to_vec());
                true
            });
            for full in found {
                let Some(args) = ground_args(&e.atom, &full) else { continue };
                let Some(id) = self.atom_id(e.atom.pred, &args) else { continue };
                let mut c = Vec::new();
                let mut possible = true;
                for l in &e.cond.lits {
                    match self.lit(l, &full) {
                        LitValue::Lit(x) => c.push(x),
                        LitValue::Always => {}
                        LitValue::Never => {
                            possible = false;
                            break;
                        }
                    }
                }
                if !possible {
                    continue;
                }
                let variants = match &e.residual {
                    None => vec![c],
                    Some(f) => self
                        .residual(f, &full, &a.schema)?
                        .into_iter()
                        .map(|d| c.iter().copied().chain(d).collect())
                        .collect(),
                };
                for c in variants {
                    self.add_effect(&mut op, &mut conds, c, e.add, id);
                }
            }
        }
        sort_dedup(&mut op.add);

        sort_dedup(&mut op.del);
        op.del.retain(|x| op.add.binary_search(x).is_err());
        for (_, mut pc) in conds {
            sort_dedup(&mut pc.add);
            sort_dedup(&mut pc.del);
            pc.add.retain(|x| op.add.binary_search(x).is_err());
            pc.del.retain(|x| op.add.binary_search(x).is_err() && pc.add.binary_search(x).is_err());
            if !pc.add.is_empty() || !pc.del.is_empty() {
                op.conds.push(pc);
            }
        }
        Ok(Some(op))
    }

    /// Adds one ground effect under condition `c` (simplified against the precondition).
    fn add_effect(
        &self,
        op: &mut ProtoOp,
        conds: &mut BTreeMap<Vec<Lit>, ProtoCond>,
        mut c: Vec<Lit>,
        add: bool,
        id: AtomId,
    ) {
        // Literals implied by the precondition are dropped; contradicted ones kill it.
        c.retain(|x| op.pre.binary_search(x).is_err());
        if c.iter().any(|&(a, p)| op.pre.binary_search(&(a, !p)).is_ok()) {
            return;
        }
        c.sort_unstable();
        c.dedup();
        if c.windows(2).any(|w| w[0].0 == w[1].0) {
            return;
        }
        if c.is_empty() {
            if add {
                op.add.push(id);
            } else {
                op.del.push(id);
            }
        } else {
            let pc = conds
                .entry(c.clone())
                .or_insert_with(|| ProtoCond { cond: c, ..Default::default() });
            if add {
                pc.add.push(id);
            } else {
                pc.del.push(id);
            }
        }
    }

    fn cost(
        &self,
        a: &normalize::NormAction,
        binding: &[u32],
        name: &str,
    ) -> Result<u64, GroundError> {
        if a.schema_index.is_none() {
            return Ok(0);
        }
        if !self.general_cost {
            return Ok(if a.internal { 0 } else { 1 });
        }
        let mut total: i64 = 0;
        for t in &a.cost {
            let v = match t {
                CostTerm::Const(c) => *c,
                CostTerm::Func { name: f, args } => {
                    let objs: Vec<u32> = args
                        .iter()
                        .map(|x| match *x {
                            Arg::Obj(o) => o,
                            Arg::Var(v) => binding.get(v as usize).copied().unwrap_or(UNBOUND),
                        })
                        .collect();
                    match self.functions.get(&(f.clone(), objs.clone())) {
                        Some(&v) => v,
                        None => {
                            let mut fname = format!("({f}");
                            for o in objs {
                                fname.push(' ');
                                fname.push_str(self.n.objects.get(o as usize).map_or("?", |s| s));
                            }
                            fname.push(')');
                            return Err(GroundError::UndefinedFunctionValue {
                                function: fname,
                                operator: name.to_string(),
                            });
                        }
                    }
                }
            };
            total = total.saturating_add(v);
        }
        if total < 0 {
            return Err(GroundError::NegativeCost { operator: name.to_string(), cost: total });
        }
        Ok(total as u64)
    }

    /// The goal as literals over atoms; unreachable parts become `extra_goal_facts`.
    fn goal_lits(&mut self) -> Vec<Lit> {
        let mut out = Vec::new();
        match &self.n.goal {
            NormGoal::False => self.extra_goal_facts.push("(goal@unreachable)".to_string()),
            NormGoal::Compiled => {
                if let Some(gp) = self.n.goal_predicate {
                    match self.atom_id(gp, &[]) {
                        Some(id) => out.push((id, true)),
                        None => self.extra_goal_facts.push(self.n.atom_name(gp, &[])),
                    }
                }
            }
            NormGoal::Literals(lits) => {
                for (atom, positive) in lits {
                    let Some(args) = ground_args(atom, &[]) else { continue };
                    let name = self.n.atom_name(atom.pred, &args);
                    if self.r.is_static[atom.pred as usize] {
                        if self.r.store.contains(atom.pred, &args) != *positive {
                            self.extra_goal_facts.push(if *positive {
                                name
                            } else {
                                format!("(not {name})")
                            });
                        }
                        continue;
                    }
                    match self.atom_id(atom.pred, &args) {
                        Some(id) => out.push((id, *positive)),
                        None if *positive => self.extra_goal_facts.push(name),
                        None => {}
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    fn build(self, ops: Vec<ProtoOp>, goal_lits: Vec<Lit>) -> Result<Task, GroundError> {
        // Fact ids: atoms sorted by name, then complements sorted by name, then extras.
        let names: Vec<String> =
            self.atoms.iter().map(|(p, args)| self.n.atom_name(*p, args)).collect();
        let mut order: Vec<AtomId> = (0..self.atoms.len() as AtomId).collect();
        order.sort_by(|&a, &b| names[a as usize].cmp(&names[b as usize]));
        let mut pos_fact = vec![0 as FactId; self.atoms.len()];
        let mut facts = Vec::with_capacity(self.atoms.len() + self.negated.len());
        for &a in &order {
            pos_fact[a as usize] = facts.len() as FactId;
            facts.push(names[a as usize].clone());
        }
        let mut neg_fact: Map<AtomId, FactId> = Map::default();
        let mut negs: Vec<AtomId> = self.negated.iter().copied().collect();
        negs.sort_by(|&a, &b| names[a as usize].cmp(&names[b as usize]));
        for a in negs {
            neg_fact.insert(a, facts.len() as FactId);
            facts.push(format!("(not {})", names[a as usize]));
        }
        // complement[f] = the fact that is true exactly when f is false, where one exists.
        let mut complement: Vec<Option<FactId>> = vec![None; facts.len()];
        for (&a, &nf) in &neg_fact {
            complement[pos_fact[a as usize] as usize] = Some(nf);
            complement[nf as usize] = Some(pos_fact[a as usize]);
        }
        let fact = |(a, pos): Lit| -> FactId {
            if pos {
                pos_fact[a as usize]
            } else {
                neg_fact.get(&a).copied().unwrap_or(pos_fact[a as usize])
            }
        };
        let mut goal: Vec<FactId> = goal_lits.iter().map(|&l| fact(l)).collect();
        let mut extra = self.extra_goal_facts.clone();
        extra.sort();
        extra.dedup();
        for e in extra {
            goal.push(facts.len() as FactId);
            facts.push(e);
        }
        goal.sort_unstable();
        goal.dedup();

        let mut init_atoms: Set<AtomId> = Set::default();
        for (p, args) in self.init {
            if let Some(id) = self.atom_id(*p, args) {
                init_atoms.insert(id);
            }
        }
        let mut init: Vec<FactId> = init_atoms.iter().map(|&a| pos_fact[a as usize]).collect();
        for (&a, &f) in &neg_fact {
            if !init_atoms.contains(&a) {
                init.push(f);
            }
        }
        init.sort_unstable();

        let mut operators = Vec::with_capacity(ops.len());
        for op in ops {
            let mut o = Operator {
                name: op.name.clone(),
                schema: op.schema,
                args: op.args.clone(),
                pre: op.pre.iter().map(|&l| fact(l)).collect(),
                add: op.add.iter().map(|&a| pos_fact[a as usize]).collect(),
                del: op.del.iter().map(|&a| pos_fact[a as usize]).collect(),
                cond_effects: Vec::new(),
                cost: op.cost,
                internal: op.internal,
            };
            let mut conds: BTreeMap<Vec<FactId>, CondEffect> = BTreeMap::new();
            for c in &op.conds {
                let key: Vec<FactId> = sorted(c.cond.iter().map(|&l| fact(l)).collect());
                let ce = conds
                    .entry(key.clone())
                    .or_insert_with(|| CondEffect { condition: key, ..Default::default() });
                ce.add.extend(c.add.iter().map(|&a| pos_fact[a as usize]));
                ce.del.extend(c.del.iter().map(|&a| pos_fact[a as usize]));
            }
            for a in touched(&op) {
                let Some(&nf) = neg_fact.get(&a) else { continue };
                let (effects, _) = complement_effects(&op, a)?;
                for (cond, add) in effects {
                    let key: Vec<FactId> = sorted(cond.iter().map(|&l| fact(l)).collect());
                    if key.is_empty() {
                        if add {
                            o.add.push(nf);
                        } else {
                            o.del.push(nf);
                        }
                        continue;
                    }
                    let ce = conds
                        .entry(key.clone())
                        .or_insert_with(|| CondEffect { condition: key, ..Default::default() });
                    if add {
                        ce.add.push(nf);
                    } else {
                        ce.del.push(nf);
                    }
                }
            }
            o.pre = sorted(o.pre);
            o.add = sorted(o.add);
            o.del = sorted(o.del);
            o.del.retain(|x| o.add.binary_search(x).is_err());
            for (_, mut ce) in conds {
                // Conditions implied by the precondition go; contradicted ones drop the effect.
                ce.condition.retain(|x| o.pre.binary_search(x).is_err());
                ce.add = sorted(ce.add);
                ce.del = sorted(ce.del);
                ce.add.retain(|x| o.add.binary_search(x).is_err());
                ce.del.retain(|x| {
                    o.add.binary_search(x).is_err() && ce.add.binary_search(x).is_err()
                });
                if ce.add.is_empty() && ce.del.is_empty() {
                    continue;
                }
                if ce.condition.is_empty() {
                    // Only reachable via conditions implied by pre: it is unconditional.
                    o.add.extend(ce.add);
                    o.del.extend(ce.del);
                    o.add = sorted(std::mem::take(&mut o.add));
                    o.del = sorted(std::mem::take(&mut o.del));
                    o.del.retain(|x| o.add.binary_search(x).is_err());
                    continue;
                }
                o.cond_effects.push(ce);
            }
            simplify_redundant(&mut o, &complement);
            // An operator that cannot change any state is useless to search.
            if o.add.is_empty() && o.del.is_empty() && o.cond_effects.is_empty() {
                continue;
            }
            operators.push(o);
        }
        remove_dominated(&mut operators);
        Ok(Task {
            facts,
            operators,
            init,
            goal,
            general_cost: self.general_cost,
            schemas: self.n.actions.iter().map(|a| a.schema.clone()).collect(),
            objects: self.n.objects.clone(),
        })
    }
}

/// Atoms an operator adds or deletes (under any condition).
fn touched(op: &ProtoOp) -> Vec<AtomId> {
    let mut v: Vec<AtomId> = op
        .add
        .iter()
        .chain(op.del.iter())
        .chain(op.conds.iter().flat_map(|c| c.add.iter().chain(c.del.iter())))
        .copied()
        .collect();
    sort_dedup(&mut v);
    v
}

/// One effect on a complementary fact: (condition, true for add / false for delete).
type ComplementEffect = (Vec<Lit>, bool);

/// The effects on the complement `(not p)` of atom `p` for one operator, as (condition, add?).
///
/// `(not p)` must become false whenever `p` is added (condition `A_i` of each add), and true
/// whenever `p` is deleted under `D_j` but no add fires: `D_j ∧ ¬A_1 ∧ … ∧ ¬A_k`, multiplied
/// out by choosing one negated literal from each `A_i`. The second value lists atoms whose
/// complement that needs (positive literals chosen for negation).
fn complement_effects(
    op: &ProtoOp,
    p: AtomId,
) -> Result<(Vec<ComplementEffect>, Vec<AtomId>), GroundError> {
    let empty: Vec<Lit> = Vec::new();
    let mut adds: Vec<&Vec<Lit>> = Vec::new();
    let mut dels: Vec<&Vec<Lit>> = Vec::new();
    if op.add.binary_search(&p).is_ok() {
        adds.push(&empty);
    }
    if op.del.binary_search(&p).is_ok() {
        dels.push(&empty);
    }
    for c in &op.conds {
        if c.add.contains(&p) {
            adds.push(&c.cond);
        }
        if c.del.contains(&p) {
            dels.push(&c.cond);
        }
    }
    let mut out: Vec<(Vec<Lit>, bool)> = adds.iter().map(|a| ((*a).clone(), false)).collect();
    let mut needed = Vec::new();
    for d in dels {
        // Add conditions that can still fail given d.
        let mut open: Vec<Vec<Lit>> = Vec::new();
        let mut blocked = false;
        for a in &adds {
            let rest: Vec<Lit> = a.iter().copied().filter(|l| !d.contains(l)).collect();
            if rest.is_empty() {
                blocked = true; // this add fires whenever d does
                break;
            }
            open.push(rest);
        }
        if blocked {
            continue;
        }
        let mut combos: Vec<Vec<Lit>> = vec![d.clone()];
        for rest in &open {
            let mut next = Vec::new();
            for c in &combos {
                for &(atom, pos) in rest {
                    let neg = (atom, !pos);
                    if c.contains(&(atom, pos)) {
                        continue; // contradiction
                    }
                    if pos {
                        needed.push(atom);
                    }
                    let mut m = c.clone();
                    if !m.contains(&neg) {
                        m.push(neg);
                    }
                    next.push(m);
                }
            }
            if next.len() > MAX_COMPLEMENT_EFFECTS {
                return Err(GroundError::TooLarge {
                    what: format!("the complement effects of `{}`", op.name),
                    limit: MAX_COMPLEMENT_EFFECTS,
                });
            }
            combos = next;
        }
        out.extend(combos.into_iter().map(|c| (c, true)));
    }
    sort_dedup(&mut needed);
    Ok((out, needed))
}

/// A ground formula over atom literals.
enum G {
    And(Vec<G>),
    Or(Vec<G>),
    Lit(Lit),
    True,
    False,
}

/// DNF of a ground formula, contradictory disjuncts dropped; `Err(n)` past the guard.
fn g_dnf(g: G) -> Result<Vec<Vec<Lit>>, usize> {
    let limit = normalize::MAX_DISJUNCTS;
    Ok(match g {
        G::True => vec![Vec::new()],
        G::False => Vec::new(),
        G::Lit(l) => vec![vec![l]],
        G::Or(gs) => {
            let mut out = Vec::new();
            for x in gs {
                out.extend(g_dnf(x)?);
                if out.len() > limit {
                    return Err(out.len());
                }
            }
            out
        }
        G::And(gs) => {
            let mut acc: Vec<Vec<Lit>> = vec![Vec::new()];
            for x in gs {
                let d = g_dnf(x)?;
                let n = acc.len().saturating_mul(d.len());
                if n > limit {
                    return Err(n);
                }
                let mut next = Vec::with_capacity(n);
                for a in &acc {
                    for c in &d {
                        let mut m = a.clone();
                        m.extend(c.iter().copied());
                        m.sort_unstable();
                        m.dedup();
                        if m.windows(2).any(|w| w[0].0 == w[1].0) {
                            continue; // p and (not p)
                        }
                        next.push(m);
                    }
                }
                acc = next;
            }
            acc
        }
    })
}
