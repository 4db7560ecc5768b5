//! The providers from a plain thread and from `spawn_blocking` inside tokio apps.

use crate::support::*;

#[test]
fn works_from_plain_threads_and_spawn_blocking() {
    let server = Server::start(vec![ok_json(&openai_envelope(&beer_review().to_string()))]);
    let p: Arc<dyn Provider> =
        Arc::from(provider(Wire::OpenAi, &server.base, fast_transport(), CancelToken::new()));

    let p1 = Arc::clone(&p);
    let plain = std::thread::spawn(move || {
        complete_typed::<ReviewReply>(p1.as_ref(), &review_request(), 1).map(|r| r.0.is_good)
    });
    assert!(!plain.join().expect("thread").expect("reply"));

    for multi in [true, false] {
        let rt = if multi {
            tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build()
        } else {
            tokio::runtime::Builder::new_current_thread().enable_all().build()
        }
        .expect("runtime");
        let p2 = Arc::clone(&p);
        let base = server.base.clone();
        let (shared, fresh) = rt.block_on(async move {
            let shared = tokio::task::spawn_blocking(move || {
                complete_typed::<ReviewReply>(p2.as_ref(), &review_request(), 1)
                    .map(|r| r.0.feedback.len())
            })
            .await
            .expect("join");
            // A provider built, used and dropped inside spawn_blocking.
            let fresh = tokio::task::spawn_blocking(move || {
                let p = provider(Wire::OpenAi, &base, fast_transport(), CancelToken::new());
                complete_typed::<ReviewReply>(p.as_ref(), &review_request(), 1)
                    .map(|r| r.0.feedback.len())
            })
            .await
            .expect("join");
            (shared, fresh)
        });
        assert_eq!(shared.expect("shared provider"), 1, "multi={multi}");
        assert_eq!(fresh.expect("fresh provider"), 1, "multi={multi}");
    }
    assert_eq!(server.requests().len(), 5);
}
