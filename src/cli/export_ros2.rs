//! `cogent export-ros2 RUN.mcap|PLANFILE --out FILE.py`: write an rclpy script that replays an
//! executed joint trajectory. From a plan file, the plan is first run in the simulator (its
//! log is kept next to the script as `FILE.mcap`).
//!
//! Exit codes: 0 written; 2 input error.

use crate::cli::exit;
use crate::cli::sim::load_scene_and_skills;
use crate::sim::mcap_log::read_run_log;
use crate::sim::mcap_log::McapLog;
use crate::sim::ros2_export::rclpy_script;
use crate::sim::{execute, CancelToken, RunOptions, SimWorld};
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;

/// Write a ROS 2 Python (rclpy) script replaying a simulated run's joint trajectory.
#[derive(Args, Debug)]
pub struct ExportRos2Args {
    /// A run log (`.mcap`, from `cogent sim --mcap`) or a plan file to simulate first.
    pub input: PathBuf,
    /// The Python file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Scene file for simulating a plan (default: the bundled cube tabletop).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Skill table for simulating a plan (default: the bundled cube-black-dot table).
    #[arg(long)]
    pub skills: Option<PathBuf>,
}

const MCAP_MAGIC: &[u8] = b"\x89MCAP";

/// Runs `cogent export-ros2`; returns the exit code.
pub fn run(args: ExportRos2Args) -> anyhow::Result<i32> {
    let bytes = std::fs::read(&args.input)
        .with_context(|| format!("cannot read {}", args.input.display()))?;
    let (log_bytes, note) = if bytes.starts_with(MCAP_MAGIC) {
        (bytes, String::new())
    } else {
        let text = String::from_utf8(bytes)
            .with_context(|| format!("{} is neither MCAP nor a text plan", args.input.display()))?;
        let plan =
            crate::validate::parse_plan(&text).with_context(|| args.input.display().to_string())?;
        // A bare plan file names no domain: it runs in the cube domain's bound scene.
        let (scene, skills) =
            load_scene_and_skills("cube-black-dot", args.scene.as_deref(), args.skills.as_deref())?
                .context("the cube-black-dot scene binding is missing")?;
        let mut world = SimWorld::new(scene)?;
        let log_path = args.out.with_extension("mcap");
        let mut log = McapLog::create(&log_path)?;
        let report = execute(
            &mut world,
            &plan,
            &skills,
            &RunOptions::default(),
            &CancelToken::new(),
            Some(&mut log),
            &mut |_| {},
        )?;
        log.finish()?;
        let note = format!(
            " (simulated {} steps, {:.2} s sim; log {})",
            report.steps.len(),
            report.sim_time,
            log_path.display()
        );
        let bytes = std::fs::read(&log_path)
            .with_context(|| format!("cannot read {}", log_path.display()))?;
        (bytes, note)
    };
    let log = match read_run_log(&log_bytes) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {}: {e}", args.input.display());
            return Ok(exit::INPUT_ERROR);
        }
    };
    if log.joint_states.is_empty() {
        eprintln!("error: {} has no /joint_states messages", args.input.display());
        return Ok(exit::INPUT_ERROR);
    }
    let py = rclpy_script(&log, &args.input.display().to_string());
    std::fs::write(&args.out, py)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    println!(
        "wrote {}: {} joint states, {} plan events{note}",
        args.out.display(),
        log.joint_states.len(),
        log.plan_events.len()
    );
    Ok(exit::OK)
}
