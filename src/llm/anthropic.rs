//! The Anthropic Messages API (`POST {base}/v1/messages`). Structured replies come through tool
//! use: one tool, `reply`, whose `input_schema` is the reply schema, forced with `tool_choice`;
//! its `input` is the reply. The plain-JSON mode asks for JSON text instead (for proxies that
//! do not pass tools through).

use serde_json::{json, Value};

use super::config::ApiKey;
use super::transport::{Header, Transport, TransportConfig};
use super::{LlmError, LlmRequest, LlmResponse, Provider, Usage};
use crate::cancel::CancelToken;

/// Default API base.
pub const DEFAULT_BASE_URL: &str = "https://api.anthropic.com";
/// Default model: a current Claude Sonnet.
pub const DEFAULT_MODEL: &str = "claude-sonnet-4-5";
/// The API version header value.
pub const API_VERSION: &str = "2023-06-01";
/// Name of the single tool that carries the structured reply.
pub const TOOL_NAME: &str = "reply";

/// How the reply's structure is requested.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Structured {
    /// A forced tool call whose input schema is the reply schema.
    #[default]
    Tool,
    /// JSON text, with the schema in the system prompt.
    JsonText,
}

/// Settings of the Anthropic provider.
#[derive(Clone, Debug)]
pub struct AnthropicConfig {
    pub base_url: String,
    pub model: String,
    pub api_key: Option<ApiKey>,
    pub max_tokens: u32,
    pub structured: Structured,
    pub transport: TransportConfig,
}

impl Default for AnthropicConfig {
    fn default() -> Self {
        AnthropicConfig {
            base_url: DEFAULT_BASE_URL.into(),
            model: DEFAULT_MODEL.into(),
            api_key: None,
            max_tokens: 8192,
            structured: Structured::Tool,
            transport: TransportConfig::default(),
        }
    }
}

/// The Anthropic provider.
#[derive(Debug)]
pub struct AnthropicProvider {
    config: AnthropicConfig,
    transport: Transport,
    url: String,
}

impl AnthropicProvider {
    /// Builds the provider; fails without a key.
    pub fn new(config: AnthropicConfig, cancel: CancelToken) -> Result<Self, LlmError> {
        if config.api_key.as_ref().is_none_or(|k| k.expose().trim().is_empty()) {
            return Err(LlmError::MissingKey {
                provider: "anthropic".into(),
                var: "ANTHROPIC_API_KEY".into(),
            });
        }
        let base = config.base_url.trim_end_matches('/').to_string();
        let transport = Transport::new(config.transport.clone(), &base, cancel)?;
        let url = format!("{base}/v1/messages");
        Ok(AnthropicProvider { config, transport, url })
    }

    /// The request body for `req` (public so tests and session viewers can show it).
    pub fn request_body(&self, req: &LlmRequest) -> Value {
        let mut body = json!({
            "model": self.config.model,
            "max_tokens": self.config.max_tokens,
            "system": req.system,
            "messages": [{"role": "user", "content": req.prompt}],
        });
        if !req.images.is_empty() {
            let mut content: Vec<Value> = req
                .images
                .iter()
                .map(|i| {
                    json!({"type": "image", "source": {
                        "type": "base64", "media_type": i.media_type, "data": i.data_base64,
                    }})
                })
                .collect();
            content.push(json!({"type": "text", "text": req.prompt}));
            body["messages"] = json!([{"role": "user", "content": content}]);
        }
        match self.config.structured {
            Structured::Tool => {
                body["tools"] = json!([{
                    "name": TOOL_NAME,
                    "description": format!("Return the {} reply. Call this tool exactly once.", req.mode),
                    "input_schema": req.schema,
                }]);
                body["tool_choice"] = json!({"type": "tool", "name": TOOL_NAME});
            }
            Structured::JsonText => {
                body["system"] =
                    Value::String(super::prompt::with_schema_instruction(&req.system, &req.schema));
            }
        }
        body
    }

    /// Calls `observer` before each transport retry (429, 5xx, timeouts...).
    pub fn with_retry_observer(mut self, observer: super::transport::RetryObserver) -> Self {
        self.transport.set_retry_observer(observer);
        self
    }

    fn protocol(what: impl Into<String>) -> LlmError {
        LlmError::Protocol { provider: "anthropic".into(), what: what.into() }
    }
}

impl Provider for AnthropicProvider {
    fn name(&self) -> &str {
        "anthropic"
    }

    fn model(&self) -> &str {
        &self.config.model
    }

    fn complete(&self, req: &LlmRequest) -> Result<LlmResponse, LlmError> {
        let key = self.config.api_key.as_ref().map(|k| k.expose().to_string()).unwrap_or_default();
        let headers = [
            Header { name: "x-api-key", value: key, secret: true },
            Header { name: "anthropic-version", value: API_VERSION.into(), secret: false },
        ];
        let reply = self.transport.post_json(&self.url, &headers, &self.request_body(req))?;
        let raw: Value = serde_json::from_slice(&reply.body)
            .map_err(|e| Self::protocol(format!("the body is not JSON: {e}")))?;
        let model =
            raw.get("model").and_then(Value::as_str).unwrap_or(&self.config.model).to_string();
        let usage = raw.get("usage").map(|u| Usage {
            input_tokens: u.get("input_tokens").and_then(Value::as_u64).unwrap_or(0),
            output_tokens: u.get("output_tokens").and_then(Value::as_u64).unwrap_or(0),
        });
        if raw.get("stop_reason").and_then(Value::as_str) == Some("max_tokens") {
            return Err(LlmError::CutOff {
                provider: "anthropic".into(),
                max_tokens: self.config.max_tokens,
            });
        }
        let content = raw
            .get("content")
            .and_then(Value::as_array)
            .ok_or_else(|| Self::protocol("no `content` array"))?;
        let tool_input = content.iter().find_map(|b| {
            (b.get("type").and_then(Value::as_str) == Some("tool_use")
                && b.get("name").and_then(Value::as_str) == Some(TOOL_NAME))
            .then(|| b.get("input"))
            .flatten()
        });
        let text = match tool_input {
            Some(input) => {
                serde_json::to_string(input).map_err(|e| Self::protocol(e.to_string()))?
            }
            None => {
                let texts: Vec<&str> = content
                    .iter()
                    .filter(|b| b.get("type").and_then(Value::as_str) == Some("text"))
                    .filter_map(|b| b.get("text").and_then(Value::as_str))
                    .collect();
                if texts.is_empty() {
                    return Err(Self::protocol(
                        "the reply has neither a `reply` tool call nor text",
                    ));
                }
                texts.join("\n")
            }
        };
        Ok(LlmResponse { text, model, usage, raw: Some(raw) })
    }
}
