//! `cogent run-scene DOMAIN --scene SCENE --goal "TEXT" [--randomize SEED] [--llm ...]
//! [--approve all|none|ask] [--mcap F] [--ros2 OUT.py] [--json]`: the seed's loop from a picture
//! to the robot. Render the scene's camera, perceive the facts from the image (the offline pixel
//! reader, or a vision-language model with `--llm`), have them approved, parse the goal, plan
//! with the hybrid loop (cache, planner, review or repair, approval), execute on the simulated
//! Panda with kernel monitoring, and export the run as a ROS 2 node.
//!
//! The perceived problem is the problem file's objects and the facts no camera gives (e.g.
//! `quarter-turn`), with every perceivable fact replaced by what was seen (a black dot not seen
//! is not evidence of no dot: `dot-on` facts are only added) and the goal replaced by the
//! parsed one. Its signature is the signature of those facts, so the same scene seen twice is
//! a cache hit. After a kernel mismatch the next perception comes from a freshly rendered
//! image (never from the physics state); the facts perception cannot tell are carried by the
//! validator's trace of the executed steps. The final state is perceived from a last image.
//!
//! Exit codes: 0 the perceived final state holds the goal; 1 nothing was executed (the
//! operator declined the perception or the plan); 2 input error; 10 unsolvable; 12 limit
//! reached; 13 the domain has no scene binding; 14 the execution failed or the final image
//! does not show the goal; 15 the provider failed.

use crate::cli::exit;
use crate::cli::perceive::write_atomically;
use crate::cli::solve::{make_provider, ApproveMode};
use crate::hybrid::approve::{ApproveAll, ApproveNone, AskLines};
use crate::hybrid::{self, Approver, Branch, Event, Input, Options};
use crate::llm::Provider;
use crate::pddl::{Domain, Problem};
use crate::sim::camera::{png_bytes, CameraView, RgbdFrame};
use crate::sim::mcap_log::{LogOptions, PlanEvent, RunEnd, RunRecorder};
use crate::sim::{
    run_task, Binding, CancelToken, RunConfig, RunOutcome, Scene, SimWorld, SkillTable,
};
use crate::validate::PlanStep;
use crate::vision::problem::{check_atoms, perceived_problem};
use crate::vision::SceneModel;
use anyhow::Context as _;
use clap::Args;
use serde_json::{json, Value};
use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// From a camera image to the robot: render, perceive, approve, parse the goal, plan, review or
/// repair, execute with monitoring, export ROS 2.
#[derive(Args, Debug)]
#[command(after_help = "--approve: all accepts the perceived facts, the loop's proposals \
(cached) and the plan; none uses the facts as seen and executes the validated plan but \
approves nothing, so nothing is cached; ask asks on the terminal for each fact, each proposal \
and before executing (stdin must be a terminal).\n\
Exit codes: 0 the perceived final state holds the goal; 1 nothing executed (declined); 2 input \
error; 10 unsolvable; 12 limit reached; 13 no scene binding for the domain; 14 execution failed \
or the goal not seen at the end; 15 the provider failed.")]
pub struct RunSceneArgs {
    /// The PDDL domain file (it must have a scene binding: its skills run the plan).
    pub domain: PathBuf,
    /// The scene: a bundled scene's name (e.g. `cube-tabletop`) or a scene file (TOML).
    #[arg(long)]
    pub scene: String,
    /// The goal in words (parsed by the provider into goal atoms over the perceived objects).
    #[arg(long)]
    pub goal: String,
    /// Perturb the scene's objects deterministically from this seed first.
    #[arg(long)]
    pub randomize: Option<u64>,
    /// Who reads the image and the goal and reviews the plan: offline (default), anthropic or
    /// openai.
    #[arg(long)]
    pub llm: Option<String>,
    /// Who approves the perceived facts, the loop's proposals and the plan.
    #[arg(long, value_enum, default_value_t = ApproveMode::All)]
    pub approve: ApproveMode,
    /// Write the run's ROS 2 MCAP log (with the camera topics) to this file.
    #[arg(long)]
    pub mcap: Option<PathBuf>,
    /// Write a ROS 2 rclpy node that runs the executed plan on a robot.
    #[arg(long)]
    pub ros2: Option<PathBuf>,
    /// Print one JSON object: every stage with its outcome and timings.
    #[arg(long)]
    pub json: bool,
    /// The problem file giving the objects and the facts no camera sees (default:
    /// `problem.pddl` beside DOMAIN); its perceivable facts and its goal are replaced.
    #[arg(long)]
    pub problem: Option<PathBuf>,
    /// Which camera of the scene perceives.
    #[arg(long, default_value = "overview")]
    pub camera: String,
    /// Also write the first camera image here (PNG).
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// The cache: a file path or a postgres:// URL (default as for `solve`).
    #[arg(long, env = "COGENT_CACHE", value_name = "LOCATION")]
    pub cache: Option<PathBuf>,
    /// Run without any cache.
    #[arg(long)]
    pub no_cache: bool,
    /// Re-plans (each from a fresh image) allowed after kernel mismatches.
    #[arg(long, default_value_t = 2)]
    pub max_replans: usize,
    /// Camera frames per second of sim time in the `--mcap` log (0: none).
    #[arg(long, default_value_t = crate::sim::mcap_log::CAMERA_HZ)]
    pub camera_rate: f64,
    /// Time limit of each planning search, in seconds.
    #[arg(long, default_value_t = 30.0, value_parser = super::output::seconds)]
    pub time_limit: f64,
}

/// The stages' reports so far (printed as they come unless `--json`).
struct Stages {
    list: Vec<Value>,
    json: bool,
}

impl Stages {
    fn push(&mut self, stage: &str, outcome: &str, ms: f64, detail: Value, line: String) {
        let mut v =
            json!({ "stage": stage, "outcome": outcome, "ms": (ms * 1000.0).round() / 1000.0 });
        if let (Some(obj), Value::Object(extra)) = (v.as_object_mut(), detail) {
            obj.extend(extra);
        }
        self.list.push(v);
        if !self.json {
            println!("[{stage}] {outcome} ({ms:.1} ms)");
            for l in line.lines() {
                println!("  {l}");
            }
        }
    }
}

/// What one look at the scene gave.
struct Look {
    facts: Vec<String>,
    /// What the pixel reader saw, with what it cannot tell (offline reading only).
    seen: Option<crate::vision::Perceived>,
    /// A digest of the rendered colour image (a fresh render of a changed scene differs).
    digest: String,
    frame: RgbdFrame,
    view: CameraView,
    render_ms: f64,
    perceive_ms: f64,
    llm_calls: usize,
}

/// The scene by bundled name or file.
fn resolve_scene(arg: &str) -> anyhow::Result<Scene> {
    let path = Path::new(arg);
    if path.is_file() {
        return Scene::from_file(path).with_context(|| format!("--scene {arg}"));
    }
    let bindings = Binding::bundled()?;
    let stem = |f: &str| f.trim_end_matches(".toml").to_string();
    if let Some(b) = bindings.iter().find(|b| stem(&b.scene) == arg || b.scene == arg) {
        return Ok(b.scene()?);
    }
    let mut names: Vec<String> = bindings.iter().map(|b| stem(&b.scene)).collect();
    names.sort();
    names.dedup();
    anyhow::bail!(
        "--scene {arg}: no such file and no bundled scene of that name (bundled: {})",
        names.join(", ")
    )
}

/// Renders `camera` of `world` and reads the facts from the image alone.
#[allow(clippy::too_many_arguments)]
fn look(
    world: &SimWorld,
    camera: &str,
    model: &SceneModel,
    vlm: Option<&dyn Provider>,
    domain: &Domain,
    problem: &Problem,
    attempts: u32,
) -> anyhow::Result<Result<Look, String>> {
    let spec = world.scene.camera(camera).with_context(|| {
        format!(
            "--camera {camera}: scene {} has {}",
            world.scene.name,
            world.scene.cameras().iter().map(|c| c.name.clone()).collect::<Vec<_>>().join(", ")
        )
    })?;
    let t0 = Instant::now();
    let (frame, view) = crate::sim::render::render(world, &spec)?;
    let render_ms = t0.elapsed().as_secs_f64() * 1e3;
    // The base's drive reports its pose (odometry), as the arm reports the camera's.
    let odometry = crate::sim::shoot::odometry(world);
    let digest = {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        frame.rgb.as_raw().hash(&mut h);
        format!("{:016x}", h.finish())
    };
    let t1 = Instant::now();
    let (facts, seen, llm_calls) = match vlm {
        None => {
            // From the pixels alone: the physics-state readers trip while the reader runs.
            let _poison = crate::sim::state_guard::poison();
            let seen = crate::vision::perceive_with_odometry(&frame, &view, model, odometry)?;
            (seen.facts.clone(), Some(seen), 0)
        }
        Some(p) => {
            let predicates =
                crate::vision::look::scene_predicates(&world.scene, world.binding.as_ref());
            match crate::vision::vlm::perceive_with_model(
                p,
                &frame.rgb,
                domain,
                problem,
                &predicates,
                attempts,
            ) {
                Ok((facts, log)) => (facts, None, log.len()),
                Err(e) => return Ok(Err(e.to_string())),
            }
        }
    };
    let perceive_ms = t1.elapsed().as_secs_f64() * 1e3;
    Ok(Ok(Look { facts, seen, digest, frame, view, render_ms, perceive_ms, llm_calls }))
}

/// The predicates whose facts an image replaces (every perceivable one but the dot's; in a
/// kitchen, the binding's rules an image shows).
fn replaced_predicates(scene: &Scene, binding: Option<&Binding>) -> Vec<String> {
    if scene.kitchen.is_some() {
        return crate::vision::look::scene_predicates(scene, binding);
    }
    let p = &scene.perception;
    p.predicates().into_iter().filter(|s| *s != p.dot_on).map(|s| s.to_string()).collect()
}

fn predicate_of(atom: &str) -> String {
    atom.trim().trim_start_matches('(').split([' ', ')']).next().unwrap_or("").to_lowercase()
}

/// Asks on the terminal for each perceived fact; returns the accepted ones.
fn ask_facts(facts: &[String]) -> Vec<String> {
    let stdin = std::io::stdin();
    let mut lines = stdin.lock();
    let mut err = std::io::stderr();
    let mut out = Vec::new();
    let mut all = false;
    for f in facts {
        if all {
            out.push(f.clone());
            continue;
        }
        let _ = write!(err, "perceived {f}: accept? [y/N/a(ll)] ");
        let _ = err.flush();
        let mut line = String::new();
        if lines.read_line(&mut line).unwrap_or(0) == 0 {
            break;
        }
        match line.trim().to_lowercase().as_str() {
            "y" | "yes" => out.push(f.clone()),
            "a" | "all" => {
                all = true;
                out.push(f.clone());
            }
            _ => {}
        }
    }
    out
}

fn ask_yes(question: &str) -> bool {
    let mut err = std::io::stderr();
    let _ = write!(err, "{question} [y/N] ");
    let _ = err.flush();
    let mut line = String::new();
    std::io::stdin().lock().read_line(&mut line).unwrap_or(0) > 0
        && matches!(line.trim().to_lowercase().as_str(), "y" | "yes")
}

/// The run's state between stages.
struct Scened {
    domain: Domain,
    template: Problem,
    scene: Scene,
    model: SceneModel,
    replaced: Vec<String>,
}

impl Scened {
    /// The problem for `facts`: the template's objects and unseen facts, plus `carried` (facts
    /// perception cannot tell, from the trace of executed steps), the perceived facts and
    /// `goal`. Facts of perceivable predicates the image cannot tell (`seen`'s unknowns: an
    /// item inside a closed fridge) are kept from the template or the trace: assumed, not seen.
    fn problem(
        &self,
        facts: &[String],
        seen: Option<&crate::vision::Perceived>,
        carried: Option<&[String]>,
        goal: Option<&crate::pddl::Condition>,
    ) -> Result<Problem, String> {
        let replaced: Vec<&str> = self.replaced.iter().map(|s| s.as_str()).collect();
        let base = match carried {
            None => self.template.clone(),
            Some(atoms) => crate::pddl::with_initial_state(&self.template, atoms),
        };
        let mut all = facts.to_vec();
        if let Some(seen) = seen {
            all.extend(crate::vision::problem::assumed_facts(&base, &self.replaced, |a| {
                seen.knows(a)
            }));
        }
        let mut p = perceived_problem(&self.domain, &base, &all, &replaced)?;
        if let Some(g) = goal {
            p.goal = g.clone();
        }
        Ok(p)
    }
}

/// What a run has once its inputs are read and checked.
struct Prepared {
    problem_path: PathBuf,
    sc: Scened,
    skills: SkillTable,
    world: SimWorld,
    /// The scene file, when `--scene` names one (an input never to overwrite).
    scene_file: Option<PathBuf>,
}

/// Reads the domain, the problem, the scene and its binding, checks the flags, and builds the
/// world (perturbed by `--randomize`); an input error is its exit code.
fn prepare(args: &RunSceneArgs) -> anyhow::Result<Result<Prepared, i32>> {
    let problem_path = match &args.problem {
        Some(p) => p.clone(),
        None => args.domain.parent().unwrap_or(Path::new(".")).join("problem.pddl"),
    };
    let (domain, template) = match crate::pddl::load_files(&args.domain, &problem_path) {
        Ok(dp) => dp,
        Err(e) => {
            eprintln!("error: {e}");
            if args.problem.is_none() {
                eprintln!("(the objects come from the problem beside the domain; give --problem)");
            }
            return Ok(Err(exit::INPUT_ERROR));
        }
    };
    let scene = match resolve_scene(&args.scene) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e:#}");
            return Ok(Err(exit::INPUT_ERROR));
        }
    };
    let scene_file = Path::new(&args.scene).is_file().then(|| PathBuf::from(&args.scene));
    let binding_found = Binding::for_domain(domain.name.as_str())?;
    // A bundled scene by name is the domain's own bound scene (with its item starts).
    let scene = match &binding_found {
        Some(b) if scene_file.is_none() && b.scene.trim_end_matches(".toml") == args.scene => {
            b.scene()?
        }
        _ => scene,
    };
    let Some(binding) = binding_found else {
        eprintln!(
            "error: domain {} has no scene binding (bound domains: {}); nothing was executed",
            domain.name,
            Binding::domains()?.join(", ")
        );
        return Ok(Err(exit::NO_SCENE));
    };
    let bound = binding.scene()?;
    if bound.name != scene.name {
        eprintln!(
            "error: --scene {}: domain {} runs in scene {} (its binding's skills are for that \
             scene), not in {}",
            args.scene, domain.name, bound.name, scene.name
        );
        return Ok(Err(exit::INPUT_ERROR));
    }
    if let Err(e) = crate::vision::look::readable_predicates(&domain, &scene, Some(&binding)) {
        eprintln!("error: --scene {}: {e}", args.scene);
        return Ok(Err(exit::INPUT_ERROR));
    }
    let skills = binding.skills()?;
    let model = match scene.kitchen {
        Some(_) => SceneModel::for_binding(&scene, &binding)?,
        None => SceneModel::from_scene(&scene)?,
    };
    let mut inputs: Vec<&Path> = vec![&args.domain, &problem_path];
    inputs.extend(scene_file.as_deref());
    for out in [&args.mcap, &args.ros2, &args.image].into_iter().flatten() {
        if crate::cli::sim_log::is_an_input(out, &inputs) {
            eprintln!("error: {} is one of the inputs; it would be overwritten", out.display());
            return Ok(Err(exit::INPUT_ERROR));
        }
    }
    if args.approve == ApproveMode::Ask && !std::io::stdin().is_terminal() {
        eprintln!(
            "error: --approve ask asks on the terminal, and stdin is not one (use --approve all \
             or --approve none in scripts)"
        );
        return Ok(Err(exit::INPUT_ERROR));
    }
    let mut world = if scene.kitchen.is_some() {
        // A kitchen is perturbed as `sim --randomize` does (the task stays the same).
        let s = match args.randomize {
            Some(seed) => crate::sim::randomize::perturb_scene(&scene, seed),
            None => scene.clone(),
        };
        let mut w = SimWorld::new(s)?;
        w.binding = Some(binding.clone());
        w
    } else {
        SimWorld::new(scene.clone())?
    };
    if let (Some(seed), None) = (args.randomize, &scene.kitchen) {
        if let Err(e) = crate::sim::randomize::randomize(&mut world, seed) {
            eprintln!("error: --randomize {seed}: {e}");
            return Ok(Err(exit::INPUT_ERROR));
        }
    }
    let sc = Scened {
        replaced: replaced_predicates(&scene, Some(&binding)),
        domain,
        template,
        scene,
        model,
    };
    Ok(Ok(Prepared { problem_path, sc, skills, world, scene_file }))
}

/// How the run looks at the scene: the camera, and the model that reads the image (none: the
/// offline pixel reader).
struct Eye<'a> {
    camera: &'a str,
    vlm: Option<&'a dyn Provider>,
    attempts: u32,
}

impl Eye<'_> {
    fn look(&self, world: &SimWorld, sc: &Scened) -> anyhow::Result<Result<Look, String>> {
        look(world, self.camera, &sc.model, self.vlm, &sc.domain, &sc.template, self.attempts)
    }
}

/// The first look: render and perceive, write `--image`, and check the facts fit the problem.
fn perceive_first(
    args: &RunSceneArgs,
    stages: &mut Stages,
    p: &Prepared,
    eye: &Eye<'_>,
    inputs: &[&Path],
) -> anyhow::Result<Result<Look, i32>> {
    let sc = &p.sc;
    let first = match eye.look(&p.world, sc)? {
        Ok(l) => l,
        Err(e) => {
            stages.push("perceive", "provider-failed", 0.0, json!({ "error": e }), e.clone());
            return Ok(Err(finish_report(stages, exit::PROVIDER_FAILED, json!({}))?));
        }
    };
    stages.push(
        "render",
        "ok",
        first.render_ms,
        json!({ "camera": first.view.name, "width": first.view.intrinsics.width,
                "height": first.view.intrinsics.height }),
        format!(
            "camera {} {}x{}",
            first.view.name, first.view.intrinsics.width, first.view.intrinsics.height
        ),
    );
    if let Some(out) = &args.image {
        write_atomically(out, &png_bytes(&first.frame.rgb)?, inputs)?;
    }
    let bad = check_atoms(&sc.domain, &sc.template, &first.facts);
    if !bad.is_empty() {
        let why: Vec<String> = bad.iter().map(|(a, e)| format!("{a}: {e}")).collect();
        eprintln!(
            "error: the perceived facts do not fit {}: {}",
            p.problem_path.display(),
            why.join("; ")
        );
        return Ok(Err(exit::INPUT_ERROR));
    }
    let assumed = assumed_of(sc, &sc.template, first.seen.as_ref());
    stages.push(
        "perceive",
        "ok",
        first.perceive_ms,
        json!({ "reader": if eye.vlm.is_some() { "vlm" } else { "pixels" }, "facts": first.facts,
                "llm_calls": first.llm_calls, "render": 1, "frame": first.digest,
                "assumed": assumed }),
        format!(
            "{}{}",
            first.facts.join("\n"),
            if assumed.is_empty() {
                String::new()
            } else {
                format!("\n(not seen, kept from the problem: {})", assumed.join(" "))
            }
        ),
    );
    Ok(Ok(first))
}

/// The operator's decision on the perceived facts: the accepted ones, or the exit code when
/// every one was rejected.
fn approve_perception(
    args: &RunSceneArgs,
    stages: &mut Stages,
    facts: &[String],
) -> anyhow::Result<Result<Vec<String>, i32>> {
    let t = Instant::now();
    let accepted = match args.approve {
        ApproveMode::Ask => ask_facts(facts),
        ApproveMode::All | ApproveMode::None => facts.to_vec(),
    };
    let rejected: Vec<&String> = facts.iter().filter(|f| !accepted.contains(f)).collect();
    let approval = if args.approve == ApproveMode::None { "used-unapproved" } else { "accepted" };
    if accepted.is_empty() && !facts.is_empty() {
        stages.push(
            "approve-perception",
            "declined",
            t.elapsed().as_secs_f64() * 1e3,
            json!({ "accepted": accepted, "rejected": rejected }),
            "every perceived fact was rejected; nothing is planned or executed".into(),
        );
        return Ok(Err(finish_report(stages, exit::INVALID, json!({}))?));
    }
    stages.push(
        "approve-perception",
        approval,
        t.elapsed().as_secs_f64() * 1e3,
        json!({ "accepted": accepted, "rejected": rejected, "by": format!("{:?}", args.approve).to_lowercase() }),
        format!("{} accepted, {} rejected", accepted.len(), rejected.len()),
    );
    Ok(Ok(accepted))
}

/// The plan as it ran: the last execution's report, the steps and task it ran (after the last
/// re-plan), the hybrid loop's summary and the re-plans made.
struct Executed {
    report: crate::sim::TaskReport,
    steps: Vec<PlanStep>,
    domain: Domain,
    problem: Problem,
    summary: Value,
    replans: usize,
}

impl Executed {
    /// The state the executed steps lead to, by the validator's trace.
    fn symbolic_state(&self) -> Vec<String> {
        let done: Vec<PlanStep> =
            self.steps.iter().take(self.report.steps.len()).cloned().collect();
        crate::validate::trace(&self.domain, &self.problem, &done)
            .ok()
            .and_then(|s| s.last().cloned())
            .unwrap_or_default()
    }
}

/// What executing needs beside the plan.
struct Execution<'a, 'c> {
    args: &'a RunSceneArgs,
    p: &'a mut Prepared,
    eye: &'a Eye<'a>,
    ctx: &'a mut hybrid::Context<'c>,
    options: &'a Options,
    label: &'a str,
    recorder: Option<RunRecorder>,
}

impl Execution<'_, '_> {
    /// Executes `planned` with monitoring; after a mismatch, looks again at a fresh image,
    /// re-plans from what it shows (what perception cannot tell carried by the trace of the
    /// executed steps) and goes on, at most `--max-replans` times.
    fn run(&mut self, stages: &mut Stages, planned: Planned) -> anyhow::Result<Executed> {
        let Planned { steps, domain, problem, summary } = planned;
        let goal = problem.goal.clone();
        let cancel = CancelToken::new();
        let mut renders = 1usize;
        let mut replans = 0;
        let (mut steps, mut domain, mut problem, mut summary) = (steps, domain, problem, summary);
        loop {
            let cfg = RunConfig {
                max_replans: 0,
                replan_time_limit: self.args.time_limit,
                recorder: self.recorder.clone(),
                ..RunConfig::default()
            };
            let t = Instant::now();
            let report = run_task(
                &mut self.p.world,
                &domain,
                &problem,
                &steps,
                &self.p.skills,
                &cfg,
                &cancel,
                &mut |_| {},
            )?;
            stages.push(
                "execute",
                report.outcome.as_str(),
                t.elapsed().as_secs_f64() * 1e3,
                json!({ "attempt": replans, "plan": report.plan, "steps_run": report.steps.len(),
                        "sim_s": report.sim_s, "failure": report.failure }),
                format!(
                    "{} of {} steps in {:.1} s of sim time{}",
                    report.steps.len(),
                    report.plan.len(),
                    report.sim_s,
                    report.failure.as_ref().map(|f| format!("; {f}")).unwrap_or_default()
                ),
            );
            let mismatch = report.outcome == RunOutcome::Mismatch;
            let ran = Executed { report, steps, domain, problem, summary, replans };
            if !mismatch || replans >= self.args.max_replans {
                return Ok(ran);
            }
            replans += 1;
            // A fresh image: what the camera sees now, never the physics state.
            let again = match self.eye.look(&self.p.world, &self.p.sc)? {
                Ok(l) => l,
                Err(e) => {
                    stages.push(
                        "re-perceive",
                        "provider-failed",
                        0.0,
                        json!({ "error": e }),
                        e.clone(),
                    );
                    return Ok(ran);
                }
            };
            let carried = ran.symbolic_state();
            renders += 1;
            stages.push(
                "re-perceive",
                "ok",
                again.render_ms + again.perceive_ms,
                json!({ "facts": again.facts, "render_ms": again.render_ms, "perceive_ms": again.perceive_ms,
                        "render": renders, "frame": again.digest }),
                again.facts.join("\n"),
            );
            let sc = &self.p.sc;
            let next =
                match sc.problem(&again.facts, again.seen.as_ref(), Some(&carried), Some(&goal)) {
                    Ok(p) => p,
                    Err(e) => {
                        stages.push("re-perceive", "unfit", 0.0, json!({ "error": e }), e.clone());
                        return Ok(ran);
                    }
                };
            let Ok(Planned { steps: s, domain: d, problem: p, summary: sm }) =
                plan_stage(stages, self.ctx, sc, &next, self.options, self.label, "replan")?
            else {
                return Ok(ran);
            };
            if let Some(r) = &self.recorder {
                r.plan_event(&PlanEvent {
                    event: "replan".into(),
                    sim_time: self.p.world.time,
                    facts: again.facts.clone(),
                    missing: ran.report.last_check.missing(),
                    notes: s.iter().map(|x| x.to_string()).collect(),
                    ..PlanEvent::default()
                })?;
            }
            (steps, domain, problem, summary) = (s, d, p, sm);
        }
    }
}

/// The final state from a last image: whether the goal holds (each goal atom seen, or, where
/// the image cannot tell it, made true by the executed steps), and the facts seen.
fn final_perceive(
    stages: &mut Stages,
    p: &Prepared,
    eye: &Eye<'_>,
    ran: &Executed,
    goal_atoms: &[String],
) -> anyhow::Result<(bool, Vec<String>)> {
    let sc = &p.sc;
    let finals = eye.look(&p.world, sc)?;
    let symbolic = ran.symbolic_state();
    let (final_facts, final_ms) = match &finals {
        Ok(l) => (l.facts.clone(), l.render_ms + l.perceive_ms),
        Err(_) => (Vec::new(), 0.0),
    };
    let final_seen = finals.as_ref().ok().and_then(|l| l.seen.as_ref());
    let dot = sc.scene.perception.dot_on.clone();
    let mut unseen = Vec::new();
    let held = ran.report.outcome == RunOutcome::Completed
        && finals.is_ok()
        && goal_atoms.iter().all(|g| {
            let g = crate::sim::perception::normalise(g);
            let pred = predicate_of(&g);
            let seen = (sc.replaced.contains(&pred)
                && final_seen.map(|s| s.knows(&g)).unwrap_or(true))
                || (pred == dot && final_facts.contains(&g));
            if seen {
                final_facts.contains(&g)
            } else {
                unseen.push(g.clone());
                symbolic.contains(&g)
            }
        });
    stages.push(
        "final-perceive",
        if held { "goal-held" } else { "goal-not-seen" },
        final_ms,
        json!({ "facts": final_facts, "goal": goal_atoms, "goal_held": held,
                "from_trace": unseen }),
        format!(
            "{}{}",
            final_facts.join("\n"),
            if unseen.is_empty() {
                String::new()
            } else {
                format!("\n(not perceivable, from the executed steps: {})", unseen.join(" "))
            }
        ),
    );
    Ok((held, final_facts))
}

/// Ends the recording (`--mcap`) and, when the goal held, writes the ROS 2 node (`--ros2`).
#[allow(clippy::too_many_arguments)]
fn record_and_export(
    args: &RunSceneArgs,
    stages: &mut Stages,
    recorder: &RunRecorder,
    world: &SimWorld,
    ran: &Executed,
    held: bool,
    final_facts: &[String],
    label: &str,
    inputs: &[&Path],
) -> anyhow::Result<()> {
    let end = RunEnd {
        completed: held,
        facts: final_facts.to_vec(),
        missing: ran.report.last_check.missing(),
        notes: ran.report.failure.iter().cloned().collect(),
    };
    let t = Instant::now();
    let recording = recorder.finish(world, &end)?;
    if let Some(p) = &recording.path {
        stages.push(
            "mcap",
            "written",
            t.elapsed().as_secs_f64() * 1e3,
            json!({ "path": p.display().to_string(), "camera_frames": recording.stats.camera_frames,
                    "camera_ms": recording.stats.camera_ms }),
            p.display().to_string(),
        );
    }
    let Some(out) = &args.ros2 else { return Ok(()) };
    let t = Instant::now();
    let bytes = match (&recording.bytes, &recording.path) {
        (Some(b), _) => b.clone(),
        (None, Some(p)) => std::fs::read(p).with_context(|| format!("reading {}", p.display()))?,
        (None, None) => Vec::new(),
    };
    if held {
        let log = crate::sim::mcap_log::read_run_log(&bytes)?;
        let py = crate::sim::ros2_export::rclpy_script(&log, label);
        write_atomically(out, py.as_bytes(), inputs)?;
        stages.push(
            "export-ros2",
            "written",
            t.elapsed().as_secs_f64() * 1e3,
            json!({ "path": out.display().to_string(), "points": log.joint_states.len(),
                    "gripper_commands": log.gripper_commands.len() }),
            out.display().to_string(),
        );
    } else {
        stages.push(
            "export-ros2",
            "skipped",
            0.0,
            json!({ "why": "the run did not reach the goal" }),
            "the run did not reach the goal, so it is not exported for a robot".into(),
        );
    }
    Ok(())
}

/// Runs `cogent run-scene`; returns the exit code.
pub fn run(args: RunSceneArgs) -> anyhow::Result<i32> {
    let mut stages = Stages { list: Vec::new(), json: args.json };
    let mut p = match prepare(&args)? {
        Ok(p) => p,
        Err(code) => return Ok(code),
    };
    let problem_path = p.problem_path.clone();
    let scene_file = p.scene_file.clone();
    let mut inputs: Vec<&Path> = vec![&args.domain, &problem_path];
    inputs.extend(scene_file.as_deref());
    let search_cancel = crate::search::CancelToken::new();
    let (provider, config) = make_provider(args.llm.as_deref(), &search_cancel)?;
    // A language model (the flag's or the configured one) reads the image; offline, the pixels.
    let eye = Eye {
        camera: &args.camera,
        vlm: (provider.name() != "offline").then_some(provider.as_ref()),
        attempts: config.max_attempts,
    };

    // Render, perceive, approve what was seen.
    let first = match perceive_first(&args, &mut stages, &p, &eye, &inputs)? {
        Ok(l) => l,
        Err(code) => return Ok(code),
    };
    let accepted = match approve_perception(&args, &mut stages, &first.facts)? {
        Ok(a) => a,
        Err(code) => return Ok(code),
    };
    // The goal in words replaces the problem file's: it is parsed against a problem without
    // one, so the file's goal biases nothing.
    let no_goal = crate::pddl::Condition::And(Vec::new());
    let seen_problem = match p.sc.problem(&accepted, first.seen.as_ref(), None, Some(&no_goal)) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: the perceived problem: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };

    // The hybrid loop's context.
    let cache = super::cache::open_for_run(args.cache.as_ref(), args.no_cache, false)?;
    let mut approver: Box<dyn Approver> = match args.approve {
        ApproveMode::All => Box::new(ApproveAll),
        ApproveMode::None => Box::new(ApproveNone),
        ApproveMode::Ask => {
            Box::new(AskLines::new(std::io::BufReader::new(std::io::stdin()), std::io::stderr()))
        }
    };
    let mut events = |_: &Event| {};
    let mut ctx = hybrid::Context {
        provider: provider.as_ref(),
        cache: cache.as_ref(),
        approver: approver.as_mut(),
        events: &mut events,
        cancel: search_cancel.clone(),
        memory: hybrid::Memory::default(),
    };
    let mut options = Options { max_llm_attempts: eye.attempts, ..Options::default() };
    options.limits.time = Some(std::time::Duration::from_secs_f64(args.time_limit));

    // Parse the goal.
    let t = Instant::now();
    let parsed = match hybrid::goal::parse_goal(
        &p.sc.domain,
        &seen_problem,
        &args.goal,
        eye.attempts,
        &mut ctx,
    ) {
        Ok(g) => g,
        Err(e) => {
            let ms = t.elapsed().as_secs_f64() * 1e3;
            stages.push(
                "parse-goal",
                "failed",
                ms,
                json!({ "error": e.to_string() }),
                e.to_string(),
            );
            let code = if eye.vlm.is_some() { exit::PROVIDER_FAILED } else { exit::INPUT_ERROR };
            return finish_report(&stages, code, json!({}));
        }
    };
    stages.push(
        "parse-goal",
        "ok",
        t.elapsed().as_secs_f64() * 1e3,
        json!({ "text": args.goal, "atoms": parsed.atoms, "llm_calls": parsed.exchanges.len() }),
        parsed.atoms.join(" "),
    );
    let mut problem = seen_problem.clone();
    problem.goal = parsed.condition.clone();
    let goal_atoms = crate::sim::goal_atoms(&problem);

    // Plan, review or repair, approve (the hybrid loop).
    let label = format!("{} --scene {}", args.domain.display(), args.scene);
    let planned =
        match plan_stage(&mut stages, &mut ctx, &p.sc, &problem, &options, &label, "plan")? {
            Ok(x) => x,
            Err(code) => return finish_report(&stages, code, json!({ "goal": goal_atoms })),
        };
    if args.approve == ApproveMode::Ask
        && !ask_yes(&format!("execute the {}-step plan?", planned.steps.len()))
    {
        stages.push("approve-plan", "declined", 0.0, json!({}), "nothing executed".into());
        return finish_report(&stages, exit::INVALID, planned.summary);
    }

    // Execute with monitoring; after a mismatch, look again and re-plan.
    let record = args.mcap.is_some() || args.ros2.is_some();
    let slug = format!("{}-{}", p.sc.domain.name, p.sc.scene.name);
    let recorder = match crate::cli::sim_log::open_recorder(
        args.mcap.as_deref(),
        None,
        &slug,
        &inputs,
        &p.world,
        LogOptions { camera_hz: args.camera_rate },
    ) {
        Ok(Some(r)) => Some(r),
        // Only for the ROS 2 node: the trajectory, no pictures.
        Ok(None) if record => {
            Some(RunRecorder::in_memory_with(&p.world, LogOptions::without_cameras())?)
        }
        Ok(None) => None,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let ran = Execution {
        args: &args,
        p: &mut p,
        eye: &eye,
        ctx: &mut ctx,
        options: &options,
        label: &label,
        recorder: recorder.clone(),
    }
    .run(&mut stages, planned)?;

    // The final state, from a last image.
    let (held, final_facts) = final_perceive(&mut stages, &p, &eye, &ran, &goal_atoms)?;
    if let Some(r) = &recorder {
        record_and_export(
            &args,
            &mut stages,
            r,
            &p.world,
            &ran,
            held,
            &final_facts,
            &label,
            &inputs,
        )?;
    }
    let code = if held { exit::OK } else { exit::EXECUTION_FAILED };
    let mut extra = ran.summary;
    if let Some(obj) = extra.as_object_mut() {
        obj.insert("outcome".into(), json!(ran.report.outcome.as_str()));
        obj.insert("goal_held".into(), json!(held));
        obj.insert("replans".into(), json!(ran.replans));
        obj.insert("goal".into(), json!(goal_atoms));
        obj.insert("facts".into(), json!(accepted));
    }
    finish_report(&stages, code, extra)
}

/// The facts of `base` kept for what the image cannot tell.
fn assumed_of(sc: &Scened, base: &Problem, seen: Option<&crate::vision::Perceived>) -> Vec<String> {
    match seen {
        Some(s) => crate::vision::problem::assumed_facts(base, &sc.replaced, |a| s.knows(a)),
        None => Vec::new(),
    }
}

/// What the hybrid loop hands the executor: the validated plan, the task it is valid on (a
/// repaired plan runs on the repaired domain and problem) and a summary for the report.
struct Planned {
    steps: Vec<PlanStep>,
    domain: Domain,
    problem: Problem,
    summary: Value,
}

/// The hybrid loop on `problem`: what to execute, or the exit code.
#[allow(clippy::too_many_arguments)]
fn plan_stage(
    stages: &mut Stages,
    ctx: &mut hybrid::Context,
    sc: &Scened,
    problem: &Problem,
    options: &Options,
    label: &str,
    stage: &str,
) -> anyhow::Result<Result<Planned, i32>> {
    let t = Instant::now();
    let input = Input { domain: sc.domain.clone(), problem: problem.clone(), label: label.into() };
    let out = hybrid::get_plan(&input, options, ctx)?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let summary = json!({
        "branch": out.branch,
        "plan": out.plan,
        "validated": out.validated,
        "cache": if out.cache_hit { "hit" } else { "miss" },
        "cached": out.cached,
        "llm_calls": out.llm_calls,
        "signature": out.signature,
        "feedback": out.feedback,
        "warnings": out.warnings,
    });
    if !out.validated || out.plan.is_empty() {
        let code = match out.branch {
            _ if out.validated => exit::OK,
            Branch::LimitReached => exit::LIMIT,
            _ if out.provider_failed => exit::PROVIDER_FAILED,
            _ => exit::UNSOLVABLE,
        };
        if out.validated {
            // The goal already holds in what was seen: an empty plan.
            stages.push(stage, "empty-plan", ms, summary.clone(), "the goal already holds".into());
            return Ok(Ok(Planned {
                steps: Vec::new(),
                domain: sc.domain.clone(),
                problem: problem.clone(),
                summary,
            }));
        }
        stages.push(stage, &out.branch.to_string(), ms, summary.clone(), "no plan".into());
        return Ok(Err(code));
    }
    let steps = out.plan.steps().to_vec();
    let line = format!(
        "{} ({} steps, cache {}):\n{}",
        out.branch,
        out.plan.len(),
        if out.cache_hit { "hit" } else { "miss" },
        out.plan.text().trim_end()
    );
    // A repaired plan is valid on the patched task: execute it there.
    let (domain, problem) = match out.fixes.iter().find(|f| f.resolves && f.plan == out.plan) {
        Some(fix) if out.branch == Branch::Repaired => {
            crate::pddl::patch::apply(&sc.domain, problem, &fix.fixes)
                .map_err(|e| anyhow::anyhow!("the approved repair {}: {e}", fix.id))?
        }
        _ => (sc.domain.clone(), problem.clone()),
    };
    stages.push(stage, &out.branch.to_string(), ms, summary.clone(), line);
    Ok(Ok(Planned { steps, domain, problem, summary }))
}

/// Prints the JSON report (with `--json`) and hands back the exit code.
fn finish_report(stages: &Stages, code: i32, extra: Value) -> anyhow::Result<i32> {
    if stages.json {
        let mut v = json!({ "stages": stages.list, "exit": code });
        if let (Some(obj), Value::Object(extra)) = (v.as_object_mut(), extra) {
            for (k, x) in extra {
                obj.entry(k).or_insert(x);
            }
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("exit {code}");
    }
    Ok(code)
}
