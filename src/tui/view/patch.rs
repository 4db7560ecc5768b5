//! The patch pane: a proposed domain repair as a coloured unified diff of canonical PDDL, with
//! its rationale and whether re-solving succeeded.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};
use ratatui::Frame;

use super::common::{attention_block, block, dim, key_hint, scrolled, wrapped_height};
use crate::hybrid::{Decision, PatchProposal};
use crate::tui::model::{ApprovalItem, Model};
use crate::tui::update::decision_word;

/// The style of one line of a unified diff.
pub fn diff_style(line: &str) -> Style {
    if line.starts_with("+++") || line.starts_with("---") {
        Style::default().add_modifier(Modifier::BOLD)
    } else if line.starts_with('+') {
        Style::default().fg(Color::Green)
    } else if line.starts_with('-') {
        Style::default().fg(Color::Red)
    } else if line.starts_with("@@") {
        Style::default().fg(Color::Cyan)
    } else {
        Style::default()
    }
}

/// A unified diff as styled lines.
pub fn diff_lines(diff: &str) -> Vec<Line<'static>> {
    diff.lines().map(|l| Line::from(Span::styled(l.to_string(), diff_style(l)))).collect()
}

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let patch = model.pending.as_ref().and_then(|p| match &p.item {
        ApprovalItem::Patch { patch } => Some(patch),
        _ => None,
    });
    match patch {
        Some(p) => draw_patch(model, p, true, area, frame),
        None => {
            // The last decided patch, if any, stays visible.
            let last = model.decided.iter().rev().find_map(|d| match &d.item {
                ApprovalItem::Patch { patch } => Some((patch, &d.decision)),
                _ => None,
            });
            match last {
                Some((p, decision)) => {
                    let [head, rest] =
                        Layout::vertical([Constraint::Length(1), Constraint::Min(3)]).areas(area);
                    let colour =
                        if *decision == Decision::Reject { Color::Red } else { Color::Green };
                    frame.render_widget(
                        Paragraph::new(Line::from(vec![
                            Span::raw(format!(" patch {} ", p.id)),
                            Span::raw(decision_word(decision)).fg(colour).bold(),
                        ])),
                        head,
                    );
                    draw_patch(model, p, false, rest, frame);
                }
                None => frame.render_widget(
                    Paragraph::new(vec![
                        dim("No patch is waiting. When the task is proved unsolvable and the gap"),
                        dim("analysis proposes a domain repair, its diff appears here."),
                    ])
                    .block(block("Patch")),
                    area,
                ),
            }
        }
    }
}

fn draw_patch(model: &Model, p: &PatchProposal, pending: bool, area: Rect, frame: &mut Frame) {
    let resolves = if p.resolves {
        Span::raw(format!("✓ re-solved and validated: {} steps", p.plan.len()))
            .fg(Color::Green)
            .bold()
    } else {
        Span::raw("✗ re-solving failed: the patched task has no valid plan").fg(Color::Red).bold()
    };
    let lines = vec![
        Line::from(vec![Span::raw("Why    ").fg(Color::Gray), Span::raw(p.rationale.clone())]),
        Line::from(vec![
            Span::raw("Fixes  ").fg(Color::Gray),
            Span::raw(format!("{} edit(s)", p.fixes.fixes.len())),
        ]),
        Line::from(vec![Span::raw("Result ").fg(Color::Gray), resolves]),
    ];
    let head_h = (wrapped_height(&lines, area.width.saturating_sub(2)) + 2).min(area.height / 2);
    let [head, diff] =
        Layout::vertical([Constraint::Length(head_h), Constraint::Min(4)]).areas(area);
    let title = format!("Patch {}: domain repair", p.id);
    let b = if pending {
        attention_block(title).title_bottom(key_hint(&[("a", "accept"), ("x", "reject")]))
    } else {
        block(title)
    };
    frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }).block(b), head);
    scrolled(frame, diff, block("Diff (canonical PDDL)"), diff_lines(&p.diff), model.scroll.patch);
}
