//! The type checker: resolves every name of a parsed domain / problem and checks arities and
//! types. It reports all errors it finds (not only the first), each with a span.
//!
//! Typing rules: a constant or object argument must be of a subtype of the parameter's type
//! (`either` = any member); a variable argument must have a type *related* to the parameter's
//! type (sub- or supertype), which is what planners accept in practice (grounding filters the
//! rest). `object` is the root type and always defined.

use super::ast::*;
use super::error::{ErrorKind, PddlError};
use super::types::TypeHierarchy;
use std::collections::HashMap;

/// The cost function of `:action-costs`.
pub const TOTAL_COST: &str = "total-cost";

type Errors = Vec<PddlError>;

fn finish(errors: Errors) -> Result<(), Errors> {
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// Checks a domain on its own.
pub fn check_domain(domain: &Domain) -> Result<(), Vec<PddlError>> {
    let mut c = Checker::new(domain);
    c.in_domain_file = true;
    c.domain_declarations();
    for a in &domain.actions {
        c.action(a);
    }
    finish(c.errors)
}

/// Checks a problem against its domain (the domain itself is assumed checked; its errors are
/// not repeated).
pub fn check_problem(domain: &Domain, problem: &Problem) -> Result<(), Vec<PddlError>> {
    let mut c = Checker::new(domain);
    c.problem(problem);
    finish(c.errors)
}

/// Checks a condition snippet over an action's parameters (and the domain's constants).
pub fn check_condition(
    domain: &Domain,
    params: &[TypedName],
    condition: &Condition,
) -> Result<(), Vec<PddlError>> {
    let mut c = Checker::new(domain);
    c.typed_list(params, "parameter");
    let mut scope = Scope::default();
    scope.push(params);
    c.condition(condition, &mut scope);
    finish(c.errors)
}

/// Checks an effect snippet over an action's parameters (and the domain's constants).
pub fn check_effect(
    domain: &Domain,
    params: &[TypedName],
    effect: &Effect,
) -> Result<(), Vec<PddlError>> {
    let mut c = Checker::new(domain);
    c.typed_list(params, "parameter");
    let mut scope = Scope::default();
    scope.push(params);
    c.effect(effect, &mut scope);
    finish(c.errors)
}

/// Checks a ground condition (a goal or soft-goal snippet) over the problem's objects and the
/// domain's constants; quantified variables are allowed.
pub fn check_goal_condition(
    domain: &Domain,
    problem: &Problem,
    condition: &Condition,
) -> Result<(), Vec<PddlError>> {
    let mut c = Checker::new(domain);
    c.add_objects(problem);
    c.condition(condition, &mut Scope::default());
    finish(c.errors)
}

/// Checks one initial-state atom (ground, over the problem's objects and domain constants).
pub fn check_init_atom(
    domain: &Domain,
    problem: &Problem,
    atom: &Atom,
) -> Result<(), Vec<PddlError>> {
    let mut c = Checker::new(domain);
    c.add_objects(problem);
    c.atom(atom, &mut Scope::default());
    finish(c.errors)
}

/// Variables in scope, innermost last.
#[derive(Default)]
struct Scope<'a> {
    vars: Vec<&'a TypedName>,
}

impl<'a> Scope<'a> {
    fn push(&mut self, params: &'a [TypedName]) {
        self.vars.extend(params.iter());
    }
    fn truncate(&mut self, len: usize) {
        self.vars.truncate(len);
    }
    fn lookup(&self, name: &str) -> Option<&'a TypedName> {
        self.vars.iter().rev().find(|t| t.name.as_str() == name).copied()
    }
}

struct Checker<'a> {
    domain: &'a Domain,
    types: TypeHierarchy,
    predicates: HashMap<&'a str, &'a PredicateDecl>,
    functions: HashMap<&'a str, &'a FunctionDecl>,
    /// Domain constants, plus problem objects in problem context.
    constants: HashMap<&'a str, &'a TypedName>,
    /// The kind reported for an unknown name in argument position.
    undefined_name: ErrorKind,
    /// Whether the text being checked is the domain file, so notes may point into it.
    in_domain_file: bool,
    errors: Errors,
}

fn first_by_name<T>(items: &[T], key: impl Fn(&T) -> &str) -> HashMap<&str, &T> {
    let mut m = HashMap::with_capacity(items.len());
    for it in items {
        m.entry(key(it)).or_insert(it);
    }
    m
}

impl<'a> Checker<'a> {
    fn new(domain: &'a Domain) -> Self {
        Checker {
            domain,
            types: TypeHierarchy::new(domain),
            predicates: first_by_name(&domain.predicates, |p| p.name.as_str()),
            functions: first_by_name(&domain.functions, |f| f.name.as_str()),
            constants: first_by_name(&domain.constants, |c| c.name.as_str()),
            undefined_name: ErrorKind::UndefinedConstant,
            in_domain_file: false,
            errors: Vec::new(),
        }
    }

    /// A span of the domain file usable as a note: synthetic unless the domain file is the one
    /// being checked (a problem's or snippet's diagnostics render against another source).
    fn domain_span(&self, span: Span) -> Span {
        if self.in_domain_file {
            span
        } else {
            Span::SYNTHETIC
        }
    }

    fn error(&mut self, kind: ErrorKind, message: String, span: Span) {
        self.errors.push(PddlError::new(kind, message, span));
    }

    fn type_spec(&mut self, spec: &TypeSpec) {
        for t in &spec.0 {
            if !self.types.is_defined(t.as_str()) {
                let hint = suggest(t.as_str(), self.domain.types.iter().map(|d| d.name.as_str()));
                self.error(ErrorKind::UndefinedType, format!("undefined type `{t}`{hint}"), t.span);
            }
        }
    }

    /// Types exist and names are unique within the list.
    fn typed_list(&mut self, list: &[TypedName], what: &str) {
        let mut seen: HashMap<&str, &Name> = HashMap::new();
        for t in list {
            self.type_spec(&t.ty);
            if let Some(first) = seen.get(t.name.as_str()) {
                let first_span = first.span;
                self.errors.push(
                    PddlError::new(
                        ErrorKind::Duplicate,
                        format!("duplicate {what} `{}`", t.name),
                        t.name.span,
                    )
                    .with_note(first_span, "first declared here"),
                );
            } else {
                seen.insert(t.name.as_str(), &t.name);
            }
        }
    }

    fn duplicates<T>(&mut self, items: &[T], what: &str, key: impl Fn(&T) -> &Name) {
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for it in items {
            let n = key(it);
            if let Some(&first) = seen.get(n.as_str()) {
                self.errors.push(
                    PddlError::new(ErrorKind::Duplicate, format!("duplicate {what} `{n}`"), n.span)
                        .with_note(first, "first defined here"),
                );
            } else {
                seen.insert(n.as_str(), n.span);
            }
        }
    }

    fn domain_declarations(&mut self) {
        let d = self.domain;
        // Types: parents defined, no cycles. A type listed twice gets both parents (multiple
        // inheritance, as Fast Downward reads the IPC's storage domain).
        for t in &d.types {
            self.type_spec(&t.parent);
            if t.name.as_str() != "object" && self.types.is_cyclic(t.name.as_str()) {
                self.error(
                    ErrorKind::TypeMismatch,
                    format!("type `{}` is its own ancestor (cyclic type hierarchy)", t.name),
                    t.name.span,
                );
            }
        }
        self.typed_list(&d.constants, "constant");
        self.duplicates(&d.predicates, "predicate", |p| &p.name);
        // Parameter names of declarations are documentation only (`(in ?obj ?obj)` appears in
        // the IPC's logistics), so only their types are checked.
        for p in &d.predicates {
            p.params.iter().for_each(|t| self.type_spec(&t.ty));
        }
        self.duplicates(&d.functions, "function", |f| &f.name);
        for f in &d.functions {
            f.params.iter().for_each(|t| self.type_spec(&t.ty));
            if f.name.as_str() == TOTAL_COST && !f.params.is_empty() {
                self.error(
                    ErrorKind::InvalidCost,
                    "`total-cost` takes no parameters".to_string(),
                    f.span,
                );
            }
        }
        self.duplicates(&d.actions, "action", |a| &a.name);
    }

    fn action(&mut self, a: &'a ActionSchema) {
        self.typed_list(&a.params, "parameter");
        let mut scope = Scope::default();
        scope.push(&a.params);
        self.condition(&a.precondition, &mut scope);
        self.effect(&a.effect, &mut scope);
    }

    /// The type of a term, or `None` after reporting it undefined.
    fn term_type(&mut self, t: &Term, scope: &Scope<'a>) -> Option<(&'a TypeSpec, bool)> {
        match t {
            Term::Var(v) => match scope.lookup(v.as_str()) {
                Some(tn) => Some((&tn.ty, true)),
                None => {
                    let hint = suggest(v.as_str(), scope.vars.iter().map(|t| t.name.as_str()));
                    self.error(
                        ErrorKind::UndefinedVariable,
                        format!("undefined variable `{v}`{hint}"),
                        v.span,
                    );
                    None
                }
            },
            Term::Const(c) => match self.constants.get(c.as_str()) {
                Some(tn) => Some((&tn.ty, false)),
                None => {
                    let what = if self.undefined_name == ErrorKind::UndefinedObject {
                        "object or constant"
                    } else {
                        "constant"
                    };
                    let hint = suggest(c.as_str(), self.constants.keys().copied());
                    self.error(
                        self.undefined_name,
                        format!("undefined {what} `{c}`{hint}"),
                        c.span,
                    );
                    None
                }
            },
        }
    }

    /// Arity and argument types of `args` against `params` of the symbol `what name`.
    fn arguments(&mut self, sig: Signature<'_>, args: &[Term], span: Span, scope: &Scope<'a>) {
        let Signature { what, name, params, decl_span } = sig;
        if args.len() != params.len() {
            self.errors.push(
                PddlError::new(
                    ErrorKind::ArityMismatch,
                    format!(
                        "{what} `{name}` takes {} argument{}, found {}",
                        params.len(),
                        if params.len() == 1 { "" } else { "s" },
                        args.len()
                    ),
                    span,
                )
                .with_note(self.domain_span(decl_span), "declared here"),
            );
            for a in args {
                self.term_type(a, scope);
            }
            return;
        }
        for (i, (arg, param)) in args.iter().zip(params).enumerate() {
            let Some((ty, is_var)) = self.term_type(arg, scope) else { continue };
            let ok = if is_var {
                self.types.may_fit(ty, &param.ty)
            } else {
                self.types.fits(ty, &param.ty)
            };
            if !ok {
                self.errors.push(
                    PddlError::new(
                        ErrorKind::TypeMismatch,
                        format!(
                            "argument {} of {what} `{name}`: `{}` has type `{}`, expected `{}`",
                            i + 1,
                            arg.name(),
                            show_type(ty),
                            show_type(&param.ty)
                        ),
                        arg.name().span,
                    )
                    .with_note(self.domain_span(param.name.span), "parameter declared here"),
                );
            }
        }
    }

    fn atom(&mut self, a: &Atom, scope: &mut Scope<'a>) {
        let Some(decl) = self.predicates.get(a.predicate.as_str()).copied() else {
            let hint = suggest(
                a.predicate.as_str(),
                self.domain.predicates.iter().map(|p| p.name.as_str()),
            );
            self.error(
                ErrorKind::UndefinedPredicate,
                format!("undefined predicate `{}`{hint}", a.predicate),
                a.predicate.span,
            );
            for t in &a.args {
                self.term_type(t, scope);
            }
            return;
        };
        let sig = Signature {
            what: "predicate",
            name: &a.predicate,
            params: &decl.params,
            decl_span: decl.span,
        };
        self.arguments(sig, &a.args, a.span, scope);
    }

    fn quantified(&mut self, params: &'a [TypedName], scope: &mut Scope<'a>) -> usize {
        self.typed_list(params, "variable");
        let len = scope.vars.len();
        scope.push(params);
        len
    }

    fn condition(&mut self, c: &'a Condition, scope: &mut Scope<'a>) {
        match c {
            Condition::And(cs) | Condition::Or(cs) => {
                for c in cs {
                    self.condition(c, scope);
                }
            }
            Condition::Not(c) => self.condition(c, scope),
            Condition::Imply(a, b) => {
                self.condition(a, scope);
                self.condition(b, scope);
            }
            Condition::Atom(a) => self.atom(a, scope),
            Condition::Equal { left, right, .. } => {
                self.term_type(left, scope);
                self.term_type(right, scope);
            }
            Condition::Exists { params, body, .. } | Condition::Forall { params, body, .. } => {
                let len = self.quantified(params, scope);
                self.condition(body, scope);
                scope.truncate(len);
            }
        }
    }

    fn function_term(&mut self, f: &FunctionTerm, scope: &mut Scope<'a>) -> bool {
        let Some(decl) = self.functions.get(f.name.as_str()).copied() else {
            self.error(
                ErrorKind::UndefinedFunction,
                format!("undefined function `{}` (declare it in `(:functions ...)`)", f.name),
                f.name.span,
            );
            return false;
        };
        let sig = Signature {
            what: "function",
            name: &f.name,
            params: &decl.params,
            decl_span: decl.span,
        };
        self.arguments(sig, &f.args, f.span, scope);
        true
    }

    fn effect(&mut self, e: &'a Effect, scope: &mut Scope<'a>) {
        match e {
            Effect::And(es) => {
                for e in es {
                    self.effect(e, scope);
                }
            }
            Effect::Add(a) | Effect::Delete(a) => self.atom(a, scope),
            Effect::Forall { params, body, .. } => {
                let len = self.quantified(params, scope);
                self.effect(body, scope);
                scope.truncate(len);
            }
            Effect::When { condition, body, .. } => {
                self.condition(condition, scope);
                self.effect(body, scope);
            }
            Effect::IncreaseCost { function, amount, span } => {
                if function.name.as_str() != TOTAL_COST {
                    self.error(
                        ErrorKind::InvalidCost,
                        format!(
                            "only `(total-cost)` can be increased, found `({})`",
                            function.name
                        ),
                        function.span,
                    );
                } else {
                    self.function_term(function, scope);
                }
                match amount {
                    NumericExpr::Number(n) if *n < 0 => self.error(
                        ErrorKind::InvalidCost,
                        format!("action costs must be non-negative, found {n}"),
                        *span,
                    ),
                    NumericExpr::Number(_) => {}
                    NumericExpr::Function(f) => {
                        if f.name.as_str() == TOTAL_COST {
                            self.error(
                                ErrorKind::InvalidCost,
                                "`total-cost` cannot be used as a cost amount".to_string(),
                                f.span,
                            );
                        } else {
                            self.function_term(f, scope);
                        }
                    }
                }
            }
        }
    }

    fn add_objects(&mut self, problem: &'a Problem) {
        self.undefined_name = ErrorKind::UndefinedObject;
        for o in &problem.objects {
            self.constants.entry(o.name.as_str()).or_insert(o);
        }
    }

    fn problem(&mut self, p: &'a Problem) {
        let d = self.domain;
        if p.domain_name != d.name {
            self.errors.push(
                PddlError::new(
                    ErrorKind::DomainMismatch,
                    format!(
                        "problem `{}` is for domain `{}`, but the domain is `{}`",
                        p.name, p.domain_name, d.name
                    ),
                    p.domain_name.span,
                )
                .with_note(self.domain_span(d.name.span), "domain name"),
            );
        }
        // Objects: types exist, unique, and not clashing with a constant of another type.
        self.typed_list(&p.objects, "object");
        for o in &p.objects {
            if let Some(c) = d.constants.iter().find(|c| c.name == o.name) {
                if c.ty != o.ty {
                    self.errors.push(
                        PddlError::new(
                            ErrorKind::Duplicate,
                            format!(
                                "object `{}` redeclares a domain constant with another type",
                                o.name
                            ),
                            o.name.span,
                        )
                        .with_note(self.domain_span(c.name.span), "constant declared here"),
                    );
                }
            }
        }
        self.add_objects(p);
        let mut scope = Scope::default();
        let mut assigned: HashMap<(String, Vec<String>), (Span, i64)> = HashMap::new();
        for item in &p.init {
            match item {
                InitItem::Atom(a) => self.atom(a, &mut scope),
                InitItem::Assign { function, value, span } => {
                    if !self.function_term(function, &mut scope) {
                        continue;
                    }
                    let key = (
                        function.name.text.clone(),
                        function.args.iter().map(|t| t.name().text.clone()).collect(),
                    );
                    // Repeating the same value is harmless (Fast Downward warns); a different
                    // value is a contradiction.
                    match assigned.get(&key) {
                        Some(&(first, v)) if v != *value => self.errors.push(
                            PddlError::new(
                                ErrorKind::Duplicate,
                                format!(
                                    "conflicting initial values for `({})`: {v} and {value}",
                                    key.0
                                ),
                                *span,
                            )
                            .with_note(first, "first assigned here"),
                        ),
                        Some(_) => {}
                        None => {
                            assigned.insert(key, (*span, *value));
                        }
                    }
                    if *value < 0 {
                        self.error(
                            ErrorKind::InvalidCost,
                            format!("function values must be non-negative (they are costs), found {value}"),
                            *span,
                        );
                    }
                }
            }
        }
        self.condition(&p.goal, &mut scope);
        for pref in &p.preferences {
            self.condition(&pref.condition, &mut scope);
        }
        if let Some(m) = &p.metric {
            if !m.minimize {
                self.error(
                    ErrorKind::Unsupported,
                    "only `minimize` metrics are supported".to_string(),
                    m.span,
                );
            }
            if m.cost_weight != 0 && !self.functions.contains_key(TOTAL_COST) {
                self.error(
                    ErrorKind::UndefinedFunction,
                    "the metric uses `(total-cost)`, but the domain declares no `(total-cost)` function"
                        .to_string(),
                    m.span,
                );
            }
            if m.cost_weight < 0 || m.preference_weights.values().any(|&w| w < 0) {
                self.error(
                    ErrorKind::NonLinearMetric,
                    "metric weights must be non-negative for a minimisation".to_string(),
                    m.span,
                );
            }
            for name in m.preference_weights.keys() {
                if !p.preferences.iter().any(|q| q.name.as_str() == name) {
                    self.error(
                        ErrorKind::UndefinedPreference,
                        format!(
                            "the metric names preference `{name}`, which the goal does not define"
                        ),
                        m.span,
                    );
                }
            }
        }
    }
}

/// What an argument list is checked against.
struct Signature<'s> {
    what: &'static str,
    name: &'s Name,
    params: &'s [TypedName],
    decl_span: Span,
}

/// ` (did you mean `x`?)` for the closest candidate within a small edit distance, else "".
/// Ties go to the alphabetically first candidate, so messages are deterministic.
fn suggest<'c>(name: &str, candidates: impl Iterator<Item = &'c str>) -> String {
    let limit = (name.chars().count() / 3).clamp(1, 3);
    let best = candidates
        .filter(|c| *c != name)
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min();
    match best {
        Some((_, c)) => format!(" (did you mean `{c}`?)"),
        None => String::new(),
    }
}

/// Edit distance over characters, a swap of neighbours counting as one edit (optimal string
/// alignment), since transposed letters are the commonest typo.
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let w = b.len() + 1;
    // d[i * w + j] = distance between a[..i] and b[..j].
    let mut d = vec![0usize; (a.len() + 1) * w];
    for i in 0..=a.len() {
        for j in 0..=b.len() {
            d[i * w + j] = if i == 0 || j == 0 {
                i + j
            } else {
                let cost = usize::from(a[i - 1] != b[j - 1]);
                let mut v = (d[(i - 1) * w + j] + 1)
                    .min(d[i * w + j - 1] + 1)
                    .min(d[(i - 1) * w + j - 1] + cost);
                if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                    v = v.min(d[(i - 2) * w + j - 2] + 1);
                }
                v
            };
        }
    }
    d[a.len() * w + b.len()]
}

fn show_type(t: &TypeSpec) -> String {
    match t.0.as_slice() {
        [one] => one.to_string(),
        many => {
            let names: Vec<_> = many.iter().map(|n| n.as_str()).collect();
            format!("(either {})", names.join(" "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pddl::{parse_condition, parse_domain};

    #[test]
    fn undefined_names_suggest_close_candidates() {
        let d = parse_domain(
            "(define (domain d) (:requirements :typing) (:types item place)
               (:constants counter - place)
               (:predicates (item-at ?i - item ?l - place) (holding ?i - item)))",
        )
        .unwrap();
        let params = [TypedName {
            name: Name::synthetic("?item"),
            ty: TypeSpec::single(Name::synthetic("item")),
        }];
        let cases = [
            ("(itme-at ?item counter)", "undefined predicate `itme-at` (did you mean `item-at`?)"),
            ("(item-at ?itme counter)", "undefined variable `?itme` (did you mean `?item`?)"),
            ("(item-at ?item countr)", "undefined constant `countr` (did you mean `counter`?)"),
            ("(grasped ?item)", "undefined predicate `grasped`"),
        ];
        for (text, want) in cases {
            let c = parse_condition(text).unwrap();
            let errs = check_condition(&d, &params, &c).unwrap_err();
            assert_eq!(errs[0].message, want);
        }
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("?itme", "?item"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
    }
}
