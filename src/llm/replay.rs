//! The `replay` provider: answers from a recorded session, deterministically and offline.
//!
//! A session file is JSON lines. Any line holding an [`Exchange`] object, at the top level or
//! nested inside an event object (`{"kind": "llm", "exchange": {...}}`), is a recorded answer;
//! other lines are ignored. A last line cut mid-way (a killed recorder) is skipped and reported
//! by [`ReplayProvider::truncated_line`].
//!
//! A request is answered by the recorded exchange with the same mode and prompt SHA, in recorded
//! order (the last one repeats once they run out). Because the retry prompt of an invalid reply
//! has its own SHA, a session's retries replay faithfully. With [`ReplayProvider::lenient`], a
//! request whose SHA was never recorded (an edited prompt template) gets the next unused
//! exchange of its mode instead of an error. A recorded failure (no response) is replayed as an
//! error.

use std::collections::{HashMap, VecDeque};
use std::path::Path;
use std::sync::Mutex;

use serde_json::Value;

use super::{Exchange, LlmError, LlmRequest, LlmResponse, Mode, Provider};

/// Answers from recorded exchanges.
#[derive(Debug)]
pub struct ReplayProvider {
    origin: String,
    model: String,
    strict: bool,
    state: Mutex<ReplayState>,
    truncated_line: Option<usize>,
}

#[derive(Debug, Default)]
struct ReplayState {
    /// (mode, prompt sha) → exchange indices, and how many were served.
    by_key: HashMap<(Mode, String), (Vec<usize>, usize)>,
    /// Unserved exchange indices per mode, in recorded order (lenient matching).
    by_mode: HashMap<Mode, VecDeque<usize>>,
    exchanges: Vec<Exchange>,
}

fn other(what: String) -> LlmError {
    LlmError::Other { provider: "replay".into(), what }
}

/// Every `Exchange` object inside `v`, depth first.
fn collect(v: &Value, out: &mut Vec<Exchange>) {
    match v {
        Value::Object(m) => {
            if m.contains_key("mode") && m.contains_key("prompt_sha") && m.contains_key("attempt") {
                if let Ok(ex) = serde_json::from_value::<Exchange>(v.clone()) {
                    out.push(ex);
                    return;
                }
            }
            m.values().for_each(|c| collect(c, out));
        }
        Value::Array(a) => a.iter().for_each(|c| collect(c, out)),
        _ => {}
    }
}

impl ReplayProvider {
    /// Reads a session file.
    pub fn open(path: &Path) -> Result<Self, LlmError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| other(format!("{}: cannot read the session: {e}", path.display())))?;
        let mut exchanges = Vec::new();
        let mut truncated_line = None;
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            match serde_json::from_str::<Value>(line) {
                Ok(v) => collect(&v, &mut exchanges),
                // A cut last line is what a killed recorder leaves; anything else is damage.
                Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => {
                    truncated_line = Some(i + 1)
                }
                Err(e) => {
                    return Err(other(format!(
                        "{}:{}: not a JSON line: {e}",
                        path.display(),
                        i + 1
                    )))
                }
            }
        }
        let mut p = Self::from_exchanges(exchanges, path.display().to_string());
        p.truncated_line = truncated_line;
        Ok(p)
    }

    /// A provider over exchanges already in memory (`origin` names them in errors).
    pub fn from_exchanges(exchanges: Vec<Exchange>, origin: impl Into<String>) -> Self {
        let model = exchanges.first().map_or_else(|| "replay".to_string(), |e| e.model.clone());
        let mut st = ReplayState::default();
        for (i, ex) in exchanges.iter().enumerate() {
            st.by_key.entry((ex.mode, ex.prompt_sha.clone())).or_default().0.push(i);
            st.by_mode.entry(ex.mode).or_default().push_back(i);
        }
        st.exchanges = exchanges;
        ReplayProvider {
            origin: origin.into(),
            model,
            strict: true,
            state: Mutex::new(st),
            truncated_line: None,
        }
    }

    /// Falls back to the next unused exchange of the same mode when a prompt SHA is unknown.
    pub fn lenient(mut self) -> Self {
        self.strict = false;
        self
    }

    /// How many exchanges were recorded.
    pub fn len(&self) -> usize {
        self.state.lock().map_or(0, |s| s.exchanges.len())
    }

    /// No exchange recorded at all?
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The 1-based line number of a cut last line that was skipped, if any.
    pub fn truncated_line(&self) -> Option<usize> {
        self.truncated_line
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
        let mut st = self.state.lock().map_err(|_| other("the replay state is poisoned".into()))?;
        let key = (req.mode, req.prompt_sha.clone());
        let picked = match st.by_key.get_mut(&key) {
            Some((idx, served)) => {
                let i = idx.get(*served).or(idx.last()).copied();
                *served += 1;
                i
            }
            None => None,
        };
        let picked = match picked {
            Some(i) => {
                if let Some(q) = st.by_mode.get_mut(&req.mode) {
                    q.retain(|&j| j != i);
                }
                Some(i)
            }
            None if !self.strict => st.by_mode.get_mut(&req.mode).and_then(VecDeque::pop_front),
            None => None,
        };
        let Some(ex) = picked.and_then(|i| st.exchanges.get(i)) else {
            return Err(other(format!(
                "{}: no recorded {} reply for prompt {}",
                self.origin,
                req.mode,
                req.prompt_sha.get(..12).unwrap_or(&req.prompt_sha)
            )));
        };
        match &ex.response {
            Some(text) => Ok(LlmResponse {
                text: text.clone(),
                model: ex.model.clone(),
                usage: ex.usage,
                raw: None,
            }),
            None => Err(other(format!(
                "recorded failure: {}",
                ex.error.as_deref().unwrap_or("no response was recorded")
            ))),
        }
    }
}
