//! Span erasure: copies of AST nodes with every span set to `Span::SYNTHETIC`, so two trees
//! can be compared for meaning (`Name` equality already ignores spans; the node spans of
//! `Atom`, `ActionSchema`, ... do not).

use super::ast::*;

fn name(n: &mut Name) {
    n.span = Span::SYNTHETIC;
}

fn typed(list: &mut [TypedName]) {
    for t in list {
        name(&mut t.name);
        t.ty.0.iter_mut().for_each(name);
    }
}

fn term(t: &mut Term) {
    match t {
        Term::Var(n) | Term::Const(n) => name(n),
    }
}

fn atom(a: &mut Atom) {
    name(&mut a.predicate);
    a.args.iter_mut().for_each(term);
    a.span = Span::SYNTHETIC;
}

fn function_term(f: &mut FunctionTerm) {
    name(&mut f.name);
    f.args.iter_mut().for_each(term);
    f.span = Span::SYNTHETIC;
}

fn condition(c: &mut Condition) {
    match c {
        Condition::And(cs) | Condition::Or(cs) => cs.iter_mut().for_each(condition),
        Condition::Not(c) => condition(c),
        Condition::Imply(a, b) => {
            condition(a);
            condition(b);
        }
        Condition::Atom(a) => atom(a),
        Condition::Equal { left, right, span } => {
            term(left);
            term(right);
            *span = Span::SYNTHETIC;
        }
        Condition::Exists { params, body, span } | Condition::Forall { params, body, span } => {
            typed(params);
            condition(body);
            *span = Span::SYNTHETIC;
        }
    }
}

fn effect(e: &mut Effect) {
    match e {
        Effect::And(es) => es.iter_mut().for_each(effect),
        Effect::Add(a) | Effect::Delete(a) => atom(a),
        Effect::Forall { params, body, span } => {
            typed(params);
            effect(body);
            *span = Span::SYNTHETIC;
        }
        Effect::When { condition: c, body, span } => {
            condition(c);
            effect(body);
            *span = Span::SYNTHETIC;
        }
        Effect::IncreaseCost { function, amount, span } => {
            function_term(function);
            if let NumericExpr::Function(f) = amount {
                function_term(f);
            }
            *span = Span::SYNTHETIC;
        }
    }
}

impl Domain {
    /// A copy with every span erased (for comparing meaning, e.g. print/parse round trips).
    pub fn without_spans(&self) -> Domain {
        let mut d = self.clone();
        name(&mut d.name);
        d.span = Span::SYNTHETIC;
        for t in &mut d.types {
            name(&mut t.name);
            t.parent.0.iter_mut().for_each(name);
        }
        typed(&mut d.constants);
        for p in &mut d.predicates {
            name(&mut p.name);
            typed(&mut p.params);
            p.span = Span::SYNTHETIC;
        }
        for f in &mut d.functions {
            name(&mut f.name);
            typed(&mut f.params);
            f.span = Span::SYNTHETIC;
        }
        for a in &mut d.actions {
            name(&mut a.name);
            typed(&mut a.params);
            condition(&mut a.precondition);
            effect(&mut a.effect);
            a.span = Span::SYNTHETIC;
        }
        d
    }
}

impl Problem {
    /// A copy with every span erased.
    pub fn without_spans(&self) -> Problem {
        let mut p = self.clone();
        name(&mut p.name);
        name(&mut p.domain_name);
        p.span = Span::SYNTHETIC;
        typed(&mut p.objects);
        for i in &mut p.init {
            match i {
                InitItem::Atom(a) => atom(a),
                InitItem::Assign { function, span, .. } => {
                    function_term(function);
                    *span = Span::SYNTHETIC;
                }
            }
        }
        condition(&mut p.goal);
        for pr in &mut p.preferences {
            name(&mut pr.name);
            condition(&mut pr.condition);
            pr.span = Span::SYNTHETIC;
        }
        if let Some(m) = &mut p.metric {
            m.span = Span::SYNTHETIC;
        }
        p
    }
}

impl Condition {
    /// A copy with every span erased.
    pub fn without_spans(&self) -> Condition {
        let mut c = self.clone();
        condition(&mut c);
        c
    }
}

impl Effect {
    /// A copy with every span erased.
    pub fn without_spans(&self) -> Effect {
        let mut e = self.clone();
        effect(&mut e);
        e
    }
}

impl Atom {
    /// A copy with every span erased.
    pub fn without_spans(&self) -> Atom {
        let mut a = self.clone();
        atom(&mut a);
        a
    }
}
