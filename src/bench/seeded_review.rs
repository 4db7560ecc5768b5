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

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    pub fn totals(&self) -> (usize, usize, usize) {
        self.cases.iter().fold((0, 0, 0), |(a, b, c), x| (a + x.tp(), b + x.fp(), c + x.fneg()))
    }

    /// Tab-separated, one row per case.
    pub fn table(&self) -> String {
        let mut t =
            String::from("source\tvariant\tplan_len\ttruth\tflagged\ttp\tfp\tfn\treview_s\n");
        for c in &self.cases {
            let join = |s: &BTreeSet<String>| s.iter().cloned().collect::<Vec<_>>().join(" ");
            let _ = writeln!(
                t,
                "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.3}",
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
fn variants_of(domain: &Domain, problem: &Problem, limit: f64) -> Vec<(&'static str, Problem)> {
    let Some(r) = optimal(domain, problem, limit) else { return Vec::new() };
    let (changed, added) = changed_toggles(domain, problem, &r);
    let mut out = vec![("as-written", problem.clone())];
    if changed.is_empty() {
        return out;
    }
    let fixes =
        patch::FixSet::new(changed.iter().map(|t| Fix::AddGoal { literal: t.clone() }).collect());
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

/// Toggle facts the plan deleted and added that the goal does not mention.
fn changed_toggles(
    domain: &Domain,
    problem: &Problem,
    r: &planner::PlanReport,
) -> (Vec<String>, Vec<String>) {
    let init: BTreeSet<String> =
        validate::initial_state(domain, problem).unwrap_or_default().into_iter().collect();
    let fin: BTreeSet<String> =
        r.validation.as_ref().map(|v| v.final_state.iter().cloned().collect()).unwrap_or_default();
    // What the goal asks for is never an omission (the beer must end open), and neither is the
    // other half of a toggle the goal sets (a fridge the goal wants open cannot end closed).
    let goal_text = crate::pddl::printer::print_condition(&problem.goal);
    let goal_toggles: BTreeSet<String> = goal_atoms(&goal_text)
        .into_iter()
        .filter(|a| is_toggle(&atom_pred(a)))
        .map(|a| atom_args(&a))
        .collect();
    let in_goal =
        |a: &String| goal_text.contains(a.as_str()) || goal_toggles.contains(&atom_args(a));
    let changed = init
        .difference(&fin)
        .filter(|a| is_toggle(&atom_pred(a)) && !in_goal(a))
        .cloned()
        .collect();
    let added = fin
        .difference(&init)
        .filter(|a| is_toggle(&atom_pred(a)) && !in_goal(a))
        .cloned()
        .collect();
    (changed, added)
}

/// Solves one case optimally, labels it, and runs the reviewer on the plan.
fn review_case(
    source: &str,
    variant: &'static str,
    domain: &Domain,
    problem: &Problem,
    limit: f64,
    opts: &ReviewOptions,
) -> Option<ReviewCase> {
    let r = optimal(domain, problem, limit)?;
    let (changed, added) = changed_toggles(domain, problem, &r);
    let truth: BTreeSet<String> =
        changed.iter().cloned().chain(added.iter().map(|a| format!("(not {a})"))).collect();
    let t = Instant::now();
    let effects =
        side_effects(domain, problem, &r.plan, opts, &CancelToken::new()).unwrap_or_default();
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
struct Rng(u64);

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
    let opts = ReviewOptions::default();
    let limit = 5.0;
    let mut tasks = bundled(domains)?;
    let kitchen = domains.join("kitchen").join("domain.pddl");
    if generated > 0 {
        match crate::pddl::load_domain(&kitchen) {
            Ok(k) => {
                for (name, p) in generated_kitchen_tasks(&k, generated, seed) {
                    tasks.push((name, k.clone(), p));
                }
            }
            Err(e) => eprintln!("review: no generated tasks ({}): {e}", kitchen.display()),
        }
    }
    let mut result = ReviewResult::default();
    for (name, d, p) in &tasks {
        let variants = variants_of(d, p, limit);
        if variants.is_empty() {
            result.skipped.push(name.clone());
            continue;
        }
        for (variant, pv) in variants {
            if let Some(c) = review_case(name, variant, d, &pv, limit, &opts) {
                result.cases.push(c);
            }
        }
    }
    Ok(result)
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
