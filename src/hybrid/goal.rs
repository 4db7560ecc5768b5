//! PARSE_GOAL: a natural-language goal becomes PDDL goal atoms, checked against the task.

use super::events::Event;
use super::run::{Context, HybridError};
use crate::llm::reply::ParseGoalReply;
use crate::llm::{complete_typed_logged, Exchange, Mode};
use crate::pddl::patch::{self, Fix, FixSet};
use crate::pddl::printer::{print_domain, print_problem, print_typed_list};
use crate::pddl::{Condition, Domain, Problem};

/// The parsed goal: atoms, the condition built from them, and the exchanges it took.
#[derive(Clone, Debug)]
pub struct ParsedGoal {
    pub atoms: Vec<String>,
    pub condition: Condition,
    pub exchanges: Vec<Exchange>,
}

/// Asks the provider to turn `text` into goal atoms for `problem`; every atom must be a ground
/// literal over the task's predicates and objects (else the reply is retried, then refused).
pub fn parse_goal(
    domain: &Domain,
    problem: &Problem,
    text: &str,
    max_attempts: u32,
    ctx: &mut Context,
) -> Result<ParsedGoal, HybridError> {
    let objects = print_typed_list(&problem.objects);
    let rendered = crate::llm::prompt::render(
        Mode::ParseGoal,
        &[
            ("domain", &print_domain(domain)),
            ("problem", &print_problem(problem)),
            ("objects", &objects),
            ("goal_text", text),
        ],
    )
    .map_err(crate::llm::LlmError::from)?;
    let mut req = rendered.request();
    req.context = serde_json::json!({
        "domain": print_domain(domain),
        "problem": print_problem(problem),
        "goal_text": text,
    });
    (ctx.events)(&Event::LlmRequest {
        mode: Mode::ParseGoal.name().into(),
        prompt_sha: req.prompt_sha.clone(),
        prompt: req.prompt.clone(),
    });
    let (d, p) = (domain.clone(), problem.clone());
    let check = move |r: &ParseGoalReply| -> Result<(), String> {
        if r.atoms.is_empty() {
            return Err("no goal atom matches the text".into());
        }
        let fixes =
            FixSet::new(r.atoms.iter().map(|a| Fix::AddGoal { literal: a.clone() }).collect());
        patch::apply(&d, &p, &fixes).map(|_| ()).map_err(|e| e.to_string())
    };
    let mut log = Vec::new();
    let result = complete_typed_logged(ctx.provider, &req, max_attempts, check, &mut log);
    for ex in &log {
        if let Some(text) = &ex.response {
            (ctx.events)(&Event::LlmResponse {
                mode: ex.mode.name().into(),
                model: ex.model.clone(),
                text: text.clone(),
                ms: ex.millis,
            });
        }
    }
    let reply = result?;
    let mut items = Vec::new();
    for a in &reply.atoms {
        let c = crate::pddl::parse_condition(a).map_err(|e| {
            HybridError::Llm(crate::llm::LlmError::Other {
                provider: "goal".into(),
                what: e.message.clone(),
            })
        })?;
        items.push(c);
    }
    Ok(ParsedGoal { atoms: reply.atoms, condition: Condition::And(items), exchanges: log })
}
