//! The review half of `cogent bench seeded-flaws`: seed commonsense omissions (a door, a lid, a
//! tap or an oven left changed at the end) and measure the offline reviewer's precision and
//! recall against labels that come from the toggle vocabulary, never from the reviewer.
//!
//! The tasks are the bundled household problems and a deterministic set of kitchen tasks
//! generated over `domains/kitchen` (random layouts, one or two errands, random initial door
//! and appliance states, sometimes a goal that asks for a door to end open). Each task gives up
//! to three cases: as written (its optimal plan leaves toggles changed), with those toggles
//! required by the goal (nothing left to flag), and with the toggles starting as the plan
//! leaves them (nothing left to flag).
//!
//! The [`FAMILIES`] extend this beyond one kitchen: domains under `domains/families/` whose
//! agents look different (a robot that moves between rooms where every action names a room, a
//! fixed arm with no location, two agents, an agent named without any agent word, predicates
//! whose names hold such words), with tools moved and not put back, consumption (heating,
//! filling, oiling, washing: never an omission) and changes the goal forces. Each family labels
//! its own omissions by predicate; the reviewer never sees the labels.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;

use crate::commonsense::review::{side_effects, ReviewOptions};
use crate::pddl::patch::{self, Fix};
use crate::pddl::printer::print_atom;
use crate::pddl::{Domain, InitItem, Problem};
use crate::planner::{self, PlanOptions, Status};
use crate::search::{CancelToken, SearchConfig};
use crate::validate;

/// Predicate names that describe a household toggle (the ground truth of an omission).
fn is_toggle(pred: &str) -> bool {
    ["open", "closed", "-on", "-off", "lid", "tap", "door", "running"]
        .iter()
        .any(|w| pred.contains(w))
}

fn atom_pred(atom: &str) -> String {
    atom.trim_start_matches("(not ")
        .trim_start_matches('(')
        .split_whitespace()
        .next()
        .unwrap_or("")
        .trim_end_matches(')')
        .to_string()
}

/// The atoms `(p a b)` written in a printed condition.
fn goal_atoms(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find('(') {
        rest = &rest[i + 1..];
        let Some(j) = rest.find([')', '(']) else { break };
        if rest.as_bytes()[j] == b')' {
            out.push(format!("({})", &rest[..j]));
        }
    }
    out
}

/// The arguments of an atom, as written: `(open fridge1)` gives `fridge1`.
fn atom_args(atom: &str) -> String {
    let inner = atom.trim_start_matches("(not ").trim_start_matches('(').trim_end_matches(')');
    inner.split_whitespace().skip(1).collect::<Vec<_>>().join(" ")
}

/// One reviewed case.
#[derive(Clone, Debug)]
pub struct ReviewCase {
    /// `bundled`, `kitchen` or a [`Family`]'s name.
    pub family: String,
    pub source: String,
    /// `as-written`, `restored-by-goal` or `starts-as-left`.
    pub variant: &'static str,
    pub plan_len: usize,
    pub truth: BTreeSet<String>,
    pub flagged: BTreeSet<String>,
    pub secs: f64,
}

impl ReviewCase {
    pub fn tp(&self) -> usize {
        self.flagged.intersection(&self.truth).count()
    }
    pub fn fp(&self) -> usize {
        self.flagged.difference(&self.truth).count()
    }
    pub fn fneg(&self) -> usize {
        self.truth.difference(&self.flagged).count()
    }
}

/// The review benchmark's result.
#[derive(Clone, Debug, Default)]
pub struct ReviewResult {
    pub cases: Vec<ReviewCase>,
    /// Tasks skipped (not solved optimally within the limit), by name.
    pub skipped: Vec<String>,
}

impl ReviewResult {
    /// (cases, TP, FP, FN) per family, in first-seen order.
    pub fn per_family(&self) -> Vec<(String, usize, usize, usize, usize)> {
        let mut out: Vec<(String, usize, usize, usize, usize)> = Vec::new();
        for c in &self.cases {
            let i = match out.iter().position(|f| f.0 == c.family) {
                Some(i) => i,
                None => {
                    out.push((c.family.clone(), 0, 0, 0, 0));
                    out.len() - 1
                }
            };
            let f = &mut out[i];
            f.1 += 1;
            f.2 += c.tp();
            f.3 += c.fp();
            f.4 += c.fneg();
        }
        out
    }

    pub fn totals(&self) -> (usize, usize, usize) {
        self.cases.iter().fold((0, 0, 0), |(a, b, c), x| (a + x.tp(), b + x.fp(), c + x.fneg()))
    }

    /// Tab-separated, one row per case.
    pub fn table(&self) -> String {
        let mut t = String::from(
            "family\tsource\tvariant\tplan_len\ttruth\tflagged\ttp\tfp\tfn\treview_s\n",
        );
        for c in &self.cases {
            let join = |s: &BTreeSet<String>| s.iter().cloned().collect::<Vec<_>>().join(" ");
            let _ = writeln!(
                t,
                "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.3}",
                c.family,
                c.source,
                c.variant,
                c.plan_len,
                join(&c.truth),
                join(&c.flagged),
                c.tp(),
                c.fp(),
                c.fneg(),
                c.secs
            );
        }
        t
    }
}

fn optimal(domain: &Domain, problem: &Problem, limit: f64) -> Option<planner::PlanReport> {
    let opts = PlanOptions { search: SearchConfig::optimal(), ..Default::default() }
        .with_time_limit(limit);
    planner::plan(domain, problem, &opts, &CancelToken::new(), &mut |_| {})
        .ok()
        .filter(|r| r.status == Status::Solved)
}

/// The three cases of one task, with their labels (empty when the task's optimal plan is not
/// found within `limit`).
fn variants_of(
    domain: &Domain,
    problem: &Problem,
    limit: f64,
    labels: Labels,
) -> Vec<(&'static str, Problem)> {
    let Some(r) = optimal(domain, problem, limit) else { return Vec::new() };
    let (changed, added) = changed_toggles(domain, problem, &r, labels);
    let mut out = vec![("as-written", problem.clone())];
    if changed.is_empty() && added.is_empty() {
        return out;
    }
    let restore = changed.iter().cloned().chain(added.iter().map(|a| format!("(not {a})")));
    let fixes = patch::FixSet::new(restore.map(|literal| Fix::AddGoal { literal }).collect());
    if let Ok((_, pb)) = patch::apply(domain, problem, &fixes) {
        out.push(("restored-by-goal", pb));
    }
    let mut pc = problem.clone();
    pc.init.retain(|i| !matches!(i, InitItem::Atom(a) if changed.contains(&print_atom(a))));
    for f in &added {
        if let Ok(l) = crate::pddl::parse_literal(f) {
            pc.init.push(InitItem::Atom(l.atom));
        }
    }
    out.push(("starts-as-left", pc));
    out
}

/// Labelled facts the plan deleted and added that the goal does not change itself.
fn changed_toggles(
    domain: &Domain,
    problem: &Problem,
    r: &planner::PlanReport,
    labels: Labels,
) -> (Vec<String>, Vec<String>) {
    let init: BTreeSet<String> =
        validate::initial_state(domain, problem).unwrap_or_default().into_iter().collect();
    let fin: BTreeSet<String> =
        r.validation.as_ref().map(|v| v.final_state.iter().cloned().collect()).unwrap_or_default();
    // What the goal asks for is never an omission (the beer must end open), and neither is the
    // other half of a toggle the goal sets (a fridge the goal wants open cannot end closed), nor
    // another place of a thing the goal moves.
    let goal_text = crate::pddl::printer::print_condition(&problem.goal);
    let goal_keys: BTreeSet<String> =
        goal_atoms(&goal_text).iter().filter_map(|a| labels.key(a)).collect();
    let omission = |a: &&String| {
        labels.key(a).is_some_and(|k| !goal_keys.contains(&k)) && !goal_text.contains(a.as_str())
    };
    let changed = init.difference(&fin).filter(omission).cloned().collect();
    let added = fin.difference(&init).filter(omission).cloned().collect();
    (changed, added)
}

/// Solves one case optimally, labels it, and runs the reviewer on the plan.
#[allow(clippy::too_many_arguments)]
fn review_case(
    family: &str,
    labels: Labels,
    source: &str,
    variant: &'static str,
    domain: &Domain,
    problem: &Problem,
    limit: f64,
    opts: &ReviewOptions,
) -> Option<ReviewCase> {
    let r = optimal(domain, problem, limit)?;
    let (changed, added) = changed_toggles(domain, problem, &r, labels);
    let truth: BTreeSet<String> =
        changed.iter().cloned().chain(added.iter().map(|a| format!("(not {a})"))).collect();
    let t = Instant::now();
    let effects = side_effects(domain, problem, &r.plan, opts, &CancelToken::new())
        .map(|r| r.effects)
        .unwrap_or_default();
    let secs = t.elapsed().as_secs_f64();
    let flagged: BTreeSet<String> = effects
        .iter()
        .flat_map(|e| std::iter::once(e.literal.clone()).chain(e.also_restores.iter().cloned()))
        .collect();
    for missed in truth.difference(&flagged) {
        eprintln!("review: {source} ({variant}): missed {missed}");
    }
    for extra in flagged.difference(&truth) {
        eprintln!("review: {source} ({variant}): flagged {extra}, not a seeded omission");
    }
    Some(ReviewCase {
        family: family.to_string(),
        source: source.to_string(),
        variant,
        plan_len: r.plan.len(),
        truth,
        flagged,
        secs,
    })
}

/// Bundled household tasks: every `problem*.pddl` of the domains that are not flawed on
/// purpose and not the cube explorations (whose facts are knowledge, not toggles).
fn bundled(domains: &Path) -> anyhow::Result<Vec<(String, Domain, Problem)>> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(domains)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("domain.pddl").exists())
        .collect();
    dirs.sort();
    let mut out = Vec::new();
    for dir in dirs {
        let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        if name.ends_with("-flawed") || name.starts_with("cube") {
            continue;
        }
        let mut problems: Vec<PathBuf> = std::fs::read_dir(&dir)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("problem") && n.ends_with(".pddl"))
            })
            .collect();
        problems.sort();
        for p in problems {
            match crate::pddl::load_files(&dir.join("domain.pddl"), &p) {
                Ok((d, pb)) => {
                    let file = p.file_name().map(|n| n.to_string_lossy().to_string());
                    out.push((format!("{name}/{}", file.unwrap_or_default()), d, pb));
                }
                Err(e) => eprintln!("review: {} skipped: {e}", p.display()),
            }
        }
    }
    Ok(out)
}

/// xorshift64*: the generator's only randomness, so a seed names a task set.
pub struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
    fn pick<'a>(&mut self, v: &[&'a str]) -> &'a str {
        v[self.below(v.len())]
    }
}

/// The errands a generated kitchen task is made of.
const ERRANDS: &[&str] = &["heat", "water", "bake", "cookie", "spoon", "put-away", "juice"];

/// One generated kitchen problem (PDDL text).
fn kitchen_problem(rng: &mut Rng, index: usize) -> String {
    let fridge_at = rng.pick(&["counter", "pantry"]);
    let cupboard_at = rng.pick(&["sink", "counter", "pantry"]);
    let drawer_at = rng.pick(&["counter", "dining-table"]);
    let jar_at = rng.pick(&["pantry", "counter"]);
    let microwave_at = rng.pick(&["counter", "stove"]);
    let robot_at = rng.pick(&["counter", "sink", "stove", "dining-table", "pantry"]);
    let table = "dining-table";
    let n = 1 + rng.below(2);
    let mut errands: Vec<&str> = Vec::new();
    while errands.len() < n {
        let e = rng.pick(ERRANDS);
        if !errands.contains(&e) {
            errands.push(e);
        }
    }
    let mut init = vec![
        format!("(at robot1 {robot_at})"),
        "(hand-empty robot1)".to_string(),
        format!("(container-at fridge1 {fridge_at})"),
        format!("(container-at cupboard1 {cupboard_at})"),
        format!("(container-at drawer1 {drawer_at})"),
        format!("(container-at jar1 {jar_at})"),
        format!("(container-at microwave1 {microwave_at})"),
        "(container-at oven1 stove)".to_string(),
        "(tap-at kitchen-tap sink)".to_string(),
        // Items every task has somewhere, errand or not.
        "(in soup fridge1)".to_string(),
        "(in juice fridge1)".to_string(),
        "(in cup1 cupboard1)".to_string(),
        "(in cookie jar1)".to_string(),
        "(in spoon drawer1)".to_string(),
    ];
    for c in ["fridge1", "cupboard1", "drawer1", "jar1", "microwave1", "oven1"] {
        init.push(if rng.chance(20) { format!("(open {c})") } else { format!("(closed {c})") });
    }
    init.push(
        if rng.chance(15) { "(tap-open kitchen-tap)" } else { "(tap-closed kitchen-tap)" }.into(),
    );
    init.push(if rng.chance(10) { "(switched-on oven1)" } else { "(switched-off oven1)" }.into());
    init.push(format!("(at_item bread {})", rng.pick(&["counter", "pantry"])));
    init.push(format!("(at_item milk {table})"));
    let mut goal: Vec<String> = Vec::new();
    for e in &errands {
        match *e {
            "heat" => goal.extend(["(heated soup)".into(), format!("(at_item soup {table})")]),
            "water" => goal.extend(["(full cup1)".into(), format!("(at_item cup1 {table})")]),
            "bake" => goal.extend(["(baked bread)".into(), format!("(at_item bread {table})")]),
            "cookie" => goal.push(format!("(at_item cookie {table})")),
            "spoon" => goal.push(format!("(at_item spoon {table})")),
            "put-away" => goal.push("(in milk fridge1)".into()),
            _ => goal.push(format!("(at_item juice {table})")),
        }
    }
    // Sometimes the operator wants a door left open (to air the fridge, to unload the drawer):
    // what the goal asks for is never an omission.
    if rng.chance(15) {
        goal.push(format!("(open {})", rng.pick(&["fridge1", "cupboard1", "drawer1"])));
    }
    format!(
        "; generated review task {index}: {}\n(define (problem kitchen-gen-{index})\n  (:domain kitchen)\n  (:objects\n    robot1 - robot\n    counter sink stove pantry dining-table - location\n    fridge1 - fridge\n    cupboard1 - cupboard\n    drawer1 - drawer\n    jar1 - jar\n    microwave1 - microwave\n    oven1 - oven\n    kitchen-tap - tap\n    soup bread cookie juice milk - food\n    cup1 - cup\n    spoon - item)\n  (:init\n    {})\n  (:goal (and {})))\n",
        errands.join(" + "),
        init.join("\n    "),
        goal.join(" ")
    )
}

/// `count` distinct generated kitchen tasks from `seed`.
pub fn generated_kitchen_tasks(
    kitchen: &Domain,
    count: usize,
    seed: u64,
) -> Vec<(String, Problem)> {
    let mut rng = Rng(seed.max(1));
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    let mut attempts = 0;
    while out.len() < count && attempts < count * 20 {
        attempts += 1;
        let text = kitchen_problem(&mut rng, out.len() + 1);
        // The index is in the text's first two lines; the rest names the task.
        let body: String = text.lines().skip(2).collect::<Vec<_>>().join("\n");
        if !seen.insert(body) {
            continue;
        }
        match crate::pddl::parse_problem(&text) {
            Ok(p) if crate::pddl::check_problem(kitchen, &p).is_ok() => {
                let errands = text.lines().next().and_then(|l| l.split(": ").nth(1)).unwrap_or("");
                out.push((format!("kitchen-gen-{} ({errands})", out.len() + 1), p));
            }
            Ok(_) | Err(_) => eprintln!("review: generated task {} does not check", out.len() + 1),
        }
    }
    out
}

/// Runs the review benchmark: bundled household tasks plus `generated` kitchen tasks.
pub fn review_benchmark(
    domains: &Path,
    generated: usize,
    seed: u64,
) -> anyhow::Result<ReviewResult> {
    let mut tasks: Vec<(String, String, Labels, Domain, Problem)> = bundled(domains)?
        .into_iter()
        .map(|(n, d, p)| ("bundled".to_string(), n, Labels::Toggles, d, p))
        .collect();
    let kitchen = domains.join("kitchen").join("domain.pddl");
    if generated > 0 {
        match crate::pddl::load_domain(&kitchen) {
            Ok(k) => {
                for (name, p) in generated_kitchen_tasks(&k, generated, seed) {
                    tasks.push(("kitchen".into(), name, Labels::Toggles, k.clone(), p));
                }
            }
            Err(e) => eprintln!("review: no generated tasks ({}): {e}", kitchen.display()),
        }
    }
    Ok(run_cases(&tasks))
}

/// The families' review benchmark: for each of [`FAMILIES`], the problem files of
/// `domains/families/NAME/` and `per_family` generated tasks.
pub fn family_benchmark(
    domains: &Path,
    per_family: usize,
    seed: u64,
) -> anyhow::Result<ReviewResult> {
    let mut tasks: Vec<(String, String, Labels, Domain, Problem)> = Vec::new();
    for f in FAMILIES {
        let dir = domains.join("families").join(f.name);
        let d = crate::pddl::load_domain(&dir.join("domain.pddl"))
            .with_context(|| format!("family {}", f.name))?;
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .with_context(|| format!("reading {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("problem") && n.ends_with(".pddl"))
            })
            .collect();
        files.sort();
        for p in files {
            let text = std::fs::read_to_string(&p).with_context(|| p.display().to_string())?;
            let pb = crate::pddl::parse_problem(&text)
                .map_err(|e| anyhow::anyhow!("{}: {}", p.display(), e.message))?;
            let file = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            tasks.push((f.name.into(), format!("{}/{file}", f.name), f.labels, d.clone(), pb));
        }
        for (name, p) in generated_family_tasks(f, &d, per_family, seed) {
            tasks.push((f.name.into(), name, f.labels, d.clone(), p));
        }
    }
    Ok(run_cases(&tasks))
}

fn run_cases(tasks: &[(String, String, Labels, Domain, Problem)]) -> ReviewResult {
    let opts = ReviewOptions::default();
    let limit = 5.0;
    let mut result = ReviewResult::default();
    for (family, name, labels, d, p) in tasks {
        let variants = variants_of(d, p, limit, *labels);
        if variants.is_empty() {
            result.skipped.push(name.clone());
            continue;
        }
        for (variant, pv) in variants {
            if let Some(c) = review_case(family, *labels, name, variant, d, &pv, limit, &opts) {
                result.cases.push(c);
            }
        }
    }
    result
}

/// What a change counts as in a family's tasks: the family names the predicates whose changes a
/// person would want undone, each with the argument positions that name the object (the door,
/// the tool). A change to an object the goal itself changes (the goal asks for the door open,
/// or moves that tool) is never an omission. Labels come from the family, never the reviewer.
#[derive(Clone, Copy, Debug)]
pub enum Labels {
    /// The household toggle vocabulary (doors, lids, taps, power) of the bundled tasks and the
    /// kitchen.
    Toggles,
    /// (predicate, object argument positions).
    Declared(&'static [(&'static str, &'static [usize])]),
}

impl Labels {
    /// The object a labelled atom is about, or `None` when the atom is not labelled.
    fn key(&self, atom: &str) -> Option<String> {
        let pred = atom_pred(atom);
        match self {
            Labels::Toggles => is_toggle(&pred).then(|| atom_args(atom)),
            Labels::Declared(list) => {
                let (_, positions) = list.iter().find(|(p, _)| *p == pred)?;
                let inner = atom.trim_start_matches("(not ").trim_start_matches('(');
                let args: Vec<&str> =
                    inner.trim_end_matches(')').split_whitespace().skip(1).collect();
                if positions.is_empty() {
                    return Some(pred);
                }
                Some(
                    positions
                        .iter()
                        .filter_map(|&i| args.get(i).copied())
                        .collect::<Vec<_>>()
                        .join(" "),
                )
            }
        }
    }
}

/// A family of generated review tasks over one domain of `domains/families/`.
pub struct Family {
    pub name: &'static str,
    /// What its agents look like.
    pub shape: &'static str,
    pub labels: Labels,
    problem: fn(&mut Rng, usize) -> String,
}

/// The families, each an agent shape the reviewer must read from the domain's structure.
pub const FAMILIES: &[Family] = &[
    Family {
        name: "house",
        shape: "a robot moving between rooms; every action names a room; an alarm",
        labels: Labels::Declared(&[
            ("door-open", &[0]),
            ("light-on", &[0]),
            ("alarm-armed", &[0]),
            ("lies", &[0]),
        ]),
        problem: house_problem,
    },
    Family {
        name: "workcell",
        shape: "a fixed arm with no location; a handle",
        labels: Labels::Declared(&[
            ("drawer-open", &[0]),
            ("handle-turned", &[0]),
            ("in-drawer", &[0]),
            ("on", &[0]),
        ]),
        problem: workcell_problem,
    },
    Family {
        name: "porters",
        shape: "two agents that walk between wards and hand things over",
        labels: Labels::Declared(&[
            ("cabinet-open", &[0]),
            ("blinds-up", &[0]),
            ("placed", &[0]),
            ("stored", &[0]),
        ]),
        problem: porters_problem,
    },
    Family {
        name: "garden",
        shape: "an agent named without any agent word (a valet that stands and bears)",
        labels: Labels::Declared(&[
            ("shed-door-open", &[]),
            ("tap-running", &[]),
            ("lying", &[0]),
            ("hangs", &[0]),
        ]),
        problem: garden_problem,
    },
    Family {
        name: "utility",
        shape: "predicates named with agent words (alarm-armed, handle-turned, warm, charging-arm-out, robot-vacuum-docked)",
        labels: Labels::Declared(&[
            ("alarm-armed", &[0]),
            ("charging-arm-out", &[0]),
            ("handle-turned", &[0]),
            ("warm", &[0]),
            ("robot-vacuum-docked", &[0]),
            ("kept", &[0]),
            ("in-washer", &[0]),
        ]),
        problem: utility_problem,
    },
];

fn define(
    domain: &str,
    index: usize,
    what: &str,
    objects: &str,
    init: &[String],
    goal: &[String],
) -> String {
    format!(
        "; generated review task {index}: {what}\n(define (problem {domain}-gen-{index})\n  (:domain {domain})\n  (:objects {objects})\n  (:init\n    {})\n  (:goal (and {})))\n",
        init.join("\n    "),
        goal.join(" ")
    )
}

/// Both directions of a symmetric relation.
fn both(pred: &str, pairs: &[(&str, &str)], extra: &str) -> Vec<String> {
    pairs
        .iter()
        .flat_map(|(a, b)| [format!("({pred} {extra}{a} {b})"), format!("({pred} {extra}{b} {a})")])
        .map(|s| s.replace("  ", " "))
        .collect()
}

/// Errands drawn without repetition: one or two.
fn errands<'a>(rng: &mut Rng, all: &[&'a str]) -> Vec<&'a str> {
    let n = 1 + rng.below(2);
    let mut out: Vec<&str> = Vec::new();
    while out.len() < n {
        let e = rng.pick(all);
        if !out.contains(&e) {
            out.push(e);
        }
    }
    out
}

fn house_problem(rng: &mut Rng, index: usize) -> String {
    let mut init = vec![
        format!("(at robot1 {})", rng.pick(&["kitchen", "hall", "living"])),
        "(empty-handed robot1)".to_string(),
        "(guarded front-door)".into(),
        "(guards house-alarm front-door)".into(),
        "(keypad-in house-alarm hall)".into(),
        "(light-on garden)".into(),
        "(lies honey pantry)".into(),
        "(lies bin kitchen)".into(),
        "(lies book living)".into(),
        "(lies step-ladder closet)".into(),
        format!("(lies tin {})", rng.pick(&["pantry", "closet"])),
    ];
    for (door, a, b) in [
        ("kitchen-door", "hall", "kitchen"),
        ("pantry-door", "kitchen", "pantry"),
        ("living-door", "hall", "living"),
        ("closet-door", "hall", "closet"),
        ("front-door", "hall", "garden"),
    ] {
        init.extend(both("link", &[(a, b)], &format!("{door} ")));
        if door != "front-door" && rng.chance(50) {
            init.push(format!("(door-open {door})"));
        }
    }
    for (room, p) in [("hall", 70), ("kitchen", 70), ("living", 60), ("pantry", 15), ("closet", 20)]
    {
        if rng.chance(p) {
            init.push(format!("(light-on {room})"));
        }
    }
    if rng.chance(85) {
        init.push("(alarm-armed house-alarm)".into());
    }
    if rng.chance(60) {
        init.push("(high tin)".into());
    }
    let jobs = errands(rng, &["honey", "tin", "bin", "book", "wipe"]);
    let mut goal: Vec<String> = Vec::new();
    for j in &jobs {
        goal.push(match *j {
            "honey" => "(lies honey kitchen)".into(),
            "tin" => "(lies tin kitchen)".into(),
            "bin" => "(lies bin garden)".into(),
            "book" => format!("(lies book {})", rng.pick(&["hall", "kitchen"])),
            _ => "(wiped pantry)".into(),
        });
    }
    if rng.chance(15) {
        goal.push(rng.pick(&["(door-open living-door)", "(light-on hall)"]).to_string());
    }
    define(
        "house",
        index,
        &jobs.join(" + "),
        "robot1 - robot hall kitchen pantry living closet garden - room kitchen-door pantry-door living-door closet-door front-door - door house-alarm - alarm honey bin book tin - thing step-ladder - ladder",
        &init,
        &goal,
    )
}

fn workcell_problem(rng: &mut Rng, index: usize) -> String {
    let mut init = vec![
        "(idle ur5)".to_string(),
        "(fixture vise)".into(),
        "(bit drill)".into(),
        "(in-drawer drill tool-drawer)".into(),
        format!("(on gauge {})", rng.pick(&["bench", "out-tray"])),
        "(on bracket in-tray)".into(),
        "(on flange in-tray)".into(),
        format!("(on spacer {})", rng.pick(&["in-tray", "bench"])),
    ];
    if rng.chance(25) {
        init.push("(drawer-open tool-drawer)".into());
    }
    if rng.chance(15) {
        init.push("(handle-turned coolant)".into());
    }
    if rng.chance(30) {
        init.push("(oiled drill)".into());
    }
    let jobs = errands(rng, &["drill-bracket", "drill-flange", "spacer", "gauge"]);
    let mut goal: Vec<String> = Vec::new();
    for j in &jobs {
        match *j {
            "drill-bracket" => {
                goal.extend(["(drilled bracket)".into(), "(on bracket out-tray)".into()])
            }
            "drill-flange" => {
                goal.extend(["(drilled flange)".into(), "(on flange out-tray)".into()])
            }
            "spacer" => goal.push("(on spacer out-tray)".into()),
            _ => goal.push("(in-drawer gauge tool-drawer)".into()),
        }
    }
    if rng.chance(15) {
        goal.push("(drawer-open tool-drawer)".into());
    }
    define(
        "workcell",
        index,
        &jobs.join(" + "),
        "ur5 - arm in-tray out-tray bench vise - spot tool-drawer - drawer coolant - valve bracket flange spacer - part drill gauge - tool",
        &init,
        &goal,
    )
}

fn porters_problem(rng: &mut Rng, index: usize) -> String {
    let mut init = vec![
        format!("(at alba {})", rng.pick(&["lobby", "ward-a"])),
        format!("(at bruno {})", rng.pick(&["lab", "store-room", "lobby"])),
        "(free alba)".to_string(),
        "(free bruno)".into(),
        "(cabinet-in lab-cabinet lab)".into(),
        "(cabinet-in supply-cabinet store-room)".into(),
        "(placed sample1 ward-a)".into(),
        "(stored linen supply-cabinet)".into(),
        "(placed oxygen ward-b)".into(),
        "(bulky oxygen)".into(),
        "(placed trolley store-room)".into(),
        "(labelled linen)".into(),
    ];
    init.extend(both(
        "corridor",
        &[("lobby", "ward-a"), ("lobby", "ward-b"), ("lobby", "lab"), ("lab", "store-room")],
        "",
    ));
    for w in ["ward-a", "ward-b"] {
        if rng.chance(20) {
            init.push(format!("(blinds-up {w})"));
        }
    }
    for c in ["lab-cabinet", "supply-cabinet"] {
        if rng.chance(20) {
            init.push(format!("(cabinet-open {c})"));
        }
    }
    let jobs = errands(rng, &["sample", "linen", "oxygen"]);
    let mut goal: Vec<String> = Vec::new();
    for j in &jobs {
        goal.push(match *j {
            "sample" => "(stored sample1 lab-cabinet)".into(),
            "linen" => format!("(placed linen {})", rng.pick(&["ward-a", "ward-b"])),
            _ => "(placed oxygen lab)".into(),
        });
    }
    if rng.chance(15) {
        goal.push("(blinds-up ward-b)".into());
    }
    define(
        "porters",
        index,
        &jobs.join(" + "),
        "alba bruno - porter lobby ward-a ward-b lab store-room - ward lab-cabinet supply-cabinet - cabinet sample1 linen oxygen - thing trolley - trolley",
        &init,
        &goal,
    )
}

fn garden_problem(rng: &mut Rng, index: usize) -> String {
    let mut init = vec![
        format!("(stands jeeves {})", rng.pick(&["yard", "lawn"])),
        "(unladen jeeves)".to_string(),
        "(indoors shed)".into(),
        "(tap-spot yard)".into(),
        "(hook-at hook1 shed)".into(),
        "(hook-at hook2 shed)".into(),
        "(hangs hedge-shears hook1)".into(),
        "(hangs watering-can hook2)".into(),
        "(can watering-can)".into(),
        "(shears hedge-shears)".into(),
        format!("(lying spade {})", rng.pick(&["yard", "beds"])),
        "(grows roses beds)".into(),
        "(grows fern lawn)".into(),
        "(hedge-at privet hedge-row)".into(),
    ];
    init.extend(both(
        "path",
        &[
            ("shed", "yard"),
            ("yard", "lawn"),
            ("yard", "beds"),
            ("lawn", "hedge-row"),
            ("lawn", "beds"),
        ],
        "",
    ));
    if rng.chance(20) {
        init.push("(shed-door-open)".into());
    }
    if rng.chance(15) {
        init.push("(tap-running)".into());
    }
    let jobs = errands(rng, &["roses", "fern", "privet", "spade"]);
    let mut goal: Vec<String> = Vec::new();
    for j in &jobs {
        goal.push(match *j {
            "roses" => "(watered roses)".into(),
            "fern" => "(watered fern)".into(),
            "privet" => "(trimmed privet)".into(),
            _ => "(lying spade shed)".into(),
        });
    }
    if rng.chance(15) {
        goal.push("(shed-door-open)".into());
    }
    define(
        "garden",
        index,
        &jobs.join(" + "),
        "jeeves - valet shed yard lawn beds hedge-row - spot hedge-shears watering-can spade - gear hook1 hook2 - hook roses fern - plant privet - hedge",
        &init,
        &goal,
    )
}

fn utility_problem(rng: &mut Rng, index: usize) -> String {
    let mut init = vec![
        format!("(droid-in kip {})", rng.pick(&["hallway", "lounge", "bedroom"])),
        "(unburdened kip)".to_string(),
        "(protected garage)".into(),
        "(alarm-in garage-alarm garage)".into(),
        "(charger-in wallbox garage)".into(),
        "(parked hatchback garage)".into(),
        "(washer-in washer1 laundry)".into(),
        "(iron-in iron1 laundry)".into(),
        "(dock-in vac lounge)".into(),
        "(kept shirt bedroom)".into(),
        "(kept towels bedroom)".into(),
        format!("(kept laundry-basket {})", rng.pick(&["bedroom", "hallway"])),
        "(clothing shirt)".into(),
        "(clothing towels)".into(),
    ];
    init.extend(both(
        "adjoins",
        &[
            ("hallway", "laundry"),
            ("hallway", "garage"),
            ("hallway", "bedroom"),
            ("hallway", "lounge"),
        ],
        "",
    ));
    if rng.chance(85) {
        init.push("(alarm-armed garage-alarm)".into());
    }
    if rng.chance(90) {
        init.push("(robot-vacuum-docked vac)".into());
    }
    if rng.chance(10) {
        init.push("(warm iron1)".into());
    }
    let jobs = errands(rng, &["charge", "wash", "iron", "vacuum"]);
    let mut goal: Vec<String> = Vec::new();
    for j in &jobs {
        match *j {
            "charge" => goal.push("(car-charged hatchback)".into()),
            "wash" => goal.extend(["(washed towels)".into(), "(kept towels bedroom)".into()]),
            "iron" => goal.extend(["(ironed shirt)".into(), "(kept shirt bedroom)".into()]),
            _ => goal.push(format!("(vacuumed {})", rng.pick(&["lounge", "bedroom"]))),
        }
    }
    if rng.chance(15) {
        goal.push("(not (alarm-armed garage-alarm))".into());
    }
    define(
        "utility",
        index,
        &jobs.join(" + "),
        "kip - droid hallway laundry garage bedroom lounge - room shirt towels - stuff laundry-basket - basket garage-alarm - alarm wallbox - charger hatchback - car washer1 - washer iron1 - iron vac - vacuum",
        &init,
        &goal,
    )
}

/// `count` distinct tasks of `family` from `seed`, checked against its domain.
pub fn generated_family_tasks(
    family: &Family,
    domain: &Domain,
    count: usize,
    seed: u64,
) -> Vec<(String, Problem)> {
    let mut rng = Rng(seed.max(1) ^ (family.name.len() as u64) << 32);
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    let mut attempts = 0;
    while out.len() < count && attempts < count * 20 {
        attempts += 1;
        let text = (family.problem)(&mut rng, out.len() + 1);
        let body: String = text.lines().skip(2).collect::<Vec<_>>().join("\n");
        if !seen.insert(body) {
            continue;
        }
        match crate::pddl::parse_problem(&text) {
            Ok(p) if crate::pddl::check_problem(domain, &p).is_ok() => {
                let what = text.lines().next().and_then(|l| l.split(": ").nth(1)).unwrap_or("");
                out.push((format!("{}-gen-{} ({what})", family.name, out.len() + 1), p));
            }
            Ok(p) => eprintln!(
                "review: generated {} task does not check: {:?}",
                family.name,
                crate::pddl::check_problem(domain, &p).err()
            ),
            Err(e) => eprintln!("review: generated {} task does not parse: {e}", family.name),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_tasks_are_distinct_deterministic_and_check() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/kitchen/domain.pddl");
        let k = crate::pddl::load_domain(&root).expect("kitchen domain loads");
        let a = generated_kitchen_tasks(&k, 12, 7);
        let b = generated_kitchen_tasks(&k, 12, 7);
        assert_eq!(a.len(), 12);
        let names = |v: &[(String, Problem)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(&a), names(&b));
        // Distinct in what they ask and where things start, not just in their names.
        let texts: BTreeSet<String> = a
            .iter()
            .map(|(_, p)| {
                let mut q = p.clone();
                q.name = b[0].1.name.clone();
                crate::pddl::print_problem(&q)
            })
            .collect();
        assert_eq!(texts.len(), 12, "every generated task is different");
    }

    #[test]
    fn toggle_labels_come_from_the_vocabulary() {
        assert!(is_toggle("open"));
        assert!(is_toggle("tap-closed"));
        assert!(is_toggle("switched-on"));
        assert!(!is_toggle("heated"));
        assert!(!is_toggle("at_item"));
        assert_eq!(atom_pred("(not (open fridge1))"), "open");
        assert_eq!(atom_args("(not (tap-open kitchen-tap))"), "kitchen-tap");
        assert_eq!(
            goal_atoms("(and (open fridge1) (not (tap-open t)) (at_item cup1 dining-table))"),
            vec!["(open fridge1)", "(tap-open t)", "(at_item cup1 dining-table)"]
        );
    }
}
