//! Approvers that need no screen: everything, nothing, or a question on a terminal.

use std::io::{BufRead, Write};

use super::events::{Approver, Branch, Decision, Feedback, PatchProposal};
use crate::pddl::Plan;

/// Accepts everything (`--approve all`, for scripts).
#[derive(Clone, Debug, Default)]
pub struct ApproveAll;

impl Approver for ApproveAll {
    fn feedback(&mut self, _: &Feedback, _: &Plan, _: &Plan) -> Decision {
        Decision::Accept
    }
    fn patch(&mut self, _: &PatchProposal) -> Decision {
        Decision::Accept
    }
    fn plan(&mut self, _: &Plan, _: Branch) -> Decision {
        Decision::Accept
    }
    fn who(&self) -> String {
        "cli:approve-all".into()
    }
}

/// Rejects everything (`--approve none`: show everything, cache nothing).
#[derive(Clone, Debug, Default)]
pub struct ApproveNone;

impl Approver for ApproveNone {
    fn feedback(&mut self, _: &Feedback, _: &Plan, _: &Plan) -> Decision {
        Decision::Reject
    }
    fn patch(&mut self, _: &PatchProposal) -> Decision {
        Decision::Reject
    }
    fn plan(&mut self, _: &Plan, _: Branch) -> Decision {
        Decision::Reject
    }
    fn who(&self) -> String {
        "cli:approve-none".into()
    }
}

/// Asks on a line-based terminal: `y` accepts, anything else (or end of input) rejects.
pub struct AskLines<R: BufRead + Send, W: Write + Send> {
    input: R,
    output: W,
    user: String,
}

impl<R: BufRead + Send, W: Write + Send> AskLines<R, W> {
    pub fn new(input: R, output: W) -> Self {
        let user = std::env::var("USER").unwrap_or_else(|_| "operator".into());
        AskLines { input, output, user }
    }

    fn ask(&mut self, question: &str) -> Decision {
        let _ = write!(self.output, "{question} [y/N] ");
        let _ = self.output.flush();
        let mut line = String::new();
        match self.input.read_line(&mut line) {
            Ok(n) if n > 0 && matches!(line.trim().to_lowercase().as_str(), "y" | "yes") => {
                Decision::Accept
            }
            _ => Decision::Reject,
        }
    }
}

impl<R: BufRead + Send, W: Write + Send> Approver for AskLines<R, W> {
    fn feedback(&mut self, f: &Feedback, original: &Plan, fixed: &Plan) -> Decision {
        let _ = writeln!(
            self.output,
            "\nfeedback {}: {}\n  why: {}\n  goal: {}{}\n  original plan ({} steps), fixed plan ({} steps):",
            f.id,
            f.issue,
            f.reason,
            f.literal,
            f.weight.map(|w| format!(" (soft, weight {w})")).unwrap_or_default(),
            original.len(),
            fixed.len()
        );
        for (i, s) in fixed.iter().enumerate() {
            let mark = if original.contains(s) { " " } else { "+" };
            let _ = writeln!(self.output, "  {mark} {:>2}. {s}", i + 1);
        }
        self.ask("accept this feedback?")
    }
    fn patch(&mut self, p: &PatchProposal) -> Decision {
        let _ = writeln!(self.output, "\npatch {}: {}\n{}", p.id, p.rationale, p.diff);
        self.ask("accept this patch?")
    }
    fn plan(&mut self, plan: &Plan, branch: Branch) -> Decision {
        let _ = writeln!(self.output, "\nplan ({branch}, {} steps)", plan.len());
        self.ask("cache this plan?")
    }
    fn who(&self) -> String {
        format!("operator:{}", self.user)
    }
}
