//! Prompts and modes: names, built-in templates, a prompts directory.

use crate::support::*;

#[test]
fn modes_have_names_and_round_trip() {
    for &m in Mode::ALL {
        assert_eq!(Mode::from_name(m.name()), Some(m));
        assert_eq!(Mode::from_name(m.snake_name()), Some(m));
        assert_eq!(m.name().parse::<Mode>().ok(), Some(m));
        assert_eq!(m.to_string(), m.name());
        assert_eq!(serde_json::to_value(m).ok(), Some(Value::String(m.name().into())));
    }
    assert_eq!(Mode::from_name("nonsense"), None);
}

#[test]
fn builtin_prompts_render_with_their_variables() {
    for &mode in Mode::ALL {
        let vars = vars_for(mode);
        let r = prompt::render(mode, &vars).unwrap_or_else(|e| panic!("{mode}: {e}"));
        assert!(!r.system.is_empty(), "{mode}: empty system prompt");
        assert!(!r.prompt.contains("{{"), "{mode}: placeholder left: {}", r.prompt);
        assert!(!r.system.contains("{{"), "{mode}: placeholder left in system");
        for (_, v) in &vars {
            assert!(r.prompt.contains(v), "{mode}: {v:?} not in the prompt");
        }
        assert_eq!(r.prompt_sha.len(), 64);
        // Each required variable really is required.
        for skip in 0..vars.len() {
            let fewer: Vec<_> =
                vars.iter().enumerate().filter(|(i, _)| *i != skip).map(|(_, v)| *v).collect();
            assert!(
                prompt::render(mode, &fewer).is_err(),
                "{mode}: {:?} is not required",
                vars[skip].0
            );
        }
    }
    let gap = prompt::render(Mode::GapAnalysisForDomain, &vars_for(Mode::GapAnalysisForDomain))
        .expect("gap");
    for needle in ["add-action", "parameters", "precondition", "effect", "\"version\": 1"] {
        assert!(gap.system.contains(needle), "the gap prompt does not ask for {needle}");
    }
}

#[test]
fn prompts_dir_overrides_without_recompiling() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("parse_goal.md"),
        "<!-- system -->\nS {{domain}}\n<!-- user -->\nGoal: {{goal_text}}\n",
    )
    .expect("write");
    let set = PromptSet::with_dir(dir.path());
    let r = set.render(Mode::ParseGoal, &[("domain", "D"), ("goal_text", "beer")]).expect("render");
    assert_eq!((r.system.as_str(), r.prompt.as_str()), ("S D", "Goal: beer"));
    let builtin = prompt::render(Mode::ParseGoal, &vars_for(Mode::ParseGoal)).expect("builtin");
    assert_ne!(r.template_sha, builtin.template_sha);
    // Modes without a file there fall back to the built-in template.
    let review =
        set.render(Mode::ReviewCommonsense, &vars_for(Mode::ReviewCommonsense)).expect("fallback");
    assert_eq!(
        review.template_sha,
        prompt::render(Mode::ReviewCommonsense, &vars_for(Mode::ReviewCommonsense))
            .expect("b")
            .template_sha
    );
    std::fs::write(dir.path().join("suggest_subgoals.md"), "no sections").expect("write");
    assert!(set.render(Mode::SuggestSubgoals, &[]).is_err());
}
