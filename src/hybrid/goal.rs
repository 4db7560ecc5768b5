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
    parse_goal_avoiding(domain, problem, text, &[], max_attempts, ctx)
}

/// [`parse_goal`] asking for another reading than `avoid` (readings already offered, which
/// hold in the initial state and so would change nothing).
pub fn parse_goal_avoiding(
    domain: &Domain,
    problem: &Problem,
    text: &str,
    avoid: &[String],
    max_attempts: u32,
    ctx: &mut Context,
) -> Result<ParsedGoal, HybridError> {
    let objects = print_typed_list(&problem.objects);
    let avoid_text = if avoid.is_empty() {
        String::new()
    } else {
        format!(
            "\n\n## Readings already offered\nThese hold in the initial state, so they would change \
             nothing; give another reading of the goal, without them:\n{}",
            avoid.iter().map(|a| format!("- {a}")).collect::<Vec<_>>().join("\n")
        )
    };
    let mut vars = vec![
        ("domain", print_domain(domain)),
        ("problem", print_problem(problem)),
        ("objects", objects),
        ("goal_text", text.to_string()),
    ];
    if !avoid.is_empty() {
        vars.push(("avoid", avoid_text));
    }
    let vars: Vec<(&str, &str)> = vars.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let rendered =
        crate::llm::prompt::render(Mode::ParseGoal, &vars).map_err(crate::llm::LlmError::from)?;
    let mut req = rendered.request();
    req.context = serde_json::json!({
        "domain": print_domain(domain),
        "problem": print_problem(problem),
        "goal_text": text,
    });
    if !avoid.is_empty() {
        req.context["avoid"] = serde_json::json!(avoid);
    }
    (ctx.events)(&Event::LlmRequest {
        mode: Mode::ParseGoal,
        prompt_sha: req.prompt_sha.clone(),
        prompt: req.prompt.clone(),
    });
    let (d, p) = (domain.clone(), problem.clone());
    let avoided = avoid.to_vec();
    let check = move |r: &ParseGoalReply| -> Result<(), String> {
        if r.atoms.is_empty() {
            return Err("no goal atom matches the text".into());
        }
        if !avoided.is_empty() && r.atoms.iter().all(|a| avoided.contains(a)) {
            return Err("the reply repeats a reading already offered".into());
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
                mode: ex.mode,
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
