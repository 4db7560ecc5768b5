//! The SQLite backend: one file (or memory), the embedded default.
//!
//! WAL journal, `synchronous = FULL` and a busy timeout: several processes share one file, and
//! an acknowledged write survives the process being killed. A file from a newer Cogent, or a
//! database that is not a Cogent cache, is refused before anything is written to it.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rusqlite::{params, Connection, OpenFlags};
use rusqlite_migration::{Migrations, M};

use super::rows::{Columns, FlawRow, PlanRow, ProvenanceRow, CONFIRM_COLS, FLAW_COLS, PLAN_COLS};
use super::{CacheError, Confirmation, EntryKind, Store, SCHEMA_VERSION};

/// The migrations, in order; the schema version is their count.
const MIGRATION_LIST: &[M<'static>] = &[
    M::up(include_str!("migrations/0001_init.sql")),
    M::up(include_str!("migrations/0002_provenance.sql")),
];

/// Whether this user cannot create files in the folder of `path`.
fn folder_read_only(path: &Path) -> bool {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    matches!(
        tempfile::tempfile_in(dir),
        Err(e) if matches!(
            e.kind(),
            std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem
        )
    )
}

/// SQLite `application_id` of a Cogent cache (`'COGN'`).
pub const APPLICATION_ID: i64 = 0x434F_474E;

/// How long a writer waits for another process's lock before giving up.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// An open SQLite cache.
#[derive(Debug)]
pub struct SqliteStore {
    conn: Connection,
    path: Option<PathBuf>,
}

fn sql(what: &'static str) -> impl FnOnce(rusqlite::Error) -> CacheError {
    move |source| CacheError::Sql { what, source }
}

impl SqliteStore {
    /// Opens (creating if needed) the cache file at `path`, checks it is ours and not newer,
    /// switches it to WAL and applies pending migrations.
    pub fn open(path: &Path) -> Result<SqliteStore, CacheError> {
        let path = path.to_path_buf();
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
        let opened = Connection::open_with_flags(&path, flags)
            .map_err(|source| CacheError::Open { path: path.clone(), source })
            .and_then(|conn| Self::init(conn, Some(path.clone())));
        match opened {
            Err(CacheError::Open { .. } | CacheError::Migrate { .. })
                if folder_read_only(&path) =>
            {
                let dir = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
                Err(CacheError::ReadOnlyFolder { path, dir })
            }
            other => other,
        }
    }

    /// A private in-memory cache.
    pub fn open_in_memory() -> Result<SqliteStore, CacheError> {
        let conn = Connection::open_in_memory()
            .map_err(|source| CacheError::Open { path: PathBuf::from(":memory:"), source })?;
        Self::init(conn, None)
    }

    fn init(mut conn: Connection, path: Option<PathBuf>) -> Result<SqliteStore, CacheError> {
        let p = path.clone().unwrap_or_else(|| PathBuf::from(":memory:"));
        conn.busy_timeout(BUSY_TIMEOUT)
            .map_err(|source| CacheError::Open { path: p.clone(), source })?;
        check_ours(&conn, &p)?;
        let migrations = Migrations::from_slice(MIGRATION_LIST);
        let current = user_version(&conn).unwrap_or(0);
        // A file that is already current is opened without a write, so a read-only file can
        // still be read (its writes then fail one by one and are reported as not cached).
        let read_only = current == SCHEMA_VERSION && conn.is_readonly("main").unwrap_or(false);
        if path.is_some() && !read_only {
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
        if current != SCHEMA_VERSION {
            if let Err(e) = migrations.to_latest(&mut conn) {
                // Another process may have migrated the file at the same moment: fine if it is
                // now at our version.
                let now = user_version(&conn).unwrap_or(0);
                if now != SCHEMA_VERSION {
                    return Err(CacheError::Migrate { path: p, what: e.to_string() });
                }
            }
        }
        Ok(SqliteStore { conn, path })
    }

    /// The confirmations of one signature, or (`None`) all of them.
    fn query_confirmations(
        &mut self,
        signature: Option<&str>,
    ) -> Result<Vec<Confirmation>, CacheError> {
        let mut stmt = self
            .conn
            .prepare_cached(&format!(
                "SELECT {CONFIRM_COLS} FROM confirmations WHERE (?1 IS NULL OR signature = ?1) \
                 ORDER BY signature, approved_at"
            ))
            .map_err(sql("reading confirmations"))?;
        let raw: Vec<(String, Confirmation)> = stmt
            .query_map(params![signature], |r| {
                let robot: String = r.get(5)?;
                let provider: String = r.get(8)?;
                Ok((
                    r.get::<_, String>(0)?,
                    Confirmation {
                        kind: EntryKind::Plan,
                        signature: r.get(1)?,
                        domain_fp: r.get(2)?,
                        operator: r.get(3)?,
                        host: r.get(4)?,
                        robot: Some(robot).filter(|s| !s.is_empty()),
                        approved_by: r.get(6)?,
                        approved_at: r.get(7)?,
                        provider: Some(provider).filter(|s| !s.is_empty()),
                        model: r.get(9)?,
                        same: r.get(10)?,
                    },
                ))
            })
            .map_err(sql("reading confirmations"))?
            .collect::<Result<_, _>>()
            .map_err(sql("reading confirmations"))?;
        raw.into_iter().map(|(k, c)| with_kind(k, c)).collect()
    }

    fn describe_path(&self) -> String {
        self.path.as_ref().map_or_else(|| ":memory:".to_string(), |p| p.display().to_string())
    }

    /// Write failures that mean "cannot write here now" become [`CacheError::Unavailable`].
    fn write_err(&self, what: &'static str) -> impl FnOnce(rusqlite::Error) -> CacheError + '_ {
        move |source| {
            let code = match &source {
                rusqlite::Error::SqliteFailure(f, _) => Some(f.code),
                _ => None,
            };
            use rusqlite::ErrorCode as C;
            let unavailable = match code {
                Some(C::ReadOnly) | Some(C::PermissionDenied) | Some(C::CannotOpen) => {
                    Some(if self.permission_denied() {
                        "permission denied: the cache file is read-only for this user".to_string()
                    } else {
                        format!("the cache is read-only ({source})")
                    })
                }
                Some(C::DatabaseBusy) | Some(C::DatabaseLocked) => Some(format!(
                    "the cache is locked by another process past the {} s busy timeout",
                    BUSY_TIMEOUT.as_secs()
                )),
                Some(C::DiskFull) | Some(C::SystemIoFailure) => Some(source.to_string()),
                _ => None,
            };
            match unavailable {
                Some(what) => CacheError::Unavailable { location: self.describe_path(), what },
                None => CacheError::Sql { what, source },
            }
        }
    }

    fn permission_denied(&self) -> bool {
        let Some(path) = &self.path else { return false };
        let writable = |p: &Path| {
            std::fs::OpenOptions::new().append(true).open(p).map(|_| ()).err().map(|e| e.kind())
        };
        let dir_denied = path.parent().is_some_and(|d| {
            let probe =
                tempfile::tempfile_in(if d.as_os_str().is_empty() { Path::new(".") } else { d });
            matches!(probe, Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied)
        });
        writable(path) == Some(std::io::ErrorKind::PermissionDenied) || dir_denied
    }

    /// The rows `select` returns, each read by `read`.
    fn query<T>(
        &self,
        what: &'static str,
        select: &str,
        args: &[&dyn rusqlite::ToSql],
        read: impl Fn(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
    ) -> Result<Vec<T>, CacheError> {
        let mut stmt = self.conn.prepare_cached(select).map_err(sql(what))?;
        let rows = stmt
            .query_map(args, |r| read(r))
            .map_err(sql(what))?
            .collect::<Result<_, _>>()
            .map_err(sql(what));
        rows
    }

    fn query_plans(
        &self,
        tail: &str,
        args: &[&dyn rusqlite::ToSql],
    ) -> Result<Vec<PlanRow>, CacheError> {
        let select = format!("SELECT {PLAN_COLS} FROM known_plans {tail}");
        self.query("reading plans", &select, args, |r| PlanRow::read(r))
    }

    fn query_flaws(
        &self,
        tail: &str,
        args: &[&dyn rusqlite::ToSql],
    ) -> Result<Vec<FlawRow>, CacheError> {
        let select = format!("SELECT {FLAW_COLS} FROM known_flaws {tail}");
        self.query("reading flaws", &select, args, |r| FlawRow::read(r))
    }
}

impl Store for SqliteStore {
    fn describe(&self) -> String {
        self.describe_path()
    }

    fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    fn schema_version(&mut self) -> Result<u32, CacheError> {
        user_version(&self.conn).map_err(sql("reading the schema version"))
    }

    fn sqlite_pragma(&mut self, pragma: &'static str) -> Option<Result<String, CacheError>> {
        Some(
            self.conn
                .query_row(&format!("PRAGMA {pragma}"), [], |r| r.get(0))
                .map_err(sql("reading a pragma")),
        )
    }

    fn plans(
        &mut self,
        signature: &str,
        domain_fp: Option<&str>,
    ) -> Result<Vec<PlanRow>, CacheError> {
        match domain_fp {
            Some(fp) => {
                self.query_plans("WHERE signature = ?1 AND domain_fp = ?2", params![signature, fp])
            }
            None => self.query_plans("WHERE signature = ?1 ORDER BY domain_fp", params![signature]),
        }
    }

    fn flaws(
        &mut self,
        signature: &str,
        domain_fp: Option<&str>,
    ) -> Result<Vec<FlawRow>, CacheError> {
        match domain_fp {
            Some(fp) => {
                self.query_flaws("WHERE signature = ?1 AND domain_fp = ?2", params![signature, fp])
            }
            None => self.query_flaws("WHERE signature = ?1 ORDER BY domain_fp", params![signature]),
        }
    }

    fn all_plans(&mut self) -> Result<Vec<PlanRow>, CacheError> {
        self.query_plans("ORDER BY signature, domain_fp", params![])
    }

    fn all_flaws(&mut self) -> Result<Vec<FlawRow>, CacheError> {
        self.query_flaws("ORDER BY signature, domain_fp", params![])
    }

    fn insert_plan(&mut self, r: &PlanRow) -> Result<bool, CacheError> {
        let n = self
            .conn
            .prepare_cached(&format!(
                "INSERT INTO known_plans ({PLAN_COLS}) VALUES \
                 (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14) \
                 ON CONFLICT (signature, domain_fp) DO NOTHING"
            ))
            .map_err(self.write_err("writing a plan"))?
            .execute(with_provenance(
                &[&r.signature, &r.domain_fp, &r.plan, &r.cost, &r.source, &r.review_feedback],
                &r.provenance,
            ))
            .map_err(self.write_err("writing a plan"))?;
        Ok(n == 1)
    }

    fn insert_flaw(&mut self, r: &FlawRow) -> Result<bool, CacheError> {
        let n = self
            .conn
            .prepare_cached(&format!(
                "INSERT INTO known_flaws ({FLAW_COLS}) VALUES \
                 (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12) \
                 ON CONFLICT (signature, domain_fp) DO NOTHING"
            ))
            .map_err(self.write_err("writing a flaw"))?
            .execute(with_provenance(
                &[&r.signature, &r.domain_fp, &r.fixes, &r.rationale],
                &r.provenance,
            ))
            .map_err(self.write_err("writing a flaw"))?;
        Ok(n == 1)
    }

    fn confirm(&mut self, c: &Confirmation) -> Result<bool, CacheError> {
        let n = self
            .conn
            .prepare_cached(&format!(
                "INSERT INTO confirmations ({CONFIRM_COLS}) VALUES \
                 (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11) ON CONFLICT DO NOTHING"
            ))
            .map_err(self.write_err("recording a confirmation"))?
            .execute(params![
                kind_name(c.kind),
                c.signature,
                c.domain_fp,
                c.operator,
                c.host,
                c.robot.clone().unwrap_or_default(),
                c.approved_by,
                c.approved_at,
                c.provider.clone().unwrap_or_default(),
                c.model,
                c.same
            ])
            .map_err(self.write_err("recording a confirmation"))?;
        Ok(n > 0)
    }

    fn confirmations(&mut self, signature: &str) -> Result<Vec<Confirmation>, CacheError> {
        self.query_confirmations(Some(signature))
    }

    fn all_confirmations(&mut self) -> Result<Vec<Confirmation>, CacheError> {
        self.query_confirmations(None)
    }

    fn signatures_like(&mut self, q: &str) -> Result<Vec<String>, CacheError> {
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT signature FROM known_plans WHERE signature = ?1 OR (length(?1) >= 4 AND substr(signature, 1, length(?1)) = ?1) \
                 UNION SELECT signature FROM known_flaws WHERE signature = ?1 OR (length(?1) >= 4 AND substr(signature, 1, length(?1)) = ?1)",
            )
            .map_err(sql("looking up a signature"))?;
        let sigs = stmt
            .query_map(params![q], |r| r.get(0))
            .map_err(sql("looking up a signature"))?
            .collect::<Result<_, _>>()
            .map_err(sql("looking up a signature"));
        sigs
    }

    fn delete(&mut self, signature: &str) -> Result<usize, CacheError> {
        let tx = self.conn.transaction().map_err(sql("deleting"))?;
        let a = tx
            .execute("DELETE FROM known_plans WHERE signature = ?1", params![signature])
            .map_err(sql("deleting plans"))?;
        let b = tx
            .execute("DELETE FROM known_flaws WHERE signature = ?1", params![signature])
            .map_err(sql("deleting flaws"))?;
        tx.execute("DELETE FROM confirmations WHERE signature = ?1", params![signature])
            .map_err(sql("deleting confirmations"))?;
        tx.commit().map_err(sql("deleting"))?;
        Ok(a + b)
    }
}

/// The stored name of an entry kind.
pub(crate) fn kind_name(k: EntryKind) -> &'static str {
    match k {
        EntryKind::Plan => "plan",
        EntryKind::Flaw => "flaw",
    }
}

/// A confirmation with its stored kind name applied.
pub(crate) fn with_kind(kind: String, mut c: Confirmation) -> Result<Confirmation, CacheError> {
    c.kind = match kind.as_str() {
        "plan" => EntryKind::Plan,
        "flaw" => EntryKind::Flaw,
        _ => {
            return Err(CacheError::Corrupt {
                signature: c.signature,
                field: "confirmations.kind",
                what: kind,
            })
        }
    };
    Ok(c)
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

impl Columns for rusqlite::Row<'_> {
    type Error = rusqlite::Error;
    fn text(&self, i: usize) -> rusqlite::Result<String> {
        self.get(i)
    }
    fn maybe_text(&self, i: usize) -> rusqlite::Result<Option<String>> {
        self.get(i)
    }
    fn int(&self, i: usize) -> rusqlite::Result<i64> {
        self.get(i)
    }
}

/// A row's own parameters followed by its eight provenance columns, in `PLAN_COLS` /
/// `FLAW_COLS` order.
fn with_provenance<'a>(
    head: &[&'a dyn rusqlite::ToSql],
    p: &'a ProvenanceRow,
) -> rusqlite::ParamsFromIter<Vec<&'a dyn rusqlite::ToSql>> {
    let tail: [&'a dyn rusqlite::ToSql; 8] = [
        &p.model,
        &p.prompt_sha,
        &p.approved_by,
        &p.approved_at,
        &p.operator,
        &p.host,
        &p.robot,
        &p.provider,
    ];
    rusqlite::params_from_iter(head.iter().copied().chain(tail).collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn migrations_are_valid() {
        assert!(Migrations::from_slice(MIGRATION_LIST).validate().is_ok());
        assert_eq!(MIGRATION_LIST.len() as u32, SCHEMA_VERSION);
    }
}
