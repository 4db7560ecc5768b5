//! `cogent solve DOMAIN PROBLEM [--goal TEXT] [--llm offline|anthropic|openai|replay:FILE]
//! [--approve ask|all|none] [--cache PATH] [--json]`: runs GetPlan once.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use serde_json::json;

use super::exit;
use crate::cache::Cache;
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
12 limit reached; 2 input error."
)]
pub struct SolveArgs {
    pub domain: PathBuf,
    pub problem: PathBuf,
    /// A natural-language goal that replaces the problem's own (parsed by the provider).
    #[arg(long)]
    pub goal: Option<String>,
    /// offline (default), anthropic, openai, or replay:FILE.
    #[arg(long)]
    pub llm: Option<String>,
    #[arg(long, value_enum, default_value_t = ApproveMode::Ask)]
    pub approve: ApproveMode,
    /// The cache file (default: COGENT_CACHE, else the user's data directory).
    #[arg(long, env = "COGENT_CACHE")]
    pub cache: Option<PathBuf>,
    /// Run without any cache.
    #[arg(long)]
    pub no_cache: bool,
    /// Time limit of the first search, in seconds.
    #[arg(long, default_value_t = 30.0)]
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
    let config = LlmConfig::load().context("reading the LLM configuration")?;
    let kind = match flag {
        Some(s) => s.parse::<ProviderKind>().map_err(|e| anyhow::anyhow!(e))?,
        None => config.provider.clone(),
    };
    let provider: Box<dyn Provider> = match &kind {
        ProviderKind::Offline => Box::new(crate::commonsense::Offline::with_cancel(cancel.clone())),
        ProviderKind::Replay(path) => {
            anyhow::bail!("replay:{} needs the session reader", path.display())
        }
        other => config
            .network_provider(other, crate::llm::transport::CancelFlag::linked(cancel.clone()))?
            .context("no network provider for this kind")?,
    };
    Ok((provider, config))
}

/// Opens the cache the flags ask for.
pub fn open_cache(path: Option<&PathBuf>, none: bool) -> anyhow::Result<Option<Cache>> {
    if none {
        return Ok(None);
    }
    let path = match path {
        Some(p) => p.clone(),
        None => crate::cache::default_path()
            .context("no cache location: give --cache PATH, set COGENT_CACHE, or use --no-cache")?,
    };
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create the cache folder {}", dir.display()))?;
        }
    }
    Ok(Some(Cache::open(&path).with_context(|| format!("opening the cache {}", path.display()))?))
}

pub fn run(args: SolveArgs) -> anyhow::Result<i32> {
    let (domain, mut problem) = match crate::pddl::load_files(&args.domain, &args.problem) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let cancel = CancelToken::new();
    let (provider, config) = make_provider(args.llm.as_deref(), &cancel)?;
    let cache = open_cache(args.cache.as_ref(), args.no_cache)?;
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
            eprintln!("{}", serde_json::to_string(e).unwrap_or_default());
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
    options.limits.time = Some(std::time::Duration::from_secs_f64(args.time_limit.max(0.001)));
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
        _ => exit::UNSOLVABLE,
    };
    if args.json {
        let v = json!({
            "branch": out.branch,
            "feedback": out.feedback,
            "fixes": out.fixes,
            "plan": out.plan,
            "cost": out.cost,
            "validated": out.validated,
            "llm_calls": out.llm_calls + goal_calls,
            "cache": if out.cache_hit { "hit" } else { "miss" },
            "cached": out.cached,
            "warnings": out.warnings,
            "original_plan": out.original_plan,
            "explanation": out.explanation,
            "signature": out.signature,
            "domain_fp": out.domain_fp,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(code);
    }
    println!(
        "branch: {}  (cache {}, {} LLM call(s))",
        out.branch,
        if out.cache_hit { "hit" } else { "miss" },
        out.llm_calls + goal_calls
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
    }
    for w in &out.warnings {
        println!("warning: {w}");
    }
    if out.cached {
        println!("; approved result cached");
    }
    Ok(code)
}
