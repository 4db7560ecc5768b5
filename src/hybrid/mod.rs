//! The hybrid loop: the seed's GetPlan (Algorithm 1) with validated fixes, approval and caches.
//!
//! Callers (CLI, TUI, replayer) supply a [`Provider`](crate::llm::Provider), an optional cache,
//! an [`Approver`] and an event sink; the loop reports every step as an [`Event`].
//! Nothing enters a cache without the approver's consent, and every plan it returns,
//! caches or hands on has passed the validator.

pub mod approve;
mod cached;
pub mod events;
pub mod goal;
mod repair;
mod review;
pub mod run;
pub mod signature;
mod subgoals;

pub use events::*;
pub use run::{get_plan, Context, HybridError, Input, Memory, Options, Outcome};
