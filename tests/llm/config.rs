//! Configuration: the file, the environment, errors with file and line.

use crate::support::*;

#[test]
fn config_file_and_environment() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("config.toml");
    std::fs::write(
        &path,
        "provider = \"openai\"\nmax_attempts = 4\n[openai]\nmodel = \"llama3.1\"\nbase_url = \"http://127.0.0.1:11434/v1\"\nstructured = \"json-object\"\n\
         [anthropic]\napi_key = \"from-file-key\"\n[transport]\ntimeout_secs = 7.5\nmax_retries = 5\nmax_reply_bytes = 1000\n",
    )
    .expect("write");
    let none = |_: &str| None::<String>;
    let c = LlmConfig::resolve(Some(&path), none).expect("config");
    assert_eq!(c.provider, ProviderKind::OpenAi);
    assert_eq!(c.max_attempts, 4);
    assert_eq!(c.openai.model, "llama3.1");
    assert_eq!(c.openai.base_url, "http://127.0.0.1:11434/v1");
    assert_eq!(c.openai.structured, openai::Structured::JsonObject);
    assert_eq!(c.openai.transport.timeout, Duration::from_millis(7500));
    assert_eq!(c.anthropic.transport.max_retries, 5);
    assert_eq!(c.openai.transport.max_reply_bytes, 1000);
    assert_eq!(c.anthropic.api_key.as_ref().map(|k| k.expose()), Some("from-file-key"));
    assert!(!format!("{c:?}").contains("from-file-key"), "Debug must redact keys");

    let env = |k: &str| {
        match k {
            "COGENT_LLM" => Some("anthropic"),
            "ANTHROPIC_API_KEY" => Some(KEY),
            "ANTHROPIC_BASE_URL" => Some("http://127.0.0.1:9"),
            "ANTHROPIC_MODEL" => Some("claude-opus-4-1"),
            "OPENAI_MODEL" => Some("qwen2.5"),
            "OPENAI_BASE_URL" => Some("http://localhost:8000/v1"),
            _ => None,
        }
        .map(str::to_string)
    };
    let c = LlmConfig::resolve(Some(&path), env).expect("config");
    assert_eq!(c.provider, ProviderKind::Anthropic);
    assert_eq!(c.anthropic.api_key.as_ref().map(|k| k.expose()), Some(KEY));
    assert_eq!(c.anthropic.base_url, "http://127.0.0.1:9");
    assert_eq!(c.anthropic.model, "claude-opus-4-1");
    assert_eq!(c.openai.model, "qwen2.5");
    assert_eq!(c.openai.base_url, "http://localhost:8000/v1");
    assert_no_key("config Debug", &format!("{c:?}"));

    // No file, no environment: offline, the documented defaults.
    let d = LlmConfig::resolve(None, none).expect("defaults");
    assert_eq!(d.provider, ProviderKind::Offline);
    assert_eq!(d.anthropic.model, "claude-sonnet-4-5");
    assert!(d.build_provider(&ProviderKind::Offline, CancelToken::new()).expect("ok").is_none());
    assert!(matches!(
        d.build_provider(&ProviderKind::Anthropic, CancelToken::new()),
        Err(LlmError::MissingKey { .. })
    ));
    let replay: ProviderKind = "replay:sessions/a.jsonl".parse().expect("replay");
    assert_eq!(replay, ProviderKind::Replay("sessions/a.jsonl".into()));
    assert!("gpt".parse::<ProviderKind>().is_err());
}

#[test]
fn bad_config_names_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases = [
        ("provider = \"openai\"\n[openai]\nmodel = 42\n", ":3:"),
        ("provider = \"openai\"\n\n[transport]\ntimeout = 3\n", ":4:"),
        ("provider = \"openai\n", ":1:"),
    ];
    for (i, (text, line)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&path, text).expect("write");
        let e = LlmConfig::resolve(Some(&path), |_| None).expect_err("must fail");
        let msg = e.to_string();
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(msg.contains(line), "{msg} should point at {line}");
    }
    let path = dir.path().join("bad-provider.toml");
    std::fs::write(&path, "provider = \"gpt\"\n").expect("write");
    let msg = LlmConfig::resolve(Some(&path), |_| None).expect_err("must fail").to_string();
    assert!(msg.contains("unknown LLM provider") && msg.contains("bad-provider.toml"), "{msg}");
    let missing = dir.path().join("absent.toml");
    assert!(LlmConfig::resolve(Some(&missing), |_| None).is_err());
}

#[test]
fn providers_from_config_speak_to_the_configured_base() {
    let server = Server::start(vec![ok_json(&anthropic_envelope(&beer_review()))]);
    let base = server.base.clone();
    let env = move |k: &str| match k {
        "ANTHROPIC_API_KEY" => Some(KEY.to_string()),
        "ANTHROPIC_BASE_URL" => Some(base.clone()),
        _ => None,
    };
    let c = LlmConfig::resolve(None, env).expect("config");
    let p = c
        .build_provider(&ProviderKind::Anthropic, CancelToken::new())
        .expect("build")
        .expect("network provider");
    assert_eq!((p.name(), p.model()), ("anthropic", "claude-sonnet-4-5"));
    let (r, _) = complete_typed::<ReviewReply>(p.as_ref(), &review_request(), 1).expect("reply");
    assert!(!r.is_good);
    assert_eq!(server.requests()[0].header("x-api-key"), Some(KEY));
    assert!(server.requests()[0].raw_head.starts_with("POST /v1/messages HTTP/1.1"));
}
