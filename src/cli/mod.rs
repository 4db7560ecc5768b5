//! The command line: raw flags parsed once with clap, then handed to one module per command.
//! This is an edge: errors are `anyhow`, exit codes are decided here.

use clap::{Parser, Subcommand};

pub mod bench;
pub mod cache;
pub mod check;
pub mod export_ros2;
pub mod plan;
pub mod replay;
pub mod sim;
pub mod solve;
pub mod tui;
pub mod validate;

/// Exit codes (a contract: scripts call them exactly so).
pub mod exit {
    pub const OK: i32 = 0;
    /// `validate`: the plan is invalid. `check`: diagnostics were printed.
    pub const INVALID: i32 = 1;
    pub const INPUT_ERROR: i32 = 2;
    pub const UNSOLVABLE: i32 = 10;
    pub const EXHAUSTED: i32 = 11;
    pub const LIMIT: i32 = 12;
    /// `sim`: the domain has no scene binding.
    pub const NO_SCENE: i32 = 13;
    /// `sim`: the execution failed (a mismatch not recovered, a failed skill, the goal not held).
    pub const EXECUTION_FAILED: i32 = 14;
}

#[derive(Parser, Debug)]
#[command(
    name = "cogent",
    version,
    about = "Robot task planning with commonsense: classical planner first, LLM review and repair, validated and cached.",
    after_help = "With no command, cogent opens the operator TUI on the bundled domains/.\n\
Exit codes: 0 success; 1 invalid plan (validate) or diagnostics (check); 2 input error; \
10 proved unsolvable; 11 search exhausted; 12 limit reached; 13 no scene for the domain (sim); \
14 execution failed (sim)."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Classical planning: ground, search, validate; prints the plan in IPC form.
    Plan(plan::PlanArgs),
    /// Validate an IPC plan file against a domain and problem; exit 0 iff valid.
    Validate(validate::ValidateArgs),
    /// Parse and type-check a domain [and problem]; exit 0 iff clean, 1 on diagnostics, 2 if unreadable.
    Check(check::CheckArgs),
    /// Run the hybrid loop (GetPlan): solve, review or repair, approve, cache.
    Solve(solve::SolveArgs),
    /// Browse and prune the known-plans and known-flaws caches.
    Cache(cache::CacheArgs),
    /// Run a plan on the simulated Panda; exit 0 iff every step's expected facts and the goal hold.
    Sim(sim::SimArgs),
    /// Write a ROS 2 rclpy script replaying a simulated run (from its MCAP log or a plan).
    #[command(name = "export-ros2")]
    ExportRos2(export_ros2::ExportRos2Args),
    /// Benchmarks: planner vs Fast Downward, cache vs solver, seeded flaws.
    Bench(bench::BenchArgs),
    /// The operator TUI (also what `cogent` with no arguments opens).
    Tui(tui::TuiArgs),
    /// Replay a recorded session; exit 0 iff every outcome matches, 1 naming the first divergence.
    Replay(replay::ReplayArgs),
}

/// Runs the program; returns the process exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    match cli.command {
        None => report(tui::run(tui::TuiArgs::default())),
        Some(Command::Tui(a)) => report(tui::run(a)),
        Some(Command::Replay(a)) => report(replay::run(a)),
        Some(Command::Plan(a)) => report(plan::run(a)),
        Some(Command::Validate(a)) => report(validate::run(a)),
        Some(Command::Check(a)) => report(check::run(a)),
        Some(Command::Solve(a)) => report(solve::run(a)),
        Some(Command::Cache(a)) => report(cache::run(a)),
        Some(Command::Sim(a)) => report(sim::run(a)),
        Some(Command::ExportRos2(a)) => report(export_ros2::run(a)),
        Some(Command::Bench(a)) => report(bench::run(a)),
    }
}

/// Turns a command's `anyhow` error into a message and exit code 2.
fn report(r: anyhow::Result<i32>) -> i32 {
    r.unwrap_or_else(|e| {
        eprintln!("error: {e:#}");
        exit::INPUT_ERROR
    })
}
