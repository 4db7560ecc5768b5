//! Drawing: `view(&Model, &mut Frame)`. One file per screen or pane. Views only read the Model;
//! anything they need to remember (a list's offset) is recomputed from it every frame.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Tabs, Wrap};
use ratatui::Frame;

use super::model::{Model, RunStatus, Screen};

mod cache;
mod common;
mod goal;
mod help;
mod log;
pub mod patch;
mod perception;
mod plan;
mod review;
mod scenes;
mod sim;
mod solve;
mod topdown;

pub use scenes::middle_ellipsis;

/// The smallest terminal the layout is designed for.
pub const MIN_WIDTH: u16 = 80;
pub const MIN_HEIGHT: u16 = 24;

/// Draws the whole screen.
pub fn view(model: &Model, frame: &mut Frame) {
    let area = frame.area();
    if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
        too_small(area, frame);
        return;
    }
    let [tabs, body, status] =
        Layout::vertical([Constraint::Length(1), Constraint::Min(0), Constraint::Length(1)])
            .areas(area);
    draw_tabs(model, tabs, frame);
    match model.screen {
        Screen::Scenes => scenes::draw(model, body, frame),
        Screen::Goal => goal::draw(model, body, frame),
        Screen::Solve => solve::draw(model, body, frame),
        Screen::Plan => plan::draw(model, body, frame),
        Screen::Review => review::draw(model, body, frame),
        Screen::Patch => patch::draw(model, body, frame),
        Screen::Cache => cache::draw(model, body, frame),
        Screen::Sim => sim::draw(model, body, frame),
        Screen::Log => log::draw(model, body, frame),
        Screen::Camera => perception::draw(model, body, frame),
    }
    draw_status(model, status, frame);
    if model.help {
        help::draw(model, area, frame);
    }
}

fn too_small(area: Rect, frame: &mut Frame) {
    let text = vec![
        Line::from("Terminal too small".bold().fg(Color::Yellow)),
        Line::from(""),
        Line::from(format!("This terminal is {}×{}.", area.width, area.height)),
        Line::from(format!("Cogent needs at least {MIN_WIDTH}×{MIN_HEIGHT}.")),
        Line::from("Enlarge the window, or press q to quit."),
    ];
    let h = (text.len() as u16).min(area.height);
    let y = area.y + area.height.saturating_sub(h) / 2;
    let r = Rect { x: area.x, y, width: area.width, height: h };
    frame.render_widget(
        Paragraph::new(text)
            .alignment(ratatui::layout::Alignment::Center)
            .wrap(Wrap { trim: true }),
        r,
    );
}

fn draw_tabs(model: &Model, area: Rect, frame: &mut Frame) {
    let titles: Vec<Line> = Screen::ALL
        .iter()
        .map(|s| {
            let mut t = s.title().to_string();
            if pending_marker(model, *s) {
                t.push('*');
            }
            Line::from(t)
        })
        .collect();
    let [left, right] = Layout::horizontal([Constraint::Min(0), Constraint::Length(8)]).areas(area);
    frame.render_widget(
        Tabs::new(titles)
            .select(model.screen.index())
            .style(Style::default().fg(Color::Gray))
            .highlight_style(
                Style::default().fg(Color::Black).bg(Color::Cyan).add_modifier(Modifier::BOLD),
            )
            .divider("│"),
        left,
    );
    frame.render_widget(
        Paragraph::new(Line::from(" cogent ".bold().fg(Color::Cyan)))
            .alignment(ratatui::layout::Alignment::Right),
        right,
    );
}

/// A tab is marked when it asks for the operator.
fn pending_marker(model: &Model, screen: Screen) -> bool {
    use super::model::ApprovalItem as A;
    match model.pending.as_ref().map(|p| &p.item) {
        Some(A::Feedback { .. }) => screen == Screen::Review,
        Some(A::Patch { .. }) => screen == Screen::Patch,
        Some(A::Plan { .. }) => screen == Screen::Plan,
        None => false,
    }
}

fn status_word(model: &Model) -> Span<'static> {
    match &model.run.status {
        RunStatus::Idle => "idle".fg(Color::Gray),
        RunStatus::Solving => {
            let spin = ["⠋", "⠙", "⠹", "⠸", "⠼", "⠴", "⠦", "⠧", "⠇", "⠏"];
            let s = spin.get((model.ticks % 10) as usize).copied().unwrap_or("");
            format!("{s} solving").fg(Color::Yellow)
        }
        RunStatus::AwaitingApproval => "awaiting approval".fg(Color::Magenta).bold(),
        RunStatus::Cancelling => "cancelling".fg(Color::Yellow),
        RunStatus::Done if model.sim.status == super::model::SimStatus::Running => {
            "simulating".fg(Color::Blue).bold()
        }
        RunStatus::Done => "done".fg(Color::Green),
        RunStatus::Failed(_) => "failed".fg(Color::Red).bold(),
    }
}

fn draw_status(model: &Model, area: Rect, frame: &mut Frame) {
    let sep = || Span::raw(" │ ").fg(Color::DarkGray);
    let mut spans = vec![Span::raw(" "), Span::raw(model.provider.clone()).fg(Color::Cyan), sep()];
    // The running scene while busy; otherwise the highlighted one (what `r` would run).
    let shown = if model.busy() { model.run.scene.clone() } else { model.selected_scene() };
    match shown.as_ref().or(model.run.scene.as_ref()) {
        Some(s) => spans.push(Span::raw(s.label.clone())),
        None => match model.selected_scene() {
            Some(s) => spans.push(Span::raw(s.label).fg(Color::Gray)),
            None => spans.push(Span::raw("no scene").fg(Color::Gray)),
        },
    }
    spans.push(sep());
    spans.push(status_word(model));
    if model.cache.warning.is_some() {
        spans.push(sep());
        spans.push("⚠ no cache".fg(Color::Red).bold());
    }
    if let Some(b) = &model.save_to {
        spans.push(sep());
        spans.push(Span::raw(format!("write to: {}▏", b.text)).fg(Color::Yellow));
    }
    if let Some(w) = &model.waiting {
        spans.push(sep());
        spans.push(Span::raw(w.clone()).fg(Color::Yellow));
    }
    if let Some(f) = &model.flash {
        spans.push(sep());
        spans.push(Span::raw(f.clone()).fg(Color::Yellow));
    }
    let right =
        if model.session_path.is_some() { "● rec  ? help  q quit " } else { "? help  q quit " };
    let [l, r] =
        Layout::horizontal([Constraint::Min(0), Constraint::Length(right.chars().count() as u16)])
            .areas(area);
    frame.render_widget(
        Paragraph::new(Line::from(spans)).style(Style::default().bg(Color::Black)),
        l,
    );
    frame.render_widget(
        Paragraph::new(Line::from(right.fg(Color::Gray))).style(Style::default().bg(Color::Black)),
        r,
    );
}
