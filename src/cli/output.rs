//! What the command line writes and how: durations checked once for every command, output
//! files that are never an input and are replaced atomically (a temp file beside them, then a
//! rename), and stdout write errors turned into exit 2 with a message.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context as _;

/// The longest time limit any command accepts, in seconds (one week).
pub const MAX_SECONDS: f64 = 7.0 * 24.0 * 3600.0;

/// A clap value parser for durations in seconds: a finite number, above zero, at most
/// [`MAX_SECONDS`].
pub fn seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number of seconds"))?;
    if !v.is_finite() || v <= 0.0 {
        return Err(format!("`{s}`: a duration must be a positive, finite number of seconds"));
    }
    if v > MAX_SECONDS {
        return Err(format!("`{s}`: at most {MAX_SECONDS} seconds (one week)"));
    }
    Ok(v)
}

/// A clap value parser for a speed factor: finite, above zero, at most 1000.
pub fn factor(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if !v.is_finite() || v <= 0.0 || v > 1000.0 {
        return Err(format!("`{s}`: a factor must be a finite number in (0, 1000]"));
    }
    Ok(v)
}

/// True when `a` and `b` name the same file (the same inode, or the same resolved path when
/// `a` does not exist yet).
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        return ma.dev() == mb.dev() && ma.ino() == mb.ino();
    }
    let resolve = |p: &Path| -> Option<PathBuf> {
        let parent = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        Some(std::fs::canonicalize(parent).ok()?.join(p.file_name()?))
    };
    matches!((resolve(a), resolve(b)), (Some(x), Some(y)) if x == y)
}

/// Refuses an output path that is one of the command's inputs.
pub fn refuse_inputs(out: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    for i in inputs {
        if same_file(out, i) {
            anyhow::bail!(
                "refusing to write {}: it is an input of this command ({})",
                out.display(),
                i.display()
            );
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically: a temp file in the same folder, flushed, then renamed
/// over `path`, so a reader never sees half a file and a failed write leaves the old one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("cannot create a temp file in {}", dir.display()))?;
    tmp.write_all(bytes)
        .and_then(|_| tmp.as_file().sync_all())
        .with_context(|| format!("cannot write {}", path.display()))?;
    tmp.persist(path)
        .map_err(|e| e.error)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// The message of a panic raised by `print!`/`println!` when stdout cannot be written (a full
/// disk, `/dev/full`, a closed pipe), if this payload is one.
pub fn stdout_failure(payload: &(dyn std::any::Any + Send)) -> Option<String> {
    let text = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())?;
    text.starts_with("failed printing to std").then(|| text.to_string())
}
