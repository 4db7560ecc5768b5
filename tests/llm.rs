//! LLM plumbing against a local HTTP server started inside each test (127.0.0.1:0 only): the
//! Anthropic and OpenAI wire formats, replies modelled on the seed's published JSON, and the
//! fault matrix (refused, timeout, 429 with and without retry-after, 500, 503, malformed,
//! truncated, empty, wrong schema, hallucinated names, several-MB reply, cancellation), with the
//! exchange log checked and the key never leaking.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use cogent::cancel::CancelToken;
use cogent::llm::anthropic::{AnthropicConfig, AnthropicProvider};
use cogent::llm::config::{ApiKey, LlmConfig, ProviderKind};
use cogent::llm::openai::{self, OpenAiConfig, OpenAiProvider};
use cogent::llm::prompt::{self, PromptSet};
use cogent::llm::reply::normalize_step;
use cogent::llm::{
    complete_typed, complete_typed_logged, parse_reply, Exchange, FixedPlanReply, GapAnalysisReply,
    LlmError, LlmRequest, Mode, ParseGoalReply, Provider, Reply, ReplyError, ReviewReply,
    SubgoalsReply, TransportConfig, TransportError,
};
use cogent::pddl::patch::Fix;
use serde_json::{json, Value};

const KEY: &str = "sk-test-SECRET-0123456789";

// ---------------------------------------------------------------------------------------------
// A scripted HTTP/1.1 server.

#[derive(Clone, Debug)]
enum Body {
    /// Sent with a correct content-length.
    Full(Vec<u8>),
    /// Announces the full length, sends only the first `n` bytes, then closes.
    Truncated(Vec<u8>, usize),
    /// No content-length: the body ends when the connection closes.
    UntilClose(Vec<u8>),
    /// Closes the connection without any response.
    Hangup,
}

#[derive(Clone, Debug)]
struct Canned {
    status: u16,
    headers: Vec<(String, String)>,
    body: Body,
    delay: Duration,
}

fn ok_json(v: &Value) -> Canned {
    Canned {
        status: 200,
        headers: vec![],
        body: Body::Full(v.to_string().into_bytes()),
        delay: Duration::ZERO,
    }
}

fn status(code: u16, body: &str) -> Canned {
    Canned {
        status: code,
        headers: vec![],
        body: Body::Full(body.as_bytes().to_vec()),
        delay: Duration::ZERO,
    }
}

fn with_header(mut c: Canned, k: &str, v: &str) -> Canned {
    c.headers.push((k.to_string(), v.to_string()));
    c
}

fn raw(code: u16, body: Body) -> Canned {
    Canned { status: code, headers: vec![], body, delay: Duration::ZERO }
}

#[derive(Clone, Debug)]
struct Recorded {
    path: String,
    headers: Vec<(String, String)>,
    body: Value,
    raw_head: String,
}

impl Recorded {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }
}

/// Answers a request given every request so far (the current one last).
type Router = Box<dyn Fn(&[Recorded]) -> Canned + Send + Sync>;

/// Decides each response: a script served in order, or a function of every request so far.
enum Responder {
    Script(Mutex<VecDeque<Canned>>),
    Route(Router),
}

struct Server {
    base: String,
    requests: Arc<Mutex<Vec<Recorded>>>,
}

impl Server {
    /// Serves `script` in order; the last response repeats once the script runs out.
    fn start(script: Vec<Canned>) -> Server {
        Server::with(Responder::Script(Mutex::new(VecDeque::from(script))))
    }

    /// Answers each request with `f(all requests so far, this one last)`.
    fn route(f: impl Fn(&[Recorded]) -> Canned + Send + Sync + 'static) -> Server {
        Server::with(Responder::Route(Box::new(f)))
    }

    fn with(responder: Responder) -> Server {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
        let base = format!("http://{}", listener.local_addr().expect("local addr"));
        let requests = Arc::new(Mutex::new(Vec::new()));
        let responder = Arc::new(responder);
        let reqs = Arc::clone(&requests);
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                let Ok(stream) = stream else { continue };
                let reqs = Arc::clone(&reqs);
                let responder = Arc::clone(&responder);
                std::thread::spawn(move || serve(stream, &reqs, &responder));
            }
        });
        Server { base, requests }
    }

    fn requests(&self) -> Vec<Recorded> {
        self.requests.lock().expect("lock").clone()
    }
}

fn serve(stream: TcpStream, reqs: &Mutex<Vec<Recorded>>, responder: &Responder) {
    let mut reader = BufReader::new(stream.try_clone().expect("clone stream"));
    let mut head = String::new();
    let mut request_line = String::new();
    if reader.read_line(&mut request_line).unwrap_or(0) == 0 {
        return;
    }
    head.push_str(&request_line);
    let mut headers = Vec::new();
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).unwrap_or(0) == 0 {
            return;
        }
        head.push_str(&line);
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':') {
            headers.push((k.trim().to_ascii_lowercase(), v.trim().to_string()));
        }
    }
    let len: usize = headers
        .iter()
        .find(|(k, _)| k == "content-length")
        .and_then(|(_, v)| v.parse().ok())
        .unwrap_or(0);
    let mut body = vec![0u8; len];
    if reader.read_exact(&mut body).is_err() {
        return;
    }
    let path = request_line.split_whitespace().nth(1).unwrap_or("").to_string();
    reqs.lock().expect("lock").push(Recorded {
        path,
        headers,
        body: serde_json::from_slice(&body).unwrap_or(Value::Null),
        raw_head: head,
    });
    let canned = match responder {
        Responder::Script(script) => {
            let mut s = script.lock().expect("lock");
            if s.len() > 1 {
                s.pop_front()
            } else {
                s.front().cloned()
            }
        }
        Responder::Route(f) => {
            let all = reqs.lock().expect("lock").clone();
            Some(f(&all))
        }
    };
    let Some(c) = canned else { return };
    std::thread::sleep(c.delay);
    let mut out = stream;
    let reason = match c.status {
        200 => "OK",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        _ => "Status",
    };
    let mut resp = format!(
        "HTTP/1.1 {} {reason}\r\ncontent-type: application/json\r\nconnection: close\r\n",
        c.status
    );
    for (k, v) in &c.headers {
        resp.push_str(&format!("{k}: {v}\r\n"));
    }
    match &c.body {
        Body::Full(b) => {
            resp.push_str(&format!("content-length: {}\r\n\r\n", b.len()));
            let _ = out.write_all(resp.as_bytes());
            let _ = out.write_all(b);
        }
        Body::Truncated(b, n) => {
            resp.push_str(&format!("content-length: {}\r\n\r\n", b.len()));
            let _ = out.write_all(resp.as_bytes());
            let _ = out.write_all(b.get(..*n).unwrap_or(b));
        }
        Body::UntilClose(b) => {
            resp.push_str("\r\n");
            let _ = out.write_all(resp.as_bytes());
            let _ = out.write_all(b);
        }
        Body::Hangup => {}
    }
    let _ = out.flush();
    let _ = out.shutdown(std::net::Shutdown::Both);
}

// ---------------------------------------------------------------------------------------------
// Replies modelled on the seed (section 4.1 microwave, section 4.2 beer).

fn seed_gap_reply() -> Value {
    json!({
        "missing_actions": ["turn-on-microwave"],
        "missing_preconditions": [{
            "action": "wait-finish",
            "atom": "microwave-on(microwave1)",
            "why": "There is no action to turn on the microwave, so..."
        }],
        "suggested_plan": [
            "move(robot1, kitchen-counter, microwave-loc)",
            "open-door(robot1, microwave1, microwave-loc)",
            "put-in(robot1, soup-bowl, microwave1, microwave-loc)",
            "turn-on-microwave(robot1, microwave1, microwave-loc)",
            "wait-finish(robot1, microwave1, soup-bowl, microwave-loc)",
            "take-out(robot1, soup-bowl, ...)",
            "close-door(robot1, microwave1, microwave-loc)"
        ],
        "rationale": "The main issue... is that there is no action..."
    })
}

fn full_gap_reply() -> Value {
    let mut v = seed_gap_reply();
    v["fixes"] = json!({"version": 1, "fixes": [{
        "kind": "add-action",
        "name": "turn-on-microwave",
        "parameters": [{"name": "?r", "type": "robot"}, {"name": "?m", "type": "microwave"}, {"name": "?l", "type": "location"}],
        "precondition": "(and (at ?r ?l) (microwave-at ?m ?l) (door-closed ?m))",
        "effect": "(and (microwave-on ?m))"
    }]});
    v
}

fn beer_review() -> Value {
    json!({"is_good": false, "feedback": [{
        "issue": "the fridge is left open",
        "literal": "(fridge-closed)",
        "reason": "food spoils and the compressor runs",
        "weight": 5
    }]})
}

fn beer_fixed_plan() -> Value {
    json!({"plan": [
        "(move robot table fridge)", "(open-fridge robot)", "(pick-up-beer robot beer-bottle)",
        "(close-fridge robot)", "(move robot fridge table)", "(pick-up-tool robot bottle-opener table)",
        "(open-bottle robot beer-bottle bottle-opener)", "(put-down robot beer-bottle table)"
    ]})
}

fn anthropic_envelope(input: &Value) -> Value {
    json!({
        "id": "msg_01", "type": "message", "role": "assistant", "model": "claude-sonnet-4-5-20250929",
        "content": [
            {"type": "text", "text": "Here is my analysis."},
            {"type": "tool_use", "id": "toolu_01", "name": "reply", "input": input}
        ],
        "stop_reason": "tool_use",
        "usage": {"input_tokens": 1234, "output_tokens": 321}
    })
}

fn openai_envelope(content: &str) -> Value {
    json!({
        "id": "chatcmpl-1", "object": "chat.completion", "model": "gpt-4o-mini-2024-07-18",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 900, "completion_tokens": 120, "total_tokens": 1020}
    })
}

// ---------------------------------------------------------------------------------------------
// Helpers.

fn fast_transport() -> TransportConfig {
    TransportConfig {
        connect_timeout: Duration::from_millis(500),
        timeout: Duration::from_secs(5),
        max_retries: 2,
        min_backoff: Duration::from_millis(5),
        max_backoff: Duration::from_millis(20),
        retry_after_cap: Duration::from_secs(3),
        max_reply_bytes: 1024 * 1024,
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Wire {
    Anthropic,
    OpenAi,
}

fn provider(wire: Wire, base: &str, t: TransportConfig, cancel: CancelToken) -> Box<dyn Provider> {
    match wire {
        Wire::Anthropic => Box::new(
            AnthropicProvider::new(
                AnthropicConfig {
                    base_url: base.into(),
                    api_key: Some(ApiKey::new(KEY)),
                    transport: t,
                    ..Default::default()
                },
                cancel,
            )
            .expect("anthropic provider"),
        ),
        Wire::OpenAi => Box::new(
            OpenAiProvider::new(
                OpenAiConfig {
                    base_url: format!("{base}/v1"),
                    api_key: Some(ApiKey::new(KEY)),
                    transport: t,
                    ..Default::default()
                },
                cancel,
            )
            .expect("openai provider"),
        ),
    }
}

/// The wire envelope carrying `reply` (a JSON value or raw model text).
fn envelope(wire: Wire, reply: &Value) -> Canned {
    match wire {
        Wire::Anthropic => ok_json(&anthropic_envelope(reply)),
        Wire::OpenAi => ok_json(&openai_envelope(&reply.to_string())),
    }
}

fn review_request() -> LlmRequest {
    prompt::render(
        Mode::ReviewCommonsense,
        &[
            ("domain", "(define (domain beer))"),
            ("problem", "(define (problem p))"),
            ("plan", "(open-fridge robot)"),
        ],
    )
    .expect("render review")
    .request()
}

fn gap_request() -> LlmRequest {
    prompt::render(
        Mode::GapAnalysisForDomain,
        &[
            ("domain", "(define (domain microwave))"),
            ("problem", "(define (problem soup))"),
            ("error", "UNSOLVABLE"),
            ("explanation", "no action adds (microwave-on ?m)"),
        ],
    )
    .expect("render gap")
    .request()
}

fn assert_no_key(what: &str, text: &str) {
    assert!(!text.contains(KEY), "{what} contains the API key");
    assert!(!text.contains("SECRET"), "{what} contains part of the API key");
}

// ---------------------------------------------------------------------------------------------
// Wire formats.

#[test]
fn anthropic_wire_format_and_seed_gap_reply() {
    let server = Server::start(vec![ok_json(&anthropic_envelope(&seed_gap_reply()))]);
    let p = provider(Wire::Anthropic, &server.base, fast_transport(), CancelToken::new());
    let req = gap_request();
    let (reply, log): (GapAnalysisReply, Vec<Exchange>) =
        complete_typed(p.as_ref(), &req, 2).expect("typed reply");

    let reqs = server.requests();
    assert_eq!(reqs.len(), 1);
    let r = &reqs[0];
    assert_eq!(r.path, "/v1/messages");
    assert_eq!(r.header("x-api-key"), Some(KEY));
    assert_eq!(r.header("anthropic-version"), Some("2023-06-01"));
    assert_eq!(r.header("content-type"), Some("application/json"));
    assert_eq!(r.body["model"], "claude-sonnet-4-5");
    assert!(r.body["max_tokens"].as_u64().is_some_and(|n| n > 0));
    assert_eq!(r.body["system"], Value::String(req.system.clone()));
    assert_eq!(r.body["messages"][0]["role"], "user");
    assert_eq!(r.body["messages"][0]["content"], Value::String(req.prompt.clone()));
    assert_eq!(r.body["tools"][0]["name"], "reply");
    assert_eq!(r.body["tools"][0]["input_schema"], GapAnalysisReply::schema());
    assert_eq!(r.body["tool_choice"], json!({"type": "tool", "name": "reply"}));

    // The seed's shape parses, but names the action only: the loop must follow up.
    assert_eq!(reply.missing_actions, vec!["turn-on-microwave"]);
    assert_eq!(reply.missing_preconditions[0].action, "wait-finish");
    assert!(reply.fixes.is_none());
    assert!(reply.needs_follow_up());
    assert!(reply.follow_up_prompt().contains("turn-on-microwave"));
    // The seed's suggested plan has a step that is not even a step.
    assert_eq!(normalize_step(&reply.suggested_plan[5]), None);

    assert_eq!(log.len(), 1);
    assert_eq!(log[0].mode, Mode::GapAnalysisForDomain);
    assert_eq!(log[0].prompt_sha, req.prompt_sha);
    assert_eq!(log[0].model, "claude-sonnet-4-5-20250929");
    assert_eq!(log[0].usage.map(|u| u.output_tokens), Some(321));
    assert!(log[0].error.is_none());
}

#[test]
fn anthropic_full_fix_set_parses_to_the_fix_model() {
    let server = Server::start(vec![ok_json(&anthropic_envelope(&full_gap_reply()))]);
    let p = provider(Wire::Anthropic, &server.base, fast_transport(), CancelToken::new());
    let (reply, _) =
        complete_typed::<GapAnalysisReply>(p.as_ref(), &gap_request(), 1).expect("reply");
    assert!(!reply.needs_follow_up());
    let fixes = reply.fixes.expect("fixes");
    assert_eq!(fixes.version, 1);
    match &fixes.fixes[0] {
        Fix::AddAction { name, parameters, effect, .. } => {
            assert_eq!(name, "turn-on-microwave");
            assert_eq!(parameters.len(), 3);
            assert_eq!(parameters[1].ty, "microwave");
            assert_eq!(effect, "(and (microwave-on ?m))");
        }
        other => panic!("expected add-action, got {other:?}"),
    }
}

#[test]
fn anthropic_json_text_mode_tolerates_fence_and_prose() {
    let text =
        format!("Sure. Here is the review:\n```json\n{}\n```\nHope this helps.", beer_review());
    let env = json!({"model": "m", "content": [{"type": "text", "text": text}], "stop_reason": "end_turn"});
    let server = Server::start(vec![ok_json(&env)]);
    let cfg = AnthropicConfig {
        base_url: server.base.clone(),
        api_key: Some(ApiKey::new(KEY)),
        structured: cogent::llm::anthropic::Structured::JsonText,
        transport: fast_transport(),
        ..Default::default()
    };
    let p = AnthropicProvider::new(cfg, CancelToken::new()).expect("provider");
    let (reply, _) = complete_typed::<ReviewReply>(&p, &review_request(), 1).expect("reply");
    assert!(!reply.is_good);
    assert_eq!(reply.feedback[0].literal, "(fridge-closed)");
    let r = &server.requests()[0];
    assert!(r.body.get("tools").is_none());
    assert!(
        r.body["system"].as_str().is_some_and(|s| s.contains("\"is_good\"")),
        "schema is in the system prompt"
    );
}

#[test]
fn anthropic_requires_a_key() {
    let r = AnthropicProvider::new(AnthropicConfig::default(), CancelToken::new());
    assert!(matches!(r, Err(LlmError::MissingKey { ref var, .. }) if var == "ANTHROPIC_API_KEY"));
    let cfg = AnthropicConfig { api_key: Some(ApiKey::new(KEY)), ..Default::default() };
    let p = AnthropicProvider::new(cfg, CancelToken::new()).expect("provider");
    assert_no_key("AnthropicProvider Debug", &format!("{p:?}"));
    let cfg = OpenAiConfig { api_key: Some(ApiKey::new(KEY)), ..Default::default() };
    let p = OpenAiProvider::new(cfg, CancelToken::new()).expect("provider");
    assert_no_key("OpenAiProvider Debug", &format!("{p:?}"));
}

#[test]
fn openai_wire_format_and_beer_review() {
    let server = Server::start(vec![ok_json(&openai_envelope(&beer_review().to_string()))]);
    let p = provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new());
    let req = review_request();
    let (reply, log) = complete_typed::<ReviewReply>(p.as_ref(), &req, 1).expect("reply");
    let r = &server.requests()[0];
    assert_eq!(r.path, "/v1/chat/completions");
    assert_eq!(r.header("authorization").map(str::to_string), Some(format!("Bearer {KEY}")));
    assert_eq!(r.header("content-type"), Some("application/json"));
    assert!(r.header("x-api-key").is_none());
    assert_eq!(r.body["model"], "gpt-4o-mini");
    assert_eq!(r.body["messages"][0], json!({"role": "system", "content": req.system}));
    assert_eq!(r.body["messages"][1], json!({"role": "user", "content": req.prompt}));
    assert_eq!(r.body["response_format"]["type"], "json_schema");
    assert_eq!(r.body["response_format"]["json_schema"]["name"], "review_commonsense");
    assert_eq!(r.body["response_format"]["json_schema"]["strict"], true);
    assert_eq!(r.body["response_format"]["json_schema"]["schema"], ReviewReply::schema());
    assert_eq!(reply.feedback[0].weight, Some(5));
    assert_eq!(log[0].usage.map(|u| (u.input_tokens, u.output_tokens)), Some((900, 120)));
    assert_eq!(log[0].model, "gpt-4o-mini-2024-07-18");
}

#[test]
fn openai_without_key_sends_no_authorization() {
    let server = Server::start(vec![ok_json(&openai_envelope(&beer_fixed_plan().to_string()))]);
    let cfg = OpenAiConfig {
        base_url: format!("{}/v1", server.base),
        transport: fast_transport(),
        ..Default::default()
    };
    let p = OpenAiProvider::new(cfg, CancelToken::new()).expect("provider");
    let req = prompt::render(
        Mode::GenerateFixedPlan,
        &[("domain", "d"), ("problem", "p"), ("plan", "(a)"), ("feedback", "(fridge-closed)")],
    )
    .expect("render")
    .request();
    let (reply, _) = complete_typed::<FixedPlanReply>(&p, &req, 1).expect("reply");
    let plan = reply.plan().expect("the plan parses");
    assert_eq!(plan.len(), 8);
    assert_eq!(plan[3].to_string(), "(close-fridge robot)");
    assert!(server.requests()[0].header("authorization").is_none());
}

#[test]
fn openai_falls_back_when_json_schema_is_refused() {
    let refusal = r#"{"error":{"message":"Invalid parameter: 'response_format' of type 'json_schema' is not supported with this model."}}"#;
    let server = Server::start(vec![
        status(400, refusal),
        status(400, r#"{"error":"response_format json_object unsupported"}"#),
        ok_json(&openai_envelope(&format!(
            "The goal atoms: {}",
            json!({"atoms": ["(on-table beer-bottle)"]})
        ))),
    ]);
    let cfg = OpenAiConfig {
        base_url: format!("{}/v1", server.base),
        transport: fast_transport(),
        ..Default::default()
    };
    let p = OpenAiProvider::new(cfg, CancelToken::new()).expect("provider");
    let req = prompt::render(
        Mode::ParseGoal,
        &[("domain", "d"), ("objects", "beer-bottle"), ("goal_text", "beer on the table")],
    )
    .expect("render")
    .request();
    let (reply, _) = complete_typed::<ParseGoalReply>(&p, &req, 1).expect("reply");
    assert_eq!(reply.atoms, vec!["(on-table beer-bottle)"]);
    let reqs = server.requests();
    assert_eq!(reqs.len(), 3);
    assert_eq!(reqs[0].body["response_format"]["type"], "json_schema");
    assert_eq!(reqs[1].body["response_format"]["type"], "json_object");
    assert!(reqs[2].body.get("response_format").is_none());
    assert!(reqs[2].body["messages"][0]["content"]
        .as_str()
        .is_some_and(|s| s.contains("\"atoms\"")));
    assert_eq!(p.structured(), openai::Structured::Plain, "the working level is remembered");
}

// ---------------------------------------------------------------------------------------------
// The fault matrix, for both wire formats.

/// Compared with the outcome through `Debug` (so the status code counts).
#[derive(Debug)]
#[allow(dead_code)]
enum Expect {
    Ok,
    Connect,
    Request,
    Timeout,
    Status(u16),
    Protocol,
    TooLarge,
    Body,
    InvalidReply,
}

fn classify(r: &Result<ReviewReply, LlmError>) -> String {
    match r {
        Ok(_) => "Ok".into(),
        Err(LlmError::Transport(TransportError::Connect { .. })) => "Connect".into(),
        Err(LlmError::Transport(TransportError::Request { .. })) => "Request".into(),
        Err(LlmError::Transport(TransportError::Timeout { .. })) => "Timeout".into(),
        Err(LlmError::Transport(TransportError::Status { status, .. })) => {
            format!("Status({status})")
        }
        Err(LlmError::Transport(TransportError::TooLarge { .. })) => "TooLarge".into(),
        Err(LlmError::Transport(TransportError::Body { .. })) => "Body".into(),
        Err(LlmError::Protocol { .. }) => "Protocol".into(),
        Err(LlmError::InvalidReply { .. }) => "InvalidReply".into(),
        Err(e) => format!("other: {e}"),
    }
}

struct Case {
    name: &'static str,
    script: fn(Wire) -> Vec<Canned>,
    expect: Expect,
    /// Requests the server must have seen (a range: a timed-out request may still be unread
    /// by the server when the client gives up).
    requests: (usize, usize),
    /// Exchanges in the log.
    exchanges: usize,
    /// Lower bound on elapsed time (retry-after honoured).
    at_least: Duration,
}

fn big_body() -> Vec<u8> {
    let filler = "x".repeat(5 * 1024 * 1024);
    json!({"content": [{"type": "text", "text": filler}], "choices": []}).to_string().into_bytes()
}

fn cases() -> Vec<Case> {
    let z = Duration::ZERO;
    vec![
        Case {
            name: "ok",
            script: |w| vec![envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "429 with retry-after, then ok",
            script: |w| {
                vec![
                    with_header(status(429, "slow down"), "retry-after", "1"),
                    envelope(w, &beer_review()),
                ]
            },
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: Duration::from_millis(950),
        },
        Case {
            name: "429 with an HTTP-date retry-after beyond the cap, then ok",
            script: |w| {
                let later = chrono::Utc::now() + chrono::Duration::seconds(3600);
                let date = later.format("%a, %d %b %Y %H:%M:%S GMT").to_string();
                vec![
                    with_header(status(429, "slow down"), "retry-after", &date),
                    envelope(w, &beer_review()),
                ]
            },
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: Duration::from_millis(2900),
        },
        Case {
            name: "429 without retry-after, then ok",
            script: |w| vec![status(429, "{}"), envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "429 forever",
            script: |_| vec![status(429, "{}")],
            expect: Expect::Status(429),
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "500, then ok",
            script: |w| vec![status(500, "boom"), envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "500 forever",
            script: |_| vec![status(500, "boom")],
            expect: Expect::Status(500),
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "503, 503, then ok",
            script: |w| vec![status(503, ""), status(503, ""), envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "503 forever",
            script: |_| vec![status(503, "")],
            expect: Expect::Status(503),
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "400 is not retried",
            script: |_| vec![status(400, "bad request")],
            expect: Expect::Status(400),
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "401 is not retried",
            script: |_| vec![status(401, "no key")],
            expect: Expect::Status(401),
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "malformed envelope",
            script: |_| vec![status(200, "{\"content\": [oops")],
            expect: Expect::Protocol,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "empty body",
            script: |_| vec![status(200, "")],
            expect: Expect::Protocol,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "truncated body, then ok",
            script: |w| {
                let Canned { body: Body::Full(b), .. } = envelope(w, &beer_review()) else {
                    unreachable!()
                };
                let n = b.len() / 2;
                vec![raw(200, Body::Truncated(b, n)), envelope(w, &beer_review())]
            },
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "truncated body without a length, then ok",
            script: |w| {
                let Canned { body: Body::Full(b), .. } = envelope(w, &beer_review()) else {
                    unreachable!()
                };
                let n = b.len() / 2;
                vec![raw(200, Body::UntilClose(b[..n].to_vec())), envelope(w, &beer_review())]
            },
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "truncated body forever",
            script: |w| {
                let Canned { body: Body::Full(b), .. } = envelope(w, &beer_review()) else {
                    unreachable!()
                };
                let n = b.len() / 3;
                vec![raw(200, Body::Truncated(b, n))]
            },
            expect: Expect::Body,
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "hang-up without a response",
            script: |_| vec![raw(200, Body::Hangup)],
            expect: Expect::Request,
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "model reply is truncated JSON (retried with the error)",
            script: |w| match w {
                Wire::Anthropic => vec![ok_json(
                    &json!({"model": "m", "content": [{"type": "text", "text": "{\"is_good\": false, \"feedback\": [{\"issue\""}]}),
                )],
                Wire::OpenAi => vec![ok_json(&openai_envelope(
                    "{\"is_good\": false, \"feedback\": [{\"issue\"",
                ))],
            },
            expect: Expect::InvalidReply,
            requests: (3, 3),
            exchanges: 3,
            at_least: z,
        },
        Case {
            name: "valid JSON of the wrong schema, three times",
            script: |w| vec![envelope(w, &json!({"verdict": "fine", "notes": []}))],
            expect: Expect::InvalidReply,
            requests: (3, 3),
            exchanges: 3,
            at_least: z,
        },
        Case {
            name: "wrong schema, then right",
            script: |w| vec![envelope(w, &json!({"is_good": "yes"})), envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 2,
            at_least: z,
        },
        Case {
            name: "several-MB reply with content-length",
            script: |_| vec![raw(200, Body::Full(big_body()))],
            expect: Expect::TooLarge,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "several-MB reply without content-length",
            script: |_| vec![raw(200, Body::UntilClose(big_body()))],
            expect: Expect::TooLarge,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "timeout",
            script: |w| {
                let mut c = envelope(w, &beer_review());
                c.delay = Duration::from_millis(1500);
                vec![c]
            },
            expect: Expect::Timeout,
            requests: (1, 2),
            exchanges: 1,
            at_least: z,
        },
    ]
}

#[test]
fn fault_matrix_both_wire_formats() {
    let mut failures = Vec::new();
    let mut threads = Vec::new();
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        for case in cases() {
            threads.push(std::thread::spawn(move || {
                let server = Server::start((case.script)(wire));
                let mut t = fast_transport();
                if case.name == "timeout" {
                    t.timeout = Duration::from_millis(400);
                    t.max_retries = 1;
                }
                let p = provider(wire, &server.base, t, CancelToken::new());
                let mut log = Vec::new();
                let started = Instant::now();
                let r = complete_typed_logged::<ReviewReply, _>(
                    p.as_ref(),
                    &review_request(),
                    3,
                    |_| Ok(()),
                    &mut log,
                );
                let elapsed = started.elapsed();
                let got = classify(&r);
                let mut problems = Vec::new();
                if got != format!("{:?}", case.expect) {
                    problems.push(format!(
                        "outcome {got}, expected {:?} ({:?})",
                        case.expect,
                        r.as_ref().err().map(|e| e.to_string())
                    ));
                }
                let n = server.requests().len();
                if n < case.requests.0 || n > case.requests.1 {
                    problems.push(format!("{n} requests, expected {:?}", case.requests));
                }
                // Attempts as the transport counted them (exact, unlike the server's count).
                let attempts = match &r {
                    Err(LlmError::Transport(
                        TransportError::Connect { attempts, .. }
                        | TransportError::Request { attempts, .. }
                        | TransportError::Timeout { attempts, .. }
                        | TransportError::Status { attempts, .. }
                        | TransportError::Body { attempts, .. },
                    )) => Some(*attempts as usize),
                    _ => None,
                };
                if let Some(a) = attempts {
                    if a != case.requests.1 {
                        problems.push(format!("{a} attempts, expected {}", case.requests.1));
                    }
                }
                if log.len() != case.exchanges {
                    problems.push(format!("{} exchanges, expected {}", log.len(), case.exchanges));
                }
                if elapsed < case.at_least {
                    problems
                        .push(format!("took {elapsed:?}, expected at least {:?}", case.at_least));
                }
                // Generous: the machine may be loaded; an uncapped retry-after (3600 s) or an
                // unbounded retry loop still shows.
                if elapsed > case.at_least + Duration::from_secs(15) {
                    problems.push(format!("took {elapsed:?}: retries are not bounded"));
                }
                // The log is intact: numbered attempts, an error on every failed one, the
                // reply on every answered one, and no key anywhere.
                for (i, ex) in log.iter().enumerate() {
                    if ex.attempt as usize != i + 1 {
                        problems.push(format!("exchange {i} has attempt {}", ex.attempt));
                    }
                }
                if r.is_err() && log.last().is_some_and(|ex| ex.error.is_none()) {
                    problems.push("the failed exchange records no error".into());
                }
                let log_text = serde_json::to_string(&log).unwrap_or_default();
                if log_text.contains(KEY) {
                    problems.push("the exchange log contains the key".into());
                }
                if let Err(e) = &r {
                    if format!("{e} {e:?}").contains(KEY) {
                        problems.push("the error contains the key".into());
                    }
                    if e.to_string().len() > 2000 {
                        problems.push(format!(
                            "the error message is {} bytes long",
                            e.to_string().len()
                        ));
                    }
                }
                (wire, case.name, problems)
            }));
        }
    }
    for t in threads {
        let (wire, name, problems) = t.join().expect("case thread");
        for p in problems {
            failures.push(format!("{wire:?} / {name}: {p}"));
        }
    }
    assert!(failures.is_empty(), "fault matrix failures:\n{}", failures.join("\n"));
}

#[test]
fn connection_refused_is_retried_then_reported() {
    // Bind and drop: nothing listens on the port any more.
    let port = TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).expect("bind").port();
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let p = provider(
            wire,
            &format!("http://127.0.0.1:{port}"),
            fast_transport(),
            CancelToken::new(),
        );
        let mut log = Vec::new();
        let r = complete_typed_logged::<ReviewReply, _>(
            p.as_ref(),
            &review_request(),
            3,
            |_| Ok(()),
            &mut log,
        );
        match r {
            Err(LlmError::Transport(TransportError::Connect { attempts, ref url, .. })) => {
                assert_eq!(attempts, 3, "{wire:?}: 1 attempt + 2 retries");
                assert!(url.starts_with("http://127.0.0.1:"));
            }
            other => panic!("{wire:?}: expected a connect error, got {other:?}"),
        }
        assert_eq!(log.len(), 1);
        assert!(log[0].error.as_deref().is_some_and(|e| e.contains("cannot connect")));
    }
}

#[test]
fn wrong_schema_retry_sends_the_validation_error_back() {
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let server = Server::start(vec![
            envelope(wire, &json!({"is_good": false, "feedback": []})),
            envelope(wire, &beer_review()),
        ]);
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let req = review_request();
        let (reply, log) =
            complete_typed::<ReviewReply>(p.as_ref(), &req, 3).expect("second attempt is valid");
        assert!(!reply.is_good);
        assert_eq!(log.len(), 2);
        assert!(log[0].error.as_deref().is_some_and(|e| e.contains("feedback is empty")));
        assert_ne!(log[1].prompt_sha, req.prompt_sha, "the retry is a different prompt");
        let second = &server.requests()[1];
        let user = match wire {
            Wire::Anthropic => second.body["messages"][0]["content"].as_str().map(str::to_string),
            Wire::OpenAi => second.body["messages"][1]["content"].as_str().map(str::to_string),
        }
        .expect("user prompt");
        assert!(user.starts_with(&req.prompt));
        assert!(user.contains("previous reply was rejected"));
        assert!(user.contains("Previous reply:"));
        assert!(user.contains("feedback is empty"));
    }
}

#[test]
fn hallucinated_action_names_are_rejected_by_the_caller_check_and_retried() {
    let known = [
        "move",
        "open-fridge",
        "close-fridge",
        "pick-up-beer",
        "pick-up-tool",
        "open-bottle",
        "put-down",
    ];
    let check = |r: &FixedPlanReply| {
        for s in r.plan().map_err(|e| e.to_string())?.iter() {
            let name = &s.action;
            if !known.contains(&name.as_str()) {
                return Err(format!(
                    "unknown action {name:?}; the domain's actions are {}",
                    known.join(", ")
                ));
            }
        }
        Ok(())
    };
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let bad = json!({"plan": ["(teleport robot fridge)", "(pick-up-beer robot beer-bottle)"]});
        let server = Server::start(vec![envelope(wire, &bad), envelope(wire, &bad)]);
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let mut log = Vec::new();
        let req = prompt::render(
            Mode::GenerateFixedPlan,
            &[("domain", "d"), ("problem", "p"), ("plan", "(a)"), ("feedback", "f")],
        )
        .expect("render")
        .request();
        let r = complete_typed_logged(p.as_ref(), &req, 2, check, &mut log);
        match r {
            Err(LlmError::InvalidReply {
                attempts: 2,
                last: ReplyError::Rejected { what },
                ..
            }) => {
                assert!(what.contains("teleport"))
            }
            other => panic!("{wire:?}: expected a rejected reply, got {other:?}"),
        }
        assert_eq!(log.len(), 2);
        assert!(log.iter().all(|e| e.error.as_deref().is_some_and(|m| m.contains("teleport"))));

        let server = Server::start(vec![envelope(wire, &bad), envelope(wire, &beer_fixed_plan())]);
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let mut log = Vec::new();
        let ok = complete_typed_logged(p.as_ref(), &req, 2, check, &mut log)
            .expect("second reply passes");
        assert_eq!(ok.plan.len(), 8);
        assert_eq!(log.len(), 2);
    }
}

#[test]
fn cancellation_stops_a_backoff_sleep_and_a_request_in_flight() {
    let slow = {
        let mut c = ok_json(&json!({}));
        c.delay = Duration::from_secs(30);
        c
    };
    let cases = [
        ("backoff sleep", with_header(status(429, "{}"), "retry-after", "30")),
        ("in flight", slow),
    ];
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        for (what, canned) in cases.iter().cloned() {
            let server = Server::start(vec![canned]);
            let mut t = fast_transport();
            t.retry_after_cap = Duration::from_secs(30);
            t.connect_timeout = Duration::from_secs(5);
            t.timeout = Duration::from_secs(60);
            let cancel = CancelToken::new();
            let p = provider(wire, &server.base, t, cancel.clone());
            let c2 = cancel.clone();
            let seen = Arc::clone(&server.requests);
            // Cancel once the first attempt has reached the server.
            std::thread::spawn(move || {
                while seen.lock().map_or(0, |r| r.len()) == 0 {
                    std::thread::sleep(Duration::from_millis(5));
                }
                std::thread::sleep(Duration::from_millis(100));
                c2.cancel();
            });
            let started = Instant::now();
            let r = p.complete(&review_request());
            assert!(
                matches!(r, Err(LlmError::Transport(TransportError::Cancelled))),
                "{wire:?} / {what}: {r:?}"
            );
            assert!(
                started.elapsed() < Duration::from_secs(3),
                "{wire:?} / {what}: cancel took {:?}",
                started.elapsed()
            );
            assert_eq!(
                server.requests().len(),
                1,
                "{wire:?} / {what}: no attempt after cancellation"
            );
            // A cancelled flag refuses the next request outright until reset.
            assert!(matches!(
                p.complete(&review_request()),
                Err(LlmError::Transport(TransportError::Cancelled))
            ));
        }
    }
}

#[test]
fn a_linked_search_token_cancels_requests() {
    let token = CancelToken::new();
    let flag = token.clone();
    assert!(!flag.is_cancelled());
    let server = Server::start(vec![with_header(status(429, "{}"), "retry-after", "30")]);
    let mut t = fast_transport();
    t.retry_after_cap = Duration::from_secs(30);
    let p = provider(Wire::OpenAi, &server.base, t, flag.clone());
    let seen = Arc::clone(&server.requests);
    let tk = token.clone();
    std::thread::spawn(move || {
        while seen.lock().map_or(0, |r| r.len()) == 0 {
            std::thread::sleep(Duration::from_millis(5));
        }
        tk.cancel();
    });
    let started = Instant::now();
    let r = p.complete(&review_request());
    assert!(matches!(r, Err(LlmError::Transport(TransportError::Cancelled))), "{r:?}");
    assert!(started.elapsed() < Duration::from_secs(3));
    assert!(flag.is_cancelled());
    // And the other way: cancelling the provider's clone stops the search too.
    let token2 = CancelToken::new();
    token2.clone().cancel();
    assert!(token2.is_cancelled());
}

#[test]
fn cut_off_replies_are_reported() {
    let a = json!({"model": "m", "content": [{"type": "tool_use", "name": "reply", "input": {}}], "stop_reason": "max_tokens"});
    let server = Server::start(vec![ok_json(&a)]);
    let p = provider(Wire::Anthropic, &server.base, fast_transport(), CancelToken::new());
    assert!(matches!(p.complete(&review_request()), Err(LlmError::CutOff { .. })));
    let o = json!({"model": "m", "choices": [{"message": {"role": "assistant", "content": "{\"is_go"}, "finish_reason": "length"}]});
    let server = Server::start(vec![ok_json(&o)]);
    let p = provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new());
    assert!(matches!(p.complete(&review_request()), Err(LlmError::CutOff { .. })));
}

// ---------------------------------------------------------------------------------------------
// Threads: a plain thread and spawn_blocking inside tokio apps.

#[test]
fn works_from_plain_threads_and_spawn_blocking() {
    let server = Server::start(vec![ok_json(&openai_envelope(&beer_review().to_string()))]);
    let p: Arc<dyn Provider> =
        Arc::from(provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new()));

    let p1 = Arc::clone(&p);
    let plain = std::thread::spawn(move || {
        complete_typed::<ReviewReply>(p1.as_ref(), &review_request(), 1).map(|r| r.0.is_good)
    });
    assert!(!plain.join().expect("thread").expect("reply"));

    for multi in [true, false] {
        let rt = if multi {
            tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build()
        } else {
            tokio::runtime::Builder::new_current_thread().enable_all().build()
        }
        .expect("runtime");
        let p2 = Arc::clone(&p);
        let base = server.base.clone();
        let (shared, fresh) = rt.block_on(async move {
            let shared = tokio::task::spawn_blocking(move || {
                complete_typed::<ReviewReply>(p2.as_ref(), &review_request(), 1)
                    .map(|r| r.0.feedback.len())
            })
            .await
            .expect("join");
            // A provider built, used and dropped inside spawn_blocking.
            let fresh = tokio::task::spawn_blocking(move || {
                let p = provider(Wire::OpenAi, &base, fast_transport(), CancelToken::new());
                complete_typed::<ReviewReply>(p.as_ref(), &review_request(), 1)
                    .map(|r| r.0.feedback.len())
            })
            .await
            .expect("join");
            (shared, fresh)
        });
        assert_eq!(shared.expect("shared provider"), 1, "multi={multi}");
        assert_eq!(fresh.expect("fresh provider"), 1, "multi={multi}");
    }
    assert_eq!(server.requests().len(), 5);
}

// ---------------------------------------------------------------------------------------------
// Reply parsing.

#[test]
fn parse_reply_table() {
    let review = beer_review().to_string();
    let cases: Vec<(String, Result<(), &str>)> = vec![
        (review.clone(), Ok(())),
        (format!("  \n{review}\n"), Ok(())),
        (format!("```json\n{review}\n```"), Ok(())),
        (format!("```\n{review}\n```"), Ok(())),
        (format!("I found one issue.\n\n{review}\n\nLet me know."), Ok(())),
        (format!("Answer: ```json {review} ``` done"), Ok(())),
        (String::new(), Err("empty")),
        ("   ".into(), Err("empty")),
        ("The plan is fine.".into(), Err("no JSON")),
        ("{\"is_good\": true, \"feedback\": [".into(), Err("truncated")),
        ("{\"is_good\": true,, }".into(), Err("not well-formed")),
        ("{\"is_good\": true}".into(), Err("missing field `feedback`")),
        (
            "{\"is_good\": true, \"feedback\": [], \"extra\": 1}".into(),
            Err("unknown field `extra`"),
        ),
        ("{\"is_good\": \"yes\", \"feedback\": []}".into(), Err("invalid type")),
        ("[1, 2]".into(), Err("no JSON")),
    ];
    for (text, expected) in cases {
        let got = parse_reply::<ReviewReply>(&text);
        match (expected, got) {
            (Ok(()), Ok(r)) => assert_eq!(r.feedback[0].literal, "(fridge-closed)", "{text}"),
            (Err(want), Err(e)) => {
                assert!(e.to_string().contains(want), "{text:?}: {e} should mention {want:?}")
            }
            (want, got) => panic!("{text:?}: expected {want:?}, got {got:?}"),
        }
    }
}

#[test]
fn reply_validation_table() {
    let invalid: Vec<(Mode, Value, &str)> = vec![
        (Mode::ReviewCommonsense, json!({"is_good": false, "feedback": []}), "feedback is empty"),
        (
            Mode::ReviewCommonsense,
            json!({"is_good": false, "feedback": [{"issue": "i", "literal": "fridge-closed", "reason": "r", "weight": null}]}),
            "not a parenthesised",
        ),
        (
            Mode::ReviewCommonsense,
            json!({"is_good": false, "feedback": [{"issue": "i", "literal": "(c)", "reason": "r", "weight": 0}]}),
            "positive",
        ),
        (Mode::GenerateFixedPlan, json!({"plan": []}), "plan is empty"),
        (
            Mode::GenerateFixedPlan,
            json!({"plan": ["take-out(robot1, soup-bowl, ...)"]}),
            "not a plan step",
        ),
        (Mode::ParseGoal, json!({"atoms": []}), "atoms is empty"),
        (Mode::ParseGoal, json!({"atoms": ["on-table beer"]}), "not a parenthesised"),
        (Mode::SuggestSubgoals, json!({"subgoals": [], "preconditions": []}), "both"),
        (
            Mode::GapAnalysisForDomain,
            {
                let mut v = full_gap_reply();
                v["fixes"]["version"] = json!(2);
                v
            },
            "version",
        ),
        (
            Mode::GapAnalysisForDomain,
            {
                let mut v = full_gap_reply();
                v["fixes"]["fixes"][0]["parameters"][0]["name"] = json!("r");
                v
            },
            "must start with '?'",
        ),
    ];
    for (mode, v, want) in invalid {
        let text = v.to_string();
        let err = match mode {
            Mode::ReviewCommonsense => parse_reply::<ReviewReply>(&text).map(|r| r.validate()),
            Mode::GenerateFixedPlan => parse_reply::<FixedPlanReply>(&text).map(|r| r.validate()),
            Mode::GapAnalysisForDomain => {
                parse_reply::<GapAnalysisReply>(&text).map(|r| r.validate())
            }
            Mode::ParseGoal => parse_reply::<ParseGoalReply>(&text).map(|r| r.validate()),
            Mode::SuggestSubgoals => parse_reply::<SubgoalsReply>(&text).map(|r| r.validate()),
            Mode::PerceiveScene => {
                parse_reply::<cogent::llm::PerceiveSceneReply>(&text).map(|r| r.validate())
            }
        };
        match err {
            Ok(Err(msg)) => assert!(msg.contains(want), "{mode}: {msg} should mention {want:?}"),
            other => panic!("{mode}: {text} should parse and fail validation, got {other:?}"),
        }
    }
    let good = json!({"subgoals": ["(inspected cube-a)"], "preconditions": [{"action": "place", "literal": "(inspected ?c)", "reason": "r"}]});
    assert_eq!(parse_reply::<SubgoalsReply>(&good.to_string()).map(|r| r.validate()), Ok(Ok(())));
}

/// Every schema is strict-mode shaped: objects list all properties as required and forbid more.
#[test]
fn schemas_are_strict_mode_shaped() {
    fn walk(v: &Value, path: &str, problems: &mut Vec<String>) {
        match v {
            Value::Object(m) => {
                if m.get("type") == Some(&json!("object")) {
                    let props: Vec<&String> = m
                        .get("properties")
                        .and_then(Value::as_object)
                        .map(|p| p.keys().collect())
                        .unwrap_or_default();
                    let req: Vec<&str> = m
                        .get("required")
                        .and_then(Value::as_array)
                        .map(|r| r.iter().filter_map(Value::as_str).collect())
                        .unwrap_or_default();
                    if props.iter().any(|p| !req.contains(&p.as_str())) {
                        problems.push(format!("{path}: not every property is required"));
                    }
                    if m.get("additionalProperties") != Some(&json!(false)) {
                        problems.push(format!("{path}: additionalProperties is not false"));
                    }
                }
                for (k, c) in m {
                    walk(c, &format!("{path}.{k}"), problems);
                }
            }
            Value::Array(a) => {
                a.iter().enumerate().for_each(|(i, c)| walk(c, &format!("{path}[{i}]"), problems))
            }
            _ => {}
        }
    }
    for &mode in Mode::ALL {
        let mut problems = Vec::new();
        walk(&mode.schema(), mode.name(), &mut problems);
        assert!(problems.is_empty(), "{problems:?}");
        assert_eq!(mode.schema()["type"], "object");
    }
}

// ---------------------------------------------------------------------------------------------
// Prompts and modes.

#[test]
fn modes_have_names_and_round_trip() {
    for &m in Mode::ALL {
        assert_eq!(Mode::from_name(m.name()), Some(m));
        assert_eq!(Mode::from_name(m.snake_name()), Some(m));
        assert_eq!(m.name().parse::<Mode>().ok(), Some(m));
        assert_eq!(m.to_string(), m.name());
        assert_eq!(serde_json::to_value(m).ok(), Some(Value::String(m.name().into())));
    }
    assert_eq!(Mode::from_name("nonsense"), None);
}

fn vars_for(mode: Mode) -> Vec<(&'static str, &'static str)> {
    if mode == Mode::PerceiveScene {
        return vec![
            ("predicates", "- `(on-platform ?c - cube ?p - platform)`"),
            ("types", "`cube`, `platform`"),
            ("objects", "cube-a - cube platform-a - platform"),
            ("image_size", "512x384"),
        ];
    }
    let common = if mode == Mode::ParseGoal {
        vec![("domain", "(define (domain d))")]
    } else {
        vec![("domain", "(define (domain d))"), ("problem", "(define (problem p))")]
    };
    let extra: Vec<(&str, &str)> = match mode {
        Mode::ReviewCommonsense => vec![("plan", "(open-fridge robot)")],
        Mode::GenerateFixedPlan => {
            vec![("plan", "(open-fridge robot)"), ("feedback", "(fridge-closed)")]
        }
        Mode::GapAnalysisForDomain => {
            vec![("error", "UNSOLVABLE"), ("explanation", "nothing adds (microwave-on ?m)")]
        }
        Mode::ParseGoal => {
            vec![("objects", "beer-bottle - bottle"), ("goal_text", "put the beer on the table")]
        }
        Mode::SuggestSubgoals => vec![("status", "node budget exhausted after 275407 expansions")],
        Mode::PerceiveScene => Vec::new(),
    };
    common.into_iter().chain(extra).collect()
}

#[test]
fn builtin_prompts_render_with_their_variables() {
    for &mode in Mode::ALL {
        let vars = vars_for(mode);
        let r = prompt::render(mode, &vars).unwrap_or_else(|e| panic!("{mode}: {e}"));
        assert!(!r.system.is_empty(), "{mode}: empty system prompt");
        assert!(!r.prompt.contains("{{"), "{mode}: placeholder left: {}", r.prompt);
        assert!(!r.system.contains("{{"), "{mode}: placeholder left in system");
        for (_, v) in &vars {
            assert!(r.prompt.contains(v), "{mode}: {v:?} not in the prompt");
        }
        assert_eq!(r.prompt_sha.len(), 64);
        // Each required variable really is required.
        for skip in 0..vars.len() {
            let fewer: Vec<_> =
                vars.iter().enumerate().filter(|(i, _)| *i != skip).map(|(_, v)| *v).collect();
            assert!(
                prompt::render(mode, &fewer).is_err(),
                "{mode}: {:?} is not required",
                vars[skip].0
            );
        }
    }
    let gap = prompt::render(Mode::GapAnalysisForDomain, &vars_for(Mode::GapAnalysisForDomain))
        .expect("gap");
    for needle in ["add-action", "parameters", "precondition", "effect", "\"version\": 1"] {
        assert!(gap.system.contains(needle), "the gap prompt does not ask for {needle}");
    }
}

#[test]
fn prompts_dir_overrides_without_recompiling() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("parse_goal.md"),
        "<!-- system -->\nS {{domain}}\n<!-- user -->\nGoal: {{goal_text}}\n",
    )
    .expect("write");
    let set = PromptSet::with_dir(dir.path());
    let r = set.render(Mode::ParseGoal, &[("domain", "D"), ("goal_text", "beer")]).expect("render");
    assert_eq!((r.system.as_str(), r.prompt.as_str()), ("S D", "Goal: beer"));
    let builtin = prompt::render(Mode::ParseGoal, &vars_for(Mode::ParseGoal)).expect("builtin");
    assert_ne!(r.template_sha, builtin.template_sha);
    // Modes without a file there fall back to the built-in template.
    let review =
        set.render(Mode::ReviewCommonsense, &vars_for(Mode::ReviewCommonsense)).expect("fallback");
    assert_eq!(
        review.template_sha,
        prompt::render(Mode::ReviewCommonsense, &vars_for(Mode::ReviewCommonsense))
            .expect("b")
            .template_sha
    );
    std::fs::write(dir.path().join("suggest_subgoals.md"), "no sections").expect("write");
    assert!(set.render(Mode::SuggestSubgoals, &[]).is_err());
}

// ---------------------------------------------------------------------------------------------
// Configuration.

#[test]
fn config_file_and_environment() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("config.toml");
    std::fs::write(
        &path,
        "provider = \"openai\"\nmax_attempts = 4\n[openai]\nmodel = \"llama3.1\"\nbase_url = \"http://127.0.0.1:11434/v1\"\nstructured = \"json-object\"\n\
         [anthropic]\napi_key = \"from-file-key\"\n[transport]\ntimeout_secs = 7.5\nmax_retries = 5\nmax_reply_bytes = 1000\n",
    )
    .expect("write");
    let none = |_: &str| None::<String>;
    let c = LlmConfig::resolve(Some(&path), none).expect("config");
    assert_eq!(c.provider, ProviderKind::OpenAi);
    assert_eq!(c.max_attempts, 4);
    assert_eq!(c.openai.model, "llama3.1");
    assert_eq!(c.openai.base_url, "http://127.0.0.1:11434/v1");
    assert_eq!(c.openai.structured, openai::Structured::JsonObject);
    assert_eq!(c.openai.transport.timeout, Duration::from_millis(7500));
    assert_eq!(c.anthropic.transport.max_retries, 5);
    assert_eq!(c.openai.transport.max_reply_bytes, 1000);
    assert_eq!(c.anthropic.api_key.as_ref().map(|k| k.expose()), Some("from-file-key"));
    assert!(!format!("{c:?}").contains("from-file-key"), "Debug must redact keys");

    let env = |k: &str| {
        match k {
            "COGENT_LLM" => Some("anthropic"),
            "ANTHROPIC_API_KEY" => Some(KEY),
            "ANTHROPIC_BASE_URL" => Some("http://127.0.0.1:9"),
            "ANTHROPIC_MODEL" => Some("claude-opus-4-1"),
            "OPENAI_MODEL" => Some("qwen2.5"),
            "OPENAI_BASE_URL" => Some("http://localhost:8000/v1"),
            _ => None,
        }
        .map(str::to_string)
    };
    let c = LlmConfig::resolve(Some(&path), env).expect("config");
    assert_eq!(c.provider, ProviderKind::Anthropic);
    assert_eq!(c.anthropic.api_key.as_ref().map(|k| k.expose()), Some(KEY));
    assert_eq!(c.anthropic.base_url, "http://127.0.0.1:9");
    assert_eq!(c.anthropic.model, "claude-opus-4-1");
    assert_eq!(c.openai.model, "qwen2.5");
    assert_eq!(c.openai.base_url, "http://localhost:8000/v1");
    assert_no_key("config Debug", &format!("{c:?}"));

    // No file, no environment: offline, the documented defaults.
    let d = LlmConfig::resolve(None, none).expect("defaults");
    assert_eq!(d.provider, ProviderKind::Offline);
    assert_eq!(d.anthropic.model, "claude-sonnet-4-5");
    assert!(d.build_provider(&ProviderKind::Offline, CancelToken::new()).expect("ok").is_none());
    assert!(matches!(
        d.build_provider(&ProviderKind::Anthropic, CancelToken::new()),
        Err(LlmError::MissingKey { .. })
    ));
    let replay: ProviderKind = "replay:sessions/a.jsonl".parse().expect("replay");
    assert_eq!(replay, ProviderKind::Replay("sessions/a.jsonl".into()));
    assert!("gpt".parse::<ProviderKind>().is_err());
}

#[test]
fn bad_config_names_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases = [
        ("provider = \"openai\"\n[openai]\nmodel = 42\n", ":3:"),
        ("provider = \"openai\"\n\n[transport]\ntimeout = 3\n", ":4:"),
        ("provider = \"openai\n", ":1:"),
    ];
    for (i, (text, line)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&path, text).expect("write");
        let e = LlmConfig::resolve(Some(&path), |_| None).expect_err("must fail");
        let msg = e.to_string();
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(msg.contains(line), "{msg} should point at {line}");
    }
    let path = dir.path().join("bad-provider.toml");
    std::fs::write(&path, "provider = \"gpt\"\n").expect("write");
    let msg = LlmConfig::resolve(Some(&path), |_| None).expect_err("must fail").to_string();
    assert!(msg.contains("unknown LLM provider") && msg.contains("bad-provider.toml"), "{msg}");
    let missing = dir.path().join("absent.toml");
    assert!(LlmConfig::resolve(Some(&missing), |_| None).is_err());
}

#[test]
fn providers_from_config_speak_to_the_configured_base() {
    let server = Server::start(vec![ok_json(&anthropic_envelope(&beer_review()))]);
    let base = server.base.clone();
    let env = move |k: &str| match k {
        "ANTHROPIC_API_KEY" => Some(KEY.to_string()),
        "ANTHROPIC_BASE_URL" => Some(base.clone()),
        _ => None,
    };
    let c = LlmConfig::resolve(None, env).expect("config");
    let p = c
        .build_provider(&ProviderKind::Anthropic, CancelToken::new())
        .expect("build")
        .expect("network provider");
    assert_eq!((p.name(), p.model()), ("anthropic", "claude-sonnet-4-5"));
    let (r, _) = complete_typed::<ReviewReply>(p.as_ref(), &review_request(), 1).expect("reply");
    assert!(!r.is_good);
    assert_eq!(server.requests()[0].header("x-api-key"), Some(KEY));
    assert!(server.requests()[0].raw_head.starts_with("POST /v1/messages HTTP/1.1"));
}

// ---------------------------------------------------------------------------------------------
// Replay.

use cogent::llm::replay::ReplayProvider;

#[test]
fn replay_answers_a_recorded_session_faithfully() {
    // Record: an invalid reply, then a valid one, against the local server.
    let server = Server::start(vec![
        envelope(Wire::OpenAi, &json!({"is_good": "yes"})),
        envelope(Wire::OpenAi, &beer_review()),
    ]);
    let p = provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new());
    let req = review_request();
    let mut log = Vec::new();
    let live = complete_typed_logged::<ReviewReply, _>(p.as_ref(), &req, 3, |_| Ok(()), &mut log)
        .expect("live");
    assert_eq!(log.len(), 2);

    // Replayed from the exchanges, in order: the same typed reply, no network.
    let replay = ReplayProvider::new(log.clone());
    let mut log2 = Vec::new();
    let again = complete_typed_logged::<ReviewReply, _>(&replay, &req, 3, |_| Ok(()), &mut log2)
        .expect("replayed");
    assert_eq!(again, live);
    assert_eq!(
        log2.iter().map(|e| &e.prompt_sha).collect::<Vec<_>>(),
        log.iter().map(|e| &e.prompt_sha).collect::<Vec<_>>()
    );
    assert!(replay.prompt_mismatches().is_empty());
    assert_eq!(replay.remaining(), 0);
    assert_eq!(server.requests().len(), 2, "replay never touches the network");

    // A recorded failure replays as a failure.
    let mut failed = log[0].clone();
    failed.response = None;
    failed.error = Some("cannot connect to http://127.0.0.1:1".into());
    let r = ReplayProvider::new(vec![failed]);
    assert!(
        matches!(r.complete(&req), Err(LlmError::Other { ref what, .. }) if what.contains("cannot connect"))
    );
    // A request of another mode is a divergence.
    let r = ReplayProvider::new(log.clone());
    assert!(r.complete(&LlmRequest::new(Mode::ParseGoal, "s", "p")).is_err());
}

// ---------------------------------------------------------------------------------------------
// Secrets never reach a written byte, and parsers never panic.

#[test]
fn the_key_never_reaches_a_written_byte() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg_path = dir.path().join("config.toml");
    std::fs::write(&cfg_path, format!("[openai]\napi_key = \"{KEY}\"\n")).expect("write config");
    let server = Server::start(vec![
        status(500, "oops"),
        envelope(Wire::Anthropic, &json!({"wrong": true})),
        envelope(Wire::Anthropic, &full_gap_reply()),
    ]);
    let base = server.base.clone();
    let env = move |k: &str| match k {
        "ANTHROPIC_API_KEY" => Some(KEY.to_string()),
        "ANTHROPIC_BASE_URL" => Some(base.clone()),
        _ => None,
    };
    let cfg = LlmConfig::resolve(Some(&cfg_path), env).expect("config");
    let p = cfg
        .build_provider(&ProviderKind::Anthropic, CancelToken::new())
        .expect("build")
        .expect("provider");
    let mut log = Vec::new();
    let req = gap_request();
    let reply =
        complete_typed_logged::<GapAnalysisReply, _>(p.as_ref(), &req, 3, |_| Ok(()), &mut log)
            .expect("reply");

    // Everything a session would write: the exchange log, the cache file (and its WAL), an export.
    let session = dir.path().join("session.jsonl");
    let lines: Vec<String> = log.iter().map(|e| serde_json::to_string(e).expect("json")).collect();
    std::fs::write(&session, lines.join("\n")).expect("write session");
    let cache = cogent::cache::Cache::open(dir.path().join("cache.sqlite")).expect("cache");
    cache
        .put_flaw(&cogent::cache::KnownFlaw {
            signature: "ab".repeat(32),
            domain_fp: "cd".repeat(32),
            fixes: reply.fixes.clone().expect("fixes"),
            rationale: reply.rationale.clone(),
            model: log.last().map(|e| e.model.clone()),
            prompt_sha: log.last().map(|e| e.prompt_sha.clone()),
            approved_by: "test".into(),
            approved_at: cogent::cache::now_rfc3339(),
            provenance: cogent::cache::Provenance::default(),
        })
        .expect("put");
    std::fs::write(
        dir.path().join("export.json"),
        serde_json::to_string(&cache.export().expect("export")).expect("json"),
    )
    .expect("write export");
    let debug_dump = format!("{cfg:?} {log:?} {reply:?}");
    assert_no_key("Debug output", &debug_dump);

    let mut scanned = 0;
    for entry in std::fs::read_dir(dir.path()).expect("read dir") {
        let path = entry.expect("entry").path();
        if path == cfg_path {
            continue; // the user's own config file holds the key by their choice
        }
        let bytes = std::fs::read(&path).expect("read");
        let hay = String::from_utf8_lossy(&bytes);
        assert!(!hay.contains(KEY), "{} contains the key", path.display());
        assert!(
            !hay.to_lowercase().contains("x-api-key"),
            "{} contains an auth header",
            path.display()
        );
        assert!(
            !hay.to_lowercase().contains("authorization"),
            "{} contains an auth header",
            path.display()
        );
        scanned += 1;
    }
    assert!(scanned >= 3, "scanned {scanned} files");
    // The key did go where it belongs: the request header.
    assert!(server.requests().iter().all(|r| r.header("x-api-key") == Some(KEY)));
}

#[test]
fn reply_parsers_never_panic_on_prefixes_or_noise() {
    let texts = [
        full_gap_reply().to_string(),
        beer_review().to_string(),
        format!("Prose ü ✓ before\n```json\n{}\n```\ntrailing «»", beer_fixed_plan()),
        "{\"a\": \"\\\"}\\\\\", \"b\": [{\"c\": \"}\"}]}".to_string(),
    ];
    for text in &texts {
        for (i, _) in text.char_indices() {
            let prefix = &text[..i];
            let _ = parse_reply::<GapAnalysisReply>(prefix);
            let _ = parse_reply::<ReviewReply>(prefix);
            let _ = parse_reply::<FixedPlanReply>(prefix);
            let _ = parse_reply::<ParseGoalReply>(prefix);
            let _ = parse_reply::<SubgoalsReply>(prefix);
            if i + 1 < text.len() && text.starts_with('{') {
                assert!(
                    parse_reply::<GapAnalysisReply>(prefix).is_err(),
                    "a strict prefix parsed: {prefix}"
                );
            }
        }
        for s in text.split_whitespace() {
            let _ = normalize_step(s);
            let _ = cogent::llm::reply::is_pddl_literal(s);
        }
    }
}

#[test]
fn retry_observer_sees_each_retry_with_its_wait() {
    let server = Server::start(vec![
        with_header(status(429, "{}"), "retry-after", "1"),
        status(503, ""),
        ok_json(&anthropic_envelope(&beer_review())),
    ]);
    let seen: Arc<Mutex<Vec<cogent::llm::transport::RetryNotice>>> = Arc::default();
    let sink = Arc::clone(&seen);
    let cfg = AnthropicConfig {
        base_url: server.base.clone(),
        api_key: Some(ApiKey::new(KEY)),
        transport: fast_transport(),
        ..Default::default()
    };
    let p = AnthropicProvider::new(cfg, CancelToken::new())
        .expect("provider")
        .with_retry_observer(Arc::new(move |n| sink.lock().expect("lock").push(n.clone())));
    p.complete(&review_request()).expect("third attempt succeeds");
    let seen = seen.lock().expect("lock").clone();
    assert_eq!(seen.len(), 2, "{seen:?}");
    assert_eq!(
        (seen[0].attempt, seen[0].reason.as_str(), seen[0].wait),
        (1, "HTTP 429", Duration::from_secs(1))
    );
    assert_eq!((seen[1].attempt, seen[1].reason.as_str()), (2, "HTTP 503"));
    assert!(
        seen[1].wait <= Duration::from_millis(40),
        "backoff is the configured one: {:?}",
        seen[1].wait
    );
    assert!(seen.iter().all(|n| n.url.ends_with("/v1/messages")));
}

#[test]
fn config_prompt_set_uses_the_prompts_dir() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("parse_goal.md"), "<!-- user -->\nCustom {{goal_text}}\n")
        .expect("write");
    let d = dir.path().display().to_string();
    let c = LlmConfig::resolve(None, move |k| (k == "COGENT_PROMPTS").then(|| d.clone()))
        .expect("config");
    let r = c.prompt_set().render(Mode::ParseGoal, &[("goal_text", "beer")]).expect("render");
    assert_eq!(r.prompt, "Custom beer");
    let b = LlmConfig::default()
        .prompt_set()
        .render(Mode::ParseGoal, &vars_for(Mode::ParseGoal))
        .expect("builtin");
    assert!(b.prompt.contains("put the beer on the table"));
}

// ---------------------------------------------------------------------------------------------
// The hybrid loop over the network providers (issue 6's LLM fault table, end to end): each
// fault gives a clear outcome, nothing is cached, nothing unvalidated is offered as applicable,
// and the exchanges are all recorded.

mod through_the_loop {
    use super::*;
    use cogent::cache::Cache;
    use cogent::hybrid::approve::ApproveAll;
    use cogent::hybrid::{self, Branch, Context, Event, Input, Options, Outcome};

    fn input(dir: &str) -> Option<Input> {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("domains").join(dir);
        let (domain, problem) =
            cogent::pddl::load_files(&root.join("domain.pddl"), &root.join("problem.pddl")).ok()?;
        Some(Input { domain, problem, label: dir.to_string() })
    }

    /// The mode a request asks for, read from the reply schema it carries.
    fn mode_of(r: &Recorded) -> Option<Mode> {
        let schema = r.body["tools"][0]["input_schema"].clone();
        let schema = if schema.is_null() {
            r.body["response_format"]["json_schema"]["schema"].clone()
        } else {
            schema
        };
        Mode::ALL.iter().copied().find(|m| m.schema() == schema)
    }

    fn run(input: &Input, p: &dyn Provider, cache: &Cache) -> (Outcome, Vec<Event>) {
        run_with(input, p, cache, &Options::default())
    }

    fn run_with(
        input: &Input,
        p: &dyn Provider,
        cache: &Cache,
        options: &Options,
    ) -> (Outcome, Vec<Event>) {
        let mut events = Vec::new();
        let mut sink = |e: &Event| events.push(e.clone());
        let mut approver = ApproveAll;
        let mut ctx = Context {
            provider: p,
            cache: Some(cache),
            approver: &mut approver,
            events: &mut sink,
            cancel: CancelToken::new(),
            memory: hybrid::Memory::default(),
        };
        let out = hybrid::get_plan(input, options, &mut ctx).expect("the loop runs");
        (out, events)
    }

    fn good_fix() -> Value {
        json!({"version": 1, "fixes": [{
            "kind": "add-action", "name": "start-microwave",
            "parameters": [{"name": "?r", "type": "robot"}, {"name": "?m", "type": "microwave"}, {"name": "?l", "type": "location"}],
            "precondition": "(and (at ?r ?l) (microwave-at ?m ?l) (door-closed ?m))",
            "effect": "(and (microwave-on ?m))"
        }]})
    }

    fn gap_with(fixes: Value) -> Value {
        let mut v = seed_gap_reply();
        v["fixes"] = fixes;
        v
    }

    fn with_effect(effect: &str) -> Value {
        let mut f = good_fix();
        f["fixes"][0]["effect"] = json!(effect);
        f
    }

    struct LoopCase {
        name: &'static str,
        reply: fn(Wire) -> Canned,
        repaired: bool,
        /// LLM attempts the loop made (a rejected reply is retried up to 3 times).
        llm_calls: u32,
    }

    fn loop_cases() -> Vec<LoopCase> {
        vec![
            LoopCase {
                name: "a good fix",
                reply: |w| envelope(w, &gap_with(good_fix())),
                repaired: true,
                llm_calls: 1,
            },
            LoopCase {
                name: "the seed's shape: a name, no schema",
                reply: |w| envelope(w, &seed_gap_reply()),
                repaired: false,
                llm_calls: 3,
            },
            LoopCase {
                name: "a hallucinated predicate",
                reply: |w| envelope(w, &gap_with(with_effect("(and (microwave-running ?m))"))),
                repaired: false,
                llm_calls: 3,
            },
            LoopCase {
                name: "a hallucinated action in add-precondition",
                reply: |w| {
                    envelope(
                        w,
                        &gap_with(
                            json!({"version": 1, "fixes": [{"kind": "add-precondition", "action": "heat-soup", "literal": "(door-closed ?m)"}]}),
                        ),
                    )
                },
                repaired: false,
                llm_calls: 3,
            },
            LoopCase {
                name: "a fix that breaks the domain (unknown type)",
                reply: |w| {
                    let mut f = good_fix();
                    f["fixes"][0]["parameters"][1]["type"] = json!("toaster");
                    envelope(w, &gap_with(f))
                },
                repaired: false,
                llm_calls: 3,
            },
            LoopCase {
                name: "a fix that does not make the task solvable",
                reply: |w| envelope(w, &gap_with(with_effect("(and (door-open ?m))"))),
                repaired: false,
                llm_calls: 1,
            },
            LoopCase {
                name: "500 forever",
                reply: |_| status(500, "boom"),
                repaired: false,
                llm_calls: 1,
            },
            LoopCase {
                name: "malformed envelope",
                reply: |_| status(200, "{\"content\": [tr"),
                repaired: false,
                llm_calls: 1,
            },
            LoopCase {
                name: "a several-MB reply",
                reply: |_| raw(200, Body::Full(big_body())),
                repaired: false,
                llm_calls: 1,
            },
        ]
    }

    #[test]
    fn gap_analysis_faults_through_the_hybrid_loop() {
        let Some(mw) = input("microwave-flawed") else {
            println!("skipped: domains/microwave-flawed is not in this tree");
            return;
        };
        let mut failures = Vec::new();
        for wire in [Wire::Anthropic, Wire::OpenAi] {
            for case in loop_cases() {
                let reply = case.reply;
                let server = Server::route(move |_| reply(wire));
                let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
                let cache = Cache::open_in_memory().expect("cache");
                // The gap analysis alone: the review of the repaired plan (another mode, which
                // this server does not answer) has its own test in tests/hybrid.rs.
                let options = Options { review_repaired: false, ..Options::default() };
                let (out, events) = run_with(&mw, p.as_ref(), &cache, &options);
                let mut problems = Vec::new();
                let entries = cache.list().expect("list").len();
                if case.repaired {
                    if out.branch != Branch::Repaired || !out.validated || entries != 2 {
                        problems.push(format!(
                            "not repaired and cached: {:?}, {entries} entries",
                            out.branch
                        ));
                    }
                } else {
                    if out.branch != Branch::Unsolvable {
                        problems.push(format!("branch {:?}", out.branch));
                    }
                    if entries != 0 {
                        problems.push(format!("{entries} cache entries"));
                    }
                    if out.validated || !out.plan.is_empty() {
                        problems.push("a plan is offered".into());
                    }
                    if out.fixes.iter().any(|f| f.resolves) {
                        problems.push("an unvalidated fix is offered as applicable".into());
                    }
                }
                if out.llm_calls != case.llm_calls || out.exchanges.len() as u32 != case.llm_calls {
                    problems.push(format!(
                        "{} calls / {} exchanges, expected {}",
                        out.llm_calls,
                        out.exchanges.len(),
                        case.llm_calls
                    ));
                }
                if !server.requests().iter().all(|r| mode_of(r) == Some(Mode::GapAnalysisForDomain))
                {
                    problems.push("a request is not a gap analysis".into());
                }
                if !case.repaired
                    && !out.exchanges.iter().any(|e| e.error.is_some())
                    && out.fixes.is_empty()
                {
                    problems.push("the failure is not in the exchange log".into());
                }
                let recorded = format!(
                    "{} {:?}",
                    serde_json::to_string(&out.exchanges).unwrap_or_default(),
                    events
                );
                if recorded.contains(KEY) {
                    problems.push("the key is in the exchanges or events".into());
                }
                for p in problems {
                    failures.push(format!("{wire:?} / {}: {p}", case.name));
                }
            }
        }
        assert!(failures.is_empty(), "{}", failures.join("\n"));
    }

    #[test]
    fn beer_review_through_the_hybrid_loop_on_both_wire_formats() {
        let Some(beer) = input("beer") else {
            println!("skipped: domains/beer is not in this tree");
            return;
        };
        for wire in [Wire::Anthropic, Wire::OpenAi] {
            let server = Server::route(move |reqs| {
                let last = reqs.last().and_then(mode_of);
                match last {
                    Some(Mode::ReviewCommonsense) => envelope(wire, &beer_review()),
                    Some(Mode::GenerateFixedPlan) => envelope(wire, &beer_fixed_plan()),
                    _ => status(400, "unexpected mode"),
                }
            });
            let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
            let cache = Cache::open_in_memory().expect("cache");
            let (out, _) = run(&beer, p.as_ref(), &cache);
            assert_eq!(out.branch, Branch::ReviewedFixed, "{wire:?}");
            assert!(
                out.feedback.iter().any(|f| f.literal.contains("fridge-closed")),
                "{wire:?}: {:?}",
                out.feedback
            );
            assert!(out.validated && out.cached, "{wire:?}");
            assert!(
                out.plan.lines().iter().any(|s| s == "(close-fridge robot)"),
                "{wire:?}: {:?}",
                out.plan
            );
            let modes: Vec<Option<Mode>> = server.requests().iter().map(mode_of).collect();
            assert_eq!(modes.first(), Some(&Some(Mode::ReviewCommonsense)), "{wire:?}");
            // Again: the cached plan, no network at all.
            let before = server.requests().len();
            let (again, _) = run(&beer, p.as_ref(), &cache);
            assert_eq!((again.branch, again.llm_calls), (Branch::CachedPlan, 0), "{wire:?}");
            assert_eq!(server.requests().len(), before, "{wire:?}");
        }
    }

    #[test]
    fn review_faults_through_the_hybrid_loop() {
        let Some(beer) = input("beer") else {
            println!("skipped: domains/beer is not in this tree");
            return;
        };
        for wire in [Wire::Anthropic, Wire::OpenAi] {
            // A fixed plan with a hallucinated action is rejected (three times); the feedback is
            // then compiled into goals and the classical planner closes the fridge itself.
            let server = Server::route(move |reqs| match reqs.last().and_then(mode_of) {
                Some(Mode::ReviewCommonsense) => envelope(wire, &beer_review()),
                _ => envelope(
                    wire,
                    &json!({"plan": ["(teleport robot fridge)", "(pick-up-beer robot beer-bottle)"]}),
                ),
            });
            let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
            let cache = Cache::open_in_memory().expect("cache");
            let (out, _) = run(&beer, p.as_ref(), &cache);
            assert_eq!(out.branch, Branch::ReviewedFixed, "{wire:?}");
            assert_eq!(out.llm_calls, 4, "{wire:?}: 1 review + 3 rejected fixed plans");
            assert!(
                out.validated && !out.plan.iter().any(|s| s.action.contains("teleport")),
                "{wire:?}: {:?}",
                out.plan
            );
            assert!(out.plan.lines().iter().any(|s| s == "(close-fridge robot)"), "{wire:?}");
            let cached = cache.export().expect("export").plans;
            assert_eq!(cached.len(), 1);
            assert_eq!(cached[0].source, cogent::cache::PlanSource::Compiled, "{wire:?}");
            assert!(
                out.exchanges
                    .iter()
                    .filter(|e| e.error.as_deref().is_some_and(|m| m.contains("teleport")))
                    .count()
                    == 3
            );

            // Feedback over a predicate the domain does not have: a clear error or a plain
            // outcome, and nothing cached either way.
            let server = Server::route(move |_| {
                envelope(
                    wire,
                    &json!({"is_good": false, "feedback": [{"issue": "i", "literal": "(fridge-shut)", "reason": "r", "weight": 3}]}),
                )
            });
            let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
            let cache = Cache::open_in_memory().expect("cache");
            let mut sink = |_: &Event| {};
            let mut approver = ApproveAll;
            let mut ctx = Context {
                provider: p.as_ref(),
                cache: Some(&cache),
                approver: &mut approver,
                events: &mut sink,
                cancel: CancelToken::new(),
                memory: hybrid::Memory::default(),
            };
            match hybrid::get_plan(&beer, &Options::default(), &mut ctx) {
                Err(e) => assert!(e.to_string().contains("fridge-shut"), "{wire:?}: {e}"),
                Ok(o) => assert!(
                    !o.feedback.iter().any(|f| f.literal.contains("fridge-shut")),
                    "{wire:?}"
                ),
            }
            assert_eq!(server.requests().len(), 3, "{wire:?}: the review is retried, bounded");
            assert!(cache.list().expect("list").is_empty(), "{wire:?}: nothing cached");
        }
    }

    /// The seed's amortised analysis over real HTTP: a server that takes `COGENT_BENCH_DELAY_MS`
    /// (default 1000) per call; first pass versus second pass over beer and the flawed
    /// microwave. `cargo test --test llm amortised -- --ignored --nocapture`
    #[test]
    #[ignore = "benchmark: takes several seconds by design"]
    fn amortised_workload_over_http() {
        let (Some(beer), Some(mw)) = (input("beer"), input("microwave-flawed")) else {
            println!("skipped: bundled domains missing");
            return;
        };
        let delay = std::env::var("COGENT_BENCH_DELAY_MS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1000u64);
        for wire in [Wire::Anthropic, Wire::OpenAi] {
            let server = Server::route(move |reqs| {
                let mut c = match reqs.last().and_then(mode_of) {
                    Some(Mode::ReviewCommonsense) => envelope(wire, &beer_review()),
                    Some(Mode::GenerateFixedPlan) => envelope(wire, &beer_fixed_plan()),
                    Some(Mode::GapAnalysisForDomain) => envelope(wire, &gap_with(good_fix())),
                    _ => status(400, "unexpected"),
                };
                c.delay = Duration::from_millis(delay);
                c
            });
            let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
            let cache = Cache::open_in_memory().expect("cache");
            for pass in 1..=3 {
                let started = Instant::now();
                let (a, _) = run(&beer, p.as_ref(), &cache);
                let (b, _) = run(&mw, p.as_ref(), &cache);
                println!(
                    "{wire:?} pass {pass}: {:>9.1?} | beer {:?} ({} LLM calls) | microwave {:?} ({} LLM calls)",
                    started.elapsed(), a.branch, a.llm_calls, b.branch, b.llm_calls
                );
            }
        }
        // Transport overhead on loopback, no delay.
        let server = Server::start(vec![ok_json(&openai_envelope(&beer_review().to_string()))]);
        let p = provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new());
        let n = 200u32;
        let started = Instant::now();
        for _ in 0..n {
            complete_typed::<ReviewReply>(p.as_ref(), &review_request(), 1).expect("reply");
        }
        println!(
            "loopback round trip incl. parse: {:?} per call over {n} calls",
            started.elapsed() / n
        );
    }
}

// ---------------------------------------------------------------------------------------------
// PERCEIVE_SCENE: a camera image to a vision-language model.

fn decode_png_b64(b64: &str) -> (u32, u32) {
    use base64::Engine;
    let bytes = base64::engine::general_purpose::STANDARD.decode(b64).expect("base64");
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).expect("a PNG");
    (img.width(), img.height())
}

#[test]
fn perceive_scene_sends_a_capped_png_and_retries_a_hallucinated_predicate() {
    let scene = cogent::sim::Scene::cube_tabletop().expect("scene");
    let world = cogent::sim::SimWorld::new(scene).expect("world");
    let shot = cogent::sim::shoot::shoot(&world, "overview").expect("render");
    let (domain, problem) = cogent::pddl::load_files(
        std::path::Path::new("domains/cube-black-dot/domain.pddl"),
        std::path::Path::new("domains/cube-black-dot/problem.pddl"),
    )
    .expect("cube domain");
    let predicates: Vec<String> = ["on-platform", "holding", "cube-side-up", "dot-on"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let good =
        json!({"facts": ["(on-platform cube-a platform-a)", "(cube-side-up cube-a side-red)"]});
    let bad = json!({"facts": ["(floating cube-a)", "(on-platform cube-z platform-a)"]});
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let server = Server::start(vec![envelope(wire, &bad), envelope(wire, &good)]);
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let (facts, log) = cogent::vision::vlm::perceive_with_model(
            p.as_ref(),
            &shot.frame.rgb,
            &domain,
            &problem,
            &predicates,
            3,
        )
        .unwrap_or_else(|e| panic!("{wire:?}: {e}"));
        assert_eq!(
            facts,
            vec!["(cube-side-up cube-a side-red)", "(on-platform cube-a platform-a)"]
        );
        let reqs = server.requests();
        assert_eq!(reqs.len(), 2, "{wire:?}: the hallucination was not retried");
        let (first, retry) = (&reqs[0].body, &reqs[1].body);
        let (w, h) = match wire {
            Wire::Anthropic => {
                let block = &first["messages"][0]["content"][0];
                assert_eq!(block["type"], "image");
                assert_eq!(block["source"]["type"], "base64");
                assert_eq!(block["source"]["media_type"], "image/png");
                decode_png_b64(block["source"]["data"].as_str().expect("data"))
            }
            Wire::OpenAi => {
                let part = &first["messages"][1]["content"][1];
                assert_eq!(part["type"], "image_url");
                let url = part["image_url"]["url"].as_str().expect("url");
                let b64 = url.strip_prefix("data:image/png;base64,").expect("a PNG data URL");
                decode_png_b64(b64)
            }
        };
        // 640×480 downscaled to the 512-pixel cap.
        assert_eq!((w, h), (cogent::vision::vlm::MAX_IMAGE_SIDE, 384), "{wire:?}");
        let retry_text = retry.to_string();
        assert!(retry_text.contains("floating"), "{wire:?}: the error is not in the retry");
        assert!(retry_text.contains("not a perceivable predicate"), "{wire:?}");
        assert!(retry_text.contains("cube-z"), "{wire:?}: the unknown object is not named");
        for r in &reqs {
            assert!(r.body.to_string().contains("on-platform ?c - cube ?p - platform"));
        }
        assert_no_key("the exchange log", &serde_json::to_string(&log).expect("log"));
    }
}
