//! Why a condition does not hold: the unsatisfied ground literals and repair advice, in the
//! manner of VAL's "plan repair advice" ("Set (door-open microwave1) to true").
//!
//! Negation is pushed inwards while explaining: a conjunction that must hold lists each false
//! conjunct; a disjunction (or an `exists`, or a negated conjunction) that must hold becomes one
//! entry offering its options, with the cheapest option's advice as the example.

use super::compile::{any_binding, arg_value, holds, Arg, CompiledTask, Cond, Formula, QVar};
use super::world::{ObjId, State};

/// One unsatisfied literal (or formula) and how to repair it.
#[derive(Clone, Debug)]
pub(super) struct Unsat {
    pub literal: String,
    pub advice: String,
    /// False when no action can make the literal hold (preferred less as an example).
    pub achievable: bool,
    /// The concrete literal-level advice behind `advice` (itself, for a literal).
    pub leaves: Vec<String>,
}

impl Unsat {
    fn leaf(literal: String, advice: String, achievable: bool) -> Unsat {
        Unsat { literal, leaves: vec![advice.clone()], advice, achievable }
    }
}

/// How many options of a disjunction (or bindings of an `exists`) are listed.
const MAX_OPTIONS: usize = 5;

/// Explains why `formula` is false in `state`. `bound` slots of `frame` hold the action's
/// arguments; the rest are quantified variables.
pub(super) fn explain(
    task: &CompiledTask,
    state: &State,
    formula: &Formula,
    frame: &mut Vec<ObjId>,
    bound: usize,
) -> Vec<Unsat> {
    for (i, x) in frame.iter_mut().enumerate() {
        if i >= bound {
            *x = u32::MAX;
        }
    }
    let ex = Explainer { task, state, names: &formula.slot_names };
    ex.explain(&formula.cond, true, frame)
}

struct Explainer<'a> {
    task: &'a CompiledTask,
    state: &'a State,
    names: &'a [String],
}

impl Explainer<'_> {
    fn holds(&self, c: &Cond, frame: &mut Vec<ObjId>) -> bool {
        holds(&self.task.atoms, self.state, c, frame)
    }

    /// `c` evaluates to `!want`; say why.
    fn explain(&self, c: &Cond, want: bool, frame: &mut Vec<ObjId>) -> Vec<Unsat> {
        match c {
            Cond::Atom { pred, .. } => {
                let lit = self.render(c, frame);
                let (map, verb) = if want {
                    (&self.task.achievers.adders, "true")
                } else {
                    (&self.task.achievers.deleters, "false")
                };
                let (note, achievable) = match map.get(pred) {
                    Some(names) if !names.is_empty() => {
                        let how = if want { "achieved by" } else { "made false by" };
                        (format!(" ({how}: {})", names.join(", ")), true)
                    }
                    _ => (format!(" (no action makes it {verb})"), false),
                };
                let literal = if want { lit.clone() } else { format!("(not {lit})") };
                vec![Unsat::leaf(literal, format!("Set {lit} to {verb}{note}"), achievable)]
            }
            Cond::Not(x) => self.explain(x, !want, frame),
            Cond::And(cs) if want => self.failing_parts(cs.iter().map(|x| (x, true)), frame),
            Cond::Or(cs) if !want => self.failing_parts(cs.iter().map(|x| (x, false)), frame),
            Cond::And(cs) | Cond::Or(cs) => {
                // want=false on and / want=true on or: one of the parts must flip.
                let part_want = matches!(c, Cond::Or(_));
                let options = cs
                    .iter()
                    .map(|x| {
                        let text = self.polar(x, part_want, frame);
                        (text, self.explain(x, part_want, frame))
                    })
                    .collect();
                vec![self.choice(self.polar(c, want, frame), options)]
            }
            Cond::Imply(a, b) => {
                if want {
                    let options = vec![
                        (self.polar(a, false, frame), self.explain(a, false, frame)),
                        (self.polar(b, true, frame), self.explain(b, true, frame)),
                    ];
                    vec![self.choice(self.polar(c, true, frame), options)]
                } else {
                    self.failing_parts([(a.as_ref(), true), (b.as_ref(), false)].into_iter(), frame)
                }
            }
            Cond::Eq(a, b) => {
                let (x, y) = (self.term(*a, frame), self.term(*b, frame));
                if want {
                    vec![Unsat::leaf(
                        format!("(= {x} {y})"),
                        format!("{x} and {y} are different objects: use the same object for both"),
                        false,
                    )]
                } else {
                    vec![Unsat::leaf(
                        format!("(not (= {x} {y}))"),
                        format!("the arguments must be different objects, both are {x}"),
                        false,
                    )]
                }
            }
            Cond::Forall(vars, body) if want => self.counterexample(vars, body, true, frame),
            Cond::Exists(vars, body) if !want => self.counterexample(vars, body, false, frame),
            Cond::Forall(vars, body) | Cond::Exists(vars, body) => {
                // want=true on exists / want=false on forall: some binding must work.
                let body_want = matches!(c, Cond::Exists(..));
                let whole = self.polar(c, want, frame);
                if vars.iter().any(|v| v.candidates.is_empty()) {
                    let u = Unsat::leaf(
                        whole,
                        "no object of the quantified variable's type exists".to_string(),
                        false,
                    );
                    self.reset(vars, frame);
                    return vec![u];
                }
                let mut options = Vec::new();
                any_binding(vars, frame, &mut |f| {
                    let text = format!(
                        "{}: {}",
                        self.binding_text(vars, f),
                        self.polar(body, body_want, f)
                    );
                    options.push((text, self.explain(body, body_want, f)));
                    false
                });
                self.reset(vars, frame);
                vec![self.choice(whole, options)]
            }
        }
    }

    /// Explains each part that does not have its wanted value.
    fn failing_parts<'c>(
        &self,
        parts: impl Iterator<Item = (&'c Cond, bool)>,
        frame: &mut Vec<ObjId>,
    ) -> Vec<Unsat> {
        let mut out = Vec::new();
        for (x, want) in parts {
            if self.holds(x, frame) != want {
                out.extend(self.explain(x, want, frame));
            }
        }
        out
    }

    /// The first binding of `vars` for which `body` does not have value `want`, explained.
    fn counterexample(
        &self,
        vars: &[QVar],
        body: &Cond,
        want: bool,
        frame: &mut Vec<ObjId>,
    ) -> Vec<Unsat> {
        let mut found = Vec::new();
        any_binding(vars, frame, &mut |f| {
            if self.holds(body, f) != want {
                let at = self.binding_text(vars, f);
                found = self
                    .explain(body, want, f)
                    .into_iter()
                    .map(|u| Unsat {
                        advice: format!("{} (for {at})", u.advice),
                        leaves: u.leaves.iter().map(|l| format!("{l} (for {at})")).collect(),
                        ..u
                    })
                    .collect();
                true
            } else {
                false
            }
        });
        self.reset(vars, frame);
        found
    }

    /// One entry for a choice between options, each with its own explanation.
    fn choice(&self, whole: String, options: Vec<(String, Vec<Unsat>)>) -> Unsat {
        let listed: Vec<&str> = options.iter().take(MAX_OPTIONS).map(|(t, _)| t.as_str()).collect();
        let more = if options.len() > MAX_OPTIONS {
            format!(" (and {} more)", options.len() - MAX_OPTIONS)
        } else {
            String::new()
        };
        // The cheapest option whose literals can all be achieved, else the cheapest.
        let best = options
            .iter()
            .filter(|(_, u)| !u.is_empty())
            .min_by_key(|(_, u)| (u.iter().filter(|x| !x.achievable).count(), u.len()));
        let achievable = best.is_some_and(|(_, u)| u.iter().all(|x| x.achievable));
        let example: Vec<String> = match best {
            Some((_, us)) => us.iter().flat_map(|u| u.leaves.iter().cloned()).collect(),
            None => Vec::new(),
        };
        let example_text = if example.is_empty() {
            String::new()
        } else {
            format!("; e.g. {}", example.join("; "))
        };
        Unsat {
            literal: whole,
            advice: format!("Make one of these hold: {}{more}{example_text}", listed.join(", ")),
            achievable,
            leaves: example,
        }
    }

    fn reset(&self, vars: &[QVar], frame: &mut [ObjId]) {
        for v in vars {
            if let Some(x) = frame.get_mut(v.slot) {
                *x = u32::MAX;
            }
        }
    }

    fn binding_text(&self, vars: &[QVar], frame: &[ObjId]) -> String {
        let parts: Vec<String> = vars
            .iter()
            .map(|v| {
                format!("{} = {}", self.slot_name(v.slot), self.term(Arg::Slot(v.slot), frame))
            })
            .collect();
        parts.join(", ")
    }

    fn slot_name(&self, slot: usize) -> &str {
        self.names.get(slot).map_or("?", |s| s.as_str())
    }

    fn term(&self, a: Arg, frame: &[ObjId]) -> String {
        let v = arg_value(frame, a);
        match a {
            Arg::Slot(s) if v == u32::MAX => self.slot_name(s).to_string(),
            _ => self.task.world.object_name(v).to_string(),
        }
    }

    /// `c` rendered, wrapped in `(not ...)` when `want` is false.
    fn polar(&self, c: &Cond, want: bool, frame: &[ObjId]) -> String {
        let s = self.render(c, frame);
        if want {
            s
        } else {
            format!("(not {s})")
        }
    }

    /// Renders `c` with the bound slots of `frame` as objects, the others as variables.
    fn render(&self, c: &Cond, frame: &[ObjId]) -> String {
        let list = |op: &str, cs: &[Cond]| {
            let parts: Vec<String> = cs.iter().map(|x| self.render(x, frame)).collect();
            format!("({op} {})", parts.join(" "))
        };
        match c {
            Cond::And(cs) => list("and", cs),
            Cond::Or(cs) => list("or", cs),
            Cond::Not(x) => format!("(not {})", self.render(x, frame)),
            Cond::Imply(a, b) => {
                format!("(imply {} {})", self.render(a, frame), self.render(b, frame))
            }
            Cond::Atom { pred, args } => {
                let mut s = format!("({}", self.task.world.pred_name(*pred));
                for a in args {
                    s.push(' ');
                    s.push_str(&self.term(*a, frame));
                }
                s.push(')');
                s
            }
            Cond::Eq(a, b) => format!("(= {} {})", self.term(*a, frame), self.term(*b, frame)),
            Cond::Exists(vars, body) | Cond::Forall(vars, body) => {
                let mut inner = frame.to_vec();
                self.reset(vars, &mut inner);
                let vs: Vec<String> = vars
                    .iter()
                    .map(|v| format!("{} - {}", self.slot_name(v.slot), v.type_text))
                    .collect();
                let q = if matches!(c, Cond::Exists(..)) { "exists" } else { "forall" };
                format!("({q} ({}) {})", vs.join(" "), self.render(body, &inner))
            }
        }
    }
}
