//! The canonical printer: AST back to PDDL text.
//!
//! Deterministic and canonical, because fingerprints (hashes) and diffs are taken of its output:
//! lower-case, two-space indentation, one declaration / conjunct / initial fact per line,
//! declaration order kept, whitespace and comments normalised away, `:requirements` sorted
//! (the parser already expanded implied flags). `parse(print(x))` equals `x` up to spans.
//! Internal (compiled) actions are printed like any other; a `; internal` comment line marks them.

use super::ast::*;
use std::fmt::Write;

/// Prints a domain as canonical PDDL.
pub fn print_domain(d: &Domain) -> String {
    let mut o = String::with_capacity(1024);
    if !d.agent_hints.is_empty() {
        let _ = writeln!(o, ";; cogent: agent {}", d.agent_hints.join(" "));
    }
    let _ = writeln!(o, "(define (domain {})", d.name);
    if !d.requirements.is_empty() {
        let reqs: Vec<_> = d.requirements.iter().map(|r| r.keyword()).collect();
        let _ = writeln!(o, "  (:requirements {})", reqs.join(" "));
    }
    if !d.types.is_empty() {
        o.push_str("  (:types");
        for t in &d.types {
            let _ = write!(o, "\n    {} - {}", t.name, type_spec(&t.parent));
        }
        o.push_str(")\n");
    }
    if !d.constants.is_empty() {
        o.push_str("  (:constants");
        typed_lines(&mut o, &d.constants, "    ");
        o.push_str(")\n");
    }
    if !d.predicates.is_empty() {
        o.push_str("  (:predicates");
        for p in &d.predicates {
            let _ = write!(o, "\n    ({}{})", p.name, params_suffix(&p.params));
        }
        o.push_str(")\n");
    }
    if !d.functions.is_empty() {
        o.push_str("  (:functions");
        for f in &d.functions {
            let _ = write!(o, "\n    ({}{})", f.name, params_suffix(&f.params));
        }
        o.push_str(")\n");
    }
    for a in &d.actions {
        if a.internal {
            o.push_str("  ; internal\n");
        }
        let _ = writeln!(o, "  (:action {}", a.name);
        let _ = writeln!(o, "    :parameters ({})", typed_inline(&a.params));
        o.push_str("    :precondition ");
        top_condition(&mut o, &a.precondition, "      ");
        o.push_str("\n    :effect ");
        top_effect(&mut o, &a.effect, "      ");
        o.push_str(")\n");
    }
    o.push_str(")\n");
    o
}

/// Prints a problem as canonical PDDL.
pub fn print_problem(p: &Problem) -> String {
    let mut o = String::with_capacity(4096);
    let _ = writeln!(o, "(define (problem {})", p.name);
    let _ = writeln!(o, "  (:domain {})", p.domain_name);
    if !p.requirements.is_empty() {
        let reqs: Vec<_> = p.requirements.iter().map(|r| r.keyword()).collect();
        let _ = writeln!(o, "  (:requirements {})", reqs.join(" "));
    }
    if !p.objects.is_empty() {
        o.push_str("  (:objects");
        typed_lines(&mut o, &p.objects, "    ");
        o.push_str(")\n");
    }
    o.push_str("  (:init");
    for item in &p.init {
        o.push_str("\n    ");
        match item {
            InitItem::Atom(a) => atom(&mut o, a),
            InitItem::Assign { function, value, .. } => {
                o.push_str("(= ");
                function_term(&mut o, function);
                let _ = write!(o, " {value})");
            }
        }
    }
    o.push_str(")\n  (:goal ");
    if p.preferences.is_empty() {
        top_condition(&mut o, &p.goal, "    ");
    } else {
        o.push_str("(and");
        let hard: &[Condition] = match &p.goal {
            Condition::And(cs) => cs,
            other => std::slice::from_ref(other),
        };
        for c in hard {
            o.push_str("\n    ");
            condition(&mut o, c);
        }
        for pref in &p.preferences {
            let _ = write!(o, "\n    (preference {} ", pref.name);
            condition(&mut o, &pref.condition);
            o.push(')');
        }
        o.push(')');
    }
    o.push_str(")\n");
    if let Some(m) = &p.metric {
        let _ = writeln!(
            o,
            "  (:metric {} {})",
            if m.minimize { "minimize" } else { "maximize" },
            metric_expr(m)
        );
    }
    o.push_str(")\n");
    o
}

/// Prints a condition on one line.
pub fn print_condition(c: &Condition) -> String {
    let mut o = String::new();
    condition(&mut o, c);
    o
}

/// Prints an effect on one line.
pub fn print_effect(e: &Effect) -> String {
    let mut o = String::new();
    effect(&mut o, e);
    o
}

/// Prints an atom, e.g. `(on a b)`.
pub fn print_atom(a: &Atom) -> String {
    let mut o = String::new();
    atom(&mut o, a);
    o
}

/// Prints a parameter list without parentheses, e.g. `?x ?y - block ?r - robot`.
pub fn print_typed_list(list: &[TypedName]) -> String {
    typed_inline(list)
}

fn type_spec(t: &TypeSpec) -> String {
    match t.0.as_slice() {
        [one] => one.to_string(),
        many => {
            let names: Vec<_> = many.iter().map(|n| n.as_str()).collect();
            format!("(either {})", names.join(" "))
        }
    }
}

fn is_object(t: &TypeSpec) -> bool {
    matches!(t.0.as_slice(), [one] if one.as_str() == "object")
}

/// Groups of consecutive names with the same type.
fn groups(list: &[TypedName]) -> Vec<(&TypeSpec, Vec<&Name>)> {
    let mut out: Vec<(&TypeSpec, Vec<&Name>)> = Vec::new();
    for t in list {
        match out.last_mut() {
            Some((ty, names)) if *ty == &t.ty => names.push(&t.name),
            _ => out.push((&t.ty, vec![&t.name])),
        }
    }
    out
}

/// `?x ?y - block ?r - robot`; all-`object` lists print bare names.
fn typed_inline(list: &[TypedName]) -> String {
    let bare = list.iter().all(|t| is_object(&t.ty));
    let mut parts = Vec::new();
    for (ty, names) in groups(list) {
        let names: Vec<_> = names.iter().map(|n| n.as_str()).collect();
        if bare {
            parts.push(names.join(" "));
        } else {
            parts.push(format!("{} - {}", names.join(" "), type_spec(ty)));
        }
    }
    parts.join(" ")
}

/// One line per type group (objects, constants).
fn typed_lines(o: &mut String, list: &[TypedName], indent: &str) {
    let bare = list.iter().all(|t| is_object(&t.ty));
    if bare {
        let names: Vec<_> = list.iter().map(|t| t.name.as_str()).collect();
        let _ = write!(o, "\n{indent}{}", names.join(" "));
        return;
    }
    for (ty, names) in groups(list) {
        let names: Vec<_> = names.iter().map(|n| n.as_str()).collect();
        let _ = write!(o, "\n{indent}{} - {}", names.join(" "), type_spec(ty));
    }
}

fn params_suffix(params: &[TypedName]) -> String {
    if params.is_empty() {
        String::new()
    } else {
        format!(" {}", typed_inline(params))
    }
}

fn term(o: &mut String, t: &Term) {
    o.push_str(t.name().as_str());
}

fn atom(o: &mut String, a: &Atom) {
    o.push('(');
    o.push_str(a.predicate.as_str());
    for t in &a.args {
        o.push(' ');
        term(o, t);
    }
    o.push(')');
}

fn function_term(o: &mut String, f: &FunctionTerm) {
    o.push('(');
    o.push_str(f.name.as_str());
    for t in &f.args {
        o.push(' ');
        term(o, t);
    }
    o.push(')');
}

/// A top-level conjunction gets one conjunct per line; anything else is inline.
fn top_condition(o: &mut String, c: &Condition, indent: &str) {
    match c {
        Condition::And(cs) if !cs.is_empty() => {
            o.push_str("(and");
            for c in cs {
                let _ = write!(o, "\n{indent}");
                condition(o, c);
            }
            o.push(')');
        }
        _ => condition(o, c),
    }
}

fn top_effect(o: &mut String, e: &Effect, indent: &str) {
    match e {
        Effect::And(es) if !es.is_empty() => {
            o.push_str("(and");
            for e in es {
                let _ = write!(o, "\n{indent}");
                effect(o, e);
            }
            o.push(')');
        }
        _ => effect(o, e),
    }
}

fn list_of<T>(o: &mut String, head: &str, items: &[T], f: fn(&mut String, &T)) {
    o.push('(');
    o.push_str(head);
    for x in items {
        o.push(' ');
        f(o, x);
    }
    o.push(')');
}

fn condition(o: &mut String, c: &Condition) {
    match c {
        Condition::And(cs) => list_of(o, "and", cs, condition),
        Condition::Or(cs) => list_of(o, "or", cs, condition),
        Condition::Not(c) => {
            o.push_str("(not ");
            condition(o, c);
            o.push(')');
        }
        Condition::Imply(a, b) => {
            o.push_str("(imply ");
            condition(o, a);
            o.push(' ');
            condition(o, b);
            o.push(')');
        }
        Condition::Atom(a) => atom(o, a),
        Condition::Equal { left, right, .. } => {
            o.push_str("(= ");
            term(o, left);
            o.push(' ');
            term(o, right);
            o.push(')');
        }
        Condition::Exists { params, body, .. } | Condition::Forall { params, body, .. } => {
            let q = if matches!(c, Condition::Exists { .. }) { "exists" } else { "forall" };
            let _ = write!(o, "({q} ({}) ", typed_inline(params));
            condition(o, body);
            o.push(')');
        }
    }
}

fn effect(o: &mut String, e: &Effect) {
    match e {
        Effect::And(es) => list_of(o, "and", es, effect),
        Effect::Add(a) => atom(o, a),
        Effect::Delete(a) => {
            o.push_str("(not ");
            atom(o, a);
            o.push(')');
        }
        Effect::Forall { params, body, .. } => {
            let _ = write!(o, "(forall ({}) ", typed_inline(params));
            effect(o, body);
            o.push(')');
        }
        Effect::When { condition: c, body, .. } => {
            o.push_str("(when ");
            condition(o, c);
            o.push(' ');
            effect(o, body);
            o.push(')');
        }
        Effect::IncreaseCost { function, amount, .. } => {
            o.push_str("(increase ");
            function_term(o, function);
            o.push(' ');
            match amount {
                NumericExpr::Number(n) => {
                    let _ = write!(o, "{n}");
                }
                NumericExpr::Function(f) => function_term(o, f),
            }
            o.push(')');
        }
    }
}

/// The metric's linear form as a PDDL expression.
fn metric_expr(m: &Metric) -> String {
    let weighted = |w: i64, t: String| if w == 1 { t } else { format!("(* {w} {t})") };
    let mut terms = Vec::new();
    if m.cost_weight != 0 {
        terms.push(weighted(m.cost_weight, "(total-cost)".to_string()));
    }
    for (p, &w) in &m.preference_weights {
        if w != 0 {
            terms.push(weighted(w, format!("(is-violated {p})")));
        }
    }
    if m.constant != 0 {
        terms.push(m.constant.to_string());
    }
    match terms.len() {
        0 => "0".to_string(),
        1 => terms.pop().unwrap_or_default(),
        _ => format!("(+ {})", terms.join(" ")),
    }
}
