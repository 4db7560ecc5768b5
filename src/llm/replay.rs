//! The `replay` provider: answers from a recorded list of exchanges, in order. A request whose
//! mode differs from the next recorded one is a divergence and fails with a message naming both;
//! so does running out of recorded replies. Prompt hashes that differ from the recording (an
//! edited template) do not fail the call, but are collected for the caller to report.
//!
//! The recording itself is read elsewhere (the session module builds this provider from a file).

use std::sync::Mutex;

use super::{Exchange, LlmError, LlmRequest, LlmResponse, Mode, Provider};

/// A prompt that hashed differently from the recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PromptMismatch {
    /// 1-based position of the exchange in the recording.
    pub index: usize,
    pub mode: Mode,
    pub recorded: String,
    pub actual: String,
}

#[derive(Default)]
struct State {
    next: usize,
    mismatches: Vec<PromptMismatch>,
}

/// Answers from recorded exchanges.
pub struct ReplayProvider {
    exchanges: Vec<Exchange>,
    model: String,
    state: Mutex<State>,
}

impl ReplayProvider {
    /// A provider that will answer with `exchanges`, in order.
    pub fn new(exchanges: Vec<Exchange>) -> Self {
        let model = exchanges.first().map(|e| e.model.clone()).unwrap_or_else(|| "replay".into());
        ReplayProvider { exchanges, model, state: Mutex::new(State::default()) }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// How many recorded exchanges were used so far.
    pub fn used(&self) -> usize {
        self.lock().next
    }

    /// How many recorded exchanges are still unanswered.
    pub fn remaining(&self) -> usize {
        self.exchanges.len().saturating_sub(self.used())
    }

    /// Prompts that hashed differently from the recording.
    pub fn prompt_mismatches(&self) -> Vec<PromptMismatch> {
        self.lock().mismatches.clone()
    }

    fn err(what: String) -> LlmError {
        LlmError::Other { provider: "replay".into(), what }
    }
}

impl Provider for ReplayProvider {
    fn name(&self) -> &str {
        "replay"
    }

    fn model(&self) -> &str {
        &self.model
    }

    fn complete(&self, req: &LlmRequest) -> Result<LlmResponse, LlmError> {
        let mut st = self.lock();
        let index = st.next + 1;
        let Some(ex) = self.exchanges.get(st.next) else {
            return Err(Self::err(format!(
                "divergence: request {index} ({}) but the recording has only {} exchange(s)",
                req.mode,
                self.exchanges.len()
            )));
        };
        if ex.mode != req.mode {
            return Err(Self::err(format!(
                "divergence at exchange {index}: the run asked {} but the recording has {}",
                req.mode, ex.mode
            )));
        }
        st.next += 1;
        if ex.prompt_sha != req.prompt_sha {
            st.mismatches.push(PromptMismatch {
                index,
                mode: ex.mode,
                recorded: ex.prompt_sha.clone(),
                actual: req.prompt_sha.clone(),
            });
        }
        match &ex.response {
            Some(text) => Ok(LlmResponse {
                text: text.clone(),
                model: ex.model.clone(),
                usage: ex.usage,
                raw: None,
            }),
            None => Err(Self::err(format!(
                "recorded failure at exchange {index} ({}): {}",
                ex.mode,
                ex.error.as_deref().unwrap_or("no reply")
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ex(mode: Mode, response: Option<&str>) -> Exchange {
        Exchange {
            mode,
            provider: "offline".into(),
            model: "offline-1".into(),
            prompt_sha: "abc".into(),
            attempt: 1,
            system: String::new(),
            request: String::new(),
            response: response.map(str::to_string),
            error: response.is_none().then(|| "timeout".to_string()),
            usage: None,
            millis: 1,
        }
    }

    #[test]
    fn answers_in_order_and_names_divergences() {
        let p = ReplayProvider::new(vec![
            ex(Mode::ReviewCommonsense, Some("{\"a\":1}")),
            ex(Mode::GenerateFixedPlan, None),
        ]);
        let review = LlmRequest::new(Mode::ReviewCommonsense, "s", "p");
        let r = p.complete(&review).map(|r| r.text);
        assert_eq!(r.ok().as_deref(), Some("{\"a\":1}"));
        assert_eq!(p.prompt_mismatches().len(), 1, "the recorded hash was a placeholder");
        // Wrong mode: a divergence that names both modes, and nothing is consumed.
        let e = p.complete(&review).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("exchange 2") && e.contains("generate-fixed-plan"), "{e}");
        assert_eq!(p.remaining(), 1);
        // A recorded failure replays as a failure.
        let fixed = LlmRequest::new(Mode::GenerateFixedPlan, "s", "p");
        let e = p.complete(&fixed).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("timeout"), "{e}");
        // Exhausted.
        let e = p.complete(&fixed).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("only 2"), "{e}");
    }
}
