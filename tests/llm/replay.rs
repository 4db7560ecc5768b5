//! Replay of a recorded session.

use crate::support::*;

use cogent::llm::replay::ReplayProvider;

#[test]
fn replay_answers_a_recorded_session_faithfully() {
    // Record: an invalid reply, then a valid one, against the local server.
    let server = Server::start(vec![
        envelope(Wire::OpenAi, &json!({"is_good": "yes"})),
        envelope(Wire::OpenAi, &beer_review()),
    ]);
    let p = provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new());
    let req = review_request();
    let mut log = Vec::new();
    let live = complete_typed_logged::<ReviewReply, _>(p.as_ref(), &req, 3, |_| Ok(()), &mut log)
        .expect("live");
    assert_eq!(log.len(), 2);

    // Replayed from the exchanges, in order: the same typed reply, no network.
    let replay = ReplayProvider::new(log.clone());
    let mut log2 = Vec::new();
    let again = complete_typed_logged::<ReviewReply, _>(&replay, &req, 3, |_| Ok(()), &mut log2)
        .expect("replayed");
    assert_eq!(again, live);
    assert_eq!(
        log2.iter().map(|e| &e.prompt_sha).collect::<Vec<_>>(),
        log.iter().map(|e| &e.prompt_sha).collect::<Vec<_>>()
    );
    assert!(replay.prompt_mismatches().is_empty());
    assert_eq!(replay.remaining(), 0);
    assert_eq!(server.requests().len(), 2, "replay never touches the network");

    // A recorded failure replays as a failure.
    let mut failed = log[0].clone();
    failed.response = None;
    failed.error = Some("cannot connect to http://127.0.0.1:1".into());
    let r = ReplayProvider::new(vec![failed]);
    assert!(
        matches!(r.complete(&req), Err(LlmError::Other { ref what, .. }) if what.contains("cannot connect"))
    );
    // A request of another mode is a divergence.
    let r = ReplayProvider::new(log.clone());
    assert!(r.complete(&LlmRequest::new(Mode::ParseGoal, "s", "p")).is_err());
}
