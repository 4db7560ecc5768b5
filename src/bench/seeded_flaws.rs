//! `cogent bench seeded-flaws`: seed flaws the way Gragera et al. (2023) do (delete one action,
//! one add effect, or one initial fact), keep those that make a solvable task unsolvable, and
//! measure the offline repairer through the hybrid loop; then seed commonsense omissions (a
//! toggled fact such as a door, a tap or a fridge left changed) and measure the reviewer's
//! precision and recall.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Args;

use crate::commonsense::Offline;
use crate::hybrid::approve::ApproveAll;
use crate::hybrid::{self, Branch, Context, Event, Input, Options};
use crate::pddl::patch::{self, Fix};
use crate::pddl::printer::print_atom;
use crate::pddl::{Domain, Effect, InitItem, Problem};
use crate::planner::{self, PlanOptions, Status};
use crate::search::{CancelToken, Limits, SearchConfig};
use crate::validate;

#[derive(Args, Debug, Clone)]
pub struct SeededArgs {
    /// The bundled domains folder.
    #[arg(long, default_value = super::BUNDLED_DOMAINS)]
    pub domains: PathBuf,
    /// The IPC suite (skipped when absent).
    #[arg(long, default_value = super::IPC_SUITE)]
    pub suite: PathBuf,
    /// IPC domains to use (comma-separated); default: all STRIPS-like ones of the suite.
    #[arg(long)]
    pub ipc_domains: Option<String>,
    /// Flaws of each kind tried per task.
    #[arg(long, default_value_t = 3)]
    pub per_kind: usize,
    /// Time limit of each solve that classifies a flawed task, in seconds.
    #[arg(long, default_value_t = 3.0)]
    pub solve_limit: f64,
    /// Budget of each repair, in seconds.
    #[arg(long, default_value_t = 10.0)]
    pub repair_budget: f64,
    /// Write the per-flaw table (tab-separated) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Generated kitchen tasks for the review measurement (besides the bundled ones).
    #[arg(long, default_value_t = 40)]
    pub review_tasks: usize,
    /// Generated tasks per domain family of `domains/families/` (house, workcell, porters,
    /// garden, utility) for the review measurement, besides their problem files.
    #[arg(long, default_value_t = 20)]
    pub family_tasks: usize,
    /// Seed of the task generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the per-case review table (tab-separated) here.
    #[arg(long)]
    pub review_out: Option<PathBuf>,
    /// Only the review measurement (skip the seeded flaws).
    #[arg(long)]
    pub review_only: bool,
}

/// A seeded flaw.
#[derive(Clone, Debug)]
enum Flaw {
    RemovedAction { action: String },
    DroppedEffect { action: String, literal: String },
    MissingInitFact { atom: String },
}

impl Flaw {
    fn kind(&self) -> &'static str {
        match self {
            Flaw::RemovedAction { .. } => "delete-action",
            Flaw::DroppedEffect { .. } => "delete-effect",
            Flaw::MissingInitFact { .. } => "delete-init",
        }
    }
    fn describe(&self) -> String {
        match self {
            Flaw::RemovedAction { action } => format!("-action {action}"),
            Flaw::DroppedEffect { action, literal } => format!("-effect {literal} of {action}"),
            Flaw::MissingInitFact { atom } => format!("-init {atom}"),
        }
    }
}

/// The add effects not under `forall` or `when`: the ones a flaw may drop.
fn top_adds(e: &Effect) -> Vec<crate::pddl::Atom> {
    e.literals().into_iter().filter(|l| l.positive && l.top_level).map(|l| l.atom.clone()).collect()
}

/// `e` without the add effect `atom` wherever [`top_adds`] finds it.
fn remove_add(e: &Effect, atom: &crate::pddl::Atom) -> Effect {
    match e {
        Effect::And(v) => Effect::And(
            v.iter()
                .filter(|x| !matches!(x, Effect::Add(a) if a == atom))
                .map(|x| remove_add(x, atom))
                .collect(),
        ),
        Effect::Add(a) if a == atom => Effect::And(Vec::new()),
        other => other.clone(),
    }
}

/// Every k-th element so that at most `n` are taken, deterministically spread.
fn spread<T: Clone>(v: &[T], n: usize) -> Vec<T> {
    if v.len() <= n {
        return v.to_vec();
    }
    let step = v.len() as f64 / n as f64;
    (0..n).map(|i| v[(i as f64 * step) as usize].clone()).collect()
}

fn flaws_of(domain: &Domain, problem: &Problem, per_kind: usize) -> Vec<(Flaw, Domain, Problem)> {
    let mut out = Vec::new();
    let actions: Vec<_> = domain.actions.iter().filter(|a| !a.internal).collect();
    for a in spread(&actions, per_kind) {
        let mut d = domain.clone();
        d.actions.retain(|x| x.name != a.name);
        out.push((Flaw::RemovedAction { action: a.name.text.clone() }, d, problem.clone()));
    }
    let mut effects = Vec::new();
    for a in &actions {
        for atom in top_adds(&a.effect) {
            effects.push((a.name.text.clone(), atom));
        }
    }
    for (name, atom) in spread(&effects, per_kind) {
        let mut d = domain.clone();
        if let Some(x) = d.actions.iter_mut().find(|x| x.name.as_str() == name) {
            x.effect = remove_add(&x.effect, &atom);
        }
        out.push((
            Flaw::DroppedEffect { action: name, literal: print_atom(&atom) },
            d,
            problem.clone(),
        ));
    }
    let init: Vec<_> = problem.init_atoms().cloned().collect();
    for atom in spread(&init, per_kind) {
        let mut p = problem.clone();
        p.init.retain(|i| !matches!(i, InitItem::Atom(a) if *a == atom));
        out.push((Flaw::MissingInitFact { atom: print_atom(&atom) }, domain.clone(), p));
    }
    out
}

fn solve_status(d: &Domain, p: &Problem, limit: f64) -> Option<Status> {
    let opts = PlanOptions { search: SearchConfig::default(), ..Default::default() }
        .with_time_limit(limit);
    planner::plan(d, p, &opts, &CancelToken::new(), &mut |_| {}).ok().map(|r| r.status)
}

/// Does the repair put back exactly what was deleted?
fn restores(flaw: &Flaw, original: &Domain, fixes: &[Fix]) -> bool {
    match flaw {
        Flaw::DroppedEffect { action, literal } => fixes.iter().any(|f| matches!(f, Fix::AddEffect { action: a, literal: l } if a == action && l.split_whitespace().collect::<Vec<_>>() == literal.split_whitespace().collect::<Vec<_>>())),
        Flaw::MissingInitFact { atom } => fixes.iter().any(|f| matches!(f, Fix::AddInitFact { atom: a } if a == atom)),
        Flaw::RemovedAction { action } => {
            let Some(orig) = original.action(action) else { return false };
            let want: BTreeSet<String> = top_adds(&orig.effect).iter().map(|a| a.predicate.text.clone()).collect();
            fixes.iter().any(|f| match f {
                Fix::AddAction { effect, .. } => crate::pddl::parse_effect(effect)
                    .map(|e| top_adds(&e).iter().map(|a| a.predicate.text.clone()).collect::<BTreeSet<_>>() == want)
                    .unwrap_or(false),
                _ => false,
            })
        }
    }
}

/// For a deleted action that the repair replaced with a new one: the share of the deleted
/// action's precondition literals (by predicate and sign) that the new action requires, and
/// the share of the new action's that the deleted one required (recall, precision).
fn precondition_overlap(flaw: &Flaw, original: &Domain, fixes: &[Fix]) -> Option<(f64, f64)> {
    let Flaw::RemovedAction { action } = flaw else { return None };
    let orig = original.action(action)?;
    let added = fixes.iter().find_map(|f| match f {
        Fix::AddAction { precondition, .. } => crate::pddl::parse_condition(precondition).ok(),
        _ => None,
    })?;
    fn lits(c: &crate::pddl::Condition, pos: bool, out: &mut BTreeSet<(bool, String)>) {
        use crate::pddl::Condition as C;
        match c {
            C::And(v) => v.iter().for_each(|x| lits(x, pos, out)),
            C::Not(b) => lits(b, !pos, out),
            C::Atom(a) => {
                out.insert((pos, a.predicate.text.clone()));
            }
            _ => {}
        }
    }
    let (mut want, mut got) = (BTreeSet::new(), BTreeSet::new());
    lits(&orig.precondition, true, &mut want);
    lits(&added, true, &mut got);
    let common = want.intersection(&got).count() as f64;
    let share = |n: usize| if n == 0 { 1.0 } else { common / n as f64 };
    Some((share(want.len()), share(got.len())))
}

struct Source {
    name: String,
    domain: Domain,
    problem: Problem,
}

fn sources(args: &SeededArgs) -> anyhow::Result<Vec<Source>> {
    let mut out = Vec::new();
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&args.domains)
        .with_context(|| format!("reading {}", args.domains.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("domain.pddl").exists() && p.join("problem.pddl").exists())
        .collect();
    dirs.sort();
    for d in dirs {
        let name = d.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        if name.ends_with("-flawed") || name.ends_with("-large") {
            continue;
        }
        if let Ok((domain, problem)) =
            crate::pddl::load_files(&d.join("domain.pddl"), &d.join("problem.pddl"))
        {
            out.push(Source { name, domain, problem });
        }
    }
    if args.suite.exists() {
        let wanted: Vec<String> = match &args.ipc_domains {
            Some(s) => s.split(',').map(|x| x.trim().to_string()).collect(),
            None => [
                "blocks",
                "gripper",
                "logistics00",
                "depot",
                "driverlog",
                "miconic",
                "rovers",
                "satellite",
                "zenotravel",
                "storage",
                "tpp",
                "visitall-opt11-strips",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        };
        let refs =
            super::planner::read_reference(&args.suite.join("reference.tsv")).unwrap_or_default();
        for w in wanted {
            let Some(r) = refs.iter().find(|r| r.domain == w) else { continue };
            let dir = args.suite.join(&r.domain);
            if let Ok((domain, problem)) =
                crate::pddl::load_files(&dir.join(&r.domain_file), &dir.join(&r.problem))
            {
                out.push(Source { name: format!("{}/{}", r.domain, r.problem), domain, problem });
            }
        }
    } else {
        eprintln!("note: {} not found; only the bundled domains are used", args.suite.display());
    }
    Ok(out)
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

pub fn run(args: SeededArgs) -> anyhow::Result<i32> {
    let srcs = sources(&args)?;
    let mut table =
        String::from("source\tflaw\tkind\trepaired\trestores\tvalid_offered\trepair_s\tfix\n");
    let mut n = 0usize;
    let (mut repaired, mut exact, mut invalid_offered) = (0usize, 0usize, 0usize);
    let mut times = Vec::new();
    let mut overlaps: Vec<(f64, f64)> = Vec::new();
    let mut per_kind: std::collections::BTreeMap<&str, (usize, usize, usize)> = Default::default();
    let options = Options {
        limits: Limits { time: Some(Duration::from_secs_f64(args.solve_limit)), nodes: None },
        search: SearchConfig::default(),
        ..Options::default()
    };
    let mut provider = Offline::new();
    provider.repair.budget = Duration::from_secs_f64(args.repair_budget);
    for s in srcs.iter().filter(|_| !args.review_only) {
        if solve_status(&s.domain, &s.problem, args.solve_limit) != Some(Status::Solved) {
            eprintln!("{}: not solved within the limit; skipped", s.name);
            continue;
        }
        for (flaw, d, p) in flaws_of(&s.domain, &s.problem, args.per_kind) {
            if solve_status(&d, &p, args.solve_limit) != Some(Status::Unsolvable) {
                continue;
            }
            n += 1;
            let input = Input { domain: d.clone(), problem: p.clone(), label: s.name.clone() };
            let mut approver = ApproveAll;
            let mut sink = |_: &Event| {};
            let mut ctx = Context {
                provider: &provider,
                cache: None,
                approver: &mut approver,
                events: &mut sink,
                cancel: CancelToken::new(),
                memory: hybrid::Memory::default(),
            };
            let t = Instant::now();
            let out = hybrid::get_plan(&input, &options, &mut ctx);
            let secs = t.elapsed().as_secs_f64();
            times.push(secs);
            let (ok, fixes) = match &out {
                Ok(o) => (
                    o.branch == Branch::Repaired && o.validated,
                    o.fixes.first().map(|f| f.fixes.fixes.clone()).unwrap_or_default(),
                ),
                Err(_) => (false, Vec::new()),
            };
            // Every offered fix must give a plan that validates on the patched task.
            let mut offered_valid = true;
            if let Ok(o) = &out {
                for prop in o.fixes.iter().filter(|f| f.resolves) {
                    let valid = patch::apply(&d, &p, &prop.fixes)
                        .ok()
                        .map(|(d2, p2)| validate::validate(&d2, &p2, &prop.plan).valid);
                    if valid != Some(true) {
                        offered_valid = false;
                        invalid_offered += 1;
                    }
                }
            }
            let is_exact = ok && restores(&flaw, &s.domain, &fixes);
            if ok {
                if let Some(o) = precondition_overlap(&flaw, &s.domain, &fixes) {
                    overlaps.push(o);
                }
            }
            repaired += usize::from(ok);
            exact += usize::from(is_exact);
            let e = per_kind.entry(flaw.kind()).or_default();
            e.0 += 1;
            e.1 += usize::from(ok);
            e.2 += usize::from(is_exact);
            let fix_text = fixes.iter().map(Fix::summary).collect::<Vec<_>>().join("; ");
            let _ = writeln!(
                table,
                "{}\t{}\t{}\t{ok}\t{is_exact}\t{offered_valid}\t{secs:.3}\t{fix_text}",
                s.name,
                flaw.describe(),
                flaw.kind()
            );
            eprintln!(
                "{} {}: {}{}",
                s.name,
                flaw.describe(),
                if ok { "repaired" } else { "NOT repaired" },
                if is_exact { " (exact)" } else { "" }
            );
        }
    }
    let pct = |a: usize, b: usize| if b == 0 { f64::NAN } else { 100.0 * a as f64 / b as f64 };
    let mut summary = String::new();
    if !args.review_only {
        let _ = writeln!(
            summary,
            "\nseeded flaws that made a solvable task unsolvable: {n} (from {} tasks)",
            srcs.len()
        );
        let _ = writeln!(
            summary,
            "repaired (patched task solvable, plan validates): {repaired}/{n} = {:.1}%",
            pct(repaired, n)
        );
        let _ = writeln!(
            summary,
            "repair restores the deleted element: {exact}/{n} = {:.1}%",
            pct(exact, n)
        );
        let _ = writeln!(summary, "invalid fixes offered: {invalid_offered}");
        let _ = writeln!(summary, "median repair time: {:.3} s", median(times));
        for (k, (t, r, e)) in &per_kind {
            let _ = writeln!(summary, "  {k}: {r}/{t} repaired ({:.0}%), {e} exact", pct(*r, *t));
        }
        if !overlaps.is_empty() {
            let _ = writeln!(
                summary,
                "  delete-action repaired with a new action ({}): median {:.0}% of the deleted action's preconditions required again, median {:.0}% of the new action's were the deleted one's",
                overlaps.len(),
                100.0 * median(overlaps.iter().map(|o| o.0).collect()),
                100.0 * median(overlaps.iter().map(|o| o.1).collect())
            );
        }
        if let Some(out) = &args.out {
            std::fs::write(out, &table)?;
            let _ = writeln!(summary, "table written to {}", out.display());
        } else {
            print!("{table}");
        }
    }
    let mut review =
        super::seeded_review::review_benchmark(&args.domains, args.review_tasks, args.seed)?;
    let families =
        super::seeded_review::family_benchmark(&args.domains, args.family_tasks, args.seed)?;
    review.cases.extend(families.cases);
    review.skipped.extend(families.skipped);
    let _ = writeln!(summary);
    let (tp, fp, fneg) = review.totals();
    let _ = writeln!(
        summary,
        "reviewer, all: {} cases: TP {tp}, FP {fp}, FN {fneg}; precision {:.1}%, recall {:.1}%; median review {:.3} s",
        review.cases.len(),
        pct(tp, tp + fp),
        pct(tp, tp + fneg),
        median(review.cases.iter().map(|c| c.secs).collect())
    );
    for (family, cases, tp, fp, fneg) in review.per_family() {
        let with_truth =
            review.cases.iter().filter(|c| c.family == family && !c.truth.is_empty()).count();
        let shape = super::seeded_review::FAMILIES
            .iter()
            .find(|f| f.name == family)
            .map(|f| format!(" [{}]", f.shape))
            .unwrap_or_default();
        let _ = writeln!(
            summary,
            "reviewer, {family}{shape}: {cases} cases ({with_truth} with seeded omissions): TP {tp}, FP {fp}, FN {fneg}; precision {:.1}%, recall {:.1}%",
            pct(tp, tp + fp),
            pct(tp, tp + fneg),
        );
    }
    if !review.skipped.is_empty() {
        let _ = writeln!(
            summary,
            "review tasks skipped (no optimal plan within the limit): {}",
            review.skipped.join(", ")
        );
    }
    if let Some(out) = &args.review_out {
        std::fs::write(out, review.table())?;
        let _ = writeln!(summary, "review table written to {}", out.display());
    }
    print!("{summary}");
    Ok(0)
}
