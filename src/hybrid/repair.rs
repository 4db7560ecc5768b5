//! Branch 3B of GetPlan: the task was proved unsolvable; the model's gap analysis proposes
//! domain fixes, which are applied, re-solved and put to the approver.

use super::events::{Branch, Decision, Event, PatchProposal};
use super::review::review_repaired;
use super::run::{context, to_json, to_json_text, HybridError, Input, Run, Verdict};
use super::signature::domain_fingerprint;
use crate::cache::{now_rfc3339, KnownFlaw, KnownPlan, PlanSource, Provenance};
use crate::llm::reply::GapAnalysisReply;
use crate::llm::Mode;
use crate::pddl::patch;
use crate::pddl::printer::{print_domain, print_problem};
use crate::pddl::{Domain, Problem};
use crate::planner::{PlanReport, Status};

/// Asks for the missing piece of the domain and repairs the task with it, if approved.
pub(super) fn gap_analysis(
    run: &mut Run,
    input: &Input,
    report: PlanReport,
) -> Result<Verdict, HybridError> {
    let (domain, problem) = (&input.domain, &input.problem);
    let explanation = to_json("the planner's explanation", &report.explanation)?;
    let mut v = Verdict::new(Branch::Unsolvable);
    v.explanation = Some(explanation.clone());
    let (reply, sha) = match ask_gap_analysis(run, domain, problem, &report, explanation)? {
        Ok(Some(x)) => x,
        Ok(None) => return Ok(v),
        Err(why) => {
            // The provider failed: no repair was tried, which is not a proof that none exists.
            v.warnings.push(format!(
                "the gap analysis failed, so no repair was tried (not a proof that none exists): {why}"
            ));
            v.provider_failed = true;
            return Ok(v);
        }
    };
    let Some(fixes) = reply.fixes.clone().filter(|f| !f.fixes.is_empty()) else {
        run.log("the gap analysis found no fix: truly unsolvable");
        return Ok(v);
    };
    let key = to_json_text("the proposed fixes", &fixes, false)?;
    if run.ctx.memory.is_rejected(&run.sig, &key) {
        run.log("this fix was rejected earlier in this session; not proposed again");
        return Ok(v);
    }
    let (d2, p2) = match patch::apply(domain, problem, &fixes) {
        Ok(x) => x,
        Err(e) => {
            run.llm_failed(Mode::GapAnalysisForDomain, &e.to_string());
            return Ok(v);
        }
    };
    let options = run.options;
    let r = run.solve(&d2, &p2, &options.search, &options.limits, "repair")?;
    let resolves = r.status == Status::Solved;
    let plan = r.plan.clone();
    let proposal = PatchProposal {
        id: "p1".into(),
        fixes: fixes.clone(),
        rationale: reply.rationale.clone(),
        diff: patch::diff((domain, problem), (&d2, &p2)),
        resolves,
        plan: plan.clone(),
    };
    run.emit(Event::PatchProposed { patch: proposal.clone() });
    v.fixes = vec![proposal.clone()];
    if !resolves {
        run.log(
            "the proposed fix does not make the task solvable; it is not offered as applicable",
        );
        return Ok(v);
    }
    let decision = run.ctx.approver.patch(&proposal);
    let who = run.ctx.approver.who();
    run.emit(Event::Approval {
        item: "patch p1".into(),
        decision: decision.clone(),
        by: who.clone(),
    });
    if decision == Decision::Reject {
        run.ctx.memory.reject(&run.sig, &key);
        return Ok(v);
    }
    let cost = r.cost.unwrap_or(0);
    v.branch = Branch::Repaired;
    v.plan = Some((plan.clone(), cost));
    v.cached = run.cache_flaw(KnownFlaw {
        signature: run.sig.clone(),
        domain_fp: run.fp.clone(),
        fixes,
        rationale: reply.rationale.clone(),
        model: run.model(),
        prompt_sha: Some(sha.clone()),
        approved_by: who.clone(),
        approved_at: now_rfc3339(),
        provenance: Provenance::proposed_by(run.ctx.provider.name()),
    })?;
    if run.options.review_repaired {
        // The repaired plan is a plan like any other: reviewed on the patched task, and cached
        // for the patched domain only as the operator approves it.
        let patched = Input { domain: d2, problem: p2, label: input.label.clone() };
        review_repaired(run, &patched, &mut v, plan, cost)?;
    } else {
        run.cache_plan(KnownPlan {
            domain_fp: domain_fingerprint(&d2),
            prompt_sha: Some(sha),
            approved_by: who,
            ..run.known_plan(&plan, cost, PlanSource::Repaired)
        })?;
    }
    Ok(v)
}

/// Asks for the gap analysis; the reply (its fixes applicable and type-correct) and the
/// prompt's hash, `None` when the model gave none, or why the provider failed.
fn ask_gap_analysis(
    run: &mut Run,
    domain: &Domain,
    problem: &Problem,
    report: &PlanReport,
    explanation: serde_json::Value,
) -> Result<Result<Option<(GapAnalysisReply, String)>, String>, HybridError> {
    let expl_text = report.explanation.as_ref().map(|e| e.to_string()).unwrap_or_default();
    let mut ctx = context(domain, problem);
    ctx["explanation"] = explanation;
    let req = run.request(
        Mode::GapAnalysisForDomain,
        &[
            ("domain", &print_domain(domain)),
            ("problem", &print_problem(problem)),
            ("error", "the planner proved the task unsolvable"),
            ("explanation", &expl_text),
        ],
        ctx,
    )?;
    let (d, p) = (domain.clone(), problem.clone());
    // The semantic check: fixes present, applicable, type-correct. (Solvability is checked
    // by the caller, so that a fix that does not help is reported rather than silently retried.)
    let check = move |r: &GapAnalysisReply| -> Result<(), String> {
        match &r.fixes {
            None if !r.missing_actions.is_empty() => Err(format!(
                "the reply names missing action(s) {} but gives no schema: give each as an add-action fix with parameters, precondition and effect",
                r.missing_actions.join(", ")
            )),
            None => Ok(()),
            Some(f) => patch::apply(&d, &p, f).map(|_| ()).map_err(|e| e.to_string()),
        }
    };
    Ok(match run.ask(&req, check) {
        Ok(r) => Ok(Some((r, req.prompt_sha))),
        Err(u) => Err(u.reason),
    })
}
