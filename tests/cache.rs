//! The SQLite caches: migrations, round trips, WAL, refusal of newer and foreign files (left
//! untouched), the approval invariant, concurrent writers (threads and processes), durability
//! under SIGKILL, the `cogent cache` command, and cache-hit latency.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cogent::cache::{
    Cache, CacheError, CacheExport, EntryKind, KnownFlaw, KnownPlan, PlanSource, APPLICATION_ID,
    SCHEMA_VERSION,
};
use cogent::llm::Feedback;
use cogent::pddl::patch::{Fix, FixSet, ParamSpec};
use sha2::{Digest, Sha256};

fn sig(n: u32) -> String {
    hex::encode(Sha256::digest(format!("problem-{n}").as_bytes()))
}

fn plan(signature: &str, fp: &str) -> KnownPlan {
    KnownPlan {
        signature: signature.to_string(),
        domain_fp: fp.to_string(),
        plan: vec![
            "(move robot table fridge)".into(),
            "(open-fridge robot)".into(),
            "(pick-up-beer robot beer-bottle)".into(),
            "(close-fridge robot)".into(),
        ],
        cost: 4,
        source: PlanSource::Compiled,
        review_feedback: vec![Feedback {
            issue: "the fridge is left open".into(),
            literal: "(fridge-closed)".into(),
            reason: "food spoils".into(),
            weight: Some(5),
        }],
        model: Some("offline".into()),
        prompt_sha: Some("ab".repeat(32)),
        approved_by: "operator".into(),
        approved_at: cogent::cache::now_rfc3339(),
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

    // Upsert: a second approval replaces the first for the same key.
    let mut p2 = p.clone();
    p2.plan.pop();
    p2.cost = 3;
    p2.source = PlanSource::Solver;
    p2.review_feedback.clear();
    c.put_plan(&p2).expect("replace");
    assert_eq!(c.get_plan(&s, "fp1").expect("get"), Some(p2.clone()));
    assert_eq!(c.plans_for(&s).expect("plans").len(), 1);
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
        c.put_plan(&p).expect("put");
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
    p.plan.clear();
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
    assert_eq!(tables, vec!["known_flaws", "known_plans"]);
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

    let foreign = dir.path().join("notes.txt");
    std::fs::write(&foreign, "not a database at all, just words ".repeat(100)).expect("write");
    let (code, _, err) = cogent(&["cache", "list", "--cache", foreign.to_str().expect("utf-8")]);
    assert_eq!(code, 2);
    assert!(err.contains("not a Cogent cache"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// Latency.

#[test]
fn cache_hit_latency_is_under_a_millisecond() {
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
    assert!(per < Duration::from_millis(1), "cache hit took {per:?}");
}
