//! `cogent tui [DOMAIN PROBLEM] [--domains DIR] [--llm ...] [--cache PATH] [--no-record]
//! [--sessions DIR]`, and `cogent` with the same flags: the operator TUI on the bundled
//! `domains/` with the offline provider. Sessions are recorded in the user's data directory
//! (`cogent/sessions/`), never in the working directory.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;

use crate::commonsense::Offline;
use crate::llm::{LlmConfig, Provider, ProviderKind};
use crate::search::CancelToken;
use crate::session::{Header, Recorder};
use crate::tui::runtime::{run as run_tui, ProviderFactory, TuiConfig};

/// Arguments of `cogent tui`.
#[derive(clap::Args, Debug, Clone)]
pub struct TuiArgs {
    /// Open this domain file directly (with PROBLEM) instead of the picker.
    #[arg(requires = "problem")]
    pub domain: Option<PathBuf>,
    /// The problem file for DOMAIN.
    pub problem: Option<PathBuf>,
    /// The folder of domains shown in the scene picker.
    #[arg(long, env = "COGENT_DOMAINS")]
    pub domains: Option<PathBuf>,
    /// The language model: offline, anthropic, openai or replay:FILE.
    #[arg(long, default_value = "offline")]
    pub llm: String,
    /// The cache: a file path or a postgres:// URL (default: `COGENT_CACHE`, else config.toml's
    /// `[cache] location`, else the user's data directory).
    #[arg(long, env = "COGENT_CACHE")]
    pub cache: Option<PathBuf>,
    /// Run without a cache.
    #[arg(long, conflicts_with = "cache")]
    pub no_cache: bool,
    /// Do not record this session.
    #[arg(long)]
    pub no_record: bool,
    /// A few words naming the session (its file name's slug).
    #[arg(long, default_value = "tui")]
    pub label: String,
    /// Where sessions are recorded (default: `COGENT_SESSIONS`, else `cogent/sessions/` in the
    /// user's data directory).
    #[arg(long, env = "COGENT_SESSIONS", value_name = "DIR")]
    pub sessions: Option<PathBuf>,
}

/// `domains/` in the working directory, else the one this binary was built from.
fn default_domains() -> PathBuf {
    let here = PathBuf::from("domains");
    if here.is_dir() {
        return here;
    }
    let built = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/domains"));
    if built.is_dir() {
        built
    } else {
        here
    }
}

/// The provider factory named by `--llm`, and its name.
pub fn provider(llm: &str) -> anyhow::Result<(ProviderFactory, String)> {
    let kind: ProviderKind = llm.parse().map_err(anyhow::Error::msg)?;
    let cfg = LlmConfig::load().context("reading the LLM configuration")?;
    Ok(match &kind {
        ProviderKind::Offline => {
            let cs = crate::commonsense::config::CommonsenseConfig::load_default()
                .context("reading the [commonsense] configuration")?;
            (
                Arc::new(move |cancel: &CancelToken| {
                    Arc::new(Offline::configured(cancel.clone(), &cs)) as Arc<dyn Provider>
                }),
                "offline".into(),
            )
        }
        ProviderKind::Replay(file) => {
            let s = crate::session::read_session(file)?;
            let p: Arc<dyn Provider> = Arc::new(crate::session::replay::replay_provider(&s)?);
            (Arc::new(move |_: &CancelToken| p.clone()), "replay".into())
        }
        _ => {
            let p: Arc<dyn Provider> = match cfg.build_provider(&kind, CancelToken::new())? {
                Some(p) => Arc::from(p),
                None => anyhow::bail!("cannot build the {kind} provider"),
            };
            let name = format!("{}:{}", p.name(), p.model());
            (Arc::new(move |_: &CancelToken| p.clone()), name)
        }
    })
}

/// Runs the TUI; exit code 0 when the operator quits.
pub fn run(args: TuiArgs) -> anyhow::Result<i32> {
    use std::io::IsTerminal;
    // Checked before anything is created: a TUI without a terminal writes nothing.
    if !std::io::stdin().is_terminal() || !std::io::stdout().is_terminal() {
        eprintln!(
            "error: the TUI needs a terminal (stdin and stdout must both be one); \
for scripts use `cogent solve DOMAIN PROBLEM` (see `cogent solve --help`)"
        );
        return Ok(crate::cli::exit::INPUT_ERROR);
    }
    let (provider, provider_name) = provider(&args.llm)?;
    let domains = args.domains.clone().unwrap_or_else(default_domains);
    let catalogue = match (&args.domain, &args.problem) {
        (Some(d), Some(p)) => Some(vec![crate::tui::scenes::single_scene(d, p)]),
        _ => None,
    };
    let cache_path = if args.no_cache {
        None
    } else {
        let cfg = crate::cache::config::CacheConfig::load(
            crate::cache::config::default_file().as_deref(),
        )?;
        match super::cache::resolve_location(args.cache.as_ref(), &cfg) {
            Some(loc) => {
                // A postgres:// location is opened by each run; a file's folder is made now.
                if let crate::cache::Location::Sqlite(p) = crate::cache::Location::parse(&loc)? {
                    if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                        std::fs::create_dir_all(dir)
                            .with_context(|| format!("creating {}", dir.display()))?;
                    }
                }
                Some(PathBuf::from(loc))
            }
            None => None,
        }
    };
    let recorder = if args.no_record {
        None
    } else {
        let header = Header {
            version: crate::session::SESSION_VERSION,
            cogent: env!("CARGO_PKG_VERSION").into(),
            started_at: crate::cache::now_rfc3339(),
            provider: provider_name.clone(),
            model: provider(&CancelToken::new()).model().to_string(),
            label: args.label.clone(),
        };
        let dir = match args.sessions.clone().filter(|d| !d.as_os_str().is_empty()) {
            Some(d) => d,
            None => crate::session::default_dir().context(
                "no data directory for sessions: give --sessions DIR, set COGENT_SESSIONS, or use --no-record",
            )?,
        };
        Some(
            Recorder::create(&dir, header)
                .with_context(|| format!("recording in {}", dir.display()))?,
        )
    };
    let session = recorder.as_ref().map(|r| r.path().to_path_buf());
    run_tui(TuiConfig {
        domains,
        catalogue,
        provider,
        provider_name,
        cache_path,
        recorder,
        tick: Duration::from_millis(100),
    })?;
    if let Some(p) = session {
        eprintln!("session recorded in {}", p.display());
    }
    Ok(crate::cli::exit::OK)
}
