//! `cache sync`: copies the approved rows of one cache into another (SQLite or PostgreSQL, either
//! direction), keeping their provenance.
//!
//! Idempotent: a row whose key the target lacks is added as it is; a key the target holds with
//! the very same row is skipped; a key the target holds from another approval keeps the
//! target's row (the first approval wins, as for any write) and the incoming approval is
//! recorded there as a confirmation: `same` when it approved the same plan or fixes (counted as
//! skipped), a conflict when it approved different ones. Running it again adds nothing.

use serde::Serialize;

use super::{Cache, CacheError, Confirmation, EntryKind};

/// Counts for one table.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SyncCounts {
    pub added: usize,
    pub skipped: usize,
    pub conflicts: usize,
}

/// A key both caches hold with different content: the target's row was kept.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct SyncConflict {
    pub kind: EntryKind,
    pub signature: String,
    pub domain_fp: String,
    /// The row the target kept.
    pub kept_approved_by: String,
    pub kept_approved_at: String,
    pub kept_operator: String,
    /// The row from the source, recorded as a confirmation with `same = false`.
    pub incoming_approved_by: String,
    pub incoming_approved_at: String,
    pub incoming_operator: String,
}

/// What `cache sync` did (`--json` prints this).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SyncReport {
    pub from: String,
    pub to: String,
    pub plans: SyncCounts,
    pub flaws: SyncCounts,
    pub added: usize,
    pub skipped: usize,
    pub conflict_count: usize,
    pub conflicts: Vec<SyncConflict>,
}

struct Incoming<'a> {
    kind: EntryKind,
    signature: &'a str,
    domain_fp: &'a str,
    approved_by: &'a str,
    approved_at: &'a str,
    operator: &'a str,
    host: &'a str,
    robot: &'a str,
    provider: &'a str,
    model: &'a Option<String>,
}

fn confirmation(i: &Incoming<'_>, same: bool) -> Confirmation {
    let opt = |s: &str| Some(s.to_string()).filter(|s| !s.is_empty());
    Confirmation {
        kind: i.kind,
        signature: i.signature.to_string(),
        domain_fp: i.domain_fp.to_string(),
        operator: i.operator.to_string(),
        host: i.host.to_string(),
        robot: opt(i.robot),
        approved_by: i.approved_by.to_string(),
        approved_at: i.approved_at.to_string(),
        provider: opt(i.provider),
        model: i.model.clone(),
        same,
    }
}

/// Copies every approved plan and fix set of `from` into `to`.
pub fn sync(from: &Cache, to: &Cache) -> Result<SyncReport, CacheError> {
    let mut report = SyncReport {
        from: from.describe().to_string(),
        to: to.describe().to_string(),
        ..SyncReport::default()
    };
    let plans = from.store().all_plans()?;
    let flaws = from.store().all_flaws()?;
    let mut target = to.store();
    for row in &plans {
        if target.insert_plan(row)? {
            report.plans.added += 1;
            continue;
        }
        let Some(kept) = target.plans(&row.signature, Some(&row.domain_fp))?.into_iter().next()
        else {
            continue;
        };
        if kept == *row {
            report.plans.skipped += 1;
            continue;
        }
        let same = kept.plan == row.plan;
        let incoming = Incoming {
            kind: EntryKind::Plan,
            signature: &row.signature,
            domain_fp: &row.domain_fp,
            approved_by: &row.approved_by,
            approved_at: &row.approved_at,
            operator: &row.operator,
            host: &row.host,
            robot: &row.robot,
            provider: &row.provider,
            model: &row.model,
        };
        target.confirm(&confirmation(&incoming, same))?;
        if same {
            report.plans.skipped += 1;
        } else {
            report.plans.conflicts += 1;
            report.conflicts.push(SyncConflict {
                kind: EntryKind::Plan,
                signature: row.signature.clone(),
                domain_fp: row.domain_fp.clone(),
                kept_approved_by: kept.approved_by,
                kept_approved_at: kept.approved_at,
                kept_operator: kept.operator,
                incoming_approved_by: row.approved_by.clone(),
                incoming_approved_at: row.approved_at.clone(),
                incoming_operator: row.operator.clone(),
            });
        }
    }
    for row in &flaws {
        if target.insert_flaw(row)? {
            report.flaws.added += 1;
            continue;
        }
        let Some(kept) = target.flaws(&row.signature, Some(&row.domain_fp))?.into_iter().next()
        else {
            continue;
        };
        if kept == *row {
            report.flaws.skipped += 1;
            continue;
        }
        let same = kept.fixes == row.fixes;
        let incoming = Incoming {
            kind: EntryKind::Flaw,
            signature: &row.signature,
            domain_fp: &row.domain_fp,
            approved_by: &row.approved_by,
            approved_at: &row.approved_at,
            operator: &row.operator,
            host: &row.host,
            robot: &row.robot,
            provider: &row.provider,
            model: &row.model,
        };
        target.confirm(&confirmation(&incoming, same))?;
        if same {
            report.flaws.skipped += 1;
        } else {
            report.flaws.conflicts += 1;
            report.conflicts.push(SyncConflict {
                kind: EntryKind::Flaw,
                signature: row.signature.clone(),
                domain_fp: row.domain_fp.clone(),
                kept_approved_by: kept.approved_by,
                kept_approved_at: kept.approved_at,
                kept_operator: kept.operator,
                incoming_approved_by: row.approved_by.clone(),
                incoming_approved_at: row.approved_at.clone(),
                incoming_operator: row.operator.clone(),
            });
        }
    }
    report.added = report.plans.added + report.flaws.added;
    report.skipped = report.plans.skipped + report.flaws.skipped;
    report.conflict_count = report.plans.conflicts + report.flaws.conflicts;
    Ok(report)
}
