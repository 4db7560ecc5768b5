//! PDDL front-end tests: the IPC suite parses, the bad-input corpus gives the expected
//! diagnostics, the printer round-trips.

use cogent::pddl::{
    check_domain, check_problem, load_domain, load_files, parse_domain, parse_problem,
    print_domain, print_problem, render_all, LoadError,
};
use std::path::{Path, PathBuf};

/// `../shared` from the repository root; from a worktree under `/work/wt/NAME`, `../../shared`.
fn shared_dir(sub: &str) -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let candidates = [root.join("../shared").join(sub), root.join("../../shared").join(sub)];
    let found = candidates.iter().find(|d| d.is_dir()).cloned();
    if found.is_none() {
        // CI has `../shared`: a missing one there is a broken set-up, not a reason to pass.
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{} is absent under CI=true",
            candidates[0].display()
        );
        println!("skipping: {} is absent", candidates[0].display());
    }
    found
}

fn ipc_dir() -> Option<PathBuf> {
    shared_dir("benchmarks/ipc")
}

/// Every `.pddl` file of every IPC domain folder, split into domain files and problem files.
fn ipc_files(dir: &Path) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let mut domains = Vec::new();
    let mut problems = Vec::new();
    let mut folders: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    for folder in folders {
        let mut files: Vec<_> = std::fs::read_dir(&folder)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "pddl"))
            .collect();
        files.sort();
        for f in files {
            let name = f.file_name().unwrap().to_string_lossy().to_string();
            if name.contains("domain") {
                domains.push(f);
            } else {
                problems.push(f);
            }
        }
    }
    (domains, problems)
}

/// `domains/*/*.pddl` of this repository (may be empty while nobody has written them yet).
fn bundled_files() -> (Vec<PathBuf>, Vec<PathBuf>) {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/domains"));
    if !dir.is_dir() {
        return (Vec::new(), Vec::new());
    }
    ipc_files(dir)
}

/// The domain file a problem of an IPC or `domains/` folder belongs to.
fn domain_of(problem: &Path) -> PathBuf {
    problem.with_file_name("domain.pddl")
}

/// Every IPC and bundled file: parses; checks clean (problems against their folder's
/// `domain.pddl`); prints canonically with `parse(print(x)) == x` and printing a fixpoint.
/// One pass per file, so the suite is parsed once.
#[test]
fn every_ipc_and_bundled_file_parses_checks_clean_and_round_trips() {
    let (mut domains, mut problems) = bundled_files();
    match ipc_dir() {
        Some(dir) => {
            let (d, p) = ipc_files(&dir);
            assert!(d.len() >= 20, "found only {} IPC domain files", d.len());
            domains.extend(d);
            problems.extend(p);
        }
        None => println!("(checking only the bundled domains)"),
    }
    let mut failures = Vec::new();
    let mut parsed = std::collections::HashMap::new();
    for f in &domains {
        let name = f.display().to_string();
        let text = std::fs::read_to_string(f).unwrap();
        let d = match parse_domain(&text) {
            Ok(d) => d,
            Err(e) => {
                failures.push(format!("parse: {}", e.render(&name, &text)));
                continue;
            }
        };
        // `orig-domain.pddl` files are historical originals no problem uses (miconic-fulladl's
        // uses unary predicates as types, an old ADL idiom); they only have to parse and print.
        let original = f.file_name().is_some_and(|n| n.to_string_lossy().starts_with("orig-"));
        if let (false, Err(es)) = (original, check_domain(&d)) {
            failures.push(format!("check: {}", render_all(&es, &name, &text)));
        }
        let printed = print_domain(&d);
        match parse_domain(&printed) {
            Ok(again) if again.without_spans() != d.without_spans() => {
                failures.push(format!("{name}: reprint parses to another domain"))
            }
            Ok(again) if print_domain(&again) != printed => {
                failures.push(format!("{name}: printing is not a fixpoint"))
            }
            Ok(_) => {}
            Err(e) => failures.push(format!("{name}: reprint: {}", e.render("printed", &printed))),
        }
        parsed.insert(f.clone(), d);
    }
    for f in &problems {
        let name = f.display().to_string();
        let text = std::fs::read_to_string(f).unwrap();
        let p = match parse_problem(&text) {
            Ok(p) => p,
            Err(e) => {
                failures.push(format!("parse: {}", e.render(&name, &text)));
                continue;
            }
        };
        match parsed.get(&domain_of(f)) {
            Some(d) => {
                if let Err(es) = check_problem(d, &p) {
                    failures.push(format!("check: {}", render_all(&es, &name, &text)));
                }
            }
            None => failures.push(format!("{name}: no parsed domain.pddl beside it")),
        }
        let printed = print_problem(&p);
        match parse_problem(&printed) {
            Ok(again) if again.without_spans() != p.without_spans() => {
                failures.push(format!("{name}: reprint parses to another problem"))
            }
            Ok(again) if print_problem(&again) != printed => {
                failures.push(format!("{name}: printing is not a fixpoint"))
            }
            Ok(_) => {}
            Err(e) => failures.push(format!("{name}: reprint: {}", e.render("printed", &printed))),
        }
    }
    println!("{} domain and {} problem files", domains.len(), problems.len());
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

/// One case of `tests/pddl/bad/`: `NAME.pddl` plus `NAME.toml` with the expected first
/// diagnostic (`kind`, `at = "line:col"`) and, for problem files, the `domain` to check against.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct BadCase {
    kind: String,
    at: String,
    domain: Option<String>,
}

#[test]
fn bad_input_corpus_gives_expected_diagnostics() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/pddl/bad"));
    let mut cases: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 20, "only {} cases", cases.len());
    let mut failures = Vec::new();
    for case_file in &cases {
        let case: BadCase = toml::from_str(&std::fs::read_to_string(case_file).unwrap())
            .unwrap_or_else(|e| panic!("{}: {e}", case_file.display()));
        let pddl = case_file.with_extension("pddl");
        let result = match &case.domain {
            Some(domain) => load_files(&dir.join(domain), &pddl).map(|_| ()),
            None => load_domain(&pddl).map(|_| ()),
        };
        let name = pddl.file_name().unwrap().to_string_lossy().to_string();
        let Err(LoadError::Invalid { rendered, diagnostics }) = result else {
            failures.push(format!("{name}: expected {} at {}, got {result:?}", case.kind, case.at));
            continue;
        };
        let Some((file, first)) = diagnostics.first() else {
            failures.push(format!("{name}: no diagnostics"));
            continue;
        };
        let source = String::from_utf8_lossy(&std::fs::read(file).unwrap()).into_owned();
        let (line, col) = first.line_col(&source);
        let got = format!("{} at {line}:{col} in {}", first.kind, file.display());
        let want = format!("{} at {} in {}", case.kind, case.at, pddl.display());
        if got != want {
            failures.push(format!("{name}: expected {want}\n  got {got}\n{rendered}"));
        } else if !rendered.contains(&format!("{name}:{line}:{col}: error[{}]", case.kind)) {
            failures.push(format!("{name}: rendering lacks the location line:\n{rendered}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn kitchen_fixture_is_clean_and_has_its_soft_goal() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/pddl"));
    let (d, p) = load_files(&dir.join("kitchen-domain.pddl"), &dir.join("kitchen-problem.pddl"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(d.actions.len(), 2);
    assert_eq!(p.preferences.len(), 1);
    assert_eq!(p.preferences[0].name.as_str(), "warm");
    let m = p.metric.as_ref().unwrap();
    assert_eq!((m.cost_weight, m.preference_weights.get("warm").copied()), (1, Some(5)));
}

#[test]
fn snippets_parse_and_check_against_the_kitchen_domain() {
    use cogent::pddl::{
        check_condition, check_effect, parse_condition, parse_effect, parse_literal,
    };
    use cogent::pddl::{Name, TypeSpec, TypedName};
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/pddl"));
    let d = load_domain(&dir.join("kitchen-domain.pddl")).unwrap();
    let params = |list: &[(&str, &str)]| -> Vec<TypedName> {
        list.iter()
            .map(|(n, t)| TypedName {
                name: Name::synthetic(*n),
                ty: TypeSpec::single(Name::synthetic(*t)),
            })
            .collect()
    };
    let robot_at = params(&[("?r", "robot"), ("?l", "location")]);
    // (snippet, "condition" | "effect" | "literal", expected first error kind or "ok")
    let cases = [
        ("(and (at ?r ?l) (not (hot ?r)))", "condition", "type-mismatch"),
        ("(and (at ?r ?l) (hand-empty ?r))", "condition", "ok"),
        ("(exists (?i - item) (item-at ?i ?l))", "condition", "ok"),
        ("(at ?r ?x)", "condition", "undefined-variable"),
        ("(at ?r counter)", "condition", "ok"),
        ("(at ?r kitchen)", "condition", "undefined-constant"),
        ("(near ?r ?l)", "condition", "undefined-predicate"),
        ("(at ?r)", "condition", "arity-mismatch"),
        ("(and (at ?r ?l) (increase (total-cost) 1))", "effect", "ok"),
        ("(and (not (hand-empty ?r)) (when (at ?r counter) (hot ?r)))", "effect", "type-mismatch"),
        ("(or (at ?r ?l))", "effect", "syntax"),
        ("(not (hand-empty ?r))", "literal", "ok"),
        ("(hand-empty ?r ?l)", "literal", "arity-mismatch"),
        ("(and (hand-empty ?r))", "literal", "syntax"),
        ("(at ?r ?l", "literal", "truncated"),
        ("", "condition", "empty"),
    ];
    for (text, what, want) in cases {
        let got = match what {
            "condition" => parse_condition(text)
                .map_err(|e| vec![e])
                .and_then(|c| check_condition(&d, &robot_at, &c)),
            "effect" => parse_effect(text)
                .map_err(|e| vec![e])
                .and_then(|e| check_effect(&d, &robot_at, &e)),
            _ => parse_literal(text)
                .map_err(|e| vec![e])
                .and_then(|l| check_condition(&d, &robot_at, &l.to_condition())),
        };
        let got = match got {
            Ok(()) => "ok".to_string(),
            Err(es) => es[0].kind.as_str().to_string(),
        };
        assert_eq!(got, want, "{what} {text:?}");
    }
}

#[test]
fn requirements_expand_and_metrics_normalise() {
    let d = parse_domain("(define (domain d) (:requirements :adl) (:predicates (p)))").unwrap();
    let reqs: Vec<_> = d.requirements.iter().map(|r| r.keyword()).collect();
    assert_eq!(
        reqs.join(" "),
        ":strips :typing :negative-preconditions :disjunctive-preconditions :equality \
         :existential-preconditions :universal-preconditions :quantified-preconditions \
         :conditional-effects :adl"
    );
    let d = parse_domain("(define (domain d) (:requirements :quantified-preconditions))").unwrap();
    assert_eq!(d.requirements.len(), 3);
    // (metric, cost weight, weights, constant) or the error kind.
    type Expected = Result<(i64, &'static str, i64), &'static str>;
    let cases: [(&str, Expected); 7] = [
        ("(total-cost)", Ok((1, "", 0))),
        ("(+ (total-cost) (* 5 (is-violated a)) (is-violated b))", Ok((1, "a=5 b=1", 0))),
        ("(- (* 2 (+ (total-cost) 3)) (* -1 (is-violated a)))", Ok((2, "a=1", 6))),
        ("(/ (* 4 (total-cost)) 2)", Ok((2, "", 0))),
        ("(* (total-cost) (is-violated a))", Err("non-linear-metric")),
        ("(/ (total-cost) 3)", Err("non-linear-metric")),
        ("(total-time)", Err("unsupported")),
    ];
    for (metric, want) in cases {
        let text = format!(
            "(define (problem p) (:domain d) (:init) (:goal (and (preference a (p)) (preference b (p)))) (:metric minimize {metric}))"
        );
        let got = parse_problem(&text).map(|p| {
            let m = p.metric.unwrap();
            let w: Vec<_> = m.preference_weights.iter().map(|(k, v)| format!("{k}={v}")).collect();
            (m.cost_weight, w.join(" "), m.constant)
        });
        match (got, want) {
            (Ok((c, w, k)), Ok((c2, w2, k2))) => {
                assert_eq!((c, w.as_str(), k), (c2, w2, k2), "{metric}")
            }
            (Err(e), Err(kind)) => assert_eq!(e.kind.as_str(), kind, "{metric}"),
            (got, want) => panic!("{metric}: got {got:?}, want {want:?}"),
        }
    }
}

#[test]
fn parsing_the_largest_ipc_problem_is_fast() {
    let Some(dir) = ipc_dir() else { return };
    let (_, problems) = ipc_files(&dir);
    let largest =
        problems.iter().max_by_key(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)).unwrap();
    let text = std::fs::read_to_string(largest).unwrap();
    let d = parse_domain(&std::fs::read_to_string(domain_of(largest)).unwrap()).unwrap();
    let start = std::time::Instant::now();
    let p = parse_problem(&text).unwrap();
    check_problem(&d, &p).unwrap();
    let elapsed = start.elapsed();
    println!("{}: {} bytes parsed and checked in {elapsed:?}", largest.display(), text.len());
    // Generous for unoptimised test builds on a shared machine; release builds take ~1 ms.
    assert!(elapsed.as_millis() < 2000, "{elapsed:?}");
}

#[test]
fn nesting_just_under_the_limit_parses_checks_and_prints() {
    use cogent::pddl::sexpr::MAX_DEPTH;
    // define > action body > (not (not ... (p))) : the condition takes the remaining depth.
    let nots = MAX_DEPTH - 3;
    let cond = format!("{}(p){}", "(not ".repeat(nots), ")".repeat(nots));
    let text = format!("(define (domain d) (:predicates (p)) (:action a :parameters () :precondition {cond} :effect (p)))");
    // Run on half the default thread stack (2 MiB), in an unoptimised build.
    let handle = std::thread::Builder::new()
        .stack_size(1024 * 1024)
        .spawn(move || {
            let d = parse_domain(&text).unwrap();
            check_domain(&d).unwrap();
            let printed = print_domain(&d);
            assert_eq!(parse_domain(&printed).unwrap().without_spans(), d.without_spans());
            let deeper = text.replacen("(p)", "(not (p))", 2);
            parse_domain(&deeper).unwrap_err().kind
        })
        .unwrap();
    assert_eq!(handle.join().unwrap().as_str(), "too-deep");
}

#[test]
fn mutated_inputs_never_panic() {
    // Deterministic mutations (truncations, deletions, insertions, byte swaps) of real files;
    // every result must be Ok or a diagnostic that renders, never a panic.
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/pddl"));
    let mut sources = vec![
        std::fs::read_to_string(dir.join("kitchen-domain.pddl")).unwrap(),
        std::fs::read_to_string(dir.join("kitchen-problem.pddl")).unwrap(),
    ];
    if let Some(ipc) = ipc_dir() {
        for f in
            ["miconic-fulladl/domain.pddl", "citycar-opt14-adl/domain.pddl", "storage/p05.pddl"]
        {
            if let Ok(t) = std::fs::read_to_string(ipc.join(f)) {
                sources.push(t);
            }
        }
    }
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move |n: usize| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % n.max(1) as u64) as usize
    };
    let junk = [
        b"(".as_slice(),
        b")",
        b"?",
        b"-",
        b" - ",
        b"(either",
        b"\xff",
        b"\x00",
        b";",
        b"(and",
        b"(:",
        b"1.5",
    ];
    let mut outcomes = [0usize; 2];
    for src in &sources {
        for _ in 0..300 {
            let mut bytes = src.as_bytes().to_vec();
            for _ in 0..1 + next(3) {
                let at = next(bytes.len() + 1);
                match next(4) {
                    0 => bytes.truncate(at),
                    1 => {
                        let end = (at + 1 + next(20)).min(bytes.len());
                        bytes.drain(at.min(end)..end);
                    }
                    2 => {
                        let j = junk[next(junk.len())];
                        bytes.splice(at..at, j.iter().copied());
                    }
                    _ => {
                        if at < bytes.len() {
                            bytes[at] = bytes[at].wrapping_add(1 + next(200) as u8);
                        }
                    }
                }
            }
            let text = String::from_utf8_lossy(&bytes).into_owned();
            let result = if text.contains("(problem") {
                let d = parse_domain(&sources[0]).unwrap();
                parse_problem(&text).map_err(|e| vec![e]).and_then(|p| check_problem(&d, &p))
            } else {
                parse_domain(&text).map_err(|e| vec![e]).and_then(|d| check_domain(&d))
            };
            match result {
                Ok(()) => outcomes[0] += 1,
                Err(es) => {
                    assert!(!es.is_empty());
                    let rendered = render_all(&es, "mutant.pddl", &text);
                    assert!(rendered.starts_with("mutant.pddl:"), "{rendered}");
                    outcomes[1] += 1;
                }
            }
        }
    }
    println!("mutants: {} accepted, {} rejected", outcomes[0], outcomes[1]);
    assert!(outcomes[1] > outcomes[0], "most mutants should be rejected: {outcomes:?}");
}

#[test]
fn cogent_check_exit_codes() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/pddl"));
    let s = |p: &str| dir.join(p).display().to_string();
    // (arguments, exit code, text the output must contain)
    let cases: Vec<(Vec<String>, i32, String)> = vec![
        (vec![s("kitchen-domain.pddl")], 0, "ok (domain `kitchen`: 2 actions".into()),
        (vec![s("kitchen-domain.pddl"), s("kitchen-problem.pddl")], 0, "1 preferences)".into()),
        (
            vec![s("kitchen-domain.pddl"), s("bad/wrong-domain.pddl")],
            1,
            "wrong-domain.pddl:2:12: error[domain-mismatch]".into(),
        ),
        (
            vec![s("bad/type-mismatch.pddl")],
            1,
            "type-mismatch.pddl:8:27: error[type-mismatch]".into(),
        ),
        (vec![s("bad/binary-junk.pddl")], 1, "1 error".into()),
        (vec![s("missing.pddl")], 2, "cannot read".into()),
        (vec![s("kitchen-domain.pddl"), s("missing.pddl")], 2, "cannot read".into()),
        (
            vec![s("kitchen-domain.pddl"), "--print".into()],
            0,
            "(define (domain kitchen)\n  (:requirements".into(),
        ),
    ];
    for (args, code, needle) in cases {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_cogent"))
            .arg("check")
            .args(&args)
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(out.status.code(), Some(code), "{args:?}:\n{text}");
        assert!(text.contains(&needle), "{args:?}: missing {needle:?} in:\n{text}");
    }
}
