//! HTTP transport shared by the network providers: a blocking `reqwest` client with connect and
//! total timeouts, bounded retries with exponential backoff (`backon`) on 429, 5xx, connection
//! errors, timeouts and cut-off bodies, honouring `retry-after` (seconds or HTTP date) and
//! `retry-after-ms` up to a cap, a size cap on replies, and a cancel flag that stops a request
//! at once: in flight, between attempts, or during a backoff sleep.
//!
//! The blocking client runs its own runtime thread, so it works from a plain thread and from
//! `tokio::task::spawn_blocking`; it must not be called directly on an async task.
//! Header values given as secret are marked sensitive; nothing here logs.

use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, Once};
use std::time::Duration;

use backon::{BlockingRetryable, ExponentialBuilder};
use reqwest::header::{HeaderMap, HeaderName, HeaderValue, CONTENT_TYPE};

/// A cancel flag shared between the caller (a TUI key, Ctrl-C) and a running request. Checked
/// every 10 ms while an attempt is in flight and during backoff sleeps: a cancelled request
/// returns at once (an in-flight HTTP exchange is abandoned and ends at its timeout).
#[derive(Clone, Debug, Default)]
pub struct CancelFlag {
    own: Arc<AtomicBool>,
    /// The search's token, when linked: cancelling either stops the request.
    linked: Option<crate::cancel::CancelToken>,
}

impl CancelFlag {
    /// A fresh, unset flag.
    pub fn new() -> Self {
        Self::default()
    }
    /// A flag that is also set whenever `token` (the search's cancel token, which the TUI and
    /// Ctrl-C already drive) is cancelled, so one key stops both planning and LLM requests.
    pub fn linked(token: crate::cancel::CancelToken) -> Self {
        CancelFlag { own: Arc::default(), linked: Some(token) }
    }
    /// Requests cancellation (of the linked token too).
    pub fn cancel(&self) {
        self.own.store(true, Ordering::SeqCst);
        if let Some(t) = &self.linked {
            t.cancel();
        }
    }
    /// Clears this flag so the next request may run (a linked token is the search's to clear).
    pub fn reset(&self) {
        self.own.store(false, Ordering::SeqCst);
    }
    /// Has cancellation been requested, here or on the linked token?
    pub fn is_cancelled(&self) -> bool {
        self.own.load(Ordering::SeqCst) || self.linked.as_ref().is_some_and(|t| t.is_cancelled())
    }
}

/// Timeouts, retries and limits.
#[derive(Clone, Debug, PartialEq)]
pub struct TransportConfig {
    pub connect_timeout: Duration,
    /// Whole request, from connecting to the last body byte.
    pub timeout: Duration,
    /// Retries after the first attempt (so `max_retries + 1` attempts at most).
    pub max_retries: u32,
    pub min_backoff: Duration,
    pub max_backoff: Duration,
    /// A server's `retry-after` is honoured up to this long.
    pub retry_after_cap: Duration,
    /// Replies larger than this are refused.
    pub max_reply_bytes: usize,
}

impl Default for TransportConfig {
    fn default() -> Self {
        TransportConfig {
            connect_timeout: Duration::from_secs(10),
            timeout: Duration::from_secs(120),
            max_retries: 3,
            min_backoff: Duration::from_millis(500),
            max_backoff: Duration::from_secs(8),
            retry_after_cap: Duration::from_secs(30),
            max_reply_bytes: 2 * 1024 * 1024,
        }
    }
}

/// A transport failure, after any retries.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("cancelled")]
    Cancelled,
    #[error("invalid request setup: {what}")]
    Setup { what: String },
    #[error("cannot connect to {url} after {attempts} attempt(s): {what}")]
    Connect { url: String, attempts: u32, what: String },
    /// Connected, but the exchange broke before a status line (reset, closed, bad headers).
    #[error("the request to {url} failed after {attempts} attempt(s): {what}")]
    Request { url: String, attempts: u32, what: String },
    #[error("{url} timed out after {attempts} attempt(s) (timeout {timeout_secs:.1} s)")]
    Timeout { url: String, attempts: u32, timeout_secs: f64 },
    #[error("{url} answered HTTP {status} after {attempts} attempt(s): {body}")]
    Status { url: String, status: u16, attempts: u32, body: String },
    #[error("the reply from {url} is larger than the {limit}-byte limit")]
    TooLarge { url: String, limit: usize },
    #[error("the reply body from {url} could not be read after {attempts} attempt(s): {what}")]
    Body { url: String, attempts: u32, what: String },
}

impl TransportError {
    /// The HTTP status, if the failure was one.
    pub fn status(&self) -> Option<u16> {
        match self {
            TransportError::Status { status, .. } => Some(*status),
            _ => None,
        }
    }
}

/// A successful (2xx) reply.
#[derive(Clone, Debug)]
pub struct HttpReply {
    pub status: u16,
    pub body: Vec<u8>,
    /// How many attempts it took (1 = no retry).
    pub attempts: u32,
}

/// One header of a request; `secret` values are marked sensitive.
#[derive(Clone)]
pub struct Header {
    pub name: &'static str,
    pub value: String,
    pub secret: bool,
}

impl std::fmt::Debug for Header {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = if self.secret { "<redacted>" } else { self.value.as_str() };
        write!(f, "{}: {}", self.name, v)
    }
}

/// What one attempt produced, before the retry policy decides.
#[derive(Debug)]
enum AttemptError {
    Cancelled,
    Setup(String),
    Connect(String),
    Request(String),
    Timeout,
    Status { status: u16, retry_after: Option<Duration>, body: String },
    TooLarge,
    Body(String),
}

impl AttemptError {
    /// A short description for a retry notice (never contains header values).
    fn describe(&self) -> String {
        match self {
            AttemptError::Cancelled => "cancelled".into(),
            AttemptError::Setup(w) => format!("setup: {w}"),
            AttemptError::Connect(w) => format!("cannot connect: {w}"),
            AttemptError::Request(w) => format!("request failed: {w}"),
            AttemptError::Timeout => "timed out".into(),
            AttemptError::Status { status, .. } => format!("HTTP {status}"),
            AttemptError::TooLarge => "reply too large".into(),
            AttemptError::Body(w) => format!("body cut off: {w}"),
        }
    }

    fn retryable(&self) -> bool {
        match self {
            AttemptError::Connect(_)
            | AttemptError::Request(_)
            | AttemptError::Timeout
            | AttemptError::Body(_) => true,
            AttemptError::Status { status, .. } => {
                matches!(status, 408 | 409 | 429 | 500 | 502 | 503 | 504 | 529)
            }
            AttemptError::Cancelled | AttemptError::Setup(_) | AttemptError::TooLarge => false,
        }
    }
}

static CRYPTO: Once = Once::new();

/// Installs rustls' `ring` provider as the process default, once. Safe to call repeatedly and
/// harmless if another provider was installed first.
pub fn install_crypto_provider() {
    CRYPTO.call_once(|| {
        // ring is the provider the crate is built with (aws-lc-rs costs 30-50 s per clean
        // build); rustls 0.23.48 deprecates it only for lacking post-quantum key exchange.
        #[allow(deprecated)]
        let provider = rustls::crypto::ring::default_provider();
        let _ = provider.install_default();
    });
}

/// What a retry observer is told before each backoff sleep.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RetryNotice {
    pub url: String,
    /// The attempt that failed (1-based).
    pub attempt: u32,
    /// Why (`HTTP 429`, `timed out`, ...).
    pub reason: String,
    /// How long the transport waits before the next attempt.
    pub wait: Duration,
}

/// Called before each retry (for progress events in the TUI and session).
pub type RetryObserver = Arc<dyn Fn(&RetryNotice) + Send + Sync>;

/// A blocking HTTP client with the retry policy. Build one per provider and reuse it.
pub struct Transport {
    client: reqwest::blocking::Client,
    config: TransportConfig,
    cancel: CancelFlag,
    observer: Option<RetryObserver>,
}

impl std::fmt::Debug for Transport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Transport").field("config", &self.config).finish_non_exhaustive()
    }
}

/// Is the URL's host a loopback address (then system proxies are bypassed)?
fn is_loopback(url: &str) -> bool {
    let Ok(u) = reqwest::Url::parse(url) else { return false };
    let Some(host) = u.host_str() else { return false };
    let bare = host.trim_start_matches('[').trim_end_matches(']');
    bare.eq_ignore_ascii_case("localhost")
        || bare.parse::<std::net::IpAddr>().is_ok_and(|a| a.is_loopback())
}

impl Transport {
    /// Builds the client for requests to `base_url`.
    pub fn new(
        config: TransportConfig,
        base_url: &str,
        cancel: CancelFlag,
    ) -> Result<Self, TransportError> {
        install_crypto_provider();
        let mut b = reqwest::blocking::Client::builder()
            .connect_timeout(config.connect_timeout)
            .timeout(config.timeout)
            .user_agent(concat!("cogent/", env!("CARGO_PKG_VERSION")));
        if is_loopback(base_url) {
            b = b.no_proxy();
        }
        let client = b.build().map_err(|e| TransportError::Setup { what: e.to_string() })?;
        Ok(Transport { client, config, cancel, observer: None })
    }

    /// Installs a function called before each retry.
    pub fn set_retry_observer(&mut self, observer: RetryObserver) {
        self.observer = Some(observer);
    }

    /// The configuration in use.
    pub fn config(&self) -> &TransportConfig {
        &self.config
    }

    /// The cancel flag this transport checks.
    pub fn cancel_flag(&self) -> &CancelFlag {
        &self.cancel
    }

    /// POSTs a JSON body and returns the 2xx reply, retrying per the policy.
    pub fn post_json(
        &self,
        url: &str,
        headers: &[Header],
        body: &serde_json::Value,
    ) -> Result<HttpReply, TransportError> {
        let body =
            serde_json::to_vec(body).map_err(|e| TransportError::Setup { what: e.to_string() })?;
        let mut map = HeaderMap::new();
        map.insert(CONTENT_TYPE, HeaderValue::from_static("application/json"));
        for h in headers {
            let name = HeaderName::from_bytes(h.name.as_bytes()).map_err(|_| {
                TransportError::Setup { what: format!("invalid header name {:?}", h.name) }
            })?;
            let mut value = HeaderValue::from_str(&h.value).map_err(|_| TransportError::Setup {
                // Never echo the value: it may be a key.
                what: format!("header {} has a value that is not valid in HTTP", h.name),
            })?;
            value.set_sensitive(h.secret);
            map.insert(name, value);
        }

        let attempts = Arc::new(Mutex::new(0u32));
        let retry_after: Arc<Mutex<Option<Duration>>> = Arc::new(Mutex::new(None));
        let backoff = ExponentialBuilder::default()
            .with_min_delay(self.config.min_backoff)
            .with_max_delay(self.config.max_backoff)
            .with_max_times(self.config.max_retries as usize)
            .with_jitter();

        let attempt = || {
            if let Ok(mut n) = attempts.lock() {
                *n += 1;
            }
            let r = self.attempt(url, &map, &body);
            if let Err(AttemptError::Status { retry_after: Some(d), .. }) = &r {
                if let Ok(mut slot) = retry_after.lock() {
                    *slot = Some((*d).min(self.config.retry_after_cap));
                }
            }
            r
        };
        let cancel = self.cancel.clone();
        let sleeper_cancel = self.cancel.clone();
        let sleeper_retry_after = Arc::clone(&retry_after);
        let result = attempt
            .retry(backoff)
            .sleep(move |d: Duration| {
                // A server's retry-after replaces the backoff delay for this one sleep.
                let wait = sleeper_retry_after
                    .lock()
                    .ok()
                    .and_then(|mut slot| slot.take())
                    .map_or(d, |ra| ra.max(Duration::from_millis(1)));
                cancellable_sleep(wait, &sleeper_cancel);
            })
            .when(move |e: &AttemptError| e.retryable() && !cancel.is_cancelled())
            .notify(|e: &AttemptError, d: Duration| {
                if let Some(observer) = &self.observer {
                    let wait = retry_after.lock().ok().and_then(|s| *s).unwrap_or(d);
                    let attempt = attempts.lock().map(|n| *n).unwrap_or(0);
                    observer(&RetryNotice {
                        url: url.to_string(),
                        attempt,
                        reason: e.describe(),
                        wait,
                    });
                }
            })
            .call();
        let attempts = attempts.lock().map(|n| *n).unwrap_or(1);
        // A reply that arrived is still returned; a failure after cancellation is "cancelled".
        if self.cancel.is_cancelled() && result.is_err() {
            return Err(TransportError::Cancelled);
        }
        let url_s = url.to_string();
        result.map(|(status, body)| HttpReply { status, body, attempts }).map_err(|e| match e {
            AttemptError::Cancelled => TransportError::Cancelled,
            AttemptError::Setup(what) => TransportError::Setup { what },
            AttemptError::Connect(what) => TransportError::Connect { url: url_s, attempts, what },
            AttemptError::Request(what) => TransportError::Request { url: url_s, attempts, what },
            AttemptError::Timeout => TransportError::Timeout {
                url: url_s,
                attempts,
                timeout_secs: self.config.timeout.as_secs_f64(),
            },
            AttemptError::Status { status, body, .. } => {
                TransportError::Status { url: url_s, status, attempts, body }
            }
            AttemptError::TooLarge => {
                TransportError::TooLarge { url: url_s, limit: self.config.max_reply_bytes }
            }
            AttemptError::Body(what) => TransportError::Body { url: url_s, attempts, what },
        })
    }

    /// One attempt, run on its own thread so that cancellation is immediate even while the
    /// request is in flight (the abandoned thread ends at the request timeout).
    fn attempt(
        &self,
        url: &str,
        headers: &HeaderMap,
        body: &[u8],
    ) -> Result<(u16, Vec<u8>), AttemptError> {
        if self.cancel.is_cancelled() {
            return Err(AttemptError::Cancelled);
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let client = self.client.clone();
        let (url_owned, headers, body) = (url.to_string(), headers.clone(), body.to_vec());
        let limit = self.config.max_reply_bytes;
        std::thread::Builder::new()
            .name("cogent-llm-http".into())
            .spawn(move || {
                let _ = tx.send(send_once(&client, &url_owned, headers, body, limit));
            })
            .map_err(|e| AttemptError::Setup(format!("cannot start the request thread: {e}")))?;
        loop {
            match rx.recv_timeout(Duration::from_millis(10)) {
                Ok(r) => return r,
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if self.cancel.is_cancelled() {
                        return Err(AttemptError::Cancelled);
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(AttemptError::Request(
                        "the request thread ended without a result".into(),
                    ))
                }
            }
        }
    }
}

/// Sends one request and reads at most `limit` bytes of the reply.
fn send_once(
    client: &reqwest::blocking::Client,
    url: &str,
    headers: HeaderMap,
    body: Vec<u8>,
    limit: usize,
) -> Result<(u16, Vec<u8>), AttemptError> {
    let resp =
        client.post(url).headers(headers).body(body).send().map_err(|e| classify_send(&e))?;
    let status = resp.status().as_u16();
    if resp.content_length().is_some_and(|n| n > limit as u64) {
        return Err(AttemptError::TooLarge);
    }
    let retry_after = parse_retry_after(resp.headers());
    let mut buf = Vec::new();
    let read = resp.take(limit as u64 + 1).read_to_end(&mut buf);
    if buf.len() > limit {
        return Err(AttemptError::TooLarge);
    }
    if let Err(e) = read {
        if is_timeout_io(&e) {
            return Err(AttemptError::Timeout);
        }
        return Err(AttemptError::Body(e.to_string()));
    }
    if (200..300).contains(&status) {
        Ok((status, buf))
    } else {
        Err(AttemptError::Status { status, retry_after, body: excerpt(&buf) })
    }
}

fn is_timeout_io(e: &std::io::Error) -> bool {
    if e.kind() == std::io::ErrorKind::TimedOut {
        return true;
    }
    let mut src: Option<&(dyn std::error::Error + 'static)> = e.get_ref().map(|r| r as _);
    while let Some(s) = src {
        if let Some(re) = s.downcast_ref::<reqwest::Error>() {
            if re.is_timeout() {
                return true;
            }
        }
        src = s.source();
    }
    false
}

fn classify_send(e: &reqwest::Error) -> AttemptError {
    if e.is_timeout() {
        AttemptError::Timeout
    } else if e.is_connect() {
        AttemptError::Connect(error_chain(e))
    } else if e.is_builder() {
        AttemptError::Setup(error_chain(e))
    } else {
        // Connection reset, closed before the status line, broken headers: worth a retry.
        AttemptError::Request(error_chain(e))
    }
}

/// The error and its sources, joined; reqwest's own message omits the interesting part.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        s.push_str(": ");
        s.push_str(&c.to_string());
        src = c.source();
    }
    s
}

/// The first 300 characters of an error body, for the message.
fn excerpt(body: &[u8]) -> String {
    let s = String::from_utf8_lossy(body);
    let t: String = s.chars().take(300).collect();
    if s.chars().count() > 300 {
        format!("{t}...")
    } else {
        t
    }
}

/// `retry-after-ms` (OpenAI), then `retry-after` as seconds or an HTTP date.
pub fn parse_retry_after(headers: &HeaderMap) -> Option<Duration> {
    if let Some(ms) = headers.get("retry-after-ms").and_then(|v| v.to_str().ok()) {
        if let Ok(ms) = ms.trim().parse::<f64>() {
            if ms.is_finite() && ms >= 0.0 {
                return Some(Duration::from_secs_f64(ms / 1000.0));
            }
        }
    }
    let v = headers.get(reqwest::header::RETRY_AFTER)?.to_str().ok()?.trim();
    parse_retry_after_value(v, chrono::Utc::now())
}

/// Parses a `retry-after` value (delta-seconds or HTTP date) relative to `now`.
pub fn parse_retry_after_value(v: &str, now: chrono::DateTime<chrono::Utc>) -> Option<Duration> {
    if let Ok(secs) = v.parse::<f64>() {
        return (secs.is_finite() && secs >= 0.0).then(|| Duration::from_secs_f64(secs));
    }
    let when = chrono::DateTime::parse_from_rfc2822(v).ok()?;
    let delta = when.with_timezone(&chrono::Utc) - now;
    Some(delta.to_std().unwrap_or(Duration::ZERO))
}

/// Sleeps `d`, waking early if `cancel` is set.
fn cancellable_sleep(d: Duration, cancel: &CancelFlag) {
    let slice = Duration::from_millis(10);
    let mut left = d;
    while !left.is_zero() && !cancel.is_cancelled() {
        let step = left.min(slice);
        std::thread::sleep(step);
        left = left.saturating_sub(step);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retry_after_forms() {
        let now = chrono::DateTime::parse_from_rfc2822("Sun, 13 Dec 2026 06:00:00 GMT")
            .map(|d| d.with_timezone(&chrono::Utc))
            .ok();
        let Some(now) = now else { panic!("test date must parse") };
        assert_eq!(parse_retry_after_value("2", now), Some(Duration::from_secs(2)));
        assert_eq!(parse_retry_after_value("0.5", now), Some(Duration::from_millis(500)));
        assert_eq!(
            parse_retry_after_value("Sun, 13 Dec 2026 06:00:07 GMT", now),
            Some(Duration::from_secs(7))
        );
        assert_eq!(
            parse_retry_after_value("Sun, 13 Dec 2026 05:00:00 GMT", now),
            Some(Duration::ZERO)
        );
        assert_eq!(parse_retry_after_value("-3", now), None);
        assert_eq!(parse_retry_after_value("soon", now), None);
    }

    #[test]
    fn loopback_detection() {
        assert!(is_loopback("http://127.0.0.1:8080/v1"));
        assert!(is_loopback("http://localhost:1/"));
        assert!(is_loopback("http://[::1]:1/"));
        assert!(!is_loopback("https://api.anthropic.com"));
    }
}
