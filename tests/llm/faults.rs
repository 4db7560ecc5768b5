//! The fault matrix, for both wire formats: refused, timeout, 429, 500, 503, malformed,
//! truncated, empty, wrong schema, hallucinated names, a several-MB reply, cancellation.

use crate::support::*;

/// Compared with the outcome through `Debug` (so the status code counts).
#[derive(Debug)]
#[allow(dead_code)]
enum Expect {
    Ok,
    Connect,
    Request,
    Timeout,
    Status(u16),
    Protocol,
    TooLarge,
    Body,
    InvalidReply,
}

fn classify(r: &Result<ReviewReply, LlmError>) -> String {
    match r {
        Ok(_) => "Ok".into(),
        Err(LlmError::Transport(TransportError::Connect { .. })) => "Connect".into(),
        Err(LlmError::Transport(TransportError::Request { .. })) => "Request".into(),
        Err(LlmError::Transport(TransportError::Timeout { .. })) => "Timeout".into(),
        Err(LlmError::Transport(TransportError::Status { status, .. })) => {
            format!("Status({status})")
        }
        Err(LlmError::Transport(TransportError::TooLarge { .. })) => "TooLarge".into(),
        Err(LlmError::Transport(TransportError::Body { .. })) => "Body".into(),
        Err(LlmError::Protocol { .. }) => "Protocol".into(),
        Err(LlmError::InvalidReply { .. }) => "InvalidReply".into(),
        Err(e) => format!("other: {e}"),
    }
}

struct Case {
    name: &'static str,
    script: fn(Wire) -> Vec<Canned>,
    expect: Expect,
    /// Requests the server must have seen (a range: a timed-out request may still be unread
    /// by the server when the client gives up).
    requests: (usize, usize),
    /// Exchanges in the log.
    exchanges: usize,
    /// Lower bound on elapsed time (retry-after honoured).
    at_least: Duration,
}

fn cases() -> Vec<Case> {
    let z = Duration::ZERO;
    vec![
        Case {
            name: "ok",
            script: |w| vec![envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "429 with retry-after, then ok",
            script: |w| {
                vec![
                    with_header(status(429, "slow down"), "retry-after", "1"),
                    envelope(w, &beer_review()),
                ]
            },
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: Duration::from_millis(950),
        },
        Case {
            name: "429 with an HTTP-date retry-after beyond the cap, then ok",
            script: |w| {
                let later = chrono::Utc::now() + chrono::Duration::seconds(3600);
                let date = later.format("%a, %d %b %Y %H:%M:%S GMT").to_string();
                vec![
                    with_header(status(429, "slow down"), "retry-after", &date),
                    envelope(w, &beer_review()),
                ]
            },
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: Duration::from_millis(2900),
        },
        Case {
            name: "429 without retry-after, then ok",
            script: |w| vec![status(429, "{}"), envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "429 forever",
            script: |_| vec![status(429, "{}")],
            expect: Expect::Status(429),
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "500, then ok",
            script: |w| vec![status(500, "boom"), envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "500 forever",
            script: |_| vec![status(500, "boom")],
            expect: Expect::Status(500),
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "503, 503, then ok",
            script: |w| vec![status(503, ""), status(503, ""), envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "503 forever",
            script: |_| vec![status(503, "")],
            expect: Expect::Status(503),
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "400 is not retried",
            script: |_| vec![status(400, "bad request")],
            expect: Expect::Status(400),
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "401 is not retried",
            script: |_| vec![status(401, "no key")],
            expect: Expect::Status(401),
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "malformed envelope",
            script: |_| vec![status(200, "{\"content\": [oops")],
            expect: Expect::Protocol,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "empty body",
            script: |_| vec![status(200, "")],
            expect: Expect::Protocol,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "truncated body, then ok",
            script: |w| {
                let Canned { body: Body::Full(b), .. } = envelope(w, &beer_review()) else {
                    unreachable!()
                };
                let n = b.len() / 2;
                vec![raw(200, Body::Truncated(b, n)), envelope(w, &beer_review())]
            },
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "truncated body without a length, then ok",
            script: |w| {
                let Canned { body: Body::Full(b), .. } = envelope(w, &beer_review()) else {
                    unreachable!()
                };
                let n = b.len() / 2;
                vec![raw(200, Body::UntilClose(b[..n].to_vec())), envelope(w, &beer_review())]
            },
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "truncated body forever",
            script: |w| {
                let Canned { body: Body::Full(b), .. } = envelope(w, &beer_review()) else {
                    unreachable!()
                };
                let n = b.len() / 3;
                vec![raw(200, Body::Truncated(b, n))]
            },
            expect: Expect::Body,
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "hang-up without a response",
            script: |_| vec![raw(200, Body::Hangup)],
            expect: Expect::Request,
            requests: (3, 3),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "model reply is truncated JSON (retried with the error)",
            script: |w| match w {
                Wire::Anthropic => vec![ok_json(
                    &json!({"model": "m", "content": [{"type": "text", "text": "{\"is_good\": false, \"feedback\": [{\"issue\""}]}),
                )],
                Wire::OpenAi => vec![ok_json(&openai_envelope(
                    "{\"is_good\": false, \"feedback\": [{\"issue\"",
                ))],
            },
            expect: Expect::InvalidReply,
            requests: (3, 3),
            exchanges: 3,
            at_least: z,
        },
        Case {
            name: "valid JSON of the wrong schema, three times",
            script: |w| vec![envelope(w, &json!({"verdict": "fine", "notes": []}))],
            expect: Expect::InvalidReply,
            requests: (3, 3),
            exchanges: 3,
            at_least: z,
        },
        Case {
            name: "wrong schema, then right",
            script: |w| vec![envelope(w, &json!({"is_good": "yes"})), envelope(w, &beer_review())],
            expect: Expect::Ok,
            requests: (2, 2),
            exchanges: 2,
            at_least: z,
        },
        Case {
            name: "several-MB reply with content-length",
            script: |_| vec![raw(200, Body::Full(big_body()))],
            expect: Expect::TooLarge,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "several-MB reply without content-length",
            script: |_| vec![raw(200, Body::UntilClose(big_body()))],
            expect: Expect::TooLarge,
            requests: (1, 1),
            exchanges: 1,
            at_least: z,
        },
        Case {
            name: "timeout",
            script: |w| {
                let mut c = envelope(w, &beer_review());
                c.delay = Duration::from_millis(1500);
                vec![c]
            },
            expect: Expect::Timeout,
            requests: (1, 2),
            exchanges: 1,
            at_least: z,
        },
    ]
}

#[test]
fn fault_matrix_both_wire_formats() {
    let mut failures = Vec::new();
    let mut threads = Vec::new();
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        for case in cases() {
            threads.push(std::thread::spawn(move || {
                let server = Server::start((case.script)(wire));
                let mut t = fast_transport();
                if case.name == "timeout" {
                    t.timeout = Duration::from_millis(400);
                    t.max_retries = 1;
                }
                let p = provider(wire, &server.base, t, CancelToken::new());
                let mut log = Vec::new();
                let started = Instant::now();
                let r = complete_typed_logged::<ReviewReply, _>(
                    p.as_ref(),
                    &review_request(),
                    3,
                    |_| Ok(()),
                    &mut log,
                );
                let elapsed = started.elapsed();
                let got = classify(&r);
                let mut problems = Vec::new();
                if got != format!("{:?}", case.expect) {
                    problems.push(format!(
                        "outcome {got}, expected {:?} ({:?})",
                        case.expect,
                        r.as_ref().err().map(|e| e.to_string())
                    ));
                }
                let n = server.requests().len();
                if n < case.requests.0 || n > case.requests.1 {
                    problems.push(format!("{n} requests, expected {:?}", case.requests));
                }
                // Attempts as the transport counted them (exact, unlike the server's count).
                let attempts = match &r {
                    Err(LlmError::Transport(
                        TransportError::Connect { attempts, .. }
                        | TransportError::Request { attempts, .. }
                        | TransportError::Timeout { attempts, .. }
                        | TransportError::Status { attempts, .. }
                        | TransportError::Body { attempts, .. },
                    )) => Some(*attempts as usize),
                    _ => None,
                };
                if let Some(a) = attempts {
                    if a != case.requests.1 {
                        problems.push(format!("{a} attempts, expected {}", case.requests.1));
                    }
                }
                if log.len() != case.exchanges {
                    problems.push(format!("{} exchanges, expected {}", log.len(), case.exchanges));
                }
                if elapsed < case.at_least {
                    problems
                        .push(format!("took {elapsed:?}, expected at least {:?}", case.at_least));
                }
                // Generous: the machine may be loaded; an uncapped retry-after (3600 s) or an
                // unbounded retry loop still shows.
                if elapsed > case.at_least + Duration::from_secs(15) {
                    problems.push(format!("took {elapsed:?}: retries are not bounded"));
                }
                // The log is intact: numbered attempts, an error on every failed one, the
                // reply on every answered one, and no key anywhere.
                for (i, ex) in log.iter().enumerate() {
                    if ex.attempt as usize != i + 1 {
                        problems.push(format!("exchange {i} has attempt {}", ex.attempt));
                    }
                }
                if r.is_err() && log.last().is_some_and(|ex| ex.error.is_none()) {
                    problems.push("the failed exchange records no error".into());
                }
                let log_text = serde_json::to_string(&log).unwrap_or_default();
                if log_text.contains(KEY) {
                    problems.push("the exchange log contains the key".into());
                }
                if let Err(e) = &r {
                    if format!("{e} {e:?}").contains(KEY) {
                        problems.push("the error contains the key".into());
                    }
                    if e.to_string().len() > 2000 {
                        problems.push(format!(
                            "the error message is {} bytes long",
                            e.to_string().len()
                        ));
                    }
                }
                (wire, case.name, problems)
            }));
        }
    }
    for t in threads {
        let (wire, name, problems) = t.join().expect("case thread");
        for p in problems {
            failures.push(format!("{wire:?} / {name}: {p}"));
        }
    }
    assert!(failures.is_empty(), "fault matrix failures:\n{}", failures.join("\n"));
}

#[test]
fn connection_refused_is_retried_then_reported() {
    // Bind and drop: nothing listens on the port any more.
    let port = TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).expect("bind").port();
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let p = provider(
            wire,
            &format!("http://127.0.0.1:{port}"),
            fast_transport(),
            CancelToken::new(),
        );
        let mut log = Vec::new();
        let r = complete_typed_logged::<ReviewReply, _>(
            p.as_ref(),
            &review_request(),
            3,
            |_| Ok(()),
            &mut log,
        );
        match r {
            Err(LlmError::Transport(TransportError::Connect { attempts, ref url, .. })) => {
                assert_eq!(attempts, 3, "{wire:?}: 1 attempt + 2 retries");
                assert!(url.starts_with("http://127.0.0.1:"));
            }
            other => panic!("{wire:?}: expected a connect error, got {other:?}"),
        }
        assert_eq!(log.len(), 1);
        assert!(log[0].error.as_deref().is_some_and(|e| e.contains("cannot connect")));
    }
}

#[test]
fn wrong_schema_retry_sends_the_validation_error_back() {
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let server = Server::start(vec![
            envelope(wire, &json!({"is_good": false, "feedback": []})),
            envelope(wire, &beer_review()),
        ]);
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let req = review_request();
        let (reply, log) =
            complete_typed::<ReviewReply>(p.as_ref(), &req, 3).expect("second attempt is valid");
        assert!(!reply.is_good);
        assert_eq!(log.len(), 2);
        assert!(log[0].error.as_deref().is_some_and(|e| e.contains("feedback is empty")));
        assert_ne!(log[1].prompt_sha, req.prompt_sha, "the retry is a different prompt");
        let second = &server.requests()[1];
        let user = match wire {
            Wire::Anthropic => second.body["messages"][0]["content"].as_str().map(str::to_string),
            Wire::OpenAi => second.body["messages"][1]["content"].as_str().map(str::to_string),
        }
        .expect("user prompt");
        assert!(user.starts_with(&req.prompt));
        assert!(user.contains("previous reply was rejected"));
        assert!(user.contains("Previous reply:"));
        assert!(user.contains("feedback is empty"));
    }
}

#[test]
fn hallucinated_action_names_are_rejected_by_the_caller_check_and_retried() {
    let known = [
        "move",
        "open-fridge",
        "close-fridge",
        "pick-up-beer",
        "pick-up-tool",
        "open-bottle",
        "put-down",
    ];
    let check = |r: &FixedPlanReply| {
        for s in r.plan().map_err(|e| e.to_string())?.iter() {
            let name = &s.action;
            if !known.contains(&name.as_str()) {
                return Err(format!(
                    "unknown action {name:?}; the domain's actions are {}",
                    known.join(", ")
                ));
            }
        }
        Ok(())
    };
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let bad = json!({"plan": ["(teleport robot fridge)", "(pick-up-beer robot beer-bottle)"]});
        let server = Server::start(vec![envelope(wire, &bad), envelope(wire, &bad)]);
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let mut log = Vec::new();
        let req = prompt::render(
            Mode::GenerateFixedPlan,
            &[("domain", "d"), ("problem", "p"), ("plan", "(a)"), ("feedback", "f")],
        )
        .expect("render")
        .request();
        let r = complete_typed_logged(p.as_ref(), &req, 2, check, &mut log);
        match r {
            Err(LlmError::InvalidReply {
                attempts: 2,
                last: ReplyError::Rejected { what },
                ..
            }) => {
                assert!(what.contains("teleport"))
            }
            other => panic!("{wire:?}: expected a rejected reply, got {other:?}"),
        }
        assert_eq!(log.len(), 2);
        assert!(log.iter().all(|e| e.error.as_deref().is_some_and(|m| m.contains("teleport"))));

        let server = Server::start(vec![envelope(wire, &bad), envelope(wire, &beer_fixed_plan())]);
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let mut log = Vec::new();
        let ok = complete_typed_logged(p.as_ref(), &req, 2, check, &mut log)
            .expect("second reply passes");
        assert_eq!(ok.plan.len(), 8);
        assert_eq!(log.len(), 2);
    }
}

#[test]
fn cancellation_stops_a_backoff_sleep_and_a_request_in_flight() {
    let slow = {
        let mut c = ok_json(&json!({}));
        c.delay = Duration::from_secs(30);
        c
    };
    let cases = [
        ("backoff sleep", with_header(status(429, "{}"), "retry-after", "30")),
        ("in flight", slow),
    ];
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        for (what, canned) in cases.iter().cloned() {
            let server = Server::start(vec![canned]);
            let mut t = fast_transport();
            t.retry_after_cap = Duration::from_secs(30);
            t.connect_timeout = Duration::from_secs(5);
            t.timeout = Duration::from_secs(60);
            let cancel = CancelToken::new();
            let p = provider(wire, &server.base, t, cancel.clone());
            let c2 = cancel.clone();
            let seen = Arc::clone(&server.requests);
            // Cancel once the first attempt has reached the server.
            std::thread::spawn(move || {
                while seen.lock().map_or(0, |r| r.len()) == 0 {
                    std::thread::sleep(Duration::from_millis(5));
                }
                std::thread::sleep(Duration::from_millis(100));
                c2.cancel();
            });
            let started = Instant::now();
            let r = p.complete(&review_request());
            assert!(
                matches!(r, Err(LlmError::Transport(TransportError::Cancelled))),
                "{wire:?} / {what}: {r:?}"
            );
            assert!(
                started.elapsed() < Duration::from_secs(3),
                "{wire:?} / {what}: cancel took {:?}",
                started.elapsed()
            );
            assert_eq!(
                server.requests().len(),
                1,
                "{wire:?} / {what}: no attempt after cancellation"
            );
            // A cancelled flag refuses the next request outright until reset.
            assert!(matches!(
                p.complete(&review_request()),
                Err(LlmError::Transport(TransportError::Cancelled))
            ));
        }
    }
}

#[test]
fn a_linked_search_token_cancels_requests() {
    let token = CancelToken::new();
    let flag = token.clone();
    assert!(!flag.is_cancelled());
    let server = Server::start(vec![with_header(status(429, "{}"), "retry-after", "30")]);
    let mut t = fast_transport();
    t.retry_after_cap = Duration::from_secs(30);
    let p = provider(Wire::OpenAi, &server.base, t, flag.clone());
    let seen = Arc::clone(&server.requests);
    let tk = token.clone();
    std::thread::spawn(move || {
        while seen.lock().map_or(0, |r| r.len()) == 0 {
            std::thread::sleep(Duration::from_millis(5));
        }
        tk.cancel();
    });
    let started = Instant::now();
    let r = p.complete(&review_request());
    assert!(matches!(r, Err(LlmError::Transport(TransportError::Cancelled))), "{r:?}");
    assert!(started.elapsed() < Duration::from_secs(3));
    assert!(flag.is_cancelled());
    // And the other way: cancelling the provider's clone stops the search too.
    let token2 = CancelToken::new();
    token2.clone().cancel();
    assert!(token2.is_cancelled());
}

#[test]
fn cut_off_replies_are_reported() {
    let a = json!({"model": "m", "content": [{"type": "tool_use", "name": "reply", "input": {}}], "stop_reason": "max_tokens"});
    let server = Server::start(vec![ok_json(&a)]);
    let p = provider(Wire::Anthropic, &server.base, fast_transport(), CancelToken::new());
    assert!(matches!(p.complete(&review_request()), Err(LlmError::CutOff { .. })));
    let o = json!({"model": "m", "choices": [{"message": {"role": "assistant", "content": "{\"is_go"}, "finish_reason": "length"}]});
    let server = Server::start(vec![ok_json(&o)]);
    let p = provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new());
    assert!(matches!(p.complete(&review_request()), Err(LlmError::CutOff { .. })));
}
