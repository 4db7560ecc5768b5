//! The symbolic commonsense reasoner: deterministic answers to the questions the hybrid loop asks
//! a language model, computed with the planner, the grounder, search and the validator.
//!
//! - [`review`]: side-effect review (facts a plan changed that the goal does not need changed
//!   and that can be restored, proposed as soft goals);
//! - [`agent`]: which facts are the acting agent's own state, read from the domain's structure;
//! - [`config`]: the `[commonsense]` table of `config.toml` (the agent override);
//! - [`repair`]: verified repair of an unsolvable domain (the smallest fix set that makes the
//!   task solvable, re-solved and validated);
//! - [`goal`]: the goal parser (lexical matching against reachable ground atoms);
//! - [`subgoals`]: fact landmarks in the order of their relaxed levels;
//! - [`provider`]: [`Offline`], the `llm::Provider` over all of these, the default provider.
//!
//! It sits above `llm` (it implements `llm`'s `Provider` trait) and below `cache` and `hybrid`.

pub mod agent;
pub mod config;
pub mod goal;
pub mod provider;
pub mod repair;
pub mod review;
pub mod subgoals;

pub use provider::{Offline, OFFLINE_MODEL};
