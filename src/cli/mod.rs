//! The command line: raw flags parsed once with clap, then handed to one module per command.
//! This is an edge: errors are `anyhow`, exit codes are decided here.

use clap::{Parser, Subcommand};

pub mod bench;
pub mod budget;
pub mod cache;
pub mod check;
pub mod export_ros2;
pub mod output;
pub mod perceive;
pub mod plan;
pub mod replay;
pub mod run_scene;
pub mod sim;
pub mod sim_log;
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
    /// `solve`: the provider failed where the loop needed it (no proof either way).
    pub const PROVIDER_FAILED: i32 = 15;
}

#[derive(Parser, Debug)]
#[command(
    name = "cogent",
    version,
    about = "Robot task planning with commonsense: classical planner first, LLM review and repair, validated and cached.",
    args_conflicts_with_subcommands = true,
    after_help = "With no command, cogent opens the operator TUI on the bundled domains/ and takes \
the flags of `cogent tui`.\n\
Exit codes: 0 success; 1 invalid plan (validate) or diagnostics (check); 2 input error; \
10 proved unsolvable; 11 search exhausted; 12 limit reached; 13 no scene for the domain (sim); \
14 execution failed (sim); 15 the provider failed."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The flags of `cogent tui`, for `cogent` with no command.
    #[command(flatten)]
    pub tui: tui::TuiArgs,
    /// The largest input file read (domain, problem, plan, session), in MB.
    #[arg(long, global = true, value_name = "MB", default_value_t = crate::pddl::input::DEFAULT_MAX_INPUT_MB)]
    pub max_input_mb: u64,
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
    /// Render the scene's camera, read the facts from the pixels, compare with the physics truth.
    Perceive(perceive::PerceiveArgs),
    /// From a camera image to the robot: perceive, approve, parse the goal, plan, execute, export.
    #[command(name = "run-scene")]
    RunScene(run_scene::RunSceneArgs),
    /// Benchmarks: planner vs Fast Downward, cache vs solver, seeded flaws.
    Bench(bench::BenchArgs),
    /// The operator TUI (also what `cogent` with no arguments opens).
    Tui(tui::TuiArgs),
    /// Replay a recorded session; exit 0 iff every outcome matches, 1 naming the first divergence.
    Replay(replay::ReplayArgs),
}

/// Runs the program; returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        // Help, version and usage errors: printed by clap, but a failed print is exit 2.
        Err(e) => {
            if let Err(w) = e.print() {
                eprintln!("error: cannot write the output: {w}");
                return exit::INPUT_ERROR;
            }
            use std::io::Write as _;
            if let Err(w) = std::io::stdout().flush() {
                eprintln!("error: cannot write the output: {w}");
                return exit::INPUT_ERROR;
            }
            return e.exit_code();
        }
    };
    crate::pddl::input::set_max_input_mb(cli.max_input_mb);
    // A stdout that cannot be written (a full disk, `/dev/full`) makes `println!` panic: that
    // is an output error (exit 2 with a message), never a crash.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if output::stdout_failure(info.payload()).is_none() {
            default_hook(info);
        }
    }));
    let code = match std::panic::catch_unwind(move || dispatch(cli)) {
        Ok(code) => code,
        Err(payload) => match output::stdout_failure(payload.as_ref()) {
            Some(what) => {
                eprintln!("error: cannot write the output: {what}");
                return exit::INPUT_ERROR;
            }
            None => std::panic::resume_unwind(payload),
        },
    };
    use std::io::Write as _;
    if let Err(e) = std::io::stdout().flush() {
        eprintln!("error: cannot write the output: {e}");
        return exit::INPUT_ERROR;
    }
    code
}

fn dispatch(cli: Cli) -> i32 {
    match cli.command {
        None => report(tui::run(cli.tui)),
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
        Some(Command::Perceive(a)) => report(perceive::run(a)),
        Some(Command::RunScene(a)) => report(run_scene::run(a)),
    }
}

/// Turns a command's `anyhow` error into a message and exit code 2.
fn report(r: anyhow::Result<i32>) -> i32 {
    r.unwrap_or_else(|e| {
        eprintln!("error: {e:#}");
        exit::INPUT_ERROR
    })
}
