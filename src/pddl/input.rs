//! Reading and echoing outside input safely: every input file is read through [`read_capped`]
//! (at most [`max_input_bytes`], 64 MB unless `--max-input-mb` raises it, so `/dev/zero` as a
//! domain is an error, not an allocation failure), and text echoed back in a message goes
//! through [`echo`] (cut to a bounded length, control characters escaped, so an input can
//! neither flood the terminal nor drive it with raw escape sequences).

use std::io::Read;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// The input cap unless `--max-input-mb` says otherwise, in MB.
pub const DEFAULT_MAX_INPUT_MB: u64 = 64;

static MAX_INPUT_BYTES: AtomicU64 = AtomicU64::new(DEFAULT_MAX_INPUT_MB * 1024 * 1024);

/// Sets the process-wide input cap (the command line does this once, from `--max-input-mb`).
pub fn set_max_input_mb(mb: u64) {
    MAX_INPUT_BYTES.store(mb.saturating_mul(1024 * 1024), Ordering::Relaxed);
}

/// The current input cap, in bytes.
pub fn max_input_bytes() -> u64 {
    MAX_INPUT_BYTES.load(Ordering::Relaxed)
}

/// Reads a whole input file, refusing one larger than the cap (checked while reading, so
/// endless files like `/dev/zero` stop at the cap).
pub fn read_capped(path: &Path) -> std::io::Result<Vec<u8>> {
    let cap = max_input_bytes();
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(cap.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "larger than the {} MB input limit (raise it with --max-input-mb)",
                cap / (1024 * 1024)
            ),
        ));
    }
    Ok(bytes)
}

/// The most characters of an input echoed in one message.
pub const ECHO_CHARS: usize = 120;

/// `text` as a message may show it: at most [`ECHO_CHARS`] characters (then `… (N more
/// characters)`), with control characters (ESC, CR, NUL, ...) written as `\u{1b}` escapes.
pub fn echo(text: &str) -> String {
    echo_at(text, ECHO_CHARS)
}

/// [`echo`] with another length bound (for messages that quote whole conditions).
pub fn echo_at(text: &str, max_chars: usize) -> String {
    let mut out = String::new();
    let mut chars = text.chars();
    for (shown, c) in chars.by_ref().enumerate() {
        if shown == max_chars {
            let rest = 1 + chars.count();
            out.push_str(&format!("… ({rest} more characters)"));
            return out;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn echo_cuts_and_escapes() {
        assert_eq!(echo("(a\x1b[31m)"), "(a\\u{1b}[31m)");
        let long = "x".repeat(1000);
        let e = echo(&long);
        assert!(e.starts_with(&"x".repeat(ECHO_CHARS)));
        assert!(e.ends_with("(880 more characters)"), "{e}");
    }
}
