//! The log pane: everything the loop and the runtime reported, newest at the bottom.

use ratatui::layout::Rect;
use ratatui::style::{Color, Stylize};
use ratatui::text::{Line, Span};
use ratatui::Frame;

use super::common::{block, dim, scrolled};
use crate::tui::model::{Level, Model};

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let lines: Vec<Line<'static>> = if model.logs.is_empty() {
        vec![dim("nothing logged yet")]
    } else {
        model
            .logs
            .iter()
            .map(|l| {
                let (tag, colour) = match l.level {
                    Level::Info => ("info ", Color::Gray),
                    Level::Warn => ("warn ", Color::Yellow),
                    Level::Error => ("error", Color::Red),
                };
                Line::from(vec![
                    Span::raw(format!("{:>4} ", l.seq)).fg(Color::DarkGray),
                    Span::raw(tag).fg(colour),
                    Span::raw(" "),
                    Span::raw(l.text.clone()),
                ])
            })
            .collect()
    };
    // Follow the tail: the offset counts lines up from the bottom.
    // Counted in wrapped rows, so the newest entry is on screen however long the lines are.
    let inner_h = area.height.saturating_sub(2) as usize;
    let inner_w = area.width.saturating_sub(2).max(1);
    let total: usize = lines.iter().map(|l| super::common::line_rows(l, inner_w) as usize).sum();
    let from_top = total.saturating_sub(inner_h).saturating_sub(model.scroll.log as usize);
    let title = if model.session_path.is_some() {
        format!("Log — recording {}", model.session_path.as_deref().unwrap_or(""))
    } else {
        "Log".to_string()
    };
    scrolled(frame, area, block(title), lines, from_top as u16);
}
