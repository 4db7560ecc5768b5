//! The IPC plan format: one `(action arg ...)` per line, `;` starts a comment. Planners also
//! print `N: (action ...)` and `(action ...) [cost]`; both decorations are accepted.

use super::SimError;
use serde::{Deserialize, Serialize};
use std::fmt;

/// One plan step: an action name and its arguments (lower-case).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Step {
    pub action: String,
    pub args: Vec<String>,
}

impl Step {
    /// Builds a step from an action and arguments (lower-cased).
    pub fn new(action: &str, args: &[&str]) -> Self {
        Step {
            action: action.to_lowercase(),
            args: args.iter().map(|a| a.to_lowercase()).collect(),
        }
    }
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}", self.action)?;
        for a in &self.args {
            write!(f, " {a}")?;
        }
        f.write_str(")")
    }
}

/// Parses a plan file's text.
pub fn parse_plan(text: &str) -> Result<Vec<Step>, SimError> {
    let mut steps = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.split(';').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        // Optional "N:" prefix (timestamped plans).
        let line = match line.split_once(':') {
            Some((prefix, rest)) if prefix.trim().parse::<f64>().is_ok() => rest.trim(),
            _ => line,
        };
        let Some(open) = line.find('(') else {
            return Err(SimError::PlanSyntax {
                line: line_no,
                message: format!("expected '(' in {line:?}"),
            });
        };
        let Some(close) = line.rfind(')') else {
            return Err(SimError::PlanSyntax {
                line: line_no,
                message: format!("missing ')' in {line:?}"),
            });
        };
        if close < open {
            return Err(SimError::PlanSyntax {
                line: line_no,
                message: format!("unbalanced parentheses in {line:?}"),
            });
        }
        let inner = &line[open + 1..close];
        if inner.contains('(') || inner.contains(')') {
            return Err(SimError::PlanSyntax {
                line: line_no,
                message: "nested parentheses".into(),
            });
        }
        let mut words = inner.split_whitespace().map(|w| w.to_lowercase());
        let Some(action) = words.next() else {
            return Err(SimError::PlanSyntax { line: line_no, message: "empty action".into() });
        };
        steps.push(Step { action, args: words.collect() });
    }
    Ok(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_ipc_plans_with_comments_and_decorations() {
        let text = "; plan\n(pick-up cube-a platform-a)\n0: (Place cube-a platform-b) [1]\n\n; cost = 2 (unit cost)\n";
        let plan = parse_plan(text).unwrap_or_default();
        assert_eq!(
            plan,
            vec![
                Step::new("pick-up", &["cube-a", "platform-a"]),
                Step::new("place", &["cube-a", "platform-b"])
            ]
        );
        assert_eq!(plan[1].to_string(), "(place cube-a platform-b)");
    }

    #[test]
    fn rejects_malformed_lines_with_their_line_number() {
        match parse_plan("(a b)\npick-up x\n") {
            Err(SimError::PlanSyntax { line, .. }) => assert_eq!(line, 2),
            other => panic!("expected a syntax error, got {other:?}"),
        }
        assert!(matches!(parse_plan("()"), Err(SimError::PlanSyntax { line: 1, .. })));
    }
}
