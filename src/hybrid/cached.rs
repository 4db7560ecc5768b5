//! Branches 1 and 2 of GetPlan: a known plan for this signature, or a known flaw of its domain.

use super::events::{Branch, Event, PatchProposal};
use super::review::review_repaired;
use super::run::{HybridError, Input, Run, Verdict};
use super::signature::domain_fingerprint;
use crate::cache::{EntryKind, KnownFlaw, KnownPlan, PlanSource};
use crate::pddl::patch;
use crate::pddl::{Domain, Plan, Problem};
use crate::planner::Status;

/// Looks the task up in the caches; `None` when neither cache answers it.
pub(super) fn lookup(run: &mut Run, input: &Input) -> Result<Option<Verdict>, HybridError> {
    let Some(cache) = run.ctx.cache else { return Ok(None) };
    let (domain, problem) = (&input.domain, &input.problem);
    // Branch 1: a known plan for this signature and this very domain.
    let plans = cache.lookup_plans(&run.sig)?;
    if let Some(v) = known_plan(run, domain, problem, &plans) {
        return Ok(Some(v));
    }
    // Branch 2: a known flaw of this domain for this signature.
    let flaw = cache.lookup_flaw(&run.sig, &run.fp)?;
    run.emit(Event::CacheLookup { table: EntryKind::Flaw, hit: flaw.is_some() });
    let Some(flaw) = flaw else { return Ok(None) };
    match patch::apply(domain, problem, &flaw.fixes) {
        Ok((d2, p2)) => known_flaw(run, input, &flaw, &d2, &p2, &plans).map(Some),
        Err(e) => {
            stale(run, EntryKind::Flaw, format!("the cached fixes no longer apply: {e}"));
            Ok(None)
        }
    }
}

fn stale(run: &mut Run, table: EntryKind, reason: String) {
    run.emit(Event::StaleCacheEntry { table, reason });
}

/// Branch 1: the cached plan for this domain, when it still validates.
fn known_plan(
    run: &mut Run,
    domain: &Domain,
    problem: &Problem,
    plans: &[KnownPlan],
) -> Option<Verdict> {
    let hit = plans.iter().find(|p| p.domain_fp == run.fp);
    run.emit(Event::CacheLookup { table: EntryKind::Plan, hit: hit.is_some() });
    let entry = hit?;
    if let Some(cost) = run.check_plan(domain, problem, &entry.plan) {
        let mut v = Verdict::new(Branch::CachedPlan).with_plan(entry.plan.clone(), cost);
        v.cache_hit = true;
        return Some(v);
    }
    stale(
        run,
        EntryKind::Plan,
        "the cached plan no longer validates against this domain and problem".into(),
    );
    None
}

/// Branch 2: the cached fixes applied; the patched domain's cached plan reused once it
/// re-validates, else the patched task re-solved (and reviewed before anything caches it).
fn known_flaw(
    run: &mut Run,
    input: &Input,
    flaw: &KnownFlaw,
    d2: &Domain,
    p2: &Problem,
    plans: &[KnownPlan],
) -> Result<Verdict, HybridError> {
    let fp2 = domain_fingerprint(d2);
    let proposal_diff = patch::diff((&input.domain, &input.problem), (d2, p2));
    let mut plan: Option<(Plan, i64)> = None;
    if let Some(entry) = plans.iter().find(|p| p.domain_fp == fp2) {
        if let Some(cost) = run.check_plan(d2, p2, &entry.plan) {
            plan = Some((entry.plan.clone(), cost));
        }
    }
    let mut cached = false;
    let mut to_review: Option<(Plan, i64)> = None;
    if plan.is_none() {
        let options = run.options;
        let r = run.solve(d2, p2, &options.search, &options.limits, "known-flaw")?;
        if r.status == Status::Solved {
            let p = r.plan.clone();
            let cost = r.cost.unwrap_or(0);
            if options.review_repaired {
                to_review = Some((p.clone(), cost));
            } else {
                // Approved with the fix it follows from.
                cached = run.cache_plan(KnownPlan {
                    domain_fp: fp2.clone(),
                    model: flaw.model.clone(),
                    prompt_sha: flaw.prompt_sha.clone(),
                    approved_by: flaw.approved_by.clone(),
                    ..run.known_plan(&p, cost, PlanSource::Repaired)
                })?;
            }
            plan = Some((p, cost));
        }
    }
    let mut v = Verdict::new(Branch::KnownFlaw);
    v.cache_hit = true;
    v.cached = cached;
    v.fixes = vec![PatchProposal {
        id: "cached".into(),
        fixes: flaw.fixes.clone(),
        rationale: flaw.rationale.clone(),
        diff: proposal_diff,
        resolves: plan.is_some(),
        plan: plan.as_ref().map(|p| p.0.clone()).unwrap_or_default(),
    }];
    v.plan = plan;
    if let Some((p, cost)) = to_review {
        let patched = Input { domain: d2.clone(), problem: p2.clone(), label: input.label.clone() };
        review_repaired(run, &patched, &mut v, p, cost)?;
    }
    Ok(v)
}
