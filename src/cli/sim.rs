//! `cogent sim DOMAIN PROBLEM [PLANFILE] [--mcap FILE|DIR] [--bag DIR] [--realtime] [--json]
//! [--bench] [--max-replans N] [--replan-time-limit S]`: run a plan (the planner's, without PLANFILE) in
//! the domain's bound scene on the simulated Panda; the run itself is `sim::run_task`.
//!
//! Exit codes: 0 the goal holds; 1 the plan is invalid (not executed); 2 input error; 13 the
//! domain has no scene binding; 14 the execution failed (a mismatch not recovered, a failed
//! skill, the goal not held).

use crate::cli::exit;
use crate::pddl::load::load_files;
use crate::pddl::Plan;
use crate::sim::mcap_log::{LogOptions, RunEnd};
use crate::sim::world::DT;
use crate::sim::{
    run_task, Binding, CancelToken, RunConfig, RunOutcome, Scene, SimWorld, SkillTable, TaskReport,
};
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
    /// Scene file (TOML) instead of the domain's bound scene (then --skills is needed too).
    #[arg(long, requires = "skills")]
    pub scene: Option<PathBuf>,
    /// Skill table (TOML) instead of the domain's bound one.
    #[arg(long)]
    pub skills: Option<PathBuf>,
    /// Perturb the scene with this seed within the bounds its data states (base start, item
    /// poses ±3 cm / ±15°, closed doors inside their detent); the same seed, the same run.
    #[arg(long, value_name = "SEED")]
    pub randomize: Option<u64>,
    /// Re-plans allowed after kernel mismatches.
    #[arg(long, default_value_t = 2)]
    pub max_replans: usize,
    /// Time limit of each re-planning search (s; positive, at most one week).
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS", value_parser = super::output::seconds)]
    pub replan_time_limit: f64,
    /// Camera frames per second of sim time in the log (`/camera/NAME/...`; 0: none).
    #[arg(long, default_value_t = crate::sim::mcap_log::CAMERA_HZ)]
    pub camera_rate: f64,
}

/// What a run executes in: the scene, the skill table and the domain's scene binding, read
/// once.
pub struct Setting {
    pub scene: Scene,
    pub skills: SkillTable,
    /// The domain's bundled binding (a kitchen's household skills need it).
    pub binding: Option<Binding>,
}

impl Setting {
    /// The world of `scene` (this setting's, or a perturbed copy of it), given the binding
    /// when it is a kitchen.
    pub fn world(&self, scene: Scene) -> anyhow::Result<SimWorld> {
        let mut world = SimWorld::new(scene)?;
        if world.scene.kitchen.is_some() {
            world.binding = self.binding.clone();
        }
        Ok(world)
    }
}

/// The scene and skill table for `domain`: the files given, or the domain's bundled binding.
/// `Ok(None)`: the domain has no binding.
pub fn load_scene_and_skills(
    domain: &str,
    scene: Option<&Path>,
    skills: Option<&Path>,
) -> anyhow::Result<Option<Setting>> {
    let binding = Binding::for_domain(domain)?;
    let skills = match (skills, &binding) {
        (Some(p), _) => SkillTable::from_file(p)?,
        (None, Some(b)) => b.skills()?,
        (None, None) => return Ok(None),
    };
    let scene = match (scene, &binding) {
        (Some(p), _) => Scene::from_file(p)?,
        (None, Some(b)) => b.scene()?,
        (None, None) => return Ok(None),
    };
    Ok(Some(Setting { scene, skills, binding }))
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
    // `wall_s` and `cpu_s` cover the whole command (reading the files, planning, building the
    // world, the run, finishing the log), all but the `--bench` stepping, timed on its own.
    let started = Instant::now();
    let cpu_started = thread_cpu_seconds();
    let (domain, problem) = match load_files(&args.domain, &args.problem) {
        Ok(dp) => dp,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let plan = match &args.plan {
        Some(plan_path) => {
            let text = match std::fs::read_to_string(plan_path) {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("error: cannot read {}: {e}", plan_path.display());
                    return Ok(exit::INPUT_ERROR);
                }
            };
            match Plan::parse(&text) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("error: {}: {e}", plan_path.display());
                    return Ok(exit::INPUT_ERROR);
                }
            }
        }
        None => Plan::default(),
    };
    let Some(setting) =
        load_scene_and_skills(domain.name.as_str(), args.scene.as_deref(), args.skills.as_deref())?
    else {
        let bound = Binding::domains()?;
        let why = format!(
            "domain {} has no scene binding (bound domains: {}); nothing was executed",
            domain.name,
            bound.join(", ")
        );
        let report = TaskReport::not_run(RunOutcome::NoScene, &problem, &plan, why.clone());
        return finish(&args, &report, None, None, &why, None);
    };
    // Without a plan file the planner (which validates what it finds) plans first.
    let plan = if args.plan.is_some() {
        plan
    } else {
        let report = crate::planner::plan(
            &domain,
            &problem,
            &crate::planner::PlanOptions::default().with_time_limit(args.replan_time_limit),
            &crate::search::CancelToken::new(),
            &mut |_| {},
        )?;
        if report.status != crate::planner::Status::Solved {
            let why = format!("no plan to execute: the planner says {}", report.status.as_str());
            let r = TaskReport::not_run(RunOutcome::InvalidPlan, &problem, &[], why.clone());
            return finish(&args, &r, None, None, &why, None);
        }
        if !args.json {
            eprintln!("planned {} steps (validated)", report.plan.len());
        }
        report.plan
    };
    let scene = match args.randomize {
        Some(seed) => crate::sim::randomize::perturb_scene(&setting.scene, seed),
        None => setting.scene.clone(),
    };
    let bench_started = Instant::now();
    let bench_cpu_started = thread_cpu_seconds();
    let bench = if args.bench { Some(bench_stepping(&scene, 10.0)?) } else { None };
    let bench_wall = bench_started.elapsed().as_secs_f64();
    let bench_cpu = match (bench_cpu_started, thread_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    let mut world = setting.world(scene)?;
    let mut inputs: Vec<&Path> = vec![&args.domain, &args.problem];
    inputs
        .extend([&args.plan, &args.scene, &args.skills].into_iter().flatten().map(|p| p.as_path()));
    let recorder = match crate::cli::sim_log::open_recorder(
        args.mcap.as_deref(),
        args.bag.as_deref(),
        &problem.name.to_string(),
        &inputs,
        &world,
        LogOptions { camera_hz: args.camera_rate },
    ) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let cfg = RunConfig {
        max_replans: args.max_replans,
        replan_time_limit: args.replan_time_limit,
        realtime: args.realtime,
        recorder,
        perturbations: Vec::new(),
        // The sink below ignores every event.
        quiet: true,
    };
    let mut report = run_task(
        &mut world,
        &domain,
        &problem,
        &plan,
        &setting.skills,
        &cfg,
        &CancelToken::new(),
        &mut |_| {},
    )?;
    let recording = match &cfg.recorder {
        Some(r) => Some(r.finish(&world, &RunEnd::from(&report))?),
        None => None,
    };
    let log_path = recording.and_then(|r| r.bag.or(r.path));
    report.wall_s = started.elapsed().as_secs_f64() - bench_wall;
    report.real_time_factor = if report.wall_s > 0.0 { report.sim_s / report.wall_s } else { 0.0 };
    let cpu_s = match (cpu_started, thread_cpu_seconds()) {
        (Some(a), Some(b)) => Some(b - a - bench_cpu),
        _ => None,
    };
    let why = report.failure.clone().unwrap_or_default();
    finish(&args, &report, bench, log_path, &why, cpu_s)
}

/// Prints the report and returns the exit code.
fn finish(
    args: &SimArgs,
    report: &TaskReport,
    bench: Option<StepBench>,
    log_path: Option<PathBuf>,
    why: &str,
    cpu_s: Option<f64>,
) -> anyhow::Result<i32> {
    let code = match report.outcome {
        RunOutcome::InvalidPlan => exit::INVALID,
        RunOutcome::NoScene => exit::NO_SCENE,
        RunOutcome::Completed if report.goal_held == Some(true) => exit::OK,
        _ => exit::EXECUTION_FAILED,
    };
    if args.json {
        let mut v = serde_json::to_value(report)?;
        if let serde_json::Value::Object(m) = &mut v {
            if let Some(b) = bench {
                m.insert(
                    "bench".into(),
                    serde_json::json!({"stepping": b, "task_wall_seconds": report.wall_s}),
                );
            }
            m.insert("ok".into(), serde_json::json!(code == exit::OK));
            if let Some(c) = cpu_s {
                m.insert("cpu_s".into(), serde_json::json!(c));
            }
            if let Some(p) = &log_path {
                m.insert("log".into(), serde_json::json!(p.display().to_string()));
            }
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        if code != exit::OK && !why.is_empty() {
            eprintln!("{why}");
        }
        return Ok(code);
    }
    if matches!(report.outcome, RunOutcome::InvalidPlan | RunOutcome::NoScene) {
        eprintln!("{why}");
        return Ok(code);
    }
    print_human(report);
    if let Some(p) = &log_path {
        println!("log: {}", p.display());
    }
    if let Some(b) = bench {
        let cpu =
            b.cpu_real_time_factor.map(|c| format!(", {c:.1}x per CPU second")).unwrap_or_default();
        println!(
            "bench: {:.1} µs per physics step at 1 kHz = {:.1}x real time{cpu} (headless, one thread, 10 s hold); task {:.2} s sim in {:.3} s wall ({:.1}x)",
            b.micros_per_step, b.real_time_factor, report.sim_s, report.wall_s, report.real_time_factor
        );
    }
    Ok(code)
}

/// Reads and validates a plan file against the domain and problem. `Ok(Err(code))` is a
/// refusal already reported on stderr: 2 for a plan that does not parse, 1 for an invalid
/// plan (which is never executed).
pub fn validated_plan(
    domain: &crate::pddl::Domain,
    problem: &crate::pddl::Problem,
    plan_path: &Path,
) -> anyhow::Result<Result<Plan, i32>> {
    use anyhow::Context;
    let text = std::fs::read_to_string(plan_path)
        .with_context(|| format!("cannot read {}", plan_path.display()))?;
    let plan = match Plan::parse(&text) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {}: {e}", plan_path.display());
            return Ok(Err(exit::INPUT_ERROR));
        }
    };
    let v = crate::validate::validate(domain, problem, &plan);
    if let Some(f) = v.failure {
        eprintln!(
            "the plan is not valid, so it is not executed: {}{}",
            f.step.map(|s| format!("step {s}: ")).unwrap_or_default(),
            f.reason
        );
        return Ok(Err(exit::INVALID));
    }
    Ok(Ok(plan))
}

fn print_human(report: &TaskReport) {
    println!(
        "{:>4}  {:<50} {:>7} {:>7}  kernel before the step",
        "step", "action", "sim s", "wall s"
    );
    let mut plan = 0;
    for s in &report.steps {
        if s.plan != plan {
            plan = s.plan;
            if let Some(r) = report.replans.get(plan - 1) {
                println!(
                    "re-plan {plan}: kernel failed ({}), {} new steps (validated)",
                    r.mismatch.join(" "),
                    r.plan.len()
                );
            }
        }
        let checks = if s.checks.checked.is_empty() {
            "-".to_string()
        } else {
            format!("{} facts held", s.checks.checked.len())
        };
        println!(
            "{:>4}  {:<50} {:>7.2} {:>7.3}  {checks}",
            s.index + 1,
            s.action,
            s.sim_s,
            s.wall_s
        );
        for n in &s.notes {
            println!("      {n}");
        }
    }
    if let Some(r) = report.replans.last().filter(|r| r.plan.is_empty()) {
        println!(
            "re-plan: kernel failed ({}); the planner says {}",
            r.mismatch.join(" "),
            r.status
        );
    }
    match &report.failure {
        None => println!("outcome: {}", report.outcome.as_str()),
        Some(f) => println!("outcome: {}: {f}", report.outcome.as_str()),
    }
    println!("perceived facts:");
    for f in &report.perceived {
        println!("  {f}");
    }
    if !report.fixtures.is_empty() {
        let v: Vec<String> = report.fixtures.iter().map(|(k, v)| format!("{k} {v:.3}")).collect();
        println!("fixtures (rad or m): {}", v.join(", "));
    }
    match report.goal_held {
        Some(true) => println!("goal: holds ({})", report.goal.join(" ")),
        Some(false) => println!("goal: NOT held ({})", report.goal.join(" ")),
        None => println!("goal: not judged (no step ran)"),
    }
    println!(
        "sim {:.2} s in {:.3} s wall ({:.1}x real time, {} steps at 1 kHz, {} re-plans)",
        report.sim_s,
        report.wall_s,
        report.real_time_factor,
        report.physics_steps,
        report.replans.len()
    );
}
