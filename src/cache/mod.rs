//! The persistent caches of the seed's Algorithm 1, in one SQLite file: `known_plans` (problem
//! signature → approved plan) and `known_flaws` (problem signature → approved domain fix set).
//!
//! Invariants:
//! - **The cache stores only what it is given.** It does not validate plans or fixes and does not
//!   ask for approval: the hybrid loop validates every plan and fix, obtains approval from its
//!   `Approver`, and only then calls `put_*`. The one check here is that `approved_by` is not
//!   empty, so an unapproved entry cannot be written by mistake.
//! - Every entry is keyed by `(signature, domain_fp)`: an edited domain never matches an entry
//!   made for the old one (`plans_for` still lists them, so a stale entry can be reported).
//! - The schema comes from numbered migrations (`migrations/NNNN_*.sql`) applied at open. A file
//!   from a newer Cogent, or a database that is not a Cogent cache, is refused before anything
//!   is written to it.
//! - WAL journal, `synchronous = FULL` and a busy timeout: several processes share one file, and
//!   an acknowledged write survives the process being killed.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rusqlite::{params, Connection, OpenFlags, OptionalExtension};
use rusqlite_migration::{Migrations, M};
use serde::{Deserialize, Serialize};

use crate::pddl::patch::Feedback;
use crate::pddl::patch::FixSet;

/// The migrations, in order; the schema version is their count.
const MIGRATION_LIST: &[M<'static>] = &[M::up(include_str!("migrations/0001_init.sql"))];

/// The schema version this build writes.
pub const SCHEMA_VERSION: u32 = MIGRATION_LIST.len() as u32;

/// SQLite `application_id` of a Cogent cache (`'COGN'`).
pub const APPLICATION_ID: i64 = 0x434F_474E;

/// How long a writer waits for another process's lock before giving up.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// Where a plan came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanSource {
    /// The classical planner's plan, reviewed OK.
    Solver,
    /// A plan the LLM fixed (validated).
    LlmFixed,
    /// The planner's plan after compiling feedback into (soft) goals.
    Compiled,
    /// A plan for the domain repaired with a known or new fix set.
    Repaired,
}

impl PlanSource {
    /// The stored name.
    pub fn as_str(self) -> &'static str {
        match self {
            PlanSource::Solver => "solver",
            PlanSource::LlmFixed => "llm-fixed",
            PlanSource::Compiled => "compiled",
            PlanSource::Repaired => "repaired",
        }
    }

    fn parse(s: &str) -> Option<PlanSource> {
        [PlanSource::Solver, PlanSource::LlmFixed, PlanSource::Compiled, PlanSource::Repaired]
            .into_iter()
            .find(|p| p.as_str() == s)
    }
}

/// A row of `known_plans`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct KnownPlan {
    pub signature: String,
    pub domain_fp: String,
    /// Steps in IPC form `(action arg ...)`.
    pub plan: Vec<String>,
    pub cost: i64,
    pub source: PlanSource,
    /// The review feedback the plan answers (empty when reviewed OK).
    pub review_feedback: Vec<Feedback>,
    pub model: Option<String>,
    pub prompt_sha: Option<String>,
    /// Who approved it (`operator`, `auto`, a user name). Must not be empty.
    pub approved_by: String,
    /// RFC 3339 UTC time of approval.
    pub approved_at: String,
}

/// A row of `known_flaws`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct KnownFlaw {
    pub signature: String,
    pub domain_fp: String,
    pub fixes: FixSet,
    pub rationale: String,
    pub model: Option<String>,
    pub prompt_sha: Option<String>,
    pub approved_by: String,
    pub approved_at: String,
}

/// Which table an entry is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EntryKind {
    Plan,
    Flaw,
}

/// One line of `cogent cache list`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct EntrySummary {
    pub kind: EntryKind,
    pub signature: String,
    pub domain_fp: String,
    /// Plan source, or `fix` for a flaw.
    pub source: String,
    /// Plan steps, or number of fixes.
    pub size: usize,
    pub approved_by: String,
    pub approved_at: String,
}

/// Everything stored for one signature.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Entries {
    pub plans: Vec<KnownPlan>,
    pub flaws: Vec<KnownFlaw>,
}

impl Entries {
    /// No entry at all?
    pub fn is_empty(&self) -> bool {
        self.plans.is_empty() && self.flaws.is_empty()
    }
}

/// The whole cache as JSON (`cogent cache export --json`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CacheExport {
    pub schema_version: u32,
    pub plans: Vec<KnownPlan>,
    pub flaws: Vec<KnownFlaw>,
}

/// A cache failure.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("{path}: cannot open the cache: {source}")]
    Open {
        path: PathBuf,
        #[source]
        source: rusqlite::Error,
    },
    #[error("{path}: cannot create the cache folder: {source}")]
    CreateDir {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a Cogent cache ({what}); it was left untouched")]
    Foreign { path: PathBuf, what: String },
    #[error(
        "{path}: the cache has schema version {found}, but this build knows only up to \
         {supported}; it was written by a newer Cogent and was left untouched"
    )]
    TooNew { path: PathBuf, found: u32, supported: u32 },
    #[error("{path}: migrating the cache failed: {what}")]
    Migrate { path: PathBuf, what: String },
    #[error("cache {what}: {source}")]
    Sql {
        what: &'static str,
        #[source]
        source: rusqlite::Error,
    },
    #[error("refusing to cache an unapproved entry for {signature}: approved_by is empty")]
    Unapproved { signature: String },
    #[error("refusing to cache an entry with an empty {field}")]
    MissingField { field: &'static str },
    #[error("cache entry {signature}: stored {field} is unreadable: {what}")]
    Corrupt { signature: String, field: &'static str, what: String },
    #[error("signature prefix {prefix:?} matches {count} signatures; give more characters")]
    Ambiguous { prefix: String, count: usize },
}

fn sql(what: &'static str) -> impl FnOnce(rusqlite::Error) -> CacheError {
    move |source| CacheError::Sql { what, source }
}

/// The current time in RFC 3339 UTC (for `approved_at`).
pub fn now_rfc3339() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true)
}

/// `COGENT_CACHE`, else `<data dir>/cogent/cache.sqlite`.
pub fn default_path() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("COGENT_CACHE").filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    directories::ProjectDirs::from("", "", "cogent").map(|d| d.data_dir().join("cache.sqlite"))
}

/// An open cache.
#[derive(Debug)]
pub struct Cache {
    conn: Connection,
    path: Option<PathBuf>,
}

impl Cache {
    /// Opens (creating if needed) the cache file at `path`, checks it is ours and not newer,
    /// switches it to WAL and applies pending migrations.
    pub fn open(path: impl AsRef<Path>) -> Result<Cache, CacheError> {
        let path = path.as_ref().to_path_buf();
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            if !parent.exists() {
                std::fs::create_dir_all(parent).map_err(|source| CacheError::CreateDir {
                    path: parent.to_path_buf(),
                    source,
                })?;
            }
        }
        let flags = OpenFlags::SQLITE_OPEN_READ_WRITE
            | OpenFlags::SQLITE_OPEN_CREATE
            | OpenFlags::SQLITE_OPEN_NO_MUTEX
            | OpenFlags::SQLITE_OPEN_URI;
        let conn = Connection::open_with_flags(&path, flags)
            .map_err(|source| CacheError::Open { path: path.clone(), source })?;
        Self::init(conn, Some(path))
    }

    /// A private in-memory cache (tests, `--approve none` runs).
    pub fn open_in_memory() -> Result<Cache, CacheError> {
        let conn = Connection::open_in_memory()
            .map_err(|source| CacheError::Open { path: PathBuf::from(":memory:"), source })?;
        Self::init(conn, None)
    }

    fn init(mut conn: Connection, path: Option<PathBuf>) -> Result<Cache, CacheError> {
        let p = path.clone().unwrap_or_else(|| PathBuf::from(":memory:"));
        conn.busy_timeout(BUSY_TIMEOUT)
            .map_err(|source| CacheError::Open { path: p.clone(), source })?;
        check_ours(&conn, &p)?;
        if path.is_some() {
            // Switching to WAL takes a lock the busy timeout does not wait for: another
            // process opening the same new file at the same moment makes it fail with
            // SQLITE_BUSY, so it is retried for as long as the busy timeout.
            let mut waited = Duration::ZERO;
            let mode: String = loop {
                match conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get::<_, String>(0)) {
                    Err(rusqlite::Error::SqliteFailure(f, _))
                        if f.code == rusqlite::ErrorCode::DatabaseBusy && waited < BUSY_TIMEOUT =>
                    {
                        std::thread::sleep(Duration::from_millis(20));
                        waited += Duration::from_millis(20);
                    }
                    other => {
                        break other
                            .map_err(|source| CacheError::Open { path: p.clone(), source })?
                    }
                }
            };
            if !mode.eq_ignore_ascii_case("wal") {
                return Err(CacheError::Migrate {
                    path: p,
                    what: format!("cannot switch to WAL journaling (journal_mode is {mode})"),
                });
            }
        }
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(|source| CacheError::Open { path: p.clone(), source })?;
        let migrations = Migrations::from_slice(MIGRATION_LIST);
        if let Err(e) = migrations.to_latest(&mut conn) {
            // Another process may have migrated the file at the same moment: fine if it is
            // now at our version.
            let now = user_version(&conn).unwrap_or(0);
            if now != SCHEMA_VERSION {
                return Err(CacheError::Migrate { path: p, what: e.to_string() });
            }
        }
        Ok(Cache { conn, path })
    }

    /// The file, or `None` in memory.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// The schema version of the open file.
    pub fn schema_version(&self) -> Result<u32, CacheError> {
        user_version(&self.conn).map_err(sql("reading the schema version"))
    }

    /// `PRAGMA journal_mode` (`wal` for a file).
    pub fn journal_mode(&self) -> Result<String, CacheError> {
        self.conn
            .query_row("PRAGMA journal_mode", [], |r| r.get(0))
            .map_err(sql("reading journal_mode"))
    }

    /// `PRAGMA integrity_check`: `ok` when the file is sound.
    pub fn integrity_check(&self) -> Result<String, CacheError> {
        self.conn
            .query_row("PRAGMA integrity_check", [], |r| r.get(0))
            .map_err(sql("checking integrity"))
    }

    /// The approved plan for a signature under this domain fingerprint.
    pub fn get_plan(
        &self,
        signature: &str,
        domain_fp: &str,
    ) -> Result<Option<KnownPlan>, CacheError> {
        let row = self
            .conn
            .prepare_cached(&format!(
                "SELECT {PLAN_COLS} FROM known_plans WHERE signature = ?1 AND domain_fp = ?2"
            ))
            .map_err(sql("reading a plan"))?
            .query_row(params![signature, domain_fp], plan_row)
            .optional()
            .map_err(sql("reading a plan"))?;
        row.map(decode_plan).transpose()
    }

    /// Every plan stored for a signature, under any domain fingerprint.
    pub fn plans_for(&self, signature: &str) -> Result<Vec<KnownPlan>, CacheError> {
        self.query_plans("WHERE signature = ?1 ORDER BY domain_fp", params![signature])
    }

    /// Stores (or replaces) an approved plan. See the module invariant: call only after
    /// validation and approval.
    pub fn put_plan(&self, p: &KnownPlan) -> Result<(), CacheError> {
        check_key(&p.signature, &p.domain_fp, &p.approved_by, &p.approved_at)?;
        if p.plan.is_empty() {
            return Err(CacheError::MissingField { field: "plan" });
        }
        let plan = to_json(&p.plan)?;
        let feedback = to_json(&p.review_feedback)?;
        self.conn
            .prepare_cached(
                "INSERT INTO known_plans (signature, domain_fp, plan, cost, source, review_feedback, \
                 model, prompt_sha, approved_by, approved_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10) \
                 ON CONFLICT (signature, domain_fp) DO UPDATE SET plan = excluded.plan, cost = excluded.cost, \
                 source = excluded.source, review_feedback = excluded.review_feedback, model = excluded.model, \
                 prompt_sha = excluded.prompt_sha, approved_by = excluded.approved_by, approved_at = excluded.approved_at",
            )
            .map_err(sql("writing a plan"))?
            .execute(params![
                p.signature,
                p.domain_fp,
                plan,
                p.cost,
                p.source.as_str(),
                feedback,
                p.model,
                p.prompt_sha,
                p.approved_by,
                p.approved_at
            ])
            .map_err(sql("writing a plan"))?;
        Ok(())
    }

    /// The approved fix set for a signature under this domain fingerprint.
    pub fn get_flaw(
        &self,
        signature: &str,
        domain_fp: &str,
    ) -> Result<Option<KnownFlaw>, CacheError> {
        let row = self
            .conn
            .prepare_cached(&format!(
                "SELECT {FLAW_COLS} FROM known_flaws WHERE signature = ?1 AND domain_fp = ?2"
            ))
            .map_err(sql("reading a flaw"))?
            .query_row(params![signature, domain_fp], flaw_row)
            .optional()
            .map_err(sql("reading a flaw"))?;
        row.map(decode_flaw).transpose()
    }

    /// Every fix set stored for a signature, under any domain fingerprint.
    pub fn flaws_for(&self, signature: &str) -> Result<Vec<KnownFlaw>, CacheError> {
        self.query_flaws("WHERE signature = ?1 ORDER BY domain_fp", params![signature])
    }

    /// Stores (or replaces) an approved fix set. Call only after validation and approval.
    pub fn put_flaw(&self, f: &KnownFlaw) -> Result<(), CacheError> {
        check_key(&f.signature, &f.domain_fp, &f.approved_by, &f.approved_at)?;
        if f.fixes.fixes.is_empty() {
            return Err(CacheError::MissingField { field: "fixes" });
        }
        let fixes = to_json(&f.fixes)?;
        self.conn
            .prepare_cached(
                "INSERT INTO known_flaws (signature, domain_fp, fixes, rationale, model, prompt_sha, \
                 approved_by, approved_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8) \
                 ON CONFLICT (signature, domain_fp) DO UPDATE SET fixes = excluded.fixes, \
                 rationale = excluded.rationale, model = excluded.model, prompt_sha = excluded.prompt_sha, \
                 approved_by = excluded.approved_by, approved_at = excluded.approved_at",
            )
            .map_err(sql("writing a flaw"))?
            .execute(params![
                f.signature,
                f.domain_fp,
                fixes,
                f.rationale,
                f.model,
                f.prompt_sha,
                f.approved_by,
                f.approved_at
            ])
            .map_err(sql("writing a flaw"))?;
        Ok(())
    }

    /// A summary of every entry, plans first, newest approval first within each.
    pub fn list(&self) -> Result<Vec<EntrySummary>, CacheError> {
        let mut out = Vec::new();
        for p in self.query_plans("ORDER BY approved_at DESC, signature", params![])? {
            out.push(EntrySummary {
                kind: EntryKind::Plan,
                size: p.plan.len(),
                source: p.source.as_str().to_string(),
                signature: p.signature,
                domain_fp: p.domain_fp,
                approved_by: p.approved_by,
                approved_at: p.approved_at,
            });
        }
        for f in self.query_flaws("ORDER BY approved_at DESC, signature", params![])? {
            out.push(EntrySummary {
                kind: EntryKind::Flaw,
                size: f.fixes.fixes.len(),
                source: "fix".to_string(),
                signature: f.signature,
                domain_fp: f.domain_fp,
                approved_by: f.approved_by,
                approved_at: f.approved_at,
            });
        }
        Ok(out)
    }

    /// Resolves a full signature or a unique prefix of one (at least 4 characters).
    pub fn resolve(&self, sig_or_prefix: &str) -> Result<Option<String>, CacheError> {
        let q = sig_or_prefix.trim();
        if q.is_empty() {
            return Ok(None);
        }
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT signature FROM known_plans WHERE signature = ?1 OR (length(?1) >= 4 AND substr(signature, 1, length(?1)) = ?1) \
                 UNION SELECT signature FROM known_flaws WHERE signature = ?1 OR (length(?1) >= 4 AND substr(signature, 1, length(?1)) = ?1)",
            )
            .map_err(sql("looking up a signature"))?;
        let sigs: Vec<String> = stmt
            .query_map(params![q], |r| r.get(0))
            .map_err(sql("looking up a signature"))?
            .collect::<Result<_, _>>()
            .map_err(sql("looking up a signature"))?;
        if sigs.iter().any(|s| s == q) {
            return Ok(Some(q.to_string()));
        }
        match sigs.len() {
            0 => Ok(None),
            1 => Ok(sigs.into_iter().next()),
            count => Err(CacheError::Ambiguous { prefix: q.to_string(), count }),
        }
    }

    /// Everything stored for a signature (or unique prefix).
    pub fn show(&self, sig_or_prefix: &str) -> Result<Entries, CacheError> {
        let Some(sig) = self.resolve(sig_or_prefix)? else { return Ok(Entries::default()) };
        Ok(Entries { plans: self.plans_for(&sig)?, flaws: self.flaws_for(&sig)? })
    }

    /// Deletes every entry of a signature (or unique prefix); returns how many rows went.
    pub fn delete(&self, sig_or_prefix: &str) -> Result<usize, CacheError> {
        let Some(sig) = self.resolve(sig_or_prefix)? else { return Ok(0) };
        let a = self
            .conn
            .execute("DELETE FROM known_plans WHERE signature = ?1", params![sig])
            .map_err(sql("deleting plans"))?;
        let b = self
            .conn
            .execute("DELETE FROM known_flaws WHERE signature = ?1", params![sig])
            .map_err(sql("deleting flaws"))?;
        Ok(a + b)
    }

    /// Every entry, for `cache export`.
    pub fn export(&self) -> Result<CacheExport, CacheError> {
        Ok(CacheExport {
            schema_version: self.schema_version()?,
            plans: self.query_plans("ORDER BY signature, domain_fp", params![])?,
            flaws: self.query_flaws("ORDER BY signature, domain_fp", params![])?,
        })
    }

    fn query_plans(
        &self,
        tail: &str,
        args: &[&dyn rusqlite::ToSql],
    ) -> Result<Vec<KnownPlan>, CacheError> {
        let mut stmt = self
            .conn
            .prepare_cached(&format!("SELECT {PLAN_COLS} FROM known_plans {tail}"))
            .map_err(sql("reading plans"))?;
        let rows: Vec<RawPlan> = stmt
            .query_map(args, plan_row)
            .map_err(sql("reading plans"))?
            .collect::<Result<_, _>>()
            .map_err(sql("reading plans"))?;
        rows.into_iter().map(decode_plan).collect()
    }

    fn query_flaws(
        &self,
        tail: &str,
        args: &[&dyn rusqlite::ToSql],
    ) -> Result<Vec<KnownFlaw>, CacheError> {
        let mut stmt = self
            .conn
            .prepare_cached(&format!("SELECT {FLAW_COLS} FROM known_flaws {tail}"))
            .map_err(sql("reading flaws"))?;
        let rows: Vec<RawFlaw> = stmt
            .query_map(args, flaw_row)
            .map_err(sql("reading flaws"))?
            .collect::<Result<_, _>>()
            .map_err(sql("reading flaws"))?;
        rows.into_iter().map(decode_flaw).collect()
    }
}

fn user_version(conn: &Connection) -> Result<u32, rusqlite::Error> {
    conn.query_row("PRAGMA user_version", [], |r| r.get::<_, i64>(0))
        .map(|v| u32::try_from(v).unwrap_or(u32::MAX))
}

/// Refuses a file that is not a Cogent cache or is newer than this build, before any write.
/// Its reads share one read transaction: another process may be migrating the file right now,
/// and separate reads could see the header from before its commit and the tables from after.
fn check_ours(conn: &Connection, path: &Path) -> Result<(), CacheError> {
    let snapshot = conn
        .unchecked_transaction()
        .map_err(|source| CacheError::Open { path: path.to_path_buf(), source })?;
    let checked = check_header(&snapshot, path);
    let ended = snapshot.finish();
    checked?;
    ended.map_err(|source| CacheError::Open { path: path.to_path_buf(), source })
}

fn check_header(conn: &Connection, path: &Path) -> Result<(), CacheError> {
    let foreign = |what: String| CacheError::Foreign { path: path.to_path_buf(), what };
    let header = |e: rusqlite::Error| match e {
        rusqlite::Error::SqliteFailure(f, _) if f.code == rusqlite::ErrorCode::NotADatabase => {
            foreign("the file is not an SQLite database".to_string())
        }
        source => CacheError::Open { path: path.to_path_buf(), source },
    };
    let version = user_version(conn).map_err(header)?;
    let app_id: i64 = conn.query_row("PRAGMA application_id", [], |r| r.get(0)).map_err(header)?;
    if app_id != 0 && app_id != APPLICATION_ID {
        return Err(foreign(format!("its SQLite application_id is {app_id:#x}")));
    }
    if app_id == 0 {
        let tables: i64 = conn
            .query_row("SELECT count(*) FROM sqlite_master WHERE type = 'table'", [], |r| r.get(0))
            .map_err(header)?;
        if version != 0 || tables != 0 {
            return Err(foreign(format!(
                "an SQLite database with {tables} table(s) and user_version {version}, but no Cogent mark"
            )));
        }
    }
    if version > SCHEMA_VERSION {
        return Err(CacheError::TooNew {
            path: path.to_path_buf(),
            found: version,
            supported: SCHEMA_VERSION,
        });
    }
    Ok(())
}

fn check_key(sig: &str, fp: &str, by: &str, at: &str) -> Result<(), CacheError> {
    if sig.trim().is_empty() {
        return Err(CacheError::MissingField { field: "signature" });
    }
    if fp.trim().is_empty() {
        return Err(CacheError::MissingField { field: "domain_fp" });
    }
    if by.trim().is_empty() {
        return Err(CacheError::Unapproved { signature: sig.to_string() });
    }
    if at.trim().is_empty() {
        return Err(CacheError::MissingField { field: "approved_at" });
    }
    Ok(())
}

fn to_json<T: Serialize>(v: &T) -> Result<String, CacheError> {
    serde_json::to_string(v).map_err(|e| CacheError::Corrupt {
        signature: String::new(),
        field: "json",
        what: e.to_string(),
    })
}

const PLAN_COLS: &str =
    "signature, domain_fp, plan, cost, source, review_feedback, model, prompt_sha, approved_by, approved_at";
const FLAW_COLS: &str =
    "signature, domain_fp, fixes, rationale, model, prompt_sha, approved_by, approved_at";

type RawPlan =
    (String, String, String, i64, String, String, Option<String>, Option<String>, String, String);
type RawFlaw = (String, String, String, String, Option<String>, Option<String>, String, String);

fn plan_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<RawPlan> {
    Ok((
        r.get(0)?,
        r.get(1)?,
        r.get(2)?,
        r.get(3)?,
        r.get(4)?,
        r.get(5)?,
        r.get(6)?,
        r.get(7)?,
        r.get(8)?,
        r.get(9)?,
    ))
}

fn flaw_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<RawFlaw> {
    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?, r.get(6)?, r.get(7)?))
}

fn decode_plan(raw: RawPlan) -> Result<KnownPlan, CacheError> {
    let (
        signature,
        domain_fp,
        plan,
        cost,
        source,
        feedback,
        model,
        prompt_sha,
        approved_by,
        approved_at,
    ) = raw;
    let corrupt = |field: &'static str, what: String| CacheError::Corrupt {
        signature: signature.clone(),
        field,
        what,
    };
    let plan: Vec<String> =
        serde_json::from_str(&plan).map_err(|e| corrupt("plan", e.to_string()))?;
    let review_feedback: Vec<Feedback> =
        serde_json::from_str(&feedback).map_err(|e| corrupt("review_feedback", e.to_string()))?;
    let source = PlanSource::parse(&source).ok_or_else(|| corrupt("source", source.clone()))?;
    Ok(KnownPlan {
        signature,
        domain_fp,
        plan,
        cost,
        source,
        review_feedback,
        model,
        prompt_sha,
        approved_by,
        approved_at,
    })
}

fn decode_flaw(raw: RawFlaw) -> Result<KnownFlaw, CacheError> {
    let (signature, domain_fp, fixes, rationale, model, prompt_sha, approved_by, approved_at) = raw;
    let fixes: FixSet = serde_json::from_str(&fixes).map_err(|e| CacheError::Corrupt {
        signature: signature.clone(),
        field: "fixes",
        what: e.to_string(),
    })?;
    Ok(KnownFlaw {
        signature,
        domain_fp,
        fixes,
        rationale,
        model,
        prompt_sha,
        approved_by,
        approved_at,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn migrations_are_valid() {
        assert!(Migrations::from_slice(MIGRATION_LIST).validate().is_ok());
        assert_eq!(SCHEMA_VERSION, 1);
    }
}
