//! The help overlay: the key table (the same one `update` uses), for everywhere and for the
//! current screen.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Clear, Paragraph};
use ratatui::Frame;

use super::common::block;
use crate::tui::keys::{Action, KeyContext, BINDINGS};
use crate::tui::model::Model;

fn rows(context: KeyContext) -> Vec<Line<'static>> {
    let mut out = vec![Line::from(context.title().to_string().cyan().bold())];
    let mut digits_done = false;
    for b in BINDINGS.iter().filter(|b| b.context == context) {
        if let Action::GoTo(_) = b.action {
            // The nine screen keys are one row.
            if !digits_done {
                out.push(Line::from(vec![
                    Span::raw(format!(" {:<9}", "1…9")).yellow(),
                    Span::raw("jump to a screen"),
                ]));
                digits_done = true;
            }
            continue;
        }
        out.push(Line::from(vec![
            Span::raw(format!(" {:<9}", b.label)).yellow(),
            Span::raw(b.help.to_string()),
        ]));
    }
    out
}

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let w = area.width.saturating_sub(4).min(100);
    let h = area.height.saturating_sub(2).min(24);
    let r = Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    };
    frame.render_widget(Clear, r);
    let b = block("Keys (any key closes)")
        .border_style(ratatui::style::Style::default().fg(Color::Cyan));
    let inner = b.inner(r);
    frame.render_widget(b, r);
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(54), Constraint::Percentage(46)]).areas(inner);
    frame.render_widget(Paragraph::new(rows(KeyContext::Global)), left);
    let mut rest = rows(KeyContext::On(model.screen));
    rest.push(Line::from(""));
    rest.extend(rows(KeyContext::Text));
    frame.render_widget(Paragraph::new(rest), right);
}
