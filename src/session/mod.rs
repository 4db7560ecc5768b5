//! Sessions: every TUI run recorded as an append-only JSONL file (`sessions/<timestamp>-<slug>.jsonl`),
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
