//! The LLM reply parsers: every reply type is parsed from the same text and, when it parses,
//! its own `validate` runs (and the gap analysis's follow-up helpers).
#![no_main]
use cogent::llm::reply::{
    parse_reply, FixedPlanReply, GapAnalysisReply, ParseGoalReply, Reply, ReviewReply,
    SubgoalsReply,
};
use libfuzzer_sys::fuzz_target;

fn one<T: Reply>(text: &str) -> Option<T> {
    let r = parse_reply::<T>(text).ok()?;
    let _ = r.validate();
    Some(r)
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = one::<ReviewReply>(&text);
    if let Some(r) = one::<FixedPlanReply>(&text) {
        let _ = r.steps();
    }
    if let Some(r) = one::<GapAnalysisReply>(&text) {
        if r.needs_follow_up() {
            let _ = r.follow_up_prompt();
        }
    }
    let _ = one::<ParseGoalReply>(&text);
    let _ = one::<SubgoalsReply>(&text);
    let _ = cogent::llm::reply::normalize_step(&text);
    let _ = cogent::llm::reply::is_pddl_literal(&text);
});
