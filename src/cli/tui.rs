//! `cogent tui [DOMAIN PROBLEM] [--domains DIR] [--llm ...] [--cache PATH] [--no-record]`, and
//! `cogent` with no arguments: the operator TUI on the bundled `domains/` with the offline
//! provider.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;

use crate::llm::{LlmConfig, LlmError, LlmRequest, LlmResponse, Provider, ProviderKind};
use crate::session::{Header, Recorder};
use crate::tui::runtime::{run as run_tui, TuiConfig};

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

/// A provider for a kind that this build cannot construct yet: every call fails with a reason.
struct NotAvailable {
    name: String,
    why: String,
}

impl Provider for NotAvailable {
    fn name(&self) -> &str {
        &self.name
    }
    fn model(&self) -> &str {
        "none"
    }
    fn complete(&self, _req: &LlmRequest) -> Result<LlmResponse, LlmError> {
        Err(LlmError::Other { provider: self.name.clone(), what: self.why.clone() })
    }
}

/// Builds the provider named by `--llm`.
pub fn provider(llm: &str) -> anyhow::Result<Arc<dyn Provider>> {
    let kind: ProviderKind = llm.parse().map_err(anyhow::Error::msg)?;
    let cfg = LlmConfig::load().context("reading the LLM configuration")?;
    Ok(match &kind {
        ProviderKind::Replay(file) => {
            let s = crate::session::read_session(file)?;
            Arc::new(crate::session::replay::replay_provider(&s)?)
        }
        ProviderKind::Offline => Arc::new(NotAvailable {
            name: "offline".into(),
            why: "the offline provider is not part of this build yet".into(),
        }),
        _ => match cfg.network_provider(&kind, crate::llm::CancelFlag::new())? {
            Some(p) => Arc::from(p),
            None => anyhow::bail!("cannot build the {kind} provider"),
        },
    })
}

/// Runs the TUI; exit code 0 when the operator quits.
pub fn run(args: TuiArgs) -> anyhow::Result<i32> {
    let provider = provider(&args.llm)?;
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
            provider: provider.name().to_string(),
            model: provider.model().to_string(),
            label: "tui".into(),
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
        cache_path,
        recorder,
        tick: Duration::from_millis(100),
    })?;
    if let Some(p) = session {
        eprintln!("session recorded in {}", p.display());
    }
    Ok(crate::cli::exit::OK)
}
