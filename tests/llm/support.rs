//! What every LLM test module shares: a scripted HTTP/1.1 server on 127.0.0.1:0, replies
//! modelled on the seed's published JSON, providers for both wire formats, requests, and the
//! check that the key never leaks.

pub use std::collections::VecDeque;
pub use std::io::{BufRead, BufReader, Read, Write};
pub use std::net::{TcpListener, TcpStream};
pub use std::sync::{Arc, Mutex};
pub use std::time::{Duration, Instant};

pub use cogent::cancel::CancelToken;
pub use cogent::llm::anthropic::{AnthropicConfig, AnthropicProvider};
pub use cogent::llm::config::{ApiKey, LlmConfig, ProviderKind};
pub use cogent::llm::openai::{self, OpenAiConfig, OpenAiProvider};
pub use cogent::llm::prompt::{self, PromptSet};
pub use cogent::llm::reply::normalize_step;
pub use cogent::llm::{
    complete_typed, complete_typed_logged, parse_reply, Exchange, FixedPlanReply, GapAnalysisReply,
    LlmError, LlmRequest, Mode, ParseGoalReply, Provider, Reply, ReplyError, ReviewReply,
    SubgoalsReply, TransportConfig, TransportError,
};
pub use cogent::pddl::patch::Fix;
pub use serde_json::{json, Value};

pub const KEY: &str = "sk-test-SECRET-0123456789";

// ---------------------------------------------------------------------------------------------
// A scripted HTTP/1.1 server.

#[derive(Clone, Debug)]
pub enum Body {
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
pub struct Canned {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Body,
    pub delay: Duration,
}

pub fn ok_json(v: &Value) -> Canned {
    Canned {
        status: 200,
        headers: vec![],
        body: Body::Full(v.to_string().into_bytes()),
        delay: Duration::ZERO,
    }
}

pub fn status(code: u16, body: &str) -> Canned {
    Canned {
        status: code,
        headers: vec![],
        body: Body::Full(body.as_bytes().to_vec()),
        delay: Duration::ZERO,
    }
}

pub fn with_header(mut c: Canned, k: &str, v: &str) -> Canned {
    c.headers.push((k.to_string(), v.to_string()));
    c
}

pub fn raw(code: u16, body: Body) -> Canned {
    Canned { status: code, headers: vec![], body, delay: Duration::ZERO }
}

#[derive(Clone, Debug)]
pub struct Recorded {
    pub path: String,
    pub headers: Vec<(String, String)>,
    pub body: Value,
    pub raw_head: String,
}

impl Recorded {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }
}

/// Answers a request given every request so far (the current one last).
pub type Router = Box<dyn Fn(&[Recorded]) -> Canned + Send + Sync>;

/// Decides each response: a script served in order, or a function of every request so far.
pub enum Responder {
    Script(Mutex<VecDeque<Canned>>),
    Route(Router),
}

pub struct Server {
    pub base: String,
    pub requests: Arc<Mutex<Vec<Recorded>>>,
}

impl Server {
    /// Serves `script` in order; the last response repeats once the script runs out.
    pub fn start(script: Vec<Canned>) -> Server {
        Server::with(Responder::Script(Mutex::new(VecDeque::from(script))))
    }

    /// Answers each request with `f(all requests so far, this one last)`.
    pub fn route(f: impl Fn(&[Recorded]) -> Canned + Send + Sync + 'static) -> Server {
        Server::with(Responder::Route(Box::new(f)))
    }

    pub fn with(responder: Responder) -> Server {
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

    pub fn requests(&self) -> Vec<Recorded> {
        self.requests.lock().expect("lock").clone()
    }
}

pub fn serve(stream: TcpStream, reqs: &Mutex<Vec<Recorded>>, responder: &Responder) {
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

pub fn seed_gap_reply() -> Value {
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

pub fn full_gap_reply() -> Value {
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

pub fn beer_review() -> Value {
    json!({"is_good": false, "feedback": [{
        "issue": "the fridge is left open",
        "literal": "(fridge-closed)",
        "reason": "food spoils and the compressor runs",
        "weight": 5
    }]})
}

pub fn beer_fixed_plan() -> Value {
    json!({"plan": [
        "(move robot table fridge)", "(open-fridge robot)", "(pick-up-beer robot beer-bottle)",
        "(close-fridge robot)", "(move robot fridge table)", "(pick-up-tool robot bottle-opener table)",
        "(open-bottle robot beer-bottle bottle-opener)", "(put-down robot beer-bottle table)"
    ]})
}

pub fn anthropic_envelope(input: &Value) -> Value {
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

pub fn openai_envelope(content: &str) -> Value {
    json!({
        "id": "chatcmpl-1", "object": "chat.completion", "model": "gpt-4o-mini-2024-07-18",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 900, "completion_tokens": 120, "total_tokens": 1020}
    })
}

// ---------------------------------------------------------------------------------------------
// Helpers.

pub fn fast_transport() -> TransportConfig {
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
pub enum Wire {
    Anthropic,
    OpenAi,
}

pub fn provider(
    wire: Wire,
    base: &str,
    t: TransportConfig,
    cancel: CancelToken,
) -> Box<dyn Provider> {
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
pub fn envelope(wire: Wire, reply: &Value) -> Canned {
    match wire {
        Wire::Anthropic => ok_json(&anthropic_envelope(reply)),
        Wire::OpenAi => ok_json(&openai_envelope(&reply.to_string())),
    }
}

pub fn review_request() -> LlmRequest {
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

pub fn gap_request() -> LlmRequest {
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

pub fn assert_no_key(what: &str, text: &str) {
    assert!(!text.contains(KEY), "{what} contains the API key");
    assert!(!text.contains("SECRET"), "{what} contains part of the API key");
}

/// The variables each mode's prompt template needs, with small values.
pub fn vars_for(mode: Mode) -> Vec<(&'static str, &'static str)> {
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

/// A reply body of several megabytes.
pub fn big_body() -> Vec<u8> {
    let filler = "x".repeat(5 * 1024 * 1024);
    json!({"content": [{"type": "text", "text": filler}], "choices": []}).to_string().into_bytes()
}
