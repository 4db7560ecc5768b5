//! The `[commonsense]` table of `config.toml` (the file the LLM and cache settings share):
//!
//! ```toml
//! [commonsense]
//! agents = ["robot", "porter"]   # types or objects that are the acting agent
//! ```
//!
//! `agents` names the acting agent for every task that has a type or an object of that name, as
//! a `;; cogent: agent NAME` comment in a domain does (see [`super::agent`]); a task with none of
//! them keeps the structural analysis. A missing file or table means no override.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// The `[commonsense]` table.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct CommonsenseConfig {
    /// Types or objects that are the acting agent.
    #[serde(default)]
    pub agents: Vec<String>,
}

/// A `[commonsense]` table that cannot be read, naming the file and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: cannot read: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}: {message}")]
    Parse { path: PathBuf, line: usize, message: String },
    #[error("{path}: [commonsense] agents: {message}")]
    Invalid { path: PathBuf, message: String },
}

#[derive(Deserialize, Default)]
struct FileWithCommonsense {
    #[serde(default)]
    commonsense: CommonsenseConfig,
}

impl CommonsenseConfig {
    /// Reads the `[commonsense]` table of `file` (a missing file or table means defaults).
    pub fn load(file: Option<&Path>) -> Result<CommonsenseConfig, ConfigError> {
        let Some(path) = file.filter(|p| p.exists()) else {
            return Ok(CommonsenseConfig::default());
        };
        let text = std::fs::read_to_string(path)
            .map_err(|source| ConfigError::Read { path: path.to_path_buf(), source })?;
        let line_of = |span: Option<std::ops::Range<usize>>| {
            span.map_or(1, |s| text[..s.start.min(text.len())].matches('\n').count() + 1)
        };
        let table: toml::Table = toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            line: line_of(e.span()),
            message: e.message().trim().to_string(),
        })?;
        let Some(t) = table.get("commonsense") else { return Ok(CommonsenseConfig::default()) };
        let f: FileWithCommonsense =
            toml::Table::from_iter([("commonsense".to_string(), t.clone())]).try_into().map_err(
                |e: toml::de::Error| ConfigError::Parse {
                    path: path.to_path_buf(),
                    line: 1,
                    message: format!("[commonsense]: {}", e.message().trim()),
                },
            )?;
        let cfg = f.commonsense;
        if let Some(bad) = cfg.agents.iter().find(|a| {
            a.is_empty()
                || a.starts_with('?')
                || a.chars().any(|c| c.is_whitespace() || c == '(' || c == ')')
        }) {
            return Err(ConfigError::Invalid {
                path: path.to_path_buf(),
                message: format!("{bad:?} is not a PDDL type or object name"),
            });
        }
        Ok(cfg)
    }

    /// Reads the default file: `COGENT_CONFIG`, else `<config dir>/cogent/config.toml`.
    pub fn load_default() -> Result<CommonsenseConfig, ConfigError> {
        CommonsenseConfig::load(crate::llm::config::default_config_path().as_deref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().expect("a temp dir");
        let path = dir.path().join("config.toml");
        std::fs::write(&path, text).expect("written");
        (dir, path)
    }

    #[test]
    fn the_table_names_the_agents_beside_the_other_tables() {
        let (_d, path) = write(
            "provider = \"offline\"\n[cache]\noptional = true\n[commonsense]\nagents = [\"robot\", \"porter\"]\n",
        );
        let cfg = CommonsenseConfig::load(Some(&path)).expect("loads");
        assert_eq!(cfg.agents, vec!["robot".to_string(), "porter".to_string()]);
        // The LLM settings read the same file and leave the table alone.
        crate::llm::config::LlmConfig::resolve(Some(&path), |_| None).expect("llm config loads");
    }

    #[test]
    fn a_missing_file_or_table_is_no_override() {
        assert_eq!(CommonsenseConfig::load(None).unwrap(), CommonsenseConfig::default());
        let (_d, path) = write("provider = \"offline\"\n");
        assert!(CommonsenseConfig::load(Some(&path)).unwrap().agents.is_empty());
        let gone = path.with_file_name("nothing.toml");
        assert!(CommonsenseConfig::load(Some(&gone)).unwrap().agents.is_empty());
    }

    #[test]
    fn bad_entries_name_the_file_and_what_is_wrong() {
        let (_d, path) = write("[commonsense]\nagents = 3\n");
        let e = CommonsenseConfig::load(Some(&path)).unwrap_err().to_string();
        assert!(e.contains("config.toml") && e.contains("[commonsense]"), "{e}");
        let (_d, path) = write("[commonsense]\nagent = [\"robot\"]\n");
        let e = CommonsenseConfig::load(Some(&path)).unwrap_err().to_string();
        assert!(e.contains("agent"), "{e}");
        let (_d, path) = write("[commonsense]\nagents = [\"my robot\"]\n");
        let e = CommonsenseConfig::load(Some(&path)).unwrap_err().to_string();
        assert!(e.contains("\"my robot\"") && e.contains("not a PDDL"), "{e}");
        let (_d, path) = write("[commonsense\nagents = []\n");
        let e = CommonsenseConfig::load(Some(&path)).unwrap_err().to_string();
        assert!(e.contains("config.toml:1"), "{e}");
    }
}
