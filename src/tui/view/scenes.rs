//! The scene picker: domains, their problems, and the selected problem's objects, init and goal.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{List, ListItem, ListState, Paragraph, Wrap};
use ratatui::Frame;

use super::common::{block, dim, scrolled};
use crate::tui::model::{Model, SceneFocus};

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let s = &model.scenes;
    if let Some(e) = &s.error {
        let p = Paragraph::new(vec![
            Line::from("The domains folder could not be read.".red().bold()),
            Line::from(""),
            Line::from(e.clone()),
        ])
        .wrap(Wrap { trim: false })
        .block(block(format!("Scenes — {}", s.root.display())));
        frame.render_widget(p, area);
        return;
    }
    if s.domains.is_empty() {
        let p = Paragraph::new(vec![
            Line::from(format!("No domains found in {}.", s.root.display())),
            Line::from(""),
            Line::from("A domain is a folder holding domain.pddl and one or more problem files."),
            Line::from("Start with `cogent tui --domains DIR`, or press R to look again."),
        ])
        .wrap(Wrap { trim: false })
        .block(block(format!("Scenes — {}", s.root.display())));
        frame.render_widget(p, area);
        return;
    }
    let [left, mid, right] = Layout::horizontal([
        Constraint::Percentage(22),
        Constraint::Percentage(22),
        Constraint::Percentage(56),
    ])
    .areas(area);

    let focus_style = |f: SceneFocus| {
        if s.focus == f {
            Style::default().bg(Color::Cyan).fg(Color::Black).add_modifier(Modifier::BOLD)
        } else {
            Style::default().add_modifier(Modifier::REVERSED)
        }
    };
    let domains: Vec<ListItem> = s.domains.iter().map(|d| ListItem::new(d.name.clone())).collect();
    let mut st = ListState::default().with_selected(Some(s.selected_domain));
    frame.render_stateful_widget(
        List::new(domains)
            .block(block(format!("Domains ({})", s.domains.len())))
            .highlight_style(focus_style(SceneFocus::Domains))
            .highlight_symbol("▶ "),
        left,
        &mut st,
    );

    let problems: Vec<ListItem> = s
        .domain()
        .map(|d| {
            d.problems
                .iter()
                .map(|p| {
                    let mut item = ListItem::new(p.name.clone());
                    if p.detail.is_err() {
                        item = item.style(Style::default().fg(Color::Red));
                    }
                    item
                })
                .collect()
        })
        .unwrap_or_default();
    let n = problems.len();
    let mut st = ListState::default().with_selected(Some(s.selected_problem));
    frame.render_stateful_widget(
        List::new(problems)
            .block(block(format!("Problems ({n})")))
            .highlight_style(focus_style(SceneFocus::Problems))
            .highlight_symbol("▶ "),
        mid,
        &mut st,
    );

    let mut lines: Vec<Line<'static>> = Vec::new();
    let title;
    match s.problem() {
        None => {
            title = "Problem".to_string();
            lines.push(dim("This domain has no problem files."));
        }
        Some(p) => {
            title = p.path.strip_prefix(&s.root).unwrap_or(&p.path).display().to_string();
            match &p.detail {
                Err(e) => {
                    lines.push(Line::from("This problem could not be read:".red().bold()));
                    for l in e.lines() {
                        lines.push(Line::from(l.to_string()));
                    }
                }
                Ok(d) => {
                    lines.push(Line::from(vec![
                        Span::raw("Domain  ").fg(Color::Gray),
                        Span::raw(d.domain_name.clone()).bold(),
                        Span::raw("   Problem  ").fg(Color::Gray),
                        Span::raw(d.problem_name.clone()).bold(),
                    ]));
                    lines.push(Line::from(""));
                    lines.push(Line::from(format!("Objects ({})", d.objects.len()).cyan().bold()));
                    lines.push(Line::from(d.objects.join(", ")));
                    lines.push(Line::from(""));
                    lines.push(Line::from(
                        format!("Initial state ({})", d.init.len()).cyan().bold(),
                    ));
                    for f in &d.init {
                        lines.push(Line::from(format!("  {f}")));
                    }
                    lines.push(Line::from(""));
                    lines.push(Line::from("Goal".cyan().bold()));
                    lines.push(Line::from(format!("  {}", d.goal)));
                }
            }
        }
    }
    lines.push(Line::from(""));
    lines.push(dim(
        "Enter: choose and set the goal · r: run with the problem's goal · v: look through the \
         camera",
    ));
    let b = if s.focus == SceneFocus::Detail {
        block(title).border_style(Style::default().fg(Color::Cyan))
    } else {
        block(title)
    };
    scrolled(frame, right, b, lines, s.detail_scroll);
}
