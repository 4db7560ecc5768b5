//! The Anthropic and OpenAI wire formats, each against a scripted local server.

use crate::support::*;

#[test]
fn anthropic_wire_format_and_seed_gap_reply() {
    let server = Server::start(vec![ok_json(&anthropic_envelope(&seed_gap_reply()))]);
    let p = provider(Wire::Anthropic, &server.base, fast_transport(), CancelToken::new());
    let req = gap_request();
    let (reply, log): (GapAnalysisReply, Vec<Exchange>) =
        complete_typed(p.as_ref(), &req, 2).expect("typed reply");

    let reqs = server.requests();
    assert_eq!(reqs.len(), 1);
    let r = &reqs[0];
    assert_eq!(r.path, "/v1/messages");
    assert_eq!(r.header("x-api-key"), Some(KEY));
    assert_eq!(r.header("anthropic-version"), Some("2023-06-01"));
    assert_eq!(r.header("content-type"), Some("application/json"));
    assert_eq!(r.body["model"], "claude-sonnet-4-5");
    assert!(r.body["max_tokens"].as_u64().is_some_and(|n| n > 0));
    assert_eq!(r.body["system"], Value::String(req.system.clone()));
    assert_eq!(r.body["messages"][0]["role"], "user");
    assert_eq!(r.body["messages"][0]["content"], Value::String(req.prompt.clone()));
    assert_eq!(r.body["tools"][0]["name"], "reply");
    assert_eq!(r.body["tools"][0]["input_schema"], GapAnalysisReply::schema());
    assert_eq!(r.body["tool_choice"], json!({"type": "tool", "name": "reply"}));

    // The seed's shape parses, but names the action only: the loop must follow up.
    assert_eq!(reply.missing_actions, vec!["turn-on-microwave"]);
    assert_eq!(reply.missing_preconditions[0].action, "wait-finish");
    assert!(reply.fixes.is_none());
    assert!(reply.needs_follow_up());
    assert!(reply.follow_up_prompt().contains("turn-on-microwave"));
    // The seed's suggested plan has a step that is not even a step.
    assert_eq!(normalize_step(&reply.suggested_plan[5]), None);

    assert_eq!(log.len(), 1);
    assert_eq!(log[0].mode, Mode::GapAnalysisForDomain);
    assert_eq!(log[0].prompt_sha, req.prompt_sha);
    assert_eq!(log[0].model, "claude-sonnet-4-5-20250929");
    assert_eq!(log[0].usage.map(|u| u.output_tokens), Some(321));
    assert!(log[0].error.is_none());
}

#[test]
fn anthropic_full_fix_set_parses_to_the_fix_model() {
    let server = Server::start(vec![ok_json(&anthropic_envelope(&full_gap_reply()))]);
    let p = provider(Wire::Anthropic, &server.base, fast_transport(), CancelToken::new());
    let (reply, _) =
        complete_typed::<GapAnalysisReply>(p.as_ref(), &gap_request(), 1).expect("reply");
    assert!(!reply.needs_follow_up());
    let fixes = reply.fixes.expect("fixes");
    assert_eq!(fixes.version, 1);
    match &fixes.fixes[0] {
        Fix::AddAction { name, parameters, effect, .. } => {
            assert_eq!(name, "turn-on-microwave");
            assert_eq!(parameters.len(), 3);
            assert_eq!(parameters[1].ty, "microwave");
            assert_eq!(effect, "(and (microwave-on ?m))");
        }
        other => panic!("expected add-action, got {other:?}"),
    }
}

#[test]
fn anthropic_json_text_mode_tolerates_fence_and_prose() {
    let text =
        format!("Sure. Here is the review:\n```json\n{}\n```\nHope this helps.", beer_review());
    let env = json!({"model": "m", "content": [{"type": "text", "text": text}], "stop_reason": "end_turn"});
    let server = Server::start(vec![ok_json(&env)]);
    let cfg = AnthropicConfig {
        base_url: server.base.clone(),
        api_key: Some(ApiKey::new(KEY)),
        structured: cogent::llm::anthropic::Structured::JsonText,
        transport: fast_transport(),
        ..Default::default()
    };
    let p = AnthropicProvider::new(cfg, CancelToken::new()).expect("provider");
    let (reply, _) = complete_typed::<ReviewReply>(&p, &review_request(), 1).expect("reply");
    assert!(!reply.is_good);
    assert_eq!(reply.feedback[0].literal, "(fridge-closed)");
    let r = &server.requests()[0];
    assert!(r.body.get("tools").is_none());
    assert!(
        r.body["system"].as_str().is_some_and(|s| s.contains("\"is_good\"")),
        "schema is in the system prompt"
    );
}

#[test]
fn anthropic_requires_a_key() {
    let r = AnthropicProvider::new(AnthropicConfig::default(), CancelToken::new());
    assert!(matches!(r, Err(LlmError::MissingKey { ref var, .. }) if var == "ANTHROPIC_API_KEY"));
    let cfg = AnthropicConfig { api_key: Some(ApiKey::new(KEY)), ..Default::default() };
    let p = AnthropicProvider::new(cfg, CancelToken::new()).expect("provider");
    assert_no_key("AnthropicProvider Debug", &format!("{p:?}"));
    let cfg = OpenAiConfig { api_key: Some(ApiKey::new(KEY)), ..Default::default() };
    let p = OpenAiProvider::new(cfg, CancelToken::new()).expect("provider");
    assert_no_key("OpenAiProvider Debug", &format!("{p:?}"));
}

#[test]
fn openai_wire_format_and_beer_review() {
    let server = Server::start(vec![ok_json(&openai_envelope(&beer_review().to_string()))]);
    let p = provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new());
    let req = review_request();
    let (reply, log) = complete_typed::<ReviewReply>(p.as_ref(), &req, 1).expect("reply");
    let r = &server.requests()[0];
    assert_eq!(r.path, "/v1/chat/completions");
    assert_eq!(r.header("authorization").map(str::to_string), Some(format!("Bearer {KEY}")));
    assert_eq!(r.header("content-type"), Some("application/json"));
    assert!(r.header("x-api-key").is_none());
    assert_eq!(r.body["model"], "gpt-4o-mini");
    assert_eq!(r.body["messages"][0], json!({"role": "system", "content": req.system}));
    assert_eq!(r.body["messages"][1], json!({"role": "user", "content": req.prompt}));
    assert_eq!(r.body["response_format"]["type"], "json_schema");
    assert_eq!(r.body["response_format"]["json_schema"]["name"], "review_commonsense");
    assert_eq!(r.body["response_format"]["json_schema"]["strict"], true);
    assert_eq!(r.body["response_format"]["json_schema"]["schema"], ReviewReply::schema());
    assert_eq!(reply.feedback[0].weight, Some(5));
    assert_eq!(log[0].usage.map(|u| (u.input_tokens, u.output_tokens)), Some((900, 120)));
    assert_eq!(log[0].model, "gpt-4o-mini-2024-07-18");
}

#[test]
fn openai_without_key_sends_no_authorization() {
    let server = Server::start(vec![ok_json(&openai_envelope(&beer_fixed_plan().to_string()))]);
    let cfg = OpenAiConfig {
        base_url: format!("{}/v1", server.base),
        transport: fast_transport(),
        ..Default::default()
    };
    let p = OpenAiProvider::new(cfg, CancelToken::new()).expect("provider");
    let req = prompt::render(
        Mode::GenerateFixedPlan,
        &[("domain", "d"), ("problem", "p"), ("plan", "(a)"), ("feedback", "(fridge-closed)")],
    )
    .expect("render")
    .request();
    let (reply, _) = complete_typed::<FixedPlanReply>(&p, &req, 1).expect("reply");
    let plan = reply.plan().expect("the plan parses");
    assert_eq!(plan.len(), 8);
    assert_eq!(plan[3].to_string(), "(close-fridge robot)");
    assert!(server.requests()[0].header("authorization").is_none());
}

#[test]
fn openai_falls_back_when_json_schema_is_refused() {
    let refusal = r#"{"error":{"message":"Invalid parameter: 'response_format' of type 'json_schema' is not supported with this model."}}"#;
    let server = Server::start(vec![
        status(400, refusal),
        status(400, r#"{"error":"response_format json_object unsupported"}"#),
        ok_json(&openai_envelope(&format!(
            "The goal atoms: {}",
            json!({"atoms": ["(on-table beer-bottle)"]})
        ))),
    ]);
    let cfg = OpenAiConfig {
        base_url: format!("{}/v1", server.base),
        transport: fast_transport(),
        ..Default::default()
    };
    let p = OpenAiProvider::new(cfg, CancelToken::new()).expect("provider");
    let req = prompt::render(
        Mode::ParseGoal,
        &[("domain", "d"), ("objects", "beer-bottle"), ("goal_text", "beer on the table")],
    )
    .expect("render")
    .request();
    let (reply, _) = complete_typed::<ParseGoalReply>(&p, &req, 1).expect("reply");
    assert_eq!(reply.atoms, vec!["(on-table beer-bottle)"]);
    let reqs = server.requests();
    assert_eq!(reqs.len(), 3);
    assert_eq!(reqs[0].body["response_format"]["type"], "json_schema");
    assert_eq!(reqs[1].body["response_format"]["type"], "json_object");
    assert!(reqs[2].body.get("response_format").is_none());
    assert!(reqs[2].body["messages"][0]["content"]
        .as_str()
        .is_some_and(|s| s.contains("\"atoms\"")));
    assert_eq!(p.structured(), openai::Structured::Plain, "the working level is remembered");
}
