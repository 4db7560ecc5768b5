//! OpenAI-compatible chat completions (`POST {base}/chat/completions`): OpenAI itself, Ollama,
//! vLLM, llama.cpp's server. Structured replies use `response_format: json_schema` (strict);
//! a server that refuses that (HTTP 400/422 naming `response_format`/`json_schema`) is asked
//! again with `json_object`, then with no `response_format` at all, the schema moving into the
//! system prompt. The level that worked is remembered for later requests.

use std::sync::atomic::{AtomicU8, Ordering};

use serde_json::{json, Value};

use super::config::ApiKey;
use super::transport::{Header, Transport, TransportConfig, TransportError};
use super::{LlmError, LlmRequest, LlmResponse, Provider, Usage};
use crate::cancel::CancelToken;

/// Default API base.
pub const DEFAULT_BASE_URL: &str = "https://api.openai.com/v1";
/// Default model.
pub const DEFAULT_MODEL: &str = "gpt-4o-mini";

/// How the reply's structure is requested, strongest first.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u8)]
pub enum Structured {
    /// `response_format: {"type": "json_schema", "json_schema": {..., "strict": true}}`.
    #[default]
    JsonSchema = 0,
    /// `response_format: {"type": "json_object"}`, schema in the system prompt.
    JsonObject = 1,
    /// No `response_format`, schema in the system prompt.
    Plain = 2,
}

impl Structured {
    fn from_u8(v: u8) -> Structured {
        match v {
            0 => Structured::JsonSchema,
            1 => Structured::JsonObject,
            _ => Structured::Plain,
        }
    }
    fn weaker(self) -> Option<Structured> {
        match self {
            Structured::JsonSchema => Some(Structured::JsonObject),
            Structured::JsonObject => Some(Structured::Plain),
            Structured::Plain => None,
        }
    }
}

/// Settings of the OpenAI-compatible provider.
#[derive(Clone, Debug)]
pub struct OpenAiConfig {
    pub base_url: String,
    pub model: String,
    /// Optional: local servers usually need none.
    pub api_key: Option<ApiKey>,
    /// Sent as `max_tokens` when set.
    pub max_tokens: Option<u32>,
    pub structured: Structured,
    pub transport: TransportConfig,
}

impl Default for OpenAiConfig {
    fn default() -> Self {
        OpenAiConfig {
            base_url: DEFAULT_BASE_URL.into(),
            model: DEFAULT_MODEL.into(),
            api_key: None,
            max_tokens: None,
            structured: Structured::JsonSchema,
            transport: TransportConfig::default(),
        }
    }
}

/// The OpenAI-compatible provider.
#[derive(Debug)]
pub struct OpenAiProvider {
    config: OpenAiConfig,
    transport: Transport,
    url: String,
    level: AtomicU8,
}

impl OpenAiProvider {
    /// Builds the provider.
    pub fn new(config: OpenAiConfig, cancel: CancelToken) -> Result<Self, LlmError> {
        let base = config.base_url.trim_end_matches('/').to_string();
        let transport = Transport::new(config.transport.clone(), &base, cancel)?;
        let url = format!("{base}/chat/completions");
        let level = AtomicU8::new(config.structured as u8);
        Ok(OpenAiProvider { config, transport, url, level })
    }

    /// The structured-output level currently in use.
    pub fn structured(&self) -> Structured {
        Structured::from_u8(self.level.load(Ordering::SeqCst))
    }

    /// The request body for `req` at a structured-output level.
    pub fn request_body(&self, req: &LlmRequest, level: Structured) -> Value {
        let system = match level {
            Structured::JsonSchema => req.system.clone(),
            Structured::JsonObject | Structured::Plain => {
                super::prompt::with_schema_instruction(&req.system, &req.schema)
            }
        };
        let mut body = json!({
            "model": self.config.model,
            "messages": [
                {"role": "system", "content": system},
                {"role": "user", "content": req.prompt},
            ],
        });
        if !req.images.is_empty() {
            let mut content = vec![json!({"type": "text", "text": req.prompt})];
            content.extend(
                req.images
                    .iter()
                    .map(|i| json!({"type": "image_url", "image_url": {"url": i.data_url()}})),
            );
            body["messages"][1]["content"] = json!(content);
        }
        if let Some(n) = self.config.max_tokens {
            body["max_tokens"] = json!(n);
        }
        match level {
            Structured::JsonSchema => {
                body["response_format"] = json!({
                    "type": "json_schema",
                    "json_schema": {"name": req.mode.snake_name(), "schema": req.schema, "strict": true},
                });
            }
            Structured::JsonObject => body["response_format"] = json!({"type": "json_object"}),
            Structured::Plain => {}
        }
        body
    }

    /// Calls `observer` before each transport retry (429, 5xx, timeouts...).
    pub fn with_retry_observer(mut self, observer: super::transport::RetryObserver) -> Self {
        self.transport.set_retry_observer(observer);
        self
    }

    fn protocol(what: impl Into<String>) -> LlmError {
        LlmError::Protocol { provider: "openai".into(), what: what.into() }
    }
}

/// Does a 400/422 body say the server does not support the requested `response_format`?
fn refuses_format(e: &TransportError) -> bool {
    match e {
        TransportError::Status { status: 400 | 422, body, .. } => {
            let b = body.to_lowercase();
            b.contains("response_format") || b.contains("json_schema") || b.contains("json_object")
        }
        _ => false,
    }
}

impl Provider for OpenAiProvider {
    fn name(&self) -> &str {
        "openai"
    }

    fn model(&self) -> &str {
        &self.config.model
    }

    fn complete(&self, req: &LlmRequest) -> Result<LlmResponse, LlmError> {
        let mut headers = Vec::new();
        if let Some(k) = self.config.api_key.as_ref().filter(|k| !k.expose().trim().is_empty()) {
            headers.push(Header {
                name: "authorization",
                value: format!("Bearer {}", k.expose()),
                secret: true,
            });
        }
        let mut level = self.structured();
        let reply = loop {
            match self.transport.post_json(&self.url, &headers, &self.request_body(req, level)) {
                Ok(r) => break r,
                Err(e) if refuses_format(&e) => match level.weaker() {
                    Some(w) => {
                        level = w;
                        self.level.store(w as u8, Ordering::SeqCst);
                    }
                    None => return Err(e.into()),
                },
                Err(e) => return Err(e.into()),
            }
        };
        let raw: Value = serde_json::from_slice(&reply.body)
            .map_err(|e| Self::protocol(format!("the body is not JSON: {e}")))?;
        let model =
            raw.get("model").and_then(Value::as_str).unwrap_or(&self.config.model).to_string();
        let usage = raw.get("usage").map(|u| Usage {
            input_tokens: u.get("prompt_tokens").and_then(Value::as_u64).unwrap_or(0),
            output_tokens: u.get("completion_tokens").and_then(Value::as_u64).unwrap_or(0),
        });
        let choice = raw
            .get("choices")
            .and_then(Value::as_array)
            .and_then(|c| c.first())
            .ok_or_else(|| Self::protocol("no `choices`"))?;
        if choice.get("finish_reason").and_then(Value::as_str) == Some("length") {
            return Err(LlmError::CutOff {
                provider: "openai".into(),
                max_tokens: self.config.max_tokens.unwrap_or(0),
            });
        }
        let message =
            choice.get("message").ok_or_else(|| Self::protocol("no `message` in the choice"))?;
        if let Some(refusal) = message.get("refusal").and_then(Value::as_str) {
            return Err(Self::protocol(format!("the model refused: {refusal}")));
        }
        let text = message
            .get("content")
            .and_then(Value::as_str)
            .ok_or_else(|| Self::protocol("the message has no text `content`"))?
            .to_string();
        Ok(LlmResponse { text, model, usage, raw: Some(raw) })
    }
}
