//! `cogent cache list|show SIG|delete SIG|export [--json] [--cache PATH]`: browse and prune the
//! known-plans and known-flaws caches.
//!
//! Exit codes: 0 done; 1 `show`/`delete` found no entry; 2 the cache cannot be opened (missing
//! location, foreign or newer file) or the prefix is ambiguous.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use super::exit;
use crate::cache::{Cache, CacheError, Entries};

/// Arguments of `cogent cache`.
#[derive(Args, Debug)]
pub struct CacheArgs {
    /// The cache file (default: `COGENT_CACHE`, else the user's data directory).
    #[arg(long, global = true, value_name = "PATH")]
    pub cache: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long, global = true)]
    pub json: bool,
    #[command(subcommand)]
    pub action: CacheAction,
}

/// What to do with the cache.
#[derive(Subcommand, Debug)]
pub enum CacheAction {
    /// One line per entry: kind, signature, source, size, approval.
    List,
    /// Every entry of a signature (a unique prefix of at least 4 characters will do).
    Show { signature: String },
    /// Deletes every entry of a signature (or unique prefix).
    Delete { signature: String },
    /// The whole cache (text, or with `--json` one object).
    Export,
}

fn open(args: &CacheArgs) -> anyhow::Result<(PathBuf, Result<Cache, CacheError>)> {
    let path = match &args.cache {
        Some(p) => p.clone(),
        None => crate::cache::default_path()
            .context("no cache location: give --cache PATH or set COGENT_CACHE")?,
    };
    // Browsing a cache that does not exist yet must not create one: use an empty one. A path
    // that cannot be looked at (a folder the user cannot enter) is an error, not an empty cache.
    match std::fs::metadata(&path) {
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok((path, Cache::open_in_memory()))
        }
        Err(e) => anyhow::bail!("cannot read the cache {}: {e}", path.display()),
    }
    let cache = Cache::open(&path);
    Ok((path, cache))
}

fn short(s: &str) -> &str {
    s.get(..12).unwrap_or(s)
}

fn print_entries(out: &mut impl Write, e: &Entries) -> anyhow::Result<()> {
    for p in &e.plans {
        writeln!(out, "plan {} (domain {})", p.signature, short(&p.domain_fp))?;
        writeln!(
            out,
            "  source {}, cost {}, approved by {} at {}",
            p.source.as_str(),
            p.cost,
            p.approved_by,
            p.approved_at
        )?;
        if let Some(m) = &p.model {
            writeln!(out, "  model {m}, prompt {}", p.prompt_sha.as_deref().map_or("-", short))?;
        }
        for f in &p.review_feedback {
            writeln!(out, "  feedback: {} {} ({})", f.literal, f.issue, f.reason)?;
        }
        for (i, step) in p.plan.iter().enumerate() {
            writeln!(out, "  {:>3}. {step}", i + 1)?;
        }
    }
    for f in &e.flaws {
        writeln!(out, "flaw {} (domain {})", f.signature, short(&f.domain_fp))?;
        writeln!(out, "  approved by {} at {}", f.approved_by, f.approved_at)?;
        if let Some(m) = &f.model {
            writeln!(out, "  model {m}, prompt {}", f.prompt_sha.as_deref().map_or("-", short))?;
        }
        writeln!(out, "  rationale: {}", f.rationale)?;
        writeln!(out, "  fixes: {}", serde_json::to_string(&f.fixes)?)?;
    }
    Ok(())
}

/// Runs `cogent cache ...`; returns the exit code.
pub fn run(args: CacheArgs) -> anyhow::Result<i32> {
    let (path, cache) = open(&args)?;
    let cache = match cache {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let resolved = |r: Result<Entries, CacheError>| -> anyhow::Result<Option<Entries>> {
        match r {
            Ok(e) => Ok(Some(e)),
            Err(e @ CacheError::Ambiguous { .. }) => {
                eprintln!("error: {e}");
                Ok(None)
            }
            Err(e) => Err(e.into()),
        }
    };
    match &args.action {
        CacheAction::List => {
            let entries = cache.list()?;
            if args.json {
                writeln!(out, "{}", serde_json::to_string_pretty(&entries)?)?;
            } else if entries.is_empty() {
                writeln!(out, "(empty cache: {})", path.display())?;
            } else {
                let w = entries.iter().map(|e| e.signature.len()).max().unwrap_or(9);
                writeln!(
                    out,
                    "KIND  {:<w$}  DOMAIN{:15}{:<9} {:>9}  APPROVED BY, AT",
                    "SIGNATURE", "", "SOURCE", "SIZE"
                )?;
                for e in &entries {
                    let kind = match e.kind {
                        crate::cache::EntryKind::Plan => "plan",
                        crate::cache::EntryKind::Flaw => "flaw",
                    };
                    let unit =
                        if e.kind == crate::cache::EntryKind::Plan { "steps" } else { "fixes" };
                    writeln!(
                        out,
                        "{kind}  {}  domain {}  {:<9} {:>3} {unit}  {} {}",
                        e.signature,
                        short(&e.domain_fp),
                        e.source,
                        e.size,
                        e.approved_by,
                        e.approved_at
                    )?;
                }
            }
            Ok(exit::OK)
        }
        CacheAction::Show { signature } => {
            let Some(entries) = resolved(cache.show(signature))? else {
                return Ok(exit::INPUT_ERROR);
            };
            if entries.is_empty() {
                eprintln!("no cache entry for {signature}");
                return Ok(exit::INVALID);
            }
            if args.json {
                writeln!(out, "{}", serde_json::to_string_pretty(&entries)?)?;
            } else {
                print_entries(&mut out, &entries)?;
            }
            Ok(exit::OK)
        }
        CacheAction::Delete { signature } => {
            let n = match cache.delete(signature) {
                Ok(n) => n,
                Err(e @ CacheError::Ambiguous { .. }) => {
                    eprintln!("error: {e}");
                    return Ok(exit::INPUT_ERROR);
                }
                Err(e) => return Err(e.into()),
            };
            if args.json {
                writeln!(out, "{}", serde_json::json!({"deleted": n}))?;
            } else {
                writeln!(out, "deleted {n} entr{}", if n == 1 { "y" } else { "ies" })?;
            }
            Ok(if n == 0 { exit::INVALID } else { exit::OK })
        }
        CacheAction::Export => {
            let all = cache.export()?;
            if args.json {
                writeln!(out, "{}", serde_json::to_string_pretty(&all)?)?;
            } else {
                writeln!(out, "schema version {}", all.schema_version)?;
                print_entries(&mut out, &Entries { plans: all.plans, flaws: all.flaws })?;
            }
            Ok(exit::OK)
        }
    }
}
