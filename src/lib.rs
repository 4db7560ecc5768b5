//! Cogent: a terminal assistant that gives robot task planning commonsense.
//!
//! The modules follow the pipeline, lowest layer first; a module only imports modules before
//! it in this list (`tests/architecture.rs` keeps it so):
//! `cancel` → `pddl` → `task` → `ground` → `search` → `validate` → `planner` → `llm`
//! → `commonsense` → `cache` → `hybrid` → `sim` → `session` → `bench` → `tui` → `cli`.

pub mod bench;
pub mod cache;
pub mod cancel;
pub mod cli;
pub mod commonsense;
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
