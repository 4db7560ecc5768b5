//! `bench skills`: every atomic household skill (RoboCasa's atomic tasks) run in the kitchen
//! from randomised starts, judged by the perceived state, never by the skill's own return.
//!
//! Each case is a start state and a one- or two-step plan in the bench's scene binding
//! (`assets/bench/skills.binding.toml`). Per seed the scene is perturbed as `cogent sim
//! --randomize SEED` does (base start ±10 cm / ±0.1 rad, items ±3 cm / ±15°, closed fixtures
//! inside their detent, all from the scene's `[kitchen.randomize]`), and a fixture the case
//! starts open is put at 85-100% of its open value ([`crate::sim::randomize::perturb_open`]).
//! Hinged doors and navigation goals rotate with the seed over the kitchen's four doors and
//! its stations. A run succeeds when every fact of its goal is perceived afterwards (door
//! angle above or below its threshold, item centre inside the target volume or on the
//! surface, the tap lever's angle, the microwave's cycle) and the skill did not fail.
//!
//! The peer on the same work is the case's own nominal start (seed-free): its sim time is
//! reported beside the median, as the ratio of the randomised runs to it.

use crate::pddl::Plan;
use crate::sim::binding::Binding;
use crate::sim::executor::{run_plan, Outcome, RunOptions};
use crate::sim::randomize::{perturb_open, perturb_scene};
use crate::sim::{perceive, Scene, SimWorld};
use clap::Args;
use serde::Serialize;

/// The bench's scene binding (data).
const BINDING: &str = include_str!("../../assets/bench/skills.binding.toml");

/// `cogent bench skills` arguments.
#[derive(Args, Debug, Clone)]
pub struct SkillsArgs {
    /// Seeds, both ends included: `0..19` is 20 runs per skill.
    #[arg(long, default_value = "0..19")]
    pub seeds: String,
    /// Print JSON: a list of `{skill, runs, successes, median_sim_s, ...}`.
    #[arg(long)]
    pub json: bool,
    /// Only the skills whose name contains this (e.g. `Door`).
    #[arg(long)]
    pub only: Option<String>,
}

/// One skill's figures.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SkillFigures {
    pub skill: String,
    pub runs: usize,
    pub successes: usize,
    /// Median sim time of a run (s).
    pub median_sim_s: f64,
    /// Sim time from the nominal (seed-free) start (s), and the median's ratio to it.
    pub nominal_sim_s: f64,
    pub ratio_to_nominal: f64,
    /// The seeds that failed, with what was not perceived or what went wrong.
    pub failures: Vec<RunFailure>,
}

/// A failed run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RunFailure {
    pub seed: u64,
    pub why: String,
}

/// One run's result.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    pub success: bool,
    pub sim_s: f64,
    pub why: String,
}

/// What a case starts from and does.
struct Case {
    /// Base start: the station of this location.
    at: String,
    /// Fixtures that start open.
    open: Vec<&'static str>,
    /// Items moved to a start position (bottom centre).
    place: Vec<(&'static str, [f64; 3])>,
    /// Appliances running at the start.
    running: Vec<&'static str>,
    /// The plan.
    steps: Plan,
    /// Facts that must be perceived afterwards.
    goal: Vec<String>,
    /// Facts that must not be perceived afterwards.
    not: Vec<String>,
}

/// The hinged doors: (container, its location, the door fixture).
const DOORS: [(&str, &str, &str); 4] = [
    ("cupboard1", "sink", "cupboard-door"),
    ("microwave1", "microwave", "microwave-door"),
    ("oven1", "stove", "oven-door"),
    ("fridge1", "fridge", "fridge-door"),
];

/// Locations navigation goes between.
const PLACES: [&str; 8] =
    ["fridge", "microwave", "counter", "sink", "stove", "drawer", "shelf", "dining-table"];

/// The glass in the wall cupboard, the soup bowl on the counter (reached from the counter's
/// work pose) and in the microwave.
const GLASS_IN_CUPBOARD: [f64; 3] = [1.0, 0.78, 1.32];
const SOUP_ON_COUNTER: [f64; 3] = [-0.45, 0.55, 0.9];
const SOUP_IN_MICROWAVE: [f64; 3] = [0.19, 0.72, 0.92];

/// The skills, RoboCasa's names.
pub const SKILLS: [&str; 13] = [
    "OpenDoor",
    "CloseDoor",
    "OpenDrawer",
    "CloseDrawer",
    "TurnOnMicrowave",
    "TurnOffMicrowave",
    "TurnOnSinkFaucet",
    "TurnOffSinkFaucet",
    "PnPCounterToCab",
    "PnPCabToCounter",
    "PnPCounterToMicrowave",
    "PnPMicrowaveToCounter",
    "NavigateKitchen",
];

fn case(skill: &str, seed: u64) -> Option<Case> {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    // The cases' plans are this file's own text, so a parse error is a bug here.
    let p = |v: &[String]| {
        Plan::from_lines(v).unwrap_or_else(|e| panic!("bench skills: a case's plan: {e}"))
    };
    let mut c = Case {
        at: String::new(),
        open: Vec::new(),
        place: Vec::new(),
        running: Vec::new(),
        steps: Plan::default(),
        goal: Vec::new(),
        not: Vec::new(),
    };
    let (door, door_at, door_fixture) = DOORS[(seed % DOORS.len() as u64) as usize];
    match skill {
        "OpenDoor" => {
            c.at = door_at.into();
            c.steps = p(&[format!("(open-container robot1 {door} {door_at})")]);
            c.goal = vec![format!("(open {door})")];
        }
        "CloseDoor" => {
            c.at = door_at.into();
            c.open = vec![door_fixture];
            c.steps = p(&[format!("(close-container robot1 {door} {door_at})")]);
            c.goal = vec![format!("(closed {door})")];
        }
        "OpenDrawer" => {
            c.at = "drawer".into();
            c.steps = p(&s(&["(open-drawer robot1 drawer1 drawer)"]));
            c.goal = s(&["(open drawer1)"]);
        }
        "CloseDrawer" => {
            c.at = "drawer".into();
            c.open = vec!["drawer"];
            c.steps = p(&s(&["(close-drawer robot1 drawer1 drawer)"]));
            c.goal = s(&["(closed drawer1)"]);
        }
        "TurnOnMicrowave" => {
            c.at = "microwave".into();
            c.place = vec![("soup-bowl", SOUP_IN_MICROWAVE)];
            c.steps = p(&s(&["(start-microwave robot1 microwave1 soup microwave)"]));
            c.goal = s(&["(running microwave1)"]);
        }
        "TurnOffMicrowave" => {
            c.at = "microwave".into();
            c.place = vec![("soup-bowl", SOUP_IN_MICROWAVE)];
            c.running = vec!["microwave"];
            c.steps = p(&s(&["(stop-microwave robot1 microwave1 microwave)"]));
            c.not = s(&["(running microwave1)"]);
            c.goal = s(&["(closed microwave1)"]);
        }
        "TurnOnSinkFaucet" => {
            c.at = "sink".into();
            c.steps = p(&s(&["(open-tap robot1 kitchen-tap sink)"]));
            c.goal = s(&["(tap-open kitchen-tap)"]);
        }
        "TurnOffSinkFaucet" => {
            c.at = "sink".into();
            c.open = vec!["tap-lever"];
            c.steps = p(&s(&["(close-tap robot1 kitchen-tap sink)"]));
            c.goal = s(&["(tap-closed kitchen-tap)"]);
        }
        "PnPCounterToCab" => {
            c.at = "sink".into();
            c.open = vec!["cupboard-door"];
            c.steps =
                p(&s(&["(pick-up robot1 glass1 sink)", "(put-in robot1 glass1 cupboard1 sink)"]));
            c.goal = s(&["(in glass1 cupboard1)", "(hand-empty robot1)"]);
        }
        "PnPCabToCounter" => {
            c.at = "sink".into();
            c.open = vec!["cupboard-door"];
            c.place = vec![("glass", GLASS_IN_CUPBOARD)];
            c.steps = p(&s(&[
                "(take-out robot1 glass1 cupboard1 sink)",
                "(put-down robot1 glass1 sink)",
            ]));
            c.goal = s(&["(at_item glass1 sink)", "(hand-empty robot1)"]);
        }
        "PnPCounterToMicrowave" => {
            c.at = "microwave".into();
            c.open = vec!["microwave-door"];
            c.place = vec![("soup-bowl", SOUP_ON_COUNTER)];
            c.steps = p(&s(&[
                "(pick-up robot1 soup microwave)",
                "(put-in robot1 soup microwave1 microwave)",
            ]));
            c.goal = s(&["(in soup microwave1)", "(hand-empty robot1)"]);
        }
        "PnPMicrowaveToCounter" => {
            c.at = "microwave".into();
            c.open = vec!["microwave-door"];
            c.place = vec![("soup-bowl", SOUP_IN_MICROWAVE)];
            c.steps = p(&s(&[
                "(take-out robot1 soup microwave1 microwave)",
                "(put-down robot1 soup microwave)",
            ]));
            c.goal = s(&["(at_item soup microwave)", "(hand-empty robot1)"]);
        }
        "NavigateKitchen" => {
            let n = PLACES.len() as u64;
            let from = PLACES[(seed % n) as usize];
            let to = PLACES[((seed % n + 1 + (seed / n) % (n - 1)) % n) as usize];
            c.at = from.into();
            c.steps = p(&[format!("(move robot1 {from} {to})")]);
            c.goal = vec![format!("(at robot1 {to})")];
        }
        _ => return None,
    }
    Some(c)
}

fn binding() -> Result<Binding, String> {
    toml::from_str(BINDING).map_err(|e| format!("assets/bench/skills.binding.toml: {e}"))
}

/// The case's world: the scene with the case's start, perturbed by `seed` (None: nominal).
fn world(b: &Binding, c: &Case, seed: Option<u64>) -> Result<SimWorld, String> {
    let mut scene: Scene = b.scene().map_err(|e| e.to_string())?;
    let k = scene.kitchen.as_mut().ok_or("the bench scene has no kitchen")?;
    let station = b
        .stations
        .get(&c.at)
        .and_then(|s| s.first())
        .and_then(|s| k.station(s))
        .ok_or_else(|| format!("no station for {}", c.at))?;
    let pose = station.pose;
    // The arm starts in the station's carry pose, as a drive there leaves it.
    let arm = k.carry_at(&pose);
    k.base.start = pose;
    for (item, at) in &c.place {
        let it = k.items.iter_mut().find(|i| i.name == *item).ok_or("unknown item")?;
        it.position = *at;
    }
    scene.start = arm;
    let mut scene = match seed {
        Some(s) => perturb_scene(&scene, s),
        None => scene,
    };
    for f in &c.open {
        match seed {
            Some(s) => perturb_open(&mut scene, f, s),
            None => {
                let v = scene.kitchen.as_ref().and_then(|k| k.fixture(f)).map(|f| f.open_value);
                scene.fixture_start.insert(f.to_string(), v.unwrap_or(0.0));
            }
        }
    }
    let mut w = SimWorld::new(scene).map_err(|e| e.to_string())?;
    w.binding = Some(b.clone());
    let cycle = |a: &str| w.scene.kitchen.as_ref().and_then(|k| k.appliance(a)).map(|a| a.cycle_s);
    // A running appliance runs for the longest of its cycle and a minute (its end is sim
    // time), so it is still running at the end of the run unless the skill stops it.
    let starts: Vec<(String, f64)> =
        c.running.iter().map(|a| (a.to_string(), cycle(a).unwrap_or(0.0).max(60.0))).collect();
    if let Some(state) = &mut w.kitchen {
        for (a, cycle_s) in starts {
            state.cycles.insert(a, cycle_s);
        }
    }
    // Let the start settle (items on their surfaces, doors against their detents).
    for _ in 0..200 {
        w.step();
    }
    Ok(w)
}

/// Runs one skill from one start (`seed`: `None` is the nominal start).
pub fn run_one(skill: &str, seed: Option<u64>) -> Result<RunResult, String> {
    let b = binding()?;
    let c = case(skill, seed.unwrap_or(0)).ok_or_else(|| format!("no skill {skill}"))?;
    let mut w = world(&b, &c, seed)?;
    let table = b.skills().map_err(|e| e.to_string())?;
    let t0 = w.time;
    let report =
        run_plan(&mut w, &c.steps, &table, &RunOptions::default()).map_err(|e| e.to_string())?;
    let sim_s = w.time - t0;
    let facts = perceive(&w);
    let mut why = Vec::new();
    if let Outcome::SkillFailed { message, .. } | Outcome::NoSkill { action: message, .. } =
        &report.outcome
    {
        why.push(format!("skill failed: {message}"));
    }
    for g in &c.goal {
        if !facts.contains(g) {
            why.push(format!("{g} not perceived"));
        }
    }
    for g in &c.not {
        if facts.contains(g) {
            why.push(format!("{g} still perceived"));
        }
    }
    if !why.is_empty() {
        // What the skills reported, to tell a miss from a slip.
        let notes: Vec<String> = report.steps.iter().flat_map(|s| s.notes.clone()).collect();
        if !notes.is_empty() {
            why.push(format!("notes: {}", notes.join(" | ")));
        }
        why.push(format!("at the end: {}", end_state(&w, &b, &c)));
    }
    Ok(RunResult { success: why.is_empty(), sim_s, why: why.join("; ") })
}

/// The end state of what a case's plan works on: each fixture's joint value and each item's
/// centre (x, y, z), as the physics has them.
fn end_state(w: &SimWorld, b: &Binding, c: &Case) -> String {
    let args: Vec<&str> =
        c.steps.steps().iter().flat_map(|s| s.args.iter().map(String::as_str)).collect();
    let mut out = Vec::new();
    for a in &args {
        for fixture in b.parts.get(*a).into_iter().flat_map(|p| p.values()) {
            if let Some(v) = w.fixture_value(fixture) {
                out.push(format!("{fixture} {v:.3}"));
            }
        }
        if let Some(p) = b.items.get(*a).and_then(|i| w.cube_pose(i)) {
            let v = p.translation.vector;
            out.push(format!("{a} at ({:.3}, {:.3}, {:.3})", v.x, v.y, v.z));
        }
    }
    out.dedup();
    out.join(", ")
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Runs every skill (or those matching `only`) over `first..=last`.
/// A filter that matches no skill is an error naming the skills, not an empty table.
pub fn measure(first: u64, last: u64, only: Option<&str>) -> Result<Vec<SkillFigures>, String> {
    let chosen: Vec<&str> =
        SKILLS.iter().copied().filter(|s| only.is_none_or(|o| s.contains(o))).collect();
    if let (Some(o), true) = (only, chosen.is_empty()) {
        return Err(format!("--only {o:?} matches no skill; the skills are {}", SKILLS.join(", ")));
    }
    let mut out = Vec::new();
    for skill in chosen {
        let nominal = run_one(skill, None)?;
        let mut times = Vec::new();
        let mut failures = Vec::new();
        for seed in first..=last {
            let r = run_one(skill, Some(seed))?;
            times.push(r.sim_s);
            if !r.success {
                failures.push(RunFailure { seed, why: r.why });
            }
        }
        let runs = times.len();
        let median_sim_s = median(&mut times);
        out.push(SkillFigures {
            skill: skill.to_string(),
            runs,
            successes: runs - failures.len(),
            median_sim_s,
            nominal_sim_s: nominal.sim_s,
            ratio_to_nominal: if nominal.sim_s > 0.0 { median_sim_s / nominal.sim_s } else { 0.0 },
            failures,
        });
    }
    Ok(out)
}

/// `cogent bench skills --seeds A..B [--json]`: prints the table (or JSON); exit 0.
pub fn run(a: SkillsArgs) -> anyhow::Result<i32> {
    let (first, last) = super::parse_seeds(&a.seeds)?;
    let figures = measure(first, last, a.only.as_deref()).map_err(anyhow::Error::msg)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&figures)?);
        return Ok(0);
    }
    println!(
        "{:<24} {:>5} {:>9} {:>8} {:>13} {:>9}",
        "skill", "runs", "successes", "rate", "median sim s", "/nominal"
    );
    for f in &figures {
        println!(
            "{:<24} {:>5} {:>9} {:>7.0}% {:>13.2} {:>9.2}",
            f.skill,
            f.runs,
            f.successes,
            100.0 * f.successes as f64 / f.runs.max(1) as f64,
            f.median_sim_s,
            f.ratio_to_nominal
        );
    }
    for f in &figures {
        for x in &f.failures {
            println!("  {} seed {}: {}", f.skill, x.seed, x.why);
        }
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_skill_has_a_case_and_the_bench_binding_loads() {
        let b = binding().unwrap_or_else(|e| panic!("{e}"));
        for s in SKILLS {
            let c = case(s, 3).unwrap_or_else(|| panic!("{s}"));
            assert!(!c.steps.is_empty() && !c.goal.is_empty(), "{s}");
            assert!(b.stations.contains_key(&c.at), "{s}: {}", c.at);
        }
        assert!(case("Juggle", 0).is_none());
        // A filter that matches nothing is an input error naming the skills, not an empty table.
        let args = SkillsArgs { seeds: "0..0".into(), only: Some("Juggle".into()), json: true };
        let e = run(args).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("\"Juggle\" matches no skill") && e.contains("OpenDrawer"), "{e}");
        // Navigation never drives to where it starts.
        for seed in 0..40 {
            let c = case("NavigateKitchen", seed).unwrap_or_else(|| panic!("nav"));
            assert!(!c.steps[0].to_string().ends_with(&format!(" {})", c.at)), "{}", c.steps);
        }
    }
}
