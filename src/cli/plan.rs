//! `cogent plan DOMAIN PROBLEM [--search S] [--heuristic H] [--weight W] [--time-limit SEC]
//! [--memory-limit MB] [--plan-file FILE] [--json]`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Args;
use serde_json::json;

use super::{budget, exit};
use crate::ground::GroundError;
use crate::planner::{self, Phase, PlanOptions, PlannerError, Status};
use crate::search::{Algorithm, CancelToken, CostType, HeuristicKind, SearchConfig};

#[derive(Args, Debug, Clone)]
#[command(after_help = "Exit codes: 0 solved; 10 proved unsolvable; 11 exhausted (an incomplete \
method gave up); 12 limit reached (time, memory, nodes; the message names the phase); 2 input \
error.")]
pub struct PlanArgs {
    /// The domain file.
    pub domain: PathBuf,
    /// The problem file.
    pub problem: PathBuf,
    /// Search algorithm: astar, wastar, gbfs, lazy-gbfs, bfs, idastar, ehc.
    #[arg(long)]
    pub search: Option<Algorithm>,
    /// Heuristic: blind, goalcount, hmax, hadd, ff, lmcut, lmcount.
    #[arg(long)]
    pub heuristic: Option<HeuristicKind>,
    /// Weight for weighted A*.
    #[arg(long)]
    pub weight: Option<u32>,
    /// Operator costs the heuristics see: normal, one, plusone (default one; A*, IDA* and
    /// bfs always use the real costs).
    #[arg(long)]
    pub cost_type: Option<CostType>,
    /// A second heuristic for lazy GBFS, with its own open lists alternated with the first
    /// (default lmcount), or none.
    #[arg(long, value_name = "HEURISTIC|none")]
    pub alternate: Option<String>,
    /// Lazy GBFS with a second heuristic: whose preferred operators count, every
    /// heuristic's (default: landmark counting also prefers the operators reaching its next
    /// single-fact landmarks) or the first heuristic's alone (as Fast Downward's lama-first).
    #[arg(long, value_name = "first|all")]
    pub preferred_from: Option<String>,
    /// The greedy searches' improvement phase after the first plan: LAMA's restarts (lazy
    /// greedy, then lazy weighted A* with weights 5, 3, 2, 1, pruned by the best cost so far)
    /// with at most K times the first search's heuristic evaluations (default 4; 0: none).
    #[arg(long, value_name = "K")]
    pub improve: Option<u32>,
    /// Time limit for the whole run (parsing, grounding, search, validation), in seconds
    /// (positive, at most one week).
    #[arg(long, value_name = "SECONDS", value_parser = super::output::seconds)]
    pub time_limit: Option<f64>,
    /// Heap limit for the whole run, in MB.
    #[arg(long, value_name = "MB")]
    pub memory_limit: Option<u64>,
    /// Node (expansion) limit.
    #[arg(long)]
    pub node_limit: Option<u64>,
    /// Also write the plan to FILE in IPC form.
    #[arg(long, value_name = "FILE")]
    pub plan_file: Option<PathBuf>,
    /// Keep improving after the first plan (LAMA's restarts: lazy greedy, then lazy weighted A*
    /// with weights 5, 3, 2, 1, pruned by the best cost so far) until the time limit or a
    /// proof of optimality; each better plan's cost is printed as it is found, then the best
    /// plan.
    #[arg(long)]
    pub anytime: bool,
    /// Print one JSON object instead of the plan.
    #[arg(long)]
    pub json: bool,
}

impl PlanArgs {
    /// The search configuration these flags ask for (defaults filled in).
    pub fn options(&self) -> anyhow::Result<PlanOptions> {
        let mut config = SearchConfig::default();
        match (self.search, self.heuristic) {
            (Some(a), Some(h)) => {
                config.algorithm = a;
                config.heuristic = h;
            }
            (Some(a), None) => {
                config.algorithm = a;
                if matches!(a, Algorithm::Astar | Algorithm::IdaStar) {
                    config.heuristic = HeuristicKind::LmCut;
                }
                if a == Algorithm::Bfs {
                    config.heuristic = HeuristicKind::Blind;
                }
            }
            (None, Some(h)) => config.heuristic = h,
            (None, None) => {}
        }
        if let Some(w) = self.weight {
            anyhow::ensure!(w >= 1, "--weight must be at least 1");
            config.weight = w;
        }
        if let Some(c) = self.cost_type {
            config.cost_type = c;
        }
        if self.search.is_some_and(|a| a != Algorithm::LazyGbfs) {
            config.alternate = None;
        }
        match self.alternate.as_deref() {
            None => {}
            Some("none") => config.alternate = None,
            Some(h) => {
                anyhow::ensure!(
                    config.algorithm == Algorithm::LazyGbfs,
                    "--alternate needs lazy-gbfs (the default search)"
                );
                config.alternate = Some(h.parse()?);
            }
        }
        match self.preferred_from.as_deref() {
            None => {}
            Some("first") => config.preferred_from_all = false,
            Some("all") => config.preferred_from_all = true,
            Some(other) => anyhow::bail!("--preferred-from is first or all, not {other:?}"),
        }
        if let Some(k) = self.improve {
            config.improve = k;
        }
        let mut options = PlanOptions { search: config, ..Default::default() };
        if let Some(t) = self.time_limit {
            super::output::seconds(&t.to_string()).map_err(anyhow::Error::msg)?;
            options = options.with_time_limit(t);
        }
        options.limits.nodes = self.node_limit;
        if let Some(mb) = self.memory_limit {
            anyhow::ensure!(mb > 0, "--memory-limit must be a positive number of MB");
        }
        anyhow::ensure!(
            !self.anytime || self.time_limit.is_some(),
            "--anytime needs --time-limit (it improves until the time runs out)"
        );
        Ok(options)
    }
}

/// How long after the deadline the watchdog ends a run that has not stopped by itself.
fn grace(seconds: f64) -> Duration {
    Duration::from_secs_f64((seconds * 0.05).clamp(0.1, 1.0))
}

/// Installs the whole-run limits; the deadline, when there is one.
fn start_budget(args: &PlanArgs, start: Instant) -> anyhow::Result<Option<Instant>> {
    budget::set_json(args.json);
    budget::enter(Phase::Parse);
    if let Some(mb) = args.memory_limit {
        anyhow::ensure!(mb > 0, "--memory-limit must be a positive number of MB");
        anyhow::ensure!(
            budget::counting(),
            "--memory-limit needs the cogent binary's counting allocator"
        );
        budget::limit_memory(mb);
    }
    let Some(seconds) = args.time_limit else { return Ok(None) };
    let deadline = start + Duration::from_secs_f64(seconds);
    budget::watch_deadline(deadline, seconds, grace(seconds));
    Ok(Some(deadline))
}

pub fn run(args: PlanArgs) -> anyhow::Result<i32> {
    let start = Instant::now();
    let options = match args.options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    if let Some(out) = &args.plan_file {
        if let Err(e) = super::output::refuse_inputs(out, &[&args.domain, &args.problem]) {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    }
    let deadline = match start_budget(&args, start) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let (domain, problem) = match crate::pddl::load_files(&args.domain, &args.problem) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let mut on_phase = budget::enter;
    let json = args.json;
    let mut on_improvement = |i: &crate::search::anytime::Improvement| {
        if !json {
            println!("; improved: cost {} by {} after {:.2} s", i.cost, i.by, i.seconds);
        }
    };
    let mut control = planner::RunControl {
        deadline,
        on_phase: Some(&mut on_phase),
        on_improvement: if args.anytime { Some(&mut on_improvement) } else { None },
    };
    let report = match planner::plan_phased(
        &domain,
        &problem,
        &options,
        &mut control,
        &CancelToken::new(),
        &mut |_| {},
    ) {
        Ok(r) => r,
        Err(PlannerError::Ground(GroundError::TimeLimit)) => {
            if args.json {
                let v = json!({ "status": "limit", "limit": "time", "phase": "ground" });
                println!("{}", serde_json::to_string_pretty(&v)?);
            }
            let seconds = args.time_limit.unwrap_or(0.0);
            eprintln!("error: the time limit of {seconds} s ran out while grounding");
            return Ok(exit::LIMIT);
        }
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let code = match report.status {
        Status::Solved => exit::OK,
        Status::Unsolvable => exit::UNSOLVABLE,
        Status::Exhausted => exit::EXHAUSTED,
        Status::Limit => exit::LIMIT,
    };
    let text =
        crate::validate::format_plan(&report.plan, report.cost.unwrap_or(0), report.general_cost);
    if let Some(path) = &args.plan_file {
        if report.status == Status::Solved {
            super::output::write_atomic(path, text.as_bytes())
                .with_context(|| format!("cannot write the plan to {}", path.display()))?;
        }
    }
    if args.json {
        let v = json!({
            "status": report.status.as_str(),
            "plan": report.plan.clone(),
            "cost": report.cost,
            "expanded": report.expanded,
            "generated": report.generated,
            "evaluated": report.evaluated,
            "ground_ms": report.ground_ms,
            "search_ms": report.search_ms,
            "total_ms": report.total_ms,
            "facts": report.facts,
            "operators": report.operators,
            "limit": report.limit,
            "phase": (report.status == Status::Limit).then_some("search"),
            "explanation": report.explanation,
            "search": crate::planner::describe(&options.search),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(code);
    }
    match report.status {
        Status::Solved => print!("{text}"),
        Status::Unsolvable => {
            println!("; proved unsolvable");
            if let Some(e) = &report.explanation {
                for line in e.to_string().lines() {
                    println!("; {line}");
                }
            }
        }
        Status::Exhausted => {
            println!("; search exhausted: {} gave up", crate::planner::describe(&options.search))
        }
        Status::Limit => {
            println!(
                "; limit reached ({}) after {} expansions",
                report.limit.as_deref().unwrap_or("?"),
                report.expanded
            );
            if report.limit.as_deref() == Some("time") {
                let seconds = args.time_limit.unwrap_or(0.0);
                eprintln!("error: the time limit of {seconds} s ran out while searching");
            }
        }
    }
    eprintln!(
        "; {} facts, {} operators; ground {:.1} ms, search {:.1} ms, total {:.1} ms; expanded {}, generated {}",
        report.facts, report.operators, report.ground_ms, report.search_ms, report.total_ms,
        report.expanded, report.generated
    );
    Ok(code)
}
