//! `cogent bench planner|cache|seeded-flaws|perception|skills ...`: parses the arguments and runs the benchmark
//! from the `bench` layer.

use clap::{Args, Subcommand};

use crate::bench;

#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

#[derive(Subcommand, Debug, Clone)]
pub enum BenchWhat {
    /// Our planner against Fast Downward (and ferroplan) on a benchmark suite.
    Planner(bench::planner::PlannerBench),
    /// Cache-hit latency and the amortised cost of repeated problems.
    Cache(bench::cache::CacheBench),
    /// Seed flaws into domains, measure the offline repairer and reviewer.
    SeededFlaws(bench::seeded_flaws::SeededArgs),
    /// Randomised scenes read from pixels against the physics truth: precision and recall.
    Perception(bench::perception::PerceptionArgs),
    /// Every atomic household skill from randomised starts, judged by the perceived state.
    Skills(bench::skills::SkillsArgs),
}

pub fn run(args: BenchArgs) -> anyhow::Result<i32> {
    match args.what {
        BenchWhat::Planner(b) => bench::planner::run(b),
        BenchWhat::Cache(b) => bench::cache::run(b),
        BenchWhat::SeededFlaws(b) => bench::seeded_flaws::run(b),
        BenchWhat::Perception(a) => bench::perception::run_args(a),
        BenchWhat::Skills(a) => bench::skills::run(a),
    }
}
