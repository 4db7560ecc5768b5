//! The hybrid loop: the seed's GetPlan (Algorithm 1) with validated fixes, approval and caches.
//!
//! Callers (CLI, TUI, replayer) supply a [`Provider`](crate::llm::Provider), an optional cache,
//! an [`Approver`] and an event sink; the loop reports every step as an [`Event`].
//! Nothing enters a cache without the approver's consent, and every plan it returns,
//! caches or hands on has passed the validator.

pub mod events;
pub mod signature;

pub use events::*;
