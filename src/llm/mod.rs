//! Language-model plumbing: the five query modes, one synchronous [`Provider`] trait, typed and
//! strictly parsed replies, prompt templates, configuration, and an HTTP transport with timeouts,
//! bounded retries and cancellation.
//!
//! This is the only module that talks to the network. Nothing here caches, validates plans or
//! applies fixes: the hybrid loop does that with what these functions return. API keys are read
//! from the environment or the config file, sent in a header marked sensitive, and never logged,
//! stored, printed by `Debug`, or put into an [`Exchange`].

use std::fmt;
use std::time::Instant;

use serde::{Deserialize, Serialize};

pub mod anthropic;
pub mod config;
pub mod openai;
pub mod prompt;
pub mod replay;
pub mod reply;
pub mod transport;

pub use config::{ConfigError, LlmConfig, ProviderKind};
pub use prompt::{PromptError, PromptSet, Rendered};
pub use reply::{
    parse_reply, Feedback, FixedPlanReply, GapAnalysisReply, MissingPrecondition, ParseGoalReply,
    PreconditionSuggestion, Reply, ReplyError, ReviewReply, SubgoalsReply,
};
pub use transport::{CancelFlag, Transport, TransportConfig, TransportError};

/// The query modes of the seed's Algorithm 1, plus goal parsing and subgoal suggestion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// REVIEW_COMMONSENSE(problem, plan): does the plan violate an unstated household norm?
    ReviewCommonsense,
    /// GENERATE_FIXED_PLAN(problem, plan, feedback): a corrected plan.
    GenerateFixedPlan,
    /// GAP_ANALYSIS_FOR_DOMAIN(problem, domain, error): why is the task unsolvable, and the fix.
    GapAnalysisForDomain,
    /// PARSE_GOAL(text, domain, objects): goal atoms.
    ParseGoal,
    /// SUGGEST_SUBGOALS(problem, domain, search status): ordered subgoals and preconditions.
    SuggestSubgoals,
}

impl Mode {
    /// Every mode, in a fixed order.
    pub const ALL: [Mode; 5] = [
        Mode::ReviewCommonsense,
        Mode::GenerateFixedPlan,
        Mode::GapAnalysisForDomain,
        Mode::ParseGoal,
        Mode::SuggestSubgoals,
    ];

    /// The kebab-case name (`review-commonsense`), as serialised.
    pub fn name(self) -> &'static str {
        match self {
            Mode::ReviewCommonsense => "review-commonsense",
            Mode::GenerateFixedPlan => "generate-fixed-plan",
            Mode::GapAnalysisForDomain => "gap-analysis-for-domain",
            Mode::ParseGoal => "parse-goal",
            Mode::SuggestSubgoals => "suggest-subgoals",
        }
    }

    /// The snake-case name (`review_commonsense`): the prompt template's file stem.
    pub fn snake_name(self) -> &'static str {
        match self {
            Mode::ReviewCommonsense => "review_commonsense",
            Mode::GenerateFixedPlan => "generate_fixed_plan",
            Mode::GapAnalysisForDomain => "gap_analysis_for_domain",
            Mode::ParseGoal => "parse_goal",
            Mode::SuggestSubgoals => "suggest_subgoals",
        }
    }

    /// Parses either the kebab-case or the snake-case name.
    pub fn from_name(s: &str) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| m.name() == s || m.snake_name() == s)
    }

    /// The JSON schema of this mode's reply.
    pub fn schema(self) -> serde_json::Value {
        match self {
            Mode::ReviewCommonsense => ReviewReply::schema(),
            Mode::GenerateFixedPlan => FixedPlanReply::schema(),
            Mode::GapAnalysisForDomain => GapAnalysisReply::schema(),
            Mode::ParseGoal => ParseGoalReply::schema(),
            Mode::SuggestSubgoals => SubgoalsReply::schema(),
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One request to a model: a system prompt, a user prompt and the JSON schema of the reply.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LlmRequest {
    pub mode: Mode,
    pub system: String,
    pub prompt: String,
    /// JSON schema the reply must satisfy.
    pub schema: serde_json::Value,
    /// SHA-256 (hex) of the rendered system and user prompt (see [`prompt::Rendered`]).
    pub prompt_sha: String,
    /// The structured inputs the prompt was rendered from (canonical PDDL of the domain and
    /// problem, the plan, the feedback, the explanation). Network providers send only the
    /// prompt; the offline provider reasons over this.
    #[serde(default)]
    pub context: serde_json::Value,
}

impl LlmRequest {
    /// A request whose schema is the mode's own and whose `prompt_sha` is computed here.
    pub fn new(mode: Mode, system: impl Into<String>, prompt: impl Into<String>) -> Self {
        let system = system.into();
        let prompt = prompt.into();
        let prompt_sha = prompt::prompt_sha(&system, &prompt);
        LlmRequest {
            mode,
            system,
            prompt,
            schema: mode.schema(),
            prompt_sha,
            context: serde_json::Value::Null,
        }
    }
}

/// Token counts, when the server reports them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Usage {
    pub input_tokens: u64,
    pub output_tokens: u64,
}

/// A model's reply: the JSON text (not yet parsed), the model that answered, usage, and the raw
/// response body for recording (it never contains request headers, so never a key).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LlmResponse {
    pub text: String,
    pub model: String,
    pub usage: Option<Usage>,
    pub raw: Option<serde_json::Value>,
}

/// A language model behind one synchronous call. Implementations block the calling thread; call
/// them from a plain thread or `tokio::task::spawn_blocking`, never directly on an async task.
pub trait Provider: Send + Sync {
    /// The provider's name: `anthropic`, `openai`, `offline`, `replay`.
    fn name(&self) -> &str;
    /// The model that will answer.
    fn model(&self) -> &str;
    /// Sends one request and returns the reply text. Transport retries happen inside.
    fn complete(&self, req: &LlmRequest) -> Result<LlmResponse, LlmError>;
}

/// What went wrong talking to a model.
#[derive(Debug, thiserror::Error)]
pub enum LlmError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The server answered 2xx but the envelope was not what its wire format promises.
    #[error("{provider}: unexpected response: {what}")]
    Protocol { provider: String, what: String },
    /// The model stopped at its output-token limit; the reply is incomplete.
    #[error("{provider}: the reply was cut off at the output limit ({max_tokens} tokens)")]
    CutOff { provider: String, max_tokens: u32 },
    /// No key configured for a provider that needs one.
    #[error("{provider}: no API key: set {var}")]
    MissingKey { provider: String, var: String },
    /// Every attempt produced a reply that failed parsing or checking.
    #[error("{mode}: no valid reply after {attempts} attempt(s); last error: {last}")]
    InvalidReply { mode: Mode, attempts: u32, last: ReplyError },
    /// Anything else a provider reports (used by offline and replay providers).
    #[error("{provider}: {what}")]
    Other { provider: String, what: String },
}

/// One request/response pair, for session recording. It holds the prompt text and the reply
/// text only: never headers, never keys.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exchange {
    pub mode: Mode,
    pub provider: String,
    pub model: String,
    pub prompt_sha: String,
    /// 1-based attempt number within one typed completion.
    pub attempt: u32,
    /// The system prompt and the user prompt as sent.
    pub system: String,
    pub request: String,
    /// The reply text, when the provider returned one.
    pub response: Option<String>,
    /// Why this attempt failed (transport error, parse error, check error), if it did.
    pub error: Option<String>,
    pub usage: Option<Usage>,
    pub millis: u64,
}

/// How many characters of a rejected reply are quoted back in the retry prompt.
const QUOTE_LIMIT: usize = 2000;

/// Sends `req` and parses the reply as `T`; an invalid reply is retried (with the validation error
/// appended to the prompt) up to `max_attempts` in total. Returns the reply and every exchange.
/// On error the exchanges are dropped: use [`complete_typed_logged`] to keep them.
pub fn complete_typed<T: Reply>(
    provider: &dyn Provider,
    req: &LlmRequest,
    max_attempts: u32,
) -> Result<(T, Vec<Exchange>), LlmError> {
    let mut log = Vec::new();
    let t = complete_typed_logged(provider, req, max_attempts, |_: &T| Ok(()), &mut log)?;
    Ok((t, log))
}

/// Like [`complete_typed`], with a caller's semantic `check` (e.g. "every action name exists in
/// the domain") that is treated like a parse error: its message is sent back and the request
/// retried. Every attempt is appended to `log`, whether it succeeds or not.
pub fn complete_typed_logged<T, C>(
    provider: &dyn Provider,
    req: &LlmRequest,
    max_attempts: u32,
    check: C,
    log: &mut Vec<Exchange>,
) -> Result<T, LlmError>
where
    T: Reply,
    C: Fn(&T) -> Result<(), String>,
{
    let max_attempts = max_attempts.max(1);
    let mut current = req.clone();
    let mut last_err: Option<ReplyError> = None;
    for attempt in 1..=max_attempts {
        let started = Instant::now();
        let result = provider.complete(&current);
        let millis = u64::try_from(started.elapsed().as_millis()).unwrap_or(u64::MAX);
        let mut ex = Exchange {
            mode: current.mode,
            provider: provider.name().to_string(),
            model: provider.model().to_string(),
            prompt_sha: current.prompt_sha.clone(),
            attempt,
            system: current.system.clone(),
            request: current.prompt.clone(),
            response: None,
            error: None,
            usage: None,
            millis,
        };
        let resp = match result {
            Ok(r) => r,
            Err(e) => {
                ex.error = Some(e.to_string());
                log.push(ex);
                return Err(e);
            }
        };
        ex.response = Some(resp.text.clone());
        ex.usage = resp.usage;
        ex.model = resp.model.clone();
        let outcome = parse_reply::<T>(&resp.text).and_then(|t| {
            t.validate().map_err(|what| ReplyError::Invalid { what })?;
            check(&t).map_err(|what| ReplyError::Rejected { what })?;
            Ok(t)
        });
        match outcome {
            Ok(t) => {
                log.push(ex);
                return Ok(t);
            }
            Err(e) => {
                ex.error = Some(e.to_string());
                log.push(ex);
                current = retry_request(req, &resp.text, &e);
                last_err = Some(e);
            }
        }
    }
    Err(LlmError::InvalidReply {
        mode: req.mode,
        attempts: max_attempts,
        last: last_err.unwrap_or(ReplyError::Empty),
    })
}

/// The original request with the rejected reply and the reason appended.
fn retry_request(original: &LlmRequest, bad_reply: &str, err: &ReplyError) -> LlmRequest {
    let instruction = format!(
        "Your previous reply was rejected.\n\nReason: {err}\n\nReply again with a single JSON \
         object that matches the required schema exactly, and nothing else."
    );
    follow_up_request(original, bad_reply, &instruction)
}

/// A follow-up to `original`: its prompt, then the model's previous reply (quoted, at most 2000
/// characters) and a new instruction. Used for invalid-reply retries and for asking the full
/// action schema after a gap analysis that only named the action
/// ([`GapAnalysisReply::follow_up_prompt`]).
pub fn follow_up_request(
    original: &LlmRequest,
    previous_reply: &str,
    instruction: &str,
) -> LlmRequest {
    let quoted: String = previous_reply.chars().take(QUOTE_LIMIT).collect();
    let ellipsis = if previous_reply.chars().count() > QUOTE_LIMIT { "\n[...]" } else { "" };
    let prompt =
        format!("{}\n\n---\nPrevious reply:\n{quoted}{ellipsis}\n\n{instruction}", original.prompt);
    let prompt_sha = prompt::prompt_sha(&original.system, &prompt);
    LlmRequest {
        mode: original.mode,
        system: original.system.clone(),
        prompt,
        schema: original.schema.clone(),
        prompt_sha,
        context: original.context.clone(),
    }
}
