//! `cache sync`: copies the approved rows of one cache into another (SQLite or PostgreSQL, either
//! direction), keeping their provenance.
//!
//! Idempotent: a row whose key the target lacks is added as it is; a key the target holds with
//! the very same row is skipped; a key the target holds from another approval keeps the
//! target's row (the first approval wins, as for any write) and the incoming approval is
//! recorded there as a confirmation: `same` when it approved the same plan or fixes (counted as
//! skipped), a conflict when it approved different ones. Running it again adds nothing.
//!
//! The source's confirmations (the later approvals it recorded for its rows) are copied too,
//! keeping their provenance; one the target holds already, or that is the approval of the row
//! the target kept, is skipped. Its `same` is restated against the target's row: a confirmation
//! of the same plan as the source's row is "the same" in the target only when the target kept
//! that plan too.

use serde::Serialize;

use super::rows::{FlawRow, PlanRow};
use super::{Cache, CacheError, Confirmation, EntryKind, Store};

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
    /// Confirmations copied (`added`) or already there (`skipped`); never conflicts.
    pub confirmations: SyncCounts,
    pub added: usize,
    pub skipped: usize,
    pub conflict_count: usize,
    pub conflicts: Vec<SyncConflict>,
}

pub(super) struct Incoming<'a> {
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
    let store: &mut dyn Store = target.as_mut();
    for row in &plans {
        merge(store, row, &mut report.plans, &mut report.conflicts)?;
    }
    for row in &flaws {
        merge(store, row, &mut report.flaws, &mut report.conflicts)?;
    }
    for c in from.store().all_confirmations()? {
        let source = match c.kind {
            EntryKind::Plan => approval_of(&plans, &c),
            EntryKind::Flaw => approval_of(&flaws, &c),
        };
        let kept = match c.kind {
            EntryKind::Plan => stored_approval::<PlanRow>(store, &c)?,
            EntryKind::Flaw => stored_approval::<FlawRow>(store, &c)?,
        };
        let Some((kept_content, kept_approval)) = kept else { continue };
        if kept_approval == approval_key(&c) {
            // The target's row is this very approval.
            report.confirmations.skipped += 1;
            continue;
        }
        let same = c.same && source.is_some_and(|content| content == kept_content);
        if store.confirm(&Confirmation { same, ..c })? {
            report.confirmations.added += 1;
        } else {
            report.confirmations.skipped += 1;
        }
    }
    report.added = report.plans.added + report.flaws.added;
    report.skipped = report.plans.skipped + report.flaws.skipped;
    report.conflict_count = report.plans.conflicts + report.flaws.conflicts;
    Ok(report)
}

/// Who approved, where and when: what tells two approvals of one key apart.
type ApprovalKey = (String, String, String, String);

fn approval_key(c: &Confirmation) -> ApprovalKey {
    (c.approved_by.clone(), c.approved_at.clone(), c.operator.clone(), c.host.clone())
}

fn row_approval<R: Approved>(r: &R) -> ApprovalKey {
    let i = r.incoming();
    (i.approved_by.into(), i.approved_at.into(), i.operator.into(), i.host.into())
}

/// The content of the source row a confirmation confirms.
fn approval_of<'r, R: Approved>(rows: &'r [R], c: &Confirmation) -> Option<&'r str> {
    rows.iter()
        .find(|r| {
            let i = r.incoming();
            i.signature == c.signature && i.domain_fp == c.domain_fp
        })
        .map(R::content)
}

/// The target's row for a confirmation's key: its content and its approval.
fn stored_approval<R: Approved>(
    store: &mut dyn Store,
    c: &Confirmation,
) -> Result<Option<(String, ApprovalKey)>, CacheError> {
    Ok(R::lookup(store, &c.signature, &c.domain_fp)?
        .map(|r| (r.content().to_string(), row_approval(&r))))
}

/// A row `sync` copies: a known plan or a known flaw, with its approval.
pub(super) trait Approved: PartialEq + Sized {
    const KIND: EntryKind;
    /// Inserts the row if its key is new; `true` when inserted.
    fn insert(&self, store: &mut dyn Store) -> Result<bool, CacheError>;
    /// The row the store holds for the same key, if any.
    fn kept(&self, store: &mut dyn Store) -> Result<Option<Self>, CacheError> {
        let i = self.incoming();
        Self::lookup(store, i.signature, i.domain_fp)
    }
    /// The row the store holds for a key, if any.
    fn lookup(
        store: &mut dyn Store,
        signature: &str,
        domain_fp: &str,
    ) -> Result<Option<Self>, CacheError>;
    /// What was approved: the plan or the fixes.
    fn content(&self) -> &str;
    fn incoming(&self) -> Incoming<'_>;
}

macro_rules! approved {
    ($row:ty, $kind:expr, $insert:ident, $lookup:ident, $content:ident) => {
        impl Approved for $row {
            const KIND: EntryKind = $kind;
            fn insert(&self, store: &mut dyn Store) -> Result<bool, CacheError> {
                store.$insert(self)
            }
            fn lookup(
                store: &mut dyn Store,
                signature: &str,
                domain_fp: &str,
            ) -> Result<Option<Self>, CacheError> {
                Ok(store.$lookup(signature, Some(domain_fp))?.into_iter().next())
            }
            fn content(&self) -> &str {
                &self.$content
            }
            fn incoming(&self) -> Incoming<'_> {
                Incoming {
                    kind: Self::KIND,
                    signature: &self.signature,
                    domain_fp: &self.domain_fp,
                    approved_by: &self.provenance.approved_by,
                    approved_at: &self.provenance.approved_at,
                    operator: &self.provenance.operator,
                    host: &self.provenance.host,
                    robot: &self.provenance.robot,
                    provider: &self.provenance.provider,
                    model: &self.provenance.model,
                }
            }
        }
    };
}
approved!(PlanRow, EntryKind::Plan, insert_plan, plans, plan);
approved!(FlawRow, EntryKind::Flaw, insert_flaw, flaws, fixes);

/// Copies one row: added when the key is new, skipped when the target holds the same row or
/// the same content (recorded as a confirmation), a conflict otherwise (the target's row kept,
/// the incoming approval recorded).
fn merge<R: Approved>(
    store: &mut dyn Store,
    row: &R,
    counts: &mut SyncCounts,
    conflicts: &mut Vec<SyncConflict>,
) -> Result<(), CacheError> {
    match meet(store, row)? {
        Met::Inserted => counts.added += 1,
        Met::Gone => {}
        Met::Same | Met::Confirmed { same: true, .. } => counts.skipped += 1,
        Met::Confirmed { kept, same: false } => {
            counts.conflicts += 1;
            let incoming = row.incoming();
            let kept = kept.incoming();
            conflicts.push(SyncConflict {
                kind: R::KIND,
                signature: incoming.signature.to_string(),
                domain_fp: incoming.domain_fp.to_string(),
                kept_approved_by: kept.approved_by.to_string(),
                kept_approved_at: kept.approved_at.to_string(),
                kept_operator: kept.operator.to_string(),
                incoming_approved_by: incoming.approved_by.to_string(),
                incoming_approved_at: incoming.approved_at.to_string(),
                incoming_operator: incoming.operator.to_string(),
            });
        }
    }
    Ok(())
}

/// How an approved row met the store.
pub(super) enum Met<R> {
    /// Its key was new: the row is stored.
    Inserted,
    /// Its key was taken, but the row holding it is gone (deleted in between).
    Gone,
    /// The store holds this very row.
    Same,
    /// The store holds another approval of the key (`kept`, the first one wins); this one is
    /// recorded as a confirmation, `same` when it approved the same plan or fixes.
    Confirmed { kept: R, same: bool },
}

/// Offers `row` to the store: inserted when its key is new, else recorded as a confirmation of
/// the row already kept (the one path both `Cache::put_*` and [`sync`] take).
pub(super) fn meet<R: Approved>(store: &mut dyn Store, row: &R) -> Result<Met<R>, CacheError> {
    if row.insert(store)? {
        return Ok(Met::Inserted);
    }
    let Some(kept) = row.kept(store)? else { return Ok(Met::Gone) };
    if kept == *row {
        return Ok(Met::Same);
    }
    let same = kept.content() == row.content();
    store.confirm(&confirmation(&row.incoming(), same))?;
    Ok(Met::Confirmed { kept, same })
}
