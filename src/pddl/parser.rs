//! The parser: s-expressions to the AST. Purely syntactic; names are resolved by the checker
//! (`check.rs`). Requirements are validated here (unknown flags are errors) and expanded
//! (`:adl` implies its parts), so `Domain::has_requirement` answers for implied flags too.

use super::ast::*;
use super::error::{ErrorKind, PddlError};
use super::sexpr::{read_one, SExpr};
use std::borrow::Cow;
use std::collections::BTreeMap;

type R<T> = Result<T, PddlError>;

/// A literal: an atom or its negation, as written in fix snippets (`"(not (door-open ?d))"`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Literal {
    pub positive: bool,
    pub atom: Atom,
}

impl Literal {
    /// The literal as a precondition / goal condition.
    pub fn to_condition(&self) -> Condition {
        let a = Condition::Atom(self.atom.clone());
        if self.positive {
            a
        } else {
            Condition::Not(Box::new(a))
        }
    }

    /// The literal as an effect (add or delete).
    pub fn to_effect(&self) -> Effect {
        if self.positive {
            Effect::Add(self.atom.clone())
        } else {
            Effect::Delete(self.atom.clone())
        }
    }
}

/// A lower-cased name. Atoms are ASCII (the reader guarantees it), so ASCII lower-casing is
/// exact, and most PDDL is lower-case already: no second allocation then.
fn name(text: &str, span: Span) -> Name {
    let text = if text.bytes().any(|b| b.is_ascii_uppercase()) {
        text.to_ascii_lowercase()
    } else {
        text.to_string()
    };
    Name { text, span }
}

fn err(kind: ErrorKind, message: impl Into<String>, span: Span) -> PddlError {
    PddlError::new(kind, message, span)
}

fn syntax(message: impl Into<String>, span: Span) -> PddlError {
    err(ErrorKind::Syntax, message, span)
}

fn is_kw(e: &SExpr<'_>, kw: &str) -> bool {
    matches!(e, SExpr::Atom(t, _) if t.eq_ignore_ascii_case(kw))
}

/// The head keyword of a list, lower-cased, if it starts with an atom (borrowed when it is
/// lower-case already).
fn head_of<'a>(items: &[SExpr<'a>]) -> Option<Cow<'a, str>> {
    items.first().and_then(|e| e.as_atom()).map(|t| {
        if t.bytes().any(|b| b.is_ascii_uppercase()) {
            Cow::Owned(t.to_ascii_lowercase())
        } else {
            Cow::Borrowed(t)
        }
    })
}

fn expect_list<'s, 'a>(e: &'s SExpr<'a>, what: &str) -> R<&'s [SExpr<'a>]> {
    e.as_list().ok_or_else(|| syntax(format!("expected {what}, found {}", e.describe()), e.span()))
}

/// A name (object, constant, predicate, type, action): not a variable, keyword or `-`.
fn expect_name(e: &SExpr<'_>, what: &str) -> R<Name> {
    match e {
        SExpr::Atom(t, span) if !t.starts_with('?') && !t.starts_with(':') && *t != "-" => {
            Ok(name(t, *span))
        }
        _ => Err(syntax(format!("expected {what}, found {}", e.describe()), e.span())),
    }
}

fn expect_variable(e: &SExpr<'_>) -> R<Name> {
    match e {
        SExpr::Atom(t, span) if t.starts_with('?') && t.len() > 1 => Ok(name(t, *span)),
        _ => Err(syntax(format!("expected a variable `?name`, found {}", e.describe()), e.span())),
    }
}

fn parse_term(e: &SExpr<'_>) -> R<Term> {
    match e {
        SExpr::Atom(t, span) if t.starts_with('?') => {
            if t.len() == 1 {
                return Err(syntax("`?` needs a variable name", *span));
            }
            Ok(Term::Var(name(t, *span)))
        }
        SExpr::Atom(t, span) if !t.starts_with(':') && *t != "-" => Ok(Term::Const(name(t, *span))),
        SExpr::List(..) => Err(err(
            ErrorKind::Unsupported,
            format!("expected a variable or object name, found {} (function terms as arguments are not supported)", e.describe()),
            e.span(),
        )),
        _ => Err(syntax(format!("expected a variable or object name, found {}", e.describe()), e.span())),
    }
}

/// `either`-aware type after a `-`.
fn parse_type_spec(e: &SExpr<'_>) -> R<TypeSpec> {
    match e {
        SExpr::Atom(..) => Ok(TypeSpec::single(expect_name(e, "a type name")?)),
        SExpr::List(items, span) => {
            if !items.first().is_some_and(|h| is_kw(h, "either")) {
                return Err(syntax(
                    format!("expected a type or `(either ...)`, found {}", e.describe()),
                    *span,
                ));
            }
            let members =
                items[1..].iter().map(|m| expect_name(m, "a type name")).collect::<R<Vec<_>>>()?;
            if members.is_empty() {
                return Err(syntax("`(either)` needs at least one type", *span));
            }
            Ok(TypeSpec(members))
        }
    }
}

/// `a b - t c - (either u v) d` into `(name, type)` pairs; untyped names get `object`.
fn parse_typed_list(items: &[SExpr<'_>], variables: bool) -> R<Vec<TypedName>> {
    let mut out = Vec::new();
    let mut pending: Vec<Name> = Vec::new();
    let mut i = 0;
    while i < items.len() {
        let item = &items[i];
        if is_kw(item, "-") {
            let Some(ty_expr) = items.get(i + 1) else {
                return Err(syntax("`-` must be followed by a type", item.span()));
            };
            if pending.is_empty() {
                return Err(syntax("`-` with no names before it", item.span()));
            }
            let ty = parse_type_spec(ty_expr)?;
            out.extend(pending.drain(..).map(|name| TypedName { name, ty: ty.clone() }));
            i += 2;
            continue;
        }
        let name = if variables { expect_variable(item)? } else { expect_name(item, "a name")? };
        pending.push(name);
        i += 1;
    }
    out.extend(pending.into_iter().map(|name| TypedName { name, ty: TypeSpec::object() }));
    Ok(out)
}

fn parse_types(items: &[SExpr<'_>]) -> R<Vec<TypeDecl>> {
    Ok(parse_typed_list(items, false)?
        .into_iter()
        .map(|t| TypeDecl { name: t.name, parent: t.ty })
        .collect())
}

/// Parses requirement flags, then adds the implied ones; the result is sorted and unique.
fn parse_requirements(items: &[SExpr<'_>]) -> R<Vec<Requirement>> {
    let mut reqs = Vec::new();
    for item in items {
        let SExpr::Atom(t, span) = item else {
            return Err(syntax(
                format!("expected a requirement flag, found {}", item.describe()),
                item.span(),
            ));
        };
        match Requirement::from_keyword(t) {
            Some(r) => reqs.push(r),
            None => {
                return Err(err(
                    ErrorKind::UnsupportedRequirement,
                    format!("unsupported requirement {}", t.to_lowercase()),
                    *span,
                ))
            }
        }
    }
    Ok(expand_requirements(reqs))
}

/// Adds implied requirements (`:adl`, `:quantified-preconditions`); sorted and unique.
pub fn expand_requirements(mut reqs: Vec<Requirement>) -> Vec<Requirement> {
    use Requirement::*;
    if reqs.contains(&Adl) {
        reqs.extend([
            Strips,
            Typing,
            NegativePreconditions,
            DisjunctivePreconditions,
            Equality,
            QuantifiedPreconditions,
            ConditionalEffects,
        ]);
    }
    if reqs.contains(&QuantifiedPreconditions) {
        reqs.extend([ExistentialPreconditions, UniversalPreconditions]);
    }
    reqs.sort();
    reqs.dedup();
    reqs
}

fn parse_atom_items(items: &[SExpr<'_>], span: Span) -> R<Atom> {
    let Some(head) = items.first() else {
        return Err(syntax("expected an atom `(predicate args...)`, found `()`", span));
    };
    let predicate = expect_name(head, "a predicate name")?;
    let args = items[1..].iter().map(parse_term).collect::<R<Vec<_>>>()?;
    Ok(Atom { predicate, args, span })
}

fn parse_atom(e: &SExpr<'_>) -> R<Atom> {
    let items = expect_list(e, "an atom `(predicate args...)`")?;
    parse_atom_items(items, e.span())
}

fn arity(items: &[SExpr<'_>], n: usize, head: &str, span: Span) -> R<()> {
    if items.len() != n + 1 {
        return Err(syntax(
            format!(
                "`{head}` takes {n} argument{}, found {}",
                if n == 1 { "" } else { "s" },
                items.len().saturating_sub(1)
            ),
            span,
        ));
    }
    Ok(())
}

fn parse_function_term(e: &SExpr<'_>) -> R<FunctionTerm> {
    let items = expect_list(e, "a function term like `(total-cost)`")?;
    let Some(head) = items.first() else {
        return Err(syntax("expected a function term, found `()`", e.span()));
    };
    let name = expect_name(head, "a function name")?;
    let args = items[1..].iter().map(parse_term).collect::<R<Vec<_>>>()?;
    Ok(FunctionTerm { name, args, span: e.span() })
}

/// An integer literal; `3.0` is accepted as 3, `2.5` is not.
fn parse_integer(e: &SExpr<'_>) -> Option<i64> {
    let t = e.as_atom()?;
    if let Ok(v) = t.parse::<i64>() {
        return Some(v);
    }
    let f: f64 = t.parse().ok()?;
    (f.is_finite() && f.fract() == 0.0 && f.abs() < 9.0e15).then_some(f as i64)
}

fn is_number(e: &SExpr<'_>) -> bool {
    e.as_atom().is_some_and(|t| {
        t.parse::<f64>().is_ok()
            && t.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '+' || c == '.')
    })
}

fn parse_condition_expr(e: &SExpr<'_>) -> R<Condition> {
    let span = e.span();
    let items = expect_list(e, "a condition")?;
    let Some(head) = head_of(items) else {
        if items.is_empty() {
            return Ok(Condition::truth());
        }
        return Err(syntax("expected a condition, found a list starting with a list", span));
    };
    match &*head {
        "and" => Ok(Condition::And(items[1..].iter().map(parse_condition_expr).collect::<R<_>>()?)),
        "or" => Ok(Condition::Or(items[1..].iter().map(parse_condition_expr).collect::<R<_>>()?)),
        "not" => {
            arity(items, 1, "not", span)?;
            Ok(Condition::Not(Box::new(parse_condition_expr(&items[1])?)))
        }
        "imply" => {
            arity(items, 2, "imply", span)?;
            Ok(Condition::Imply(
                Box::new(parse_condition_expr(&items[1])?),
                Box::new(parse_condition_expr(&items[2])?),
            ))
        }
        "exists" | "forall" => {
            arity(items, 2, &head, span)?;
            let vars = expect_list(&items[1], "a parameter list")?;
            let params = parse_typed_list(vars, true)?;
            let body = Box::new(parse_condition_expr(&items[2])?);
            Ok(if head == "exists" {
                Condition::Exists { params, body, span }
            } else {
                Condition::Forall { params, body, span }
            })
        }
        "=" => {
            arity(items, 2, "=", span)?;
            if items[1..].iter().any(|x| x.as_list().is_some() || is_number(x)) {
                return Err(err(
                    ErrorKind::Unsupported,
                    "numeric comparisons are not supported",
                    span,
                ));
            }
            Ok(Condition::Equal {
                left: parse_term(&items[1])?,
                right: parse_term(&items[2])?,
                span,
            })
        }
        "<" | ">" | "<=" | ">=" => Err(err(
            ErrorKind::Unsupported,
            format!("numeric comparison `{head}` is not supported"),
            span,
        )),
        "preference" => Err(err(
            ErrorKind::Unsupported,
            "preferences are supported only in the top-level conjunction of the goal",
            span,
        )),
        _ if head.starts_with(':') => {
            Err(syntax(format!("unexpected keyword `{head}` in a condition"), span))
        }
        _ => Ok(Condition::Atom(parse_atom_items(items, span)?)),
    }
}

fn parse_effect_expr(e: &SExpr<'_>) -> R<Effect> {
    let span = e.span();
    let items = expect_list(e, "an effect")?;
    let Some(head) = head_of(items) else {
        if items.is_empty() {
            return Ok(Effect::And(Vec::new()));
        }
        return Err(syntax("expected an effect, found a list starting with a list", span));
    };
    match &*head {
        "and" => Ok(Effect::And(items[1..].iter().map(parse_effect_expr).collect::<R<_>>()?)),
        "not" => {
            arity(items, 1, "not", span)?;
            let atom = parse_atom(&items[1])?;
            if atom.predicate.as_str() == "=" {
                return Err(syntax("equality cannot be an effect", span));
            }
            Ok(Effect::Delete(atom))
        }
        "forall" => {
            arity(items, 2, "forall", span)?;
            let vars = expect_list(&items[1], "a parameter list")?;
            let params = parse_typed_list(vars, true)?;
            Ok(Effect::Forall { params, body: Box::new(parse_effect_expr(&items[2])?), span })
        }
        "when" => {
            arity(items, 2, "when", span)?;
            Ok(Effect::When {
                condition: parse_condition_expr(&items[1])?,
                body: Box::new(parse_effect_expr(&items[2])?),
                span,
            })
        }
        "increase" => {
            arity(items, 2, "increase", span)?;
            let function = parse_function_term(&items[1])?;
            let amount = if let Some(n) = parse_integer(&items[2]) {
                NumericExpr::Number(n)
            } else if items[2].as_list().is_some() {
                NumericExpr::Function(parse_function_term(&items[2])?)
            } else {
                return Err(err(
                    ErrorKind::Unsupported,
                    format!(
                        "expected an integer or a function term, found {}",
                        items[2].describe()
                    ),
                    items[2].span(),
                ));
            };
            Ok(Effect::IncreaseCost { function, amount, span })
        }
        "decrease" | "assign" | "scale-up" | "scale-down" => Err(err(
            ErrorKind::Unsupported,
            format!("numeric effect `{head}` is not supported (only `(increase (total-cost) N)`)"),
            span,
        )),
        "=" => Err(syntax("equality cannot be an effect", span)),
        "or" | "exists" | "imply" => {
            Err(syntax(format!("`{head}` is not allowed in an effect"), span))
        }
        _ if head.starts_with(':') => {
            Err(syntax(format!("unexpected keyword `{head}` in an effect"), span))
        }
        _ => Ok(Effect::Add(parse_atom_items(items, span)?)),
    }
}

/// `(define (KIND NAME) sections...)`: the name and the section lists.
fn parse_define<'s, 'a>(root: &'s SExpr<'a>, kind: &str) -> R<(Name, &'s [SExpr<'a>])> {
    let items = expect_list(root, &format!("`(define ({kind} NAME) ...)`"))?;
    if !items.first().is_some_and(|h| is_kw(h, "define")) {
        return Err(syntax(
            format!("expected `(define ({kind} NAME) ...)`, found {}", root.describe()),
            root.span(),
        ));
    }
    let Some(header) = items.get(1) else {
        return Err(syntax(format!("`define` needs a `({kind} NAME)` header"), root.span()));
    };
    let h = expect_list(header, &format!("`({kind} NAME)`"))?;
    if h.len() != 2 || !is_kw(&h[0], kind) {
        let found = h.first().and_then(|x| x.as_atom()).unwrap_or("");
        let msg = if !found.is_empty() && !found.eq_ignore_ascii_case(kind) {
            format!("expected a {kind} definition `({kind} NAME)`, found `({found} ...)`")
        } else {
            format!("expected `({kind} NAME)`")
        };
        return Err(syntax(msg, header.span()));
    }
    let name = expect_name(&h[1], &format!("a {kind} name"))?;
    Ok((name, &items[2..]))
}

/// A section `(:keyword ...)`: its lower-cased keyword and contents.
fn section<'s, 'a>(e: &'s SExpr<'a>) -> R<(String, &'s [SExpr<'a>])> {
    let items = expect_list(e, "a section like `(:predicates ...)`")?;
    match head_of(items) {
        Some(h) if h.starts_with(':') => Ok((h.into_owned(), &items[1..])),
        _ => Err(syntax(
            format!("expected a section like `(:predicates ...)`, found {}", e.describe()),
            e.span(),
        )),
    }
}

fn once(seen: &mut Vec<String>, kw: &str, span: Span) -> R<()> {
    if seen.iter().any(|s| s == kw) {
        return Err(err(ErrorKind::Duplicate, format!("section `{kw}` appears twice"), span));
    }
    seen.push(kw.to_string());
    Ok(())
}

fn parse_predicate_decls(items: &[SExpr<'_>]) -> R<Vec<PredicateDecl>> {
    items
        .iter()
        .map(|p| {
            let l = expect_list(p, "a predicate declaration `(name ?x - type ...)`")?;
            let Some(head) = l.first() else {
                return Err(syntax("empty predicate declaration", p.span()));
            };
            let name = expect_name(head, "a predicate name")?;
            Ok(PredicateDecl { name, params: parse_typed_list(&l[1..], true)?, span: p.span() })
        })
        .collect()
}

fn parse_function_decls(items: &[SExpr<'_>]) -> R<Vec<FunctionDecl>> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < items.len() {
        let f = &items[i];
        if is_kw(f, "-") {
            match items.get(i + 1) {
                Some(t) if is_kw(t, "number") => {
                    i += 2;
                    continue;
                }
                Some(t) => {
                    return Err(err(
                        ErrorKind::Unsupported,
                        format!("function type {} is not supported (only `number`)", t.describe()),
                        t.span(),
                    ))
                }
                None => return Err(syntax("`-` must be followed by a type", f.span())),
            }
        }
        let l = expect_list(f, "a function declaration `(name ?x - type ...)`")?;
        let Some(head) = l.first() else {
            return Err(syntax("empty function declaration", f.span()));
        };
        let name = expect_name(head, "a function name")?;
        out.push(FunctionDecl { name, params: parse_typed_list(&l[1..], true)?, span: f.span() });
        i += 1;
    }
    Ok(out)
}

fn parse_action(items: &[SExpr<'_>], span: Span) -> R<ActionSchema> {
    let Some(name_expr) = items.first() else {
        return Err(syntax("`:action` needs a name", span));
    };
    let name = expect_name(name_expr, "an action name")?;
    let mut params = None;
    let mut precondition = None;
    let mut effect = None;
    let mut i = 1;
    while i < items.len() {
        let key = &items[i];
        let Some(kw) = key.as_atom().filter(|k| k.starts_with(':')) else {
            return Err(syntax(
                format!(
                    "expected `:parameters`, `:precondition` or `:effect`, found {}",
                    key.describe()
                ),
                key.span(),
            ));
        };
        let kw = kw.to_ascii_lowercase();
        let Some(value) = items.get(i + 1) else {
            return Err(syntax(format!("`{kw}` needs a value"), key.span()));
        };
        let dup = || {
            err(ErrorKind::Duplicate, format!("`{kw}` given twice in action `{name}`"), key.span())
        };
        match kw.as_str() {
            ":parameters" => {
                if params.is_some() {
                    return Err(dup());
                }
                params = Some(parse_typed_list(expect_list(value, "a parameter list")?, true)?);
            }
            ":precondition" => {
                if precondition.is_some() {
                    return Err(dup());
                }
                precondition = Some(parse_condition_expr(value)?);
            }
            ":effect" => {
                if effect.is_some() {
                    return Err(dup());
                }
                effect = Some(parse_effect_expr(value)?);
            }
            _ => return Err(syntax(format!("unknown action key `{kw}`"), key.span())),
        }
        i += 2;
    }
    Ok(ActionSchema {
        name,
        params: params.unwrap_or_default(),
        precondition: precondition.unwrap_or_else(Condition::truth),
        effect: effect.unwrap_or(Effect::And(Vec::new())),
        internal: false,
        span,
    })
}

/// Parses a domain file.
/// The names of `;; cogent: agent NAME [NAME...]` comment lines (any number of `;`), in order.
pub fn agent_hints(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for line in text.lines() {
        let Some(rest) = line.trim_start().strip_prefix(';') else { continue };
        let rest = rest.trim_start_matches(';').trim_start();
        let Some(rest) = rest.strip_prefix("cogent:") else { continue };
        let mut words = rest.split_whitespace();
        if words.next() != Some("agent") {
            continue;
        }
        for w in words {
            let w = w.to_lowercase();
            if !out.contains(&w) {
                out.push(w);
            }
        }
    }
    out
}

pub fn parse_domain(text: &str) -> Result<Domain, PddlError> {
    let root = read_one(text)?;
    let (name, sections) = parse_define(&root, "domain")?;
    let mut domain = Domain {
        name,
        requirements: Vec::new(),
        types: Vec::new(),
        constants: Vec::new(),
        predicates: Vec::new(),
        functions: Vec::new(),
        actions: Vec::new(),
        agent_hints: agent_hints(text),
        span: root.span(),
    };
    let mut seen = Vec::new();
    for s in sections {
        let (kw, body) = section(s)?;
        match kw.as_str() {
            ":requirements" => {
                once(&mut seen, &kw, s.span())?;
                domain.requirements = parse_requirements(body)?;
            }
            ":types" => {
                once(&mut seen, &kw, s.span())?;
                domain.types = parse_types(body)?;
            }
            ":constants" => {
                once(&mut seen, &kw, s.span())?;
                domain.constants = parse_typed_list(body, false)?;
            }
            ":predicates" => {
                once(&mut seen, &kw, s.span())?;
                domain.predicates = parse_predicate_decls(body)?;
            }
            ":functions" => {
                once(&mut seen, &kw, s.span())?;
                domain.functions = parse_function_decls(body)?;
            }
            ":action" => domain.actions.push(parse_action(body, s.span())?),
            ":durative-action" | ":derived" | ":process" | ":event" | ":constraints" => {
                return Err(err(
                    ErrorKind::Unsupported,
                    format!("`{kw}` is not supported"),
                    s.span(),
                ))
            }
            _ => return Err(syntax(format!("unknown domain section `{kw}`"), s.span())),
        }
    }
    Ok(domain)
}

fn parse_init(items: &[SExpr<'_>]) -> R<Vec<InitItem>> {
    let mut out = Vec::with_capacity(items.len());
    let mut negatives: Vec<Atom> = Vec::new();
    for item in items {
        let span = item.span();
        let l = expect_list(item, "an initial fact")?;
        if l.first().is_some_and(|h| is_kw(h, "=")) {
            arity(l, 2, "=", span)?;
            let function = parse_function_term(&l[1])?;
            let Some(value) = parse_integer(&l[2]) else {
                return Err(err(
                    ErrorKind::Unsupported,
                    format!("expected an integer value, found {}", l[2].describe()),
                    l[2].span(),
                ));
            };
            out.push(InitItem::Assign { function, value, span });
            continue;
        }
        if l.first().is_some_and(|h| is_kw(h, "not")) {
            // Closed world: `(not (p a))` says what is already implied. Accepted and dropped,
            // as Fast Downward does, after checking it contradicts no positive fact.
            arity(l, 1, "not", span)?;
            let atom = parse_atom(&l[1])?;
            negatives.push(atom);
            continue;
        }
        let atom = parse_atom_items(l, span)?;
        if let Some(Term::Var(v)) = atom.args.iter().find(|t| matches!(t, Term::Var(_))) {
            return Err(syntax(
                format!("initial facts must be ground, found variable `{v}`"),
                v.span,
            ));
        }
        out.push(InitItem::Atom(atom));
    }
    if !negatives.is_empty() {
        let key = |a: &Atom| (a.predicate.clone(), a.args.clone());
        let positives: std::collections::HashSet<_> = out
            .iter()
            .filter_map(|i| if let InitItem::Atom(a) = i { Some(key(a)) } else { None })
            .collect();
        if let Some(n) = negatives.iter().find(|n| positives.contains(&key(n))) {
            return Err(syntax(
                format!(
                    "initial fact `{}` is stated both true and false",
                    super::printer::print_atom(n)
                ),
                n.span,
            ));
        }
    }
    Ok(out)
}

fn parse_preference(items: &[SExpr<'_>], span: Span, anon: &mut usize) -> R<Preference> {
    let (name, body) = match items.len() {
        3 => (expect_name(&items[1], "a preference name")?, &items[2]),
        2 => {
            *anon += 1;
            (Name::new(format!("anonymous-preference-{anon}"), span), &items[1])
        }
        _ => return Err(syntax("expected `(preference NAME condition)`", span)),
    };
    Ok(Preference { name, condition: parse_condition_expr(body)?, span })
}

fn is_preference(e: &SExpr<'_>) -> bool {
    e.as_list().is_some_and(|l| l.first().is_some_and(|h| is_kw(h, "preference")))
}

/// The goal with its top-level preferences split off.
fn parse_goal(e: &SExpr<'_>) -> R<(Condition, Vec<Preference>)> {
    let mut prefs = Vec::new();
    let mut anon = 0;
    let items = expect_list(e, "a goal condition")?;
    if is_preference(e) {
        prefs.push(parse_preference(items, e.span(), &mut anon)?);
        return Ok((Condition::truth(), prefs));
    }
    if items.first().is_some_and(|h| is_kw(h, "and")) && items[1..].iter().any(is_preference) {
        let mut hard = Vec::new();
        for c in &items[1..] {
            if is_preference(c) {
                let l = c.as_list().unwrap_or_default();
                prefs.push(parse_preference(l, c.span(), &mut anon)?);
            } else {
                hard.push(parse_condition_expr(c)?);
            }
        }
        return Ok((Condition::And(hard), prefs));
    }
    Ok((parse_condition_expr(e)?, prefs))
}

/// A linear form under construction: cost weight, preference weights, constant.
#[derive(Default)]
struct Linear {
    cost: i64,
    prefs: BTreeMap<String, i64>,
    constant: i64,
}

impl Linear {
    fn is_constant(&self) -> bool {
        self.cost == 0 && self.prefs.values().all(|&w| w == 0)
    }
    fn scale(mut self, k: i64, span: Span) -> R<Linear> {
        let ovf = || err(ErrorKind::NonLinearMetric, "metric coefficient overflows", span);
        self.cost = self.cost.checked_mul(k).ok_or_else(ovf)?;
        self.constant = self.constant.checked_mul(k).ok_or_else(ovf)?;
        for w in self.prefs.values_mut() {
            *w = w.checked_mul(k).ok_or_else(ovf)?;
        }
        Ok(self)
    }
    fn add(mut self, other: Linear, span: Span) -> R<Linear> {
        let ovf = || err(ErrorKind::NonLinearMetric, "metric coefficient overflows", span);
        self.cost = self.cost.checked_add(other.cost).ok_or_else(ovf)?;
        self.constant = self.constant.checked_add(other.constant).ok_or_else(ovf)?;
        for (p, w) in other.prefs {
            let e = self.prefs.entry(p).or_insert(0);
            *e = e.checked_add(w).ok_or_else(ovf)?;
        }
        Ok(self)
    }
}

fn parse_metric_expr(e: &SExpr<'_>) -> R<Linear> {
    let span = e.span();
    if let Some(n) = parse_integer(e) {
        return Ok(Linear { constant: n, ..Linear::default() });
    }
    let nonlinear = |m: String| err(ErrorKind::NonLinearMetric, m, span);
    let Some(items) = e.as_list() else {
        return Err(nonlinear(format!(
            "expected an integer, `(total-cost)`, `(is-violated NAME)` or arithmetic in the metric, found {}",
            e.describe()
        )));
    };
    let head = head_of(items).unwrap_or_default();
    match &*head {
        "total-cost" if items.len() == 1 => Ok(Linear { cost: 1, ..Linear::default() }),
        "is-violated" => {
            arity(items, 1, "is-violated", span)?;
            let name = expect_name(&items[1], "a preference name")?;
            let mut l = Linear::default();
            l.prefs.insert(name.text, 1);
            Ok(l)
        }
        "+" => {
            let mut acc = Linear::default();
            for x in &items[1..] {
                acc = acc.add(parse_metric_expr(x)?, span)?;
            }
            Ok(acc)
        }
        "-" => match items.len() {
            2 => parse_metric_expr(&items[1])?.scale(-1, span),
            3 => parse_metric_expr(&items[1])?
                .add(parse_metric_expr(&items[2])?.scale(-1, span)?, span),
            _ => Err(syntax("`-` takes one or two arguments", span)),
        },
        "*" => {
            let mut acc: Option<Linear> = None;
            for x in &items[1..] {
                let v = parse_metric_expr(x)?;
                acc = Some(match acc {
                    None => v,
                    Some(a) if a.is_constant() => v.scale(a.constant, span)?,
                    Some(a) if v.is_constant() => a.scale(v.constant, span)?,
                    Some(_) => {
                        return Err(nonlinear(
                            "non-linear metric: a product of two non-constant terms".to_string(),
                        ))
                    }
                });
            }
            acc.ok_or_else(|| syntax("`*` needs arguments", span))
        }
        "/" => {
            arity(items, 2, "/", span)?;
            let num = parse_metric_expr(&items[1])?;
            let den = parse_metric_expr(&items[2])?;
            if !den.is_constant() {
                return Err(nonlinear(
                    "non-linear metric: division by a non-constant term".to_string(),
                ));
            }
            let d = den.constant;
            let divisible = |x: i64| d != 0 && x % d == 0;
            if !(divisible(num.cost)
                && divisible(num.constant)
                && num.prefs.values().all(|&w| divisible(w)))
            {
                return Err(nonlinear(
                    "metric division must give integer coefficients".to_string(),
                ));
            }
            Ok(Linear {
                cost: num.cost / d,
                constant: num.constant / d,
                prefs: num.prefs.into_iter().map(|(p, w)| (p, w / d)).collect(),
            })
        }
        "total-time" => Err(err(
            ErrorKind::Unsupported,
            "`total-time` is not supported (no durative actions)",
            span,
        )),
        _ => Err(nonlinear(format!(
            "metric term {} is not supported: only `(total-cost)` and `(is-violated NAME)`",
            e.describe()
        ))),
    }
}

fn parse_metric(items: &[SExpr<'_>], span: Span) -> R<Metric> {
    if items.len() != 2 {
        return Err(syntax("expected `(:metric minimize EXPR)`", span));
    }
    let minimize = if is_kw(&items[0], "minimize") {
        true
    } else if is_kw(&items[0], "maximize") {
        false
    } else {
        return Err(syntax(
            format!("expected `minimize` or `maximize`, found {}", items[0].describe()),
            items[0].span(),
        ));
    };
    let lin = parse_metric_expr(&items[1])?;
    Ok(Metric {
        minimize,
        cost_weight: lin.cost,
        preference_weights: lin.prefs.into_iter().filter(|(_, w)| *w != 0).collect(),
        constant: lin.constant,
        span,
    })
}

/// Parses a problem file.
pub fn parse_problem(text: &str) -> Result<Problem, PddlError> {
    let root = read_one(text)?;
    let (name, sections) = parse_define(&root, "problem")?;
    let mut domain_name = None;
    let mut problem = Problem {
        name,
        domain_name: Name::synthetic(""),
        requirements: Vec::new(),
        objects: Vec::new(),
        init: Vec::new(),
        goal: Condition::truth(),
        preferences: Vec::new(),
        metric: None,
        span: root.span(),
    };
    let mut seen = Vec::new();
    for s in sections {
        let (kw, body) = section(s)?;
        once(&mut seen, &kw, s.span())?;
        match kw.as_str() {
            ":domain" => {
                if body.len() != 1 {
                    return Err(syntax("expected `(:domain NAME)`", s.span()));
                }
                domain_name = Some(expect_name(&body[0], "a domain name")?);
            }
            ":requirements" => problem.requirements = parse_requirements(body)?,
            ":objects" => problem.objects = parse_typed_list(body, false)?,
            ":init" => problem.init = parse_init(body)?,
            ":goal" => {
                if body.len() != 1 {
                    return Err(syntax("expected `(:goal CONDITION)`", s.span()));
                }
                let (goal, prefs) = parse_goal(&body[0])?;
                problem.goal = goal;
                problem.preferences = prefs;
            }
            ":metric" => problem.metric = Some(parse_metric(body, s.span())?),
            ":constraints" | ":length" | ":situation" => {
                return Err(err(
                    ErrorKind::Unsupported,
                    format!("`{kw}` is not supported"),
                    s.span(),
                ))
            }
            _ => return Err(syntax(format!("unknown problem section `{kw}`"), s.span())),
        }
    }
    problem.domain_name =
        domain_name.ok_or_else(|| syntax("the problem has no `(:domain NAME)`", root.span()))?;
    if !seen.iter().any(|s| s == ":goal") {
        return Err(syntax("the problem has no `(:goal ...)`", root.span()));
    }
    Ok(problem)
}

/// Parses a condition snippet, e.g. `"(and (at ?r ?l) (not (door-open ?d)))"`.
pub fn parse_condition(text: &str) -> Result<Condition, PddlError> {
    parse_condition_expr(&read_one(text)?)
}

/// Parses an effect snippet, e.g. `"(and (microwave-on ?m) (not (idle ?m)))"`.
pub fn parse_effect(text: &str) -> Result<Effect, PddlError> {
    parse_effect_expr(&read_one(text)?)
}

/// Parses a literal snippet: `"(p ?x)"` or `"(not (p ?x))"`.
pub fn parse_literal(text: &str) -> Result<Literal, PddlError> {
    let e = read_one(text)?;
    let items = expect_list(&e, "a literal `(p ...)` or `(not (p ...))`")?;
    let lit = if items.first().is_some_and(|h| is_kw(h, "not")) {
        arity(items, 1, "not", e.span())?;
        Literal { positive: false, atom: parse_atom(&items[1])? }
    } else {
        match head_of(items).as_deref() {
            Some("and" | "or" | "imply" | "exists" | "forall" | "when" | "=" | "preference")
            | None => {
                return Err(syntax(
                    format!(
                        "expected a literal `(p ...)` or `(not (p ...))`, found {}",
                        e.describe()
                    ),
                    e.span(),
                ))
            }
            _ => Literal { positive: true, atom: parse_atom(&e)? },
        }
    };
    if lit.atom.predicate.text.starts_with(':') || lit.atom.predicate.as_str() == "=" {
        return Err(syntax("expected a literal over a predicate", lit.atom.span));
    }
    Ok(lit)
}

/// Parses a preference snippet `(preference NAME φ)`.
pub fn parse_preference_snippet(text: &str) -> Result<Preference, PddlError> {
    let e = read_one(text)?;
    let items = expect_list(&e, "`(preference NAME condition)`")?;
    if !items.first().is_some_and(|h| is_kw(h, "preference")) {
        return Err(syntax(
            format!("expected `(preference NAME condition)`, found {}", e.describe()),
            e.span(),
        ));
    }
    let mut anon = 0;
    parse_preference(items, e.span(), &mut anon)
}
