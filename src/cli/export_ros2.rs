//! `cogent export-ros2 RUN.mcap|BAGDIR|PLANFILE --out FILE.py [--domain D --problem P]`: write
//! an rclpy node that runs a recorded run on a robot through its controllers
//! (`FollowJointTrajectory` for the arm, franka Grasp/Move or `GripperCommand` for the hand).
//! A plan file is validated against the domain and problem first (the same refusal as
//! `sim`) and simulated in memory; nothing but the script is written, atomically.
//!
//! Exit codes: 0 written; 1 the plan is not valid, or the run it records failed (nothing is
//! written); 2 input error; 13 the plan's domain has no scene binding.

use crate::cli::exit;
use crate::cli::sim::{load_scene_and_skills, validated_plan};
use crate::cli::sim_log::is_an_input;
use crate::pddl::load::load_files;
use crate::sim::mcap_log::{read_run_log, LogOptions, RunEnd, RunRecorder};
use crate::sim::ros2_export::rclpy_script;
use crate::sim::{run_task, CancelToken, RunConfig};
use anyhow::Context;
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Write a ROS 2 node (rclpy) that runs a simulated run on a robot through its controllers.
#[derive(Args, Debug)]
pub struct ExportRos2Args {
    /// A run log (`.mcap` or a `--bag` directory, from `cogent sim`) or a plan file to
    /// validate and simulate first.
    pub input: PathBuf,
    /// The Python file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The domain, to validate a plan file.
    #[arg(long)]
    pub domain: Option<PathBuf>,
    /// The problem, to validate a plan file.
    #[arg(long)]
    pub problem: Option<PathBuf>,
    /// Scene file for simulating a plan (default: the bundled cube tabletop).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Skill table for simulating a plan (default: the bundled cube-black-dot table).
    #[arg(long)]
    pub skills: Option<PathBuf>,
}

const MCAP_MAGIC: &[u8] = b"\x89MCAP";

/// The one `.mcap` file of a rosbag2 directory.
fn bag_file(dir: &Path) -> anyhow::Result<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    match files.as_slice() {
        [one] => Ok(one.clone()),
        [] => anyhow::bail!("{} holds no .mcap file", dir.display()),
        _ => anyhow::bail!("{} holds {} .mcap files; name one", dir.display(), files.len()),
    }
}

/// Runs `cogent export-ros2`; returns the exit code.
pub fn run(args: ExportRos2Args) -> anyhow::Result<i32> {
    let mut inputs: Vec<&Path> = vec![&args.input];
    inputs.extend(
        [&args.domain, &args.problem, &args.scene, &args.skills]
            .into_iter()
            .flatten()
            .map(|p| p.as_path()),
    );
    if is_an_input(&args.out, &inputs) || args.out.is_dir() {
        eprintln!(
            "error: --out {} is {}; it would be overwritten",
            args.out.display(),
            if args.out.is_dir() { "a directory" } else { "one of the inputs" }
        );
        return Ok(exit::INPUT_ERROR);
    }
    let input = if args.input.is_dir() {
        match bag_file(&args.input) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("error: {e}");
                return Ok(exit::INPUT_ERROR);
            }
        }
    } else {
        args.input.clone()
    };
    if is_an_input(&args.out, &[&input]) {
        eprintln!("error: --out {} is the run log it reads", args.out.display());
        return Ok(exit::INPUT_ERROR);
    }
    let bytes = match std::fs::read(&input) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", input.display());
            return Ok(exit::INPUT_ERROR);
        }
    };
    let (log_bytes, note) = if bytes.starts_with(MCAP_MAGIC) {
        (bytes, String::new())
    } else {
        match simulate(&args, &input)? {
            Ok(b) => b,
            Err(code) => return Ok(code),
        }
    };
    let log = match read_run_log(&log_bytes) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {}: {e}", input.display());
            return Ok(exit::INPUT_ERROR);
        }
    };
    if log.joint_states.is_empty() {
        eprintln!("error: {} has no /joint_states messages", input.display());
        return Ok(exit::INPUT_ERROR);
    }
    if log.outcome() == Some("failed") {
        eprintln!(
            "the run in {} failed, so it is not exported for a robot: {}",
            input.display(),
            log.plan_events.last().map(|e| e.notes.join("; ")).unwrap_or_default()
        );
        return Ok(exit::INVALID);
    }
    let py = rclpy_script(&log, &args.input.display().to_string());
    write_atomically(&args.out, py.as_bytes())?;
    println!(
        "wrote {}: {} trajectory points, {} gripper commands, {} plan events{note}",
        args.out.display(),
        log.joint_states.len(),
        log.gripper_commands.len(),
        log.plan_events.len()
    );
    Ok(exit::OK)
}

/// Validates and simulates a plan file in memory: the log's bytes and a note, or the exit
/// code of a refusal (already reported).
fn simulate(
    args: &ExportRos2Args,
    plan_path: &Path,
) -> anyhow::Result<Result<(Vec<u8>, String), i32>> {
    let (Some(domain_path), Some(problem_path)) = (&args.domain, &args.problem) else {
        eprintln!(
            "error: {} is a plan file: give --domain and --problem to validate it",
            plan_path.display()
        );
        return Ok(Err(exit::INPUT_ERROR));
    };
    let (domain, problem) = match load_files(domain_path, problem_path) {
        Ok(dp) => dp,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(Err(exit::INPUT_ERROR));
        }
    };
    let plan = match validated_plan(&domain, &problem, plan_path)? {
        Ok(p) => p,
        Err(code) => return Ok(Err(code)),
    };
    let Some(setting) =
        load_scene_and_skills(domain.name.as_str(), args.scene.as_deref(), args.skills.as_deref())?
    else {
        eprintln!("error: domain {} has no scene binding; nothing was simulated", domain.name);
        return Ok(Err(exit::NO_SCENE));
    };
    let mut world = setting.world(setting.scene.clone())?;
    // The node needs the trajectory, not the pictures: no camera frames are rendered.
    let recorder = RunRecorder::in_memory_with(&world, LogOptions::without_cameras())?;
    let cfg = RunConfig { recorder: Some(recorder.clone()), ..RunConfig::default() };
    let report = run_task(
        &mut world,
        &domain,
        &problem,
        &plan,
        &setting.skills,
        &cfg,
        &CancelToken::new(),
        &mut |_| {},
    )?;
    let recording = recorder.finish(&world, &RunEnd::from(&report))?;
    let note = format!(" (simulated {} steps, {:.2} s sim)", report.steps.len(), report.sim_s);
    Ok(Ok((recording.bytes.unwrap_or_default(), note)))
}

/// Writes `bytes` to `path` through a temporary file beside it, renamed into place.
fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut b = tempfile::Builder::new();
    b.prefix(".cogent-").suffix(".py.partial");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o755));
    }
    let mut tmp =
        b.tempfile_in(&dir).with_context(|| format!("cannot write in {}", dir.display()))?;
    tmp.write_all(bytes).with_context(|| format!("cannot write {}", path.display()))?;
    tmp.as_file().sync_all().with_context(|| format!("cannot write {}", path.display()))?;
    tmp.persist(path)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {}", path.display(), e.error))?;
    Ok(())
}
