//! Benchmarks: measurements run by `cogent bench ...`, not tests. Each compares against the best
//! peer on the same work in the same run and reports ratios.
//!
//! - [`planner`]: our planner against Fast Downward (and ferroplan) on a suite;
//! - [`cache`]: cache-hit latency against the solver path, and the seed's amortised analysis with
//!   a provider that takes a fixed time per call;
//! - [`seeded_flaws`]: flaws seeded into domains, repaired by the offline repairer;
//! - [`seeded_review`]: seeded omissions (bundled and generated kitchen tasks), the offline
//!   reviewer's precision and recall;
//! - [`skills`]: every atomic household skill from randomised starts, judged by the perceived
//!   state.
//!
//! This layer sits above the ones it measures and below `tui` and `cli`; `cli/bench.rs` only
//! parses the arguments and calls [`planner::run`], [`cache::run`] or [`seeded_flaws::run`].

pub mod cache;
pub mod perception;
pub mod planner;
pub mod seeded_flaws;
pub mod seeded_review;
pub mod skills;

/// The IPC suite's default location, outside the repository (the shared benchmark folder).
pub const IPC_SUITE: &str = "../shared/benchmarks/ipc";

/// The bundled domains' default location, relative to the repository root.
pub const BUNDLED_DOMAINS: &str = "domains";

/// Parses `--seeds A..B` (both ends included; `A..=B` is accepted too).
pub fn parse_seeds(text: &str) -> anyhow::Result<(u64, u64)> {
    let (a, b) = text
        .split_once("..")
        .ok_or_else(|| anyhow::anyhow!("--seeds {text:?}: expected A..B, e.g. 100..149"))?;
    let a: u64 =
        a.trim().parse().map_err(|_| anyhow::anyhow!("--seeds {text:?}: {a:?} is not a number"))?;
    let b: u64 = b
        .trim()
        .trim_start_matches('=')
        .parse()
        .map_err(|_| anyhow::anyhow!("--seeds {text:?}: {b:?} is not a number"))?;
    if b < a {
        anyhow::bail!("--seeds {text:?}: the last seed is below the first");
    }
    Ok((a, b))
}
