//! `cogent solve DOMAIN PROBLEM [--goal TEXT] [--llm offline|anthropic|openai|replay:FILE]
//! [--approve ask|all|none] [--cache LOCATION] [--cache-optional] [--json]`: runs GetPlan once.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use serde_json::json;

use super::exit;
use crate::hybrid::approve::{ApproveAll, ApproveNone, AskLines};
use crate::hybrid::{self, Approver, Branch, Event, Input, Options};
use crate::llm::config::{LlmConfig, ProviderKind};
use crate::llm::Provider;
use crate::search::CancelToken;

/// Who approves what the loop proposes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ApproveMode {
    /// Ask on the terminal for each piece of feedback, patch and plan.
    Ask,
    /// Accept everything (for scripts).
    All,
    /// Show everything, cache nothing.
    None,
}

#[derive(Args, Debug, Clone)]
#[command(
    after_help = "Exit codes: 0 a validated plan; 10 unsolvable (no fix found or approved); \
12 limit reached; 15 the provider failed (the gap analysis could not run: no proof either way); \
2 input error."
)]
pub struct SolveArgs {
    /// The PDDL domain file (types, predicates, actions).
    pub domain: PathBuf,
    /// The PDDL problem file for DOMAIN (objects, initial state, goal).
    pub problem: PathBuf,
    /// A natural-language goal that replaces the problem's own (parsed by the provider).
    #[arg(long)]
    pub goal: Option<String>,
    /// offline (default), anthropic, openai, or replay:FILE.
    #[arg(long)]
    pub llm: Option<String>,
    #[arg(long, value_enum, default_value_t = ApproveMode::Ask)]
    pub approve: ApproveMode,
    /// The cache: a file path or a postgres:// URL (default: COGENT_CACHE, else config.toml's
    /// `[cache] location`, else the user's data directory).
    #[arg(long, env = "COGENT_CACHE", value_name = "LOCATION")]
    pub cache: Option<PathBuf>,
    /// Run without any cache.
    #[arg(long)]
    pub no_cache: bool,
    /// When the cache cannot be opened (server down, unreadable file), warn and run without it
    /// instead of failing with exit 2.
    #[arg(long)]
    pub cache_optional: bool,
    /// Time limit of the whole run, in seconds (positive, at most one week): the optimal search
    /// gets a third of it; when it runs out, the satisficing planner, anytime, three quarters of
    /// the rest;
    /// the review and a fixed plan what is left (a review cut short says so and caches nothing).
    #[arg(long, default_value_t = 30.0, value_parser = super::output::seconds)]
    pub time_limit: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Show a repaired plan as the repair found it, without a commonsense review of it
    #[arg(long)]
    pub no_review_repaired: bool,
    /// Print every event of the loop on stderr.
    #[arg(long, short)]
    pub verbose: bool,
}

/// Builds the provider the flags and configuration ask for.
pub fn make_provider(
    flag: Option<&str>,
    cancel: &CancelToken,
) -> anyhow::Result<(Box<dyn Provider>, LlmConfig)> {
    make_provider_until(flag, cancel, None)
}

/// [`make_provider`] whose offline reasoner ends its work by `deadline`.
pub fn make_provider_until(
    flag: Option<&str>,
    cancel: &CancelToken,
    deadline: Option<Instant>,
) -> anyhow::Result<(Box<dyn Provider>, LlmConfig)> {
    let config = LlmConfig::load().context("reading the LLM configuration")?;
    let kind = match flag {
        Some(s) => s.parse::<ProviderKind>().map_err(|e| anyhow::anyhow!(e))?,
        None => config.provider.clone(),
    };
    let provider: Box<dyn Provider> = match &kind {
        ProviderKind::Offline => {
            let cs = crate::commonsense::config::CommonsenseConfig::load_default()
                .context("reading the [commonsense] configuration")?;
            let offline = crate::commonsense::Offline::configured(cancel.clone(), &cs);
            Box::new(match deadline {
                Some(d) => offline.until(d),
                None => offline,
            })
        }
        ProviderKind::Replay(path) => {
            anyhow::bail!("replay:{} needs the session reader", path.display())
        }
        other => config
            .build_provider(other, cancel.clone())?
            .context("no network provider for this kind")?,
    };
    Ok((provider, config))
}

/// Prints the transport's "waiting for the model (attempt 2 of 3, 37 s)" on stderr while a
/// request is in flight: one line rewritten in place on a terminal, else a line at 1 s and every
/// 5 s after.
pub fn show_waits_on_stderr() {
    use std::io::IsTerminal;
    let tty = std::io::stderr().is_terminal();
    crate::llm::transport::set_wait_observer(Some(std::sync::Arc::new(move |n| {
        if tty {
            eprint!("\r\x1b[K{}", n.message());
        } else if n.elapsed_secs == 1 || n.elapsed_secs % 5 == 0 {
            eprintln!("{}", n.message());
        }
    })));
}

pub fn run(args: SolveArgs) -> anyhow::Result<i32> {
    let (domain, mut problem) = match crate::pddl::load_files(&args.domain, &args.problem) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    // The time limit bounds the whole run: the searches, the review and the fixed plan.
    let deadline = Instant::now() + Duration::from_secs_f64(args.time_limit);
    let cancel = CancelToken::new();
    let (provider, config) = make_provider_until(args.llm.as_deref(), &cancel, Some(deadline))?;
    show_waits_on_stderr();
    let cache =
        super::cache::open_for_run(args.cache.as_ref(), args.no_cache, args.cache_optional)?;
    let mut approver: Box<dyn Approver> = match args.approve {
        ApproveMode::All => Box::new(ApproveAll),
        ApproveMode::None => Box::new(ApproveNone),
        ApproveMode::Ask => {
            Box::new(AskLines::new(std::io::BufReader::new(std::io::stdin()), std::io::stderr()))
        }
    };
    let verbose = args.verbose;
    let mut events = move |e: &Event| {
        if verbose {
            match serde_json::to_string(e) {
                Ok(line) => eprintln!("{line}"),
                Err(err) => eprintln!("(an event that cannot be encoded as JSON: {err})"),
            }
        }
    };
    let mut ctx = hybrid::Context {
        provider: provider.as_ref(),
        cache: cache.as_ref(),
        approver: approver.as_mut(),
        events: &mut events,
        cancel,
        memory: hybrid::Memory::default(),
    };
    let mut options = Options {
        max_llm_attempts: config.max_attempts,
        review_repaired: !args.no_review_repaired,
        ..Options::default()
    };
    options.limits.time = Some(Duration::from_secs_f64(args.time_limit));
    options.deadline = Some(deadline);
    let mut goal_calls = 0;
    if let Some(text) = &args.goal {
        let parsed =
            hybrid::goal::parse_goal(&domain, &problem, text, options.max_llm_attempts, &mut ctx)?;
        goal_calls = parsed.exchanges.len() as u32;
        eprintln!("goal: {}", parsed.atoms.join(" "));
        problem.goal = parsed.condition;
    }
    let label = format!("{} {}", args.domain.display(), args.problem.display());
    let out = hybrid::get_plan(&Input { domain, problem, label }, &options, &mut ctx)?;
    let code = match out.branch {
        _ if out.validated && !out.plan.is_empty() => exit::OK,
        _ if out.validated => exit::OK,
        Branch::LimitReached => exit::LIMIT,
        _ if out.provider_failed => exit::PROVIDER_FAILED,
        _ => exit::UNSOLVABLE,
    };
    let llm_calls = out.llm_calls + goal_calls;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&outcome_json(&out, llm_calls))?);
    } else {
        print_outcome(&out, llm_calls);
    }
    Ok(code)
}

/// The outcome as `cogent solve --json` prints it (a contract: fields are added, never renamed).
fn outcome_json(out: &hybrid::Outcome, llm_calls: u32) -> serde_json::Value {
    json!({
        "branch": out.branch,
        "feedback": out.feedback,
        "fixes": out.fixes,
        "plan": out.plan,
        "cost": out.cost,
        "search": out.search,
        "anytime": out.anytime,
        "validated": out.validated,
        "llm_calls": llm_calls,
        "cache": if out.cache_hit { "hit" } else { "miss" },
        "cached": out.cached,
        "warnings": out.warnings,
        "provider_failed": out.provider_failed,
        "original_plan": out.original_plan,
        "explanation": out.explanation,
        "signature": out.signature,
        "domain_fp": out.domain_fp,
    })
}

/// The outcome as text: the branch, the feedback and patches, the plan, warnings.
fn print_outcome(out: &hybrid::Outcome, llm_calls: u32) {
    println!(
        "branch: {}  (cache {}, {} LLM call(s))",
        out.branch,
        if out.cache_hit { "hit" } else { "miss" },
        llm_calls
    );
    for f in &out.feedback {
        println!(
            "feedback {}: {} -> {}{}",
            f.id,
            f.issue,
            f.literal,
            f.weight.map(|w| format!(" (soft, weight {w})")).unwrap_or_default()
        );
        println!("  why: {}", f.reason);
    }
    for p in &out.fixes {
        println!(
            "patch {} ({}): {}",
            p.id,
            if p.resolves { "re-solves" } else { "does not re-solve" },
            p.rationale
        );
        print!("{}", p.diff);
    }
    if let Some(e) = &out.explanation {
        if out.plan.is_empty() {
            if let Some(s) = e.get("summary").and_then(|s| s.as_str()) {
                println!("explanation: {s}");
            }
        }
    }
    if out.plan.is_empty() {
        println!("no plan");
    } else {
        println!(
            "plan ({} steps, cost {}, {}):",
            out.plan.len(),
            out.cost.unwrap_or(0),
            if out.validated { "validated" } else { "NOT validated" }
        );
        for s in &out.plan {
            println!("{s}");
        }
        if out.search == Some(hybrid::SearchKind::Satisficing) {
            match &out.anytime {
                Some(a) => println!(
                    "; satisficing search (anytime: first cost {}, final {})",
                    a.first_cost, a.final_cost
                ),
                None => println!("; satisficing search"),
            }
        }
    }
    for w in &out.warnings {
        println!("warning: {w}");
    }
    if out.cached {
        println!("; approved result cached");
    }
}
