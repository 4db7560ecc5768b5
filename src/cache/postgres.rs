//! The PostgreSQL backend: one database shared by a fleet of robots and operators.
//!
//! - Connect timeout, statement and lock timeouts, TCP keepalives and a TCP user timeout, so a
//!   dead server or network turns into an error in seconds, never a hang.
//! - A lost connection is re-made a bounded number of times with exponential backoff
//!   ([`RECONNECTS`]); every statement is idempotent (inserts do nothing on a stored key), so a
//!   statement whose answer was lost is simply run again.
//! - Migrations (`migrations/pg/NNNN_*.sql`, the same in meaning as the SQLite ones) run in one
//!   transaction under an advisory lock and are recorded in `cogent_schema`; a database that is
//!   already current is opened with reads only, so a role without DDL rights can use it.
//! - TLS through rustls (ring provider) when `sslmode` is `prefer` or `require`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use backon::{BlockingRetryable, ExponentialBuilder};
use postgres::types::ToSql;
use postgres::{Client, NoTls, Statement};

use super::location::{PgUrl, SslMode};
use super::rows::{Columns, FlawRow, PlanRow, ProvenanceRow, CONFIRM_COLS, FLAW_COLS, PLAN_COLS};
use super::sqlite::{kind_name, with_kind};
use super::{CacheError, Confirmation, EntryKind, Store, SCHEMA_VERSION};

/// The migrations, in order (version = position + 1).
const MIGRATIONS: &[&str] = &[
    include_str!("migrations/pg/0001_init.sql"),
    include_str!("migrations/pg/0002_provenance.sql"),
];

/// Advisory lock key taken while migrating (`'COGN'`).
const MIGRATION_LOCK: i64 = 0x434F_474E;

/// How long a connection attempt may take.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);
/// Server-side limit on one statement (and on waiting for a row lock).
pub const STATEMENT_TIMEOUT: Duration = Duration::from_secs(5);
/// How many times a lost connection is re-made for one operation.
pub const RECONNECTS: usize = 3;

/// An open PostgreSQL cache.
pub struct PgStore {
    url: PgUrl,
    tls: Option<tokio_postgres_rustls::MakeRustlsConnect>,
    client: Option<Client>,
    statements: HashMap<String, Statement>,
}

fn tls_config(url: &PgUrl) -> Result<Option<tokio_postgres_rustls::MakeRustlsConnect>, CacheError> {
    if url.sslmode == SslMode::Disable {
        return Ok(None);
    }
    let bad = |what: String| CacheError::BadLocation { location: url.redacted().to_string(), what };
    let mut roots = rustls::RootCertStore::empty();
    match &url.sslrootcert {
        Some(path) => {
            use rustls::pki_types::pem::PemObject;
            let certs = rustls::pki_types::CertificateDer::pem_file_iter(path)
                .map_err(|e| bad(format!("sslrootcert {}: {e}", path.display())))?;
            for c in certs {
                let c = c.map_err(|e| bad(format!("sslrootcert {}: {e}", path.display())))?;
                roots.add(c).map_err(|e| bad(format!("sslrootcert {}: {e}", path.display())))?;
            }
        }
        None => {
            for c in rustls_native_certs::load_native_certs().certs {
                let _ = roots.add(c);
            }
        }
    }
    // ring, as everywhere in the tree; rustls 0.23.48 deprecates it only for lacking
    // post-quantum key exchange.
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| bad(format!("TLS setup: {e}")))?
        .with_root_certificates(roots)
        .with_no_client_auth();
    Ok(Some(tokio_postgres_rustls::MakeRustlsConnect::new(config)))
}

/// Is this failure about reaching or being allowed to use the server, rather than the data?
fn classify(location: &str, what: &'static str, e: &postgres::Error) -> CacheError {
    let unavailable =
        |what: String| CacheError::Unavailable { location: location.to_string(), what };
    match e.as_db_error() {
        None => unavailable(if e.is_closed() {
            "the connection to the server was lost".to_string()
        } else {
            // The cause (a refused connection, a certificate the roots do not trust) is in the
            // error's sources; the password is in none of them.
            let mut text = format!("cannot reach the server: {e}");
            let mut source = std::error::Error::source(e);
            while let Some(cause) = source {
                let c = cause.to_string();
                if !text.contains(&c) {
                    text.push_str(&format!(": {c}"));
                }
                source = cause.source();
            }
            text
        }),
        Some(db) => {
            let code = db.code().code();
            if code == "42501" {
                unavailable(format!("permission denied: {}", db.message()))
            } else if code == "57014" {
                unavailable(format!(
                    "{what} took longer than the {} s statement timeout",
                    STATEMENT_TIMEOUT.as_secs()
                ))
            } else if code.starts_with("08")
                || code.starts_with("57P")
                || code.starts_with("53")
                || code == "25006"
                || code == "55P03"
            {
                unavailable(db.message().to_string())
            } else {
                CacheError::Server {
                    location: location.to_string(),
                    what,
                    message: format!("{} ({code})", db.message()),
                }
            }
        }
    }
}

impl PgStore {
    /// Connects, checks the database is a Cogent cache not newer than this build, and migrates.
    pub fn connect(url: &PgUrl) -> Result<PgStore, CacheError> {
        let mut config = url.config.clone();
        config
            .connect_timeout(CONNECT_TIMEOUT)
            .tcp_user_timeout(Duration::from_secs(10))
            .keepalives(true)
            .keepalives_idle(Duration::from_secs(30))
            .application_name("cogent");
        let ms = STATEMENT_TIMEOUT.as_millis();
        let options = format!(
            "{} -c statement_timeout={ms} -c lock_timeout={ms} -c idle_in_transaction_session_timeout={}",
            config.get_options().unwrap_or(""),
            ms * 2
        );
        config.options(options.trim());
        let mut url = url.clone();
        url.config = config;
        let mut store =
            PgStore { tls: tls_config(&url)?, url, client: None, statements: HashMap::new() };
        store.client = Some(store.dial()?);
        store.migrate()?;
        Ok(store)
    }

    fn location(&self) -> String {
        self.url.redacted().to_string()
    }

    fn dial(&self) -> Result<Client, CacheError> {
        let r = match &self.tls {
            None => self.url.config.connect(NoTls),
            Some(tls) => self.url.config.connect(tls.clone()),
        };
        r.map_err(|e| {
            let loc = self.location();
            match e.as_db_error() {
                Some(db) if db.code().code() == "28P01" || db.code().code() == "28000" => {
                    CacheError::Unavailable {
                        location: loc,
                        what: format!("the server refused the login: {}", db.message()),
                    }
                }
                _ => match classify(&loc, "connecting", &e) {
                    CacheError::Unavailable { location, what } => CacheError::Unavailable {
                        location,
                        what: what.replace("cannot reach the server: ", "cannot connect: "),
                    },
                    other => other,
                },
            }
        })
    }

    /// Runs `f` on a live connection, re-making a lost one up to [`RECONNECTS`] times.
    fn run<T>(
        &mut self,
        what: &'static str,
        mut f: impl FnMut(&mut Client, &mut HashMap<String, Statement>) -> Result<T, postgres::Error>,
    ) -> Result<T, CacheError> {
        let location = self.location();
        let attempt = || -> Result<T, (bool, CacheError)> {
            if self.client.as_ref().is_none_or(Client::is_closed) {
                self.statements.clear();
                self.client = None;
                self.client = Some(self.dial().map_err(|e| (e.is_unavailable(), e))?);
            }
            let client = self.client.as_mut().ok_or_else(|| {
                (
                    true,
                    CacheError::Unavailable {
                        location: location.clone(),
                        what: "no connection".into(),
                    },
                )
            })?;
            f(client, &mut self.statements).map_err(|e| {
                let lost = e.as_db_error().is_none()
                    || e.as_db_error().is_some_and(|d| {
                        let c = d.code().code();
                        c.starts_with("08") || c.starts_with("57P")
                    });
                if lost {
                    // Drop the connection so the next attempt dials a fresh one.
                    self.client = None;
                    self.statements.clear();
                }
                (lost, classify(&location, what, &e))
            })
        };
        attempt
            .retry(
                ExponentialBuilder::default()
                    .with_min_delay(Duration::from_millis(100))
                    .with_max_delay(Duration::from_secs(2))
                    .with_max_times(RECONNECTS),
            )
            .when(|(retry, _)| *retry)
            .call()
            .map_err(|(_, e)| e)
    }

    fn migrate(&mut self) -> Result<(), CacheError> {
        let location = self.location();
        let path = PathBuf::from(&location);
        let (has_schema, has_plans): (bool, bool) = self.run("checking the schema", |c, _| {
            let r = c.query_one(
                "SELECT to_regclass('cogent_schema') IS NOT NULL, to_regclass('known_plans') IS NOT NULL",
                &[],
            )?;
            Ok((r.get(0), r.get(1)))
        })?;
        if !has_schema && has_plans {
            return Err(CacheError::Foreign {
                path,
                what: "it has a known_plans table but no cogent_schema table".into(),
            });
        }
        if has_schema {
            let v = self.version()?;
            if v > SCHEMA_VERSION {
                return Err(CacheError::TooNew { path, found: v, supported: SCHEMA_VERSION });
            }
            if v == SCHEMA_VERSION {
                return Ok(());
            }
        }
        let client = self.client.as_mut().ok_or_else(|| CacheError::Unavailable {
            location: location.clone(),
            what: "no connection".into(),
        })?;
        let migrate = |client: &mut Client| -> Result<(), postgres::Error> {
            let mut tx = client.transaction()?;
            tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])?;
            tx.batch_execute(
                "CREATE TABLE IF NOT EXISTS cogent_schema (\
                   version    INTEGER PRIMARY KEY, \
                   name       TEXT NOT NULL, \
                   applied_at TIMESTAMPTZ NOT NULL DEFAULT now())",
            )?;
            let v: i32 =
                tx.query_one("SELECT coalesce(max(version), 0) FROM cogent_schema", &[])?.get(0);
            for (i, sql) in MIGRATIONS.iter().enumerate().skip(usize::try_from(v).unwrap_or(0)) {
                tx.batch_execute(sql)?;
                let version = i32::try_from(i + 1).unwrap_or(i32::MAX);
                let name = sql.lines().next().unwrap_or("").trim_start_matches("-- ").to_string();
                tx.execute(
                    "INSERT INTO cogent_schema (version, name) VALUES ($1, $2)",
                    &[&version, &name],
                )?;
            }
            tx.commit()
        };
        migrate(client).map_err(|e| match classify(&location, "migrating", &e) {
            CacheError::Server { message, .. } => {
                CacheError::Migrate { path: path.clone(), what: message }
            }
            other => other,
        })?;
        let v = self.version()?;
        if v != SCHEMA_VERSION {
            return Err(CacheError::TooNew { path, found: v, supported: SCHEMA_VERSION });
        }
        Ok(())
    }

    fn version(&mut self) -> Result<u32, CacheError> {
        self.run("reading the schema version", |c, _| {
            let v: i32 =
                c.query_one("SELECT coalesce(max(version), 0) FROM cogent_schema", &[])?.get(0);
            Ok(u32::try_from(v).unwrap_or(0))
        })
    }

    /// The confirmations of one signature, or (`None`) all of them.
    fn query_confirmations(
        &mut self,
        signature: Option<&str>,
    ) -> Result<Vec<Confirmation>, CacheError> {
        let raw: Vec<(String, Confirmation)> = self.run("reading confirmations", |c, _| {
            let rows = c.query(
                &format!(
                    "SELECT {CONFIRM_COLS} FROM confirmations \
                     WHERE ($1::text IS NULL OR signature = $1) ORDER BY signature, approved_at"
                ),
                &[&signature],
            )?;
            Ok(rows
                .iter()
                .map(|r| {
                    let robot: String = r.get(5);
                    let provider: String = r.get(8);
                    (
                        r.get::<_, String>(0),
                        Confirmation {
                            kind: EntryKind::Plan,
                            signature: r.get(1),
                            domain_fp: r.get(2),
                            operator: r.get(3),
                            host: r.get(4),
                            robot: Some(robot).filter(|s| !s.is_empty()),
                            approved_by: r.get(6),
                            approved_at: r.get(7),
                            provider: Some(provider).filter(|s| !s.is_empty()),
                            model: r.get(9),
                            same: r.get(10),
                        },
                    )
                })
                .collect())
        })?;
        raw.into_iter().map(|(k, c)| with_kind(k, c)).collect()
    }
}

fn prepared(
    c: &mut Client,
    cache: &mut HashMap<String, Statement>,
    sql: &str,
) -> Result<Statement, postgres::Error> {
    if let Some(s) = cache.get(sql) {
        return Ok(s.clone());
    }
    let s = c.prepare(sql)?;
    cache.insert(sql.to_string(), s.clone());
    Ok(s)
}

impl Columns for postgres::Row {
    type Error = postgres::Error;
    fn text(&self, i: usize) -> Result<String, postgres::Error> {
        self.try_get(i)
    }
    fn maybe_text(&self, i: usize) -> Result<Option<String>, postgres::Error> {
        self.try_get(i)
    }
    fn int(&self, i: usize) -> Result<i64, postgres::Error> {
        self.try_get(i)
    }
}

/// The rows of `table` (its columns `cols`) for a signature, under one domain fingerprint or,
/// without one, all of them ordered by fingerprint; each read by `read`.
fn by_signature<T>(
    c: &mut Client,
    st: &mut HashMap<String, Statement>,
    (table, cols): (&str, &str),
    signature: &str,
    domain_fp: Option<&str>,
    read: fn(&postgres::Row) -> Result<T, postgres::Error>,
) -> Result<Vec<T>, postgres::Error> {
    let rows = match domain_fp {
        Some(fp) => {
            let sql = format!("SELECT {cols} FROM {table} WHERE signature = $1 AND domain_fp = $2");
            let s = prepared(c, st, &sql)?;
            c.query(&s, &[&signature, &fp])?
        }
        None => {
            let sql = format!("SELECT {cols} FROM {table} WHERE signature = $1 ORDER BY domain_fp");
            let s = prepared(c, st, &sql)?;
            c.query(&s, &[&signature])?
        }
    };
    rows.iter().map(read).collect()
}

/// Every row of `table` (its columns `cols`), ordered by signature and fingerprint.
fn all<T>(
    c: &mut Client,
    (table, cols): (&str, &str),
    read: fn(&postgres::Row) -> Result<T, postgres::Error>,
) -> Result<Vec<T>, postgres::Error> {
    let rows =
        c.query(&format!("SELECT {cols} FROM {table} ORDER BY signature, domain_fp"), &[])?;
    rows.iter().map(read).collect()
}

impl Store for PgStore {
    fn describe(&self) -> String {
        self.location()
    }

    fn schema_version(&mut self) -> Result<u32, CacheError> {
        self.version()
    }

    fn plans(
        &mut self,
        signature: &str,
        domain_fp: Option<&str>,
    ) -> Result<Vec<PlanRow>, CacheError> {
        self.run("reading plans", |c, st| {
            by_signature(c, st, ("known_plans", PLAN_COLS), signature, domain_fp, PlanRow::read)
        })
    }

    fn flaws(
        &mut self,
        signature: &str,
        domain_fp: Option<&str>,
    ) -> Result<Vec<FlawRow>, CacheError> {
        self.run("reading flaws", |c, st| {
            by_signature(c, st, ("known_flaws", FLAW_COLS), signature, domain_fp, FlawRow::read)
        })
    }

    fn all_plans(&mut self) -> Result<Vec<PlanRow>, CacheError> {
        self.run("reading plans", |c, _| all(c, ("known_plans", PLAN_COLS), PlanRow::read))
    }

    fn all_flaws(&mut self) -> Result<Vec<FlawRow>, CacheError> {
        self.run("reading flaws", |c, _| all(c, ("known_flaws", FLAW_COLS), FlawRow::read))
    }

    fn insert_plan(&mut self, r: &PlanRow) -> Result<bool, CacheError> {
        self.run("writing a plan", |c, st| {
            let s = prepared(
                c,
                st,
                &format!(
                    "INSERT INTO known_plans ({PLAN_COLS}) VALUES \
                 ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14) \
                 ON CONFLICT (signature, domain_fp) DO NOTHING"
                ),
            )?;
            let head: [&(dyn ToSql + Sync); 6] =
                [&r.signature, &r.domain_fp, &r.plan, &r.cost, &r.source, &r.review_feedback];
            let n = c.execute(&s, &with_provenance(&head, &r.provenance))?;
            Ok(n == 1)
        })
    }

    fn insert_flaw(&mut self, r: &FlawRow) -> Result<bool, CacheError> {
        self.run("writing a flaw", |c, st| {
            let s = prepared(
                c,
                st,
                &format!(
                    "INSERT INTO known_flaws ({FLAW_COLS}) VALUES \
                 ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) \
                 ON CONFLICT (signature, domain_fp) DO NOTHING"
                ),
            )?;
            let head: [&(dyn ToSql + Sync); 4] =
                [&r.signature, &r.domain_fp, &r.fixes, &r.rationale];
            let n = c.execute(&s, &with_provenance(&head, &r.provenance))?;
            Ok(n == 1)
        })
    }

    fn confirm(&mut self, k: &Confirmation) -> Result<bool, CacheError> {
        let robot = k.robot.clone().unwrap_or_default();
        let provider = k.provider.clone().unwrap_or_default();
        self.run("recording a confirmation", |c, st| {
            let s = prepared(
                c,
                st,
                &format!(
                    "INSERT INTO confirmations ({CONFIRM_COLS}) VALUES \
                 ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11) ON CONFLICT DO NOTHING"
                ),
            )?;
            let n = c.execute(
                &s,
                &[
                    &kind_name(k.kind),
                    &k.signature,
                    &k.domain_fp,
                    &k.operator,
                    &k.host,
                    &robot,
                    &k.approved_by,
                    &k.approved_at,
                    &provider,
                    &k.model,
                    &k.same,
                ],
            )?;
            Ok(n > 0)
        })
    }

    fn confirmations(&mut self, signature: &str) -> Result<Vec<Confirmation>, CacheError> {
        self.query_confirmations(Some(signature))
    }

    fn all_confirmations(&mut self) -> Result<Vec<Confirmation>, CacheError> {
        self.query_confirmations(None)
    }

    fn signatures_like(&mut self, q: &str) -> Result<Vec<String>, CacheError> {
        self.run("looking up a signature", |c, _| {
            let rows = c.query(
                "SELECT signature FROM known_plans WHERE signature = $1 OR (length($1) >= 4 AND starts_with(signature, $1)) \
                 UNION SELECT signature FROM known_flaws WHERE signature = $1 OR (length($1) >= 4 AND starts_with(signature, $1))",
                &[&q],
            )?;
            Ok(rows.iter().map(|r| r.get(0)).collect())
        })
    }

    fn delete(&mut self, signature: &str) -> Result<usize, CacheError> {
        self.run("deleting", |c, _| {
            let mut tx = c.transaction()?;
            let a = tx.execute("DELETE FROM known_plans WHERE signature = $1", &[&signature])?;
            let b = tx.execute("DELETE FROM known_flaws WHERE signature = $1", &[&signature])?;
            tx.execute("DELETE FROM confirmations WHERE signature = $1", &[&signature])?;
            tx.commit()?;
            Ok(usize::try_from(a + b).unwrap_or(usize::MAX))
        })
    }
}

/// A row's own parameters followed by its eight provenance columns, in `PLAN_COLS` /
/// `FLAW_COLS` order.
fn with_provenance<'a>(
    head: &[&'a (dyn ToSql + Sync)],
    p: &'a ProvenanceRow,
) -> Vec<&'a (dyn ToSql + Sync)> {
    let tail: [&'a (dyn ToSql + Sync); 8] = [
        &p.model,
        &p.prompt_sha,
        &p.approved_by,
        &p.approved_at,
        &p.operator,
        &p.host,
        &p.robot,
        &p.provider,
    ];
    head.iter().copied().chain(tail).collect()
}
