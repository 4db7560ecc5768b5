//! Cogent: a terminal assistant that gives robot task planning commonsense.
//!
//! The modules follow the pipeline, lowest layer first; a module only imports modules above
//! it in this list (`tests/architecture.rs` keeps it so):
//! `pddl` → `ground`/`task` → `search` → `validate` → `planner` → `llm` → `cache` → `hybrid`
//! → `sim` → `vision` → `session` → `tui` → `cli`.

pub mod cache;
pub mod cli;
pub mod ground;
pub mod hybrid;
pub mod llm;
pub mod pddl;
pub mod planner;
pub mod search;
pub mod session;
pub mod sim;
pub mod task;
pub mod tui;
pub mod validate;
pub mod vision;
