//! The Camera screen: the scene's camera image beside the facts perceived in it, each marked
//! undecided, accepted, rejected or edited, with the type error of an edit on its field; the
//! problem's facts the image cannot tell are listed after the seen ones, marked "assumed, not
//! seen". The
//! image is drawn by `ratatui-image`: kitty, sixel or iTerm2 graphics where the terminal has
//! them, half-blocks elsewhere (tmux, snapshot tests).

use ratatui::layout::{Constraint, Layout, Rect, Size};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{List, ListItem, ListState, Paragraph, Wrap};
use ratatui::Frame;
use ratatui_image::picker::Picker;
use ratatui_image::{Image, Resize};

use super::common::{block, dim, key_hint, wrapped_height};
use crate::tui::model::Model;
use crate::tui::perception::{FactState, PerceptionState};

/// The picker when the runtime set none (snapshot tests): half-blocks at a fixed font size.
fn fallback_picker() -> Picker {
    Picker::halfblocks()
}

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let p = &model.perception;
    let label = p.source.as_ref().map(|s| s.label.clone()).unwrap_or_else(|| "no scene".into());
    let [main, hints] = Layout::vertical([Constraint::Min(3), Constraint::Length(1)]).areas(area);
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(main);

    let image_title = match &p.seen {
        Some(s) => format!(
            "{} · {}{}",
            s.camera,
            s.scene,
            s.seed.map(|x| format!(" · seed {x}")).unwrap_or_default()
        ),
        None => format!("Camera — {label}"),
    };
    let b = block(image_title);
    let inner = b.inner(left);
    frame.render_widget(b, left);
    match &p.seen {
        Some(_) if !p.looking => draw_image(p, inner, frame),
        _ => {
            let text = if let Some(e) = &p.error {
                vec![
                    Line::from("The camera could not be read.".red().bold()),
                    Line::from(e.clone()),
                ]
            } else if p.looking {
                vec![Line::from("rendering the camera and reading the image…".yellow())]
            } else {
                vec![dim("v looks through the camera")]
            };
            frame.render_widget(Paragraph::new(text).wrap(Wrap { trim: false }), inner);
        }
    }
    draw_facts(model, right, frame);
    frame.render_widget(
        Paragraph::new(key_hint(&[
            ("a", "accept"),
            ("x", "reject"),
            ("e", "edit"),
            ("o", "add"),
            ("A", "all"),
            ("Enter", "use accepted"),
            ("n", "rearrange"),
            ("Esc", "back"),
        ])),
        hints,
    );
}

fn draw_image(p: &PerceptionState, area: Rect, frame: &mut Frame) {
    let Some(seen) = &p.seen else { return };
    if area.width == 0 || area.height == 0 {
        return;
    }
    let Ok(mut memo) = p.memo.0.lock() else { return };
    if memo.as_ref().map(|(r, _)| *r) != Some(area) {
        let picker = p.picker.clone().unwrap_or_else(fallback_picker);
        let img = image::DynamicImage::ImageRgb8((*seen.image).clone());
        match picker.new_protocol(img, Size::new(area.width, area.height), Resize::Fit(None)) {
            Ok(proto) => *memo = Some((area, proto)),
            Err(e) => {
                *memo = None;
                frame.render_widget(
                    Paragraph::new(Line::from(format!("the image cannot be drawn: {e}").red())),
                    area,
                );
                return;
            }
        }
    }
    if let Some((_, proto)) = memo.as_ref() {
        frame.render_widget(Image::new(proto), area);
    }
}

fn draw_facts(model: &Model, area: Rect, frame: &mut Frame) {
    let p = &model.perception;
    let (pending, accepted, rejected) = p.counts();
    let reader = p.seen.as_ref().map(|s| s.reader.clone()).unwrap_or_default();
    let title = format!("Facts: {accepted} ✓ {rejected} ✗ {pending} ? — {reader}");
    let b = block(title);
    let inner = b.inner(area);
    frame.render_widget(b, area);
    if p.facts.is_empty() {
        let msg = if p.seen.is_some() { "no fact was seen (o adds one)" } else { "" };
        frame.render_widget(Paragraph::new(dim(msg)), inner);
        return;
    }
    let error_line = p.facts.get(p.selected).and_then(|f| f.error.clone());
    let mut lines = Vec::new();
    if let Some(buf) = &p.edit {
        let (a, b) = buf.text.split_at(
            buf.text.char_indices().nth(buf.cursor).map(|(i, _)| i).unwrap_or(buf.text.len()),
        );
        lines.push(Line::from(vec![
            Span::raw("edit  ").fg(Color::Gray),
            Span::raw(a.to_string()),
            Span::raw("▏").fg(Color::Cyan),
            Span::raw(b.to_string()),
        ]));
    }
    if let Some(e) = error_line {
        lines.push(Line::from(e.red()));
    }
    let foot = wrapped_height(&lines, inner.width).min(inner.height.saturating_sub(3));
    let [list_area, foot_area] =
        Layout::vertical([Constraint::Min(1), Constraint::Length(foot)]).areas(inner);
    let items: Vec<ListItem> = p
        .facts
        .iter()
        .map(|f| {
            let (mark, style) = match f.state {
                FactState::Pending => ("? ", Style::default().fg(Color::Yellow)),
                FactState::Accepted => ("✓ ", Style::default().fg(Color::Green)),
                FactState::Rejected => {
                    ("✗ ", Style::default().fg(Color::Red).add_modifier(Modifier::CROSSED_OUT))
                }
            };
            let mut spans = vec![Span::styled(mark, style), Span::styled(f.atom.clone(), style)];
            if f.assumed && f.edited() {
                spans.push(Span::raw(format!("  (assumed {})", f.perceived)).fg(Color::Magenta));
            } else if f.assumed {
                spans.push(Span::raw("  assumed, not seen").fg(Color::Magenta));
            } else if f.edited() && !f.perceived.is_empty() {
                spans.push(Span::raw(format!("  (seen {})", f.perceived)).fg(Color::Gray));
            } else if f.perceived.is_empty() {
                spans.push(Span::raw("  (added)").fg(Color::Gray));
            }
            if f.error.is_some() {
                spans.push(Span::raw("  ⚠").fg(Color::Red));
            }
            ListItem::new(Line::from(spans))
        })
        .collect();
    let mut st = ListState::default().with_selected(Some(p.selected));
    frame.render_stateful_widget(
        List::new(items).highlight_style(Style::default().add_modifier(Modifier::REVERSED)),
        list_area,
        &mut st,
    );
    frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }), foot_area);
}
