//! The hybrid loop over the network providers (the LLM fault table, end to end): each
//! fault gives a clear outcome, nothing is cached, nothing unvalidated is offered as applicable,
//! and the exchanges are all recorded.

use crate::support::*;
use cogent::cache::Cache;
use cogent::hybrid::approve::ApproveAll;
use cogent::hybrid::{self, Branch, Context, Event, Input, Options, Outcome};

fn input(dir: &str) -> Option<Input> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("domains").join(dir);
    let (domain, problem) =
        cogent::pddl::load_files(&root.join("domain.pddl"), &root.join("problem.pddl")).ok()?;
    Some(Input { domain, problem, label: dir.to_string() })
}

/// The mode a request asks for, read from the reply schema it carries.
fn mode_of(r: &Recorded) -> Option<Mode> {
    let schema = r.body["tools"][0]["input_schema"].clone();
    let schema = if schema.is_null() {
        r.body["response_format"]["json_schema"]["schema"].clone()
    } else {
        schema
    };
    Mode::ALL.iter().copied().find(|m| m.schema() == schema)
}

fn run(input: &Input, p: &dyn Provider, cache: &Cache) -> (Outcome, Vec<Event>) {
    run_with(input, p, cache, &Options::default())
}

fn run_with(
    input: &Input,
    p: &dyn Provider,
    cache: &Cache,
    options: &Options,
) -> (Outcome, Vec<Event>) {
    let mut events = Vec::new();
    let mut sink = |e: &Event| events.push(e.clone());
    let mut approver = ApproveAll;
    let mut ctx = Context {
        provider: p,
        cache: Some(cache),
        approver: &mut approver,
        events: &mut sink,
        cancel: CancelToken::new(),
        memory: hybrid::Memory::default(),
    };
    let out = hybrid::get_plan(input, options, &mut ctx).expect("the loop runs");
    (out, events)
}

fn good_fix() -> Value {
    json!({"version": 1, "fixes": [{
        "kind": "add-action", "name": "start-microwave",
        "parameters": [{"name": "?r", "type": "robot"}, {"name": "?m", "type": "microwave"}, {"name": "?l", "type": "location"}],
        "precondition": "(and (at ?r ?l) (microwave-at ?m ?l) (door-closed ?m))",
        "effect": "(and (microwave-on ?m))"
    }]})
}

fn gap_with(fixes: Value) -> Value {
    let mut v = seed_gap_reply();
    v["fixes"] = fixes;
    v
}

fn with_effect(effect: &str) -> Value {
    let mut f = good_fix();
    f["fixes"][0]["effect"] = json!(effect);
    f
}

struct LoopCase {
    name: &'static str,
    reply: fn(Wire) -> Canned,
    repaired: bool,
    /// LLM attempts the loop made (a rejected reply is retried up to 3 times).
    llm_calls: u32,
}

fn loop_cases() -> Vec<LoopCase> {
    vec![
        LoopCase {
            name: "a good fix",
            reply: |w| envelope(w, &gap_with(good_fix())),
            repaired: true,
            llm_calls: 1,
        },
        LoopCase {
            name: "the seed's shape: a name, no schema",
            reply: |w| envelope(w, &seed_gap_reply()),
            repaired: false,
            llm_calls: 3,
        },
        LoopCase {
            name: "a hallucinated predicate",
            reply: |w| envelope(w, &gap_with(with_effect("(and (microwave-running ?m))"))),
            repaired: false,
            llm_calls: 3,
        },
        LoopCase {
            name: "a hallucinated action in add-precondition",
            reply: |w| {
                envelope(
                    w,
                    &gap_with(
                        json!({"version": 1, "fixes": [{"kind": "add-precondition", "action": "heat-soup", "literal": "(door-closed ?m)"}]}),
                    ),
                )
            },
            repaired: false,
            llm_calls: 3,
        },
        LoopCase {
            name: "a fix that breaks the domain (unknown type)",
            reply: |w| {
                let mut f = good_fix();
                f["fixes"][0]["parameters"][1]["type"] = json!("toaster");
                envelope(w, &gap_with(f))
            },
            repaired: false,
            llm_calls: 3,
        },
        LoopCase {
            name: "a fix that does not make the task solvable",
            reply: |w| envelope(w, &gap_with(with_effect("(and (door-open ?m))"))),
            repaired: false,
            llm_calls: 1,
        },
        LoopCase {
            name: "500 forever",
            reply: |_| status(500, "boom"),
            repaired: false,
            llm_calls: 1,
        },
        LoopCase {
            name: "malformed envelope",
            reply: |_| status(200, "{\"content\": [tr"),
            repaired: false,
            llm_calls: 1,
        },
        LoopCase {
            name: "a several-MB reply",
            reply: |_| raw(200, Body::Full(big_body())),
            repaired: false,
            llm_calls: 1,
        },
    ]
}

#[test]
fn gap_analysis_faults_through_the_hybrid_loop() {
    let Some(mw) = input("microwave-flawed") else {
        println!("skipped: domains/microwave-flawed is not in this tree");
        return;
    };
    let mut failures = Vec::new();
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        for case in loop_cases() {
            let reply = case.reply;
            let server = Server::route(move |_| reply(wire));
            let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
            let cache = Cache::open_in_memory().expect("cache");
            // The gap analysis alone: the review of the repaired plan (another mode, which
            // this server does not answer) has its own test in tests/hybrid.rs.
            let options = Options { review_repaired: false, ..Options::default() };
            let (out, events) = run_with(&mw, p.as_ref(), &cache, &options);
            let mut problems = Vec::new();
            let entries = cache.list().expect("list").len();
            if case.repaired {
                if out.branch != Branch::Repaired || !out.validated || entries != 2 {
                    problems.push(format!(
                        "not repaired and cached: {:?}, {entries} entries",
                        out.branch
                    ));
                }
            } else {
                if out.branch != Branch::Unsolvable {
                    problems.push(format!("branch {:?}", out.branch));
                }
                if entries != 0 {
                    problems.push(format!("{entries} cache entries"));
                }
                if out.validated || !out.plan.is_empty() {
                    problems.push("a plan is offered".into());
                }
                if out.fixes.iter().any(|f| f.resolves) {
                    problems.push("an unvalidated fix is offered as applicable".into());
                }
            }
            if out.llm_calls != case.llm_calls || out.exchanges.len() as u32 != case.llm_calls {
                problems.push(format!(
                    "{} calls / {} exchanges, expected {}",
                    out.llm_calls,
                    out.exchanges.len(),
                    case.llm_calls
                ));
            }
            if !server.requests().iter().all(|r| mode_of(r) == Some(Mode::GapAnalysisForDomain)) {
                problems.push("a request is not a gap analysis".into());
            }
            if !case.repaired
                && !out.exchanges.iter().any(|e| e.error.is_some())
                && out.fixes.is_empty()
            {
                problems.push("the failure is not in the exchange log".into());
            }
            let recorded = format!(
                "{} {:?}",
                serde_json::to_string(&out.exchanges).unwrap_or_default(),
                events
            );
            if recorded.contains(KEY) {
                problems.push("the key is in the exchanges or events".into());
            }
            for p in problems {
                failures.push(format!("{wire:?} / {}: {p}", case.name));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn beer_review_through_the_hybrid_loop_on_both_wire_formats() {
    let Some(beer) = input("beer") else {
        println!("skipped: domains/beer is not in this tree");
        return;
    };
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let server = Server::route(move |reqs| {
            let last = reqs.last().and_then(mode_of);
            match last {
                Some(Mode::ReviewCommonsense) => envelope(wire, &beer_review()),
                Some(Mode::GenerateFixedPlan) => envelope(wire, &beer_fixed_plan()),
                _ => status(400, "unexpected mode"),
            }
        });
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let cache = Cache::open_in_memory().expect("cache");
        let (out, _) = run(&beer, p.as_ref(), &cache);
        assert_eq!(out.branch, Branch::ReviewedFixed, "{wire:?}");
        assert!(
            out.feedback.iter().any(|f| f.literal.contains("fridge-closed")),
            "{wire:?}: {:?}",
            out.feedback
        );
        assert!(out.validated && out.cached, "{wire:?}");
        assert!(
            out.plan.lines().iter().any(|s| s == "(close-fridge robot)"),
            "{wire:?}: {:?}",
            out.plan
        );
        let modes: Vec<Option<Mode>> = server.requests().iter().map(mode_of).collect();
        assert_eq!(modes.first(), Some(&Some(Mode::ReviewCommonsense)), "{wire:?}");
        // Again: the cached plan, no network at all.
        let before = server.requests().len();
        let (again, _) = run(&beer, p.as_ref(), &cache);
        assert_eq!((again.branch, again.llm_calls), (Branch::CachedPlan, 0), "{wire:?}");
        assert_eq!(server.requests().len(), before, "{wire:?}");
    }
}

#[test]
fn review_faults_through_the_hybrid_loop() {
    let Some(beer) = input("beer") else {
        println!("skipped: domains/beer is not in this tree");
        return;
    };
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        // A fixed plan with a hallucinated action is rejected (three times); the feedback is
        // then compiled into goals and the classical planner closes the fridge itself.
        let server = Server::route(move |reqs| match reqs.last().and_then(mode_of) {
            Some(Mode::ReviewCommonsense) => envelope(wire, &beer_review()),
            _ => envelope(
                wire,
                &json!({"plan": ["(teleport robot fridge)", "(pick-up-beer robot beer-bottle)"]}),
            ),
        });
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let cache = Cache::open_in_memory().expect("cache");
        let (out, _) = run(&beer, p.as_ref(), &cache);
        assert_eq!(out.branch, Branch::ReviewedFixed, "{wire:?}");
        assert_eq!(out.llm_calls, 4, "{wire:?}: 1 review + 3 rejected fixed plans");
        assert!(
            out.validated && !out.plan.iter().any(|s| s.action.contains("teleport")),
            "{wire:?}: {:?}",
            out.plan
        );
        assert!(out.plan.lines().iter().any(|s| s == "(close-fridge robot)"), "{wire:?}");
        let cached = cache.export().expect("export").plans;
        assert_eq!(cached.len(), 1);
        assert_eq!(cached[0].source, cogent::cache::PlanSource::Compiled, "{wire:?}");
        assert!(
            out.exchanges
                .iter()
                .filter(|e| e.error.as_deref().is_some_and(|m| m.contains("teleport")))
                .count()
                == 3
        );

        // Feedback over a predicate the domain does not have: a clear error or a plain
        // outcome, and nothing cached either way.
        let server = Server::route(move |_| {
            envelope(
                wire,
                &json!({"is_good": false, "feedback": [{"issue": "i", "literal": "(fridge-shut)", "reason": "r", "weight": 3}]}),
            )
        });
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let cache = Cache::open_in_memory().expect("cache");
        let mut sink = |_: &Event| {};
        let mut approver = ApproveAll;
        let mut ctx = Context {
            provider: p.as_ref(),
            cache: Some(&cache),
            approver: &mut approver,
            events: &mut sink,
            cancel: CancelToken::new(),
            memory: hybrid::Memory::default(),
        };
        match hybrid::get_plan(&beer, &Options::default(), &mut ctx) {
            Err(e) => assert!(e.to_string().contains("fridge-shut"), "{wire:?}: {e}"),
            Ok(o) => {
                assert!(!o.feedback.iter().any(|f| f.literal.contains("fridge-shut")), "{wire:?}")
            }
        }
        assert_eq!(server.requests().len(), 3, "{wire:?}: the review is retried, bounded");
        assert!(cache.list().expect("list").is_empty(), "{wire:?}: nothing cached");
    }
}

/// The seed's amortised analysis over real HTTP: a server that takes `COGENT_BENCH_DELAY_MS`
/// (default 1000) per call; first pass versus second pass over beer and the flawed
/// microwave. `cargo test --test llm amortised -- --ignored --nocapture`
#[test]
#[ignore = "benchmark: takes several seconds by design"]
fn amortised_workload_over_http() {
    let (Some(beer), Some(mw)) = (input("beer"), input("microwave-flawed")) else {
        println!("skipped: bundled domains missing");
        return;
    };
    let delay =
        std::env::var("COGENT_BENCH_DELAY_MS").ok().and_then(|v| v.parse().ok()).unwrap_or(1000u64);
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let server = Server::route(move |reqs| {
            let mut c = match reqs.last().and_then(mode_of) {
                Some(Mode::ReviewCommonsense) => envelope(wire, &beer_review()),
                Some(Mode::GenerateFixedPlan) => envelope(wire, &beer_fixed_plan()),
                Some(Mode::GapAnalysisForDomain) => envelope(wire, &gap_with(good_fix())),
                _ => status(400, "unexpected"),
            };
            c.delay = Duration::from_millis(delay);
            c
        });
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let cache = Cache::open_in_memory().expect("cache");
        for pass in 1..=3 {
            let started = Instant::now();
            let (a, _) = run(&beer, p.as_ref(), &cache);
            let (b, _) = run(&mw, p.as_ref(), &cache);
            println!(
                "{wire:?} pass {pass}: {:>9.1?} | beer {:?} ({} LLM calls) | microwave {:?} ({} LLM calls)",
                started.elapsed(), a.branch, a.llm_calls, b.branch, b.llm_calls
            );
        }
    }
    // Transport overhead on loopback, no delay.
    let server = Server::start(vec![ok_json(&openai_envelope(&beer_review().to_string()))]);
    let p = provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new());
    let n = 200u32;
    let started = Instant::now();
    for _ in 0..n {
        complete_typed::<ReviewReply>(p.as_ref(), &review_request(), 1).expect("reply");
    }
    println!(
        "loopback round trip incl. parse: {:?} per call over {n} calls",
        started.elapsed() / n
    );
}

/// `run-scene --llm openai` against the local server: the image and the goal go to the
/// model, the plan is reviewed by it, and nothing enters the cache until it is approved.
#[test]
fn run_scene_with_a_vision_model_caches_nothing_before_approval() {
    let wire = Wire::OpenAi;
    let seen = json!({"facts": [
        "(on-platform cube-a platform-a)", "(on-platform cube-b platform-a)",
        "(cube-side-up cube-a side-red)", "(cube-side-up cube-b side-red)"]});
    // Each run looks twice: at the start (the cube on its platform) and after executing
    // (the cube in the hand).
    let held = json!({"facts": [
        "(holding cube-a)", "(on-platform cube-b platform-a)", "(cube-side-up cube-b side-red)"]});
    let server = Server::route(move |reqs| match reqs.last().and_then(mode_of) {
        Some(Mode::PerceiveScene) => {
            let looks = reqs.iter().filter(|r| mode_of(r) == Some(Mode::PerceiveScene)).count();
            envelope(wire, if looks % 2 == 1 { &seen } else { &held })
        }
        Some(Mode::ParseGoal) => envelope(wire, &json!({"atoms": ["(holding cube-a)"]})),
        _ => envelope(wire, &json!({"is_good": true, "feedback": []})),
    });
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("config.toml");
    std::fs::write(&config, "").expect("config");
    let cache = dir.path().join("cache.sqlite");
    let run = |approve: &str| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_cogent"))
            .args(["run-scene", "domains/cube-tabletop/domain.pddl", "--scene"])
            .args(["cube-tabletop", "--goal", "pick up cube-a", "--llm", "openai"])
            .args(["--approve", approve, "--json", "--cache"])
            .arg(&cache)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .env("COGENT_CONFIG", &config)
            .env("OPENAI_BASE_URL", format!("{}/v1", server.base))
            .env("OPENAI_API_KEY", KEY)
            .env_remove("COGENT_CACHE")
            .output()
            .expect("run cogent");
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}{err}"));
        (out.status.code(), v, err)
    };
    let rows = || {
        let c = Cache::open(&cache).expect("open cache");
        let e = c.export().expect("export");
        (e.plans.len(), e.flaws.len())
    };
    let (code, r, err) = run("none");
    assert_eq!(code, Some(0), "{r}\n{err}");
    let perceive = r["stages"].as_array().and_then(|a| a.iter().find(|s| s["stage"] == "perceive"));
    assert_eq!(perceive.map(|p| p["reader"].clone()), Some(json!("vlm")), "{r}");
    assert_eq!(r["goal"], json!(["(holding cube-a)"]));
    assert_eq!(r["plan"], json!(["(pick-up cube-a platform-a)"]));
    assert_eq!(r["cached"], false, "{r}");
    assert_eq!(rows(), (0, 0), "nothing is cached without approval");
    // The model saw the rendered image (capped at 512 px) and named no key anywhere.
    let reqs = server.requests();
    let modes: Vec<Option<Mode>> = reqs.iter().map(mode_of).collect();
    assert_eq!(modes.first(), Some(&Some(Mode::PerceiveScene)), "{modes:?}");
    assert!(
        modes.contains(&Some(Mode::ParseGoal)) && modes.contains(&Some(Mode::ReviewCommonsense))
    );
    let url = reqs[0].body["messages"][1]["content"][1]["image_url"]["url"].as_str().expect("url");
    let b64 = url.strip_prefix("data:image/png;base64,").expect("a PNG data URL");
    assert_eq!(crate::perceive::decode_png_b64(b64), (cogent::vision::vlm::MAX_IMAGE_SIDE, 384));
    assert!(!r.to_string().contains(KEY) && !err.contains(KEY));
    // Approved: the same scene's plan is cached, and the third look is a cache hit.
    let (code, r, err) = run("all");
    assert_eq!(code, Some(0), "{r}\n{err}");
    assert_eq!((r["cache"].as_str(), r["cached"].as_bool()), (Some("miss"), Some(true)));
    assert_eq!(rows(), (1, 0));
    let before = server.requests().len();
    let (code, again, err) = run("all");
    assert_eq!(code, Some(0), "{again}\n{err}");
    assert_eq!(
        (again["cache"].as_str(), again["signature"].clone()),
        (Some("hit"), r["signature"].clone())
    );
    // A cache hit asks the model only to look (and at the end) and to parse the goal.
    let modes: Vec<Option<Mode>> = server.requests()[before..].iter().map(mode_of).collect();
    assert!(!modes.contains(&Some(Mode::ReviewCommonsense)), "{modes:?}");
}
