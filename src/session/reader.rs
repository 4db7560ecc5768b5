//! The session reader: every line parsed, errors naming the line; a final line cut off without
//! its newline (a crash mid-write) is dropped and reported, not an error.

use std::path::{Path, PathBuf};

use super::record::{Header, Record, SESSION_VERSION};

/// Why a session could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: the file is empty", path.display())]
    Empty { path: PathBuf },
    #[error("{}:1: the first line is not a session header", path.display())]
    NoHeader { path: PathBuf },
    #[error("{}:1: session format version {found} is not supported (this build reads {supported})", path.display())]
    Version { path: PathBuf, found: u32, supported: u32 },
    #[error("{}:{line}: {}", path.display(), crate::pddl::input::echo(message))]
    Corrupt { path: PathBuf, line: usize, message: String },
    #[error("cannot encode a session record: {message}")]
    Encode { message: String },
}

/// A line dropped because the file ends in the middle of it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Truncated {
    /// 1-based line number.
    pub line: usize,
    pub bytes: usize,
}

/// A session read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct Session {
    pub path: PathBuf,
    pub header: Header,
    /// Every record after the header, in file order.
    pub records: Vec<Record>,
    /// Set when the final line was cut off.
    pub truncated: Option<Truncated>,
}

/// Reads and checks a session file.
pub fn read_session(path: &Path) -> Result<Session, SessionError> {
    let bytes = crate::pddl::input::read_capped(path)
        .map_err(|source| SessionError::Io { path: path.to_path_buf(), source })?;
    parse_session(path, &bytes)
}

/// Parses session bytes (`path` is only used in messages).
pub fn parse_session(path: &Path, bytes: &[u8]) -> Result<Session, SessionError> {
    let corrupt = |line: usize, message: String| SessionError::Corrupt {
        path: path.to_path_buf(),
        line,
        message,
    };
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(SessionError::Empty { path: path.to_path_buf() });
    }
    let ends_with_newline = bytes.last() == Some(&b'\n');
    let chunks: Vec<&[u8]> = bytes.split(|b| *b == b'\n').collect();
    // `split` yields an empty last chunk after a final newline.
    let n = if ends_with_newline { chunks.len() - 1 } else { chunks.len() };
    let mut header = None;
    let mut records = Vec::new();
    let mut truncated = None;
    for (i, chunk) in chunks.iter().take(n).enumerate() {
        let line_no = i + 1;
        let is_last_unterminated = i + 1 == n && !ends_with_newline;
        if chunk.iter().all(|b| b.is_ascii_whitespace()) {
            continue;
        }
        let text = match std::str::from_utf8(chunk) {
            Ok(t) => t,
            Err(_) if is_last_unterminated && line_no > 1 => {
                truncated = Some(Truncated { line: line_no, bytes: chunk.len() });
                break;
            }
            Err(e) => return Err(corrupt(line_no, format!("not UTF-8: {e}"))),
        };
        if line_no == 1 {
            let v: serde_json::Value = serde_json::from_str(text)
                .map_err(|_| SessionError::NoHeader { path: path.to_path_buf() })?;
            if v.get("kind").and_then(|k| k.as_str()) != Some("header") {
                return Err(SessionError::NoHeader { path: path.to_path_buf() });
            }
            let found = v.get("version").and_then(|x| x.as_u64()).unwrap_or(0);
            if found != SESSION_VERSION as u64 {
                return Err(SessionError::Version {
                    path: path.to_path_buf(),
                    found: found.min(u32::MAX as u64) as u32,
                    supported: SESSION_VERSION,
                });
            }
        }
        match serde_json::from_str::<Record>(text) {
            Ok(Record::Header(h)) if header.is_none() => header = Some(h),
            Ok(Record::Header(_)) => {
                return Err(corrupt(line_no, "a second header inside the session".into()))
            }
            Ok(r) => records.push(r),
            Err(_) if is_last_unterminated && line_no > 1 => {
                truncated = Some(Truncated { line: line_no, bytes: chunk.len() });
            }
            Err(e) => return Err(corrupt(line_no, e.to_string())),
        }
    }
    let header = header.ok_or_else(|| SessionError::NoHeader { path: path.to_path_buf() })?;
    Ok(Session { path: path.to_path_buf(), header, records, truncated })
}
