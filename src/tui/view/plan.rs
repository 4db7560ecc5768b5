//! The plan: numbered steps, validation status, the step the simulator is executing, and (when
//! the task is unsolvable) the planner's explanation.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};
use ratatui::Frame;

use super::common::{attention_block, block, dim, opt, plan_lines, scrolled};
use crate::ground::explain::Explanation;
use crate::hybrid::Branch;
use crate::tui::model::{ApprovalItem, Model, RunStatus};

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let run = &model.run;
    if let Some(p) = &model.pending {
        if let ApprovalItem::Plan { plan, branch } = &p.item {
            let [banner, body] =
                Layout::vertical([Constraint::Length(4), Constraint::Min(3)]).areas(area);
            frame.render_widget(
                Paragraph::new(vec![
                    Line::from(format!("The review found nothing to fix ({branch}).")),
                    Line::from(vec![
                        Span::raw("Cache this plan?  "),
                        "a".bold().green(),
                        Span::raw(" approve   "),
                        "x".bold().red(),
                        Span::raw(" do not cache"),
                    ]),
                ])
                .block(attention_block("Approve plan")),
                banner,
            );
            scrolled(
                frame,
                body,
                block(format!("Plan ({} steps)", plan.len())),
                plan_lines(plan, None, &[]),
                model.scroll.plan,
            );
            return;
        }
    }
    let Some(s) = &run.summary else {
        let msg = match &run.status {
            RunStatus::Failed(e) => vec![
                Line::from("The run failed.".red().bold()),
                Line::from(""),
                Line::from(e.clone()),
            ],
            RunStatus::Idle => vec![dim("No plan yet. Pick a scene (1), then press r.")],
            _ => vec![Line::from("Solving… the plan appears here when the loop returns.".yellow())],
        };
        frame.render_widget(
            Paragraph::new(msg).wrap(Wrap { trim: false }).block(block("Plan")),
            area,
        );
        return;
    };
    let [head, body] = Layout::vertical([Constraint::Length(4), Constraint::Min(3)]).areas(area);
    let branch = s.branch.map(|b| b.to_string()).unwrap_or_else(|| "–".into());
    let valid = if s.plan.is_empty() {
        Span::raw("no plan").fg(Color::Red).bold()
    } else if s.validated {
        Span::raw("✓ validated").fg(Color::Green).bold()
    } else {
        Span::raw("✗ NOT validated").fg(Color::Red).bold()
    };
    frame.render_widget(
        Paragraph::new(vec![
            Line::from(vec![
                Span::raw("Branch ").fg(Color::Gray),
                Span::raw(branch).cyan().bold(),
                Span::raw("   "),
                valid,
                Span::raw(format!(
                    "   {} steps, cost {}, {}, cache {}",
                    s.plan.len(),
                    opt(s.cost),
                    crate::tui::update::plural(s.llm_calls as usize, "LLM call", "LLM calls"),
                    if s.cache_hit { "hit" } else { "miss" }
                )),
            ]),
            match model.sim.step {
                Some(i) => Line::from(format!("The simulator is executing step {}.", i + 1).blue()),
                None if s.plan.is_empty() => dim("Nothing to execute."),
                None if s.sim_unbound.is_some() => dim(s.sim_unbound.clone().unwrap_or_default()),
                None => dim("s executes the plan in the simulator."),
            },
        ])
        .wrap(Wrap { trim: false })
        .block(block("Outcome")),
        head,
    );
    if s.branch == Some(Branch::Unsolvable) || (s.plan.is_empty() && s.explanation.is_some()) {
        let mut lines = vec![
            Line::from(
                "The task is unsolvable, and no approved repair made it solvable.".red().bold(),
            ),
            Line::from(""),
        ];
        let parsed = s
            .explanation
            .as_ref()
            .and_then(|e| serde_json::from_value::<Explanation>(e.clone()).ok());
        match (&s.explanation, parsed) {
            (Some(e), _) if model.show_json => {
                lines.push(Line::from(
                    "The planner's explanation (JSON; J shows it as text):".cyan(),
                ));
                let text = serde_json::to_string_pretty(e).unwrap_or_else(|_| e.to_string());
                lines.extend(text.lines().map(|l| Line::from(l.to_string())));
            }
            (Some(_), Some(x)) => {
                lines.extend(explanation_lines(&x));
                lines.push(Line::from(""));
                lines.push(dim("J shows the explanation as JSON."));
            }
            (Some(e), None) => {
                lines.push(Line::from("The planner's explanation:".cyan()));
                let text = serde_json::to_string_pretty(e).unwrap_or_else(|_| e.to_string());
                lines.extend(text.lines().map(|l| Line::from(l.to_string())));
            }
            (None, _) => lines.push(dim("The planner gave no explanation.")),
        }
        scrolled(frame, body, block("Unsolvable"), lines, model.scroll.plan);
        return;
    }
    scrolled(
        frame,
        body,
        block(format!("Plan ({} steps)", s.plan.len())),
        plan_lines(&s.plan, model.sim.step, &[]),
        model.scroll.plan,
    );
}

/// The explanation as sentences: the summary, the goal atoms no relaxed plan reaches, the
/// predicates nothing achieves (and who needs them), and the blocked actions.
fn explanation_lines(x: &Explanation) -> Vec<Line<'static>> {
    let mut out = vec![Line::from(x.summary.clone())];
    if let Some(e) = &x.error {
        out.push(Line::from(format!("(the explanation is partial: {e})")).yellow());
    }
    if !x.unreachable_goals.is_empty() {
        out.push(Line::from(""));
        out.push(Line::from("Goal atoms that cannot be reached:".cyan()));
        out.extend(x.unreachable_goals.iter().map(|g| Line::from(format!("  {g}"))));
    }
    let none: Vec<_> = x.unachievable_predicates.iter().filter(|p| p.init_atoms == 0).collect();
    if !none.is_empty() {
        out.push(Line::from(""));
        out.push(Line::from("Predicates that no action adds and the initial state lacks:".cyan()));
        for p in none {
            out.push(Line::from(format!(
                "  {}  (needed by {})",
                p.predicate,
                p.needed_by.join(", ")
            )));
        }
    }
    if !x.blocked_actions.is_empty() {
        out.push(Line::from(""));
        out.push(Line::from("Actions that can never apply:".cyan()));
        for b in &x.blocked_actions {
            out.push(Line::from(format!("  {}: {}", b.action, b.reason)));
        }
    }
    out
}
