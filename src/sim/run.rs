//! A whole task run on the simulated robot: validate the plan, execute it with kernel
//! monitoring, re-plan from the perceived state a bounded number of times, log everything to
//! the run's one [`RunRecorder`], and report (the report `cogent sim --json` prints).
//!
//! Re-planning: after a mismatch before step `k`, the model's state after the executed steps
//! (the validator's trace) keeps what perception cannot tell and takes what it perceived for
//! the rest; the planner (which validates what it finds) plans from there, and execution goes
//! on in the same world with the new plan's kernels.

use super::executor::{execute, CancelToken, Outcome, Perturbation, RunOptions, SimEvent};
use super::mcap_log::{PlanEvent, RunEnd, RunRecorder};
use super::monitor::{goal_atoms, kernels, monotone_predicates};
use super::perception::{knowable, KernelCheck};
use super::skills::SkillTable;
use super::world::SimWorld;
use super::SimError;
use crate::pddl::{Domain, Problem};
use crate::validate::{Plan, PlanStep};
use serde::Serialize;
use std::time::Instant;

/// How a task is run.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// Re-plans allowed after mismatches (0: stop at the first one).
    pub max_replans: usize,
    /// Time limit of each re-planning search (s).
    pub replan_time_limit: f64,
    /// Pace the simulation to wall-clock time.
    pub realtime: bool,
    /// The run's log, shared by every attempt (re-plans included). Whoever opened it
    /// finishes it with [`RunEnd::from`] the report.
    pub recorder: Option<RunRecorder>,
    /// Changes to the world from outside (applied during the first plan).
    pub perturbations: Vec<Perturbation>,
    /// The sink ignores the per-tick stream ([`RunOptions::quiet`]).
    pub quiet: bool,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            max_replans: 2,
            replan_time_limit: 30.0,
            realtime: false,
            recorder: None,
            perturbations: Vec::new(),
            quiet: false,
        }
    }
}

/// How the task ended (`outcome` in the report).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunOutcome {
    /// Every step ran and the goal's kernel held at the end.
    Completed,
    /// A kernel failed and re-planning did not recover.
    Mismatch,
    /// The plan did not pass the validator; nothing was executed.
    InvalidPlan,
    /// The domain has no scene binding; nothing was executed.
    NoScene,
    /// An action has no skill in the skill table.
    NoSkill,
    /// A skill could not be carried out.
    SkillFailed,
    /// Cancelled from outside.
    Cancelled,
}

impl RunOutcome {
    /// The kebab-case name used in the JSON report.
    pub fn as_str(self) -> &'static str {
        match self {
            RunOutcome::Completed => "completed",
            RunOutcome::Mismatch => "mismatch",
            RunOutcome::InvalidPlan => "invalid-plan",
            RunOutcome::NoScene => "no-scene",
            RunOutcome::NoSkill => "no-skill",
            RunOutcome::SkillFailed => "skill-failed",
            RunOutcome::Cancelled => "cancelled",
        }
    }
}

/// One executed step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepRecord {
    /// Which plan it belongs to: 0 the given plan, `k` the `k`-th re-plan.
    pub plan: usize,
    /// Index in that plan (0-based).
    pub index: usize,
    /// `(action args...)`.
    pub action: String,
    /// Sim time at the start of the step (s).
    pub sim_time: f64,
    /// Sim time the step took (s).
    pub sim_s: f64,
    pub wall_s: f64,
    /// The kernel checked before the step.
    pub checks: KernelCheck,
    pub notes: Vec<String>,
}

/// One re-plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplanRecord {
    /// The plan that failed (0 the given plan) and the step its kernel failed before
    /// (0-based; equal to its length for the goal).
    pub failed_plan: usize,
    pub before_step: usize,
    /// The failed kernel facts.
    pub mismatch: Vec<String>,
    /// The new, validated plan (empty when the planner found none).
    pub plan: Plan,
    /// The planner's status.
    pub status: String,
}

/// The report of a task run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TaskReport {
    pub outcome: RunOutcome,
    /// Every goal atom perceived, or (perception cannot tell it) made true by the executed
    /// steps; `None` when no step ran.
    pub goal_held: Option<bool>,
    pub goal: Vec<String>,
    /// The final perceived facts.
    pub perceived: Vec<String>,
    /// The final joint value of every fixture (rad or m), as perceived.
    pub fixtures: std::collections::BTreeMap<String, f64>,
    /// The final centre (x, y, z, m) of every kitchen item, as perceived.
    pub items: std::collections::BTreeMap<String, [f64; 3]>,
    pub steps: Vec<StepRecord>,
    pub replans: Vec<ReplanRecord>,
    /// The given plan.
    pub plan: Plan,
    /// What failed, in words (absent on completion).
    pub failure: Option<String>,
    /// The last kernel checked (the goal's on completion).
    pub last_check: KernelCheck,
    pub sim_s: f64,
    pub wall_s: f64,
    pub real_time_factor: f64,
    pub physics_steps: u64,
}

impl TaskReport {
    /// A report for a run that executed nothing.
    pub fn not_run(
        outcome: RunOutcome,
        problem: &Problem,
        plan: &[PlanStep],
        failure: String,
    ) -> TaskReport {
        TaskReport {
            outcome,
            goal_held: None,
            goal: goal_atoms(problem),
            perceived: Vec::new(),
            fixtures: Default::default(),
            items: Default::default(),
            steps: Vec::new(),
            replans: Vec::new(),
            plan: Plan::new(plan.to_vec()),
            failure: Some(failure),
            last_check: KernelCheck::default(),
            sim_s: 0.0,
            wall_s: 0.0,
            real_time_factor: 0.0,
            physics_steps: 0,
        }
    }
}

fn failure_text(outcome: &Outcome, plan: &[PlanStep]) -> Option<String> {
    let at = |i: usize| {
        plan.get(i)
            .map(|s| format!("before step {} {s}", i + 1))
            .unwrap_or_else(|| "after the last step (the goal)".into())
    };
    match outcome {
        Outcome::Completed => None,
        Outcome::Mismatch { step, missing } => {
            Some(format!("kernel failed {}: {} not perceived", at(*step), missing.join(" ")))
        }
        Outcome::NoSkill { step, action } => {
            Some(format!("step {} ({action}) has no skill in the skill table", step + 1))
        }
        Outcome::SkillFailed { step, action, message } => {
            Some(format!("step {} ({action}) failed: {message}", step + 1))
        }
        Outcome::Cancelled { step } => Some(format!("cancelled during step {}", step + 1)),
    }
}

/// Runs `plan` for `problem` on `world`, re-planning on mismatches (see the module docs).
#[allow(clippy::too_many_arguments)]
pub fn run_task(
    world: &mut SimWorld,
    domain: &Domain,
    problem: &Problem,
    plan: &[PlanStep],
    skills: &SkillTable,
    cfg: &RunConfig,
    cancel: &CancelToken,
    sink: &mut dyn FnMut(SimEvent),
) -> Result<TaskReport, SimError> {
    let wall = Instant::now();
    let v = crate::validate::validate(domain, problem, plan);
    if let Some(f) = v.failure {
        let why = format!(
            "the plan is not valid, so it is not executed: {}{}",
            f.step.map(|s| format!("step {s}: ")).unwrap_or_default(),
            f.reason
        );
        return Ok(TaskReport::not_run(RunOutcome::InvalidPlan, problem, plan, why));
    }
    let log = cfg.recorder.as_ref();
    let goal = goal_atoms(problem);
    let sim_start = world.time;
    let steps_start = world.steps;
    let restored = restorations(domain, problem, plan);
    let mut current = problem.clone();
    let mut steps_now: Vec<PlanStep> = plan.to_vec();
    let mut attempt = 0;
    let mut records = Vec::new();
    let mut replans = Vec::new();
    let (outcome, failure, last_check) = loop {
        let opts = RunOptions {
            kernels: kernels(domain, &current, &steps_now)?,
            monotone: monotone_predicates(domain),
            realtime: cfg.realtime,
            perturbations: if attempt == 0 { cfg.perturbations.clone() } else { Vec::new() },
            quiet: cfg.quiet,
        };
        let report = execute(world, &steps_now, skills, &opts, cancel, log, sink)?;
        for s in &report.steps {
            records.push(StepRecord {
                plan: attempt,
                index: s.index,
                action: s.step.clone(),
                sim_time: s.sim_start,
                sim_s: s.sim_duration,
                wall_s: s.wall_seconds,
                checks: s.checks.clone(),
                notes: s.notes.clone(),
            });
        }
        let failure = failure_text(&report.outcome, &steps_now);
        let (step, missing) = match &report.outcome {
            Outcome::Completed => break (RunOutcome::Completed, None, report.last_check),
            Outcome::NoSkill { .. } => break (RunOutcome::NoSkill, failure, report.last_check),
            Outcome::SkillFailed { .. } => {
                break (RunOutcome::SkillFailed, failure, report.last_check)
            }
            Outcome::Cancelled { .. } => break (RunOutcome::Cancelled, failure, report.last_check),
            Outcome::Mismatch { step, missing } => (*step, missing.clone()),
        };
        if replans.len() >= cfg.max_replans {
            break (RunOutcome::Mismatch, failure, report.last_check);
        }
        // The model after the executed steps; what perception can tell is replaced by what
        // it perceived.
        let done = &steps_now[..step.min(steps_now.len())];
        let model = match crate::validate::trace(domain, &current, done) {
            Ok(states) => states.last().cloned().unwrap_or_else(|| initial_atoms(domain, &current)),
            Err(e) => {
                break (RunOutcome::Mismatch, Some(format!("{failure:?}; {e}")), report.last_check)
            }
        };
        let mut init: Vec<String> = model.into_iter().filter(|a| !knowable(world, a)).collect();
        init.extend(report.final_facts.iter().cloned());
        let next = crate::pddl::with_initial_state(&current, &init);
        let replan = |p: &Problem| {
            crate::planner::plan(
                domain,
                p,
                &crate::planner::PlanOptions::default().with_time_limit(cfg.replan_time_limit),
                &crate::search::CancelToken::new(),
                &mut |_| {},
            )
            .map_err(|e| SimError::Data { what: "re-planning".into(), message: e.to_string() })
        };
        // The new plan keeps what the approved plan puts back (a reviewed plan's closed door);
        // only if that cannot be planned does it aim at the goal alone.
        let kept = with_goal_atoms(&next, &restored);
        let (next, found) = match replan(&kept)? {
            f if f.status == crate::planner::Status::Solved || restored.is_empty() => (kept, f),
            _ => {
                let f = replan(&next)?;
                (next, f)
            }
        };
        let solved = found.status == crate::planner::Status::Solved;
        let record = ReplanRecord {
            failed_plan: attempt,
            before_step: step,
            mismatch: missing.clone(),
            plan: if solved { found.plan.clone() } else { Plan::default() },
            status: found.status.as_str().to_string(),
        };
        if let Some(l) = log {
            l.plan_event(&PlanEvent {
                event: "replan".into(),
                step,
                sim_time: world.time,
                facts: report.final_facts.clone(),
                missing: missing.clone(),
                notes: record.plan.lines(),
                ..PlanEvent::default()
            })?;
        }
        sink(SimEvent::Replanned {
            before_step: step,
            missing: missing.clone(),
            plan: record.plan.clone(),
        });
        replans.push(record);
        if !solved {
            let why = format!(
                "{}; re-planning from the perceived state: {}",
                failure.unwrap_or_default(),
                found.status.as_str()
            );
            break (RunOutcome::Mismatch, Some(why), report.last_check);
        }
        steps_now = found.plan.into_steps();
        current = next;
        attempt += 1;
    };

    let perceived = super::perception::perceive(world);
    let goal_held = if records.is_empty() {
        None
    } else {
        // The symbolic state after this attempt's executed steps, for goal atoms perception
        // cannot tell.
        let done: Vec<PlanStep> = records
            .iter()
            .filter(|r| r.plan == attempt)
            .filter_map(|r| steps_now.get(r.index).cloned())
            .collect();
        let model = crate::validate::trace(domain, &current, &done)
            .ok()
            .and_then(|s| s.last().cloned())
            .unwrap_or_else(|| initial_atoms(domain, &current));
        Some(goal.iter().all(|g| {
            let g = super::perception::normalise(g);
            if knowable(world, &g) {
                perceived.contains(&g)
            } else {
                model.contains(&g)
            }
        }))
    };
    let sim_s = world.time - sim_start;
    let wall_s = wall.elapsed().as_secs_f64();
    let report = TaskReport {
        outcome,
        goal_held,
        goal,
        perceived: perceived.clone(),
        fixtures: world
            .kitchen
            .as_ref()
            .map(|k| {
                k.fixtures
                    .keys()
                    .filter_map(|n| world.fixture_value(n).map(|v| (n.clone(), v)))
                    .collect()
            })
            .unwrap_or_default(),
        items: world
            .scene
            .kitchen
            .as_ref()
            .map(|k| {
                k.items
                    .iter()
                    .filter_map(|i| {
                        let c = world.cube_pose(&i.name)?.translation.vector;
                        Some((i.name.clone(), [c.x, c.y, c.z]))
                    })
                    .collect()
            })
            .unwrap_or_default(),
        steps: records,
        replans,
        plan: Plan::new(plan.to_vec()),
        failure,
        last_check,
        sim_s,
        wall_s,
        real_time_factor: if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
        physics_steps: world.steps - steps_start,
    };
    sink(SimEvent::TaskDone(Box::new(report.clone())));
    Ok(report)
}

impl From<&TaskReport> for RunEnd {
    /// `completed` only when the task completed with its goal held; otherwise `failed`.
    fn from(report: &TaskReport) -> RunEnd {
        RunEnd {
            completed: report.outcome == RunOutcome::Completed && report.goal_held == Some(true),
            facts: report.perceived.clone(),
            missing: report.last_check.missing(),
            notes: report.failure.iter().cloned().collect(),
        }
    }
}

/// What `plan` puts back: the facts true at its start and at its end and false somewhere in
/// between (the fridge door it opens and closes again). A reviewed plan's commonsense fixes are
/// of this kind, and a re-plan that aimed at the goal alone would drop them.
pub fn restorations(domain: &Domain, problem: &Problem, plan: &[PlanStep]) -> Vec<String> {
    let Ok(states) = crate::validate::trace(domain, problem, plan) else { return Vec::new() };
    let Some(end) = states.last() else { return Vec::new() };
    let start: std::collections::BTreeSet<String> =
        initial_atoms(domain, problem).into_iter().collect();
    // The traced states are sorted.
    end.iter()
        .filter(|a| start.contains(*a) && states.iter().any(|s| s.binary_search(a).is_err()))
        .cloned()
        .collect()
}

/// `problem` with `atoms` added to its goal.
fn with_goal_atoms(problem: &Problem, atoms: &[String]) -> Problem {
    let mut p = problem.clone();
    let extra: Vec<crate::pddl::Condition> = atoms
        .iter()
        .filter_map(|a| crate::pddl::parse_literal(a).ok())
        .filter(|l| l.positive)
        .map(|l| crate::pddl::Condition::Atom(l.atom))
        .collect();
    if !extra.is_empty() {
        let goal = std::mem::replace(&mut p.goal, crate::pddl::Condition::And(Vec::new()));
        p.goal = crate::pddl::Condition::And(std::iter::once(goal).chain(extra).collect());
    }
    p
}

fn initial_atoms(domain: &Domain, problem: &Problem) -> Vec<String> {
    crate::validate::initial_state(domain, problem).unwrap_or_default()
}

/// The background thread's result: the world and the report.
pub type TaskJoinHandle = std::thread::JoinHandle<(SimWorld, Result<TaskReport, SimError>)>;

/// Runs [`run_task`] on a background thread; events stream through the receiver (a closed
/// receiver does not stop the run). Cancel with `cancel`.
pub fn spawn_task(
    mut world: SimWorld,
    domain: Domain,
    problem: Problem,
    plan: Plan,
    skills: SkillTable,
    cfg: RunConfig,
    cancel: CancelToken,
) -> (TaskJoinHandle, std::sync::mpsc::Receiver<SimEvent>) {
    let (tx, rx) = std::sync::mpsc::channel();
    let handle = std::thread::spawn(move || {
        let mut sink = |ev: SimEvent| {
            let _ = tx.send(ev);
        };
        let result =
            run_task(&mut world, &domain, &problem, &plan, &skills, &cfg, &cancel, &mut sink);
        (world, result)
    });
    (handle, rx)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn restored(plan: &str) -> Vec<String> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/beer");
        let (d, p) = crate::pddl::load_files(&dir.join("domain.pddl"), &dir.join("problem.pddl"))
            .unwrap_or_else(|e| panic!("the bundled beer task: {e}"));
        let text = std::fs::read_to_string(dir.join(plan)).unwrap_or_else(|e| panic!("{e}"));
        let plan = Plan::parse(&text).unwrap_or_else(|e| panic!("{plan}: {e}"));
        restorations(&d, &p, plan.steps())
    }

    /// The reviewed beer plan closes the fridge it opened, and the robot ends where it began;
    /// the unreviewed plan leaves the door open, so the door is not among what it puts back.
    #[test]
    fn the_reviewed_plan_puts_the_fridge_door_back_and_the_unreviewed_one_does_not() {
        let reviewed = restored("llm-close-fridge.plan");
        assert!(reviewed.contains(&"(fridge-closed)".to_string()), "{reviewed:?}");
        assert!(reviewed.contains(&"(at robot table)".to_string()), "{reviewed:?}");
        let unreviewed = restored("enhsp.plan");
        assert!(!unreviewed.contains(&"(fridge-closed)".to_string()), "{unreviewed:?}");
        // A fact the plan never disturbs is not "put back".
        assert!(!reviewed.iter().any(|a| a.contains("bottle-opener")), "{reviewed:?}");
    }
}
