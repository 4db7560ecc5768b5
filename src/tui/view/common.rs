//! Shared drawing helpers: bordered blocks, scrolled paragraphs, numbered plans.

use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, BorderType, Paragraph, Wrap};
use ratatui::Frame;

use crate::pddl::PlanStep;

/// A bordered block with a title.
pub fn block(title: impl Into<String>) -> Block<'static> {
    Block::bordered()
        .border_type(BorderType::Rounded)
        .border_style(Style::default().fg(Color::DarkGray))
        .title(Span::raw(format!(" {} ", title.into())).fg(Color::Cyan).bold())
}

/// A highlighted block (something waits for the operator here).
pub fn attention_block(title: impl Into<String>) -> Block<'static> {
    Block::bordered()
        .border_type(BorderType::Double)
        .border_style(Style::default().fg(Color::Magenta))
        .title(Span::raw(format!(" {} ", title.into())).fg(Color::Magenta).bold())
}

/// Renders `lines` in a block, wrapped, starting at line `scroll` (clamped so that the last
/// line stays visible). The title shows the position when the content is longer than the area.
pub fn scrolled(
    frame: &mut Frame,
    area: Rect,
    block: Block<'static>,
    lines: Vec<Line<'static>>,
    scroll: u16,
) {
    let inner_h = area.height.saturating_sub(2);
    let inner_w = area.width.saturating_sub(2).max(1);
    // Rows each line takes once wrapped, so the clamp keeps the tail reachable.
    let rows: Vec<u16> = lines.iter().map(|l| line_rows(l, inner_w)).collect();
    let total: u32 = rows.iter().map(|r| *r as u32).sum();
    let max_scroll = total.saturating_sub(inner_h as u32).min(u16::MAX as u32) as u16;
    let scroll = scroll.min(max_scroll);
    let block = if total > inner_h as u32 {
        block.title_bottom(
            Line::from(format!(
                " {}–{} of {} ",
                scroll + 1,
                (scroll as u32 + inner_h as u32).min(total),
                total
            ))
            .fg(Color::DarkGray)
            .right_aligned(),
        )
    } else {
        block
    };
    frame.render_widget(
        Paragraph::new(lines).block(block).wrap(Wrap { trim: false }).scroll((scroll, 0)),
        area,
    );
}

/// A label/value line: `label` dim, `value` plain.
pub fn field(label: &str, value: impl Into<String>) -> Line<'static> {
    Line::from(vec![Span::raw(format!("{label:<12}")).fg(Color::Gray), Span::raw(value.into())])
}

/// Numbered plan steps; `highlight` marks one step, `added` marks inserted steps.
pub fn plan_lines(
    plan: &[PlanStep],
    highlight: Option<usize>,
    added: &[bool],
) -> Vec<Line<'static>> {
    plan.iter()
        .enumerate()
        .map(|(i, step)| {
            let num = format!("{:>3}. ", i + 1);
            let is_added = added.get(i).copied().unwrap_or(false);
            let mut style = Style::default();
            if is_added {
                style = style.fg(Color::Green).add_modifier(Modifier::BOLD);
            }
            if highlight == Some(i) {
                style = style.bg(Color::Blue).fg(Color::White).add_modifier(Modifier::BOLD);
            }
            let marker = if highlight == Some(i) {
                "▶"
            } else if is_added {
                "+"
            } else {
                " "
            };
            Line::from(vec![
                Span::styled(marker.to_string(), style),
                Span::styled(
                    num,
                    style.fg(if highlight == Some(i) { Color::White } else { Color::DarkGray }),
                ),
                Span::styled(step.to_string(), style),
            ])
        })
        .collect()
}

/// Milliseconds as `1.234 s` or `56 ms`.
pub fn ms(ms: u64) -> String {
    if ms >= 1000 {
        format!("{}.{:03} s", ms / 1000, ms % 1000)
    } else {
        format!("{ms} ms")
    }
}

/// An optional number, or `–`.
pub fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map(|v| v.to_string()).unwrap_or_else(|| "–".to_string())
}

/// Rows `line` takes when word-wrapped into `width` columns (greedy, like `Wrap`).
pub fn line_rows(line: &Line, width: u16) -> u16 {
    let width = width.max(1) as usize;
    let text: String = line.spans.iter().map(|s| s.content.as_ref()).collect();
    let mut rows = 1usize;
    let mut col = 0usize;
    for word in text.split_inclusive(' ') {
        let mut w = word.chars().count();
        if col + w.saturating_sub(word.ends_with(' ') as usize) > width && col > 0 {
            rows += 1;
            col = 0;
        }
        while w > width {
            rows += 1;
            w -= width;
        }
        col += w;
    }
    rows.min(u16::MAX as usize) as u16
}

/// Rows `lines` take when word-wrapped into `width` columns.
pub fn wrapped_height(lines: &[Line], width: u16) -> u16 {
    lines.iter().map(|l| line_rows(l, width)).fold(0u16, |a, b| a.saturating_add(b))
}

/// A key hint for a block's bottom border: `[("a", "accept"), ("x", "reject")]`.
pub fn key_hint(keys: &[(&str, &str)]) -> Line<'static> {
    let mut spans = vec![Span::raw(" ")];
    for (k, what) in keys {
        spans.push(Span::raw(k.to_string()).fg(Color::Yellow).bold());
        spans.push(Span::raw(format!(" {what}  ")));
    }
    Line::from(spans)
}

/// A line of dim text.
pub fn dim(s: impl Into<String>) -> Line<'static> {
    Line::from(Span::raw(s.into()).fg(Color::DarkGray))
}
