//! Reply parsing and validation, and the reply schemas' shape.

use crate::support::*;

#[test]
fn parse_reply_table() {
    let review = beer_review().to_string();
    let cases: Vec<(String, Result<(), &str>)> = vec![
        (review.clone(), Ok(())),
        (format!("  \n{review}\n"), Ok(())),
        (format!("```json\n{review}\n```"), Ok(())),
        (format!("```\n{review}\n```"), Ok(())),
        (format!("I found one issue.\n\n{review}\n\nLet me know."), Ok(())),
        (format!("Answer: ```json {review} ``` done"), Ok(())),
        (String::new(), Err("empty")),
        ("   ".into(), Err("empty")),
        ("The plan is fine.".into(), Err("no JSON")),
        ("{\"is_good\": true, \"feedback\": [".into(), Err("truncated")),
        ("{\"is_good\": true,, }".into(), Err("not well-formed")),
        ("{\"is_good\": true}".into(), Err("missing field `feedback`")),
        (
            "{\"is_good\": true, \"feedback\": [], \"extra\": 1}".into(),
            Err("unknown field `extra`"),
        ),
        ("{\"is_good\": \"yes\", \"feedback\": []}".into(), Err("invalid type")),
        ("[1, 2]".into(), Err("no JSON")),
    ];
    for (text, expected) in cases {
        let got = parse_reply::<ReviewReply>(&text);
        match (expected, got) {
            (Ok(()), Ok(r)) => assert_eq!(r.feedback[0].literal, "(fridge-closed)", "{text}"),
            (Err(want), Err(e)) => {
                assert!(e.to_string().contains(want), "{text:?}: {e} should mention {want:?}")
            }
            (want, got) => panic!("{text:?}: expected {want:?}, got {got:?}"),
        }
    }
}

#[test]
fn reply_validation_table() {
    let invalid: Vec<(Mode, Value, &str)> = vec![
        (Mode::ReviewCommonsense, json!({"is_good": false, "feedback": []}), "feedback is empty"),
        (
            Mode::ReviewCommonsense,
            json!({"is_good": false, "feedback": [{"issue": "i", "literal": "fridge-closed", "reason": "r", "weight": null}]}),
            "not a parenthesised",
        ),
        (
            Mode::ReviewCommonsense,
            json!({"is_good": false, "feedback": [{"issue": "i", "literal": "(c)", "reason": "r", "weight": 0}]}),
            "positive",
        ),
        (Mode::GenerateFixedPlan, json!({"plan": []}), "plan is empty"),
        (
            Mode::GenerateFixedPlan,
            json!({"plan": ["take-out(robot1, soup-bowl, ...)"]}),
            "not a plan step",
        ),
        (Mode::ParseGoal, json!({"atoms": []}), "atoms is empty"),
        (Mode::ParseGoal, json!({"atoms": ["on-table beer"]}), "not a parenthesised"),
        (Mode::SuggestSubgoals, json!({"subgoals": [], "preconditions": []}), "both"),
        (
            Mode::GapAnalysisForDomain,
            {
                let mut v = full_gap_reply();
                v["fixes"]["version"] = json!(2);
                v
            },
            "version",
        ),
        (
            Mode::GapAnalysisForDomain,
            {
                let mut v = full_gap_reply();
                v["fixes"]["fixes"][0]["parameters"][0]["name"] = json!("r");
                v
            },
            "must start with '?'",
        ),
    ];
    for (mode, v, want) in invalid {
        let text = v.to_string();
        let err = match mode {
            Mode::ReviewCommonsense => parse_reply::<ReviewReply>(&text).map(|r| r.validate()),
            Mode::GenerateFixedPlan => parse_reply::<FixedPlanReply>(&text).map(|r| r.validate()),
            Mode::GapAnalysisForDomain => {
                parse_reply::<GapAnalysisReply>(&text).map(|r| r.validate())
            }
            Mode::ParseGoal => parse_reply::<ParseGoalReply>(&text).map(|r| r.validate()),
            Mode::SuggestSubgoals => parse_reply::<SubgoalsReply>(&text).map(|r| r.validate()),
            Mode::PerceiveScene => {
                parse_reply::<cogent::llm::PerceiveSceneReply>(&text).map(|r| r.validate())
            }
        };
        match err {
            Ok(Err(msg)) => assert!(msg.contains(want), "{mode}: {msg} should mention {want:?}"),
            other => panic!("{mode}: {text} should parse and fail validation, got {other:?}"),
        }
    }
    let good = json!({"subgoals": ["(inspected cube-a)"], "preconditions": [{"action": "place", "literal": "(inspected ?c)", "reason": "r"}]});
    assert_eq!(parse_reply::<SubgoalsReply>(&good.to_string()).map(|r| r.validate()), Ok(Ok(())));
}

/// Every schema is strict-mode shaped: objects list all properties as required and forbid more.
#[test]
fn schemas_are_strict_mode_shaped() {
    fn walk(v: &Value, path: &str, problems: &mut Vec<String>) {
        match v {
            Value::Object(m) => {
                if m.get("type") == Some(&json!("object")) {
                    let props: Vec<&String> = m
                        .get("properties")
                        .and_then(Value::as_object)
                        .map(|p| p.keys().collect())
                        .unwrap_or_default();
                    let req: Vec<&str> = m
                        .get("required")
                        .and_then(Value::as_array)
                        .map(|r| r.iter().filter_map(Value::as_str).collect())
                        .unwrap_or_default();
                    if props.iter().any(|p| !req.contains(&p.as_str())) {
                        problems.push(format!("{path}: not every property is required"));
                    }
                    if m.get("additionalProperties") != Some(&json!(false)) {
                        problems.push(format!("{path}: additionalProperties is not false"));
                    }
                }
                for (k, c) in m {
                    walk(c, &format!("{path}.{k}"), problems);
                }
            }
            Value::Array(a) => {
                a.iter().enumerate().for_each(|(i, c)| walk(c, &format!("{path}[{i}]"), problems))
            }
            _ => {}
        }
    }
    for &mode in Mode::ALL {
        let mut problems = Vec::new();
        walk(&mode.schema(), mode.name(), &mut problems);
        assert!(problems.is_empty(), "{problems:?}");
        assert_eq!(mode.schema()["type"], "object");
    }
}
