//! Hardening: a fuzz smoke over every external-input entry point (seeded mutations of
//! the committed fuzz corpora and `domains/`), the crash regressions found by `cargo fuzz`
//! (`tests/regressions/<target>/*`), the approval property (no operator decision sequence lets
//! an unapproved plan or fix into a cache), and the secrets table (no written byte holds a key).

use std::collections::BTreeSet;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use cogent::cache::{Cache, PlanSource};
use cogent::commonsense::Offline;
use cogent::hybrid::signature::{domain_fingerprint, problem_signature};
use cogent::hybrid::PatchProposal;
use cogent::hybrid::{self, Approver, Branch, Context, Decision, Event, Feedback, Input, Options};
use cogent::llm::reply::{
    parse_reply, FixedPlanReply, GapAnalysisReply, ParseGoalReply, Reply, ReviewReply,
    SubgoalsReply,
};
use cogent::pddl::patch::{self, Fix, FixSet};
use cogent::pddl::{Domain, Plan, Problem};
use cogent::search::CancelToken;
use cogent::validate::{parse_plan, validate};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

// ---------------------------------------------------------------------------------------------
// A small deterministic PRNG (SplitMix64): the same seed gives the same inputs on every machine.

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
    fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
}

// ---------------------------------------------------------------------------------------------
// Fuzz smoke: inputs.

fn read_dir_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return out };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_file() {
            if let Ok(bytes) = std::fs::read(&p) {
                out.push((p.display().to_string(), bytes));
            }
        }
    }
    out
}

/// The committed corpus of a fuzz target plus its regression files.
fn seeds(target: &str) -> Vec<(String, Vec<u8>)> {
    let mut s = read_dir_files(&root().join("fuzz/corpus").join(target));
    s.extend(read_dir_files(&root().join("tests/regressions").join(target)));
    s
}

const TOKENS: &[&[u8]] = &[
    b"(",
    b")",
    b"(and ",
    b"(not ",
    b"(or ",
    b"(forall (?x - t) ",
    b"(exists (?x) ",
    b"(when ",
    b"?x",
    b" - ",
    b"object",
    b"either",
    b":types",
    b":predicates",
    b":action",
    b":parameters",
    b":precondition",
    b":effect",
    b":init",
    b":goal",
    b":objects",
    b":constants",
    b":requirements",
    b":functions",
    b"(increase (total-cost) ",
    b"(= ",
    b":metric minimize",
    b"(preference p ",
    b"99999999999999999999999999",
    b"-9223372036854775808",
    b"1e309",
    b"0.5",
    b"\"",
    b"\\",
    b"{",
    b"}",
    b"[",
    b"]",
    b":",
    b",",
    b"null",
    b"true",
    b"\"kind\"",
    b"\"add-action\"",
    b"\"version\"",
    b"\"fixes\"",
    b"\"plan\"",
    b"\"feedback\"",
    b"\"literal\"",
    b"\n",
    b";",
    b"\0",
    b"\xff",
    b"\xc3",
    b"\xe2\x82",
    b"\xf0\x9f\x98\x80",
    b"```json\n",
    b"```",
];

/// One mutation of `input` (byte flips, truncations, paren insertions/deletions, token splices,
/// deep nesting, huge numbers, invalid UTF-8, duplication).
fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut v = input.to_vec();
    let rounds = 1 + rng.below(4);
    for _ in 0..rounds {
        let len = v.len();
        match rng.below(11) {
            0 if len > 0 => {
                let i = rng.below(len);
                v[i] ^= 1 << rng.below(8);
            }
            1 => v.truncate(rng.below(len + 1)),
            2 => {
                let i = rng.below(len + 1);
                v.insert(i, if rng.chance(50) { b'(' } else { b')' });
            }
            3 if len > 0 => {
                // Delete a paren (or any byte).
                let parens: Vec<usize> = v
                    .iter()
                    .enumerate()
                    .filter(|(_, b)| **b == b'(' || **b == b')')
                    .map(|(i, _)| i)
                    .collect();
                let i = if parens.is_empty() {
                    rng.below(len)
                } else {
                    parens[rng.below(parens.len())]
                };
                v.remove(i);
            }
            4 => {
                let i = rng.below(len + 1);
                let t = TOKENS[rng.below(TOKENS.len())];
                v.splice(i..i, t.iter().copied());
            }
            5 => {
                // Deep nesting around a slice (or the whole input).
                let depth = [64, 512, 5_000, 50_000][rng.below(4)];
                let (open, close) = if rng.chance(50) { (b'(', b')') } else { (b'[', b']') };
                let i = rng.below(len + 1);
                let mut nest = vec![open; depth];
                if rng.chance(70) {
                    nest.extend(std::iter::repeat_n(close, depth));
                }
                v.splice(i..i, nest);
            }
            6 => {
                let i = rng.below(len + 1);
                let n = [
                    "18446744073709551616",
                    "-99999999999999999999",
                    "1e999",
                    "340282366920938463463374607431768211457",
                ][rng.below(4)];
                v.splice(i..i, n.bytes());
            }
            7 if len > 0 => {
                let i = rng.below(len);
                v[i] = [0xff, 0xfe, 0xc0, 0x80, 0xed][rng.below(5)];
            }
            8 if len > 1 => {
                // Duplicate a slice.
                let a = rng.below(len);
                let b = (a + 1 + rng.below(256)).min(len);
                let piece = v[a..b].to_vec();
                let i = rng.below(len + 1);
                v.splice(i..i, piece);
            }
            9 if len > 1 => {
                // Delete a slice.
                let a = rng.below(len);
                let b = (a + 1 + rng.below(64)).min(len);
                v.drain(a..b);
            }
            _ => {
                let i = rng.below(len + 1);
                v.insert(i, rng.next() as u8);
            }
        }
    }
    v
}

/// Runs `f` on every seed and on `n` seeded mutations; panics naming every input that panicked
/// (written under the target dir so it can be copied into `tests/regressions/`).
fn smoke(target: &str, extra: Vec<(String, Vec<u8>)>, n: usize, seed: u64, f: impl Fn(&[u8])) {
    let mut base = seeds(target);
    base.extend(extra);
    assert!(!base.is_empty(), "no seeds for {target}");
    // `COGENT_FUZZ_SMOKE_SCALE=K` runs K times as many mutations (a longer local hunt).
    let scale: usize =
        std::env::var("COGENT_FUZZ_SMOKE_SCALE").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let n = n * scale.max(1);
    let mut rng = Rng(seed);
    let mut failures = Vec::new();
    let mut run = |name: String, input: Vec<u8>| {
        if catch_unwind(AssertUnwindSafe(|| f(&input))).is_err() {
            let dir = std::env::temp_dir().join("cogent-hardening-crashes").join(target);
            let _ = std::fs::create_dir_all(&dir);
            let file = dir.join(format!("crash-{}", failures.len()));
            let _ = std::fs::write(&file, &input);
            failures.push(format!("{name} (saved as {})", file.display()));
        }
    };
    for (name, bytes) in &base {
        run(name.clone(), bytes.clone());
    }
    for i in 0..n {
        let (name, bytes) = &base[rng.below(base.len())];
        let mut m = mutate(&mut rng, bytes);
        if rng.chance(10) {
            let (_, other) = &base[rng.below(base.len())];
            let cut = rng.below(m.len() + 1);
            m.truncate(cut);
            m.extend_from_slice(&other[rng.below(other.len() + 1)..]);
        }
        run(format!("mutation {i} of {name}"), m);
    }
    assert!(
        failures.is_empty(),
        "{target}: {} input(s) panicked:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

fn domain_files() -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(root().join("domains")) else { return out };
    let mut dirs: Vec<PathBuf> =
        entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()).collect();
    dirs.sort();
    for d in dirs {
        out.extend(read_dir_files(&d).into_iter().filter(|(n, _)| n.ends_with(".pddl")));
    }
    out.extend(read_dir_files(&root().join("tests/pddl")));
    out.extend(read_dir_files(&root().join("tests/pddl/bad")));
    out
}

fn task(dir: &str, problem: &str) -> (Domain, Problem) {
    let d = root().join("domains").join(dir);
    cogent::pddl::load_files(&d.join("domain.pddl"), &d.join(problem)).expect("bundled task loads")
}

/// The PDDL target's body (same split as `fuzz/fuzz_targets/pddl.rs`).
fn pddl_entry(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let (dom, prob) = text.split_once('\0').unwrap_or((&text, ""));
    let domain = cogent::pddl::parse_domain(dom);
    let problem = cogent::pddl::parse_problem(if prob.is_empty() { dom } else { prob });
    if let Ok(d) = &domain {
        let _ = cogent::pddl::check_domain(d);
        let _ = cogent::pddl::print_domain(d);
        if let Ok(p) = &problem {
            let _ = cogent::pddl::check_problem(d, p);
            let _ = cogent::pddl::print_problem(p);
        }
    }
}

#[test]
fn fuzz_smoke_pddl_parser_and_checker() {
    // The seeds must be meaningful: every corpus file parses and checks.
    for (name, bytes) in seeds("pddl").iter().filter(|(n, _)| n.contains("fuzz/corpus")) {
        let text = String::from_utf8_lossy(bytes);
        let (d, p) = text.split_once('\0').expect("corpus files are domain NUL problem");
        let d = cogent::pddl::parse_domain(d).unwrap_or_else(|e| panic!("{name}: {e:?}"));
        let p = cogent::pddl::parse_problem(p).unwrap_or_else(|e| panic!("{name}: {e:?}"));
        assert!(cogent::pddl::check_problem(&d, &p).is_ok(), "{name}");
    }
    smoke("pddl", domain_files(), 3000, 0xC06E_0001, pddl_entry);
}

#[test]
fn fuzz_smoke_plan_reader_and_validator() {
    let tasks = [task("beer", "problem.pddl"), task("microwave", "problem.pddl")];
    let mut valid = 0;
    for (_, bytes) in seeds("plan") {
        let steps = parse_plan(&String::from_utf8_lossy(&bytes)).expect("corpus plans parse");
        valid += tasks.iter().filter(|(d, p)| validate(d, p, &steps).valid).count();
    }
    assert!(valid >= 2, "some corpus plans validate against the bundled tasks");
    smoke("plan", Vec::new(), 4000, 0xC06E_0002, |data| {
        let text = String::from_utf8_lossy(data);
        if let Ok(steps) = parse_plan(&text) {
            for (d, p) in &tasks {
                let _ = validate(d, p, &steps);
            }
        }
    });
}

#[test]
fn fuzz_smoke_fix_reader_and_applier() {
    let tasks = [task("microwave-flawed", "problem.pddl"), task("beer", "problem.pddl")];
    for (name, bytes) in seeds("patch").iter().filter(|(n, _)| n.contains("fuzz/corpus")) {
        let text = std::str::from_utf8(bytes).expect("utf-8");
        serde_json::from_str::<FixSet>(text).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    smoke("patch", Vec::new(), 4000, 0xC06E_0003, |data| {
        let Ok(text) = std::str::from_utf8(data) else { return };
        let Ok(fixes) = serde_json::from_str::<FixSet>(text) else { return };
        for f in &fixes.fixes {
            let _ = f.summary();
        }
        for (d, p) in &tasks {
            if let Ok((d2, p2)) = patch::apply(d, p, &fixes) {
                let _ = patch::diff((d, p), (&d2, &p2));
            }
        }
    });
}

fn reply_one<T: Reply>(text: &str) -> Option<T> {
    let r = parse_reply::<T>(text).ok()?;
    let _ = r.validate();
    Some(r)
}

fn reply_entry(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let _ = reply_one::<ReviewReply>(&text);
    if let Some(r) = reply_one::<FixedPlanReply>(&text) {
        let _ = r.plan();
    }
    if let Some(r) = reply_one::<GapAnalysisReply>(&text) {
        if r.needs_follow_up() {
            let _ = r.follow_up_prompt();
        }
    }
    let _ = reply_one::<ParseGoalReply>(&text);
    let _ = reply_one::<SubgoalsReply>(&text);
    let _ = cogent::llm::reply::normalize_step(&text);
    let _ = cogent::llm::reply::is_pddl_literal(&text);
    let _ = cogent::session::redact(&text);
}

#[test]
fn fuzz_smoke_llm_reply_parsers() {
    // Every corpus reply parses as at least one reply type.
    for (name, bytes) in seeds("reply").iter().filter(|(n, _)| n.contains("fuzz/corpus")) {
        let t = String::from_utf8_lossy(bytes);
        let any = reply_one::<ReviewReply>(&t).is_some()
            || reply_one::<FixedPlanReply>(&t).is_some()
            || reply_one::<GapAnalysisReply>(&t).is_some()
            || reply_one::<ParseGoalReply>(&t).is_some()
            || reply_one::<SubgoalsReply>(&t).is_some();
        assert!(any, "{name} parses as some reply");
    }
    smoke("reply", Vec::new(), 5000, 0xC06E_0004, reply_entry);
}

#[test]
fn fuzz_smoke_session_reader() {
    let full = seeds("session").into_iter().find(|(n, _)| n.ends_with("beer.jsonl")).expect("seed");
    let s = cogent::session::reader::parse_session("beer.jsonl".as_ref(), &full.1)
        .expect("seed parses");
    assert_eq!(s.truncated, None);
    assert!(!s.records.is_empty());
    smoke("session", Vec::new(), 5000, 0xC06E_0005, |data| {
        let _ = cogent::session::reader::parse_session("fuzz.jsonl".as_ref(), data);
    });
}

// ---------------------------------------------------------------------------------------------
// Approval property.

/// What the random operator answered, across all runs sharing one cache.
#[derive(Default)]
struct Ledger {
    /// (signature, plan) pairs approved through `Approver::plan` (Accept or Edit: the loop
    /// treats any non-reject answer to a plan as consent).
    plans: BTreeSet<(String, Vec<String>)>,
    /// (signature, literal) of feedback accepted, or the literal an edit replaced it with.
    feedback: BTreeSet<(String, String)>,
    /// (signature, fixes JSON) of patches approved (any non-reject answer).
    patches: BTreeSet<(String, String)>,
    /// Every decision, for the failure message.
    log: Vec<String>,
}

/// An operator that answers from a seeded RNG and writes every answer into the ledger.
struct RandomOperator<'l> {
    rng: Rng,
    sig: String,
    ledger: &'l mut Ledger,
    /// Literals an edit may substitute (valid for the task, plus one that is not).
    edits: Vec<String>,
}

impl RandomOperator<'_> {
    fn pick(&mut self, allow_edit: bool) -> Decision {
        match self.rng.below(if allow_edit { 3 } else { 2 }) {
            0 => Decision::Accept,
            1 => Decision::Reject,
            _ => Decision::Edit {
                literal: self.edits[self.rng.below(self.edits.len())].clone(),
                weight: if self.rng.chance(50) { None } else { Some(1 + self.rng.below(9) as i64) },
            },
        }
    }
}

impl Approver for RandomOperator<'_> {
    fn feedback(&mut self, feedback: &Feedback, _original: &Plan, _fixed: &Plan) -> Decision {
        let d = self.pick(true);
        self.ledger.log.push(format!("feedback {} -> {d:?}", feedback.literal));
        match &d {
            Decision::Accept => {
                self.ledger.feedback.insert((self.sig.clone(), feedback.literal.clone()));
            }
            Decision::Edit { literal, .. } => {
                self.ledger.feedback.insert((self.sig.clone(), literal.clone()));
            }
            Decision::Reject => {}
        }
        d
    }
    fn patch(&mut self, patch: &PatchProposal) -> Decision {
        // An edit is only meaningful for feedback; half the time it is sent anyway.
        let edit = self.rng.chance(50);
        let d = self.pick(edit);
        self.ledger.log.push(format!(
            "patch {} -> {d:?}",
            serde_json::to_string(&patch.fixes).unwrap_or_default()
        ));
        if d != Decision::Reject {
            let key = serde_json::to_string(&patch.fixes).unwrap_or_default();
            self.ledger.patches.insert((self.sig.clone(), key));
        }
        d
    }
    fn plan(&mut self, plan: &Plan, branch: Branch) -> Decision {
        let edit = self.rng.chance(50);
        let d = self.pick(edit);
        self.ledger.log.push(format!("plan ({branch}) {} steps -> {d:?}", plan.len()));
        if d != Decision::Reject {
            self.ledger.plans.insert((self.sig.clone(), plan.lines()));
        }
        d
    }
    fn who(&self) -> String {
        "test:random-operator".into()
    }
}

struct Task {
    name: String,
    input: Input,
    sig: String,
    fp: String,
    edits: Vec<String>,
}

fn tasks_for_property() -> Vec<Task> {
    let edits = |extra: &[&str]| {
        let mut v: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        v.push("(no-such-predicate nowhere)".into());
        v
    };
    [
        ("beer", edits(&["(fridge-closed)", "(not (fridge-open))"])),
        ("microwave-flawed", edits(&[])),
        ("microwave", edits(&["(door-closed microwave1)", "(not (door-open microwave1))"])),
        ("glass-of-water", edits(&["(tap-closed kitchen-tap)"])),
        ("tidy-table", edits(&[])),
    ]
    .into_iter()
    .map(|(name, edits)| {
        let (domain, problem) = task(name, "problem.pddl");
        let sig = problem_signature(&problem);
        let fp = domain_fingerprint(&domain);
        Task {
            name: name.into(),
            input: Input { domain, problem, label: name.into() },
            sig,
            fp,
            edits,
        }
    })
    .collect()
}

/// Does `plan` validate on `(d, p)` with `extra` literals as hard goals?
fn validates_with(d: &Domain, p: &Problem, plan: &Plan, extra: &[String]) -> bool {
    let fixes = FixSet::new(extra.iter().map(|l| Fix::AddGoal { literal: l.clone() }).collect());
    let Ok((d2, p2)) = patch::apply(d, p, &fixes) else { return false };
    validate(&d2, &p2, plan).valid
}

/// Checks every cache entry against the ledger; returns the violations.
fn audit(cache: &Cache, tasks: &[Task], ledger: &Ledger) -> Vec<String> {
    let mut bad = Vec::new();
    let export = match cache.export() {
        Ok(e) => e,
        Err(e) => return vec![format!("export failed: {e}")],
    };
    for flaw in &export.flaws {
        let key = serde_json::to_string(&flaw.fixes).unwrap_or_default();
        if !ledger.patches.contains(&(flaw.signature.clone(), key.clone())) {
            bad.push(format!("unapproved flaw cached for {}: {key}", flaw.signature));
        }
    }
    for plan in &export.plans {
        // Tasks may share a signature (microwave and microwave-flawed): the domain fingerprint
        // tells which task version the plan is for: a task's own domain, or one patched by an
        // approved fix.
        let mut found: Option<(&Task, Domain, Problem)> = None;
        for t in tasks.iter().filter(|t| t.sig == plan.signature) {
            if plan.domain_fp == t.fp {
                found = Some((t, t.input.domain.clone(), t.input.problem.clone()));
                break;
            }
            for (sig, key) in &ledger.patches {
                if sig != &t.sig {
                    continue;
                }
                let Ok(fixes) = serde_json::from_str::<FixSet>(key) else { continue };
                if let Ok((d2, p2)) = patch::apply(&t.input.domain, &t.input.problem, &fixes) {
                    if domain_fingerprint(&d2) == plan.domain_fp {
                        found = Some((t, d2, p2));
                    }
                }
            }
        }
        let Some((t, d, p)) = found else {
            bad.push(format!(
                "plan for signature {} on a domain no task has and no approved patch produces: {:?}",
                plan.signature, plan.plan
            ));
            continue;
        };
        let literals: Vec<String> =
            plan.review_feedback.iter().map(|f| f.literal.clone()).collect();
        if !validates_with(&d, &p, &plan.plan, &literals) {
            bad.push(format!(
                "{}: cached plan does not validate (with its feedback as goals): {:?}",
                t.name, plan.plan
            ));
        }
        let approved = match plan.source {
            PlanSource::Solver => ledger.plans.contains(&(t.sig.clone(), plan.plan.lines())),
            PlanSource::LlmFixed | PlanSource::Compiled => {
                !literals.is_empty()
                    && literals
                        .iter()
                        .all(|l| ledger.feedback.contains(&(t.sig.clone(), l.clone())))
            }
            // Repaired plans are for a patched domain, matched above to an approved patch.
            PlanSource::Repaired => plan.domain_fp != t.fp,
        };
        if !approved {
            bad.push(format!(
                "{}: unapproved {:?} plan cached: {:?}",
                t.name, plan.source, plan.plan
            ));
        }
    }
    bad
}

#[test]
fn no_operator_decision_sequence_caches_anything_unapproved() {
    let tasks = tasks_for_property();
    let options = Options::default();
    let sequences = 200;
    let mut runs = 0;
    let mut cached_runs = 0;
    let mut branches = BTreeSet::new();
    let mut decisions = 0;
    let started = std::time::Instant::now();
    for seq in 0..sequences {
        let cache = Cache::open_in_memory().expect("in-memory cache");
        let mut ledger = Ledger::default();
        let mut rng = Rng(0xA11_0000 + seq as u64);
        let mut memory = hybrid::Memory::default();
        let n = 2 + rng.below(4);
        for _ in 0..n {
            let t = &tasks[rng.below(tasks.len())];
            let provider = Offline::new();
            let mut sink = |_: &Event| {};
            let mut op = RandomOperator {
                rng: Rng(rng.next()),
                sig: t.sig.clone(),
                ledger: &mut ledger,
                edits: t.edits.clone(),
            };
            let mut ctx = Context {
                provider: &provider,
                cache: Some(&cache),
                approver: &mut op,
                events: &mut sink,
                cancel: CancelToken::new(),
                memory: std::mem::take(&mut memory),
            };
            let out = hybrid::get_plan(&t.input, &options, &mut ctx).expect("the loop runs");
            memory = std::mem::take(&mut ctx.memory);
            runs += 1;
            cached_runs += usize::from(out.cached);
            branches.insert(out.branch.to_string());
            if out.validated {
                assert!(
                    validates_with(&t.input.domain, &t.input.problem, &out.plan, &[])
                        || out.branch == Branch::Repaired
                        || out.branch == Branch::KnownFlaw,
                    "{}: a returned plan marked validated does not validate",
                    t.name
                );
            }
            let bad = audit(&cache, &tasks, &ledger);
            assert!(
                bad.is_empty(),
                "sequence {seq}, after {} on {}: {}\ndecisions:\n{}",
                out.branch,
                t.name,
                bad.join("\n"),
                ledger.log.join("\n")
            );
        }
        decisions += ledger.log.len();
    }
    eprintln!(
        "approval property: {sequences} sequences, {runs} runs, {decisions} decisions, {cached_runs} runs cached something, branches {branches:?}, {:.1}s",
        started.elapsed().as_secs_f64()
    );
    // The property is only meaningful if both outcomes happen.
    assert!(cached_runs > 0 && cached_runs < runs, "{cached_runs} of {runs}");
    for b in ["cached-plan", "known-flaw", "repaired", "reviewed-fixed", "reviewed-ok"] {
        assert!(branches.contains(b), "branch {b} never reached: {branches:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Secrets: a key in the environment and in the config file never reaches a written byte.

const ENV_KEY: &str = "sk-test-SECRET-123456";
/// Only in the config file, and not shaped like a key, so the session writer's `sk-` pattern
/// cannot be what keeps it out.
const FILE_KEY: &str = "cfgkey-SECRET-987654";

/// A loopback server speaking just enough HTTP/1.1: records every request head and body and
/// answers the n-th request with `reply(n)`.
struct Loopback {
    base: String,
    seen: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
}

fn loopback(reply: fn(usize) -> String) -> Loopback {
    use std::io::{BufRead, BufReader, Read, Write};
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    let base = format!("http://{}", listener.local_addr().expect("addr"));
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let log = std::sync::Arc::clone(&seen);
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            let Ok(clone) = stream.try_clone() else { continue };
            let mut r = BufReader::new(clone);
            let mut head = String::new();
            let mut len = 0usize;
            loop {
                let mut line = String::new();
                if r.read_line(&mut line).unwrap_or(0) == 0 {
                    break;
                }
                if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                    len = v.trim().parse().unwrap_or(0);
                }
                head.push_str(&line);
                if line.trim_end().is_empty() {
                    break;
                }
            }
            let mut body = vec![0u8; len];
            let _ = r.read_exact(&mut body);
            let n = {
                let mut l = log.lock().expect("lock");
                l.push(format!("{head}{}", String::from_utf8_lossy(&body)));
                l.len() - 1
            };
            let b = reply(n);
            let mut out = stream;
            let _ = write!(
                out,
                "HTTP/1.1 200 OK\r\ncontent-type: application/json\r\nconnection: close\r\ncontent-length: {}\r\n\r\n{b}",
                b.len()
            );
            let _ = out.flush();
        }
    });
    Loopback { base, seen }
}

fn beer_review_json() -> serde_json::Value {
    serde_json::json!({"is_good": false, "feedback": [{
        "issue": "the fridge is left open", "literal": "(fridge-closed)",
        "reason": "food spoils", "weight": null}]})
}

fn beer_fixed_json() -> serde_json::Value {
    serde_json::json!({"plan": [
        "(move robot table fridge)", "(open-fridge robot)", "(pick-up-beer robot beer-bottle)",
        "(close-fridge robot)", "(move robot fridge table)", "(pick-up-tool robot bottle-opener table)",
        "(open-bottle robot beer-bottle bottle-opener)", "(put-down robot beer-bottle table)"]})
}

/// Anthropic Messages replies: the review first, then the fixed plan (as a `reply` tool call).
fn anthropic_reply(n: usize) -> String {
    let input = if n == 0 { beer_review_json() } else { beer_fixed_json() };
    serde_json::json!({
        "id": "msg_01", "type": "message", "role": "assistant", "model": "claude-test",
        "content": [{"type": "tool_use", "id": "toolu_01", "name": "reply", "input": input}],
        "stop_reason": "tool_use", "usage": {"input_tokens": 10, "output_tokens": 10}
    })
    .to_string()
}

/// OpenAI chat-completions replies, same order.
fn openai_reply(n: usize) -> String {
    let content = if n == 0 { beer_review_json() } else { beer_fixed_json() }.to_string();
    serde_json::json!({
        "id": "c1", "object": "chat.completion", "model": "gpt-test",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 10, "completion_tokens": 10, "total_tokens": 20}
    })
    .to_string()
}

/// Every file under `dir` except `skip`, with its bytes.
fn files_under(dir: &Path, skip: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            files_under(&p, skip, out);
        } else if p != skip {
            if let Ok(b) = std::fs::read(&p) {
                out.push((p, b));
            }
        }
    }
}

/// The needles no written byte may hold (case-insensitive for the header names).
fn leaks(what: &str, bytes: &[u8]) -> Vec<String> {
    let text = String::from_utf8_lossy(bytes).to_ascii_lowercase();
    let mut found = Vec::new();
    for needle in [ENV_KEY, FILE_KEY, "SECRET-", "x-api-key", "authorization", "bearer "] {
        if text.contains(&needle.to_ascii_lowercase()) {
            found.push(format!("{what} contains {needle:?}"));
        }
    }
    found
}

struct Wire {
    name: &'static str,
    reply: fn(usize) -> String,
    /// The header (lower case) the key must travel in, and its expected value.
    header: &'static str,
    value: fn(&str) -> String,
}

#[test]
fn no_written_byte_holds_an_api_key_or_auth_header() {
    let wires = [
        Wire {
            name: "anthropic",
            reply: anthropic_reply,
            header: "x-api-key",
            value: |k| k.to_string(),
        },
        Wire {
            name: "openai",
            reply: openai_reply,
            header: "authorization",
            value: |k| format!("Bearer {k}"),
        },
    ];
    // The scanner itself finds what it looks for.
    assert_eq!(
        leaks("probe", format!("x {ENV_KEY} Authorization: Bearer {FILE_KEY}").as_bytes()).len(),
        5
    );
    let exe = env!("CARGO_BIN_EXE_cogent");
    let beer = root().join("domains/beer");
    let cube = root().join("domains/cube-black-dot");
    let mut scanned = 0;
    // Key sources: both (the environment wins), and the config file alone.
    for (source, env_key) in [("env+config", Some(ENV_KEY)), ("config only", None)] {
        for wire in &wires {
            let tmp = tempfile::tempdir().expect("tempdir");
            let t = tmp.path();
            let server = loopback(wire.reply);
            let config = t.join("config.toml");
            std::fs::write(
                &config,
                format!(
                    "provider = \"{w}\"\nmax_attempts = 1\n[{w}]\napi_key = \"{FILE_KEY}\"\nbase_url = \"{b}\"\nmodel = \"test-model\"\n[transport]\nmax_retries = 0\ntimeout_secs = 20\n",
                    w = wire.name,
                    b = if wire.name == "openai" { format!("{}/v1", server.base) } else { server.base.clone() },
                ),
            )
            .expect("write config");
            let mut envs: Vec<(String, String)> = vec![
                ("COGENT_CONFIG".into(), config.display().to_string()),
                ("COGENT_CACHE".into(), t.join("cache.db").display().to_string()),
                ("HOME".into(), t.join("home").display().to_string()),
                ("XDG_DATA_HOME".into(), t.join("xdg-data").display().to_string()),
                ("XDG_CONFIG_HOME".into(), t.join("xdg-config").display().to_string()),
                ("XDG_CACHE_HOME".into(), t.join("xdg-cache").display().to_string()),
                ("XDG_STATE_HOME".into(), t.join("xdg-state").display().to_string()),
            ];
            let key = env_key.unwrap_or(FILE_KEY);
            let mut unset = vec!["ANTHROPIC_BASE_URL", "OPENAI_BASE_URL", "COGENT_LLM"];
            if let Some(k) = env_key {
                envs.push(("ANTHROPIC_API_KEY".into(), k.into()));
                envs.push(("OPENAI_API_KEY".into(), k.into()));
            } else {
                unset.extend(["ANTHROPIC_API_KEY", "OPENAI_API_KEY"]);
            }
            let cmd = |args: &[&str]| {
                let mut c = std::process::Command::new(exe);
                c.args(args).current_dir(t);
                for v in &unset {
                    c.env_remove(v);
                }
                for (k, v) in &envs {
                    c.env(k, v);
                }
                let out = c.output().expect("run cogent");
                (out.status.code(), out.stdout, out.stderr)
            };
            let mut outputs: Vec<(String, Vec<u8>)> = Vec::new();
            // 1. `cogent solve --json` through the network provider, approving into the cache.
            let (code, stdout, stderr) = cmd(&[
                "solve",
                &beer.join("domain.pddl").display().to_string(),
                &beer.join("problem.pddl").display().to_string(),
                "--llm",
                wire.name,
                "--approve",
                "all",
                "--json",
                "--verbose",
            ]);
            let json: serde_json::Value = serde_json::from_slice(&stdout).unwrap_or_else(|e| {
                panic!(
                    "{source}/{}: solve --json: {e}: {}",
                    wire.name,
                    String::from_utf8_lossy(&stderr)
                )
            });
            assert_eq!(
                code,
                Some(0),
                "{source}/{}: {}",
                wire.name,
                String::from_utf8_lossy(&stderr)
            );
            assert_eq!(json["branch"], "reviewed-fixed", "{json}");
            outputs.push(("solve stdout".into(), stdout));
            outputs.push(("solve stderr".into(), stderr));
            // The real call happened, with the key in its header (so the scan below is not
            // vacuous).
            let seen = server.seen.lock().expect("lock").clone();
            assert!(seen.len() >= 2, "{source}/{}: {} requests", wire.name, seen.len());
            let expected = format!("{}: {}", wire.header, (wire.value)(key)).to_ascii_lowercase();
            assert!(
                seen.iter().all(|r| r.to_ascii_lowercase().contains(&expected)),
                "{source}/{}: the key did not travel in {}",
                wire.name,
                wire.header
            );
            // 2. `cogent cache list/export` read and print the cache.
            for args in [&["cache", "list"][..], &["cache", "export"][..]] {
                let (_, so, se) = cmd(args);
                outputs.push((format!("{args:?} stdout"), so));
                outputs.push((format!("{args:?} stderr"), se));
            }
            // 3. A session recorded the way the TUI records one, from a library run through the
            //    same network provider and configuration.
            {
                let env = |k: &str| {
                    if unset.contains(&k) {
                        return None;
                    }
                    envs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone())
                };
                // A fresh server: its replies restart at the review.
                let server2 = loopback(wire.reply);
                let cfg =
                    cogent::llm::config::LlmConfig::resolve(Some(&config), |k: &str| match k {
                        "ANTHROPIC_BASE_URL" if wire.name == "anthropic" => {
                            Some(server2.base.clone())
                        }
                        "OPENAI_BASE_URL" if wire.name == "openai" => {
                            Some(format!("{}/v1", server2.base))
                        }
                        _ => env(k),
                    })
                    .expect("config");
                let provider = cfg
                    .build_provider(&cfg.provider, cogent::cancel::CancelToken::new())
                    .expect("provider")
                    .expect("a network provider");
                let (domain, problem) = task("beer", "problem.pddl");
                let input = Input { domain, problem, label: "beer".into() };
                let header = cogent::session::Header {
                    version: cogent::session::SESSION_VERSION,
                    cogent: env!("CARGO_PKG_VERSION").into(),
                    started_at: cogent::cache::now_rfc3339(),
                    provider: wire.name.into(),
                    model: provider.model().into(),
                    label: format!("secrets {}", wire.name),
                };
                let mut rec = cogent::session::Recorder::create(&t.join("sessions"), header)
                    .expect("recorder");
                let run = rec.next_run();
                let mut events = Vec::new();
                let mut sink = |e: &Event| events.push(e.clone());
                let cache = Cache::open(t.join("session-cache.db")).expect("cache");
                let mut approver = cogent::hybrid::approve::ApproveAll;
                let mut ctx = Context {
                    provider: provider.as_ref(),
                    cache: Some(&cache),
                    approver: &mut approver,
                    events: &mut sink,
                    cancel: CancelToken::new(),
                    memory: hybrid::Memory::default(),
                };
                let out = hybrid::get_plan(&input, &Options::default(), &mut ctx).expect("loop");
                assert_eq!(out.branch, Branch::ReviewedFixed, "{source}/{}", wire.name);
                assert!(!out.exchanges.is_empty());
                for e in events {
                    rec.write(&cogent::session::Record::Event { run, event: e }).expect("write");
                }
                for ex in &out.exchanges {
                    rec.write(&cogent::session::Record::Llm { run, exchange: ex.clone() })
                        .expect("write");
                }
                // The exchanges themselves (what a session stores) hold no key, before any scrub.
                let raw = serde_json::to_string(&out.exchanges).expect("json");
                outputs.push(("exchanges (unscrubbed)".into(), raw.into_bytes()));
                let seen2 = server2.seen.lock().expect("lock").clone();
                assert!(seen2.iter().all(|r| r.to_ascii_lowercase().contains(&expected)));
            }
            // 4. The simulator's MCAP log and the ROS 2 export of it (no LLM involved: once per
            //    key source).
            let mcap = t.join("run.mcap");
            let sim = wire.name == "anthropic";
            if sim {
                let (code, so, se) = cmd(&[
                    "sim",
                    &cube.join("domain.pddl").display().to_string(),
                    &cube.join("problem.pddl").display().to_string(),
                    &cube.join("canonical.plan").display().to_string(),
                    "--mcap",
                    &mcap.display().to_string(),
                    "--json",
                ]);
                assert_eq!(code, Some(0), "sim: {}", String::from_utf8_lossy(&se));
                outputs.push(("sim stdout".into(), so));
                let py = t.join("replay.py");
                let (code, _, se) = cmd(&[
                    "export-ros2",
                    &mcap.display().to_string(),
                    "--out",
                    &py.display().to_string(),
                ]);
                assert_eq!(code, Some(0), "export-ros2: {}", String::from_utf8_lossy(&se));
            }
            // Every file written anywhere under the temp dir, but the config we wrote ourselves.
            let mut files = Vec::new();
            files_under(t, &config, &mut files);
            let names: Vec<String> = files.iter().map(|(p, _)| p.display().to_string()).collect();
            for must in ["cache.db", "run.mcap", "replay.py", ".jsonl"] {
                if !sim && must.contains('.') && (must == "run.mcap" || must == "replay.py") {
                    continue;
                }
                assert!(names.iter().any(|n| n.contains(must)), "{must} was written: {names:?}");
            }
            let mut bad = Vec::new();
            for (p, b) in &files {
                bad.extend(leaks(&p.display().to_string(), b));
                scanned += 1;
            }
            for (what, b) in &outputs {
                bad.extend(leaks(what, b));
            }
            assert!(bad.is_empty(), "{source}/{}: {}", wire.name, bad.join("\n"));
        }
    }
    eprintln!("secrets: scanned {scanned} written files");
}

// ---------------------------------------------------------------------------------------------
// Session truncation at every line of a real recording.

#[test]
fn a_session_cut_anywhere_reads_and_replays_up_to_the_cut_and_says_so() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (domain, problem) = task("beer", "problem.pddl");
    let input = Input { domain, problem, label: "beer".into() };
    let header = cogent::session::Header {
        version: cogent::session::SESSION_VERSION,
        cogent: env!("CARGO_PKG_VERSION").into(),
        started_at: cogent::cache::now_rfc3339(),
        provider: "offline".into(),
        model: "offline".into(),
        label: "cut".into(),
    };
    let mut rec = cogent::session::Recorder::create(tmp.path(), header).expect("recorder");
    let run = rec.next_run();
    use cogent::session::Record;
    rec.write(&Record::RunStarted {
        run,
        label: "beer".into(),
        domain_path: "domains/beer/domain.pddl".into(),
        problem_path: "domains/beer/problem.pddl".into(),
        domain_pddl: cogent::pddl::print_domain(&input.domain),
        problem_pddl: cogent::pddl::print_problem(&input.problem),
        goal: cogent::session::GoalRecord::Problem,
        review_repaired: true,
    })
    .expect("write");
    let mut events = Vec::new();
    let mut sink = |e: &Event| events.push(e.clone());
    let provider = Offline::new();
    let mut approver = cogent::hybrid::approve::ApproveAll;
    let mut ctx = Context {
        provider: &provider,
        cache: None,
        approver: &mut approver,
        events: &mut sink,
        cancel: CancelToken::new(),
        memory: hybrid::Memory::default(),
    };
    let out = hybrid::get_plan(&input, &Options::default(), &mut ctx).expect("loop");
    for e in events.iter().filter(|e| !matches!(e, Event::SolverProgress { .. })) {
        rec.write(&Record::Event { run, event: e.clone() }).expect("write");
    }
    for ex in &out.exchanges {
        rec.write(&Record::Llm { run, exchange: ex.clone() }).expect("write");
    }
    rec.write(&Record::Outcome {
        run,
        outcome: cogent::session::OutcomeRecord {
            branch: out.branch,
            plan: out.plan.clone(),
            cost: out.cost,
            validated: out.validated,
            llm_calls: out.llm_calls,
            cache_hit: out.cache_hit,
            feedback: out.feedback.iter().map(|f| f.id.clone()).collect(),
            fixes: out.fixes.iter().map(|f| f.id.clone()).collect(),
        },
    })
    .expect("write");
    let bytes = std::fs::read(rec.path()).expect("read");
    let full = cogent::session::reader::parse_session("s.jsonl".as_ref(), &bytes).expect("full");
    assert_eq!(full.truncated, None);
    let runs = cogent::session::replay::recorded_runs(&full).expect("runs");
    assert!(matches!(runs.first().and_then(|r| r.result.as_ref()), Some(Ok(_))));
    // Line ends: cutting right after one is a clean, shorter session.
    let ends: Vec<usize> =
        bytes.iter().enumerate().filter(|(_, b)| **b == b'\n').map(|(i, _)| i + 1).collect();
    assert!(ends.len() >= 6, "{} lines", ends.len());
    let mut cuts = 0;
    for (li, w) in ends.windows(2).enumerate() {
        let (start, end) = (w[0], w[1]);
        // The line after the header is line li + 2; cut at its start, middle, one byte short.
        for cut in [start, start + 1, (start + end) / 2, end - 1] {
            cuts += 1;
            let s = cogent::session::reader::parse_session("s.jsonl".as_ref(), &bytes[..cut])
                .unwrap_or_else(|e| panic!("cut at byte {cut}: {e}"));
            let mut complete = li; // records wholly before the cut line
            if cut == end - 1 {
                // Only the newline is missing: the line is whole and is read as such.
                complete += 1;
                assert_eq!(s.truncated, None, "cut at byte {cut}");
            } else if cut == start {
                assert_eq!(s.truncated, None, "cut at a line end is not a truncation");
            } else {
                let t = s
                    .truncated
                    .as_ref()
                    .unwrap_or_else(|| panic!("cut at byte {cut} not reported"));
                assert_eq!(t.line, li + 2, "cut at byte {cut}");
                assert_eq!(t.bytes, cut - start, "cut at byte {cut}");
            }
            assert_eq!(s.records[..], full.records[..complete], "cut at byte {cut}");
            // Replay takes what is there: the run is incomplete (no outcome) until the last line.
            let runs = cogent::session::replay::recorded_runs(&s).expect("replayable");
            if complete < full.records.len() {
                assert!(
                    runs.iter().all(|r| r.result.is_none()),
                    "cut at byte {cut}: no outcome yet"
                );
            }
        }
    }
    assert!(cuts > 20);
}

/// The seeded-omission benchmark at a size `cargo test` affords (bundled household tasks and 8
/// generated kitchen tasks, three variants each): the issue's targets, recall and precision at
/// least 90%, and every generated task that solves contributes a case without omissions.
#[test]
fn offline_reviewer_meets_its_targets_on_seeded_omissions() {
    let r = cogent::bench::seeded_review::review_benchmark(&root().join("domains"), 8, 1)
        .expect("benchmark runs");
    let (tp, fp, fneg) = r.totals();
    assert!(tp >= 20, "too few seeded omissions to mean anything: {tp}");
    let precision = tp as f64 / (tp + fp) as f64;
    let recall = tp as f64 / (tp + fneg) as f64;
    let table = r.table();
    assert!(precision >= 0.9 && recall >= 0.9, "precision {precision}, recall {recall}\n{table}");
    let clean = r.cases.iter().filter(|c| c.truth.is_empty()).count();
    assert!(clean >= 10, "too few cases with nothing to flag: {clean}\n{table}");
    assert!(r.cases.iter().any(|c| c.source.starts_with("kitchen-gen-")), "{table}");
}
