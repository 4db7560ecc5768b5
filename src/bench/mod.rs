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
    let seed = |s: &str| -> anyhow::Result<u64> {
        s.parse().map_err(|e: std::num::ParseIntError| match e.kind() {
            std::num::IntErrorKind::PosOverflow => {
                anyhow::anyhow!("--seeds {text:?}: {s:?} is past the largest seed, {}", u64::MAX)
            }
            _ => anyhow::anyhow!("--seeds {text:?}: {s:?} is not a seed (a whole number from 0)"),
        })
    };
    let a = seed(a.trim())?;
    let b = seed(b.trim().trim_start_matches('='))?;
    if b < a {
        anyhow::bail!("--seeds {text:?}: the last seed is below the first");
    }
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use super::parse_seeds;

    #[test]
    fn seeds_parse_and_bad_ranges_say_what_is_wrong() {
        assert_eq!(parse_seeds("3..7").ok(), Some((3, 7)));
        assert_eq!(parse_seeds("3..=7").ok(), Some((3, 7)));
        let err = |t: &str| parse_seeds(t).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err("7..3").contains("below the first"), "{}", err("7..3"));
        assert!(err("0..99999999999999999999").contains("past the largest seed"));
        assert!(err("a..3").contains("\"a\" is not a seed"), "{}", err("a..3"));
        assert!(err("-1..3").contains("\"-1\" is not a seed"));
        assert!(err("12").contains("expected A..B"));
    }
}
