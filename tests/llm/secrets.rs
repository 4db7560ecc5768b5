//! Secrets never reach a written byte, and parsers never panic.

use crate::support::*;

#[test]
fn the_key_never_reaches_a_written_byte() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg_path = dir.path().join("config.toml");
    std::fs::write(&cfg_path, format!("[openai]\napi_key = \"{KEY}\"\n")).expect("write config");
    let server = Server::start(vec![
        status(500, "oops"),
        envelope(Wire::Anthropic, &json!({"wrong": true})),
        envelope(Wire::Anthropic, &full_gap_reply()),
    ]);
    let base = server.base.clone();
    let env = move |k: &str| match k {
        "ANTHROPIC_API_KEY" => Some(KEY.to_string()),
        "ANTHROPIC_BASE_URL" => Some(base.clone()),
        _ => None,
    };
    let cfg = LlmConfig::resolve(Some(&cfg_path), env).expect("config");
    let p = cfg
        .build_provider(&ProviderKind::Anthropic, CancelToken::new())
        .expect("build")
        .expect("provider");
    let mut log = Vec::new();
    let req = gap_request();
    let reply =
        complete_typed_logged::<GapAnalysisReply, _>(p.as_ref(), &req, 3, |_| Ok(()), &mut log)
            .expect("reply");

    // Everything a session would write: the exchange log, the cache file (and its WAL), an export.
    let session = dir.path().join("session.jsonl");
    let lines: Vec<String> = log.iter().map(|e| serde_json::to_string(e).expect("json")).collect();
    std::fs::write(&session, lines.join("\n")).expect("write session");
    let cache = cogent::cache::Cache::open(dir.path().join("cache.sqlite")).expect("cache");
    cache
        .put_flaw(&cogent::cache::KnownFlaw {
            signature: "ab".repeat(32),
            domain_fp: "cd".repeat(32),
            fixes: reply.fixes.clone().expect("fixes"),
            rationale: reply.rationale.clone(),
            model: log.last().map(|e| e.model.clone()),
            prompt_sha: log.last().map(|e| e.prompt_sha.clone()),
            approved_by: "test".into(),
            approved_at: cogent::cache::now_rfc3339(),
            provenance: cogent::cache::Provenance::default(),
        })
        .expect("put");
    std::fs::write(
        dir.path().join("export.json"),
        serde_json::to_string(&cache.export().expect("export")).expect("json"),
    )
    .expect("write export");
    let debug_dump = format!("{cfg:?} {log:?} {reply:?}");
    assert_no_key("Debug output", &debug_dump);

    let mut scanned = 0;
    for entry in std::fs::read_dir(dir.path()).expect("read dir") {
        let path = entry.expect("entry").path();
        if path == cfg_path {
            continue; // the user's own config file holds the key by their choice
        }
        let bytes = std::fs::read(&path).expect("read");
        let hay = String::from_utf8_lossy(&bytes);
        assert!(!hay.contains(KEY), "{} contains the key", path.display());
        assert!(
            !hay.to_lowercase().contains("x-api-key"),
            "{} contains an auth header",
            path.display()
        );
        assert!(
            !hay.to_lowercase().contains("authorization"),
            "{} contains an auth header",
            path.display()
        );
        scanned += 1;
    }
    assert!(scanned >= 3, "scanned {scanned} files");
    // The key did go where it belongs: the request header.
    assert!(server.requests().iter().all(|r| r.header("x-api-key") == Some(KEY)));
}

#[test]
fn reply_parsers_never_panic_on_prefixes_or_noise() {
    let texts = [
        full_gap_reply().to_string(),
        beer_review().to_string(),
        format!("Prose ü ✓ before\n```json\n{}\n```\ntrailing «»", beer_fixed_plan()),
        "{\"a\": \"\\\"}\\\\\", \"b\": [{\"c\": \"}\"}]}".to_string(),
    ];
    for text in &texts {
        for (i, _) in text.char_indices() {
            let prefix = &text[..i];
            let _ = parse_reply::<GapAnalysisReply>(prefix);
            let _ = parse_reply::<ReviewReply>(prefix);
            let _ = parse_reply::<FixedPlanReply>(prefix);
            let _ = parse_reply::<ParseGoalReply>(prefix);
            let _ = parse_reply::<SubgoalsReply>(prefix);
            if i + 1 < text.len() && text.starts_with('{') {
                assert!(
                    parse_reply::<GapAnalysisReply>(prefix).is_err(),
                    "a strict prefix parsed: {prefix}"
                );
            }
        }
        for s in text.split_whitespace() {
            let _ = normalize_step(s);
            let _ = cogent::llm::reply::is_pddl_literal(s);
        }
    }
}

#[test]
fn retry_observer_sees_each_retry_with_its_wait() {
    let server = Server::start(vec![
        with_header(status(429, "{}"), "retry-after", "1"),
        status(503, ""),
        ok_json(&anthropic_envelope(&beer_review())),
    ]);
    let seen: Arc<Mutex<Vec<cogent::llm::transport::RetryNotice>>> = Arc::default();
    let sink = Arc::clone(&seen);
    let cfg = AnthropicConfig {
        base_url: server.base.clone(),
        api_key: Some(ApiKey::new(KEY)),
        transport: fast_transport(),
        ..Default::default()
    };
    let p = AnthropicProvider::new(cfg, CancelToken::new())
        .expect("provider")
        .with_retry_observer(Arc::new(move |n| sink.lock().expect("lock").push(n.clone())));
    p.complete(&review_request()).expect("third attempt succeeds");
    let seen = seen.lock().expect("lock").clone();
    assert_eq!(seen.len(), 2, "{seen:?}");
    assert_eq!(
        (seen[0].attempt, seen[0].reason.as_str(), seen[0].wait),
        (1, "HTTP 429", Duration::from_secs(1))
    );
    assert_eq!((seen[1].attempt, seen[1].reason.as_str()), (2, "HTTP 503"));
    assert!(
        seen[1].wait <= Duration::from_millis(40),
        "backoff is the configured one: {:?}",
        seen[1].wait
    );
    assert!(seen.iter().all(|n| n.url.ends_with("/v1/messages")));
}

#[test]
fn config_prompt_set_uses_the_prompts_dir() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("parse_goal.md"), "<!-- user -->\nCustom {{goal_text}}\n")
        .expect("write");
    let d = dir.path().display().to_string();
    let c = LlmConfig::resolve(None, move |k| (k == "COGENT_PROMPTS").then(|| d.clone()))
        .expect("config");
    let r = c.prompt_set().render(Mode::ParseGoal, &[("goal_text", "beer")]).expect("render");
    assert_eq!(r.prompt, "Custom beer");
    let b = LlmConfig::default()
        .prompt_set()
        .render(Mode::ParseGoal, &vars_for(Mode::ParseGoal))
        .expect("builtin");
    assert!(b.prompt.contains("put the beer on the table"));
}
