//! The PDDL abstract syntax tree.
//!
//! Every name is stored lower-cased (PDDL is case-insensitive) together with the byte span of
//! its occurrence in the source file, so later stages (type checker, validator, fix applier)
//! can point diagnostics at a line and column. Nodes built by program code rather than parsed
//! (patched domains, compiled soft goals) carry `Span::SYNTHETIC`.

use std::collections::BTreeMap;
use std::fmt;

/// A byte range `start..end` in one source file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    /// The span of nodes that were built by code, not read from a file.
    pub const SYNTHETIC: Span = Span { start: 0, end: 0 };

    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }

    pub fn is_synthetic(&self) -> bool {
        self.start == 0 && self.end == 0
    }

    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        if self.is_synthetic() {
            return other;
        }
        if other.is_synthetic() {
            return self;
        }
        Span { start: self.start.min(other.start), end: self.end.max(other.end) }
    }
}

/// A lower-cased identifier with where it was written. Variables keep their leading `?`.
/// Equality and ordering ignore the span.
#[derive(Clone, Debug)]
pub struct Name {
    pub text: String,
    pub span: Span,
}

impl Name {
    pub fn new(text: impl Into<String>, span: Span) -> Self {
        Name { text: text.into().to_lowercase(), span }
    }

    /// A name built by code (no source location).
    pub fn synthetic(text: impl Into<String>) -> Self {
        Name::new(text, Span::SYNTHETIC)
    }

    pub fn as_str(&self) -> &str {
        &self.text
    }

    pub fn is_variable(&self) -> bool {
        self.text.starts_with('?')
    }
}

impl PartialEq for Name {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}
impl Eq for Name {}
impl std::hash::Hash for Name {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.text.hash(state)
    }
}
impl PartialOrd for Name {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Name {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.text.cmp(&other.text)
    }
}
impl fmt::Display for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// The requirements Cogent supports. Anything else is an "unsupported requirement" error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Requirement {
    Strips,
    Typing,
    NegativePreconditions,
    DisjunctivePreconditions,
    Equality,
    ExistentialPreconditions,
    UniversalPreconditions,
    QuantifiedPreconditions,
    ConditionalEffects,
    Adl,
    Constants,
    ActionCosts,
    Preferences,
}

impl Requirement {
    /// Parses the keyword with its colon, e.g. `:typing`.
    pub fn from_keyword(keyword: &str) -> Option<Requirement> {
        use Requirement::*;
        Some(match keyword.to_lowercase().as_str() {
            ":strips" => Strips,
            ":typing" => Typing,
            ":negative-preconditions" => NegativePreconditions,
            ":disjunctive-preconditions" => DisjunctivePreconditions,
            ":equality" => Equality,
            ":existential-preconditions" => ExistentialPreconditions,
            ":universal-preconditions" => UniversalPreconditions,
            ":quantified-preconditions" => QuantifiedPreconditions,
            ":conditional-effects" => ConditionalEffects,
            ":adl" => Adl,
            ":constants" => Constants,
            ":action-costs" => ActionCosts,
            ":preferences" => Preferences,
            _ => return None,
        })
    }

    pub fn keyword(&self) -> &'static str {
        use Requirement::*;
        match self {
            Strips => ":strips",
            Typing => ":typing",
            NegativePreconditions => ":negative-preconditions",
            DisjunctivePreconditions => ":disjunctive-preconditions",
            Equality => ":equality",
            ExistentialPreconditions => ":existential-preconditions",
            UniversalPreconditions => ":universal-preconditions",
            QuantifiedPreconditions => ":quantified-preconditions",
            ConditionalEffects => ":conditional-effects",
            Adl => ":adl",
            Constants => ":constants",
            ActionCosts => ":action-costs",
            Preferences => ":preferences",
        }
    }
}

/// A type expression: one type, or `(either t1 t2 ...)` when it has several members.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct TypeSpec(pub Vec<Name>);

impl TypeSpec {
    /// The root type `object`.
    pub fn object() -> Self {
        TypeSpec(vec![Name::synthetic("object")])
    }
    pub fn single(name: Name) -> Self {
        TypeSpec(vec![name])
    }
}

/// `(:types child - parent)`. Types declared without a parent have parent `object`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TypeDecl {
    pub name: Name,
    pub parent: TypeSpec,
}

/// A typed name: an object, a constant or a parameter (`?x - block`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct TypedName {
    pub name: Name,
    pub ty: TypeSpec,
}

/// `(:predicates (on ?x ?y - block))`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PredicateDecl {
    pub name: Name,
    pub params: Vec<TypedName>,
    pub span: Span,
}

/// `(:functions (total-cost) - number (road-length ?a ?b - location))`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FunctionDecl {
    pub name: Name,
    pub params: Vec<TypedName>,
    pub span: Span,
}

/// An argument: a variable (`?x`) or an object/constant name.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Term {
    Var(Name),
    Const(Name),
}

impl Term {
    pub fn name(&self) -> &Name {
        match self {
            Term::Var(n) | Term::Const(n) => n,
        }
    }
}

/// `(pred t1 ... tn)`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Atom {
    pub predicate: Name,
    pub args: Vec<Term>,
    pub span: Span,
}

/// A goal description / precondition formula.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Condition {
    /// `(and ...)`; the empty conjunction is "true".
    And(Vec<Condition>),
    Or(Vec<Condition>),
    Not(Box<Condition>),
    Imply(Box<Condition>, Box<Condition>),
    Atom(Atom),
    /// `(= t1 t2)`.
    Equal {
        left: Term,
        right: Term,
        span: Span,
    },
    Exists {
        params: Vec<TypedName>,
        body: Box<Condition>,
        span: Span,
    },
    Forall {
        params: Vec<TypedName>,
        body: Box<Condition>,
        span: Span,
    },
}

impl Condition {
    /// The trivially true condition `(and)`.
    pub fn truth() -> Condition {
        Condition::And(Vec::new())
    }

    /// Every literal the condition mentions, in written order, with its polarity: `not` flips
    /// it, and so does the antecedent of `imply` (`a → b` is `¬a ∨ b`). A literal is
    /// `top_level` when the condition cannot hold without it: it sits in the top-level
    /// conjunction (through nested `and`s), itself or under one `not`, and not under `or`,
    /// `imply`, a quantifier or the negation of a compound. Equalities are not literals here.
    pub fn literals(&self) -> Vec<Literal<'_>> {
        fn walk<'a>(c: &'a Condition, positive: bool, top: bool, out: &mut Vec<Literal<'a>>) {
            match c {
                Condition::And(cs) => cs.iter().for_each(|x| walk(x, positive, top, out)),
                Condition::Or(cs) => cs.iter().for_each(|x| walk(x, positive, false, out)),
                Condition::Not(x) => {
                    let top = top && matches!(**x, Condition::Atom(_));
                    walk(x, !positive, top, out)
                }
                Condition::Imply(a, b) => {
                    walk(a, !positive, false, out);
                    walk(b, positive, false, out);
                }
                Condition::Atom(atom) => out.push(Literal { positive, atom, top_level: top }),
                Condition::Exists { body, .. } | Condition::Forall { body, .. } => {
                    walk(body, positive, false, out)
                }
                Condition::Equal { .. } => {}
            }
        }
        let mut out = Vec::new();
        walk(self, true, true, &mut out);
        out
    }
}

/// One literal of an effect or a condition, as [`Effect::literals`] and [`Condition::literals`]
/// list them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Literal<'a> {
    /// An add effect or a positive occurrence (`false`: a delete, or a negated occurrence).
    pub positive: bool,
    pub atom: &'a Atom,
    /// Not under a `when` or `forall` (effects), or required by the whole condition
    /// (conditions): see the two `literals` methods.
    pub top_level: bool,
}

/// `(total-cost)` or `(road-length ?a ?b)`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FunctionTerm {
    pub name: Name,
    pub args: Vec<Term>,
    pub span: Span,
}

/// The amount of an `increase` effect.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum NumericExpr {
    Number(i64),
    Function(FunctionTerm),
}

/// An action effect.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Effect {
    /// `(and ...)`; the empty conjunction does nothing.
    And(Vec<Effect>),
    Add(Atom),
    Delete(Atom),
    Forall {
        params: Vec<TypedName>,
        body: Box<Effect>,
        span: Span,
    },
    When {
        condition: Condition,
        body: Box<Effect>,
        span: Span,
    },
    /// `(increase (total-cost) amount)`: the only numeric effect supported (:action-costs).
    IncreaseCost {
        function: FunctionTerm,
        amount: NumericExpr,
        span: Span,
    },
}

impl Effect {
    /// Every literal the effect adds (`positive`) or deletes, in written order, including those
    /// under `forall` and `when`; a literal is `top_level` when it is under neither (only
    /// `and`s above it). Cost increases are not literals.
    pub fn literals(&self) -> Vec<Literal<'_>> {
        fn walk<'a>(e: &'a Effect, top: bool, out: &mut Vec<Literal<'a>>) {
            match e {
                Effect::And(es) => es.iter().for_each(|x| walk(x, top, out)),
                Effect::Add(atom) => out.push(Literal { positive: true, atom, top_level: top }),
                Effect::Delete(atom) => out.push(Literal { positive: false, atom, top_level: top }),
                Effect::Forall { body, .. } | Effect::When { body, .. } => walk(body, false, out),
                Effect::IncreaseCost { .. } => {}
            }
        }
        let mut out = Vec::new();
        walk(self, true, &mut out);
        out
    }
}

/// `(:action name :parameters (...) :precondition φ :effect ψ)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ActionSchema {
    pub name: Name,
    pub params: Vec<TypedName>,
    /// `Condition::And(vec![])` when absent.
    pub precondition: Condition,
    pub effect: Effect,
    /// True for actions made by a compilation (soft goals); they never appear in printed plans.
    pub internal: bool,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Domain {
    pub name: Name,
    pub requirements: Vec<Requirement>,
    pub types: Vec<TypeDecl>,
    pub constants: Vec<TypedName>,
    pub predicates: Vec<PredicateDecl>,
    pub functions: Vec<FunctionDecl>,
    pub actions: Vec<ActionSchema>,
    pub span: Span,
}

impl Domain {
    pub fn action(&self, name: &str) -> Option<&ActionSchema> {
        self.actions.iter().find(|a| a.name.as_str() == name)
    }
    pub fn predicate(&self, name: &str) -> Option<&PredicateDecl> {
        self.predicates.iter().find(|p| p.name.as_str() == name)
    }
    pub fn has_requirement(&self, r: Requirement) -> bool {
        self.requirements.contains(&r)
    }
}

/// One fact of `(:init ...)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InitItem {
    /// A ground atom (all arguments are `Term::Const`).
    Atom(Atom),
    /// `(= (road-length a b) 5)`.
    Assign { function: FunctionTerm, value: i64, span: Span },
}

/// A PDDL3 soft goal `(preference NAME φ)` taken from the goal's top-level conjunction.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Preference {
    pub name: Name,
    pub condition: Condition,
    pub span: Span,
}

/// `(:metric minimize expr)`, normalised to a linear form: `cost_weight * (total-cost) +
/// Σ weight(p) * (is-violated p) + constant`. Non-linear metrics are a parse error.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Metric {
    pub minimize: bool,
    pub cost_weight: i64,
    /// Weight per preference name (lower-cased).
    pub preference_weights: BTreeMap<String, i64>,
    pub constant: i64,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    pub name: Name,
    /// The `(:domain NAME)` this problem is for.
    pub domain_name: Name,
    pub requirements: Vec<Requirement>,
    pub objects: Vec<TypedName>,
    pub init: Vec<InitItem>,
    /// The hard goal, without preferences.
    pub goal: Condition,
    /// Soft goals from the goal's top-level conjunction.
    pub preferences: Vec<Preference>,
    pub metric: Option<Metric>,
    pub span: Span,
}

impl Problem {
    /// The ground atoms of the initial state.
    pub fn init_atoms(&self) -> impl Iterator<Item = &Atom> {
        self.init.iter().filter_map(|i| match i {
            InitItem::Atom(a) => Some(a),
            InitItem::Assign { .. } => None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pddl::parse_domain;

    const DOMAIN: &str = "(define (domain d) (:requirements :adl)
      (:predicates (p ?x) (q ?x) (r ?x) (s) (t) (u) (v) (w))
      (:action a :parameters (?x)
        :precondition (and (p ?x) (not (q ?x)) (and (s))
                           (or (t) (u)) (imply (v) (w)) (not (and (r ?x)))
                           (forall (?y) (q ?y)) (exists (?y) (not (r ?y))) (= ?x ?x))
        :effect (and (q ?x) (not (p ?x)) (and (s))
                     (forall (?y) (not (r ?y)))
                     (when (t) (and (u) (not (v)))))))";

    /// (positive, predicate, top_level) of each literal.
    fn shape(lits: &[Literal<'_>]) -> Vec<(bool, String, bool)> {
        lits.iter().map(|l| (l.positive, l.atom.predicate.to_string(), l.top_level)).collect()
    }

    fn owned(v: &[(bool, &str, bool)]) -> Vec<(bool, String, bool)> {
        v.iter().map(|&(p, n, t)| (p, n.to_string(), t)).collect()
    }

    #[test]
    fn effect_literals_cover_forall_and_when() {
        let d = parse_domain(DOMAIN).expect("parses");
        let got = shape(&d.actions[0].effect.literals());
        let want = owned(&[
            (true, "q", true),
            (false, "p", true),
            (true, "s", true),
            (false, "r", false),
            (true, "u", false),
            (false, "v", false),
        ]);
        assert_eq!(got, want);
    }

    #[test]
    fn condition_literals_carry_polarity() {
        let d = parse_domain(DOMAIN).expect("parses");
        let got = shape(&d.actions[0].precondition.literals());
        let want = owned(&[
            (true, "p", true),
            (false, "q", true),
            (true, "s", true),
            (true, "t", false),
            (true, "u", false),
            (false, "v", false),
            (true, "w", false),
            (false, "r", false),
            (true, "q", false),
            (false, "r", false),
        ]);
        assert_eq!(got, want);
    }

    #[test]
    fn empty_formulas_have_no_literals() {
        assert!(Condition::truth().literals().is_empty());
        assert!(Effect::And(Vec::new()).literals().is_empty());
    }
}
