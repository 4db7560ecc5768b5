//! Relaxed reachability: a semi-naive Datalog fixpoint over the normalised actions.
//!
//! Every action disjunct is a rule `pre ⇒ action instance`, and every effect that is
//! conditional or has `forall` variables a rule `pre ∧ cond ⇒ added atom`; unconditional
//! adds are produced from the action instance directly. Negative literals over fluent
//! predicates are ignored (relaxation); over static predicates they are checked exactly.
//!
//! Round 0 joins every rule once against the initial facts; afterwards each newly derived fact
//! triggers only the joins in which it takes one body position, so a binding is found when its
//! last fact arrives. The join orders literals greedily (fully bound first, then the smallest
//! candidate list from a per-position index).

use std::hash::BuildHasher;
use std::time::Instant;

use super::normalize::{Arg, Constraint, NAtom, NLit, NormAction, Normalized};
use super::{Map, Set};

/// A per-position index lookup: `(argument position, object)`, or a full scan.
type IndexKey = Option<(usize, u32)>;

/// Value of an unbound variable in a binding.
pub const UNBOUND: u32 = u32::MAX;

/// The ground atoms of one predicate, with a per-argument-position index.
#[derive(Clone, Debug, Default)]
pub struct Relation {
    pub tuples: Vec<Box<[u32]>>,
    set: Set<Box<[u32]>>,
    /// `index[pos][obj]` = tuple indices with `obj` at `pos`.
    index: Vec<Map<u32, Vec<u32>>>,
}

impl Relation {
    fn insert(&mut self, args: &[u32]) -> bool {
        if self.set.contains(args) {
            return false;
        }
        let t: Box<[u32]> = args.into();
        let i = self.tuples.len() as u32;
        if self.index.len() < args.len() {
            self.index.resize_with(args.len(), Map::default);
        }
        for (pos, &o) in args.iter().enumerate() {
            self.index[pos].entry(o).or_default().push(i);
        }
        self.set.insert(t.clone());
        self.tuples.push(t);
        true
    }

    pub fn contains(&self, args: &[u32]) -> bool {
        self.set.contains(args)
    }

    pub fn len(&self) -> usize {
        self.tuples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tuples.is_empty()
    }
}

/// All known ground atoms, by predicate.
#[derive(Clone, Debug, Default)]
pub struct Store {
    pub rels: Vec<Relation>,
}

impl Store {
    pub fn new(num_preds: usize) -> Self {
        Store { rels: vec![Relation::default(); num_preds] }
    }

    pub fn insert(&mut self, pred: u32, args: &[u32]) -> bool {
        self.rels[pred as usize].insert(args)
    }

    pub fn contains(&self, pred: u32, args: &[u32]) -> bool {
        self.rels.get(pred as usize).is_some_and(|r| r.contains(args))
    }
}

/// Grounds `atom` under `binding`; `None` if a variable is unbound.
pub fn ground_args(atom: &NAtom, binding: &[u32]) -> Option<Vec<u32>> {
    atom.args
        .iter()
        .map(|a| match *a {
            Arg::Obj(o) => Some(o),
            Arg::Var(v) => {
                let x = binding.get(v as usize).copied().unwrap_or(UNBOUND);
                (x != UNBOUND).then_some(x)
            }
        })
        .collect()
}

fn arg_value(a: Arg, binding: &[u32]) -> u32 {
    match a {
        Arg::Obj(o) => o,
        Arg::Var(v) => binding.get(v as usize).copied().unwrap_or(UNBOUND),
    }
}

/// A conjunctive query: positive atoms to match, constraints and negated static atoms to
/// check once their variables are bound.
pub struct Query<'a> {
    pub pos: Vec<&'a NAtom>,
    pub constraints: Vec<Constraint>,
    pub neg_static: Vec<&'a NAtom>,
}

impl<'a> Query<'a> {
    /// Builds the query of a conjunction of literals; `is_static` says which predicates never
    /// change (their negative literals are checked, fluent negative ones are relaxed away).
    pub fn new(
        lits: impl IntoIterator<Item = &'a NLit>,
        constraints: impl IntoIterator<Item = &'a Constraint>,
        is_static: &[bool],
    ) -> Self {
        let mut q = Query { pos: Vec::new(), constraints: Vec::new(), neg_static: Vec::new() };
        for l in lits {
            if l.positive {
                q.pos.push(&l.atom);
            } else if is_static.get(l.atom.pred as usize).copied().unwrap_or(false) {
                q.neg_static.push(&l.atom);
            }
        }
        q.constraints.extend(constraints.into_iter().copied());
        q
    }

    /// True when no constraint or negated static atom is violated by `binding` (unbound
    /// parts are not checked).
    fn checks_ok(&self, store: &Store, binding: &[u32]) -> bool {
        for c in &self.constraints {
            let (a, b, eq) = match *c {
                Constraint::Eq(a, b) => (a, b, true),
                Constraint::Neq(a, b) => (a, b, false),
            };
            let (x, y) = (arg_value(a, binding), arg_value(b, binding));
            if x != UNBOUND && y != UNBOUND && (x == y) != eq {
                return false;
            }
        }
        for n in &self.neg_static {
            if let Some(args) = ground_args(n, binding) {
                if store.contains(n.pred, &args) {
                    return false;
                }
            }
        }
        true
    }

    /// Enumerates all extensions of `binding` satisfying the query, skipping position `skip`
    /// (already matched by the caller). `out` returns false to stop early. Returns false if
    /// stopped.
    pub fn run(
        &self,
        store: &Store,
        binding: &mut Vec<u32>,
        skip: Option<usize>,
        out: &mut dyn FnMut(&[u32]) -> bool,
    ) -> bool {
        if !self.checks_ok(store, binding) {
            return true;
        }
        let mut remaining: Vec<usize> = (0..self.pos.len()).filter(|&i| Some(i) != skip).collect();
        self.step(store, binding, &mut remaining, out)
    }

    fn step(
        &self,
        store: &Store,
        binding: &mut Vec<u32>,
        remaining: &mut Vec<usize>,
        out: &mut dyn FnMut(&[u32]) -> bool,
    ) -> bool {
        if remaining.is_empty() {
            return out(binding);
        }
        // Choose the literal with the fewest candidates.
        // (slot in `remaining`, candidate count, index key (position, object))
        let mut best: Option<(usize, usize, IndexKey)> = None;
        for (slot, &li) in remaining.iter().enumerate() {
            let atom = self.pos[li];
            let Some(rel) = store.rels.get(atom.pred as usize) else {
                return true;
            };
            let mut count = rel.len();
            let mut key = None;
            let mut all_bound = true;
            for (pos, &a) in atom.args.iter().enumerate() {
                let v = arg_value(a, binding);
                if v == UNBOUND {
                    all_bound = false;
                    continue;
                }
                let n = rel.index.get(pos).and_then(|m| m.get(&v)).map_or(0, |l| l.len());
                if n < count || key.is_none() {
                    count = n.min(count);
                    key = Some((pos, v));
                }
            }
            if all_bound {
                count = 0;
            }
            if best.is_none_or(|(_, c, _)| count < c) {
                best = Some((slot, count, key));
            }
        }
        let Some((slot, _, key)) = best else {
            return true;
        };
        let li = remaining.swap_remove(slot);
        let atom = self.pos[li];
        let rel = &store.rels[atom.pred as usize];
        let keep_going = if let Some(args) = ground_args(atom, binding) {
            if rel.contains(&args) {
                self.step(store, binding, remaining, out)
            } else {
                true
            }
        } else {
            let candidates: Box<dyn Iterator<Item = u32>> = match key {
                Some((pos, v)) => match rel.index.get(pos).and_then(|m| m.get(&v)) {
                    Some(l) => Box::new(l.iter().copied()),
                    None => Box::new(std::iter::empty()),
                },
                None => Box::new(0..rel.len() as u32),
            };
            let mut cont = true;
            let mut newly: Vec<u32> = Vec::with_capacity(atom.args.len());
            for ti in candidates {
                let tuple = &rel.tuples[ti as usize];
                if unify(atom, tuple, binding, &mut newly) {
                    if self.checks_ok(store, binding) {
                        cont = self.step(store, binding, remaining, out);
                    }
                    for &v in &newly {
                        binding[v as usize] = UNBOUND;
                    }
                }
                newly.clear();
                if !cont {
                    break;
                }
            }
            cont
        };
        remaining.push(li);
        let last = remaining.len() - 1;
        remaining.swap(slot, last);
        keep_going
    }
}

/// Matches `atom` against `tuple`, binding unbound variables (recorded in `newly`). On
/// failure the new bindings are already undone.
pub fn unify(atom: &NAtom, tuple: &[u32], binding: &mut [u32], newly: &mut Vec<u32>) -> bool {
    if atom.args.len() != tuple.len() {
        return false;
    }
    for (a, &o) in atom.args.iter().zip(tuple.iter()) {
        let ok = match *a {
            Arg::Obj(x) => x == o,
            Arg::Var(v) => {
                let slot = &mut binding[v as usize];
                if *slot == UNBOUND {
                    *slot = o;
                    newly.push(v);
                    true
                } else {
                    *slot == o
                }
            }
        };
        if !ok {
            for &v in newly.iter() {
                binding[v as usize] = UNBOUND;
            }
            newly.clear();
            return false;
        }
    }
    true
}

/// Which predicates are static (never in any effect) and which are never added.
pub fn predicate_kinds(n: &Normalized) -> (Vec<bool>, Vec<bool>) {
    let mut added = vec![false; n.predicates.len()];
    let mut deleted = vec![false; n.predicates.len()];
    for a in &n.actions {
        for e in &a.effects {
            if e.add {
                added[e.atom.pred as usize] = true;
            } else {
                deleted[e.atom.pred as usize] = true;
            }
        }
    }
    let is_static = added.iter().zip(&deleted).map(|(a, d)| !a && !d).collect();
    (is_static, added)
}

/// The reachable bindings of one normalised action, in discovery order: a flat array of
/// `stride` variables per instance, deduplicated through a table of instance indices (about
/// 4 × `stride` + 6 bytes per instance, so the instance limit is reached cheaply).
#[derive(Clone, Debug, Default)]
pub struct Instances {
    stride: usize,
    data: Vec<u32>,
    count: usize,
    table: hashbrown::HashTable<u32>,
}

impl Instances {
    fn new(stride: usize) -> Self {
        Instances { stride, ..Instances::default() }
    }

    fn get(&self, i: usize) -> &[u32] {
        &self.data[i * self.stride..(i + 1) * self.stride]
    }

    /// Adds a binding; false when it was already there.
    fn insert(&mut self, binding: &[u32]) -> bool {
        let hasher = foldhash::fast::FixedState::default();
        let hash = hasher.hash_one(binding);
        let (data, stride) = (&self.data, self.stride);
        let slice = |i: u32| &data[i as usize * stride..(i as usize + 1) * stride];
        if self.table.find(hash, |&i| slice(i) == binding).is_some() {
            return false;
        }
        let index = self.count as u32;
        let rehash = |&i: &u32| hasher.hash_one(slice(i));
        self.table.insert_unique(hash, index, rehash);
        self.data.extend_from_slice(binding);
        self.count += 1;
        true
    }

    pub fn len(&self) -> usize {
        self.count
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The bindings in discovery order (full length, `UNBOUND` where unused).
    pub fn iter(&self) -> impl Iterator<Item = &[u32]> + '_ {
        (0..self.count).map(|i| self.get(i))
    }
}

/// A lower bound on the number of bindings of `q` over `store` (exact unless `≠` constraints
/// link groups of variables), found without enumerating the join: the variables split into
/// groups that share no literal or `=` constraint, each group is counted on its own (up to
/// `cap + 1`), and the counts multiply. A `≠` between two single-variable groups removes at
/// most one value of one of them; one touching a larger group makes the bound 0.
fn bindings_lower_bound(q: &Query, nv: usize, store: &Store, cap: u64) -> u64 {
    let mut parent: Vec<usize> = (0..nv).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let vars = |atom: &NAtom| -> Vec<usize> {
        atom.args
            .iter()
            .filter_map(|a| match *a {
                Arg::Var(v) if (v as usize) < nv => Some(v as usize),
                _ => None,
            })
            .collect()
    };
    let union = |parent: &mut Vec<usize>, vs: &[usize]| {
        for w in vs.windows(2) {
            let (a, b) = (find(parent, w[0]), find(parent, w[1]));
            parent[a] = b;
        }
    };
    for atom in q.pos.iter().chain(q.neg_static.iter()) {
        union(&mut parent, &vars(atom));
    }
    let constraint_vars = |c: &Constraint| -> (Vec<usize>, bool) {
        let (a, b, eq) = match *c {
            Constraint::Eq(a, b) => (a, b, true),
            Constraint::Neq(a, b) => (a, b, false),
        };
        let vs = [a, b]
            .iter()
            .filter_map(|x| match *x {
                Arg::Var(v) if (v as usize) < nv => Some(v as usize),
                _ => None,
            })
            .collect();
        (vs, eq)
    };
    for c in &q.constraints {
        if let (vs, true) = constraint_vars(c) {
            union(&mut parent, &vs);
        }
    }
    // Group of each literal and constraint: `usize::MAX` for variable-free ones.
    let group_of = |parent: &mut Vec<usize>, vs: &[usize]| match vs.first() {
        Some(&v) => find(parent, v),
        None => usize::MAX,
    };
    let mut groups: Map<usize, (Query, usize)> = Map::default();
    let mut cross_neq: Vec<(usize, usize)> = Vec::new();
    let new_query = || Query { pos: Vec::new(), constraints: Vec::new(), neg_static: Vec::new() };
    for &atom in &q.pos {
        let g = group_of(&mut parent, &vars(atom));
        groups.entry(g).or_insert_with(|| (new_query(), 0)).0.pos.push(atom);
    }
    for &atom in &q.neg_static {
        let g = group_of(&mut parent, &vars(atom));
        groups.entry(g).or_insert_with(|| (new_query(), 0)).0.neg_static.push(atom);
    }
    for c in &q.constraints {
        let (vs, _) = constraint_vars(c);
        let gs: Vec<usize> = vs.iter().map(|&v| find(&mut parent, v)).collect();
        match gs[..] {
            [a, b] if a != b => cross_neq.push((a, b)),
            _ => {
                let g = gs.first().copied().unwrap_or(usize::MAX);
                groups.entry(g).or_insert_with(|| (new_query(), 0)).0.constraints.push(*c);
            }
        }
    }
    for v in 0..nv {
        let g = find(&mut parent, v);
        if let Some(e) = groups.get_mut(&g) {
            e.1 += 1;
        }
    }
    let mut counts: Map<usize, u64> = Map::default();
    for (&g, (sub, _)) in &groups {
        let mut count = 0u64;
        let mut binding = vec![UNBOUND; nv];
        sub.run(store, &mut binding, None, &mut |_| {
            count += 1;
            count <= cap
        });
        counts.insert(g, count);
    }
    let mut cut: Map<usize, u64> = Map::default();
    for (a, b) in cross_neq {
        for g in [a, b] {
            *cut.entry(g).or_default() += 1;
        }
    }
    let mut bound = 1u64;
    for (g, &count) in &counts {
        let c = match cut.get(g) {
            None => count,
            Some(_) if groups.get(g).is_some_and(|e| e.1 > 1) => 0,
            Some(&k) => count.saturating_sub(k),
        };
        bound = bound.saturating_mul(c);
    }
    bound
}

/// The result of the fixpoint.
pub struct Reach {
    /// Reachable atoms (initial, static and derived).
    pub store: Store,
    /// Per normalised action: the reachable bindings.
    pub instances: Vec<Instances>,
    pub is_static: Vec<bool>,
    pub ever_added: Vec<bool>,
}

/// Bounds on the fixpoint, checked while joins enumerate (never after materialising).
#[derive(Clone, Copy, Debug)]
pub struct ReachLimits {
    /// The most action instances in total.
    pub max_instances: usize,
    /// The most join bindings enumerated in total (rule heads, duplicates included).
    pub max_bindings: u64,
    /// When to give up.
    pub deadline: Option<Instant>,
}

/// Why the fixpoint stopped early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReachError {
    /// Normalised action `action` took the instance count past the limit.
    TooManyInstances { action: usize },
    /// A rule of normalised action `action` took the enumerated bindings past the limit.
    TooManyBindings { action: usize },
    /// The deadline passed.
    Deadline,
}

struct Rule<'a> {
    action: usize,
    /// `None` for the action rule, else the effect whose atom the rule derives.
    effect: Option<usize>,
    query: Query<'a>,
}

/// Receives rule heads during a join: records action instances at once (checking the limits
/// per binding) and collects derived atoms not yet in the store, which are inserted after the
/// join (the join only reads the store).
struct Sink<'a> {
    n: &'a Normalized,
    limits: ReachLimits,
    instances: Vec<Instances>,
    total: usize,
    bindings: u64,
    pending: Vec<(u32, Box<[u32]>)>,
    pending_set: Set<(u32, Box<[u32]>)>,
    error: Option<ReachError>,
}

impl Sink<'_> {
    /// Handles one head; false stops the join (an error is recorded).
    fn accept(&mut self, rule: &Rule, binding: &[u32], store: &Store) -> bool {
        self.bindings += 1;
        if self.bindings > self.limits.max_bindings {
            self.error = Some(ReachError::TooManyBindings { action: rule.action });
            return false;
        }
        if self.bindings % 4096 == 0 && self.limits.deadline.is_some_and(|d| Instant::now() >= d) {
            self.error = Some(ReachError::Deadline);
            return false;
        }
        let a: &NormAction = &self.n.actions[rule.action];
        match rule.effect {
            None => {
                if !self.instances[rule.action].insert(binding) {
                    return true;
                }
                self.total += 1;
                if self.total > self.limits.max_instances {
                    self.error = Some(ReachError::TooManyInstances { action: rule.action });
                    return false;
                }
                for e in &a.effects {
                    if e.add && e.is_simple() {
                        self.derive(e.atom.pred, &e.atom, binding, store);
                    }
                }
            }
            Some(ei) => {
                let e = &a.effects[ei];
                self.derive(e.atom.pred, &e.atom, binding, store);
            }
        }
        true
    }

    fn derive(&mut self, pred: u32, atom: &NAtom, binding: &[u32], store: &Store) {
        let Some(args) = ground_args(atom, binding) else { return };
        if store.contains(pred, &args) {
            return;
        }
        let key = (pred, args.into_boxed_slice());
        if self.pending_set.insert(key.clone()) {
            self.pending.push(key);
        }
    }

    /// Moves the derived atoms into the store and the queue.
    fn flush(&mut self, store: &mut Store, queue: &mut Vec<(u32, Box<[u32]>)>) {
        for (pred, args) in self.pending.drain(..) {
            if store.insert(pred, &args) {
                queue.push((pred, args));
            }
        }
        self.pending_set.clear();
    }
}

/// Runs relaxed reachability from the initial atoms.
pub fn reach(
    n: &Normalized,
    init: &[(u32, Vec<u32>)],
    limits: ReachLimits,
) -> Result<Reach, ReachError> {
    let (is_static, ever_added) = predicate_kinds(n);
    let mut store = Store::new(n.predicates.len());
    for (&p, objs) in &n.type_objects {
        for &o in objs {
            store.insert(p, &[o]);
        }
    }
    for (p, args) in init {
        store.insert(*p, args);
    }
    let mut rules: Vec<Rule> = Vec::new();
    for (ai, a) in n.actions.iter().enumerate() {
        rules.push(Rule {
            action: ai,
            effect: None,
            query: Query::new(&a.pre.lits, &a.pre.constraints, &is_static),
        });
        for (ei, e) in a.effects.iter().enumerate() {
            if e.add && !e.is_simple() {
                rules.push(Rule {
                    action: ai,
                    effect: Some(ei),
                    query: Query::new(
                        a.pre.lits.iter().chain(e.cond.lits.iter()),
                        a.pre.constraints.iter().chain(e.cond.constraints.iter()),
                        &is_static,
                    ),
                });
            }
        }
    }
    let mut triggers: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n.predicates.len()];
    for (ri, r) in rules.iter().enumerate() {
        for (li, atom) in r.query.pos.iter().enumerate() {
            triggers[atom.pred as usize].push((ri, li));
        }
    }
    let mut sink = Sink {
        n,
        limits,
        instances: n.actions.iter().map(|a| Instances::new(a.num_vars as usize)).collect(),
        total: 0,
        bindings: 0,
        pending: Vec::new(),
        pending_set: Set::default(),
        error: None,
    };
    let mut queue: Vec<(u32, Box<[u32]>)> = Vec::new();

    // Round 0: full joins against the initial atoms, each first sized cheaply so that a join
    // past the limits is refused before it is enumerated.
    for r in &rules {
        let nv = n.actions[r.action].num_vars as usize;
        let (cap, error) = match r.effect {
            None => {
                (limits.max_instances as u64, ReachError::TooManyInstances { action: r.action })
            }
            Some(_) => (limits.max_bindings, ReachError::TooManyBindings { action: r.action }),
        };
        if bindings_lower_bound(&r.query, nv, &store, cap) > cap {
            return Err(error);
        }
        let mut binding = vec![UNBOUND; nv];
        r.query.run(&store, &mut binding, None, &mut |b| sink.accept(r, b, &store));
        if let Some(e) = sink.error {
            return Err(e);
        }
        sink.flush(&mut store, &mut queue);
    }
    // Semi-naive rounds.
    let mut newly = Vec::new();
    while let Some((pred, args)) = queue.pop() {
        for &(ri, li) in &triggers[pred as usize] {
            let r = &rules[ri];
            let nv = n.actions[r.action].num_vars as usize;
            let mut binding = vec![UNBOUND; nv];
            newly.clear();
            if !unify(r.query.pos[li], &args, &mut binding, &mut newly) {
                continue;
            }
            r.query.run(&store, &mut binding, Some(li), &mut |b| sink.accept(r, b, &store));
            if let Some(e) = sink.error {
                return Err(e);
            }
            sink.flush(&mut store, &mut queue);
        }
    }
    Ok(Reach { store, instances: sink.instances, is_static, ever_added })
}
