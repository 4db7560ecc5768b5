//! The persistent caches of the seed's Algorithm 1: `known_plans` (problem signature → approved
//! plan) and `known_flaws` (problem signature → approved domain fix set), behind one [`Store`]
//! trait with two backends chosen by the cache location ([`Location`]): a path opens an SQLite
//! file ([`sqlite`], the embedded default), a `postgres://` URL opens a PostgreSQL database
//! shared by a fleet ([`postgres`]). This is the only module that touches a database crate.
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
//! - **The first approval wins.** Writing a key that is already stored never replaces the row:
//!   the later approval is recorded in `confirmations` (with `same` telling whether it approved
//!   the same plan or fixes), so two robots writing the same signature at once end with one row,
//!   the one whose insert committed first, and no error.
//! - Every row carries its provenance: who approved it (`approved_by`, the `operator` name), where
//!   (`host`, `robot`), when (`approved_at`) and which `provider` and `model` proposed it.
//! - Both backends run the same numbered migrations in meaning (`migrations/NNNN_*.sql` and
//!   `migrations/pg/NNNN_*.sql`), and record the version in the database.
//! - A write the store cannot make (connection lost, read-only file, permission denied, a lock
//!   held past the busy timeout) does not stop the hybrid loop: [`Cache`]'s loop-facing methods
//!   turn it into a warning (see [`Cache::take_warnings`]) and report the entry as not cached.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use crate::pddl::patch::FixSet;
use crate::pddl::Plan;

pub mod config;
pub mod location;
pub mod postgres;
pub mod rows;
pub mod sqlite;
pub mod sync;

pub use location::Location;
pub use rows::ReviewNote;
pub use sqlite::{APPLICATION_ID, BUSY_TIMEOUT};
pub use sync::{sync, SyncReport};

/// The schema version this build writes (the number of migrations, the same on both backends).
pub const SCHEMA_VERSION: u32 = 2;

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

    pub(crate) fn parse(s: &str) -> Option<PlanSource> {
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
    /// The plan (stored as its steps in IPC form `(action arg ...)`).
    pub plan: Plan,
    pub cost: i64,
    pub source: PlanSource,
    /// The review feedback the plan answers (empty when reviewed OK).
    pub review_feedback: Vec<ReviewNote>,
    pub model: Option<String>,
    pub prompt_sha: Option<String>,
    /// Who approved it (`operator`, `auto`, a user name). Must not be empty.
    pub approved_by: String,
    /// RFC 3339 UTC time of approval.
    pub approved_at: String,
    /// Who, where and with which provider.
    #[serde(flatten)]
    pub provenance: Provenance,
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
    #[serde(flatten)]
    pub provenance: Provenance,
}

/// Where an approval came from, besides `approved_by` and `approved_at`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Provenance {
    /// The operator's name (default: the OS user). Empty on rows from before provenance.
    #[serde(default)]
    pub operator: String,
    /// The machine that approved it.
    #[serde(default)]
    pub host: String,
    /// The robot id from the config, if one is set.
    #[serde(default)]
    pub robot: Option<String>,
    /// The provider that proposed the plan or fixes (`offline`, `anthropic`, ...).
    #[serde(default)]
    pub provider: Option<String>,
}

impl Provenance {
    /// Provenance naming only the proposing provider; [`Cache`] fills in who and where.
    pub fn proposed_by(provider: &str) -> Provenance {
        Provenance { provider: Some(provider.to_string()), ..Provenance::default() }
    }

    /// This machine and user: `COGENT_OPERATOR`, `COGENT_HOST`, `COGENT_ROBOT`, else the
    /// `[cache]` table of `config.toml`, else the OS user and host name (no robot).
    pub fn local() -> Provenance {
        let file = config::default_file();
        config::CacheConfig::load(file.as_deref()).unwrap_or_default().identity()
    }

    /// Fills the fields `self` lacks from `base`.
    fn or(&self, base: &Provenance) -> Provenance {
        let pick = |a: &String, b: &String| if a.trim().is_empty() { b.clone() } else { a.clone() };
        Provenance {
            operator: pick(&self.operator, &base.operator),
            host: pick(&self.host, &base.host),
            robot: self.robot.clone().or_else(|| base.robot.clone()),
            provider: self.provider.clone().or_else(|| base.provider.clone()),
        }
    }
}

/// A later approval of a key that was already stored (the first approval keeps the row).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confirmation {
    pub kind: EntryKind,
    pub signature: String,
    pub domain_fp: String,
    pub operator: String,
    pub host: String,
    pub robot: Option<String>,
    pub approved_by: String,
    pub approved_at: String,
    pub provider: Option<String>,
    pub model: Option<String>,
    /// Whether it approved the same plan (or fixes) as the stored row.
    pub same: bool,
}

/// What a `put_*` did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Written {
    /// The row is new.
    Inserted,
    /// This very row (same approval) was already stored: nothing changed.
    AlreadyStored,
    /// Another approval of the key was stored first; this one was recorded as a confirmation.
    Confirmed { same: bool },
    /// The store could not write it (see the warnings); nothing is cached.
    NotCached,
}

impl Written {
    /// Is the approved entry in the cache now (this row or the first approval of its key)?
    pub fn stored(self) -> bool {
        !matches!(self, Written::NotCached)
    }
}

/// Which table an entry is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EntryKind {
    Plan,
    Flaw,
}

impl EntryKind {
    /// The table the entry is in, as events and the TUI name it.
    pub fn table(self) -> &'static str {
        match self {
            EntryKind::Plan => "known_plans",
            EntryKind::Flaw => "known_flaws",
        }
    }

    /// The kind whose [`table`](EntryKind::table) is `name`.
    pub fn from_table(name: &str) -> Option<EntryKind> {
        [EntryKind::Plan, EntryKind::Flaw].into_iter().find(|k| k.table() == name)
    }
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
    #[serde(flatten)]
    pub provenance: Provenance,
    #[serde(default)]
    pub model: Option<String>,
}

/// Everything stored for one signature.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Entries {
    pub plans: Vec<KnownPlan>,
    pub flaws: Vec<KnownFlaw>,
    /// Later approvals of the same keys.
    #[serde(default)]
    pub confirmations: Vec<Confirmation>,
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
    /// The store cannot be reached or written right now (server down or gone, connection lost,
    /// read-only file, permission denied, a lock held past the timeout). `location` never
    /// holds a password.
    #[error("cache {location}: {what}")]
    Unavailable { location: String, what: String },
    /// A PostgreSQL statement failed for another reason.
    #[error("cache {location}: {what}: {message}")]
    Server { location: String, what: &'static str, message: String },
    #[error("cache location {location:?}: {what}")]
    BadLocation { location: String, what: String },
    #[error("{what} is an SQLite check; the cache at {location} is PostgreSQL")]
    NotSqlite { what: &'static str, location: String },
    #[error("refusing to cache an unapproved entry for {signature}: approved_by is empty")]
    Unapproved { signature: String },
    #[error("refusing to cache an entry with an empty {field}")]
    MissingField { field: &'static str },
    #[error("cache entry {signature}: stored {field} is unreadable: {what}")]
    Corrupt { signature: String, field: &'static str, what: String },
    #[error("signature prefix {prefix:?} matches {count} signatures; give more characters")]
    Ambiguous { prefix: String, count: usize },
}

impl CacheError {
    /// A failure of the store's reachability or rights, not of the data: the loop carries on
    /// without the cache and says so.
    pub fn is_unavailable(&self) -> bool {
        matches!(self, CacheError::Unavailable { .. })
    }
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

/// One storage backend. Keys are `(signature, domain_fp)`; inserts never replace a row.
pub trait Store: Send {
    /// The location, without any password.
    fn describe(&self) -> String;
    /// The SQLite file, when this is one.
    fn path(&self) -> Option<&Path> {
        None
    }
    /// The schema version recorded in the database.
    fn schema_version(&mut self) -> Result<u32, CacheError>;
    /// An SQLite `PRAGMA` answer (`journal_mode`, `integrity_check`); `None` on PostgreSQL.
    fn sqlite_pragma(&mut self, _pragma: &'static str) -> Option<Result<String, CacheError>> {
        None
    }
    /// Plan rows matching `signature` (and `domain_fp` when given), ordered by domain_fp.
    fn plans(
        &mut self,
        signature: &str,
        domain_fp: Option<&str>,
    ) -> Result<Vec<rows::PlanRow>, CacheError>;
    /// Flaw rows, likewise.
    fn flaws(
        &mut self,
        signature: &str,
        domain_fp: Option<&str>,
    ) -> Result<Vec<rows::FlawRow>, CacheError>;
    /// Every plan row, ordered by signature and domain_fp.
    fn all_plans(&mut self) -> Result<Vec<rows::PlanRow>, CacheError>;
    /// Every flaw row, ordered by signature and domain_fp.
    fn all_flaws(&mut self) -> Result<Vec<rows::FlawRow>, CacheError>;
    /// Inserts the row unless its key is stored; true when inserted.
    fn insert_plan(&mut self, row: &rows::PlanRow) -> Result<bool, CacheError>;
    /// Inserts the row unless its key is stored; true when inserted.
    fn insert_flaw(&mut self, row: &rows::FlawRow) -> Result<bool, CacheError>;
    /// Records a later approval (idempotent on the whole record).
    fn confirm(&mut self, c: &Confirmation) -> Result<(), CacheError>;
    /// The confirmations of a signature.
    fn confirmations(&mut self, signature: &str) -> Result<Vec<Confirmation>, CacheError>;
    /// Signatures equal to `q` or starting with it (when `q` has at least 4 characters).
    fn signatures_like(&mut self, q: &str) -> Result<Vec<String>, CacheError>;
    /// Deletes every row of a signature; how many rows went.
    fn delete(&mut self, signature: &str) -> Result<usize, CacheError>;
}

/// An open cache: one [`Store`], this machine's provenance, and the warnings of writes and
/// reads that could not be made.
pub struct Cache {
    store: Mutex<Box<dyn Store>>,
    path: Option<PathBuf>,
    describe: String,
    identity: Provenance,
    warnings: Mutex<Vec<String>>,
}

impl std::fmt::Debug for Cache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cache").field("location", &self.describe).finish_non_exhaustive()
    }
}

impl Cache {
    /// Opens the cache at `location`: a path (SQLite, created with its folder if needed) or a
    /// `postgres://` URL. Checks it is a Cogent cache not newer than this build and applies
    /// pending migrations.
    pub fn open(location: impl AsRef<OsStr>) -> Result<Cache, CacheError> {
        Cache::open_location(&Location::parse(location.as_ref())?)
    }

    /// Opens a parsed location.
    pub fn open_location(location: &Location) -> Result<Cache, CacheError> {
        let store: Box<dyn Store> = match location {
            Location::Sqlite(path) => Box::new(sqlite::SqliteStore::open(path)?),
            Location::Postgres(url) => Box::new(postgres::PgStore::connect(url)?),
        };
        Ok(Cache::from_store(store))
    }

    /// A private in-memory SQLite cache (tests, `--approve none` runs).
    pub fn open_in_memory() -> Result<Cache, CacheError> {
        Ok(Cache::from_store(Box::new(sqlite::SqliteStore::open_in_memory()?)))
    }

    fn from_store(store: Box<dyn Store>) -> Cache {
        Cache {
            path: store.path().map(Path::to_path_buf),
            describe: store.describe(),
            store: Mutex::new(store),
            identity: Provenance::local(),
            warnings: Mutex::new(Vec::new()),
        }
    }

    /// Sets who and where this cache's writes are approved (fields a row leaves empty).
    pub fn with_identity(mut self, identity: Provenance) -> Cache {
        self.identity = identity;
        self
    }

    /// Who and where this cache's writes are approved.
    pub fn identity(&self) -> &Provenance {
        &self.identity
    }

    fn store(&self) -> std::sync::MutexGuard<'_, Box<dyn Store>> {
        self.store.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The file, or `None` in memory and on PostgreSQL.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// The location, without any password.
    pub fn describe(&self) -> &str {
        &self.describe
    }

    /// The schema version of the open database.
    pub fn schema_version(&self) -> Result<u32, CacheError> {
        self.store().schema_version()
    }

    fn pragma(&self, what: &'static str) -> Result<String, CacheError> {
        self.store()
            .sqlite_pragma(what)
            .unwrap_or_else(|| Err(CacheError::NotSqlite { what, location: self.describe.clone() }))
    }

    /// `PRAGMA journal_mode` (`wal` for a file); an error on PostgreSQL.
    pub fn journal_mode(&self) -> Result<String, CacheError> {
        self.pragma("journal_mode")
    }

    /// `PRAGMA integrity_check`: `ok` when the file is sound; an error on PostgreSQL.
    pub fn integrity_check(&self) -> Result<String, CacheError> {
        self.pragma("integrity_check")
    }

    /// The approved plan for a signature under this domain fingerprint.
    pub fn get_plan(
        &self,
        signature: &str,
        domain_fp: &str,
    ) -> Result<Option<KnownPlan>, CacheError> {
        let rows = self.store().plans(signature, Some(domain_fp))?;
        rows.into_iter().next().map(rows::PlanRow::decode).transpose()
    }

    /// Every plan stored for a signature, under any domain fingerprint.
    pub fn plans_for(&self, signature: &str) -> Result<Vec<KnownPlan>, CacheError> {
        let rows = self.store().plans(signature, None)?;
        rows.into_iter().map(rows::PlanRow::decode).collect()
    }

    /// The approved fix set for a signature under this domain fingerprint.
    pub fn get_flaw(
        &self,
        signature: &str,
        domain_fp: &str,
    ) -> Result<Option<KnownFlaw>, CacheError> {
        let rows = self.store().flaws(signature, Some(domain_fp))?;
        rows.into_iter().next().map(rows::FlawRow::decode).transpose()
    }

    /// Every fix set stored for a signature, under any domain fingerprint.
    pub fn flaws_for(&self, signature: &str) -> Result<Vec<KnownFlaw>, CacheError> {
        let rows = self.store().flaws(signature, None)?;
        rows.into_iter().map(rows::FlawRow::decode).collect()
    }

    /// Stores an approved plan unless its key is stored already, in which case this approval
    /// is recorded as a confirmation of the first. Call only after validation and approval.
    /// Fields of `provenance` left empty are filled from [`Cache::identity`].
    pub fn put_plan(&self, p: &KnownPlan) -> Result<Written, CacheError> {
        check_key(&p.signature, &p.domain_fp, &p.approved_by, &p.approved_at)?;
        if p.plan.is_empty() {
            return Err(CacheError::MissingField { field: "plan" });
        }
        let mut p = p.clone();
        p.provenance = p.provenance.or(&self.identity);
        let row = rows::PlanRow::encode(&p)?;
        let mut store = self.store();
        if store.insert_plan(&row)? {
            return Ok(Written::Inserted);
        }
        let Some(first) = store.plans(&p.signature, Some(&p.domain_fp))?.into_iter().next() else {
            // Deleted between the insert and the read: the key is free again.
            return Ok(if store.insert_plan(&row)? {
                Written::Inserted
            } else {
                Written::NotCached
            });
        };
        if first == row {
            return Ok(Written::AlreadyStored);
        }
        let same = first.plan == row.plan;
        store.confirm(&confirmation(
            EntryKind::Plan,
            &p.signature,
            &p.domain_fp,
            &p.approved_by,
            &p.approved_at,
            &p.provenance,
            &p.model,
            same,
        ))?;
        Ok(Written::Confirmed { same })
    }

    /// Stores an approved fix set unless its key is stored (then: a confirmation).
    pub fn put_flaw(&self, f: &KnownFlaw) -> Result<Written, CacheError> {
        check_key(&f.signature, &f.domain_fp, &f.approved_by, &f.approved_at)?;
        if f.fixes.fixes.is_empty() {
            return Err(CacheError::MissingField { field: "fixes" });
        }
        let mut f = f.clone();
        f.provenance = f.provenance.or(&self.identity);
        let row = rows::FlawRow::encode(&f)?;
        let mut store = self.store();
        if store.insert_flaw(&row)? {
            return Ok(Written::Inserted);
        }
        let Some(first) = store.flaws(&f.signature, Some(&f.domain_fp))?.into_iter().next() else {
            return Ok(if store.insert_flaw(&row)? {
                Written::Inserted
            } else {
                Written::NotCached
            });
        };
        if first == row {
            return Ok(Written::AlreadyStored);
        }
        let same = first.fixes == row.fixes;
        store.confirm(&confirmation(
            EntryKind::Flaw,
            &f.signature,
            &f.domain_fp,
            &f.approved_by,
            &f.approved_at,
            &f.provenance,
            &f.model,
            same,
        ))?;
        Ok(Written::Confirmed { same })
    }

    /// For the hybrid loop: the plans of a signature, or none with a warning when the store
    /// is unavailable (the loop then runs as without a cache).
    pub fn lookup_plans(&self, signature: &str) -> Result<Vec<KnownPlan>, CacheError> {
        self.lenient(self.plans_for(signature), Vec::new(), "was not read")
    }

    /// For the hybrid loop: the fix set of a key, or none with a warning when unavailable.
    pub fn lookup_flaw(
        &self,
        signature: &str,
        domain_fp: &str,
    ) -> Result<Option<KnownFlaw>, CacheError> {
        self.lenient(self.get_flaw(signature, domain_fp), None, "was not read")
    }

    /// For the hybrid loop: [`Cache::put_plan`], with an unavailable store turned into a
    /// warning and [`Written::NotCached`].
    pub fn store_plan(&self, p: &KnownPlan) -> Result<Written, CacheError> {
        self.lenient(self.put_plan(p), Written::NotCached, "the approved plan was not cached")
    }

    /// For the hybrid loop: [`Cache::put_flaw`], leniently.
    pub fn store_flaw(&self, f: &KnownFlaw) -> Result<Written, CacheError> {
        self.lenient(self.put_flaw(f), Written::NotCached, "the approved fixes were not cached")
    }

    fn lenient<T>(
        &self,
        r: Result<T, CacheError>,
        fallback: T,
        what: &str,
    ) -> Result<T, CacheError> {
        match r {
            Err(e) if e.is_unavailable() => {
                let what = if what == "was not read" {
                    "the cache was not read".to_string()
                } else {
                    what.to_string()
                };
                let msg = format!("{what}: {e}");
                let mut w = self.warnings.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                if !w.contains(&msg) {
                    w.push(msg);
                }
                Ok(fallback)
            }
            other => other,
        }
    }

    /// The warnings collected since the last call (each once).
    pub fn take_warnings(&self) -> Vec<String> {
        std::mem::take(
            &mut *self.warnings.lock().unwrap_or_else(std::sync::PoisonError::into_inner),
        )
    }

    /// A summary of every entry, plans first, newest approval first within each.
    pub fn list(&self) -> Result<Vec<EntrySummary>, CacheError> {
        let mut plans = self.all_plans()?;
        plans.sort_by(|a, b| b.approved_at.cmp(&a.approved_at).then(a.signature.cmp(&b.signature)));
        let mut flaws = self.all_flaws()?;
        flaws.sort_by(|a, b| b.approved_at.cmp(&a.approved_at).then(a.signature.cmp(&b.signature)));
        let mut out = Vec::new();
        for p in plans {
            out.push(EntrySummary {
                kind: EntryKind::Plan,
                size: p.plan.len(),
                source: p.source.as_str().to_string(),
                signature: p.signature,
                domain_fp: p.domain_fp,
                approved_by: p.approved_by,
                approved_at: p.approved_at,
                provenance: p.provenance,
                model: p.model,
            });
        }
        for f in flaws {
            out.push(EntrySummary {
                kind: EntryKind::Flaw,
                size: f.fixes.fixes.len(),
                source: "fix".to_string(),
                signature: f.signature,
                domain_fp: f.domain_fp,
                approved_by: f.approved_by,
                approved_at: f.approved_at,
                provenance: f.provenance,
                model: f.model,
            });
        }
        Ok(out)
    }

    /// Every plan, ordered by signature and domain fingerprint.
    pub fn all_plans(&self) -> Result<Vec<KnownPlan>, CacheError> {
        let rows = self.store().all_plans()?;
        rows.into_iter().map(rows::PlanRow::decode).collect()
    }

    /// Every fix set, ordered by signature and domain fingerprint.
    pub fn all_flaws(&self) -> Result<Vec<KnownFlaw>, CacheError> {
        let rows = self.store().all_flaws()?;
        rows.into_iter().map(rows::FlawRow::decode).collect()
    }

    /// Resolves a full signature or a unique prefix of one (at least 4 characters).
    pub fn resolve(&self, sig_or_prefix: &str) -> Result<Option<String>, CacheError> {
        let q = sig_or_prefix.trim();
        if q.is_empty() {
            return Ok(None);
        }
        let mut sigs = self.store().signatures_like(q)?;
        sigs.sort();
        sigs.dedup();
        if sigs.iter().any(|s| s == q) {
            return Ok(Some(q.to_string()));
        }
        match sigs.len() {
            0 => Ok(None),
            1 => Ok(sigs.into_iter().next()),
            count => Err(CacheError::Ambiguous { prefix: q.to_string(), count }),
        }
    }

    /// Everything stored for a signature (or unique prefix), with its confirmations.
    pub fn show(&self, sig_or_prefix: &str) -> Result<Entries, CacheError> {
        let Some(sig) = self.resolve(sig_or_prefix)? else { return Ok(Entries::default()) };
        Ok(Entries {
            plans: self.plans_for(&sig)?,
            flaws: self.flaws_for(&sig)?,
            confirmations: self.store().confirmations(&sig)?,
        })
    }

    /// Deletes every entry of a signature (or unique prefix); returns how many rows went.
    pub fn delete(&self, sig_or_prefix: &str) -> Result<usize, CacheError> {
        let Some(sig) = self.resolve(sig_or_prefix)? else { return Ok(0) };
        self.store().delete(&sig)
    }

    /// Every entry, for `cache export`.
    pub fn export(&self) -> Result<CacheExport, CacheError> {
        Ok(CacheExport {
            schema_version: self.schema_version()?,
            plans: self.all_plans()?,
            flaws: self.all_flaws()?,
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn confirmation(
    kind: EntryKind,
    signature: &str,
    domain_fp: &str,
    approved_by: &str,
    approved_at: &str,
    p: &Provenance,
    model: &Option<String>,
    same: bool,
) -> Confirmation {
    Confirmation {
        kind,
        signature: signature.to_string(),
        domain_fp: domain_fp.to_string(),
        operator: p.operator.clone(),
        host: p.host.clone(),
        robot: p.robot.clone(),
        approved_by: approved_by.to_string(),
        approved_at: approved_at.to_string(),
        provider: p.provider.clone(),
        model: model.clone(),
        same,
    }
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
