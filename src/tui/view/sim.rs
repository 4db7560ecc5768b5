//! The sim panel: joint positions against their limits (gauges), velocities (sparklines), the
//! current action, sim time, real-time factor and the MCAP file being written.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Gauge, Paragraph, Sparkline, Wrap};
use ratatui::Frame;

use super::common::{block, dim};
use crate::tui::model::{JointView, Model, SimStatus};

/// Where `position` sits between `min` and `max`, 0..=1.
pub fn ratio(j: &JointView) -> f64 {
    let span = j.max - j.min;
    if !span.is_finite() || span <= 0.0 {
        return 0.0;
    }
    ((j.position - j.min) / span).clamp(0.0, 1.0)
}

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let s = &model.sim;
    let [head, rest] = Layout::vertical([Constraint::Length(8), Constraint::Min(3)]).areas(area);
    // The scene from above beside the joints where the terminal is wide enough, below them
    // where it is tall enough.
    let joints = match &s.layout {
        Some(l) if rest.width >= 100 => {
            let [j, c] =
                Layout::horizontal([Constraint::Min(60), Constraint::Percentage(38)]).areas(rest);
            super::topdown::draw(l, s, c, frame);
            j
        }
        Some(l) if rest.height >= 26 => {
            let [j, c] = Layout::vertical([Constraint::Length(11), Constraint::Min(8)]).areas(rest);
            super::topdown::draw(l, s, c, frame);
            j
        }
        _ => rest,
    };
    let status = match &s.status {
        SimStatus::Idle => Span::raw("idle — s executes the current plan").fg(Color::Gray),
        SimStatus::Running => Span::raw("running").fg(Color::Yellow).bold(),
        SimStatus::Finished => Span::raw("finished").fg(Color::Green).bold(),
        SimStatus::Failed(e) => Span::raw(format!("failed: {e}")).fg(Color::Red).bold(),
    };
    let action = match (&s.action, s.step) {
        (Some(a), Some(i)) => format!("step {}: {a}", i + 1),
        (Some(a), None) => a.clone(),
        _ => "–".to_string(),
    };
    let rtf = s.real_time_factor.map(|r| format!("{r:.2}×")).unwrap_or_else(|| "–".into());
    let kernel = match &s.check {
        None => Span::raw("–"),
        Some(k) => {
            let at = if k.goal {
                "the goal".to_string()
            } else {
                format!("before step {}", k.index + 1)
            };
            let text = format!("{at}: {} of {} facts hold", k.held, k.checked);
            if k.missing.is_empty() {
                Span::raw(text).fg(Color::Green)
            } else {
                Span::raw(format!("{text}; missing {}", k.missing.join(" "))).fg(Color::Red)
            }
        }
    };
    let outcome = match &s.outcome {
        Some(o) => Span::raw(o.clone()),
        None => Span::raw("–"),
    };
    let [text, bar] = Layout::vertical([Constraint::Length(7), Constraint::Length(1)]).areas(head);
    frame.render_widget(
        Paragraph::new(vec![
            Line::from(vec![Span::raw("Status  ").fg(Color::Gray), status]),
            Line::from(vec![Span::raw("Action  ").fg(Color::Gray), Span::raw(action).bold()]),
            Line::from(vec![
                Span::raw("Sim time  ").fg(Color::Gray),
                Span::raw(format!("{:.2} s", s.sim_time)),
                Span::raw("   Real-time factor  ").fg(Color::Gray),
                Span::raw(rtf),
            ]),
            Line::from(vec![Span::raw("Kernel  ").fg(Color::Gray), kernel]),
            Line::from(vec![Span::raw("Outcome  ").fg(Color::Gray), outcome]),
        ])
        .wrap(Wrap { trim: false })
        .block(block(format!(
            "Simulation — MCAP {}",
            s.mcap_path.as_deref().unwrap_or("not recording")
        ))),
        text,
    );
    frame.render_widget(
        Gauge::default()
            .ratio(s.progress.clamp(0.0, 1.0))
            .label(match s.status {
                SimStatus::Finished => "finished — 100%".to_string(),
                _ => format!("action {:.0}%", s.progress * 100.0),
            })
            .gauge_style(Style::default().fg(Color::Blue).bg(Color::Black)),
        bar,
    );

    let mut all: Vec<&JointView> = s.joints.iter().collect();
    if let Some(g) = &s.gripper {
        all.push(g);
    }
    let b = block("Joints: position within limits · |velocity|");
    let inner = b.inner(joints);
    frame.render_widget(b, joints);
    if all.is_empty() {
        frame.render_widget(Paragraph::new(dim("no joint states yet")), inner);
        return;
    }
    // One velocity scale for all joints, so the sparklines compare.
    let vmax = all.iter().flat_map(|j| j.velocity_history.iter()).fold(0.05_f64, |a, v| a.max(*v));
    let skip = (model.scroll.sim as usize).min(all.len().saturating_sub(1));
    let rows = Layout::vertical(vec![Constraint::Length(1); all.len() - skip]).split(inner);
    for (j, row) in all.iter().skip(skip).zip(rows.iter()) {
        let [name, gauge, value, spark] = Layout::horizontal([
            Constraint::Length(14),
            Constraint::Percentage(45),
            Constraint::Length(18),
            Constraint::Min(6),
        ])
        .areas(*row);
        let r = ratio(j);
        let near_limit = !(0.05..=0.95).contains(&r);
        frame.render_widget(Paragraph::new(Line::from(j.name.clone())), name);
        frame.render_widget(
            Gauge::default().ratio(r).label(format!("{:+.3}", j.position)).gauge_style(
                Style::default()
                    .fg(if near_limit { Color::Red } else { Color::Green })
                    .bg(Color::Black),
            ),
            gauge,
        );
        frame.render_widget(
            Paragraph::new(Line::from(format!(" [{:+.2},{:+.2}]", j.min, j.max).dark_gray())),
            value,
        );
        let data: Vec<u64> =
            j.velocity_history.iter().map(|v| (v / vmax * 1000.0).round() as u64).collect();
        // Newest samples on the right: show the tail that fits.
        let tail = data.len().saturating_sub(spark.width as usize);
        frame.render_widget(
            Sparkline::default()
                .data(data.get(tail..).unwrap_or(&[]).to_vec())
                .max(1000)
                .style(Style::default().fg(Color::Yellow)),
            spark,
        );
    }
}
