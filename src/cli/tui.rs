//! `cogent tui [DOMAIN PROBLEM] [--domains DIR] [--llm ...] [--cache PATH] [--no-record]`, and
//! `cogent` with no arguments: the operator TUI on the bundled `domains/` with the offline
//! provider.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;

use crate::commonsense::Offline;
use crate::llm::{CancelFlag, LlmConfig, Provider, ProviderKind};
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
    /// The cache file (default: `COGENT_CACHE`, else the user's data directory).
    #[arg(long, env = "COGENT_CACHE")]
    pub cache: Option<PathBuf>,
    /// Run without a cache.
    #[arg(long, conflicts_with = "cache")]
    pub no_cache: bool,
    /// Do not record this run in `sessions/`.
    #[arg(long)]
    pub no_record: bool,
    /// A few words naming the session (its file name's slug).
    #[arg(long, default_value = "tui")]
    pub label: String,
    /// Where sessions are recorded.
    #[arg(long, env = "COGENT_SESSIONS", default_value = "sessions")]
    pub sessions: PathBuf,
}

impl Default for TuiArgs {
    fn default() -> Self {
        TuiArgs {
            domain: None,
            problem: None,
            domains: std::env::var_os("COGENT_DOMAINS").map(PathBuf::from),
            llm: "offline".into(),
            cache: std::env::var_os("COGENT_CACHE").filter(|v| !v.is_empty()).map(PathBuf::from),
            no_cache: false,
            no_record: false,
            label: "tui".into(),
            sessions: std::env::var_os("COGENT_SESSIONS")
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("sessions")),
        }
    }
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
        ProviderKind::Offline => (
            Arc::new(|cancel: &CancelToken| {
                Arc::new(Offline::with_cancel(cancel.clone())) as Arc<dyn Provider>
            }),
            "offline".into(),
        ),
        ProviderKind::Replay(file) => {
            let s = crate::session::read_session(file)?;
            let p: Arc<dyn Provider> = Arc::new(crate::session::replay::replay_provider(&s)?);
            (Arc::new(move |_: &CancelToken| p.clone()), "replay".into())
        }
        _ => {
            let p: Arc<dyn Provider> = match cfg.network_provider(&kind, CancelFlag::new())? {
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
    let (provider, provider_name) = provider(&args.llm)?;
    let domains = args.domains.clone().unwrap_or_else(default_domains);
    let catalogue = match (&args.domain, &args.problem) {
        (Some(d), Some(p)) => Some(vec![crate::tui::scenes::single_scene(d, p)]),
        _ => None,
    };
    let cache_path = if args.no_cache {
        None
    } else {
        match args.cache.clone().or_else(crate::cache::default_path) {
            Some(p) => {
                if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir)
                        .with_context(|| format!("creating {}", dir.display()))?;
                }
                Some(p)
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
        Some(
            Recorder::create(&args.sessions, header)
                .with_context(|| format!("recording in {}", args.sessions.display()))?,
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
