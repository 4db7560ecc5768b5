//! The search hit its limits: ask for ordered subgoals, solve them one after the other from the
//! state each reaches, and accept the concatenation only if it validates against the original
//! domain and goal (then it is reviewed like any solved plan).

use super::events::{Branch, SearchKind};
use super::review::{feedback_literal_ok, review};
use super::run::{context, HybridError, Input, Run, Verdict};
use crate::llm::reply::SubgoalsReply;
use crate::llm::Mode;
use crate::pddl::printer::{print_domain, print_problem};
use crate::pddl::{Domain, Plan, Problem};
use crate::planner::{PlanReport, Status};

pub(super) fn subgoals(
    run: &mut Run,
    input: &Input,
    report: PlanReport,
) -> Result<Verdict, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let limit = || Verdict::new(Branch::LimitReached);
    if !run.options.subgoals {
        return Ok(limit());
    }
    let Some(reply) = ask_subgoals(run, domain, problem, &report)? else {
        return Ok(limit());
    };
    let Some(plan) = solve_in_stages(run, domain, problem, &reply.subgoals)? else {
        return Ok(limit());
    };
    match run.check_plan(domain, problem, &plan) {
        Some(cost) => {
            run.found_by(&plan, SearchKind::Satisficing);
            run.log(format!(
                "the subgoals led to a valid plan of {} steps; reviewing it",
                plan.len()
            ));
            review(run, input, plan, cost)
        }
        None => {
            run.log("the subgoal plan does not validate against the original task");
            Ok(limit())
        }
    }
}

/// Asks for ordered subgoals, each a ground literal over the task's names.
fn ask_subgoals(
    run: &mut Run,
    domain: &Domain,
    problem: &Problem,
    report: &PlanReport,
) -> Result<Option<SubgoalsReply>, HybridError> {
    let mut ctx = context(domain, problem);
    ctx["status"] = serde_json::json!(report.status.as_str());
    let req = run.request(
        Mode::SuggestSubgoals,
        &[
            ("domain", &print_domain(domain)),
            ("problem", &print_problem(problem)),
            ("status", report.status.as_str()),
        ],
        ctx,
    )?;
    let (d, p) = (domain.clone(), problem.clone());
    Ok(run
        .ask(&req, move |r: &SubgoalsReply| {
            for s in &r.subgoals {
                feedback_literal_ok(&d, &p, s)?;
            }
            Ok(())
        })
        .ok())
}

/// Solves each subgoal from the state the previous one reached, the original goal last, each
/// stage by the satisficing search and named in the log; the concatenated plan, or `None` when
/// a stage cannot be reached.
fn solve_in_stages(
    run: &mut Run,
    domain: &Domain,
    problem: &Problem,
    subgoals: &[String],
) -> Result<Option<Plan>, HybridError> {
    let mut plan = Plan::default();
    let mut current = problem.clone();
    let options = run.options;
    let n = subgoals.len() + 1;
    for i in 0..n {
        let (name, goal) = match subgoals.get(i) {
            Some(text) => {
                let name = format!("subgoal {} of {n} {text}", i + 1);
                match crate::pddl::parse_condition(text) {
                    Ok(c) => (name, c),
                    Err(e) => {
                        run.log(format!("{name} does not parse ({e}); skipped"));
                        continue;
                    }
                }
            }
            None => (format!("the original goal (stage {n} of {n})"), problem.goal.clone()),
        };
        run.log(format!("solving {name}"));
        let mut stage = current.clone();
        stage.goal = goal;
        let search = &options.subgoal_search;
        let r = run.solve(domain, &stage, search, &options.limits, "subgoal")?;
        if r.status != Status::Solved {
            run.log(format!("{name} could not be reached ({}); giving up on subgoals", r.status));
            return Ok(None);
        }
        let Some(v) = r.validation.as_ref() else { break };
        let next = crate::pddl::with_initial_state(&current, &v.final_state);
        plan.extend(r.plan);
        current = next;
    }
    Ok(Some(plan))
}
