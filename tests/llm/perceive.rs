//! PERCEIVE_SCENE: a camera image to a vision-language model.

use crate::support::*;

pub(crate) fn decode_png_b64(b64: &str) -> (u32, u32) {
    use base64::Engine;
    let bytes = base64::engine::general_purpose::STANDARD.decode(b64).expect("base64");
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).expect("a PNG");
    (img.width(), img.height())
}

#[test]
fn perceive_scene_sends_a_capped_png_and_retries_a_hallucinated_predicate() {
    let scene = cogent::sim::Scene::cube_tabletop().expect("scene");
    let world = cogent::sim::SimWorld::new(scene).expect("world");
    let shot = cogent::sim::shoot::shoot(&world, "overview").expect("render");
    let (domain, problem) = cogent::pddl::load_files(
        std::path::Path::new("domains/cube-black-dot/domain.pddl"),
        std::path::Path::new("domains/cube-black-dot/problem.pddl"),
    )
    .expect("cube domain");
    let predicates: Vec<String> = ["on-platform", "holding", "cube-side-up", "dot-on"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let good =
        json!({"facts": ["(on-platform cube-a platform-a)", "(cube-side-up cube-a side-red)"]});
    let bad = json!({"facts": ["(floating cube-a)", "(on-platform cube-z platform-a)"]});
    for wire in [Wire::Anthropic, Wire::OpenAi] {
        let server = Server::start(vec![envelope(wire, &bad), envelope(wire, &good)]);
        let p = provider(wire, &server.base, fast_transport(), CancelToken::new());
        let (facts, log) = cogent::vision::vlm::perceive_with_model(
            p.as_ref(),
            &shot.frame.rgb,
            &domain,
            &problem,
            &predicates,
            3,
        )
        .unwrap_or_else(|e| panic!("{wire:?}: {e}"));
        assert_eq!(
            facts,
            vec!["(cube-side-up cube-a side-red)", "(on-platform cube-a platform-a)"]
        );
        let reqs = server.requests();
        assert_eq!(reqs.len(), 2, "{wire:?}: the hallucination was not retried");
        let (first, retry) = (&reqs[0].body, &reqs[1].body);
        let (w, h) = match wire {
            Wire::Anthropic => {
                let block = &first["messages"][0]["content"][0];
                assert_eq!(block["type"], "image");
                assert_eq!(block["source"]["type"], "base64");
                assert_eq!(block["source"]["media_type"], "image/png");
                decode_png_b64(block["source"]["data"].as_str().expect("data"))
            }
            Wire::OpenAi => {
                let part = &first["messages"][1]["content"][1];
                assert_eq!(part["type"], "image_url");
                let url = part["image_url"]["url"].as_str().expect("url");
                let b64 = url.strip_prefix("data:image/png;base64,").expect("a PNG data URL");
                decode_png_b64(b64)
            }
        };
        // 640×480 downscaled to the 512-pixel cap.
        assert_eq!((w, h), (cogent::vision::vlm::MAX_IMAGE_SIDE, 384), "{wire:?}");
        let retry_text = retry.to_string();
        assert!(retry_text.contains("floating"), "{wire:?}: the error is not in the retry");
        assert!(retry_text.contains("not a perceivable predicate"), "{wire:?}");
        assert!(retry_text.contains("cube-z"), "{wire:?}: the unknown object is not named");
        for r in &reqs {
            assert!(r.body.to_string().contains("on-platform ?c - cube ?p - platform"));
        }
        assert_no_key("the exchange log", &serde_json::to_string(&log).expect("log"));
    }
}
