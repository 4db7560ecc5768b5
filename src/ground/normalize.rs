//! ADL normalisation of action schemas, against the objects of one problem.
//!
//! Output: [`NormAction`]s whose precondition is a conjunction of literals plus (in)equality
//! constraints, and whose effects are flat [`NormEffect`]s (effect-local variables from
//! `forall`, a literal-conjunction condition from `when`, one added or deleted atom).
//!
//! * Types become static unary "type predicates" (`type:T`), one positive literal per
//!   parameter, so the grounder's join treats them like any other static relation.
//! * `imply` is rewritten as `(or (not a) b)`, negation is pushed down to literals (NNF).
//! * Universal quantifiers in positive position (and existentials in negative position) are
//!   expanded over the objects of their type.
//! * Existentials in positive position become extra action parameters (in effect conditions:
//!   extra effect variables, since `(when (exists ?x c) e)` ≡ `(forall ?x (when c e))`).
//! * Disjunctions are multiplied out into DNF; each disjunct of a precondition is its own
//!   [`NormAction`] (same name), each disjunct of an effect condition its own effect. The
//!   blow-up guard: more than [`MAX_DISJUNCTS`] disjuncts in one formula is an error.
//! * Equality becomes [`Constraint`]s checked when the grounder binds the variables; between
//!   two constants it is decided here.
//! * A goal that is not a conjunction of literals becomes an internal goal action with a fresh
//!   goal predicate (what Fast Downward's translator does).

use crate::pddl::ast::{
    ActionSchema, Atom, Condition, Domain, Effect, NumericExpr, Problem, Term, TypeSpec, TypedName,
};

use super::GroundError;
use super::Map;
use crate::pddl::TypeHierarchy;

/// The most disjuncts one formula may expand to before normalisation gives up.
pub const MAX_DISJUNCTS: usize = 4096;

/// Prefix of the static predicates that encode types.
pub const TYPE_PREFIX: &str = "type:";
/// The predicate of the fresh fact achieved by the internal goal action.
pub const GOAL_PREDICATE: &str = "goal@reached";
/// The name of the internal goal action.
pub const GOAL_ACTION: &str = "goal@achieve";

/// An argument after normalisation: an action variable or an object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Arg {
    Var(u32),
    Obj(u32),
}

/// A lifted atom over predicate indices.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct NAtom {
    pub pred: u32,
    pub args: Vec<Arg>,
}

/// A literal with the text it had in the schema (for explanations).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NLit {
    pub atom: NAtom,
    pub positive: bool,
    /// The literal as written, e.g. `(microwave-on ?m)`, or `?m - microwave` for a type.
    pub text: String,
}

/// `(= a b)` or `(not (= a b))`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    Eq(Arg, Arg),
    Neq(Arg, Arg),
}

/// A conjunction of literals and constraints.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Conj {
    pub lits: Vec<NLit>,
    pub constraints: Vec<Constraint>,
}

/// One flat effect.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NormEffect {
    /// Variables introduced by `forall` (or lifted existentials of the condition).
    pub vars: Vec<u32>,
    /// The condition (with type literals of `vars`); empty for an unconditional effect.
    pub cond: Conj,
    /// The part of the condition left for per-instance evaluation.
    pub residual: Option<F>,
    pub add: bool,
    pub atom: NAtom,
}

impl NormEffect {
    /// Unconditional and without effect variables: produced straight from the action instance.
    pub fn is_simple(&self) -> bool {
        self.vars.is_empty()
            && self.cond.lits.is_empty()
            && self.cond.constraints.is_empty()
            && self.residual.is_none()
    }
}

/// One summand of an action's cost.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CostTerm {
    Const(i64),
    /// A static numeric function, looked up in `(:init (= (f a b) N))`.
    Func {
        name: String,
        args: Vec<Arg>,
    },
}

/// A normalised action: one disjunct of one schema's precondition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NormAction {
    /// The schema's name (the ground operator's name is `(schema args..)`).
    pub schema: String,
    /// Index into `Domain::actions`, or `None` for the internal goal action.
    pub schema_index: Option<usize>,
    /// The variables of the schema's `:parameters`, in order (used in the operator name).
    pub params: Vec<u32>,
    /// Number of variables of this action (parameters, lifted existentials, effect vars).
    pub num_vars: u32,
    /// Variable names, for diagnostics.
    pub var_names: Vec<String>,
    pub pre: Conj,
    /// The part of the precondition left for per-instance evaluation (see [`LIFTED_DNF_LIMIT`]).
    pub residual: Option<F>,
    pub effects: Vec<NormEffect>,
    pub cost: Vec<CostTerm>,
    pub internal: bool,
}

/// The normalised goal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum NormGoal {
    /// A conjunction of ground literals (the common case).
    Literals(Vec<(NAtom, bool)>),
    /// A goal that is always false (e.g. an empty disjunction).
    False,
    /// A complex goal: compiled into the internal goal action (the last `NormAction`).
    Compiled,
}

/// Objects, types and predicates of one problem, plus the normalised actions and goal.
#[derive(Clone, Debug)]
pub struct Normalized {
    pub objects: Vec<String>,
    pub object_index: Map<String, u32>,
    /// Predicate names (domain predicates, then type predicates, then the goal predicate).
    pub predicates: Vec<String>,
    pub predicate_index: Map<String, u32>,
    /// Objects of each type predicate (indexed by predicate), for quantifier expansion.
    pub type_objects: Map<u32, Vec<u32>>,
    pub actions: Vec<NormAction>,
    pub goal: NormGoal,
    /// Predicate index of the goal predicate, when the goal was compiled.
    pub goal_predicate: Option<u32>,
}

impl Normalized {
    /// `(pred a b)` for a ground atom.
    pub fn atom_name(&self, pred: u32, args: &[u32]) -> String {
        let mut s = String::from("(");
        s.push_str(&self.predicates[pred as usize]);
        for &a in args {
            s.push(' ');
            s.push_str(&self.objects[a as usize]);
        }
        s.push(')');
        s
    }

    /// True for the static type predicates.
    pub fn is_type_pred(&self, pred: u32) -> bool {
        self.predicates[pred as usize].starts_with(TYPE_PREFIX)
    }

    /// The parameters of normalised action `action` with the size of each one's domain, e.g.
    /// `?a - block: 60 objects, ?b - block: 60 objects`, for messages about grounding size.
    pub fn parameter_domains(&self, action: usize) -> String {
        let Some(a) = self.actions.get(action) else { return String::new() };
        let parts: Vec<String> = a
            .params
            .iter()
            .map(|&v| {
                let type_lit = a.pre.lits.iter().find(|l| {
                    l.positive && self.is_type_pred(l.atom.pred) && l.atom.args == [Arg::Var(v)]
                });
                let name = a.var_names.get(v as usize).map_or("?", |s| s.as_str());
                match type_lit {
                    Some(l) => {
                        let count = self.type_objects.get(&l.atom.pred).map_or(0, |o| o.len());
                        format!("{}: {count} objects", l.text)
                    }
                    None => format!("{name}: {} objects", self.objects.len()),
                }
            })
            .collect();
        if parts.is_empty() {
            "none".to_string()
        } else {
            parts.join(", ")
        }
    }
}

/// A formula in negation normal form over normalised literals. `Exists` binds variables
/// (with their type predicates); its body already contains their type literals.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum F {
    And(Vec<F>),
    Or(Vec<F>),
    Lit(NLit),
    Cons(Constraint),
    Exists(Vec<(u32, u32)>, Box<F>),
    True,
    False,
}

/// Formulas whose DNF has at most this many disjuncts are split into lifted actions/effects;
/// bigger ones keep their literal conjuncts for the reachability join and the rest as a
/// residual formula, simplified and multiplied out per ground instance (where static literals
/// are decided, which usually collapses it).
pub const LIFTED_DNF_LIMIT: usize = 16;

/// The number of disjuncts of the DNF of `f` (saturating).
fn dnf_size(f: &F) -> usize {
    match f {
        F::And(fs) => fs.iter().fold(1usize, |acc, x| acc.saturating_mul(dnf_size(x))),
        F::Or(fs) => fs.iter().fold(0usize, |acc, x| acc.saturating_add(dnf_size(x))),
        F::Exists(_, b) => dnf_size(b),
        F::False => 0,
        _ => 1,
    }
}

/// Removes `Exists` nodes (their variables become free: lifted parameters).
fn lift(f: F) -> F {
    match f {
        F::And(fs) => F::And(fs.into_iter().map(lift).collect()),
        F::Or(fs) => F::Or(fs.into_iter().map(lift).collect()),
        F::Exists(_, b) => lift(*b),
        x => x,
    }
}

/// Splits `f` into its top-level literal conjuncts (top-level `Exists` lifted) and the rest.
fn split_conj(f: F, conj: &mut Conj, rest: &mut Vec<F>) {
    match f {
        F::And(fs) => {
            for x in fs {
                split_conj(x, conj, rest);
            }
        }
        F::Exists(_, b) => split_conj(*b, conj, rest),
        F::Lit(l) => conj.lits.push(l),
        F::Cons(c) => conj.constraints.push(c),
        F::True => {}
        x => rest.push(x),
    }
}

/// Lifted DNF when small, else (literal conjunction, residual) as one disjunct.
fn normal_form(f: F, what: &str) -> Result<Vec<(Conj, Option<F>)>, GroundError> {
    if dnf_size(&f) <= LIFTED_DNF_LIMIT {
        let d = dnf(lift(f)).map_err(|n| GroundError::DnfTooLarge {
            action: what.to_string(),
            disjuncts: n,
            limit: MAX_DISJUNCTS,
        })?;
        return Ok(d.into_iter().map(|c| (c, None)).collect());
    }
    let mut conj = Conj::default();
    let mut rest = Vec::new();
    split_conj(f, &mut conj, &mut rest);
    let residual = if rest.is_empty() { None } else { Some(F::And(rest)) };
    Ok(vec![(conj, residual)])
}

/// Where new variables for lifted existentials go.
struct Scope<'a> {
    vars: Map<String, Arg>,
    var_names: &'a mut Vec<String>,
    /// Lifted variables are appended here.
    lifted: &'a mut Vec<u32>,
}

struct Builder<'a> {
    domain: &'a Domain,
    n: Normalized,
    types: TypeHierarchy,
}

/// Normalises a domain against a problem's objects.
pub fn normalize(domain: &Domain, problem: &Problem) -> Result<Normalized, GroundError> {
    let hierarchy = TypeHierarchy::new(domain);
    let mut b = Builder {
        domain,
        n: Normalized {
            objects: Vec::new(),
            object_index: Map::default(),
            predicates: Vec::new(),
            predicate_index: Map::default(),
            type_objects: Map::default(),
            actions: Vec::new(),
            goal: NormGoal::Literals(Vec::new()),
            goal_predicate: None,
        },
        types: hierarchy.clone(),
    };
    for p in &domain.predicates {
        b.pred(&p.name.text);
    }
    // Objects: constants first, then problem objects; a name declared twice keeps its first
    // index and gets the union of its types.
    let mut typed: Vec<(u32, &TypeSpec)> = Vec::new();
    for o in domain.constants.iter().chain(problem.objects.iter()) {
        let id = b.object(&o.name.text);
        typed.push((id, &o.ty));
    }
    // Objects mentioned only in init (untyped domains sometimes do this) are objects too.
    for a in problem.init_atoms() {
        for t in &a.args {
            if let Term::Const(c) = t {
                b.object(&c.text);
            }
        }
    }
    let object_type = b.pred(&format!("{TYPE_PREFIX}object"));
    let all: Vec<u32> = (0..b.n.objects.len() as u32).collect();
    b.n.type_objects.insert(object_type, all);
    for (id, spec) in typed {
        for t in &spec.0 {
            for anc in hierarchy.self_and_ancestors(t.as_str()) {
                let p = b.pred(&format!("{TYPE_PREFIX}{anc}"));
                b.n.type_objects.entry(p).or_default().push(id);
            }
        }
    }
    // Make sure every declared type has a (possibly empty) type predicate.
    for t in &domain.types {
        let p = b.pred(&format!("{TYPE_PREFIX}{}", t.name.text));
        b.n.type_objects.entry(p).or_default();
    }
    // An object declared twice, or with two types sharing an ancestor, was pushed twice.
    for objs in b.n.type_objects.values_mut() {
        objs.sort_unstable();
        objs.dedup();
    }

    for (i, a) in domain.actions.iter().enumerate() {
        b.action(i, a)?;
    }
    b.goal(&problem.goal)?;
    Ok(b.n)
}

impl<'a> Builder<'a> {
    fn pred(&mut self, name: &str) -> u32 {
        if let Some(&i) = self.n.predicate_index.get(name) {
            return i;
        }
        let i = self.n.predicates.len() as u32;
        self.n.predicates.push(name.to_string());
        self.n.predicate_index.insert(name.to_string(), i);
        i
    }

    fn object(&mut self, name: &str) -> u32 {
        if let Some(&i) = self.n.object_index.get(name) {
            return i;
        }
        let i = self.n.objects.len() as u32;
        self.n.objects.push(name.to_string());
        self.n.object_index.insert(name.to_string(), i);
        i
    }

    /// The type predicate of a type spec (`either` gets a union predicate).
    fn type_pred(&mut self, spec: &TypeSpec) -> Result<u32, GroundError> {
        let names: Vec<&str> = spec.0.iter().map(|n| n.as_str()).collect();
        if names.is_empty() {
            return Ok(self.pred(&format!("{TYPE_PREFIX}object")));
        }
        for n in &names {
            let known = self.types.is_defined(n)
                || self.domain.types.iter().any(|t| t.parent.0.iter().any(|p| p.as_str() == *n));
            if !known {
                return Err(GroundError::UnknownType { name: n.to_string() });
            }
        }
        if names.len() == 1 {
            let p = self.pred(&format!("{TYPE_PREFIX}{}", names[0]));
            self.n.type_objects.entry(p).or_default();
            return Ok(p);
        }
        let key = format!("{TYPE_PREFIX}(either {})", names.join(" "));
        if let Some(&p) = self.n.predicate_index.get(&key) {
            return Ok(p);
        }
        let mut objs: Vec<u32> = Vec::new();
        for n in &names {
            let p = self.pred(&format!("{TYPE_PREFIX}{n}"));
            objs.extend(self.n.type_objects.get(&p).cloned().unwrap_or_default());
        }
        objs.sort_unstable();
        objs.dedup();
        let p = self.pred(&key);
        self.n.type_objects.insert(p, objs);
        Ok(p)
    }

    fn type_lit(&mut self, var: u32, name: &str, spec: &TypeSpec) -> Result<NLit, GroundError> {
        let p = self.type_pred(spec)?;
        let ty: Vec<&str> = spec.0.iter().map(|n| n.as_str()).collect();
        let ty =
            if ty.len() == 1 { ty[0].to_string() } else { format!("(either {})", ty.join(" ")) };
        Ok(NLit {
            atom: NAtom { pred: p, args: vec![Arg::Var(var)] },
            positive: true,
            text: format!("{name} - {ty}"),
        })
    }

    fn term(&mut self, t: &Term, scope: &Scope) -> Result<Arg, GroundError> {
        match t {
            Term::Var(v) => scope
                .vars
                .get(&v.text)
                .copied()
                .ok_or_else(|| GroundError::UnboundVariable { name: v.text.clone() }),
            Term::Const(c) => self
                .n
                .object_index
                .get(&c.text)
                .map(|&i| Arg::Obj(i))
                .ok_or_else(|| GroundError::UnknownObject { name: c.text.clone() }),
        }
    }

    fn atom(&mut self, a: &Atom, scope: &Scope) -> Result<NAtom, GroundError> {
        let pred = self.pred(&a.predicate.text);
        let args = a.args.iter().map(|t| self.term(t, scope)).collect::<Result<Vec<_>, _>>()?;
        Ok(NAtom { pred, args })
    }

    fn new_var(scope: &mut Scope, name: &str) -> u32 {
        let v = scope.var_names.len() as u32;
        scope.var_names.push(name.to_string());
        scope.lifted.push(v);
        v
    }

    /// Negation normal form of `c` (negated when `positive` is false). Quantifiers that
    /// act universally are expanded, existential ones lifted into new variables.
    fn nnf(&mut self, c: &Condition, positive: bool, scope: &mut Scope) -> Result<F, GroundError> {
        Ok(match c {
            Condition::And(cs) | Condition::Or(cs) => {
                let is_and = matches!(c, Condition::And(_)) == positive;
                let parts = cs
                    .iter()
                    .map(|x| self.nnf(x, positive, scope))
                    .collect::<Result<Vec<_>, _>>()?;
                if is_and {
                    F::And(parts)
                } else {
                    F::Or(parts)
                }
            }
            Condition::Not(x) => self.nnf(x, !positive, scope)?,
            Condition::Imply(a, b) => {
                let na = self.nnf(a, !positive, scope)?;
                let pb = self.nnf(b, positive, scope)?;
                if positive {
                    F::Or(vec![na, pb])
                } else {
                    F::And(vec![na, pb])
                }
            }
            Condition::Atom(a) => {
                let atom = self.atom(a, scope)?;
                let text = atom_text(a);
                F::Lit(NLit {
                    atom,
                    positive,
                    text: if positive { text } else { format!("(not {text})") },
                })
            }
            Condition::Equal { left, right, .. } => {
                let l = self.term(left, scope)?;
                let r = self.term(right, scope)?;
                match (l, r) {
                    (Arg::Obj(a), Arg::Obj(b)) => {
                        if (a == b) == positive {
                            F::True
                        } else {
                            F::False
                        }
                    }
                    _ if l == r => {
                        if positive {
                            F::True
                        } else {
                            F::False
                        }
                    }
                    _ => {
                        F::Cons(if positive { Constraint::Eq(l, r) } else { Constraint::Neq(l, r) })
                    }
                }
            }
            Condition::Exists { params, body, .. } | Condition::Forall { params, body, .. } => {
                let universal = matches!(c, Condition::Forall { .. }) == positive;
                if universal {
                    self.expand_forall(params, body, positive, scope)?
                } else {
                    // Lift: fresh variables with their type literals.
                    let saved: Vec<(String, Option<Arg>)> = params
                        .iter()
                        .map(|p| (p.name.text.clone(), scope.vars.get(&p.name.text).copied()))
                        .collect();
                    let mut parts = Vec::new();
                    let mut bound = Vec::new();
                    for p in params {
                        let v = Self::new_var(scope, &p.name.text);
                        scope.vars.insert(p.name.text.clone(), Arg::Var(v));
                        let tl = self.type_lit(v, &p.name.text, &p.ty)?;
                        bound.push((v, tl.atom.pred));
                        parts.push(F::Lit(tl));
                    }
                    parts.push(self.nnf(body, positive, scope)?);
                    restore(scope, saved);
                    F::Exists(bound, Box::new(F::And(parts)))
                }
            }
        })
    }

    /// Expands a universally acting quantifier over the objects of its parameters' types.
    fn expand_forall(
        &mut self,
        params: &[TypedName],
        body: &Condition,
        positive: bool,
        scope: &mut Scope,
    ) -> Result<F, GroundError> {
        let mut domains = Vec::new();
        for p in params {
            let tp = self.type_pred(&p.ty)?;
            domains.push(self.n.type_objects.get(&tp).cloned().unwrap_or_default());
        }
        let saved: Vec<(String, Option<Arg>)> = params
            .iter()
            .map(|p| (p.name.text.clone(), scope.vars.get(&p.name.text).copied()))
            .collect();
        let mut parts = Vec::new();
        let mut idx = vec![0usize; params.len()];
        if domains.iter().all(|d| !d.is_empty()) {
            'outer: loop {
                for (k, p) in params.iter().enumerate() {
                    scope.vars.insert(p.name.text.clone(), Arg::Obj(domains[k][idx[k]]));
                }
                parts.push(self.nnf(body, positive, scope)?);
                if parts.len() > 1_000_000 {
                    return Err(GroundError::TooLarge {
                        what: "quantifier expansion".into(),
                        limit: 1_000_000,
                    });
                }
                let mut k = params.len();
                loop {
                    if k == 0 {
                        break 'outer;
                    }
                    k -= 1;
                    idx[k] += 1;
                    if idx[k] < domains[k].len() {
                        break;
                    }
                    idx[k] = 0;
                }
                if params.is_empty() {
                    break;
                }
            }
        }
        restore(scope, saved);
        // A universally acting quantifier is a conjunction over its instances, whatever the
        // polarity: ¬∃x B = ∀x ¬B.
        Ok(F::And(parts))
    }

    fn action(&mut self, index: usize, a: &ActionSchema) -> Result<(), GroundError> {
        let mut var_names = Vec::new();
        let mut lifted = Vec::new();
        let mut params = Vec::new();
        let mut type_lits = Vec::new();
        let mut vars = Map::default();
        for p in &a.params {
            let v = var_names.len() as u32;
            var_names.push(p.name.text.clone());
            vars.insert(p.name.text.clone(), Arg::Var(v));
            params.push(v);
            type_lits.push(F::Lit(self.type_lit(v, &p.name.text, &p.ty)?));
        }
        let mut scope = Scope { vars, var_names: &mut var_names, lifted: &mut lifted };
        let pre = self.nnf(&a.precondition, true, &mut scope)?;
        let mut conj = type_lits;
        conj.push(pre);
        let dnf = normal_form(F::And(conj), &a.name.text)?;
        let mut effects = Vec::new();
        let mut cost = Vec::new();
        self.effect(&a.effect, &mut scope, &mut Vec::new(), &F::True, &mut effects, &mut cost, a)?;
        let num_vars = var_names.len() as u32;
        for (pre, residual) in dnf {
            self.n.actions.push(NormAction {
                schema: a.name.text.clone(),
                schema_index: Some(index),
                params: params.clone(),
                num_vars,
                var_names: var_names.clone(),
                pre,
                residual,
                effects: effects.clone(),
                cost: cost.clone(),
                internal: a.internal,
            });
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn effect(
        &mut self,
        e: &Effect,
        scope: &mut Scope,
        evars: &mut Vec<u32>,
        cond: &F,
        out: &mut Vec<NormEffect>,
        cost: &mut Vec<CostTerm>,
        a: &ActionSchema,
    ) -> Result<(), GroundError> {
        match e {
            Effect::And(es) => {
                for x in es {
                    self.effect(x, scope, evars, cond, out, cost, a)?;
                }
            }
            Effect::Add(atom) | Effect::Delete(atom) => {
                let na = self.atom(atom, scope)?;
                let disjuncts = normal_form(cond.clone(), &a.name.text)?;
                for (c, residual) in disjuncts {
                    // Lifted condition existentials are effect variables too.
                    out.push(NormEffect {
                        vars: evars.clone(),
                        cond: c,
                        residual,
                        add: matches!(e, Effect::Add(_)),
                        atom: na.clone(),
                    });
                }
            }
            Effect::Forall { params, body, .. } => {
                let saved: Vec<(String, Option<Arg>)> = params
                    .iter()
                    .map(|p| (p.name.text.clone(), scope.vars.get(&p.name.text).copied()))
                    .collect();
                let mut parts = vec![cond.clone()];
                let n_before = evars.len();
                for p in params {
                    let v = Self::new_var(scope, &p.name.text);
                    scope.vars.insert(p.name.text.clone(), Arg::Var(v));
                    evars.push(v);
                    parts.push(F::Lit(self.type_lit(v, &p.name.text, &p.ty)?));
                }
                self.effect(body, scope, evars, &F::And(parts), out, cost, a)?;
                evars.truncate(n_before);
                restore(scope, saved);
            }
            Effect::When { condition, body, .. } => {
                let lifted_before = scope.lifted.len();
                let c = self.nnf(condition, true, scope)?;
                let n_before = evars.len();
                evars.extend(scope.lifted[lifted_before..].iter().copied());
                self.effect(body, scope, evars, &F::And(vec![cond.clone(), c]), out, cost, a)?;
                evars.truncate(n_before);
            }
            Effect::IncreaseCost { function, amount, .. } => {
                if function.name.as_str() != "total-cost" {
                    return Err(GroundError::UnsupportedNumeric {
                        action: a.name.text.clone(),
                        function: function.name.text.clone(),
                    });
                }
                if !matches!(cond, F::True) {
                    return Err(GroundError::ConditionalCost { action: a.name.text.clone() });
                }
                match amount {
                    NumericExpr::Number(n) => cost.push(CostTerm::Const(*n)),
                    NumericExpr::Function(ft) => {
                        let args = ft
                            .args
                            .iter()
                            .map(|t| self.term(t, scope))
                            .collect::<Result<Vec<_>, _>>()?;
                        cost.push(CostTerm::Func { name: ft.name.text.clone(), args });
                    }
                }
            }
        }
        Ok(())
    }

    fn goal(&mut self, goal: &Condition) -> Result<(), GroundError> {
        let mut var_names = Vec::new();
        let mut lifted = Vec::new();
        let mut scope =
            Scope { vars: Map::default(), var_names: &mut var_names, lifted: &mut lifted };
        let f = self.nnf(goal, true, &mut scope)?;
        let dnf = normal_form(f, "goal")?;
        if dnf.is_empty() {
            self.n.goal = NormGoal::False;
            return Ok(());
        }
        if dnf.len() == 1
            && var_names.is_empty()
            && dnf[0].0.constraints.is_empty()
            && dnf[0].1.is_none()
        {
            let lits = dnf[0].0.lits.iter().map(|l| (l.atom.clone(), l.positive)).collect();
            self.n.goal = NormGoal::Literals(lits);
            return Ok(());
        }
        let gp = self.pred(GOAL_PREDICATE);
        self.n.goal_predicate = Some(gp);
        let num_vars = var_names.len() as u32;
        for (pre, residual) in dnf {
            self.n.actions.push(NormAction {
                schema: GOAL_ACTION.to_string(),
                schema_index: None,
                params: Vec::new(),
                num_vars,
                var_names: var_names.clone(),
                pre,
                residual,
                effects: vec![NormEffect {
                    vars: Vec::new(),
                    cond: Conj::default(),
                    residual: None,
                    add: true,
                    atom: NAtom { pred: gp, args: Vec::new() },
                }],
                cost: Vec::new(),
                internal: true,
            });
        }
        self.n.goal = NormGoal::Compiled;
        Ok(())
    }
}

fn restore(scope: &mut Scope, saved: Vec<(String, Option<Arg>)>) {
    for (name, old) in saved.into_iter().rev() {
        match old {
            Some(a) => scope.vars.insert(name, a),
            None => scope.vars.remove(&name),
        };
    }
}

/// `(pred ?x c)` as written in the schema.
pub fn atom_text(a: &Atom) -> String {
    let mut s = String::from("(");
    s.push_str(a.predicate.as_str());
    for t in &a.args {
        s.push(' ');
        s.push_str(t.name().as_str());
    }
    s.push(')');
    s
}

/// Disjunctive normal form; `Err(n)` when it would exceed [`MAX_DISJUNCTS`].
fn dnf(f: F) -> Result<Vec<Conj>, usize> {
    match f {
        F::True => Ok(vec![Conj::default()]),
        F::False => Ok(Vec::new()),
        F::Lit(l) => Ok(vec![Conj { lits: vec![l], constraints: Vec::new() }]),
        F::Exists(_, b) => dnf(*b),
        F::Cons(c) => Ok(vec![Conj { lits: Vec::new(), constraints: vec![c] }]),
        F::Or(fs) => {
            let mut out = Vec::new();
            for x in fs {
                out.extend(dnf(x)?);
                if out.len() > MAX_DISJUNCTS {
                    return Err(out.len());
                }
            }
            Ok(out)
        }
        F::And(fs) => {
            let mut acc = vec![Conj::default()];
            for x in fs {
                let d = dnf(x)?;
                if d.len() == 1 {
                    let mut d = d;
                    let c = d.pop().unwrap_or_default();
                    for a in &mut acc {
                        a.lits.extend(c.lits.iter().cloned());
                        a.constraints.extend(c.constraints.iter().copied());
                    }
                    continue;
                }
                let n = acc.len().saturating_mul(d.len());
                if n > MAX_DISJUNCTS {
                    return Err(n);
                }
                let mut next = Vec::with_capacity(n);
                for a in &acc {
                    for c in &d {
                        let mut m = a.clone();
                        m.lits.extend(c.lits.iter().cloned());
                        m.constraints.extend(c.constraints.iter().copied());
                        next.push(m);
                    }
                }
                acc = next;
            }
            Ok(acc)
        }
    }
}
