//! The caches on both backends. SQLite only: migrations, WAL, refusal of newer and foreign files
//! (left untouched), concurrent writers (threads and processes), durability under SIGKILL, a
//! read-only file. Both SQLite and a real PostgreSQL server (the same bodies, see `each_backend`):
//! round trips, first approval wins, provenance, approval and staleness through the hybrid loop,
//! `cogent cache` and `sync`. PostgreSQL only: 8 processes × 200 solves on one database, the
//! server killed and restarted mid-run, server down at start, the least-rights role.
//!
//! The server is `COGENT_TEST_PG` (`.ci/run` starts one with `scripts/pg-test-cluster`), else a
//! throw-away cluster this binary starts itself when `initdb` is found; without either the
//! PostgreSQL halves are skipped loudly, and under `CI=true` they fail.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cogent::cache::{
    Cache, CacheError, CacheExport, EntryKind, KnownFlaw, KnownPlan, PlanSource, Provenance,
    ReviewNote, Written, APPLICATION_ID, SCHEMA_VERSION,
};
use cogent::pddl::patch::{Fix, FixSet, ParamSpec};
use cogent::pddl::Plan;
use sha2::{Digest, Sha256};

fn sig(n: u32) -> String {
    hex::encode(Sha256::digest(format!("problem-{n}").as_bytes()))
}

fn plan(signature: &str, fp: &str) -> KnownPlan {
    KnownPlan {
        signature: signature.to_string(),
        domain_fp: fp.to_string(),
        plan: Plan::from_lines(&[
            "(move robot table fridge)",
            "(open-fridge robot)",
            "(pick-up-beer robot beer-bottle)",
            "(close-fridge robot)",
        ])
        .expect("a plan"),
        cost: 4,
        source: PlanSource::Compiled,
        review_feedback: vec![ReviewNote {
            issue: "the fridge is left open".into(),
            literal: "(fridge-closed)".into(),
            reason: "food spoils".into(),
            weight: Some(5),
        }],
        model: Some("offline".into()),
        prompt_sha: Some("ab".repeat(32)),
        approved_by: "operator".into(),
        approved_at: cogent::cache::now_rfc3339(),
        provenance: Provenance {
            operator: "alice".into(),
            host: "cell-1".into(),
            robot: Some("panda-1".into()),
            provider: Some("offline".into()),
        },
    }
}

fn flaw(signature: &str, fp: &str) -> KnownFlaw {
    KnownFlaw {
        signature: signature.to_string(),
        domain_fp: fp.to_string(),
        fixes: FixSet::new(vec![Fix::AddAction {
            name: "turn-on-microwave".into(),
            parameters: vec![
                ParamSpec { name: "?r".into(), ty: "robot".into() },
                ParamSpec { name: "?m".into(), ty: "microwave".into() },
            ],
            precondition: "(and (door-closed ?m))".into(),
            effect: "(and (microwave-on ?m))".into(),
        }]),
        rationale: "nothing makes (microwave-on ?m) true".into(),
        model: None,
        prompt_sha: None,
        approved_by: "auto".into(),
        approved_at: "2026-12-13T06:00:00.000Z".into(),
        provenance: Provenance {
            operator: "bob".into(),
            host: "cell-2".into(),
            robot: Some("panda-2".into()),
            provider: Some("anthropic".into()),
        },
    }
}

fn file_sha(p: &Path) -> String {
    hex::encode(Sha256::digest(std::fs::read(p).expect("read file")))
}

#[test]
fn round_trip_and_domain_fingerprint() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("sub/dir/cache.sqlite");
    let c = Cache::open(&path).expect("open creates parent dirs");
    assert_eq!(c.schema_version().expect("version"), SCHEMA_VERSION);
    assert_eq!(c.journal_mode().expect("mode"), "wal");
    assert_eq!(c.integrity_check().expect("check"), "ok");

    let s = sig(1);
    assert_eq!(c.get_plan(&s, "fp1").expect("get"), None);
    let p = plan(&s, "fp1");
    c.put_plan(&p).expect("put");
    assert_eq!(c.get_plan(&s, "fp1").expect("get"), Some(p.clone()));
    // Another domain fingerprint does not match, but the entry is visible as stale.
    assert_eq!(c.get_plan(&s, "fp2").expect("get"), None);
    assert_eq!(c.plans_for(&s).expect("plans_for"), vec![p.clone()]);

    let f = flaw(&s, "fp1");
    c.put_flaw(&f).expect("put flaw");
    assert_eq!(c.get_flaw(&s, "fp1").expect("get flaw"), Some(f.clone()));
    assert_eq!(c.get_flaw(&s, "other").expect("get flaw"), None);

    // The first approval wins: a second one for the same key is a confirmation.
    let mut p2 = p.clone();
    p2.plan.steps_mut().pop();
    p2.cost = 3;
    p2.approved_at = "2099-01-01T00:00:00.000Z".into();
    assert_eq!(c.put_plan(&p2).expect("second"), Written::Confirmed { same: false });
    assert_eq!(c.get_plan(&s, "fp1").expect("get").map(|k| k.plan), Some(p.plan.clone()));
    assert_eq!(c.plans_for(&s).expect("plans").len(), 1);
    let p2 = c.get_plan(&s, "fp1").expect("get").expect("kept");
    drop(c);

    // Durable across reopen.
    let c = Cache::open(&path).expect("reopen");
    assert_eq!(c.get_plan(&s, "fp1").expect("get"), Some(p2));
    assert_eq!(c.get_flaw(&s, "fp1").expect("get"), Some(f));
}

#[test]
fn in_memory_cache_works_and_every_source_round_trips() {
    let c = Cache::open_in_memory().expect("memory");
    for (i, src) in
        [PlanSource::Solver, PlanSource::LlmFixed, PlanSource::Compiled, PlanSource::Repaired]
            .into_iter()
            .enumerate()
    {
        let mut p = plan(&sig(i as u32), "fp");
        p.source = src;
        assert_eq!(c.put_plan(&p).expect("put"), Written::Inserted);
        assert_eq!(c.get_plan(&p.signature, "fp").expect("get").map(|p| p.source), Some(src));
    }
    assert_eq!(c.list().expect("list").len(), 4);
    assert!(c.path().is_none());
}

#[test]
fn unapproved_or_empty_entries_are_refused_and_nothing_is_written() {
    let c = Cache::open_in_memory().expect("memory");
    for by in ["", "   "] {
        let mut p = plan(&sig(1), "fp");
        p.approved_by = by.into();
        assert!(matches!(c.put_plan(&p), Err(CacheError::Unapproved { .. })));
        let mut f = flaw(&sig(1), "fp");
        f.approved_by = by.into();
        assert!(matches!(c.put_flaw(&f), Err(CacheError::Unapproved { .. })));
    }
    let mut p = plan(&sig(1), "fp");
    p.plan.steps_mut().clear();
    assert!(matches!(c.put_plan(&p), Err(CacheError::MissingField { field: "plan" })));
    let mut p = plan("", "fp");
    p.signature = " ".into();
    assert!(matches!(c.put_plan(&p), Err(CacheError::MissingField { field: "signature" })));
    let mut f = flaw(&sig(1), "fp");
    f.fixes.fixes.clear();
    assert!(matches!(c.put_flaw(&f), Err(CacheError::MissingField { field: "fixes" })));
    assert!(c.list().expect("list").is_empty());
}

#[test]
fn newer_schema_is_refused_and_left_untouched() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cache.sqlite");
    Cache::open(&path).expect("create").put_plan(&plan(&sig(1), "fp")).expect("put");
    {
        let conn = rusqlite::Connection::open(&path).expect("raw open");
        conn.pragma_update(None, "user_version", 99).expect("bump version");
    }
    let before = file_sha(&path);
    let err = Cache::open(&path).expect_err("newer schema must be refused");
    assert!(
        matches!(err, CacheError::TooNew { found: 99, supported, .. } if supported == SCHEMA_VERSION),
        "{err}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("newer") && msg.contains("untouched") && msg.contains("cache.sqlite"),
        "{msg}"
    );
    assert_eq!(file_sha(&path), before, "the file was modified");
}

#[test]
fn foreign_files_are_refused_and_left_untouched() {
    let dir = tempfile::tempdir().expect("tempdir");

    let other_app = dir.path().join("other.sqlite");
    {
        let conn = rusqlite::Connection::open(&other_app).expect("open");
        conn.execute_batch("CREATE TABLE t(x); INSERT INTO t VALUES (1);").expect("create");
        conn.pragma_update(None, "application_id", 42).expect("app id");
    }
    let with_tables = dir.path().join("tables.sqlite");
    {
        let conn = rusqlite::Connection::open(&with_tables).expect("open");
        conn.execute_batch("CREATE TABLE known_plans(a); INSERT INTO known_plans VALUES (1);")
            .expect("create");
    }
    let not_sqlite = dir.path().join("notes.txt");
    std::fs::write(&not_sqlite, "these are my notes, not a database\n".repeat(200)).expect("write");

    for (path, want) in [
        (&other_app, "application_id"),
        (&with_tables, "no Cogent mark"),
        (&not_sqlite, "not an SQLite database"),
    ] {
        let before = file_sha(path);
        let err = Cache::open(path).expect_err("foreign file must be refused");
        assert!(matches!(err, CacheError::Foreign { .. }), "{}: {err}", path.display());
        let msg = err.to_string();
        assert!(msg.contains(want) && msg.contains("untouched"), "{msg}");
        assert_eq!(file_sha(path), before, "{} was modified", path.display());
    }
}

#[test]
fn an_empty_file_from_before_any_migration_is_migrated() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("empty.sqlite");
    std::fs::write(&path, b"").expect("touch");
    let c = Cache::open(&path).expect("an empty file is version 0");
    assert_eq!(c.schema_version().expect("v"), SCHEMA_VERSION);
    drop(c);
    let conn = rusqlite::Connection::open(&path).expect("raw");
    let app: i64 = conn.query_row("PRAGMA application_id", [], |r| r.get(0)).expect("app id");
    assert_eq!(app, APPLICATION_ID);
    let tables: Vec<String> = conn
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
        .expect("prepare")
        .query_map([], |r| r.get(0))
        .expect("query")
        .collect::<Result<_, _>>()
        .expect("rows");
    assert_eq!(tables, vec!["confirmations", "known_flaws", "known_plans"]);
}

#[test]
fn list_show_delete_and_export() {
    let c = Cache::open_in_memory().expect("memory");
    let (a, b) = (sig(1), sig(2));
    c.put_plan(&plan(&a, "fp")).expect("put");
    c.put_flaw(&flaw(&a, "fp")).expect("put");
    c.put_plan(&plan(&b, "fp")).expect("put");

    let list = c.list().expect("list");
    assert_eq!(list.len(), 3);
    assert_eq!(list.iter().filter(|e| e.kind == EntryKind::Flaw).count(), 1);
    assert!(list
        .iter()
        .any(|e| e.kind == EntryKind::Plan && e.size == 4 && e.source == "compiled"));

    let shown = c.show(&a[..8]).expect("show by prefix");
    assert_eq!((shown.plans.len(), shown.flaws.len()), (1, 1));
    assert!(c.show("ffffffffffff").expect("show").is_empty());
    assert!(c.show("").expect("show").is_empty());

    let export = c.export().expect("export");
    assert_eq!(export.schema_version, SCHEMA_VERSION);
    let text = serde_json::to_string(&export).expect("json");
    let back: CacheExport = serde_json::from_str(&text).expect("parse export");
    assert_eq!(back, export);

    assert_eq!(c.delete(&a).expect("delete"), 2);
    assert_eq!(c.delete(&a).expect("delete again"), 0);
    assert_eq!(c.list().expect("list").len(), 1);
}

#[test]
fn ambiguous_prefixes_are_refused() {
    let c = Cache::open_in_memory().expect("memory");
    // Find two signatures sharing their first 4 hex digits.
    let mut seen = std::collections::HashMap::new();
    let mut pair = None;
    for n in 0..100_000u32 {
        let s = sig(n);
        if let Some(prev) = seen.insert(s[..4].to_string(), s.clone()) {
            pair = Some((prev, s));
            break;
        }
    }
    let (x, y) = pair.expect("a 4-digit collision exists among 100000 hashes");
    c.put_plan(&plan(&x, "fp")).expect("put");
    c.put_plan(&plan(&y, "fp")).expect("put");
    assert!(matches!(c.show(&x[..4]), Err(CacheError::Ambiguous { count: 2, .. })));
    assert!(matches!(c.delete(&x[..4]), Err(CacheError::Ambiguous { .. })));
    assert_eq!(c.list().expect("list").len(), 2, "an ambiguous delete deletes nothing");
    // Prefixes shorter than 4 never match.
    assert!(c.show(&x[..3]).expect("show").is_empty());
}

#[test]
fn two_connections_write_and_read_concurrently() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cache.sqlite");
    Cache::open(&path).expect("create");
    let n = 150u32;
    let workers: Vec<_> = (0..2u32)
        .map(|w| {
            let path = path.clone();
            std::thread::spawn(move || -> Result<(), String> {
                let c = Cache::open(&path).map_err(|e| e.to_string())?;
                for i in 0..n {
                    let s = sig(w * 10_000 + i);
                    c.put_plan(&plan(&s, "fp")).map_err(|e| format!("put: {e}"))?;
                    c.get_plan(&sig((1 - w) * 10_000 + i), "fp")
                        .map_err(|e| format!("get: {e}"))?;
                    c.list().map_err(|e| format!("list: {e}"))?;
                }
                Ok(())
            })
        })
        .collect();
    for w in workers {
        w.join().expect("thread").expect("no 'database is locked' reaches the caller");
    }
    let c = Cache::open(&path).expect("open");
    assert_eq!(c.list().expect("list").len(), 2 * n as usize);
    assert_eq!(c.integrity_check().expect("check"), "ok");
}

// ---------------------------------------------------------------------------------------------
// Child processes: this test binary re-invoked, running the ignored helper below.

const CHILD_ENV: &str = "COGENT_TEST_CACHE_CHILD";

/// Helper run as a child process: `COGENT_TEST_CACHE_CHILD=PATH|PREFIX|COUNT` writes COUNT plans
/// (0 = forever), printing `acked SIG` after each write returns.
#[test]
#[ignore = "helper: run as a child process by the process tests"]
fn child_writer() {
    let Ok(spec) = std::env::var(CHILD_ENV) else { return };
    let mut parts = spec.split('|');
    let (Some(path), Some(prefix), Some(count)) = (parts.next(), parts.next(), parts.next()) else {
        panic!("bad {CHILD_ENV}: {spec}")
    };
    let count: u32 = count.parse().expect("count");
    let prefix: u32 = prefix.parse().expect("prefix");
    let c = Cache::open(path).expect("child open");
    let mut i = 0u32;
    while count == 0 || i < count {
        let s = sig(prefix * 1_000_000 + i);
        c.put_plan(&plan(&s, "fp")).expect("child put");
        c.get_plan(&s, "fp").expect("child get");
        println!("acked {s}");
        i += 1;
    }
}

fn spawn_child(path: &Path, prefix: u32, count: u32) -> std::process::Child {
    Command::new(std::env::current_exe().expect("test binary"))
        .args(["--exact", "child_writer", "--ignored", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, format!("{}|{prefix}|{count}", path.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn child")
}

/// The signature of an `acked SIG` line (libtest may print its own text before it).
fn acked(line: &str) -> Option<String> {
    let at = line.find("acked ")?;
    line.get(at + 6..).map(|s| s.trim().to_string()).filter(|s| s.len() == 64)
}

#[test]
fn two_processes_share_one_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cache.sqlite");
    let n = 100;
    let children: Vec<_> = (1..=2).map(|w| spawn_child(&path, w, n)).collect();
    let mut total = 0;
    for child in children {
        let out = child.wait_with_output().expect("wait");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "child failed: {stderr}");
        assert!(!stderr.contains("locked"), "{stderr}");
        total += String::from_utf8_lossy(&out.stdout).lines().filter_map(acked).count();
    }
    assert_eq!(total, 2 * n as usize);
    let c = Cache::open(&path).expect("open");
    assert_eq!(c.list().expect("list").len(), 2 * n as usize);
}

#[test]
fn sigkill_loses_no_acknowledged_write() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path: PathBuf = dir.path().join("cache.sqlite");
    Cache::open(&path).expect("create");
    let mut child = spawn_child(&path, 7, 0);
    let stdout = child.stdout.take().expect("stdout");
    let mut reader = BufReader::new(stdout);
    let mut acks = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut line = String::new();
    while acks.len() < 80 && Instant::now() < deadline {
        line.clear();
        if reader.read_line(&mut line).expect("read") == 0 {
            break;
        }
        if let Some(s) = acked(&line) {
            acks.push(s);
        }
    }
    child.kill().expect("SIGKILL the child"); // Child::kill is SIGKILL on Unix
    let _ = child.wait();
    // Lines printed before the kill are acknowledged too.
    let mut rest = String::new();
    let _ = std::io::Read::read_to_string(&mut reader, &mut rest);
    acks.extend(rest.lines().filter_map(acked));
    assert!(acks.len() >= 80, "the child acknowledged only {} writes", acks.len());

    let c = Cache::open(&path).expect("reopen after SIGKILL");
    assert_eq!(c.integrity_check().expect("check"), "ok");
    let missing: Vec<&String> =
        acks.iter().filter(|s| c.get_plan(s, "fp").ok().flatten().is_none()).collect();
    assert!(
        missing.is_empty(),
        "{} acknowledged writes lost, e.g. {:?}",
        missing.len(),
        missing.first()
    );
}

// ---------------------------------------------------------------------------------------------
// The command line.

fn cogent(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cogent")).args(args).output().expect("run cogent");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cogent_cache_command() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cache.sqlite");
    let p = path.to_str().expect("utf-8 path");
    let s = sig(5);
    {
        let c = Cache::open(&path).expect("open");
        c.put_plan(&plan(&s, "fp")).expect("put");
        c.put_flaw(&flaw(&s, "fp")).expect("put");
    }
    let (code, out, _) = cogent(&["cache", "list", "--cache", p]);
    assert_eq!(code, 0);
    assert!(out.contains(&s) && out.contains("plan") && out.contains("flaw"), "{out}");

    let (code, out, _) = cogent(&["cache", "list", "--json", "--cache", p]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("list --json is JSON");
    assert_eq!(v.as_array().map(Vec::len), Some(2));

    let (code, out, _) = cogent(&["cache", "list", "--by", "operator", "--cache", p]);
    assert_eq!(code, 0);
    assert!(out.contains("operator "), "{out}");
    let (code, out, _) =
        cogent(&["cache", "list", "--json", "--by", "operator=nobody-x", "--cache", p]);
    assert_eq!((code, out.trim()), (0, "[]"));
    let (code, _, err) = cogent(&["cache", "list", "--by", "colour=red", "--cache", p]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown key"), "{err}");

    let (code, out, _) = cogent(&["cache", "show", &s[..10], "--cache", p]);
    assert_eq!(code, 0);
    assert!(out.contains("(close-fridge robot)") && out.contains("turn-on-microwave"), "{out}");

    let (code, out, _) = cogent(&["cache", "export", "--json", "--cache", p]);
    assert_eq!(code, 0);
    let e: CacheExport = serde_json::from_str(&out).expect("export --json parses");
    assert_eq!((e.plans.len(), e.flaws.len()), (1, 1));

    let (code, _, err) = cogent(&["cache", "show", "0000000000", "--cache", p]);
    assert_eq!(code, 1, "{err}");
    let (code, out, _) = cogent(&["cache", "delete", &s, "--cache", p]);
    assert_eq!((code, out.trim()), (0, "deleted 2 entries"));
    let (code, out, _) = cogent(&["cache", "list", "--cache", p]);
    assert_eq!(code, 0);
    assert!(out.contains("empty cache"), "{out}");

    let absent = dir.path().join("absent.sqlite");
    let (code, out, _) =
        cogent(&["cache", "list", "--json", "--cache", absent.to_str().expect("utf-8")]);
    assert_eq!((code, out.trim()), (0, "[]"));
    assert!(!absent.exists(), "browsing must not create a cache");

    let foreign = dir.path().join("notes.txt");
    std::fs::write(&foreign, "not a database at all, just words ".repeat(100)).expect("write");
    let (code, _, err) = cogent(&["cache", "list", "--cache", foreign.to_str().expect("utf-8")]);
    assert_eq!(code, 2);
    assert!(err.contains("not a Cogent cache"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// Latency.

#[test]
fn cache_hits_are_fast() {
    let dir = tempfile::tempdir().expect("tempdir");
    let c = Cache::open(dir.path().join("cache.sqlite")).expect("open");
    let n = 500u32;
    for i in 0..n {
        c.put_plan(&plan(&sig(i), "fp")).expect("put");
    }
    let lookups = 2000u32;
    let started = Instant::now();
    for i in 0..lookups {
        let hit = c.get_plan(&sig(i % n), "fp").expect("get");
        assert!(hit.is_some());
    }
    let per = started.elapsed() / lookups;
    println!(
        "cache hit: {per:?} per lookup over {lookups} lookups ({n} entries, file-backed, WAL)"
    );
    // Timings belong to `cogent bench cache`; this bound only catches a pathological slowdown.
    assert!(per < Duration::from_millis(20), "cache hit took {per:?}");
}

// ---------------------------------------------------------------------------------------------
// Both backends: the same bodies against SQLite and a real PostgreSQL server.

/// The PostgreSQL server for this test binary: `COGENT_TEST_PG`, else a throw-away cluster
/// started here (stopped when the binary exits), else `None` after a loud skip message. Under
/// `CI=true` a missing server is a failure.
fn pg_admin() -> Option<String> {
    static URL: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    URL.get_or_init(|| {
        if let Some(u) = std::env::var("COGENT_TEST_PG").ok().filter(|u| !u.is_empty()) {
            return Some(u);
        }
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/pg-test-cluster");
        let dir = std::env::temp_dir().join(format!("cogent-pg-cache-test-{}", std::process::id()));
        let out = Command::new(&script).arg("start").env("COGENT_PG_DIR", &dir).output();
        match out {
            Ok(o) if o.status.success() => {
                CLUSTER_DIR.set(dir).ok();
                extern "C" fn stop() {
                    if let Some(dir) = CLUSTER_DIR.get() {
                        let script =
                            Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/pg-test-cluster");
                        let _ = Command::new(script).arg("stop").env("COGENT_PG_DIR", dir).output();
                    }
                }
                // SAFETY: registers a plain function run at process exit.
                unsafe { libc::atexit(stop) };
                String::from_utf8_lossy(&o.stdout)
                    .lines()
                    .find_map(|l| l.strip_prefix("COGENT_TEST_PG=").map(str::to_string))
            }
            other => {
                let why = match other {
                    Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
                    Err(e) => e.to_string(),
                };
                let msg = format!(
                    "no PostgreSQL server for the cache tests (COGENT_TEST_PG unset, and \
                     scripts/pg-test-cluster start failed: {})",
                    why.trim()
                );
                assert!(std::env::var("CI").as_deref() != Ok("true"), "{msg}");
                eprintln!("SKIPPED (PostgreSQL half): {msg}");
                None
            }
        }
    })
    .clone()
}

static CLUSTER_DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();

fn pg_client(url: &str) -> postgres::Client {
    postgres::Client::connect(url, postgres::NoTls).expect("connect to the test server")
}

/// A fresh database on the test server; returns its URL.
fn fresh_pg_db(admin: &str) -> String {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let name = format!(
        "t_{}_{}_{}",
        std::process::id(),
        N.fetch_add(1, std::sync::atomic::Ordering::SeqCst),
        chrono::Utc::now().timestamp_micros() % 1_000_000
    );
    pg_client(admin).batch_execute(&format!("CREATE DATABASE {name}")).expect("create database");
    let mut url = url::Url::parse(admin).expect("admin url");
    url.set_path(&format!("/{name}"));
    url.to_string()
}

/// One backend under test.
enum Backend {
    Sqlite { _dir: tempfile::TempDir, path: PathBuf },
    Pg { url: String },
}

impl Backend {
    fn name(&self) -> &'static str {
        match self {
            Backend::Sqlite { .. } => "sqlite",
            Backend::Pg { .. } => "postgres",
        }
    }
    fn location(&self) -> String {
        match self {
            Backend::Sqlite { path, .. } => path.display().to_string(),
            Backend::Pg { url } => url.clone(),
        }
    }
    fn open(&self) -> Cache {
        Cache::open(self.location()).unwrap_or_else(|e| panic!("{}: open: {e}", self.name()))
    }
    /// Runs raw SQL on the backend (to age or tamper with rows behind the cache's back).
    fn exec(&self, sql: &str) {
        match self {
            Backend::Sqlite { path, .. } => rusqlite::Connection::open(path)
                .expect("raw open")
                .execute_batch(sql)
                .expect("raw sql"),
            Backend::Pg { url } => pg_client(url).batch_execute(sql).expect("raw sql"),
        }
    }
}

fn sqlite_backend() -> Backend {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cache.sqlite");
    Backend::Sqlite { _dir: dir, path }
}

/// Runs `body` on a fresh SQLite file and a fresh PostgreSQL database.
fn each_backend(body: impl Fn(&Backend)) {
    body(&sqlite_backend());
    if let Some(admin) = pg_admin() {
        body(&Backend::Pg { url: fresh_pg_db(&admin) });
    }
}

#[test]
fn both_backends_round_trip_with_provenance_and_the_first_approval_wins() {
    each_backend(|b| {
        let c = b.open();
        assert_eq!(c.schema_version().expect("version"), SCHEMA_VERSION, "{}", b.name());
        let s = sig(40);
        let p = plan(&s, "fp");
        assert_eq!(c.put_plan(&p).expect("put"), Written::Inserted);
        let back = c.get_plan(&s, "fp").expect("get").expect("stored");
        assert_eq!(back, p, "{}: provenance round-trips", b.name());
        assert_eq!(back.provenance.robot.as_deref(), Some("panda-1"));
        // The same approval again changes nothing; another approval is a confirmation.
        assert_eq!(c.put_plan(&p).expect("again"), Written::AlreadyStored);
        let mut other = p.clone();
        other.provenance.operator = "carol".into();
        other.approved_at = "2030-01-01T00:00:00.000Z".into();
        assert_eq!(c.put_plan(&other).expect("confirm"), Written::Confirmed { same: true });
        let f = flaw(&s, "fp");
        c.put_flaw(&f).expect("flaw");
        assert_eq!(c.get_flaw(&s, "fp").expect("get flaw"), Some(f.clone()));
        let shown = c.show(&s[..8]).expect("show");
        assert_eq!((shown.plans.len(), shown.flaws.len()), (1, 1), "{}", b.name());
        assert_eq!(shown.confirmations.len(), 1);
        assert_eq!(shown.confirmations[0].operator, "carol");
        assert!(shown.confirmations[0].same);
        assert_eq!(shown.plans[0].provenance.operator, "alice", "the first approval is kept");
        // Unapproved entries are refused on every backend.
        let mut bad = plan(&sig(41), "fp");
        bad.approved_by = " ".into();
        assert!(matches!(c.put_plan(&bad), Err(CacheError::Unapproved { .. })));
        assert!(c.get_plan(&sig(41), "fp").expect("get").is_none());
        // Identity fills what a row leaves empty.
        let c = b.open().with_identity(Provenance {
            operator: "dave".into(),
            host: "site-9".into(),
            robot: Some("r9".into()),
            provider: None,
        });
        let mut bare = plan(&sig(42), "fp");
        bare.provenance = Provenance::proposed_by("offline");
        c.put_plan(&bare).expect("put");
        let got = c.get_plan(&sig(42), "fp").expect("get").expect("stored").provenance;
        assert_eq!(
            (
                got.operator.as_str(),
                got.host.as_str(),
                got.robot.as_deref(),
                got.provider.as_deref()
            ),
            ("dave", "site-9", Some("r9"), Some("offline"))
        );
        let list = c.list().expect("list");
        assert_eq!(list.len(), 3);
        assert_eq!(c.delete(&s).expect("delete"), 2);
        assert!(c.show(&s).expect("show").is_empty());
    });
}

#[test]
fn an_old_row_still_reads_after_a_reply_schema_change() {
    // A row whose stored feedback has a field the reply schema no longer knows (and lacks
    // `weight`): the LLM reply type refuses it, the cache's own row type reads it.
    let stored = r#"[{"issue":"door left open","literal":"(door-closed)","reason":"heat escapes","severity":"high"}]"#;
    assert!(
        serde_json::from_str::<Vec<cogent::llm::Feedback>>(stored).is_err(),
        "the reply schema is strict, so this test would prove nothing otherwise"
    );
    each_backend(|b| {
        let c = b.open();
        let s = sig(50);
        c.put_plan(&plan(&s, "fp")).expect("put");
        b.exec(&format!(
            "UPDATE known_plans SET review_feedback = '{stored}' WHERE signature = '{s}'"
        ));
        let p = c.get_plan(&s, "fp").expect("an old row reads").expect("stored");
        assert_eq!(p.review_feedback.len(), 1, "{}", b.name());
        assert_eq!(p.review_feedback[0].literal, "(door-closed)");
        assert_eq!(p.review_feedback[0].weight, None);
    });
}

#[test]
fn concurrent_writers_of_one_signature_end_with_one_row_and_no_error() {
    each_backend(|b| {
        b.open();
        let s = sig(60);
        let loc = b.location();
        let results: Vec<Written> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..6)
                .map(|i| {
                    let loc = loc.clone();
                    let s = s.clone();
                    scope.spawn(move || {
                        let c = Cache::open(&loc).expect("open");
                        let mut p = plan(&s, "fp");
                        p.provenance.operator = format!("op{i}");
                        if i % 2 == 1 {
                            p.plan.steps_mut().pop();
                        }
                        c.put_plan(&p).expect("no error for a racing writer")
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().expect("thread")).collect()
        });
        let inserted = results.iter().filter(|w| **w == Written::Inserted).count();
        assert_eq!(inserted, 1, "{}: {results:?}", b.name());
        let c = b.open();
        assert_eq!(c.plans_for(&s).expect("plans").len(), 1);
        assert_eq!(c.show(&s).expect("show").confirmations.len(), 5, "{}", b.name());
    });
}

/// A one-action domain whose problems are cheap to solve: problem `i` asks for token `i`.
const TOKEN_DOMAIN: &str = "(define (domain tokens) (:requirements :strips :typing)
  (:types token)
  (:predicates (free ?t - token) (have ?t - token))
  (:action take :parameters (?t - token) :precondition (free ?t)
    :effect (and (have ?t) (not (free ?t)))))";

fn token_input(i: u32) -> cogent::hybrid::Input {
    let problem = format!(
        "(define (problem p{i}) (:domain tokens) (:objects t{i} - token)
          (:init (free t{i})) (:goal (have t{i})))"
    );
    cogent::hybrid::Input {
        domain: cogent::pddl::parse_domain(TOKEN_DOMAIN).expect("domain"),
        problem: cogent::pddl::parse_problem(&problem).expect("problem"),
        label: format!("tokens/p{i}"),
    }
}

fn solve_with(
    input: &cogent::hybrid::Input,
    cache: &Cache,
    approve: bool,
) -> (cogent::hybrid::Outcome, Vec<cogent::hybrid::Event>) {
    use cogent::hybrid::approve::{ApproveAll, ApproveNone};
    let mut all = ApproveAll;
    let mut none = ApproveNone;
    let approver: &mut dyn cogent::hybrid::Approver = if approve { &mut all } else { &mut none };
    let mut events = Vec::new();
    let mut sink = |e: &cogent::hybrid::Event| events.push(e.clone());
    let provider = cogent::commonsense::Offline::new();
    let mut ctx = cogent::hybrid::Context {
        provider: &provider,
        cache: Some(cache),
        approver,
        events: &mut sink,
        cancel: cogent::search::CancelToken::new(),
        memory: cogent::hybrid::Memory::default(),
    };
    let out = cogent::hybrid::get_plan(input, &cogent::hybrid::Options::default(), &mut ctx)
        .expect("get_plan");
    (out, events)
}

#[test]
fn approval_and_staleness_through_the_hybrid_loop() {
    each_backend(|b| {
        let c = b.open();
        let input = token_input(1);
        // Nothing is cached without approval.
        let (out, _) = solve_with(&input, &c, false);
        assert!(out.validated && !out.cached, "{}", b.name());
        assert!(c.list().expect("list").is_empty(), "{}: cached without approval", b.name());
        // Approved: cached, then a re-validated hit.
        let (out, _) = solve_with(&input, &c, true);
        assert!(out.cached, "{}: {:?}", b.name(), out.warnings);
        let (hit, _) = solve_with(&input, &c, true);
        assert!(hit.cache_hit && hit.validated, "{}", b.name());
        assert_eq!(hit.plan, out.plan);
        // A tampered entry no longer validates: skipped, reported, solved afresh.
        b.exec(&format!(
            "UPDATE known_plans SET plan = '[\"(take t999)\"]' WHERE signature = '{}'",
            out.signature
        ));
        let (again, events) = solve_with(&input, &c, true);
        assert!(!again.cache_hit && again.validated, "{}", b.name());
        assert_eq!(again.plan, out.plan);
        assert!(
            events.iter().any(|e| matches!(e, cogent::hybrid::Event::StaleCacheEntry { .. })),
            "{}: the stale entry is reported",
            b.name()
        );
    });
}

#[test]
fn sync_both_ways_is_idempotent_and_keeps_provenance() {
    let Some(admin) = pg_admin() else { return };
    let lite = sqlite_backend();
    let pg = Backend::Pg { url: fresh_pg_db(&admin) };
    let lite2 = sqlite_backend();
    {
        let c = lite.open();
        for i in 0..5 {
            c.put_plan(&plan(&sig(70 + i), "fp")).expect("put");
        }
        c.put_flaw(&flaw(&sig(70), "fp")).expect("flaw");
        let p = pg.open();
        // The same key approved differently on the server: a conflict, the server's row kept.
        let mut other = plan(&sig(70), "fp");
        other.plan.steps_mut().pop();
        other.provenance.operator = "erin".into();
        p.put_plan(&other).expect("put");
    }
    let run = |from: &Backend, to: &Backend| -> serde_json::Value {
        let (code, out, err) = cogent(&[
            "cache",
            "sync",
            "--from",
            &from.location(),
            "--to",
            &to.location(),
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        assert!(!out.contains("cogent-test") && !err.contains("cogent-test"), "password shown");
        serde_json::from_str(&out).expect("sync --json")
    };
    let first = run(&lite, &pg);
    assert_eq!(first["plans"]["added"], 4, "{first}");
    assert_eq!(first["plans"]["conflicts"], 1, "{first}");
    assert_eq!(first["flaws"]["added"], 1, "{first}");
    let second = run(&lite, &pg);
    assert_eq!((second["added"].as_u64(), second["conflict_count"].as_u64()), (Some(0), Some(1)));
    assert_eq!(second["skipped"], 5, "{second}");
    // Back to a fresh SQLite file: everything the server holds, provenance intact.
    let back = run(&pg, &lite2);
    assert_eq!(back["added"], 6, "{back}");
    assert_eq!(run(&pg, &lite2)["added"], 0);
    let a = lite.open();
    let b = lite2.open();
    for i in 71..75 {
        assert_eq!(a.get_plan(&sig(i), "fp").expect("a"), b.get_plan(&sig(i), "fp").expect("b"));
    }
    let kept = b.get_plan(&sig(70), "fp").expect("get").expect("kept");
    assert_eq!(kept.provenance.operator, "erin", "the server's first approval was kept");
    assert_eq!(b.get_flaw(&sig(70), "fp").expect("flaw").expect("flaw").provenance.operator, "bob");
}

// ---------------------------------------------------------------------------------------------
// PostgreSQL only.

const SOLVER_ENV: &str = "COGENT_TEST_CACHE_SOLVER";

/// Helper run as a child process: `COGENT_TEST_CACHE_SOLVER=URL|WORKER|COUNT` runs COUNT hybrid
/// solves of token problems `(WORKER*100 + i) % 400` with approval, printing `solved SIG` each.
#[test]
#[ignore = "helper: run as a child process by the fleet test"]
fn child_solver() {
    let Ok(spec) = std::env::var(SOLVER_ENV) else { return };
    let parts: Vec<&str> = spec.split('|').collect();
    let (url, worker, count): (&str, u32, u32) =
        (parts[0], parts[1].parse().expect("worker"), parts[2].parse().expect("count"));
    let c = Cache::open(url).expect("child open");
    for i in 0..count {
        let (out, _) = solve_with(&token_input((worker * 100 + i) % 400), &c, true);
        assert!(out.validated && (out.cached || out.cache_hit), "{:?}", out.warnings);
        println!("solved {}", out.signature);
    }
}

#[test]
fn eight_processes_times_200_solves_share_one_database() {
    let Some(admin) = pg_admin() else { return };
    let url = fresh_pg_db(&admin);
    Cache::open(&url).expect("migrate once");
    let started = Instant::now();
    let children: Vec<_> = (0..8u32)
        .map(|w| {
            Command::new(std::env::current_exe().expect("test binary"))
                .args(["--exact", "child_solver", "--ignored", "--nocapture", "--test-threads=1"])
                .env(SOLVER_ENV, format!("{url}|{w}|200"))
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("spawn")
        })
        .collect();
    let mut solved = 0;
    for child in children {
        let out = child.wait_with_output().expect("wait");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "a process failed: {stderr}");
        solved +=
            String::from_utf8_lossy(&out.stdout).lines().filter(|l| l.contains("solved ")).count();
    }
    assert_eq!(solved, 1600);
    let mut client = pg_client(&url);
    let rows: i64 =
        client.query_one("SELECT count(*) FROM known_plans", &[]).expect("count").get(0);
    assert_eq!(rows, 400, "one row per distinct problem");
    let dups: i64 = client
        .query_one(
            "SELECT count(*) FROM (SELECT signature FROM known_plans GROUP BY signature, domain_fp HAVING count(*) > 1) d",
            &[],
        )
        .expect("dups")
        .get(0);
    assert_eq!(dups, 0);
    let c = Cache::open(&url).expect("open");
    for i in 0..400 {
        let sig = cogent::hybrid::signature::problem_signature(&token_input(i).problem);
        assert_eq!(c.plans_for(&sig).expect("plans").len(), 1, "problem {i} missing");
    }
    println!("8 × 200 solves on one PostgreSQL database in {:?}", started.elapsed());
}

/// Helper: `COGENT_TEST_CACHE_CHILD`-like writer for a server that is killed: writes COUNT
/// plans, printing `acked SIG` after each stored write and `failed: MESSAGE` for the others,
/// then `done`.
#[test]
#[ignore = "helper: run as a child process by the restart test"]
fn child_resilient_writer() {
    let Ok(spec) = std::env::var("COGENT_TEST_CACHE_RESILIENT") else { return };
    let parts: Vec<&str> = spec.split('|').collect();
    let (url, prefix, count): (&str, u32, u32) =
        (parts[0], parts[1].parse().expect("prefix"), parts[2].parse().expect("count"));
    // The server may be down at this moment: keep trying to open for a while.
    let deadline = Instant::now() + Duration::from_secs(30);
    let c = loop {
        match Cache::open(url) {
            Ok(c) => break c,
            Err(e) if Instant::now() < deadline => {
                println!("failed: {e}");
                std::thread::sleep(Duration::from_millis(200));
            }
            Err(e) => {
                println!("failed: {e}");
                println!("done");
                return;
            }
        }
    };
    for i in 0..count {
        let s = sig(prefix * 1_000_000 + i);
        match c.store_plan(&plan(&s, "fp")) {
            Ok(w) if w.stored() => println!("acked {s}"),
            Ok(_) => println!("failed: {}", c.take_warnings().join("; ")),
            Err(e) => println!("failed: {e}"),
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    println!("done");
}

#[test]
fn server_killed_and_restarted_mid_run_loses_no_committed_row() {
    let Some(_) = pg_admin() else { return };
    // A cluster of its own, so killing it disturbs no other test.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/pg-test-cluster");
    let dir = std::env::temp_dir().join(format!("cogent-pg-restart-{}", std::process::id()));
    let cluster = |cmd: &str| {
        let o = Command::new(&script)
            .arg(cmd)
            .env("COGENT_PG_DIR", &dir)
            .env_remove("COGENT_PG_PORT")
            .output()
            .expect("script");
        assert!(
            o.status.success(),
            "pg-test-cluster {cmd}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    struct Stop<'a>(&'a dyn Fn(&str) -> String);
    impl Drop for Stop<'_> {
        fn drop(&mut self) {
            (self.0)("stop");
        }
    }
    let env = cluster("start");
    let _stop = Stop(&cluster);
    let url = env.lines().find_map(|l| l.strip_prefix("COGENT_TEST_PG=")).expect("url").to_string();
    Cache::open(&url).expect("migrate");
    let children: Vec<_> = (1..=4u32)
        .map(|w| {
            Command::new(std::env::current_exe().expect("test binary"))
                .args([
                    "--exact",
                    "child_resilient_writer",
                    "--ignored",
                    "--nocapture",
                    "--test-threads=1",
                ])
                .env("COGENT_TEST_CACHE_RESILIENT", format!("{url}|{w}|150"))
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("spawn")
        })
        .collect();
    // Kill it once the writers are well under way.
    let waited = Instant::now();
    loop {
        let n: i64 = pg_client(&url)
            .query_one("SELECT count(*) FROM known_plans", &[])
            .map(|r| r.get(0))
            .unwrap_or(0);
        if n >= 40 || waited.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    cluster("kill");
    std::thread::sleep(Duration::from_millis(300));
    cluster("restart");
    let mut acks = Vec::new();
    for child in children {
        let out = child.wait_with_output().expect("wait");
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "a writer crashed: {}", String::from_utf8_lossy(&out.stderr));
        assert!(stdout.lines().any(|l| l.trim_end().ends_with("done")), "no clear end: {stdout}");
        for l in stdout.lines().filter(|l| l.contains("failed: ")) {
            assert!(l.contains("cache "), "unclear failure: {l}");
            assert!(!l.contains("cogent-test"), "password in a message: {l}");
        }
        acks.extend(stdout.lines().filter_map(acked));
    }
    assert!(!acks.is_empty());
    let c = Cache::open(&url).expect("reopen after restart");
    let missing = acks.iter().filter(|s| c.get_plan(s, "fp").ok().flatten().is_none()).count();
    assert_eq!(missing, 0, "{missing} of {} committed rows lost", acks.len());
}

#[test]
fn connection_lost_mid_run_still_prints_the_validated_plan() {
    let Some(_) = pg_admin() else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/pg-test-cluster");
    let dir = std::env::temp_dir().join(format!("cogent-pg-lost-{}", std::process::id()));
    let cluster = |cmd: &str| {
        let o = Command::new(&script)
            .arg(cmd)
            .env("COGENT_PG_DIR", &dir)
            .env_remove("COGENT_PG_PORT")
            .output()
            .expect("script");
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let env = cluster("start");
    let url = env.lines().find_map(|l| l.strip_prefix("COGENT_TEST_PG=")).map(str::to_string);
    let result = std::panic::catch_unwind(|| {
        let url = url.expect("cluster started");
        let c = Cache::open(&url).expect("open");
        cluster("kill");
        let (out, _) = solve_with(&token_input(7), &c, true);
        assert!(out.validated && !out.plan.is_empty());
        assert!(!out.cached);
        assert!(out.warnings.iter().any(|w| w.contains("not cached")), "{:?}", out.warnings);
        assert!(out.warnings.iter().all(|w| !w.contains("cogent-test")), "{:?}", out.warnings);
    });
    cluster("stop");
    if let Err(e) = result {
        std::panic::resume_unwind(e);
    }
}

#[test]
fn server_down_at_start_names_the_url_without_its_password() {
    // A port nobody listens on.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .expect("bind")
        .local_addr()
        .expect("addr")
        .port();
    let url = format!("postgres://robot:hunter2@127.0.0.1:{port}/cogent?sslmode=disable");
    let d = format!("{}/domains/beer", env!("CARGO_MANIFEST_DIR"));
    let (dom, prob) = (format!("{d}/domain.pddl"), format!("{d}/problem.pddl"));
    let (code, out, err) = cogent(&["solve", &dom, &prob, "--approve", "all", "--cache", &url]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains(&format!("postgres://robot@127.0.0.1:{port}/cogent")), "{err}");
    assert!(!err.contains("hunter2") && !out.contains("hunter2"), "{err}");
    let (code, out, err) =
        cogent(&["solve", &dom, &prob, "--approve", "all", "--cache", &url, "--cache-optional"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning: running without the cache"), "{err}");
    assert!(out.contains("(move robot"), "the plan is printed: {out}");
    assert!(!err.contains("hunter2"));
}

#[test]
fn the_least_rights_role_can_use_a_migrated_cache_but_not_change_its_schema() {
    let Some(admin) = pg_admin() else { return };
    let url = fresh_pg_db(&admin);
    Cache::open(&url).expect("the owner migrates");
    // The grants docs/cache.md gives.
    pg_client(&url)
        .batch_execute(
            "GRANT SELECT, INSERT ON known_plans, known_flaws, confirmations TO cogent_robot; \
             GRANT SELECT ON cogent_schema TO cogent_robot; \
             REVOKE CREATE ON SCHEMA public FROM PUBLIC;",
        )
        .expect("grant");
    let mut robot = url::Url::parse(&url).expect("url");
    robot.set_username("cogent_robot").expect("user");
    robot.set_password(Some("robot-test")).expect("password");
    let c = Cache::open(robot.as_str()).expect("the robot role opens a current cache");
    c.put_plan(&plan(&sig(90), "fp")).expect("insert");
    c.put_plan(&plan(&sig(90), "fp")).expect("again");
    assert!(c.get_plan(&sig(90), "fp").expect("select").is_some());
    let e =
        pg_client(robot.as_str()).batch_execute("CREATE TABLE evil (x int)").expect_err("no DDL");
    assert_eq!(e.code(), Some(&postgres::error::SqlState::INSUFFICIENT_PRIVILEGE), "{e:?}");
    // Deleting is not granted: the error says so.
    let err = c.delete(&sig(90)).expect_err("no delete right");
    assert!(err.to_string().contains("permission denied"), "{err}");
}

#[test]
fn read_only_sqlite_file_prints_the_plan_with_one_warning() {
    use std::os::unix::fs::PermissionsExt;
    use std::os::unix::process::CommandExt;
    let dir = tempfile::tempdir().expect("tempdir");
    // The folder stays writable (SQLite's WAL index lives beside the file); the file is not.
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o777)).expect("chmod");
    let path = dir.path().join("cache.sqlite");
    Cache::open(&path).expect("create");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).expect("chmod");
    let d = format!("{}/domains/beer", env!("CARGO_MANIFEST_DIR"));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cogent"));
    cmd.args([
        "solve",
        &format!("{d}/domain.pddl"),
        &format!("{d}/problem.pddl"),
        "--approve",
        "all",
        "--cache",
    ])
    .arg(&path);
    // root ignores file modes: run as nobody then.
    if unsafe { libc::geteuid() } == 0 {
        cmd.uid(65534).gid(65534);
    }
    let out = cmd.output().expect("run");
    let (stdout, stderr) =
        (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{stdout}{stderr}");
    assert!(stdout.contains("(move robot"), "{stdout}");
    let all = format!("{stdout}{stderr}");
    assert_eq!(all.matches("not cached").count(), 1, "one warning: {all}");
    assert!(all.contains("permission denied"), "{all}");
}
