//! Sessions: every TUI run recorded as an append-only JSONL file (`<data dir>/cogent/sessions/<timestamp>-<slug>.jsonl`;
//! the repository's `sessions/` holds only the shipped examples),
//! read back with errors that name the line, and replayed deterministically.
//!
//! - [`record`]: the schema (one [`Record`] per line, a versioned [`Header`] first).
//! - [`writer`]: the [`Recorder`] (append, flush per line, secrets scrubbed).
//! - [`reader`]: [`read_session`] (a truncated final line is tolerated and reported).
//! - [`replay`]: the recorded runs as inputs for the hybrid loop: the exchanges for the `replay`
//!   provider and the decisions for the [`replay::RecordedApprover`].
//!
//! Invariant: API keys and authorization headers never reach a session file: the hybrid events
//! carry prompts and replies only, and the writer scrubs any configured key value and anything
//! shaped like a key or an `Authorization` header before a line is written.

pub mod reader;
pub mod record;
pub mod replay;
pub mod writer;

pub use reader::{read_session, Session, SessionError};
pub use record::{GoalRecord, Header, OutcomeRecord, Record, SESSION_VERSION};
pub use writer::{redact, Recorder};

/// Where TUI sessions are recorded by default: `COGENT_SESSIONS`, else `cogent/sessions/` in
/// the user's data directory.
pub fn default_dir() -> Option<std::path::PathBuf> {
    if let Some(p) = std::env::var_os("COGENT_SESSIONS").filter(|p| !p.is_empty()) {
        return Some(std::path::PathBuf::from(p));
    }
    directories::ProjectDirs::from("", "", "cogent").map(|d| d.data_dir().join("sessions"))
}
