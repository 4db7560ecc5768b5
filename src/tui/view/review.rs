//! The review pane: a piece of commonsense feedback with its reason, the fixed plan beside the
//! original (inserted steps marked), and accept / reject / edit.

use ratatui::layout::{Constraint, Layout, Position, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};
use ratatui::Frame;
use similar::{capture_diff_slices, Algorithm, DiffTag};

use super::common::{attention_block, block, dim, key_hint, plan_lines, scrolled, wrapped_height};
use crate::hybrid::Decision;
use crate::pddl::PlanStep;
use crate::tui::model::{ApprovalItem, Model};
use crate::tui::update::decision_word;

/// Which steps of `fixed` are not in `original` (by a longest-common-subsequence diff).
pub fn inserted_steps(original: &[PlanStep], fixed: &[PlanStep]) -> Vec<bool> {
    let mut added = vec![false; fixed.len()];
    for op in capture_diff_slices(Algorithm::Myers, original, fixed) {
        let (tag, _, new) = op.as_tag_tuple();
        if matches!(tag, DiffTag::Insert | DiffTag::Replace) {
            for i in new {
                if let Some(a) = added.get_mut(i) {
                    *a = true;
                }
            }
        }
    }
    added
}

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let pending = model.pending.as_ref().and_then(|p| match &p.item {
        ApprovalItem::Feedback { feedback, original, fixed } => {
            Some((feedback, original, fixed, p.edit.as_ref()))
        }
        _ => None,
    });
    let Some((fb, original, fixed, edit)) = pending else {
        draw_history(model, area, frame);
        return;
    };
    let weight = match fb.weight {
        Some(w) => format!("soft goal, weight {w}"),
        None => "hard goal".to_string(),
    };
    let mut lines = vec![
        Line::from(vec![
            Span::raw(format!("{}  ", fb.id)).fg(Color::DarkGray),
            Span::raw(fb.issue.clone()).bold(),
        ]),
        Line::from(vec![Span::raw("Why  ").fg(Color::Gray), Span::raw(fb.reason.clone())]),
        Line::from(vec![
            Span::raw("Fix  ").fg(Color::Gray),
            Span::raw(fb.literal.clone()).fg(Color::Green),
            Span::raw(format!("  ({weight})")).fg(Color::Gray),
        ]),
    ];
    if let Some(buf) = edit {
        lines.push(Line::from(vec![
            Span::raw("Edit ").fg(Color::Yellow).bold(),
            Span::raw(buf.text.clone()).fg(Color::Yellow),
        ]));
        lines.push(dim("Enter accepts the edited literal · Esc stops editing"));
    }
    let head_h = (wrapped_height(&lines, area.width.saturating_sub(2)) + 2).min(area.height / 2);
    let [head, plans] =
        Layout::vertical([Constraint::Length(head_h), Constraint::Min(4)]).areas(area);
    let b = attention_block("Review: commonsense feedback").title_bottom(key_hint(&[
        ("a", "accept"),
        ("x", "reject"),
        ("e", "edit the literal"),
    ]));
    frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }).block(b), head);
    if let Some(buf) = edit {
        // The cursor sits in the edit line, after the id, why and fix lines.
        let w = head.width.saturating_sub(2);
        let above = wrapped_height(
            &[Line::from(fb.issue.clone()), Line::from(format!("Why  {}", fb.reason))],
            w,
        ) + 1;
        let x = head.x + 1 + 5 + buf.cursor as u16;
        let y = head.y + 1 + above;
        if x < head.right().saturating_sub(1) && y < head.bottom().saturating_sub(1) {
            frame.set_cursor_position(Position { x, y });
        }
    }
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(plans);
    let added = inserted_steps(original, fixed);
    scrolled(
        frame,
        left,
        block(format!("Original plan ({} steps)", original.len())),
        plan_lines(original, None, &[]),
        model.scroll.review,
    );
    scrolled(
        frame,
        right,
        block(format!("Fixed plan ({} steps, + new)", fixed.len()))
            .border_style(Style::default().fg(Color::Green)),
        plan_lines(fixed, None, &added),
        model.scroll.review,
    );
}

fn draw_history(model: &Model, area: Rect, frame: &mut Frame) {
    let mut lines: Vec<Line<'static>> = Vec::new();
    for d in &model.decided {
        if let ApprovalItem::Feedback { feedback, fixed, .. } = &d.item {
            let colour = match d.decision {
                Decision::Reject => Color::Red,
                _ => Color::Green,
            };
            lines.push(Line::from(vec![
                Span::raw(format!("{:<9}", decision_word(&d.decision))).fg(colour).bold(),
                Span::raw(feedback.issue.clone()),
            ]));
            let literal = match &d.decision {
                Decision::Edit { literal, .. } => literal.clone(),
                _ => feedback.literal.clone(),
            };
            lines.push(Line::from(vec![
                Span::raw("         "),
                Span::raw(format!("{literal} — fixed plan of {} steps", fixed.len()))
                    .fg(Color::Gray),
            ]));
        }
    }
    if lines.is_empty() {
        lines.push(dim("No feedback is waiting. When a review flags an omission, it appears here"));
        lines.push(dim("with its reason and the fixed plan beside the original."));
    }
    scrolled(frame, area, block("Review"), lines, model.scroll.review);
}
