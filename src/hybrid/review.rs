//! Branch 3A of GetPlan: a solved task's plan reviewed for commonsense omissions, and a fixed
//! plan for the feedback the operator accepts.

use super::events::{Branch, Decision, Event, Feedback};
use super::run::{context, to_json, to_json_text, HybridError, Input, Run, Verdict};
use super::signature::domain_fingerprint;
use crate::cache::{KnownPlan, PlanSource, ReviewNote};
use crate::llm::reply::{FixedPlanReply, ReviewReply};
use crate::llm::Mode;
use crate::pddl::patch::{self, Fix, FixSet};
use crate::pddl::printer::{print_domain, print_problem};
use crate::pddl::{Domain, Plan, Problem};
use crate::planner::Status;
use crate::validate;

/// Reviews `original` (valid, of cost `original_cost`) and settles the feedback.
pub(super) fn review(
    run: &mut Run,
    input: &Input,
    original: Plan,
    original_cost: i64,
) -> Result<Verdict, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let unchanged = |feedback: Vec<Feedback>| {
        let mut v = Verdict::new(Branch::ReviewedOk).with_plan(original.clone(), original_cost);
        v.original_plan = original.clone();
        v.feedback = feedback;
        v
    };
    let (reply, review_sha) = match ask_review(run, input, &original)? {
        Ok(x) => x,
        Err(failed) => {
            // The plan is valid but unreviewed: show it, cache nothing.
            let mut v = unchanged(Vec::new());
            v.warnings.push(format!(
                "the review failed, so the plan is unreviewed and not cached: {}",
                failed.reason
            ));
            return Ok(v);
        }
    };
    let items = fresh_feedback(run, &reply);
    if run.out_of_time() {
        // The time limit ran out during the review: what it found stands, but it may have
        // missed something, so the plan is shown unreviewed and nothing is cached.
        let mut v = unchanged(items);
        v.warnings.push(
            "the time limit ran out during the review, so it was cut short: the plan may have \
             side effects it did not check, and it is not cached"
                .to_string(),
        );
        return Ok(v);
    }
    if reply.is_good || items.is_empty() {
        let mut v = unchanged(Vec::new());
        v.cached = approve_and_cache_plan(run, &original, original_cost, review_sha)?;
        return Ok(v);
    }
    // With feedback: a fixed plan for all of it, then the operator decides per item.
    let Some((fixed, _, fixed_source, _)) = fixed_plan(run, input, &original, &items, true)? else {
        run.log("no valid plan satisfies the feedback; keeping the original plan");
        return Ok(unchanged(items));
    };
    let (accepted, edited, preview) = decide(run, input, &items, &original, &fixed)?;
    if accepted.is_empty() {
        run.log("all feedback rejected; the original plan stands");
        let mut v = unchanged(items);
        v.cached = approve_and_cache_plan(run, &original, original_cost, review_sha)?;
        return Ok(v);
    }
    // A subset or an edit needs a plan of its own (from the planner: no second LLM call).
    let final_plan = if accepted.len() == items.len() && !edited {
        run.check_plan(domain, problem, &fixed).map(|c| (fixed.clone(), c, fixed_source))
    } else if let Some((plan, _, source, _)) =
        preview.filter(|(set, _)| *set == accepted).map(|x| x.1)
    {
        // The last preview was planned for exactly the accepted items.
        run.check_plan(domain, problem, &plan).map(|c| (plan, c, source))
    } else {
        fixed_plan(run, input, &original, &accepted, false)?.map(|(p, c, s, _)| (p, c, s))
    };
    let Some((plan, cost, source)) = final_plan else {
        run.log("no valid plan satisfies the accepted feedback; keeping the original plan");
        return Ok(unchanged(items));
    };
    let who = run.ctx.approver.who();
    let mut v = Verdict::new(Branch::ReviewedFixed).with_plan(plan.clone(), cost);
    v.original_plan = original.clone();
    v.feedback = items;
    v.cached = run.cache_plan(KnownPlan {
        review_feedback: accepted
            .iter()
            .map(|f| ReviewNote {
                issue: f.issue.clone(),
                literal: f.literal.clone(),
                reason: f.reason.clone(),
                weight: f.weight,
            })
            .collect(),
        prompt_sha: Some(review_sha),
        approved_by: who,
        ..run.known_plan(&plan, cost, source)
    })?;
    Ok(v)
}

/// Asks for the review; the reply and the prompt's hash, or why there is none.
fn ask_review(
    run: &mut Run,
    input: &Input,
    original: &Plan,
) -> Result<Result<(ReviewReply, String), super::run::Unanswered>, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let mut ctx = context(domain, problem);
    ctx["plan"] = serde_json::json!(original);
    let plan_text = original.text();
    let req = run.request(
        Mode::ReviewCommonsense,
        &[
            ("domain", &print_domain(domain)),
            ("problem", &print_problem(problem)),
            ("plan", &plan_text),
        ],
        ctx,
    )?;
    let (d, p) = (domain.clone(), problem.clone());
    let reply = run.ask(&req, move |r: &ReviewReply| {
        for f in &r.feedback {
            feedback_literal_ok(&d, &p, &f.literal)?;
        }
        Ok(())
    });
    Ok(reply.map(|r| (r, req.prompt_sha)))
}

/// The review's feedback, minus what the operator rejected earlier in this session.
fn fresh_feedback(run: &mut Run, reply: &ReviewReply) -> Vec<Feedback> {
    let mut items: Vec<Feedback> = Vec::new();
    for (i, f) in reply.feedback.iter().enumerate() {
        if run.ctx.memory.is_rejected(&run.sig, &f.literal) {
            run.log(format!(
                "feedback {} was rejected earlier in this session; not proposed again",
                f.literal
            ));
            continue;
        }
        items.push(Feedback {
            id: format!("f{}", i + 1),
            issue: f.issue.clone(),
            reason: f.reason.clone(),
            literal: f.literal.clone(),
            weight: f.weight,
        });
    }
    items
}

/// What the operator decided: the accepted items, whether any was edited, and the last
/// re-planned preview with the items it was planned for.
type Decided = (Vec<Feedback>, bool, Option<(Vec<Feedback>, FixedPlan)>);

/// Puts each item to the approver, with the fixed plan for what is still wanted; the accepted
/// items, whether any was edited, and the last re-planned preview with the items it was for.
///
/// The first preview is the fixed plan for every item. After a rejection or an edit, when items
/// are still to be asked, the preview is planned again (by the planner, no LLM call) for the
/// items accepted so far and those still to come, so the operator always sees the plan the
/// remaining answers lead to.
fn decide(
    run: &mut Run,
    input: &Input,
    items: &[Feedback],
    original: &Plan,
    fixed: &Plan,
) -> Result<Decided, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let mut accepted: Vec<Feedback> = Vec::new();
    let mut edited = false;
    let mut shown: Plan = fixed.clone();
    let mut preview: Option<(Vec<Feedback>, FixedPlan)> = None;
    run.ctx.approver.review_items(items);
    for (i, f) in items.iter().enumerate() {
        run.emit(Event::FeedbackProposed { feedback: f.clone(), fixed_plan: shown.clone() });
        let mut decision = run.ctx.approver.feedback(f, original, &shown);
        let mut changed = false;
        loop {
            let who = run.ctx.approver.who();
            run.emit(Event::Approval {
                item: format!("feedback {}", f.id),
                decision: decision.clone(),
                by: who,
            });
            match decision {
                Decision::Accept => accepted.push(f.clone()),
                Decision::Reject => {
                    run.ctx.memory.reject(&run.sig, &f.literal);
                    changed = true;
                }
                Decision::Edit { literal, weight } => {
                    if let Err(e) = feedback_literal_ok(domain, problem, &literal) {
                        run.log(format!("edited feedback rejected: {e}"));
                        // The item stays open: the approver is asked again, with the error.
                        match run.ctx.approver.edit_refused(f, original, &shown, &literal, &e) {
                            Some(again) => {
                                decision = again;
                                continue;
                            }
                            None => {
                                changed = true;
                                break;
                            }
                        }
                    }
                    edited = true;
                    changed = true;
                    accepted.push(Feedback { literal, weight, ..f.clone() });
                }
            }
            break;
        }
        let rest = items.get(i + 1..).unwrap_or_default();
        if changed && !rest.is_empty() {
            let wanted: Vec<Feedback> = accepted.iter().chain(rest).cloned().collect();
            match compiled_fixed_plan(run, input, &wanted)? {
                Some(p) => {
                    shown = p.0.clone();
                    preview = Some((wanted, p));
                }
                None => {
                    run.log("no valid plan satisfies the remaining feedback; the preview stays")
                }
            }
        }
    }
    Ok((accepted, edited, preview))
}

/// Asks the approver whether the (reviewed, unchanged) plan may be cached, and caches it if so.
fn approve_and_cache_plan(
    run: &mut Run,
    plan: &Plan,
    cost: i64,
    review_sha: String,
) -> Result<bool, HybridError> {
    let decision = run.ctx.approver.plan(plan, Branch::ReviewedOk);
    let who = run.ctx.approver.who();
    run.emit(Event::Approval { item: "plan".into(), decision: decision.clone(), by: who.clone() });
    if decision == Decision::Reject {
        return Ok(false);
    }
    run.cache_plan(KnownPlan {
        prompt_sha: Some(review_sha),
        approved_by: who,
        ..run.known_plan(plan, cost, PlanSource::Solver)
    })
}

/// Reviews the plan of a repaired (or known-flaw) task on the patched domain and folds the
/// result into `v`: the reviewed plan replaces the repaired one, which becomes the original.
pub(super) fn review_repaired(
    run: &mut Run,
    patched: &Input,
    v: &mut Verdict,
    plan: Plan,
    cost: i64,
) -> Result<(), HybridError> {
    let saved_fp = std::mem::replace(&mut run.fp, domain_fingerprint(&patched.domain));
    let reviewed = review(run, patched, plan.clone(), cost);
    run.fp = saved_fp;
    let reviewed = reviewed?;
    v.original_plan = plan;
    v.plan = reviewed.plan;
    v.feedback = reviewed.feedback;
    v.cached |= reviewed.cached;
    v.warnings.extend(reviewed.warnings);
    Ok(())
}

/// Checks that a feedback literal is a ground literal over the task's names.
pub(super) fn feedback_literal_ok(
    domain: &Domain,
    problem: &Problem,
    literal: &str,
) -> Result<(), String> {
    let fixes = FixSet::new(vec![Fix::AddGoal { literal: literal.to_string() }]);
    patch::apply(domain, problem, &fixes)
        .map(|_| ())
        .map_err(|e| format!("feedback literal {literal}: {e}"))
}

/// The fixes that compile accepted feedback into goals.
fn feedback_fixes(items: &[Feedback]) -> FixSet {
    FixSet::goals(
        items.iter().map(|f| (format!("commonsense-{}", f.id), f.literal.as_str(), f.weight)),
    )
}

/// Does the plan leave every feedback literal satisfied at the end?
fn satisfies(domain: &Domain, problem: &Problem, plan: &Plan, items: &[Feedback]) -> bool {
    let hard: Vec<Feedback> =
        items.iter().map(|f| Feedback { weight: None, ..f.clone() }).collect();
    match patch::apply(domain, problem, &feedback_fixes(&hard)) {
        Ok((d, p)) => validate::validate(&d, &p, plan).valid,
        Err(_) => false,
    }
}

/// A validated fixed plan: steps, cost, where it came from, the prompt that produced it.
type FixedPlan = (Plan, i64, PlanSource, Option<String>);

/// Produces a validated plan that satisfies the feedback: first the provider's fixed plan;
/// when it does not validate, the feedback compiled into (soft) goals and solved.
fn fixed_plan(
    run: &mut Run,
    input: &Input,
    original: &Plan,
    items: &[Feedback],
    ask_llm: bool,
) -> Result<Option<FixedPlan>, HybridError> {
    if ask_llm {
        if let Some(p) = llm_fixed_plan(run, input, original, items)? {
            return Ok(Some(p));
        }
        run.log("compiling the feedback into goals for the classical planner");
    }
    compiled_fixed_plan(run, input, items)
}

/// The provider's fixed plan, when it validates and addresses the feedback.
fn llm_fixed_plan(
    run: &mut Run,
    input: &Input,
    original: &Plan,
    items: &[Feedback],
) -> Result<Option<FixedPlan>, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let fb_json = to_json_text("the feedback", items, true)?;
    let plan_text = original.text();
    let mut ctx = context(domain, problem);
    ctx["plan"] = serde_json::json!(original);
    ctx["feedback"] = to_json("the feedback", items)?;
    let req = run.request(
        Mode::GenerateFixedPlan,
        &[
            ("domain", &print_domain(domain)),
            ("problem", &print_problem(problem)),
            ("plan", &plan_text),
            ("feedback", &fb_json),
        ],
        ctx,
    )?;
    let sha = req.prompt_sha.clone();
    let (d, p) = (domain.clone(), problem.clone());
    let its = items.to_vec();
    let checked = run.ask(&req, move |r: &FixedPlanReply| {
        let plan = r.plan().map_err(|_| "the plan does not parse as `(action arg ...)` steps")?;
        let v = validate::validate(&d, &p, &plan);
        if let Some(f) = v.failure {
            return Err(format!("the fixed plan is invalid: {}", f.reason));
        }
        if !satisfies(&d, &p, &plan, &its) {
            return Err("the fixed plan does not address the feedback".into());
        }
        Ok(())
    });
    let Ok(r) = checked else { return Ok(None) };
    // The check above read the plan, so it parses.
    let Ok(plan) = r.plan() else { return Ok(None) };
    Ok(run
        .check_plan(domain, problem, &plan)
        .map(|cost| (plan, cost, PlanSource::LlmFixed, Some(sha))))
}

/// The feedback compiled into goals and solved by the classical planner.
fn compiled_fixed_plan(
    run: &mut Run,
    input: &Input,
    items: &[Feedback],
) -> Result<Option<FixedPlan>, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let fixes = feedback_fixes(items);
    let (d2, p2) = match patch::apply(domain, problem, &fixes) {
        Ok(x) => x,
        Err(e) => {
            run.log(format!("cannot compile the feedback: {e}"));
            return Ok(None);
        }
    };
    let options = run.options;
    let mut r =
        run.solve(&d2, &p2, &options.fixed_plan_search, &options.fixed_plan_limits, "fixed-plan")?;
    if r.status == Status::Limit || r.status == Status::Exhausted {
        r = run.solve(&d2, &p2, &options.search, &options.limits, "fixed-plan")?;
    }
    if r.status != Status::Solved {
        return Ok(None);
    }
    let plan = r.plan.clone();
    // Valid for the original task too (goals were only added).
    match run.check_plan(domain, problem, &plan) {
        Some(cost) if satisfies(domain, problem, &plan, items) => {
            Ok(Some((plan, cost, PlanSource::Compiled, None)))
        }
        _ => Ok(None),
    }
}
