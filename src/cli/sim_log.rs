//! Where `cogent sim` and `cogent export-ros2` put a run's log: `--mcap FILE.mcap`, `--mcap
//! DIR` (`DIR/<timestamp>-<slug>.mcap`), or `--bag DIR` (a rosbag2 directory), never on top
//! of one of the command's inputs.

use crate::sim::mcap_log::{LogOptions, RunRecorder};
use crate::sim::SimWorld;
use std::path::{Path, PathBuf};

/// The log file `--mcap ARG` names: ARG itself when it ends in `.mcap`, else a new
/// `<UTC timestamp>-<slug>.mcap` inside the directory ARG (created if missing).
pub fn mcap_path(arg: &Path, slug: &str) -> anyhow::Result<PathBuf> {
    let text = arg.as_os_str().to_string_lossy();
    if text.ends_with(".mcap") && !arg.is_dir() {
        return Ok(arg.to_path_buf());
    }
    std::fs::create_dir_all(arg)
        .map_err(|e| anyhow::anyhow!("cannot create the log directory {}: {e}", arg.display()))?;
    let stamp = chrono::Utc::now().format("%Y%m%dT%H%M%SZ");
    let slug = slugify(slug);
    let mut path = arg.join(format!("{stamp}-{slug}.mcap"));
    let mut n = 2;
    while path.exists() {
        path = arg.join(format!("{stamp}-{slug}-{n}.mcap"));
        n += 1;
    }
    Ok(path)
}

/// Lower-case letters, digits and single dashes.
pub fn slugify(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    let out = out.trim_matches('-').to_string();
    if out.is_empty() {
        "run".into()
    } else {
        out
    }
}

/// Whether `out` is the same file as one of `inputs` (compared after resolving links).
pub fn is_an_input(out: &Path, inputs: &[&Path]) -> bool {
    let Ok(o) = out.canonicalize() else { return false };
    inputs.iter().any(|i| i.canonicalize().is_ok_and(|c| c == o))
}

/// Opens the run's recorder for `--mcap`/`--bag`, or `None` without either. An error names
/// the flag and the path.
pub fn open_recorder(
    mcap: Option<&Path>,
    bag: Option<&Path>,
    slug: &str,
    inputs: &[&Path],
    world: &SimWorld,
    opts: LogOptions,
) -> anyhow::Result<Option<RunRecorder>> {
    if let Some(dir) = bag {
        if is_an_input(dir, inputs) {
            anyhow::bail!("--bag {} is one of the inputs", dir.display());
        }
        return Ok(Some(
            RunRecorder::create_bag_with(dir, world, opts)
                .map_err(|e| anyhow::anyhow!("--bag: {e}"))?,
        ));
    }
    let Some(arg) = mcap else { return Ok(None) };
    let path = mcap_path(arg, slug)?;
    if is_an_input(&path, inputs) {
        anyhow::bail!("--mcap {} is one of the inputs; it would be overwritten", path.display());
    }
    Ok(Some(
        RunRecorder::create_with(&path, world, opts).map_err(|e| anyhow::anyhow!("--mcap: {e}"))?,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_file_name_safe() {
        assert_eq!(slugify("Cube Black-Dot / p01"), "cube-black-dot-p01");
        assert_eq!(slugify("///"), "run");
    }
}
