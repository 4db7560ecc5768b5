//! `cogent replay FILE [--tui] [--speed X]`: re-runs a recorded session deterministically, with
//! the recorded LLM replies as the provider and the recorded decisions as the operator, on a fresh
//! in-memory cache rebuilt from the cache rows each run read. Headless, it checks every event
//! and every outcome against the recording.
//!
//! Exit codes: 0 every run matched; 1 a divergence (named on stderr) or a run that started and
//! never finished (incomplete); 2 the file is unreadable.

use std::path::PathBuf;

use anyhow::Context as _;

use super::exit;
use crate::cache::Cache;
use crate::hybrid::Options;
use crate::session::read_session;
use crate::session::replay::{replay_session, ReplayContext};

/// Arguments of `cogent replay`.
#[derive(clap::Args, Debug, Clone)]
pub struct ReplayArgs {
    /// The session file (`sessions/<timestamp>-<slug>.jsonl`).
    pub file: PathBuf,
    /// Show the replay in the TUI.
    #[arg(long)]
    pub tui: bool,
    /// With `--tui`: replay speed (1 = about one event per 50 ms; larger is faster).
    #[arg(long, default_value_t = 1.0, value_parser = super::output::factor)]
    pub speed: f64,
    /// Print every event.
    #[arg(long, short)]
    pub verbose: bool,
}

/// Runs the replay; see the module doc for exit codes.
pub fn run(args: ReplayArgs) -> anyhow::Result<i32> {
    let session = match read_session(&args.file) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    if let Some(t) = &session.truncated {
        eprintln!(
            "warning: {}:{}: the final line is cut off ({} bytes, a crash mid-write?); replaying what precedes it",
            args.file.display(),
            t.line,
            t.bytes
        );
    }
    if args.tui {
        crate::tui::runtime::run_replay(session, args.speed.max(0.01))?;
        return Ok(exit::OK);
    }
    let cache = Cache::open_in_memory().context("opening an in-memory cache")?;
    let verbose = args.verbose;
    let mut events = |run: u32, e: &crate::hybrid::Event| {
        if verbose {
            match serde_json::to_string(e) {
                Ok(line) => eprintln!("run {run}: {line}"),
                Err(err) => {
                    eprintln!("run {run}: (an event that cannot be encoded as JSON: {err})")
                }
            }
        }
    };
    let mut ctx = ReplayContext {
        cache: Some(&cache),
        options: Options::default(),
        events: &mut events,
        on_decision: None,
    };
    match replay_session(&session, &mut ctx) {
        Ok(runs) => {
            for r in &runs {
                let what = match &r.result {
                    Ok(o) => format!(
                        "{}, {} steps, validated {}, {} LLM call(s), cache {}",
                        o.branch,
                        o.plan.len(),
                        o.validated,
                        o.llm_calls,
                        if o.cache_hit { "hit" } else { "miss" }
                    ),
                    Err(e) => format!("failed as recorded: {e}"),
                };
                let status = if r.complete { "matches" } else { "incomplete recording" };
                println!("run {} ({}): {what} — {status}", r.run, r.label);
                if r.prompt_mismatches > 0 {
                    eprintln!(
                        "warning: run {}: {} prompt(s) differ from the recording (edited templates?)",
                        r.run, r.prompt_mismatches
                    );
                }
            }
            let incomplete: Vec<String> =
                runs.iter().filter(|r| !r.complete).map(|r| r.run.to_string()).collect();
            if !incomplete.is_empty() {
                eprintln!(
                    "incomplete: run(s) {} started and never finished in the recording; nothing to compare them with",
                    incomplete.join(", ")
                );
                return Ok(exit::INVALID);
            }
            println!(
                "{} run(s) replayed; every event matches and every outcome matches the recording",
                runs.len()
            );
            Ok(exit::OK)
        }
        Err(d) => {
            eprintln!("divergence: {d}");
            Ok(exit::INVALID)
        }
    }
}
