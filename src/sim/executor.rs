//! Plan execution in sim time with execution monitoring.
//!
//! Before each step: perceive the facts and check the step's kernel (what the rest of the
//! plan and the goal still need, [`super::monitor::kernels`]); a failed kernel fact stops
//! execution before the step runs and reports exactly the failed facts and the perceived
//! state, so the caller can re-plan from it. Then look the action up in the [`SkillTable`]
//! (no entry is an error, never a skip), compile the skill against the current world and
//! track it with the joint motors at 1 kHz. After the last step the goal is the kernel.
//!
//! [`run_plan`] runs on the caller's thread; [`spawn_execution`] on a background thread that
//! streams [`SimEvent`]s (joint states, action progress, sim time, real-time factor).

use super::mcap_log::{PlanEvent, RunRecorder};
use super::perception::{check_kernel, perceive, KernelCheck};
use super::skills::{Compiled, Segment, SkillKind, SkillTable};
use super::world::{SimWorld, DT};
use super::SimError;
use crate::validate::{Plan, PlanStep};
use serde::Serialize;
use std::time::{Duration, Instant};

/// Stops a running execution at the next physics step.
pub use crate::cancel::CancelToken;

/// A change to the world made from outside after a step (before its perception): the
/// "environment changes" of the hybrid loop, used by tests and demos.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Perturbation {
    /// Index of the step after which the cube is moved.
    pub after_step: usize,
    pub cube: String,
    /// New centre position (m).
    pub position: [f64; 3],
}

/// How to run a plan.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The plan's kernels ([`super::monitor::kernels`]): entry `i` is checked before step
    /// `i`, entry `n` after the last step; missing entries check nothing.
    pub kernels: Vec<Vec<String>>,
    /// Predicates no action of the domain deletes ([`super::monitor::monotone_predicates`]).
    pub monotone: Vec<String>,
    /// Pace the simulation to wall-clock time.
    pub realtime: bool,
    pub perturbations: Vec<Perturbation>,
    /// The sink ignores the per-tick stream (`Joints`, `Fixtures`, `Progress`): they are
    /// neither made nor sent, nor are joint efforts estimated unless the log records them.
    /// Every other event is sent.
    pub quiet: bool,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Outcome {
    /// Every step ran and every kernel, the goal's included, held.
    Completed,
    /// The kernel checked before `step` failed (`step == n`: the goal after the last step);
    /// `missing` are the failed kernel facts, nothing else.
    Mismatch { step: usize, missing: Vec<String> },
    /// The skill table has no entry for this action.
    NoSkill { step: usize, action: String },
    /// The skill could not be carried out (unreachable pose, nothing held, ...).
    SkillFailed { step: usize, action: String, message: String },
    /// Cancelled during `step`.
    Cancelled { step: usize },
}

/// What happened in one executed step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepReport {
    pub index: usize,
    /// IPC form `(action args...)`.
    pub step: String,
    pub skill: Option<SkillKind>,
    pub sim_start: f64,
    pub sim_duration: f64,
    pub wall_seconds: f64,
    /// The kernel checked before the step ran (every fact held, or it would not have run).
    pub checks: KernelCheck,
    pub notes: Vec<String>,
}

/// The result of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimReport {
    pub outcome: Outcome,
    pub steps: Vec<StepReport>,
    /// The last kernel checked: the failed one on a mismatch, the goal's on completion.
    pub last_check: KernelCheck,
    /// Facts perceived at the end (the state to re-plan from).
    pub final_facts: Vec<String>,
    pub sim_time: f64,
    pub wall_time: f64,
    /// Sim seconds per wall second over the whole run.
    pub real_time_factor: f64,
    pub physics_steps: u64,
}

/// What the background execution streams.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum SimEvent {
    /// The plan, in IPC form.
    Started { steps: Plan },
    /// Joint state, about every 20 ms of sim time.
    Joints {
        sim_time: f64,
        names: Vec<String>,
        position: Vec<f64>,
        velocity: Vec<f64>,
        effort: Vec<f64>,
    },
    /// Where the mobile base stands `(x, y, yaw)` and each fixture's joint value (rad or m),
    /// with every `Joints` of a kitchen scene.
    Fixtures { base: [f64; 3], values: Vec<(String, f64)> },
    /// The current action and its progress in `[0, 1]`.
    Progress { index: usize, step: String, progress: f64, sim_time: f64, real_time_factor: f64 },
    /// A kernel was checked before step `index` (`index == n`: the goal).
    Checked { index: usize, check: KernelCheck },
    /// A step finished.
    StepDone(StepReport),
    /// One plan's execution ended.
    Finished(SimReport),
    /// A kernel failed before `before_step` and the planner planned again from the perceived
    /// state (`plan` empty: it found none).
    Replanned { before_step: usize, missing: Vec<String>, plan: Plan },
    /// The whole task ended (after any re-plans).
    TaskDone(Box<super::run::TaskReport>),
}

/// Streaming period of `SimEvent::Joints` and `Progress` (sim steps).
const EVENT_EVERY: u64 = 20;
/// `/joint_states` logging period (sim steps): 100 Hz.
const JOINTS_LOG_EVERY: u64 = 10;
/// `/tf` logging period (sim steps): 20 Hz.
const TF_LOG_EVERY: u64 = 50;
/// Settling after each trajectory: until all arm joints are within this of their target (rad)...
const SETTLE_TOL: f64 = 0.01;
/// ...or this long (s).
const SETTLE_MAX: f64 = 0.6;
/// Rest after a step before perceiving (s).
const REST_TIME: f64 = 0.2;

struct Ctx<'a> {
    sink: &'a mut dyn FnMut(SimEvent),
    log: Option<&'a RunRecorder>,
    cancel: &'a CancelToken,
    realtime: bool,
    quiet: bool,
    wall_start: Instant,
    sim_start: f64,
    index: usize,
    step_text: String,
    progress_base: f64,
    progress_total: f64,
    names: Vec<String>,
}

enum Stop {
    Cancelled,
    Error(SimError),
}

impl From<SimError> for Stop {
    fn from(e: SimError) -> Self {
        Stop::Error(e)
    }
}

impl Ctx<'_> {
    fn rtf(&self, world: &SimWorld) -> f64 {
        let wall = self.wall_start.elapsed().as_secs_f64();
        if wall > 0.0 {
            (world.time - self.sim_start) / wall
        } else {
            0.0
        }
    }

    fn tick(&mut self, world: &mut SimWorld, segment_elapsed: f64) -> Result<(), Stop> {
        if self.cancel.is_cancelled() {
            return Err(Stop::Cancelled);
        }
        world.step();
        let n = world.steps;
        let log_joints = self.log.is_some() && n % JOINTS_LOG_EVERY == 0;
        let stream = !self.quiet && n % EVENT_EVERY == 0;
        if log_joints || stream {
            let st = world.robot.joint_state(&mut world.physics, true);
            if log_joints {
                if let Some(log) = &self.log {
                    log.joint_state(world, &st)?;
                }
            }
            if stream {
                let progress = if self.progress_total > 0.0 {
                    ((self.progress_base + segment_elapsed) / self.progress_total).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let rtf = self.rtf(world);
                (self.sink)(SimEvent::Joints {
                    sim_time: world.time,
                    names: self.names.clone(),
                    position: st.position,
                    velocity: st.velocity,
                    effort: st.effort,
                });
                if let (Some(k), Some(spec)) = (&world.kitchen, &world.scene.kitchen) {
                    let values = spec
                        .fixtures
                        .iter()
                        .filter_map(|f| world.fixture_value(&f.name).map(|v| (f.name.clone(), v)))
                        .collect();
                    (self.sink)(SimEvent::Fixtures { base: k.base, values });
                }
                (self.sink)(SimEvent::Progress {
                    index: self.index,
                    step: self.step_text.clone(),
                    progress,
                    sim_time: world.time,
                    real_time_factor: rtf,
                });
            }
        }
        if n % TF_LOG_EVERY == 0 {
            if let Some(log) = &self.log {
                log.tf(world)?;
            }
        }
        if self.realtime {
            let ahead = (world.time - self.sim_start) - self.wall_start.elapsed().as_secs_f64();
            if ahead > 0.005 {
                std::thread::sleep(Duration::from_secs_f64(ahead));
            }
        }
        Ok(())
    }

    fn hold(&mut self, world: &mut SimWorld, duration: f64) -> Result<(), Stop> {
        let n = (duration / DT).round() as usize;
        for k in 0..n {
            self.tick(world, k as f64 * DT)?;
        }
        Ok(())
    }
}

fn set_arm(world: &mut SimWorld, q: &[f64; 7], qd: &[f64; 7]) {
    let mut tq = world.robot.target_q.clone();
    let mut tqd = world.robot.target_qd.clone();
    for i in 0..7 {
        if let (Some(a), Some(b)) = (tq.get_mut(i), tqd.get_mut(i)) {
            *a = q[i];
            *b = qd[i];
        }
    }
    world.robot.set_targets(&mut world.physics, &tq, &tqd);
}

fn set_fingers(world: &mut SimWorld, pos: f64, vel: f64) {
    let mut tq = world.robot.target_q.clone();
    let mut tqd = world.robot.target_qd.clone();
    tq.iter_mut().skip(7).for_each(|q| *q = pos);
    tqd.iter_mut().skip(7).for_each(|v| *v = vel);
    world.robot.set_targets(&mut world.physics, &tq, &tqd);
}

fn run_segment(
    world: &mut SimWorld,
    seg: &Segment,
    ctx: &mut Ctx,
    notes: &mut Vec<String>,
) -> Result<(), Stop> {
    match seg {
        Segment::Arm { samples, dt, .. } | Segment::Reach { samples, dt, .. } => {
            let bases = match seg {
                Segment::Reach { bases, .. } => Some(bases),
                _ => None,
            };
            let total = seg.duration();
            let n = (total / DT).round() as usize;
            for k in 0..n {
                let t = k as f64 * DT;
                let i = ((t / dt) as usize).min(samples.len().saturating_sub(2));
                let (Some(a), Some(b)) = (samples.get(i), samples.get(i + 1)) else { break };
                let s = ((t - i as f64 * dt) / dt).clamp(0.0, 1.0);
                if let Some((p, r)) = bases.and_then(|v| Some((v.get(i)?, v.get(i + 1)?))) {
                    let yaw = super::kitchen::angle_diff(r[2], p[2]);
                    world.set_base([
                        p[0] + (r[0] - p[0]) * s,
                        p[1] + (r[1] - p[1]) * s,
                        p[2] + yaw * s,
                    ]);
                }
                let mut q = [0.0; 7];
                let mut qd = [0.0; 7];
                for j in 0..7 {
                    q[j] = a[j] + (b[j] - a[j]) * s;
                    qd[j] = (b[j] - a[j]) / dt;
                }
                set_arm(world, &q, &qd);
                ctx.tick(world, t)?;
            }
            if let Some(last) = samples.last() {
                if let Some(end) = bases.and_then(|v| v.last()) {
                    world.set_base(*end);
                }
                set_arm(world, last, &[0.0; 7]);
                let mut waited = 0.0;
                loop {
                    let q = world.arm_q();
                    let err = q.iter().zip(last).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                    if err < SETTLE_TOL {
                        break;
                    }
                    if waited >= SETTLE_MAX {
                        let label = match seg {
                            Segment::Arm { label, .. } | Segment::Reach { label, .. } => *label,
                            _ => "",
                        };
                        notes.push(format!(
                            "{label}: tracking error {err:.3} rad after settling {SETTLE_MAX} s"
                        ));
                        break;
                    }
                    ctx.tick(world, total)?;
                    waited += DT;
                }
            }
        }
        Segment::Gripper { position, duration } => {
            let start = world.robot.target_q.get(7).copied().unwrap_or(*position);
            let n = ((duration / DT).round() as usize).max(1);
            let vel = (position - start) / duration.max(DT);
            if let Some(log) = &ctx.log {
                log.gripper_command(world, 2.0 * position, *duration)?;
            }
            for k in 0..n {
                let s = (k + 1) as f64 / n as f64;
                set_fingers(world, start + (position - start) * s, vel);
                ctx.tick(world, k as f64 * DT)?;
            }
            set_fingers(world, *position, 0.0);
        }
        Segment::Attach { cube } => {
            if world.try_attach(cube) {
                notes.push(format!("grasped {cube} (both fingers in contact)"));
            } else {
                // Where the item stands from the fingers' centre (the TCP's frame: z along
                // the approach, y across the fingers), to tell a miss from a push.
                let at = world
                    .cube_pose(cube)
                    .map(|p| centre_note(&world.from_tcp(&p.translation.vector), ""))
                    .unwrap_or_default();
                notes.push(format!("grasp failed: the fingers do not both touch {cube}{at}"));
            }
        }
        Segment::Release => {
            if let Some(c) = world.detach() {
                notes.push(format!("released {c}"));
            }
        }
        Segment::TurnHeld { axis, angle, duration, label } => {
            let n = ((duration / DT).round() as usize).max(1);
            let inc = angle / n as f64;
            for k in 0..n {
                if !world.rotate_held(*axis, inc) {
                    notes.push("nothing held to turn".into());
                    break;
                }
                ctx.tick(world, k as f64 * DT)?;
            }
            notes.push(format!("turned {label}"));
        }
        Segment::Dwell { duration } => ctx.hold(world, *duration)?,
        Segment::Look { cube, camera } => world.look(cube, camera),
        Segment::Base { from, to, timing } => {
            let n = ((timing.duration / DT).round() as usize).max(1);
            let dyaw = super::kitchen::angle_diff(to[2], from[2]);
            for (k, s) in timing.samples(n).enumerate().skip(1) {
                world.set_base([
                    from[0] + (to[0] - from[0]) * s,
                    from[1] + (to[1] - from[1]) * s,
                    from[2] + dyaw * s,
                ]);
                ctx.tick(world, k as f64 * DT)?;
            }
        }
        Segment::GraspFixture { fixture } => {
            if world.grasp_fixture(fixture) {
                notes.push(format!("grasped the handle of {fixture} (both fingers in contact)"));
            } else {
                let at = world
                    .handle_from_tcp(fixture)
                    .map(|(o, touching)| {
                        let n = touching.iter().filter(|t| **t).count();
                        centre_note(&o, &format!("; {n} of {} fingers touch it", touching.len()))
                    })
                    .unwrap_or_default();
                notes.push(format!(
                    "grasp failed: the fingers do not both touch {fixture}'s handle{at}"
                ));
            }
        }
        Segment::ReleaseFixture => {
            world.release_fixture();
        }
        Segment::MountTool { item } => {
            if !world.mount_tool(item) {
                notes.push(format!("could not mount {item}"));
            }
        }
        Segment::Uncap { item } => {
            if !world.uncap(item) {
                notes.push(format!("{item} has no cap"));
            }
        }
        Segment::WaitAppliance { appliance, max } => {
            let n = (max / DT).round() as usize;
            for k in 0..n {
                let running = world
                    .kitchen
                    .as_ref()
                    .map(|s| s.cycles.contains_key(appliance))
                    .unwrap_or(false);
                if !running {
                    break;
                }
                ctx.tick(world, k as f64 * DT)?;
            }
        }
    }
    Ok(())
}

/// " (its centre at x, y, z m from the TCP{more})": where a grasp's target stood from the
/// fingers' centre, to tell a miss from a push or a slip.
fn centre_note(o: &nalgebra::Vector3<f64>, more: &str) -> String {
    format!(" (its centre at {:.3}, {:.3}, {:.3} m from the TCP{more})", o.x, o.y, o.z)
}

/// Runs `segments` in order (no progress bookkeeping: a step's set-down and pick-up).
fn run_segments(
    world: &mut SimWorld,
    segments: &[Segment],
    ctx: &mut Ctx,
    notes: &mut Vec<String>,
) -> Result<(), Stop> {
    segments.iter().try_for_each(|seg| run_segment(world, seg, ctx, notes))
}

/// Runs a step's preparation (a base move, a set-down) and keeps its notes; false when the
/// run was cancelled.
fn run_pre(
    world: &mut SimWorld,
    pre: &Compiled,
    ctx: &mut Ctx,
    notes: &mut Vec<String>,
) -> Result<bool, SimError> {
    notes.extend(pre.notes.iter().cloned());
    match run_segments(world, &pre.segments, ctx, notes) {
        Ok(()) => Ok(true),
        Err(Stop::Cancelled) => Ok(false),
        Err(Stop::Error(e)) => Err(e),
    }
}

fn log_event(log: &Option<&RunRecorder>, ev: &PlanEvent) -> Result<(), SimError> {
    match log {
        Some(l) => l.plan_event(ev),
        None => Ok(()),
    }
}

/// Runs `plan` on `world` on this thread, calling `sink` with every event and logging to
/// `log` (the run's recorder: this marks the attempt's beginning and end; the caller opens
/// and finishes it, so one file covers every attempt of a run).
pub fn execute(
    world: &mut SimWorld,
    plan: &[PlanStep],
    skills: &SkillTable,
    opts: &RunOptions,
    cancel: &CancelToken,
    log: Option<&RunRecorder>,
    sink: &mut dyn FnMut(SimEvent),
) -> Result<SimReport, SimError> {
    if let Some(log) = log {
        log.begin_attempt(world, plan)?;
    }
    sink(SimEvent::Started { steps: Plan::new(plan.to_vec()) });
    let names = world.joint_names();
    let mut ctx = Ctx {
        sink,
        log,
        cancel,
        realtime: opts.realtime,
        quiet: opts.quiet,
        wall_start: Instant::now(),
        sim_start: world.time,
        index: 0,
        step_text: String::new(),
        progress_base: 0.0,
        progress_total: 0.0,
        names,
    };
    let start_steps = world.steps;
    let mut reports = Vec::new();
    let mut outcome = Outcome::Completed;
    let mut last_check = KernelCheck::default();

    for index in 0..=plan.len() {
        // The kernel before this step (the goal after the last one).
        let perceived = perceive(world);
        world.history.extend(perceived.iter().cloned());
        let kernel = opts.kernels.get(index).cloned().unwrap_or_default();
        let check = check_kernel(world, &kernel, &perceived, &opts.monotone);
        (ctx.sink)(SimEvent::Checked { index, check: check.clone() });
        last_check = check.clone();
        if !check.holds() {
            log_event(
                &ctx.log,
                &PlanEvent {
                    event: "mismatch".into(),
                    step: index,
                    action: plan.get(index).map(|s| s.action.clone()).unwrap_or_default(),
                    args: plan.get(index).map(|s| s.args.clone()).unwrap_or_default(),
                    sim_time: world.time,
                    facts: perceived,
                    missing: check.missing(),
                    ..PlanEvent::default()
                },
            )?;
            outcome = Outcome::Mismatch { step: index, missing: check.missing() };
            break;
        }
        let Some(step) = plan.get(index) else { break };
        let step_wall = Instant::now();
        let sim_start = world.time;
        ctx.index = index;
        ctx.step_text = step.to_string();
        let mut plan_ev = PlanEvent {
            event: "start".into(),
            step: index,
            action: step.action.clone(),
            args: step.args.clone(),
            sim_time: world.time,
            ..PlanEvent::default()
        };
        log_event(&ctx.log, &plan_ev)?;
        let Some(kind) = skills.skill(&step.action) else {
            outcome = Outcome::NoSkill { step: index, action: step.action.clone() };
            break;
        };
        // A location with several work poses: the base first moves to the one the step works
        // from, then the step is compiled against the world as it stands there.
        let mut pre_notes = Vec::new();
        if let Some(pre) = super::household::work_pose(
            kind,
            skills.entry(&step.action),
            step,
            world,
            &skills.params,
        ) {
            pre_notes = pre.notes.clone();
            for seg in &pre.segments {
                match run_segment(world, seg, &mut ctx, &mut pre_notes) {
                    Ok(()) => {}
                    Err(Stop::Cancelled) => {
                        outcome = Outcome::Cancelled { step: index };
                        break;
                    }
                    Err(Stop::Error(e)) => return Err(e),
                }
            }
            if matches!(outcome, Outcome::Cancelled { .. }) {
                break;
            }
        }
        // With the fingers full, a step that grasps a handle sets the item down first (and
        // picks it up again after the step).
        // Where no surface is within reach there, the base first moves to another station of
        // the location to set it down, and back onto the step's work pose after.
        let freed = super::household::hands_full(kind, skills.entry(&step.action), step, world);
        if let Some((item, work)) = &freed {
            let mut set_down = super::household::set_down(world, item, *work, &skills.params);
            let mut moved = false;
            if set_down.is_err() {
                if let Some(mv) = super::household::set_down_station(world, item, &skills.params) {
                    if !run_pre(world, &mv, &mut ctx, &mut pre_notes)? {
                        outcome = Outcome::Cancelled { step: index };
                        break;
                    }
                    moved = true;
                    set_down = super::household::set_down(world, item, *work, &skills.params);
                }
            }
            let set_down = match set_down {
                Ok(c) => c,
                Err(message) => {
                    outcome =
                        Outcome::SkillFailed { step: index, action: step.action.clone(), message };
                    break;
                }
            };
            if !run_pre(world, &set_down, &mut ctx, &mut pre_notes)? {
                outcome = Outcome::Cancelled { step: index };
                break;
            }
            let entry = skills.entry(&step.action);
            if let Some(pre) = moved
                .then(|| super::household::work_pose(kind, entry, step, world, &skills.params))
                .flatten()
            {
                if !run_pre(world, &pre, &mut ctx, &mut pre_notes)? {
                    outcome = Outcome::Cancelled { step: index };
                    break;
                }
            }
        }
        let compiled = match super::household::compile(
            kind,
            skills.entry(&step.action),
            step,
            world,
            &skills.params,
        ) {
            Ok(c) => c,
            Err(message) => {
                outcome =
                    Outcome::SkillFailed { step: index, action: step.action.clone(), message };
                break;
            }
        };
        let mut notes = pre_notes;
        notes.extend(compiled.notes.iter().cloned());
        ctx.progress_total =
            compiled.segments.iter().map(|s| s.duration()).sum::<f64>() + REST_TIME;
        ctx.progress_base = 0.0;
        if !ctx.quiet {
            let rtf = ctx.rtf(world);
            (ctx.sink)(SimEvent::Progress {
                index,
                step: ctx.step_text.clone(),
                progress: 0.0,
                sim_time: world.time,
                real_time_factor: rtf,
            });
        }
        let mut stopped = None;
        for seg in &compiled.segments {
            if let Err(stop) = run_segment(world, seg, &mut ctx, &mut notes) {
                stopped = Some(stop);
                break;
            }
            ctx.progress_base += seg.duration();
        }
        if let (None, Some((item, _))) = (&stopped, &freed) {
            // From the station it was set down at.
            if let Some(pre) = super::household::pick_back_pose(world, item, &skills.params) {
                notes.extend(pre.notes.iter().cloned());
                if let Err(stop) = run_segments(world, &pre.segments, &mut ctx, &mut notes) {
                    stopped = Some(stop);
                }
            }
        }
        if let (None, Some((item, _))) = (&stopped, &freed) {
            match super::household::pick_back(world, item, &skills.params) {
                Ok(c) => {
                    notes.extend(c.notes.iter().cloned());
                    if let Err(stop) = run_segments(world, &c.segments, &mut ctx, &mut notes) {
                        stopped = Some(stop);
                    }
                }
                Err(message) => {
                    outcome =
                        Outcome::SkillFailed { step: index, action: step.action.clone(), message };
                    break;
                }
            }
        }
        if stopped.is_none() {
            if let Err(stop) = ctx.hold(world, REST_TIME) {
                stopped = Some(stop);
            }
        }
        match stopped {
            Some(Stop::Cancelled) => {
                outcome = Outcome::Cancelled { step: index };
                break;
            }
            Some(Stop::Error(e)) => return Err(e),
            None => {}
        }
        for p in opts.perturbations.iter().filter(|p| p.after_step == index) {
            world.teleport_cube(&p.cube, p.position)?;
            notes.push(format!("perturbation: moved {} to {:?}", p.cube, p.position));
            // Let it come to rest.
            for _ in 0..100 {
                world.step();
            }
        }
        let report = StepReport {
            index,
            step: step.to_string(),
            skill: Some(kind),
            sim_start,
            sim_duration: world.time - sim_start,
            wall_seconds: step_wall.elapsed().as_secs_f64(),
            checks: check,
            notes,
        };
        plan_ev.event = "end".into();
        plan_ev.sim_time = world.time;
        plan_ev.notes = report.notes.clone();
        log_event(&ctx.log, &plan_ev)?;
        (ctx.sink)(SimEvent::StepDone(report.clone()));
        reports.push(report);
    }

    let final_facts = perceive(world);
    let wall_time = ctx.wall_start.elapsed().as_secs_f64();
    let sim_time = world.time - ctx.sim_start;
    let report = SimReport {
        outcome,
        steps: reports,
        last_check,
        final_facts,
        sim_time,
        wall_time,
        real_time_factor: if wall_time > 0.0 { sim_time / wall_time } else { 0.0 },
        physics_steps: world.steps - start_steps,
    };
    if let Some(log) = ctx.log {
        log.end_attempt(world, &report)?;
    }
    (ctx.sink)(SimEvent::Finished(report.clone()));
    Ok(report)
}

/// Runs `plan` synchronously without a log and without events (for tests and benchmarks).
pub fn run_plan(
    world: &mut SimWorld,
    plan: &[PlanStep],
    skills: &SkillTable,
    opts: &RunOptions,
) -> Result<SimReport, SimError> {
    let opts = RunOptions { quiet: true, ..opts.clone() };
    execute(world, plan, skills, &opts, &CancelToken::new(), None, &mut |_| {})
}
