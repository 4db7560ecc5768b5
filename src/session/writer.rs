//! The session writer: append-only JSONL, one flushed line per record, secrets scrubbed.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::reader::SessionError;
use super::record::{Header, Record, SESSION_VERSION};

/// Environment variables whose values must never be written.
const SECRET_VARS: &[&str] = &["ANTHROPIC_API_KEY", "OPENAI_API_KEY", "COGENT_API_KEY"];

/// Replaces secrets in `text`: the values of the key variables, `Authorization: ...` and
/// `x-api-key: ...` header values, and tokens shaped like API keys (`sk-...`).
pub fn redact(text: &str) -> String {
    let mut out = text.to_string();
    for var in SECRET_VARS {
        if let Ok(v) = std::env::var(var) {
            if v.len() >= 8 {
                out = out.replace(&v, "[redacted]");
            }
        }
    }
    // Header values.
    for header in ["authorization:", "x-api-key:", "api-key:"] {
        let mut searched = 0;
        while let Some(pos) = out[searched..].to_ascii_lowercase().find(header) {
            let start = searched + pos + header.len();
            let end = out[start..].find(['\n', '"', '\\']).map(|e| start + e).unwrap_or(out.len());
            out.replace_range(start..end, " [redacted]");
            searched = start + " [redacted]".len();
            if searched >= out.len() {
                break;
            }
        }
    }
    // Key-shaped tokens: `sk-` followed by 16+ key characters.
    let mut result = String::with_capacity(out.len());
    let mut rest = out.as_str();
    while let Some(pos) = rest.find("sk-") {
        let (before, from) = rest.split_at(pos);
        result.push_str(before);
        let tail = &from[3..];
        let n = tail
            .char_indices()
            .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
            .map(|(i, _)| i)
            .unwrap_or(tail.len());
        let boundary = before.chars().last().is_none_or(|c| !c.is_ascii_alphanumeric());
        if n >= 16 && boundary {
            result.push_str("[redacted]");
        } else {
            result.push_str(&from[..3 + n]);
        }
        rest = &tail[n..];
    }
    result.push_str(rest);
    result
}

/// A lower-case, dash-separated form of `label` for file names (at most 40 chars).
pub fn slug(label: &str) -> String {
    let mut s = String::new();
    for c in label.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') && !s.is_empty() {
            s.push('-');
        }
        if s.len() >= 40 {
            break;
        }
    }
    let s = s.trim_end_matches('-').to_string();
    if s.is_empty() {
        "session".into()
    } else {
        s
    }
}

/// Writes one session file.
pub struct Recorder {
    file: File,
    path: PathBuf,
    next_run: u32,
}

impl Recorder {
    /// Creates `dir/<timestamp>-<slug>.jsonl` (never overwriting) and writes the header.
    pub fn create(dir: &Path, header: Header) -> Result<Recorder, SessionError> {
        std::fs::create_dir_all(dir)
            .map_err(|source| SessionError::Io { path: dir.to_path_buf(), source })?;
        let stamp = chrono::Utc::now().format("%Y%m%dT%H%M%S%3fZ").to_string();
        let base = format!("{stamp}-{}", slug(&header.label));
        let mut n = 0;
        loop {
            let name = if n == 0 { format!("{base}.jsonl") } else { format!("{base}-{n}.jsonl") };
            let path = dir.join(name);
            match OpenOptions::new().append(true).create_new(true).open(&path) {
                Ok(file) => {
                    let mut r = Recorder { file, path, next_run: 1 };
                    r.write(&Record::Header(Header { version: SESSION_VERSION, ..header }))?;
                    return Ok(r);
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < 100 => n += 1,
                Err(source) => return Err(SessionError::Io { path, source }),
            }
        }
    }

    /// Appends to an existing file at `path` (the header must already be there).
    pub fn append_to(path: &Path) -> Result<Recorder, SessionError> {
        let session = super::reader::read_session(path)?;
        let next_run = session
            .records
            .iter()
            .filter_map(|r| match r {
                Record::RunStarted { run, .. } => Some(*run),
                _ => None,
            })
            .max()
            .unwrap_or(0)
            + 1;
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|source| SessionError::Io { path: path.to_path_buf(), source })?;
        Ok(Recorder { file, path: path.to_path_buf(), next_run })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A fresh run number (1, 2, ...).
    pub fn next_run(&mut self) -> u32 {
        let r = self.next_run;
        self.next_run += 1;
        r
    }

    /// Appends one record as one line and flushes it.
    pub fn write(&mut self, record: &Record) -> Result<(), SessionError> {
        let json = serde_json::to_string(record)
            .map_err(|e| SessionError::Encode { message: e.to_string() })?;
        let mut line = redact(&json);
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(|source| SessionError::Io { path: self.path.clone(), source })
    }
}
