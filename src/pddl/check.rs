//! The type checker: resolves every name of a parsed domain / problem and checks arities and
//! types. It reports all errors it finds (not only the first), each with a span.
//!
//! Typing rules: a constant or object argument must be of a subtype of the parameter's type
//! (`either` = any member); a variable argument must have a type *related* to the parameter's
//! type (sub- or supertype), which is what planners accept in practice (grounding filters the
//! rest). `object` is the root type and always defined.

use super::ast::*;
use super::error::{ErrorKind, PddlError};
use std::collections::{HashMap, HashSet};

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
    /// Every declared type with all its strict ancestors (`object` implicit).
    ancestors: HashMap<&'a str, HashSet<&'a str>>,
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
        let mut parents: HashMap<&'a str, Vec<&'a str>> = HashMap::new();
        for t in &domain.types {
            let e = parents.entry(t.name.as_str()).or_default();
            e.extend(t.parent.0.iter().map(|p| p.as_str()));
        }
        let mut ancestors = HashMap::with_capacity(parents.len());
        for &t in parents.keys() {
            let mut seen: HashSet<&'a str> = HashSet::new();
            let mut stack: Vec<&'a str> = parents.get(t).cloned().unwrap_or_default();
            while let Some(p) = stack.pop() {
                if seen.insert(p) {
                    if let Some(pp) = parents.get(p) {
                        stack.extend(pp.iter().copied());
                    }
                }
            }
            ancestors.insert(t, seen);
        }
        Checker {
            domain,
            ancestors,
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

    fn type_defined(&self, t: &str) -> bool {
        t == "object" || self.ancestors.contains_key(t)
    }

    fn is_subtype(&self, a: &str, b: &str) -> bool {
        a == b || b == "object" || self.ancestors.get(a).is_some_and(|s| s.contains(b))
    }

    /// Every member of `arg` is a subtype of some member of `param`.
    fn within(&self, arg: &TypeSpec, param: &TypeSpec) -> bool {
        arg.0.iter().all(|a| param.0.iter().any(|p| self.is_subtype(a.as_str(), p.as_str())))
    }

    /// Some member of `arg` is a sub- or supertype of some member of `param`.
    fn related(&self, arg: &TypeSpec, param: &TypeSpec) -> bool {
        arg.0.iter().any(|a| {
            param.0.iter().any(|p| {
                self.is_subtype(a.as_str(), p.as_str()) || self.is_subtype(p.as_str(), a.as_str())
            })
        })
    }

    fn type_spec(&mut self, spec: &TypeSpec) {
        for t in &spec.0 {
            if !self.type_defined(t.as_str()) {
                self.error(ErrorKind::UndefinedType, format!("undefined type `{t}`"), t.span);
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
            if t.name.as_str() != "object"
                && self.ancestors.get(t.name.as_str()).is_some_and(|a| a.contains(t.name.as_str()))
            {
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
                    self.error(
                        ErrorKind::UndefinedVariable,
                        format!("undefined variable `{v}`"),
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
                    self.error(self.undefined_name, format!("undefined {what} `{c}`"), c.span);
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
            let ok = if is_var { self.related(ty, &param.ty) } else { self.within(ty, &param.ty) };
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
            self.error(
                ErrorKind::UndefinedPredicate,
                format!("undefined predicate `{}`", a.predicate),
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
        let mut assigned: HashMap<(String, Vec<String>), Span> = HashMap::new();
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
                    if let Some(&first) = assigned.get(&key) {
                        self.errors.push(
                            PddlError::new(
                                ErrorKind::Duplicate,
                                format!("function value assigned twice: `({})`", key.0),
                                *span,
                            )
                            .with_note(first, "first assigned here"),
                        );
                    } else {
                        assigned.insert(key, *span);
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

fn show_type(t: &TypeSpec) -> String {
    match t.0.as_slice() {
        [one] => one.to_string(),
        many => {
            let names: Vec<_> = many.iter().map(|n| n.as_str()).collect();
            format!("(either {})", names.join(" "))
        }
    }
}
