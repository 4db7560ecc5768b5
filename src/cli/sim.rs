//! `cogent sim DOMAIN PROBLEM [PLANFILE] [--mcap FILE|DIR] [--bag DIR] [--realtime] [--json] [--bench]`: run a
//! plan on the simulated Panda, monitoring each step against what the plan expects.
//!
//! Exit codes: 0 every step's expected facts held and the perceivable goal atoms hold in the
//! perceived final state; 1 otherwise (mismatch, missing skill, failed skill, goal not held);
//! 2 input error.

use crate::cli::exit;
use crate::pddl::load::load_files;
use crate::sim::world::DT;
use crate::sim::{
    expectations, goal_atoms, parse_plan, run_plan, Outcome, RunOptions, Scene, SimReport,
    SimWorld, SkillTable,
};
use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Run a plan on the simulated Franka Panda (rapier3d, 1 kHz) and check, after every step, the
/// facts perceived from the world against the facts the plan relies on.
#[derive(Args, Debug)]
pub struct SimArgs {
    /// The domain file.
    pub domain: PathBuf,
    /// The problem file (its goal is checked on the perceived final state).
    pub problem: PathBuf,
    /// The plan, IPC form: one `(action args...)` per line, `;` comments.
    pub plan: Option<PathBuf>,
    /// Write the run's MCAP log (ROS 2: /robot_description, /tf, /joint_states, /clock,
    /// /cogent/plan, /cogent/scene, ...): FILE.mcap, or a directory for
    /// `DIR/<timestamp>-<slug>.mcap`. Re-plans go into the same file.
    #[arg(long, conflicts_with = "bag")]
    pub mcap: Option<PathBuf>,
    /// Write the run as a rosbag2 directory (metadata.yaml and one .mcap), as `ros2 bag
    /// record -s mcap -o DIR` does; DIR must not exist.
    #[arg(long)]
    pub bag: Option<PathBuf>,
    /// Pace the simulation to wall-clock time.
    #[arg(long)]
    pub realtime: bool,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Also measure the headless real-time factor and print the timings.
    #[arg(long)]
    pub bench: bool,
    /// Scene file (TOML); default: the bundled cube tabletop.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Skill table (TOML); default: the bundled cube-black-dot table.
    #[arg(long)]
    pub skills: Option<PathBuf>,
}

/// Loads the scene and skill table from the options or the bundled defaults.
pub fn load_scene_and_skills(
    scene: Option<&Path>,
    skills: Option<&Path>,
) -> anyhow::Result<(Scene, SkillTable)> {
    let scene = match scene {
        Some(p) => Scene::from_file(p)?,
        None => Scene::cube_tabletop()?,
    };
    let skills = match skills {
        Some(p) => SkillTable::from_file(p)?,
        None => SkillTable::cube_black_dot()?,
    };
    Ok((scene, skills))
}

/// This thread's CPU time (s) from `/proc/thread-self/schedstat` (Linux), if available.
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Result of [`bench_stepping`].
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct StepBench {
    /// Wall-clock microseconds per physics step.
    pub micros_per_step: f64,
    /// Sim seconds per wall second.
    pub real_time_factor: f64,
    /// Sim seconds per second of this thread's CPU time (what one free core would give).
    pub cpu_real_time_factor: Option<f64>,
}

/// Headless stepping benchmark on this thread: `seconds` of sim time holding the start pose.
pub fn bench_stepping(scene: &Scene, seconds: f64) -> anyhow::Result<StepBench> {
    let mut world = SimWorld::new(scene.clone())?;
    let n = (seconds / DT).round() as u64;
    let cpu0 = thread_cpu_seconds();
    let t0 = Instant::now();
    for _ in 0..n {
        world.step();
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = match (cpu0, thread_cpu_seconds()) {
        (Some(a), Some(b)) if b > a => Some(seconds / (b - a)),
        _ => None,
    };
    Ok(StepBench {
        micros_per_step: wall * 1e6 / n.max(1) as f64,
        real_time_factor: seconds / wall.max(1e-9),
        cpu_real_time_factor: cpu,
    })
}

/// Runs `cogent sim`; returns the exit code.
pub fn run(args: SimArgs) -> anyhow::Result<i32> {
    let (domain, problem) = match load_files(&args.domain, &args.problem) {
        Ok(dp) => dp,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    // Only a validated plan is executed: a given plan file goes through the validator, and
    // without one the planner (which validates what it finds) plans first.
    let text = match &args.plan {
        Some(plan_path) => match validated_plan(&domain, &problem, plan_path)? {
            Ok(text) => text,
            Err(code) => return Ok(code),
        },
        None => {
            let report = crate::planner::plan(
                &domain,
                &problem,
                &crate::planner::PlanOptions::default().with_time_limit(30.0),
                &crate::search::CancelToken::new(),
                &mut |_| {},
            )?;
            if report.status != crate::planner::Status::Solved {
                eprintln!("no plan to execute: the planner says {}", report.status.as_str());
                return Ok(exit::INVALID);
            }
            eprintln!("planned {} steps (validated)", report.plan.len());
            report.plan_strings().join("\n")
        }
    };
    let goal = goal_atoms(&problem);
    let (scene, skills) = load_scene_and_skills(args.scene.as_deref(), args.skills.as_deref())?;
    let bench = if args.bench { Some(bench_stepping(&scene, 10.0)?) } else { None };
    let mut world = SimWorld::new(scene)?;
    let mut inputs: Vec<&Path> = vec![&args.domain, &args.problem];
    inputs
        .extend([&args.plan, &args.scene, &args.skills].into_iter().flatten().map(|p| p.as_path()));
    let recorder = match crate::cli::sim_log::open_recorder(
        args.mcap.as_deref(),
        args.bag.as_deref(),
        &problem.name.to_string(),
        &inputs,
        &world,
    ) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let perceivable_preds: Vec<String> =
        world.scene.perception.predicates().iter().map(|s| s.to_string()).collect();
    // Execute; on a mismatch, re-plan from the perceived state (the seed's "adapts when the
    // environment changes") and go on in the same world, a bounded number of times.
    let mut current = problem.clone();
    let mut text = text;
    let mut attempt = 0;
    let report = loop {
        let plan = parse_plan(&text).context("the plan")?;
        let expected = expectations(&domain, &current, &plan)?;
        let opts = RunOptions {
            expected,
            goal: goal.clone(),
            realtime: args.realtime,
            mcap: None,
            recorder: recorder.clone(),
            perturbations: Vec::new(),
        };
        let report = run_plan(&mut world, &plan, &skills, &opts)?;
        let Outcome::Mismatch { step, .. } = &report.outcome else { break report };
        if attempt >= 2 {
            break report;
        }
        // The model's state after the executed steps, with what can be perceived replaced by
        // what was perceived.
        let done: Vec<String> = text
            .lines()
            .filter(|l| l.trim_start().starts_with('('))
            .take(step + 1)
            .map(str::to_string)
            .collect();
        let steps = crate::validate::parse_plan(&done.join("\n")).context("the executed steps")?;
        let model = match crate::validate::trace(&domain, &current, &steps) {
            Ok(states) => states.last().cloned().unwrap_or_default(),
            Err(_) => break report,
        };
        let mut init: Vec<String> = model
            .into_iter()
            .filter(|a| {
                !perceivable_preds.iter().any(|p| crate::sim::perception::predicate_of(a) == p)
            })
            .collect();
        init.extend(report.final_facts.iter().cloned());
        let next = crate::pddl::with_initial_state(&current, &init);
        let replan = crate::planner::plan(
            &domain,
            &next,
            &crate::planner::PlanOptions::default().with_time_limit(30.0),
            &crate::search::CancelToken::new(),
            &mut |_| {},
        )?;
        if replan.status != crate::planner::Status::Solved {
            eprintln!("re-planning from the perceived state failed: {}", replan.status.as_str());
            break report;
        }
        if !args.json {
            print_human(&report, &goal, &perceivable_preds);
            println!(
                "re-planning from the perceived state: {} steps (validated)\n",
                replan.plan.len()
            );
        }
        text = replan.plan_strings().join("\n");
        current = next;
        attempt += 1;
    };
    let perceivable =
        world.scene.perception.predicates().iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let ok = report.outcome == Outcome::Completed && report.goal_held;
    let recording = match &recorder {
        Some(r) => Some(r.finish(&world, &report)?),
        None => None,
    };
    let log_path = recording.as_ref().and_then(|r| r.bag.clone().or_else(|| r.path.clone()));

    if args.json {
        let mut v = serde_json::to_value(&report)?;
        if let serde_json::Value::Object(m) = &mut v {
            m.insert("goal".into(), serde_json::json!(goal));
            m.insert("perceivable_predicates".into(), serde_json::json!(perceivable));
            if let Some(b) = bench {
                m.insert(
                    "bench".into(),
                    serde_json::json!({"stepping": b, "task_wall_seconds": report.wall_time}),
                );
            }
            m.insert("ok".into(), serde_json::json!(ok));
            if let Some(p) = &log_path {
                m.insert("log".into(), serde_json::json!(p.display().to_string()));
            }
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_human(&report, &goal, &perceivable);
        if let Some(p) = &log_path {
            println!("log: {}", p.display());
        }
        if let Some(b) = bench {
            let cpu = b
                .cpu_real_time_factor
                .map(|c| format!(", {c:.1}x per CPU second"))
                .unwrap_or_default();
            println!(
                "bench: {:.1} µs per physics step at 1 kHz = {:.1}x real time{cpu} (headless, one thread, 10 s hold); plan {:.2} s sim in {:.3} s wall ({:.1}x)",
                b.micros_per_step, b.real_time_factor, report.sim_time, report.wall_time, report.real_time_factor
            );
        }
    }
    Ok(if ok { exit::OK } else { exit::INVALID })
}

/// Reads and validates a plan file against the domain and problem. `Ok(Err(code))` is a
/// refusal already reported on stderr: 2 for a plan that does not parse, 1 for an invalid
/// plan (which is never executed).
pub fn validated_plan(
    domain: &crate::pddl::Domain,
    problem: &crate::pddl::Problem,
    plan_path: &Path,
) -> anyhow::Result<Result<String, i32>> {
    let text = std::fs::read_to_string(plan_path)
        .with_context(|| format!("cannot read {}", plan_path.display()))?;
    let steps = match crate::validate::parse_plan(&text) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {}: {e}", plan_path.display());
            return Ok(Err(exit::INPUT_ERROR));
        }
    };
    let v = crate::validate::validate(domain, problem, &steps);
    if let Some(f) = v.failure {
        eprintln!(
            "the plan is not valid, so it is not executed: {}{}",
            f.step.map(|s| format!("step {s}: ")).unwrap_or_default(),
            f.reason
        );
        return Ok(Err(exit::INVALID));
    }
    Ok(Ok(text))
}

fn print_human(report: &SimReport, goal: &[String], perceivable: &[String]) {
    println!("{:>4}  {:<46} {:>7} {:>7}  expected facts", "step", "action", "sim s", "wall s");
    for s in &report.steps {
        let held = match s.expected_held {
            Some(true) => "held".to_string(),
            Some(false) => format!("NOT HELD: missing {}", s.missing.join(" ")),
            None => "-".to_string(),
        };
        println!(
            "{:>4}  {:<46} {:>7.2} {:>7.3}  {held}",
            s.index + 1,
            s.step,
            s.sim_duration,
            s.wall_seconds
        );
        for n in &s.notes {
            println!("      {n}");
        }
    }
    match &report.outcome {
        Outcome::Completed => println!("outcome: completed"),
        Outcome::Mismatch { step, missing, unexpected } => {
            println!("outcome: MISMATCH after step {}: missing {}", step + 1, missing.join(" "));
            if !unexpected.is_empty() {
                println!("         perceived instead: {}", unexpected.join(" "));
            }
        }
        Outcome::NoSkill { step, action } => {
            println!("outcome: step {} ({action}) has no skill in the skill table", step + 1)
        }
        Outcome::SkillFailed { step, action, message } => {
            println!("outcome: step {} ({action}) failed: {message}", step + 1)
        }
        Outcome::Cancelled { step } => println!("outcome: cancelled during step {}", step + 1),
    }
    println!("perceived facts:");
    for f in &report.final_facts {
        println!("  {f}");
    }
    let checked: Vec<&String> = goal
        .iter()
        .filter(|g| perceivable.iter().any(|p| crate::sim::perception::predicate_of(g) == p))
        .collect();
    if checked.is_empty() {
        println!("goal: no perceivable atoms ({}); judged by the steps' checks", goal.join(" "));
    } else if report.goal_held {
        println!("goal: holds ({} perceivable atoms)", checked.len());
    } else {
        println!("goal: NOT held, missing {}", report.goal_missing.join(" "));
    }
    println!(
        "sim {:.2} s in {:.3} s wall ({:.1}x real time, {} steps at 1 kHz)",
        report.sim_time, report.wall_time, report.real_time_factor, report.physics_steps
    );
}
