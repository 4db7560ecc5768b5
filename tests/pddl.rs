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

#[test]
fn every_ipc_file_parses() {
    let Some(dir) = ipc_dir() else { return };
    let (domains, problems) = ipc_files(&dir);
    assert!(domains.len() >= 20, "found only {} domain files", domains.len());
    let mut failures = Vec::new();
    for f in &domains {
        let text = std::fs::read_to_string(f).unwrap();
        if let Err(e) = parse_domain(&text) {
            failures.push(e.render(&f.display().to_string(), &text));
        }
    }
    for f in &problems {
        let text = std::fs::read_to_string(f).unwrap();
        if let Err(e) = parse_problem(&text) {
            failures.push(e.render(&f.display().to_string(), &text));
        }
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

/// `domains/*/*.pddl` of this repository (may be empty while nobody has written them yet).
fn bundled_files() -> (Vec<PathBuf>, Vec<PathBuf>) {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/domains"));
    if !dir.is_dir() {
        return (Vec::new(), Vec::new());
    }
    ipc_files(dir)
}

#[test]
fn printer_round_trips_every_file() {
    let (mut domains, mut problems) = bundled_files();
    if let Some(dir) = ipc_dir() {
        let (d, p) = ipc_files(&dir);
        domains.extend(d);
        problems.extend(p);
    }
    let mut checked = 0;
    for f in &domains {
        let text = std::fs::read_to_string(f).unwrap();
        let d = parse_domain(&text).unwrap();
        let printed = print_domain(&d);
        let again = parse_domain(&printed).unwrap_or_else(|e| {
            panic!("{}: reprint does not parse: {}", f.display(), e.render("printed", &printed))
        });
        assert_eq!(again.without_spans(), d.without_spans(), "{}", f.display());
        assert_eq!(print_domain(&again), printed, "{}: printing is not a fixpoint", f.display());
        checked += 1;
    }
    for f in &problems {
        let text = std::fs::read_to_string(f).unwrap();
        let p = parse_problem(&text).unwrap();
        let printed = print_problem(&p);
        let again = parse_problem(&printed).unwrap_or_else(|e| {
            panic!("{}: reprint does not parse: {}", f.display(), e.render("printed", &printed))
        });
        assert_eq!(again.without_spans(), p.without_spans(), "{}", f.display());
        assert_eq!(print_problem(&again), printed, "{}: printing is not a fixpoint", f.display());
        checked += 1;
    }
    println!("round-tripped {checked} files");
}

/// The domain file a problem of an IPC folder belongs to.
fn domain_of(problem: &Path) -> PathBuf {
    problem.with_file_name("domain.pddl")
}

#[test]
fn every_ipc_file_checks_clean() {
    let Some(dir) = ipc_dir() else { return };
    let (domains, problems) = ipc_files(&dir);
    let mut failures = Vec::new();
    let mut parsed = std::collections::HashMap::new();
    for f in &domains {
        let text = std::fs::read_to_string(f).unwrap();
        let d = parse_domain(&text).unwrap();
        // `orig-domain.pddl` files are historical originals no problem uses (miconic-fulladl's
        // uses unary predicates as types, an old ADL idiom); they only have to parse.
        if f.file_name().is_some_and(|n| n.to_string_lossy().starts_with("orig-")) {
            continue;
        }
        if let Err(es) = check_domain(&d) {
            failures.push(render_all(&es, &f.display().to_string(), &text));
        }
        parsed.insert(f.clone(), d);
    }
    for f in &problems {
        let text = std::fs::read_to_string(f).unwrap();
        let p = parse_problem(&text).unwrap();
        let d = &parsed[&domain_of(f)];
        if let Err(es) = check_problem(d, &p) {
            failures.push(render_all(&es, &f.display().to_string(), &text));
        }
    }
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
