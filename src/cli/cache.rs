//! `cogent cache list [--by KEY[=VALUE]]|show SIG|delete SIG|export|sync --from A --to B
//! [--json] [--cache LOCATION]`: browse, prune and copy the known-plans and known-flaws caches,
//! and the cache-opening rules every command shares.
//!
//! A location is a path (SQLite) or a `postgres://user@host:port/db?sslmode=...` URL. It comes
//! from `--cache`, else `COGENT_CACHE`, else `location` in `config.toml`'s `[cache]` table, else
//! the user's data directory. Messages name it without its password.
//!
//! `list --by KEY` groups the list by KEY (`operator`, `host`, `robot`, `provider`, `model`,
//! `approved-by`); `list --by KEY=VALUE` keeps only the entries whose KEY is VALUE
//! (`--by operator=alice`).
//!
//! Exit codes: 0 done; 1 `show`/`delete` found no entry; 2 the cache cannot be opened (missing
//! location, foreign or newer file, server down) or the prefix is ambiguous.

use std::ffi::OsString;
use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use super::exit;
use crate::cache::config::{default_file, CacheConfig};
use crate::cache::{Cache, CacheError, Entries, EntryKind, EntrySummary, Location};

/// Arguments of `cogent cache`.
#[derive(Args, Debug)]
pub struct CacheArgs {
    /// The cache: a file path or a postgres:// URL (default: `COGENT_CACHE`, else config.toml's
    /// `[cache] location`, else the user's data directory).
    #[arg(long, global = true, value_name = "LOCATION", env = "COGENT_CACHE")]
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
    /// One line per entry: kind, signature, source, size, approval and its provenance.
    List {
        /// `KEY` groups by it; `KEY=VALUE` keeps only entries whose KEY is VALUE. KEY is one of
        /// operator, host, robot, provider, model, approved-by.
        #[arg(long, value_name = "KEY[=VALUE]")]
        by: Option<String>,
    },
    /// Every entry of a signature (a unique prefix of at least 4 characters will do), with its
    /// provenance and confirmations.
    Show { signature: String },
    /// Deletes every entry of a signature (or unique prefix).
    Delete { signature: String },
    /// The whole cache (text, or with `--json` one object).
    Export,
    /// Copies the approved rows of one cache into another (SQLite or PostgreSQL, either way):
    /// idempotent, keeps provenance, reports added, skipped and conflicts.
    Sync {
        /// The cache to read.
        #[arg(long, value_name = "LOCATION")]
        from: PathBuf,
        /// The cache to write (created if it is a file that does not exist).
        #[arg(long, value_name = "LOCATION")]
        to: PathBuf,
    },
}

/// The location the flag (or `COGENT_CACHE`, through clap), the config or the default names.
pub fn resolve_location(flag: Option<&PathBuf>, cfg: &CacheConfig) -> Option<OsString> {
    flag.map(|p| p.clone().into_os_string())
        .or_else(|| cfg.location.clone().map(OsString::from))
        .or_else(|| crate::cache::default_path().map(PathBuf::into_os_string))
}

/// Opens a cache for writing (creating an SQLite file and its folder if needed).
pub fn open_location(loc: &OsString) -> anyhow::Result<Cache> {
    let location = Location::parse(loc)?;
    if let Location::Sqlite(path) = &location {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create the cache folder {}", dir.display()))?;
        }
    }
    Cache::open_location(&location).with_context(|| format!("opening the cache {location}"))
}

/// Opens the cache a run (`solve`, `tui`) asks for: `None` with `--no-cache`, or, when the
/// cache cannot be opened and `--cache-optional` (or `optional = true` in the config) is set,
/// `None` after a warning on stderr. Otherwise an open failure is an error (exit 2).
pub fn open_for_run(
    flag: Option<&PathBuf>,
    no_cache: bool,
    optional: bool,
) -> anyhow::Result<Option<Cache>> {
    if no_cache {
        return Ok(None);
    }
    let cfg = CacheConfig::load(default_file().as_deref())?;
    let loc = resolve_location(flag, &cfg)
        .context("no cache location: give --cache PATH, set COGENT_CACHE, or use --no-cache")?;
    match open_location(&loc) {
        Ok(c) => Ok(Some(c)),
        Err(e) if optional || cfg.optional => {
            eprintln!("warning: running without the cache: {e:#}");
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

fn short(s: &str) -> &str {
    s.get(..12).unwrap_or(s)
}

fn or_dash(s: &str) -> &str {
    if s.trim().is_empty() {
        "-"
    } else {
        s
    }
}

fn provenance_line(
    by: &str,
    at: &str,
    p: &crate::cache::Provenance,
    model: Option<&str>,
) -> String {
    format!(
        "approved by {by} (operator {}) at {at} on host {}, robot {}; proposed by {} {}",
        or_dash(&p.operator),
        or_dash(&p.host),
        p.robot.as_deref().map_or("-", or_dash),
        p.provider.as_deref().map_or("-", or_dash),
        model.map_or("-", or_dash),
    )
}

fn print_entries(out: &mut impl Write, e: &Entries) -> anyhow::Result<()> {
    for p in &e.plans {
        writeln!(out, "plan {} (domain {})", p.signature, short(&p.domain_fp))?;
        writeln!(out, "  source {}, cost {}", p.source.as_str(), p.cost)?;
        writeln!(
            out,
            "  {}",
            provenance_line(&p.approved_by, &p.approved_at, &p.provenance, p.model.as_deref())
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
        writeln!(
            out,
            "  {}",
            provenance_line(&f.approved_by, &f.approved_at, &f.provenance, f.model.as_deref())
        )?;
        if let Some(m) = &f.model {
            writeln!(out, "  model {m}, prompt {}", f.prompt_sha.as_deref().map_or("-", short))?;
        }
        writeln!(out, "  rationale: {}", f.rationale)?;
        writeln!(out, "  fixes: {}", serde_json::to_string(&f.fixes)?)?;
    }
    for c in &e.confirmations {
        writeln!(
            out,
            "confirmed {} {} (domain {}) by {} (operator {}) at {} on host {}, robot {}: {}",
            match c.kind {
                EntryKind::Plan => "plan",
                EntryKind::Flaw => "flaw",
            },
            short(&c.signature),
            short(&c.domain_fp),
            c.approved_by,
            or_dash(&c.operator),
            c.approved_at,
            or_dash(&c.host),
            c.robot.as_deref().unwrap_or("-"),
            if c.same { "the same entry" } else { "a different entry (the first was kept)" }
        )?;
    }
    Ok(())
}

/// The keys `list --by` knows.
const BY_KEYS: &[&str] = &["operator", "host", "robot", "provider", "model", "approved-by"];

fn key_of<'a>(e: &'a EntrySummary, key: &str) -> &'a str {
    match key {
        "operator" => &e.provenance.operator,
        "host" => &e.provenance.host,
        "robot" => e.provenance.robot.as_deref().unwrap_or(""),
        "provider" => e.provenance.provider.as_deref().unwrap_or(""),
        "model" => e.model.as_deref().unwrap_or(""),
        _ => &e.approved_by,
    }
}

/// Opens the cache a `cache` subcommand browses; a file that does not exist yet is not
/// created (an empty in-memory cache stands in for it).
fn open_browse(loc: &std::ffi::OsStr) -> anyhow::Result<Cache> {
    let location = Location::parse(loc)?;
    if let Location::Sqlite(path) = &location {
        // Browsing a cache that does not exist yet must not create one: use an empty one. A
        // path that cannot be looked at (a folder the user cannot enter) is an error.
        match std::fs::metadata(path) {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(Cache::open_in_memory()?)
            }
            Err(e) => anyhow::bail!("cannot read the cache {}: {e}", path.display()),
        }
    }
    Ok(Cache::open_location(&location)?)
}

/// Runs `cogent cache ...`; returns the exit code.
pub fn run(args: CacheArgs) -> anyhow::Result<i32> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if let CacheAction::Sync { from, to } = &args.action {
        return sync(from, to, args.json, &mut out);
    }
    let cfg = CacheConfig::load(default_file().as_deref())?;
    let loc = resolve_location(args.cache.as_ref(), &cfg)
        .context("no cache location: give --cache PATH or set COGENT_CACHE")?;
    let cache = match open_browse(&loc) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let shown = Location::parse(&loc).map(|l| l.to_string()).unwrap_or_default();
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
        CacheAction::List { by } => list(&cache, by.as_deref(), args.json, &shown, &mut out),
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
                print_entries(
                    &mut out,
                    &Entries { plans: all.plans, flaws: all.flaws, confirmations: Vec::new() },
                )?;
            }
            Ok(exit::OK)
        }
        CacheAction::Sync { .. } => Ok(exit::OK),
    }
}

/// `cogent cache sync --from A --to B`: copies approved entries, then reports what it did.
fn sync(
    from: &std::path::Path,
    to: &std::path::Path,
    json: bool,
    out: &mut impl Write,
) -> anyhow::Result<i32> {
    let from = match open_browse(from.as_os_str()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let to = match open_location(&to.as_os_str().to_os_string()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e:#}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let report = crate::cache::sync(&from, &to)?;
    if json {
        writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        writeln!(out, "sync {} -> {}", report.from, report.to)?;
        writeln!(
            out,
            "plans: {} added, {} skipped, {} conflicts",
            report.plans.added, report.plans.skipped, report.plans.conflicts
        )?;
        writeln!(
            out,
            "flaws: {} added, {} skipped, {} conflicts",
            report.flaws.added, report.flaws.skipped, report.flaws.conflicts
        )?;
        writeln!(
            out,
            "confirmations: {} added, {} skipped",
            report.confirmations.added, report.confirmations.skipped
        )?;
        for c in &report.conflicts {
            writeln!(
                out,
                "conflict {} {}: kept the approval by {} at {}; recorded the one by {} at {} as a confirmation",
                match c.kind {
                    EntryKind::Plan => "plan",
                    EntryKind::Flaw => "flaw",
                },
                c.signature,
                c.kept_approved_by,
                c.kept_approved_at,
                c.incoming_approved_by,
                c.incoming_approved_at
            )?;
        }
    }
    Ok(exit::OK)
}

/// `cogent cache list [--by KEY[=VALUE]]`: one line per entry, grouped or filtered by a key.
fn list(
    cache: &Cache,
    by: Option<&str>,
    json: bool,
    shown: &str,
    out: &mut impl Write,
) -> anyhow::Result<i32> {
    let mut entries = cache.list()?;
    let mut group = None;
    if let Some(by) = by {
        let (key, value) = match by.split_once('=') {
            Some((k, v)) => (k.trim(), Some(v.trim())),
            None => (by.trim(), None),
        };
        if !BY_KEYS.contains(&key) {
            eprintln!(
                "error: --by {by}: unknown key {key:?}; use one of {}, as KEY or KEY=VALUE",
                BY_KEYS.join(", ")
            );
            return Ok(exit::INPUT_ERROR);
        }
        match value {
            Some(v) => entries.retain(|e| key_of(e, key) == v),
            None => {
                entries.sort_by(|a, b| key_of(a, key).cmp(key_of(b, key)));
                group = Some(key.to_string());
            }
        }
    }
    if json {
        writeln!(out, "{}", serde_json::to_string_pretty(&entries)?)?;
    } else if entries.is_empty() {
        writeln!(out, "(empty cache: {shown})")?;
    } else {
        let w = entries.iter().map(|e| e.signature.len()).max().unwrap_or(9);
        writeln!(
            out,
            "KIND  {:<w$}  DOMAIN{:15}{:<9} {:>9}  APPROVED BY, AT, PROVENANCE",
            "SIGNATURE", "", "SOURCE", "SIZE"
        )?;
        let mut last: Option<String> = None;
        for e in &entries {
            if let Some(key) = &group {
                let v = or_dash(key_of(e, key)).to_string();
                if last.as_ref() != Some(&v) {
                    writeln!(out, "{key} {v}:")?;
                    last = Some(v);
                }
            }
            let (kind, unit) = match e.kind {
                EntryKind::Plan => ("plan", "steps"),
                EntryKind::Flaw => ("flaw", "fixes"),
            };
            writeln!(
                out,
                "{kind}  {}  domain {}  {:<9} {:>3} {unit}  {} {}  operator {} host {} robot {} provider {}",
                e.signature,
                short(&e.domain_fp),
                e.source,
                e.size,
                e.approved_by,
                e.approved_at,
                or_dash(&e.provenance.operator),
                or_dash(&e.provenance.host),
                e.provenance.robot.as_deref().unwrap_or("-"),
                e.provenance.provider.as_deref().unwrap_or("-"),
            )?;
        }
    }
    Ok(exit::OK)
}
