//! Live solver progress: the branch, search statistics, a chart of best h over time, the
//! finished searches and the LLM exchanges.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Chart, Dataset, GraphType, Paragraph, Wrap};
use ratatui::Frame;

use super::common::{block, dim, field, ms, opt, scrolled};
use crate::tui::model::{Model, RunStatus};
use crate::tui::update::short;

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let run = &model.run;
    let [head, mid, bottom] =
        Layout::vertical([Constraint::Length(4), Constraint::Length(10), Constraint::Min(3)])
            .areas(area);

    let status = match &run.status {
        RunStatus::Idle => Span::raw("idle — pick a scene and press r").fg(Color::Gray),
        RunStatus::Solving => Span::raw("solving (c cancels)").fg(Color::Yellow),
        RunStatus::AwaitingApproval => {
            Span::raw("waiting for your approval").fg(Color::Magenta).bold()
        }
        RunStatus::Cancelling => Span::raw("cancelling…").fg(Color::Yellow),
        RunStatus::Done => Span::raw("done").fg(Color::Green),
        RunStatus::Failed(e) => Span::raw(format!("failed: {e}")).fg(Color::Red).bold(),
    };
    let scene = run.scene.as_ref().map(|s| s.label.clone()).unwrap_or_else(|| "–".into());
    let branch = run.branch.map(|b| b.to_string()).unwrap_or_else(|| "–".into());
    frame.render_widget(
        Paragraph::new(vec![
            Line::from(vec![
                Span::raw("Scene  ").fg(Color::Gray),
                Span::raw(scene).bold(),
                Span::raw("   Branch  ").fg(Color::Gray),
                Span::raw(branch).bold().fg(Color::Cyan),
                Span::raw("   Signature  ").fg(Color::Gray),
                Span::raw(run.signature.as_deref().map(short).unwrap_or("–").to_string()),
            ]),
            Line::from(vec![Span::raw("Status ").fg(Color::Gray), status]),
        ])
        .wrap(Wrap { trim: false })
        .block(block("Run")),
        head,
    );

    let [stats, chart] =
        Layout::horizontal([Constraint::Length(30), Constraint::Min(20)]).areas(mid);
    let lines = match &run.solver {
        None => vec![dim("no search yet")],
        Some(s) => vec![
            field("purpose", s.purpose.clone()),
            field("search", s.search.clone()),
            field("expanded", s.expanded.to_string()),
            field("generated", s.generated.to_string()),
            field("evaluated", s.evaluated.to_string()),
            field("best h", opt(s.best_h)),
            field("f layer", opt(s.f_layer)),
            field("elapsed", ms(s.elapsed_ms)),
        ],
    };
    frame.render_widget(Paragraph::new(lines).block(block("Search")), stats);
    draw_chart(model, chart, frame);

    let mut lines: Vec<Line<'static>> = Vec::new();
    if !run.lookups.is_empty() {
        let l: Vec<String> = run
            .lookups
            .iter()
            .map(|(t, hit)| format!("{t} {}", if *hit { "hit" } else { "miss" }))
            .collect();
        lines.push(Line::from(vec![Span::raw("cache  ").fg(Color::Gray), Span::raw(l.join(", "))]));
    }
    for r in &run.runs {
        lines.push(Line::from(vec![
            Span::raw("search ").fg(Color::Gray),
            Span::raw(format!("{:<10} ", r.purpose)),
            Span::styled(
                format!("{:<11}", r.status),
                Style::default().fg(if r.status == "solved" {
                    Color::Green
                } else {
                    Color::Yellow
                }),
            ),
            Span::raw(format!(
                " {} steps, cost {}, {} expanded, {}",
                r.plan_len,
                opt(r.cost),
                r.expanded,
                ms(r.ms)
            )),
        ]));
    }
    for c in &run.llm {
        let state = match (&c.rejected, &c.model, c.ms) {
            (Some(r), _, _) => Span::raw(format!("rejected: {r}")).fg(Color::Red),
            (None, Some(m), Some(t)) => Span::raw(format!("{m}, {}", ms(t))).fg(Color::Green),
            _ => Span::raw("waiting…").fg(Color::Yellow),
        };
        lines.push(Line::from(vec![
            Span::raw("llm    ").fg(Color::Gray),
            Span::raw(format!("{:<24} ", c.mode)),
            Span::raw(format!("prompt {}  ", short(&c.prompt_sha))).fg(Color::DarkGray),
            state,
        ]));
    }
    if let Some((valid, detail)) = &run.validation {
        lines.push(Line::from(vec![
            Span::raw("valid  ").fg(Color::Gray),
            if *valid { "✓ valid".green() } else { "✗ invalid".red().bold() },
            Span::raw(if detail.is_empty() { String::new() } else { format!("  {detail}") }),
        ]));
    }
    for (t, sig) in &run.cache_writes {
        lines.push(Line::from(vec![
            Span::raw("cached ").fg(Color::Gray),
            Span::raw(format!("{t} {}", short(sig))).fg(Color::Green),
        ]));
    }
    if lines.is_empty() {
        lines.push(dim("searches, LLM calls and validations appear here"));
    }
    scrolled(frame, bottom, block("Steps"), lines, model.scroll.solve);
}

fn draw_chart(model: &Model, area: Rect, frame: &mut Frame) {
    let h = &model.run.history;
    let points: Vec<(f64, f64)> =
        h.iter().filter_map(|p| p.best_h.map(|b| (p.elapsed_ms as f64, b as f64))).collect();
    if points.is_empty() {
        let p = Paragraph::new(dim("best h over time appears once the search reports"))
            .block(block("Best h"));
        frame.render_widget(p, area);
        return;
    }
    let max_x = points.iter().map(|p| p.0).fold(1.0, f64::max);
    let max_y = points.iter().map(|p| p.1).fold(1.0, f64::max);
    let ds = Dataset::default()
        .marker(Marker::Braille)
        .graph_type(GraphType::Line)
        .style(Style::default().fg(Color::Yellow))
        .data(&points);
    let chart = Chart::new(vec![ds])
        .block(block("Best h over time"))
        .x_axis(
            Axis::default()
                .bounds([0.0, max_x])
                .labels(vec![Line::from("0"), Line::from(ms(max_x as u64))])
                .style(Style::default().fg(Color::DarkGray)),
        )
        .y_axis(
            Axis::default()
                .bounds([0.0, max_y])
                .labels(vec![Line::from("0"), Line::from(format!("{}", max_y as u64))])
                .style(Style::default().fg(Color::DarkGray)),
        );
    frame.render_widget(chart, area);
}
