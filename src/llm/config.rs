//! LLM configuration: built-in defaults, then a TOML file (`cogent/config.toml` in the user's
//! config directory, or `COGENT_CONFIG`), then environment variables, which win:
//! `COGENT_LLM` (provider), `ANTHROPIC_API_KEY`, `ANTHROPIC_BASE_URL`, `ANTHROPIC_MODEL`,
//! `OPENAI_API_KEY`, `OPENAI_BASE_URL`, `OPENAI_MODEL`, `COGENT_PROMPTS` (prompts directory).
//!
//! The provider defaults to `offline`: a network provider is only used when chosen explicitly,
//! so a key lying in the environment never spends money by surprise. Keys are held in
//! [`ApiKey`], which has no `Display` or `Serialize` and a redacted `Debug`; nothing here writes.
//!
//! ```toml
//! provider = "anthropic"        # offline | anthropic | openai | replay:FILE
//! max_attempts = 3              # typed-reply attempts (invalid replies are retried)
//! prompts_dir = "/path/to/prompts"
//! [anthropic]
//! model = "claude-sonnet-4-5"
//! base_url = "https://api.anthropic.com"
//! max_tokens = 8192
//! structured = "tool"           # tool | json-text
//! [openai]
//! model = "gpt-4o-mini"
//! base_url = "http://127.0.0.1:11434/v1"
//! structured = "json-schema"    # json-schema | json-object | plain
//! [transport]
//! connect_timeout_secs = 10
//! timeout_secs = 60              # per attempt; at most 1 + max_retries attempts
//! max_retries = 2
//! retry_after_cap_secs = 30
//! max_reply_bytes = 2097152
//! ```

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use serde::Deserialize;

use super::anthropic::{self, AnthropicConfig, AnthropicProvider};
use super::openai::{self, OpenAiConfig, OpenAiProvider};
use super::transport::TransportConfig;
use super::{LlmError, Provider};
use crate::cancel::CancelToken;

/// An API key. It can be read, but it cannot be printed, serialised or formatted by accident.
#[derive(Clone, PartialEq, Eq, Deserialize)]
#[serde(transparent)]
pub struct ApiKey(String);

impl ApiKey {
    /// Wraps a key.
    pub fn new(key: impl Into<String>) -> Self {
        ApiKey(key.into())
    }
    /// The key itself, for the one header that carries it.
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("ApiKey(<redacted>)")
    }
}

/// Which provider answers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ProviderKind {
    Offline,
    Anthropic,
    OpenAi,
    /// Answers from a recorded session file.
    Replay(PathBuf),
}

impl FromStr for ProviderKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        match s.to_ascii_lowercase().as_str() {
            "offline" => Ok(ProviderKind::Offline),
            "anthropic" | "claude" => Ok(ProviderKind::Anthropic),
            "openai" | "openai-compatible" => Ok(ProviderKind::OpenAi),
            _ => match s.strip_prefix("replay:") {
                Some(f) if !f.is_empty() => Ok(ProviderKind::Replay(PathBuf::from(f))),
                _ => Err(format!(
                    "unknown LLM provider {s:?}: expected offline, anthropic, openai or replay:FILE"
                )),
            },
        }
    }
}

impl fmt::Display for ProviderKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProviderKind::Offline => f.write_str("offline"),
            ProviderKind::Anthropic => f.write_str("anthropic"),
            ProviderKind::OpenAi => f.write_str("openai"),
            ProviderKind::Replay(p) => write!(f, "replay:{}", p.display()),
        }
    }
}

/// A configuration problem, naming the file and line where there is one.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: cannot read: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}:{column}: {message}")]
    Parse { path: PathBuf, line: usize, column: usize, message: String },
    #[error("{origin}: {message}")]
    Invalid { origin: String, message: String },
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileConfig {
    provider: Option<String>,
    max_attempts: Option<u32>,
    prompts_dir: Option<PathBuf>,
    #[serde(default)]
    anthropic: FileProvider,
    #[serde(default)]
    openai: FileProvider,
    #[serde(default)]
    transport: FileTransport,
    /// The `[cache]` table belongs to the cache (`cache::config`); it is not read here.
    #[serde(default, rename = "cache")]
    _cache: Option<toml::Value>,
    /// The `[commonsense]` table belongs to the reasoner (`commonsense::config`).
    #[serde(default, rename = "commonsense")]
    _commonsense: Option<toml::Value>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileProvider {
    model: Option<String>,
    base_url: Option<String>,
    api_key: Option<ApiKey>,
    max_tokens: Option<u32>,
    structured: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileTransport {
    connect_timeout_secs: Option<f64>,
    timeout_secs: Option<f64>,
    max_retries: Option<u32>,
    min_backoff_ms: Option<u64>,
    max_backoff_ms: Option<u64>,
    retry_after_cap_secs: Option<f64>,
    max_reply_bytes: Option<usize>,
}

/// The resolved configuration.
#[derive(Clone, Debug)]
pub struct LlmConfig {
    pub provider: ProviderKind,
    /// Attempts per typed completion (see [`super::complete_typed`]).
    pub max_attempts: u32,
    /// Directory of prompt templates overriding the built-in ones.
    pub prompts_dir: Option<PathBuf>,
    pub anthropic: AnthropicConfig,
    pub openai: OpenAiConfig,
    /// The file that was read, if any.
    pub source: Option<PathBuf>,
}

impl Default for LlmConfig {
    fn default() -> Self {
        LlmConfig {
            provider: ProviderKind::Offline,
            max_attempts: 3,
            prompts_dir: None,
            anthropic: AnthropicConfig::default(),
            openai: OpenAiConfig::default(),
            source: None,
        }
    }
}

/// `COGENT_CONFIG`, else `<config dir>/cogent/config.toml`.
pub fn default_config_path() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("COGENT_CONFIG").filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    directories::ProjectDirs::from("", "", "cogent").map(|d| d.config_dir().join("config.toml"))
}

fn secs(origin: &str, field: &str, v: f64) -> Result<Duration, ConfigError> {
    Duration::try_from_secs_f64(v).map_err(|_| ConfigError::Invalid {
        origin: origin.to_string(),
        message: format!("{field} = {v} is not a valid number of seconds"),
    })
}

/// Line and column (1-based) of byte `offset` in `text`.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

impl LlmConfig {
    /// Reads the default config file (a missing file means defaults) and the process environment.
    pub fn load() -> Result<Self, ConfigError> {
        let path = default_config_path();
        let path = path.filter(|p| p.exists());
        Self::resolve(path.as_deref(), |k| std::env::var(k).ok())
    }

    /// Defaults, then `file` (which must exist if given), then `env` overrides.
    pub fn resolve(
        file: Option<&Path>,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<Self, ConfigError> {
        let mut cfg = LlmConfig::default();
        let fc = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|source| ConfigError::Read { path: path.to_path_buf(), source })?;
                let fc: FileConfig = toml::from_str(&text).map_err(|e| {
                    let (line, column) = e.span().map_or((1, 1), |s| line_col(&text, s.start));
                    ConfigError::Parse {
                        path: path.to_path_buf(),
                        line,
                        column,
                        message: e.message().trim().to_string(),
                    }
                })?;
                cfg.source = Some(path.to_path_buf());
                fc
            }
            None => FileConfig::default(),
        };
        let origin = file.map_or_else(|| "config".to_string(), |p| p.display().to_string());
        cfg.apply_file(fc, &origin)?;
        cfg.apply_env(&env)?;
        Ok(cfg)
    }

    fn apply_file(&mut self, fc: FileConfig, origin: &str) -> Result<(), ConfigError> {
        let invalid =
            |message: String| ConfigError::Invalid { origin: origin.to_string(), message };
        if let Some(p) = fc.provider {
            self.provider = p.parse().map_err(invalid)?;
        }
        if let Some(n) = fc.max_attempts {
            self.max_attempts = n.max(1);
        }
        if fc.prompts_dir.is_some() {
            self.prompts_dir = fc.prompts_dir;
        }
        let t = fc.transport;
        let mut tc = TransportConfig::default();
        if let Some(v) = t.connect_timeout_secs {
            tc.connect_timeout = secs(origin, "transport.connect_timeout_secs", v)?;
        }
        if let Some(v) = t.timeout_secs {
            tc.timeout = secs(origin, "transport.timeout_secs", v)?;
        }
        if let Some(v) = t.retry_after_cap_secs {
            tc.retry_after_cap = secs(origin, "transport.retry_after_cap_secs", v)?;
        }
        if let Some(v) = t.max_retries {
            tc.max_retries = v;
        }
        if let Some(v) = t.min_backoff_ms {
            tc.min_backoff = Duration::from_millis(v);
        }
        if let Some(v) = t.max_backoff_ms {
            tc.max_backoff = Duration::from_millis(v);
        }
        if let Some(v) = t.max_reply_bytes {
            tc.max_reply_bytes = v;
        }
        self.anthropic.transport = tc.clone();
        self.openai.transport = tc;

        let a = fc.anthropic;
        if let Some(v) = a.model {
            self.anthropic.model = v;
        }
        if let Some(v) = a.base_url {
            self.anthropic.base_url = v;
        }
        if a.api_key.is_some() {
            self.anthropic.api_key = a.api_key;
        }
        if let Some(v) = a.max_tokens {
            self.anthropic.max_tokens = v;
        }
        if let Some(s) = a.structured {
            self.anthropic.structured = match s.as_str() {
                "tool" => anthropic::Structured::Tool,
                "json-text" | "json" => anthropic::Structured::JsonText,
                _ => {
                    return Err(invalid(format!(
                        "anthropic.structured = {s:?}: expected tool or json-text"
                    )))
                }
            };
        }
        let o = fc.openai;
        if let Some(v) = o.model {
            self.openai.model = v;
        }
        if let Some(v) = o.base_url {
            self.openai.base_url = v;
        }
        if o.api_key.is_some() {
            self.openai.api_key = o.api_key;
        }
        if o.max_tokens.is_some() {
            self.openai.max_tokens = o.max_tokens;
        }
        if let Some(s) = o.structured {
            self.openai.structured = match s.as_str() {
                "json-schema" => openai::Structured::JsonSchema,
                "json-object" => openai::Structured::JsonObject,
                "plain" => openai::Structured::Plain,
                _ => {
                    return Err(invalid(format!(
                        "openai.structured = {s:?}: expected json-schema, json-object or plain"
                    )))
                }
            };
        }
        Ok(())
    }

    fn apply_env(&mut self, env: &impl Fn(&str) -> Option<String>) -> Result<(), ConfigError> {
        let get = |k: &str| env(k).filter(|v| !v.trim().is_empty());
        if let Some(p) = get("COGENT_LLM") {
            self.provider = p
                .parse()
                .map_err(|message| ConfigError::Invalid { origin: "COGENT_LLM".into(), message })?;
        }
        if let Some(v) = get("COGENT_PROMPTS") {
            self.prompts_dir = Some(PathBuf::from(v));
        }
        if let Some(v) = get("ANTHROPIC_API_KEY") {
            self.anthropic.api_key = Some(ApiKey::new(v));
        }
        if let Some(v) = get("ANTHROPIC_BASE_URL") {
            self.anthropic.base_url = v;
        }
        if let Some(v) = get("ANTHROPIC_MODEL") {
            self.anthropic.model = v;
        }
        if let Some(v) = get("OPENAI_API_KEY") {
            self.openai.api_key = Some(ApiKey::new(v));
        }
        if let Some(v) = get("OPENAI_BASE_URL") {
            self.openai.base_url = v;
        }
        if let Some(v) = get("OPENAI_MODEL") {
            self.openai.model = v;
        }
        Ok(())
    }

    /// Builds the network provider `kind`: `anthropic` or `openai`. `None` for `offline` and
    /// `replay`, which are built above this module.
    pub fn build_provider(
        &self,
        kind: &ProviderKind,
        cancel: CancelToken,
    ) -> Result<Option<Box<dyn Provider>>, LlmError> {
        Ok(match kind {
            ProviderKind::Anthropic => {
                Some(Box::new(AnthropicProvider::new(self.anthropic.clone(), cancel)?))
            }
            ProviderKind::OpenAi => {
                Some(Box::new(OpenAiProvider::new(self.openai.clone(), cancel)?))
            }
            // Replay reads a session file, which the session layer owns; offline needs the
            // planner: both are built above this module.
            ProviderKind::Replay(_) | ProviderKind::Offline => None,
        })
    }

    /// The prompt templates to use: `prompts_dir` (config or `COGENT_PROMPTS`) over the
    /// built-in ones.
    pub fn prompt_set(&self) -> super::prompt::PromptSet {
        match &self.prompts_dir {
            Some(d) => super::prompt::PromptSet::with_dir(d),
            None => super::prompt::PromptSet::builtin(),
        }
    }
}
