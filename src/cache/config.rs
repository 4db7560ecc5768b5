//! The `[cache]` table of `config.toml`:
//!
//! ```toml
//! [cache]
//! location = "postgres://robot@db.example:5432/cogent?sslmode=require"  # or a path
//! optional = false        # true: a cache that cannot be opened is a warning, not an error
//! operator = "alice"      # default: COGENT_OPERATOR, else the OS user
//! robot = "panda-3"       # default: COGENT_ROBOT, else none
//! host = "cell-2"         # default: COGENT_HOST, else the host name
//! ```
//!
//! Order: `--cache` wins over `COGENT_CACHE`, which wins over `location`; the environment wins
//! over the file for `operator`, `robot` and `host`. A password is best kept out of the file:
//! the URL may omit it and `PGPASSWORD` supply it.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::{CacheError, Provenance};

/// The `[cache]` table.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct CacheConfig {
    pub location: Option<String>,
    #[serde(default)]
    pub optional: bool,
    pub operator: Option<String>,
    pub robot: Option<String>,
    pub host: Option<String>,
}

#[derive(Deserialize, Default)]
struct FileWithCache {
    #[serde(default)]
    cache: CacheConfig,
}

impl CacheConfig {
    /// Reads the `[cache]` table of `file` (a missing file or table means defaults).
    pub fn load(file: Option<&Path>) -> Result<CacheConfig, CacheError> {
        let Some(path) = file.filter(|p| p.exists()) else { return Ok(CacheConfig::default()) };
        let bad =
            |what: String| CacheError::BadLocation { location: path.display().to_string(), what };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| bad(e.message().to_string()))?;
        let Some(cache) = table.get("cache") else { return Ok(CacheConfig::default()) };
        let f: FileWithCache = toml::Table::from_iter([("cache".to_string(), cache.clone())])
            .try_into()
            .map_err(|e: toml::de::Error| bad(format!("[cache]: {}", e.message())))?;
        Ok(f.cache)
    }

    /// This machine's provenance: the environment, then this table, then the OS.
    pub fn identity(&self) -> Provenance {
        let env = |k: &str| std::env::var(k).ok().filter(|v| !v.trim().is_empty());
        let file = |v: &Option<String>| v.clone().filter(|v| !v.trim().is_empty());
        Provenance {
            operator: env("COGENT_OPERATOR")
                .or_else(|| file(&self.operator))
                .or_else(|| whoami::username().ok())
                .unwrap_or_else(|| "unknown".to_string()),
            host: env("COGENT_HOST")
                .or_else(|| file(&self.host))
                .or_else(|| whoami::hostname().ok())
                .unwrap_or_else(|| "unknown".to_string()),
            robot: env("COGENT_ROBOT").or_else(|| file(&self.robot)),
            provider: None,
        }
    }
}

/// `COGENT_CONFIG`, else `<config dir>/cogent/config.toml` (the file the LLM settings share).
pub fn default_file() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("COGENT_CONFIG").filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    directories::ProjectDirs::from("", "", "cogent").map(|d| d.config_dir().join("config.toml"))
}
