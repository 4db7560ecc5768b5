//! Sessions: the writer, the reader (errors naming the line, truncated final line tolerated),
//! secret scrubbing, and the extraction of recorded runs for replay.

use std::io::Write;

use cogent::hybrid::{Approver, Branch, Decision, Event, Feedback};
use cogent::llm::Mode;
use cogent::pddl::{Plan, PlanStep};
use cogent::session::reader::parse_session;
use cogent::session::replay::{
    compare_outcomes, recorded_runs, RecordedApprover, RecordedDecision,
};
use cogent::session::{
    read_session, redact, GoalRecord, Header, OutcomeRecord, Record, Recorder, SessionError,
};

fn header(label: &str) -> Header {
    Header {
        version: 0, // the recorder writes its own version
        cogent: "test".into(),
        started_at: "2026-12-13T06:00:00Z".into(),
        provider: "offline".into(),
        model: "offline".into(),
        label: label.into(),
    }
}

fn outcome() -> OutcomeRecord {
    OutcomeRecord {
        branch: Branch::ReviewedFixed,
        plan: Plan::from_lines(&["(a)", "(b)"]).expect("a plan"),
        cost: Some(2),
        validated: true,
        llm_calls: 2,
        cache_hit: false,
        feedback: vec!["f1".into()],
        fixes: vec![],
    }
}

fn sample_records(run: u32) -> Vec<Record> {
    vec![
        Record::Input { what: "scene".into(), detail: "beer/problem".into() },
        Record::RunStarted {
            run,
            label: "beer/problem".into(),
            domain_path: "domains/beer/domain.pddl".into(),
            problem_path: "domains/beer/problem.pddl".into(),
            domain_pddl: "(define (domain beer))".into(),
            problem_pddl: "(define (problem p))".into(),
            goal: GoalRecord::Problem,
            review_repaired: true,
        },
        Record::Event {
            run,
            event: Event::LlmRequest {
                mode: Mode::ReviewCommonsense,
                prompt_sha: "aa".into(),
                prompt: "review this".into(),
            },
        },
        Record::Event {
            run,
            event: Event::LlmResponse {
                mode: Mode::ReviewCommonsense,
                model: "offline".into(),
                text: "{\"ok\":false}".into(),
                ms: 1,
            },
        },
        Record::Event {
            run,
            event: Event::LlmRequest {
                mode: Mode::ReviewCommonsense,
                prompt_sha: "bb".into(),
                prompt: "again".into(),
            },
        },
        Record::Decision { run, item: "feedback f1".into(), decision: Decision::Accept },
        Record::Outcome { run, outcome: outcome() },
    ]
}

#[test]
fn write_then_read_round_trips() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut rec = Recorder::create(dir.path(), header("Beer review!")).expect("create");
    let name = rec.path().file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    assert!(name.ends_with("-beer-review.jsonl"), "{name}");
    let run = rec.next_run();
    for r in sample_records(run) {
        rec.write(&r).expect("write");
    }
    let s = read_session(rec.path()).expect("read");
    assert_eq!(s.header.version, cogent::session::SESSION_VERSION);
    assert_eq!(s.header.label, "Beer review!");
    assert_eq!(s.records, sample_records(1));
    assert_eq!(s.truncated, None);
    // A second recorder on the same directory never overwrites.
    let other = Recorder::create(dir.path(), header("Beer review!")).expect("create");
    assert_ne!(other.path(), rec.path());
    // Appending continues the run numbering.
    let mut again = Recorder::append_to(rec.path()).expect("append");
    assert_eq!(again.next_run(), 2);
}

fn file_text(records: &[Record]) -> String {
    let mut s =
        serde_json::to_string(&Record::Header(Header { version: 1, ..header("x") })).expect("json");
    s.push('\n');
    for r in records {
        s.push_str(&serde_json::to_string(r).expect("json"));
        s.push('\n');
    }
    s
}

#[test]
fn truncated_final_line_is_tolerated_and_reported() {
    let full = file_text(&sample_records(1));
    let cut = &full[..full.len() - 20];
    let s = parse_session("t.jsonl".as_ref(), cut.as_bytes()).expect("tolerated");
    let t = s.truncated.expect("reported");
    assert_eq!(t.line, 8);
    assert_eq!(s.records.len(), 6, "the complete lines are kept");
}

#[test]
fn corrupt_line_is_an_error_naming_the_line() {
    let full = file_text(&sample_records(1));
    let mut lines: Vec<&str> = full.lines().collect();
    lines[3] = "{\"kind\":\"event\",\"run\":1,\"event\":{\"event\":\"nonsense\"}}";
    let text = lines.join("\n") + "\n";
    let e = parse_session("s.jsonl".as_ref(), text.as_bytes()).expect_err("corrupt");
    assert!(matches!(e, SessionError::Corrupt { line: 4, .. }), "{e}");
    assert!(e.to_string().starts_with("s.jsonl:4:"), "{e}");
    // A bad line that ends with its newline is not a truncation, even at the end.
    let text = file_text(&[]) + "{\"kind\":\n";
    let e = parse_session("s.jsonl".as_ref(), text.as_bytes()).expect_err("corrupt");
    assert!(matches!(e, SessionError::Corrupt { line: 2, .. }), "{e}");
}

#[test]
fn header_and_version_are_checked() {
    let e = parse_session("a".as_ref(), b"").expect_err("empty");
    assert!(matches!(e, SessionError::Empty { .. }));
    let e = parse_session("a".as_ref(), b"{\"kind\":\"input\",\"what\":\"x\",\"detail\":\"\"}\n")
        .expect_err("no header");
    assert!(matches!(e, SessionError::NoHeader { .. }));
    let v2 = file_text(&[]).replace("\"version\":1", "\"version\":2");
    let e = parse_session("a".as_ref(), v2.as_bytes()).expect_err("version");
    assert!(matches!(e, SessionError::Version { found: 2, supported: 1, .. }), "{e}");
}

#[test]
fn secrets_never_reach_the_file() {
    let key = "sk-ant-api03-THISISNOTAREALKEYbutlooksLikeOne0123456789";
    // SAFETY-free in edition 2021; this test binary has no other reader of the variable.
    std::env::set_var("ANTHROPIC_API_KEY", key);
    let dir = tempfile::tempdir().expect("tempdir");
    let mut rec = Recorder::create(dir.path(), header("keys")).expect("create");
    rec.write(&Record::Event {
        run: 1,
        event: Event::Log {
            message: format!(
                "key {key} Authorization: Bearer abc.def x-api-key: {key} other sk-proj-0123456789abcdefXYZ"
            ),
        },
    })
    .expect("write");
    let mut f = std::fs::OpenOptions::new().append(true).open(rec.path()).expect("open");
    f.flush().expect("flush");
    let text = std::fs::read_to_string(rec.path()).expect("read");
    assert!(!text.contains(key), "{text}");
    assert!(!text.contains("Bearer abc"), "{text}");
    assert!(!text.contains("sk-proj-0123456789abcdef"), "{text}");
    assert!(text.contains("[redacted]"));
    // Ordinary text with `sk-` inside words is kept.
    assert_eq!(redact("desk-lamp task-planner"), "desk-lamp task-planner");
}

#[test]
fn runs_pair_requests_with_replies() {
    let s = parse_session("s".as_ref(), file_text(&sample_records(1)).as_bytes()).expect("read");
    let runs = recorded_runs(&s).expect("runs");
    assert_eq!(runs.len(), 1);
    let r = &runs[0];
    assert_eq!(r.exchanges.len(), 2);
    assert_eq!(r.exchanges[0].mode, Mode::ReviewCommonsense);
    assert_eq!(r.exchanges[0].response.as_deref(), Some("{\"ok\":false}"));
    assert_eq!(r.exchanges[1].attempt, 2);
    assert_eq!(r.exchanges[1].response, None, "a request without a reply is a recorded failure");
    assert_eq!(r.decisions.len(), 1);
    assert_eq!(r.result, Some(Ok(outcome())));
}

#[test]
fn recorded_approver_answers_in_order_and_notes_divergences() {
    let mut a = RecordedApprover::new(vec![
        RecordedDecision { item: "feedback f1".into(), decision: Decision::Accept },
        RecordedDecision { item: "patch p1".into(), decision: Decision::Reject },
    ]);
    let fb = Feedback {
        id: "f1".into(),
        issue: "i".into(),
        reason: "r".into(),
        literal: "(x)".into(),
        weight: None,
    };
    assert_eq!(a.feedback(&fb, &Plan::default(), &Plan::default()), Decision::Accept);
    // Asked about a plan where the recording has a patch: divergence, rejected.
    let one = Plan::from_lines(&["(a)"]).expect("a plan");
    assert_eq!(a.plan(&one, Branch::ReviewedOk), Decision::Reject);
    assert_eq!(a.divergences.len(), 1);
    assert!(a.divergences[0].contains("patch p1"), "{:?}", a.divergences);
    assert_eq!(a.unused(), 1);
}

#[test]
fn outcome_differences_are_named() {
    let a = outcome();
    assert_eq!(compare_outcomes(&a, &a), None);
    let mut b = outcome();
    b.plan.steps_mut()[1] = PlanStep::new("c", Vec::<String>::new());
    assert_eq!(
        compare_outcomes(&a, &b).as_deref(),
        Some("plan step 2: recorded (b), replayed (c)")
    );
    let mut b = outcome();
    b.branch = Branch::ReviewedOk;
    assert!(compare_outcomes(&a, &b).is_some_and(|d| d.starts_with("branch")));
}

fn shipped_sessions() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("sessions/")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "jsonl"))
        .collect();
    files.sort();
    files
}

fn replay(
    s: &cogent::session::Session,
) -> Result<Vec<cogent::session::replay::ReplayedRun>, cogent::session::replay::Divergence> {
    use cogent::session::replay::{replay_session, ReplayContext};
    let cache = cogent::cache::Cache::open_in_memory().expect("cache");
    let mut events = |_: u32, _: &Event| {};
    let mut ctx = ReplayContext {
        cache: Some(&cache),
        options: cogent::hybrid::Options::default(),
        events: &mut events,
        on_decision: None,
    };
    replay_session(s, &mut ctx)
}

#[test]
fn shipped_sessions_replay_and_match() {
    let files = shipped_sessions();
    let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    assert!(names.iter().any(|n| n.contains("beer-review")), "{names:?}");
    assert!(names.iter().any(|n| n.contains("microwave-repair")), "{names:?}");
    for f in &files {
        let s = read_session(f).expect("readable");
        assert_eq!(s.truncated, None, "{}", f.display());
        let runs = replay(&s).unwrap_or_else(|d| panic!("{}: {d}", f.display()));
        assert!(runs.iter().all(|r| r.complete), "{}", f.display());
        // The second run of each shipped session is answered from the cache, with no LLM call.
        let second = runs.get(1).and_then(|r| r.result.as_ref().ok()).expect("two runs");
        assert!(second.cache_hit && second.llm_calls == 0, "{}: {second:?}", f.display());
        // No key-shaped text anywhere in a shipped file.
        let text = std::fs::read_to_string(f).expect("text");
        assert_eq!(redact(&text), text, "{} holds something key-shaped", f.display());
    }
}

fn beer_session() -> cogent::session::Session {
    let f =
        shipped_sessions().into_iter().find(|p| p.display().to_string().contains("beer-review"));
    read_session(&f.expect("the beer session")).expect("readable")
}

#[test]
fn a_different_decision_is_a_divergence() {
    let mut s = beer_session();
    for r in s.records.iter_mut() {
        if let Record::Decision { decision, .. } = r {
            *decision = Decision::Reject;
        }
    }
    let d = replay(&s).expect_err("rejecting the feedback changes the outcome");
    assert_eq!(d.run, 1);
    assert!(!d.what.is_empty(), "{d}");
}

#[test]
fn a_different_reply_is_a_divergence() {
    let mut s = beer_session();
    // The recorded review now finds nothing: the run takes another branch and asks other things.
    for r in s.records.iter_mut() {
        if let Record::Llm { exchange, .. } = r {
            if exchange.mode == Mode::ReviewCommonsense {
                exchange.response = Some("{\"feedback\": []}".into());
            }
        }
    }
    let d = replay(&s).expect_err("diverges");
    assert_eq!(d.run, 1, "{d}");
}

#[test]
fn cogent_replay_exit_codes() {
    let bin = env!("CARGO_BIN_EXE_cogent");
    for f in shipped_sessions() {
        let out = std::process::Command::new(bin).arg("replay").arg(&f).output().expect("run");
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(String::from_utf8_lossy(&out.stdout).contains("every outcome matches"));
    }
    let dir = tempfile::tempdir().expect("tempdir");
    // A tampered decision: exit 1, naming the run.
    let s = beer_session();
    let mut text = std::fs::read_to_string(&s.path).expect("text");
    text = text.replace(
        "\"decision\":{\"decision\":\"accept\"}",
        "\"decision\":{\"decision\":\"reject\"}",
    );
    let tampered = dir.path().join("tampered.jsonl");
    std::fs::write(&tampered, &text).expect("write");
    let out = std::process::Command::new(bin).arg("replay").arg(&tampered).output().expect("run");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("divergence: run 1"), "{err}");
    // A truncated tail still replays what precedes it (and warns).
    let cut = dir.path().join("cut.jsonl");
    let full = std::fs::read_to_string(&s.path).expect("text");
    std::fs::write(&cut, &full[..full.len() - 10]).expect("write");
    let out = std::process::Command::new(bin).arg("replay").arg(&cut).output().expect("run");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("cut off"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The cut tore the final `quit` input, after both runs finished: they still match.
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    // Not a session: exit 2, naming the line.
    let bad = dir.path().join("bad.jsonl");
    std::fs::write(&bad, "not json\n").expect("write");
    let out = std::process::Command::new(bin).arg("replay").arg(&bad).output().expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.jsonl:1"));
}

fn replay_text(text: &str) -> std::process::Output {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = dir.path().join("s.jsonl");
    std::fs::write(&f, text).expect("write");
    std::process::Command::new(env!("CARGO_BIN_EXE_cogent"))
        .arg("replay")
        .arg(&f)
        .output()
        .expect("run")
}

fn kind_of(line: &str) -> String {
    serde_json::from_str::<serde_json::Value>(line)
        .ok()
        .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(str::to_string))
        .unwrap_or_default()
}

/// A session cut between two lines (no torn line to warn about) before a run's outcome, and
/// one with an outcome line deleted: each run that started and never finished is reported
/// incomplete, with a non-zero exit, never "every outcome matches".
#[test]
fn a_run_that_never_finished_is_incomplete() {
    for f in shipped_sessions() {
        let text = std::fs::read_to_string(&f).expect("text");
        let lines: Vec<&str> = text.lines().collect();
        let last_outcome =
            lines.iter().rposition(|l| kind_of(l) == "outcome").expect("an outcome line");
        // Cut between lines, just before the last outcome.
        let cut: String = lines[..last_outcome].iter().map(|l| format!("{l}\n")).collect();
        // Delete the first outcome line only.
        let first_outcome = lines.iter().position(|l| kind_of(l) == "outcome").expect("outcome");
        let deleted: String = lines
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != first_outcome)
            .map(|(_, l)| format!("{l}\n"))
            .collect();
        for (what, t) in [("cut between lines", cut), ("outcome deleted", deleted)] {
            let out = replay_text(&t);
            let (so, se) =
                (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
            assert_eq!(out.status.code(), Some(1), "{}: {what}: {so}{se}", f.display());
            assert!(se.contains("incomplete"), "{}: {what}: {se}", f.display());
            assert!(!so.contains("every outcome matches"), "{}: {what}: {so}", f.display());
        }
    }
}

/// Every recorded event is compared, not only outcomes: an edited solver cost or branch event
/// in the middle of a run is a divergence naming the event.
#[test]
fn an_edited_intermediate_event_is_a_divergence() {
    let s = beer_session();
    let text = std::fs::read_to_string(&s.path).expect("text");
    let edit = |from: &str, to: &str| {
        assert!(text.contains(from), "the recording has {from}");
        text.replacen(from, to, 1)
    };
    let finished = text
        .lines()
        .find(|l| l.contains("\"event\":\"solver-finished\""))
        .expect("a solver-finished event")
        .to_string();
    let cost: serde_json::Value = serde_json::from_str(&finished).expect("json");
    let c = cost["event"]["cost"].as_u64().expect("a cost");
    let cases = [
        ("solver cost", edit(&format!("\"cost\":{c},"), &format!("\"cost\":{},", c + 5))),
        ("branch", edit("\"branch\":\"reviewed-fixed\"}}", "\"branch\":\"reviewed-ok\"}}")),
    ];
    for (what, t) in cases {
        let out = replay_text(&t);
        let se = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{what}: {se}");
        assert!(se.contains("divergence: run 1") && se.contains("event "), "{what}: {se}");
    }
}

#[test]
fn events_of_older_recordings_read_with_any_mode_spelling() {
    for spelling in ["review-commonsense", "review_commonsense", "REVIEW_COMMONSENSE"] {
        let line = format!(
            r#"{{"event":"llm-request","mode":"{spelling}","prompt_sha":"aa","prompt":"p"}}"#
        );
        let e: Event = serde_json::from_str(&line).expect("reads");
        assert!(matches!(e, Event::LlmRequest { mode: Mode::ReviewCommonsense, .. }), "{e:?}");
        // Written back in the one spelling.
        assert!(serde_json::to_string(&e).unwrap().contains(r#""mode":"review-commonsense""#));
    }
    let bad = r#"{"event":"cache-lookup","table":"known_rows","hit":true}"#;
    let err = serde_json::from_str::<Event>(bad).unwrap_err().to_string();
    assert!(err.contains("unknown cache table `known_rows`"), "{err}");
}

#[test]
fn shipped_sessions_events_round_trip_byte_identical() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let mut lines = 0;
    for entry in std::fs::read_dir(&dir).expect("sessions/ is shipped") {
        let path = entry.expect("entry").path();
        let text = std::fs::read_to_string(&path).expect("readable");
        for (i, line) in text.lines().enumerate() {
            let r: Record = serde_json::from_str(line)
                .unwrap_or_else(|e| panic!("{}:{}: {e}", path.display(), i + 1));
            if !matches!(r, Record::Event { .. }) {
                continue;
            }
            let again = serde_json::to_string(&r).expect("json");
            assert_eq!(again, line, "{}:{}", path.display(), i + 1);
            lines += 1;
        }
    }
    assert!(lines > 0, "no event line was checked");
}
