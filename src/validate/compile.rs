//! Compiles the AST's formulas into index form (predicates, objects and variable slots as
//! integers) and executes plan steps on states.

use super::explain::{explain, Unsat};
use super::world::{render_key, type_text, Atoms, ObjId, State, World};
use super::Failure;
use crate::pddl::PlanStep;
use crate::pddl::{
    Atom, Condition, Domain, Effect, InitItem, Metric, NumericExpr, Problem, Term, TypedName,
};
use std::collections::{BTreeMap, HashMap};

/// A term: a variable slot of the frame, or an object.
#[derive(Clone, Copy, Debug)]
pub(super) enum Arg {
    Slot(usize),
    Obj(ObjId),
}

/// A quantified variable: its slot and the objects it ranges over.
#[derive(Clone, Debug)]
pub(super) struct QVar {
    pub slot: usize,
    pub candidates: Vec<ObjId>,
    /// The type as written, for rendering.
    pub type_text: String,
}

/// A compiled condition.
#[derive(Clone, Debug)]
pub(super) enum Cond {
    And(Vec<Cond>),
    Or(Vec<Cond>),
    Not(Box<Cond>),
    Imply(Box<Cond>, Box<Cond>),
    Atom { pred: u32, args: Vec<Arg> },
    Eq(Arg, Arg),
    Exists(Vec<QVar>, Box<Cond>),
    Forall(Vec<QVar>, Box<Cond>),
}

/// A compiled numeric amount.
#[derive(Clone, Debug)]
enum Num {
    Const(i64),
    Func { name: String, args: Vec<Arg> },
}

/// A compiled effect.
#[derive(Clone, Debug)]
enum Eff {
    And(Vec<Eff>),
    Add { pred: u32, args: Vec<Arg> },
    Del { pred: u32, args: Vec<Arg> },
    Forall(Vec<QVar>, Box<Eff>),
    When(Cond, Box<Eff>),
    Cost(Num),
}

/// A formula with the names of its variable slots (for rendering).
pub(super) struct Formula {
    pub cond: Cond,
    pub slot_names: Vec<String>,
}

/// A compiled action schema.
struct Action {
    name: String,
    /// Parameter name, allowed type ids, type as written.
    params: Vec<(String, Vec<u32>, String)>,
    pre: Formula,
    eff: Eff,
}

/// Why a step cannot be applied.
pub(super) struct StepError {
    pub reason: String,
    pub unsatisfied: Vec<String>,
    pub advice: Vec<String>,
}

impl StepError {
    fn plain(reason: String, advice: Vec<String>) -> StepError {
        StepError { reason, unsatisfied: Vec::new(), advice }
    }
}

/// The result of applying a step.
pub(super) struct Outcome {
    pub state: State,
    pub cost: i64,
}

/// The variables in scope while compiling, each with its slot.
struct Scope {
    names: Vec<(String, usize)>,
    slot_names: Vec<String>,
}

impl Scope {
    fn new() -> Scope {
        Scope { names: Vec::new(), slot_names: Vec::new() }
    }

    fn bind(&mut self, name: &str) -> usize {
        let slot = self.slot_names.len();
        self.slot_names.push(name.to_string());
        self.names.push((name.to_string(), slot));
        slot
    }

    fn lookup(&self, name: &str) -> Option<usize> {
        self.names.iter().rev().find(|(n, _)| n == name).map(|(_, s)| *s)
    }
}

/// Which actions make each predicate true and false (for repair advice).
#[derive(Default)]
pub(super) struct Achievers {
    pub adders: HashMap<u32, Vec<String>>,
    pub deleters: HashMap<u32, Vec<String>>,
}

/// A domain + problem compiled for execution.
pub(super) struct CompiledTask {
    pub world: World,
    pub atoms: Atoms,
    actions: HashMap<String, Result<Action, String>>,
    action_names: Vec<String>,
    init: State,
    goal: Result<Formula, String>,
    preferences: Vec<(String, Result<Formula, String>)>,
    functions: HashMap<(String, Vec<ObjId>), i64>,
    init_total_cost: i64,
    metric: Option<Metric>,
    unit_cost: bool,
    pub achievers: Achievers,
}

fn compile_term(world: &World, scope: &Scope, t: &Term) -> Result<Arg, String> {
    match t {
        Term::Var(n) => {
            scope.lookup(n.as_str()).map(Arg::Slot).ok_or_else(|| format!("unbound variable {n}"))
        }
        Term::Const(n) => world
            .object(n.as_str())
            .map(Arg::Obj)
            .ok_or_else(|| format!("unknown object or constant `{n}`")),
    }
}

fn compile_atom(world: &World, scope: &Scope, a: &Atom) -> Result<(u32, Vec<Arg>), String> {
    let info = world
        .predicate(a.predicate.as_str())
        .ok_or_else(|| format!("unknown predicate `{}`", a.predicate))?;
    if info.arity != a.args.len() {
        return Err(format!(
            "predicate `{}` takes {} argument(s), {} given",
            a.predicate,
            info.arity,
            a.args.len()
        ));
    }
    let args =
        a.args.iter().map(|t| compile_term(world, scope, t)).collect::<Result<Vec<_>, _>>()?;
    Ok((info.id, args))
}

fn bind_vars(world: &World, scope: &mut Scope, params: &[TypedName]) -> Result<Vec<QVar>, String> {
    let mut out = Vec::with_capacity(params.len());
    for p in params {
        let types =
            world.resolve_types(&p.ty).map_err(|t| format!("unknown type `{t}` of {}", p.name))?;
        let candidates = world.objects_of(&types);
        out.push(QVar {
            slot: scope.bind(p.name.as_str()),
            candidates,
            type_text: type_text(&p.ty),
        });
    }
    Ok(out)
}

fn unbind(scope: &mut Scope, n: usize) {
    let keep = scope.names.len().saturating_sub(n);
    scope.names.truncate(keep);
}

fn compile_cond(world: &World, scope: &mut Scope, c: &Condition) -> Result<Cond, String> {
    Ok(match c {
        Condition::And(cs) => {
            Cond::And(cs.iter().map(|x| compile_cond(world, scope, x)).collect::<Result<_, _>>()?)
        }
        Condition::Or(cs) => {
            Cond::Or(cs.iter().map(|x| compile_cond(world, scope, x)).collect::<Result<_, _>>()?)
        }
        Condition::Not(x) => Cond::Not(Box::new(compile_cond(world, scope, x)?)),
        Condition::Imply(a, b) => Cond::Imply(
            Box::new(compile_cond(world, scope, a)?),
            Box::new(compile_cond(world, scope, b)?),
        ),
        Condition::Atom(a) => {
            let (pred, args) = compile_atom(world, scope, a)?;
            Cond::Atom { pred, args }
        }
        Condition::Equal { left, right, .. } => {
            Cond::Eq(compile_term(world, scope, left)?, compile_term(world, scope, right)?)
        }
        Condition::Exists { params, body, .. } | Condition::Forall { params, body, .. } => {
            let vars = bind_vars(world, scope, params)?;
            let body = compile_cond(world, scope, body);
            unbind(scope, params.len());
            let body = Box::new(body?);
            if matches!(c, Condition::Exists { .. }) {
                Cond::Exists(vars, body)
            } else {
                Cond::Forall(vars, body)
            }
        }
    })
}

fn compile_eff(world: &World, scope: &mut Scope, e: &Effect) -> Result<Eff, String> {
    Ok(match e {
        Effect::And(es) => {
            Eff::And(es.iter().map(|x| compile_eff(world, scope, x)).collect::<Result<_, _>>()?)
        }
        Effect::Add(a) => {
            let (pred, args) = compile_atom(world, scope, a)?;
            Eff::Add { pred, args }
        }
        Effect::Delete(a) => {
            let (pred, args) = compile_atom(world, scope, a)?;
            Eff::Del { pred, args }
        }
        Effect::Forall { params, body, .. } => {
            let vars = bind_vars(world, scope, params)?;
            let body = compile_eff(world, scope, body);
            unbind(scope, params.len());
            Eff::Forall(vars, Box::new(body?))
        }
        Effect::When { condition, body, .. } => Eff::When(
            compile_cond(world, scope, condition)?,
            Box::new(compile_eff(world, scope, body)?),
        ),
        Effect::IncreaseCost { function, amount, .. } => {
            if function.name.as_str() != "total-cost" {
                return Err(format!(
                    "unsupported numeric effect on `{}` (only total-cost)",
                    function.name
                ));
            }
            Eff::Cost(match amount {
                NumericExpr::Number(n) => Num::Const(*n),
                NumericExpr::Function(f) => Num::Func {
                    name: f.name.text.clone(),
                    args: f
                        .args
                        .iter()
                        .map(|t| compile_term(world, scope, t))
                        .collect::<Result<_, _>>()?,
                },
            })
        }
    })
}

fn has_cost_effect(e: &Effect) -> bool {
    match e {
        Effect::And(es) => es.iter().any(has_cost_effect),
        Effect::Forall { body, .. } | Effect::When { body, .. } => has_cost_effect(body),
        Effect::IncreaseCost { .. } => true,
        Effect::Add(_) | Effect::Delete(_) => false,
    }
}

fn collect_achievers(world: &World, name: &str, e: &Effect, out: &mut Achievers) {
    // Actions are collected one after another, so a repeat of `name` is the list's last entry
    // (a scan of the whole list made compiling quadratic in the number of actions).
    let note = |map: &mut HashMap<u32, Vec<String>>, pred: &str| {
        if let Some(info) = world.predicate(pred) {
            let v = map.entry(info.id).or_default();
            if v.last().is_none_or(|n| n != name) {
                v.push(name.to_string());
            }
        }
    };
    for l in e.literals() {
        let map = if l.positive { &mut out.adders } else { &mut out.deleters };
        note(map, l.atom.predicate.as_str());
    }
}

fn compile_formula(world: &World, c: &Condition) -> Result<Formula, String> {
    let mut scope = Scope::new();
    let cond = compile_cond(world, &mut scope, c)?;
    Ok(Formula { cond, slot_names: scope.slot_names })
}

fn ground_key(frame: &[ObjId], pred: u32, args: &[Arg], buf: &mut Vec<u32>) {
    buf.clear();
    buf.push(pred);
    for a in args {
        buf.push(match a {
            Arg::Slot(s) => frame.get(*s).copied().unwrap_or(u32::MAX),
            Arg::Obj(o) => *o,
        });
    }
}

/// Evaluates a condition in `state` under the variable `frame`.
pub(super) fn holds(atoms: &Atoms, state: &State, c: &Cond, frame: &mut Vec<ObjId>) -> bool {
    match c {
        Cond::And(cs) => cs.iter().all(|x| holds(atoms, state, x, frame)),
        Cond::Or(cs) => cs.iter().any(|x| holds(atoms, state, x, frame)),
        Cond::Not(x) => !holds(atoms, state, x, frame),
        Cond::Imply(a, b) => !holds(atoms, state, a, frame) || holds(atoms, state, b, frame),
        Cond::Atom { pred, args } => {
            let mut buf = Vec::with_capacity(args.len() + 1);
            ground_key(frame, *pred, args, &mut buf);
            atoms.get(&buf).is_some_and(|id| state.contains(id))
        }
        Cond::Eq(a, b) => arg_value(frame, *a) == arg_value(frame, *b),
        Cond::Exists(vars, body) => any_binding(vars, frame, &mut |f| holds(atoms, state, body, f)),
        Cond::Forall(vars, body) => {
            !any_binding(vars, frame, &mut |f| !holds(atoms, state, body, f))
        }
    }
}

pub(super) fn arg_value(frame: &[ObjId], a: Arg) -> ObjId {
    match a {
        Arg::Slot(s) => frame.get(s).copied().unwrap_or(u32::MAX),
        Arg::Obj(o) => o,
    }
}

/// Calls `f` for each binding of `vars` (written into `frame`) until it returns true.
pub(super) fn any_binding(
    vars: &[QVar],
    frame: &mut Vec<ObjId>,
    f: &mut dyn FnMut(&mut Vec<ObjId>) -> bool,
) -> bool {
    let Some((first, rest)) = vars.split_first() else {
        return f(frame);
    };
    if frame.len() <= first.slot {
        frame.resize(first.slot + 1, u32::MAX);
    }
    for &o in &first.candidates {
        if let Some(x) = frame.get_mut(first.slot) {
            *x = o;
        }
        if any_binding(rest, frame, f) {
            return true;
        }
    }
    false
}

/// The effects of one step, collected in the pre-state.
#[derive(Default)]
struct Changes {
    adds: Vec<Vec<u32>>,
    dels: Vec<Vec<u32>>,
    cost: i64,
    error: Option<String>,
}

impl CompiledTask {
    /// Compiles `domain` and `problem`. Fails only when the initial state cannot be built
    /// (an unknown object or predicate in `:init`); a broken action or goal is reported when
    /// a step uses it or the goal is checked.
    pub fn new(domain: &Domain, problem: &Problem) -> Result<CompiledTask, Failure> {
        let world = World::new(domain, problem);
        let mut atoms = Atoms::default();
        let mut init = State::default();
        let mut functions = HashMap::new();
        let mut init_total_cost = 0;
        let scope = Scope::new();
        for item in &problem.init {
            match item {
                InitItem::Atom(a) => {
                    let (pred, args) = compile_atom(&world, &scope, a).map_err(|e| Failure {
                        step: None,
                        action: None,
                        reason: format!("initial state: {e}"),
                        unsatisfied: Vec::new(),
                        advice: Vec::new(),
                    })?;
                    let mut key = Vec::with_capacity(args.len() + 1);
                    ground_key(&[], pred, &args, &mut key);
                    init.insert(atoms.intern(&key));
                }
                InitItem::Assign { function, value, .. } => {
                    let mut ids = Vec::with_capacity(function.args.len());
                    for t in &function.args {
                        match world.object(t.name().as_str()) {
                            Some(id) => ids.push(id),
                            None => {
                                return Err(Failure {
                                    step: None,
                                    action: None,
                                    reason: format!(
                                        "initial state: unknown object `{}` in ({} ...)",
                                        t.name(),
                                        function.name
                                    ),
                                    unsatisfied: Vec::new(),
                                    advice: Vec::new(),
                                })
                            }
                        }
                    }
                    if function.name.as_str() == "total-cost" && ids.is_empty() {
                        init_total_cost = *value;
                    }
                    functions.insert((function.name.text.clone(), ids), *value);
                }
            }
        }

        let mut actions = HashMap::new();
        let mut action_names = Vec::new();
        let mut achievers = Achievers::default();
        let mut unit_cost = true;
        for a in &domain.actions {
            unit_cost &= !has_cost_effect(&a.effect);
            collect_achievers(&world, a.name.as_str(), &a.effect, &mut achievers);
            action_names.push(a.name.text.clone());
            actions.entry(a.name.text.clone()).or_insert_with(|| compile_action(&world, a));
        }

        let goal = compile_formula(&world, &problem.goal);
        let preferences = problem
            .preferences
            .iter()
            .map(|p| (p.name.text.clone(), compile_formula(&world, &p.condition)))
            .collect();
        Ok(CompiledTask {
            world,
            atoms,
            actions,
            action_names,
            init,
            goal,
            preferences,
            functions,
            init_total_cost,
            metric: problem.metric.clone(),
            unit_cost,
            achievers,
        })
    }

    pub fn initial_state(&self) -> State {
        self.init.clone()
    }

    pub fn unit_cost(&self) -> bool {
        self.unit_cost
    }

    /// Sorted ground atoms of a state.
    pub fn render_state(&self, state: &State) -> Vec<String> {
        let mut v: Vec<String> =
            state.iter().map(|id| render_key(&self.world, self.atoms.key(id))).collect();
        v.sort();
        v
    }

    /// Atoms added and deleted between two states (sorted).
    pub fn diff(&self, before: &State, after: &State) -> (Vec<String>, Vec<String>) {
        let added = after.iter().filter(|&id| !before.contains(id));
        let deleted = before.iter().filter(|&id| !after.contains(id));
        let render = |ids: Vec<u32>| {
            let mut v: Vec<String> =
                ids.into_iter().map(|id| render_key(&self.world, self.atoms.key(id))).collect();
            v.sort();
            v
        };
        (render(added.collect()), render(deleted.collect()))
    }

    /// Applies one step to `state`.
    pub fn apply(&mut self, state: &State, step: &PlanStep) -> Result<Outcome, StepError> {
        let action = match self.actions.get(&step.action) {
            Some(Ok(a)) => a,
            Some(Err(e)) => {
                return Err(StepError::plain(
                    format!("action `{}` is malformed: {e}", step.action),
                    Vec::new(),
                ))
            }
            None => {
                let mut advice = Vec::new();
                if let Some(near) = nearest(&step.action, &self.action_names) {
                    advice.push(format!("did you mean `{near}`?"));
                }
                advice.push(format!("the domain's actions are: {}", self.action_names.join(", ")));
                return Err(StepError::plain(format!("unknown action `{}`", step.action), advice));
            }
        };
        if action.params.len() != step.args.len() {
            let sig: Vec<String> =
                action.params.iter().map(|(n, _, t)| format!("{n} - {t}")).collect();
            return Err(StepError::plain(
                format!(
                    "`{}` takes {} argument(s), {} given",
                    action.name,
                    action.params.len(),
                    step.args.len()
                ),
                vec![format!("write it as ({} {})", action.name, sig.join(" "))],
            ));
        }
        let mut frame: Vec<ObjId> =
            vec![u32::MAX; action.pre.slot_names.len().max(action.params.len())];
        for (i, ((pname, types, ttext), arg)) in action.params.iter().zip(&step.args).enumerate() {
            let Some(obj) = self.world.object(arg) else {
                return Err(StepError::plain(
                    format!(
                        "unknown object `{arg}` (argument {} of `{}`, {pname} - {ttext})",
                        i + 1,
                        action.name
                    ),
                    vec![format!("use an object of type {ttext}: {}", self.objects_text(types))],
                ));
            };
            if !self.world.is_of(obj, types) {
                return Err(StepError::plain(
                    format!(
                        "argument {} of `{}` is `{arg}`, of type {}; {pname} must be of type {ttext}",
                        i + 1,
                        action.name,
                        self.world.object_type_text.get(obj as usize).map_or("object", |s| s.as_str())
                    ),
                    vec![format!("use an object of type {ttext}: {}", self.objects_text(types))],
                ));
            }
            if let Some(x) = frame.get_mut(i) {
                *x = obj;
            }
        }

        if !holds(&self.atoms, state, &action.pre.cond, &mut frame) {
            let unsat = explain(self, state, &action.pre, &mut frame, action.params.len());
            return Err(precondition_error(&unsat));
        }

        let mut changes = Changes::default();
        self.collect(state, &action.eff, &mut frame, &mut changes);
        if let Some(e) = changes.error {
            return Err(StepError::plain(e, Vec::new()));
        }
        let cost = if self.unit_cost { 1 } else { changes.cost };
        let mut next = state.clone();
        for d in &changes.dels {
            if let Some(id) = self.atoms.get(d) {
                next.remove(id);
            }
        }
        for a in &changes.adds {
            next.insert(self.atoms.intern(a));
        }
        Ok(Outcome { state: next, cost })
    }

    fn objects_text(&self, types: &[u32]) -> String {
        let objs = self.world.objects_of(types);
        if objs.is_empty() {
            return "(there is none)".to_string();
        }
        let names: Vec<&str> = objs.iter().take(12).map(|o| self.world.object_name(*o)).collect();
        let more = if objs.len() > 12 { ", ..." } else { "" };
        format!("{}{more}", names.join(", "))
    }

    fn collect(&self, state: &State, e: &Eff, frame: &mut Vec<ObjId>, out: &mut Changes) {
        match e {
            Eff::And(es) => es.iter().for_each(|x| self.collect(state, x, frame, out)),
            Eff::Add { pred, args } => {
                let mut k = Vec::with_capacity(args.len() + 1);
                ground_key(frame, *pred, args, &mut k);
                out.adds.push(k);
            }
            Eff::Del { pred, args } => {
                let mut k = Vec::with_capacity(args.len() + 1);
                ground_key(frame, *pred, args, &mut k);
                out.dels.push(k);
            }
            Eff::Forall(vars, body) => {
                any_binding(vars, frame, &mut |f| {
                    self.collect(state, body, f, out);
                    false
                });
            }
            Eff::When(cond, body) => {
                if holds(&self.atoms, state, cond, frame) {
                    self.collect(state, body, frame, out);
                }
            }
            Eff::Cost(n) => match n {
                Num::Const(c) => out.cost = out.cost.saturating_add(*c),
                Num::Func { name, args } => {
                    let ids: Vec<ObjId> = args.iter().map(|a| arg_value(frame, *a)).collect();
                    match self.functions.get(&(name.clone(), ids.clone())) {
                        Some(v) => out.cost = out.cost.saturating_add(*v),
                        None => {
                            if out.error.is_none() {
                                let names: Vec<&str> =
                                    ids.iter().map(|o| self.world.object_name(*o)).collect();
                                let term = if names.is_empty() {
                                    format!("({name})")
                                } else {
                                    format!("({name} {})", names.join(" "))
                                };
                                out.error = Some(format!(
                                    "the cost {term} has no value in the initial state"
                                ));
                            }
                        }
                    }
                }
            },
        }
    }

    /// `None` if the hard goal holds in `state`, else the failure.
    pub fn check_goal(&self, state: &State) -> Option<Failure> {
        let goal = match &self.goal {
            Ok(g) => g,
            Err(e) => {
                return Some(Failure {
                    step: None,
                    action: None,
                    reason: format!("the goal is malformed: {e}"),
                    unsatisfied: Vec::new(),
                    advice: Vec::new(),
                })
            }
        };
        let mut frame = vec![u32::MAX; goal.slot_names.len()];
        if holds(&self.atoms, state, &goal.cond, &mut frame) {
            return None;
        }
        let unsat = explain(self, state, goal, &mut frame, 0);
        let lits: Vec<String> = unsat.iter().map(|u| u.literal.clone()).collect();
        Some(Failure {
            step: None,
            action: None,
            reason: format!("goal not satisfied: {}", lits.join(", ")),
            advice: unsat
                .iter()
                .map(|u| format!("goal {} not satisfied: {}", u.literal, u.advice))
                .collect(),
            unsatisfied: lits,
        })
    }

    /// Names of the preferences violated in `state`.
    pub fn violated_preferences(&self, state: &State) -> Vec<String> {
        let mut out = Vec::new();
        for (name, f) in &self.preferences {
            let ok = match f {
                Ok(f) => {
                    let mut frame = vec![u32::MAX; f.slot_names.len()];
                    holds(&self.atoms, state, &f.cond, &mut frame)
                }
                Err(_) => false,
            };
            if !ok {
                out.push(name.clone());
            }
        }
        out
    }

    /// The metric value for a plan of action cost `cost` with `violated` preferences.
    pub fn metric_value(&self, cost: i64, violated: &[String]) -> i64 {
        match &self.metric {
            None => cost,
            Some(m) => {
                let mut counts: BTreeMap<&str, i64> = BTreeMap::new();
                for v in violated {
                    *counts.entry(v.as_str()).or_default() += 1;
                }
                let prefs: i64 = counts
                    .iter()
                    .map(|(n, c)| {
                        m.preference_weights.get(*n).copied().unwrap_or(0).saturating_mul(*c)
                    })
                    .fold(0i64, |a, b| a.saturating_add(b));
                m.cost_weight
                    .saturating_mul(self.init_total_cost.saturating_add(cost))
                    .saturating_add(prefs)
                    .saturating_add(m.constant)
            }
        }
    }
}

fn compile_action(world: &World, a: &crate::pddl::ActionSchema) -> Result<Action, String> {
    let mut scope = Scope::new();
    let mut params = Vec::with_capacity(a.params.len());
    for p in &a.params {
        let types =
            world.resolve_types(&p.ty).map_err(|t| format!("unknown type `{t}` of {}", p.name))?;
        scope.bind(p.name.as_str());
        params.push((p.name.text.clone(), types, type_text(&p.ty)));
    }
    let pre = compile_cond(world, &mut scope, &a.precondition)?;
    let eff = compile_eff(world, &mut scope, &a.effect)?;
    Ok(Action {
        name: a.name.text.clone(),
        params,
        pre: Formula { cond: pre, slot_names: scope.slot_names },
        eff,
    })
}

fn precondition_error(unsat: &[Unsat]) -> StepError {
    let lits: Vec<String> = unsat.iter().map(|u| u.literal.clone()).collect();
    StepError {
        reason: format!("precondition not satisfied: {}", lits.join(", ")),
        advice: unsat.iter().map(|u| u.advice.clone()).collect(),
        unsatisfied: lits,
    }
}

/// The closest name by edit distance, if it is close enough to be a plausible typo.
fn nearest<'a>(name: &str, candidates: &'a [String]) -> Option<&'a str> {
    let best = candidates.iter().map(|c| (edit_distance(name, c), c)).min_by_key(|(d, _)| *d)?;
    let limit = (name.chars().count() / 3).max(2);
    (best.0 <= limit).then_some(best.1.as_str())
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev.get(j).copied().unwrap_or(0) + usize::from(ca != *cb);
            let del = prev.get(j + 1).copied().unwrap_or(0) + 1;
            let ins = cur.get(j).copied().unwrap_or(0) + 1;
            if let Some(x) = cur.get_mut(j + 1) {
                *x = sub.min(del).min(ins);
            }
        }
        prev = cur;
    }
    prev.last().copied().unwrap_or(0)
}
