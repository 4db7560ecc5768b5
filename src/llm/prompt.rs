//! Prompt templates: one Markdown file per mode in `prompts/` (`review_commonsense.md`, ...),
//! compiled in as defaults and overridable from a directory at run time.
//!
//! A template has a system part and a user part, introduced by the lines `<!-- system -->` and
//! `<!-- user -->` (invisible when the Markdown is rendered). `{{name}}` is replaced by the
//! variable `name` and is an error when the variable is not given; `{{name?}}` is optional and
//! becomes empty. The prompt SHA is the SHA-256 of the rendered system and user text, so it
//! names exactly what was asked.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::{LlmRequest, Mode};

/// A template problem.
#[derive(Debug, thiserror::Error)]
pub enum PromptError {
    #[error("{path}: cannot read the prompt template: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{origin}: the template has no `<!-- user -->` section")]
    NoUserSection { origin: String },
    #[error("{origin}: no value for the placeholder {{{{{name}}}}}")]
    MissingVar { origin: String, name: String },
    #[error("{origin}: unterminated placeholder at byte {offset}")]
    Unterminated { origin: String, offset: usize },
}

/// A rendered prompt, ready to become a request.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rendered {
    pub mode: Mode,
    pub system: String,
    pub prompt: String,
    /// SHA-256 (hex) of the rendered system and user text.
    pub prompt_sha: String,
    /// SHA-256 (hex) of the template text, naming the template version.
    pub template_sha: String,
}

impl Rendered {
    /// The request for this prompt, with the mode's reply schema.
    pub fn request(&self) -> LlmRequest {
        LlmRequest {
            mode: self.mode,
            system: self.system.clone(),
            prompt: self.prompt.clone(),
            schema: self.mode.schema(),
            prompt_sha: self.prompt_sha.clone(),
            context: serde_json::Value::Null,
            images: Vec::new(),
        }
    }
}

/// The built-in template of a mode.
pub fn builtin(mode: Mode) -> &'static str {
    match mode {
        Mode::ReviewCommonsense => include_str!("../../prompts/review_commonsense.md"),
        Mode::GenerateFixedPlan => include_str!("../../prompts/generate_fixed_plan.md"),
        Mode::GapAnalysisForDomain => include_str!("../../prompts/gap_analysis_for_domain.md"),
        Mode::ParseGoal => include_str!("../../prompts/parse_goal.md"),
        Mode::SuggestSubgoals => include_str!("../../prompts/suggest_subgoals.md"),
        Mode::PerceiveScene => include_str!("../../prompts/perceive_scene.md"),
    }
}

/// SHA-256 (hex) of a system and a user prompt.
pub fn prompt_sha(system: &str, prompt: &str) -> String {
    let mut h = Sha256::new();
    h.update(system.as_bytes());
    h.update([0u8]);
    h.update(prompt.as_bytes());
    hex::encode(h.finalize())
}

/// The system prompt with an instruction to answer in JSON matching `schema` (for transports
/// without a structured-output feature).
pub fn with_schema_instruction(system: &str, schema: &serde_json::Value) -> String {
    let pretty = serde_json::to_string_pretty(schema).unwrap_or_else(|_| schema.to_string());
    format!(
        "{system}\n\nReply with a single JSON object and nothing else (no prose, no code fence). \
         It must match this JSON schema exactly:\n{pretty}"
    )
}

/// Where templates come from: an optional override directory, else the built-ins.
#[derive(Clone, Debug, Default)]
pub struct PromptSet {
    dir: Option<PathBuf>,
}

impl PromptSet {
    /// Built-in templates only.
    pub fn builtin() -> Self {
        PromptSet { dir: None }
    }

    /// Templates from `dir` where a file `<mode>.md` exists there, else built-in.
    pub fn with_dir(dir: impl Into<PathBuf>) -> Self {
        PromptSet { dir: Some(dir.into()) }
    }

    /// The template text of `mode` and where it came from.
    pub fn template(&self, mode: Mode) -> Result<(String, String), PromptError> {
        if let Some(dir) = &self.dir {
            let path = dir.join(format!("{}.md", mode.snake_name()));
            if path.exists() {
                let text = std::fs::read_to_string(&path)
                    .map_err(|source| PromptError::Read { path: path.clone(), source })?;
                return Ok((text, path.display().to_string()));
            }
        }
        Ok((builtin(mode).to_string(), format!("built-in {}.md", mode.snake_name())))
    }

    /// Renders `mode`'s template with `vars`.
    pub fn render(&self, mode: Mode, vars: &[(&str, &str)]) -> Result<Rendered, PromptError> {
        let (text, origin) = self.template(mode)?;
        render_template(mode, &text, &origin, vars)
    }
}

/// Renders `mode`'s built-in template.
pub fn render(mode: Mode, vars: &[(&str, &str)]) -> Result<Rendered, PromptError> {
    PromptSet::builtin().render(mode, vars)
}

/// Renders a template text (split into system and user parts, placeholders filled).
pub fn render_template(
    mode: Mode,
    template: &str,
    origin: &str,
    vars: &[(&str, &str)],
) -> Result<Rendered, PromptError> {
    const SYSTEM: &str = "<!-- system -->";
    const USER: &str = "<!-- user -->";
    let Some(u) = template.find(USER) else {
        return Err(PromptError::NoUserSection { origin: origin.to_string() });
    };
    let head = template.get(..u).unwrap_or("");
    let system_t = head.find(SYSTEM).and_then(|s| head.get(s + SYSTEM.len()..)).unwrap_or("");
    let user_t = template.get(u + USER.len()..).unwrap_or("");
    let system = fill(system_t, origin, vars)?.trim().to_string();
    let prompt = fill(user_t, origin, vars)?.trim().to_string();
    let mut h = Sha256::new();
    h.update(template.as_bytes());
    let template_sha = hex::encode(h.finalize());
    let prompt_sha = prompt_sha(&system, &prompt);
    Ok(Rendered { mode, system, prompt, prompt_sha, template_sha })
}

fn fill(t: &str, origin: &str, vars: &[(&str, &str)]) -> Result<String, PromptError> {
    let mut out = String::with_capacity(t.len());
    let mut rest = t;
    let mut consumed = 0usize;
    while let Some(start) = rest.find("{{") {
        out.push_str(rest.get(..start).unwrap_or(""));
        let after = rest.get(start + 2..).unwrap_or("");
        let Some(end) = after.find("}}") else {
            return Err(PromptError::Unterminated {
                origin: origin.to_string(),
                offset: consumed + start,
            });
        };
        let raw = after.get(..end).unwrap_or("").trim();
        let (name, optional) = match raw.strip_suffix('?') {
            Some(n) => (n.trim(), true),
            None => (raw, false),
        };
        match vars.iter().find(|(k, _)| *k == name) {
            Some((_, v)) => out.push_str(v),
            None if optional => {}
            None => {
                return Err(PromptError::MissingVar {
                    origin: origin.to_string(),
                    name: name.to_string(),
                })
            }
        }
        let step = start + 2 + end + 2;
        consumed += step;
        rest = rest.get(step..).unwrap_or("");
    }
    out.push_str(rest);
    Ok(out)
}

/// Is `dir` a directory holding at least one template file? (For diagnostics.)
pub fn dir_has_templates(dir: &Path) -> bool {
    Mode::ALL.iter().any(|m| dir.join(format!("{}.md", m.snake_name())).exists())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders() {
        let t = "<!-- system -->\nYou are {{who}}.\n<!-- user -->\nPlan:\n{{plan}}\n{{extra?}}end";
        let r = render_template(
            Mode::GenerateFixedPlan,
            t,
            "t",
            &[("who", "a planner"), ("plan", "(a)")],
        );
        let Ok(r) = r else { panic!("render failed: {r:?}") };
        assert_eq!(r.system, "You are a planner.");
        assert_eq!(r.prompt, "Plan:\n(a)\nend");
        assert_eq!(r.prompt_sha, prompt_sha("You are a planner.", "Plan:\n(a)\nend"));
        let missing = render_template(Mode::GenerateFixedPlan, t, "t", &[("who", "x")]);
        assert!(matches!(missing, Err(PromptError::MissingVar { ref name, .. }) if name == "plan"));
        let open = render_template(Mode::ParseGoal, "<!-- user -->{{oops", "t", &[]);
        assert!(matches!(open, Err(PromptError::Unterminated { .. })));
    }
}
