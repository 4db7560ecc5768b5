//! Goal entry: free text parsed into goal atoms (PARSE_GOAL), or the problem's own goal.

use ratatui::layout::{Constraint, Layout, Position, Rect};
use ratatui::style::{Color, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};
use ratatui::Frame;

use super::common::{block, dim};
use crate::tui::model::{GoalChoice, Model};

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let g = &model.goal;
    let [top, input, parsed, using] = Layout::vertical([
        Constraint::Length(5),
        Constraint::Length(3),
        Constraint::Min(4),
        Constraint::Length(4),
    ])
    .areas(area);

    let (label, own_goal) = match model.scenes.problem() {
        Some(p) => (
            model.selected_scene().map(|s| s.label).unwrap_or_default(),
            p.detail
                .as_ref()
                .map(|d| d.goal.clone())
                .unwrap_or_else(|e| format!("(unreadable: {e})")),
        ),
        None => ("no scene chosen".to_string(), "–".to_string()),
    };
    frame.render_widget(
        Paragraph::new(vec![
            Line::from(vec![Span::raw("Scene  ").fg(Color::Gray), Span::raw(label).bold()]),
            Line::from(vec![Span::raw("Problem goal  ").fg(Color::Gray), Span::raw(own_goal)]),
        ])
        .wrap(Wrap { trim: false })
        .block(block("Goal")),
        top,
    );

    let input_block = if g.editing {
        block("Goal in plain words (Enter parses, Esc stops typing)")
            .border_style(Style::default().fg(Color::Yellow))
    } else {
        block("Goal in plain words (type to enter; q quits, r runs)")
    };
    let shown = if g.text.is_empty() && !g.editing {
        Line::from("e.g. \"bring me a beer and leave the kitchen tidy\"".dark_gray())
    } else {
        Line::from(g.text.clone())
    };
    frame.render_widget(Paragraph::new(shown).block(input_block), input);
    if g.editing {
        let inner_w = input.width.saturating_sub(2);
        let x = (g.cursor as u16).min(inner_w.saturating_sub(1));
        frame.set_cursor_position(Position { x: input.x + 1 + x, y: input.y + 1 });
    }

    let mut lines = Vec::new();
    if g.parsing {
        lines.push(Line::from("Parsing the goal…".yellow()));
    } else if let Some(e) = &g.error {
        lines.push(Line::from("The goal was not understood:".red().bold()));
        lines.push(Line::from(e.clone()));
    } else if let Some(atoms) = &g.parsed {
        let n = crate::tui::update::plural(atoms.len(), "goal atom", "goal atoms");
        lines.push(Line::from(format!("Parsed into {n}:").cyan()));
        for a in atoms {
            lines.push(Line::from(format!("  {a}")));
        }
        lines.push(Line::from(""));
        if !g.already_true.is_empty() {
            lines.push(Line::from(
                "This goal already holds in the initial state: a run would do nothing."
                    .yellow()
                    .bold(),
            ));
            match &g.next_reading {
                None => lines.push(dim("Looking for another reading…")),
                Some(Ok(atoms)) => {
                    lines.push(Line::from(vec![
                        "The parser's next reading: ".bold(),
                        Span::raw(atoms.join(" ")).fg(Color::Green),
                        "  (Ctrl-N takes it)".fg(Color::Gray),
                    ]));
                }
                Some(Err(e)) => {
                    lines.push(dim(format!("No other reading ({e}).")));
                    lines.push(dim(
                        "Say what should be true afterwards (e.g. \"hold the beer\", \"open the bottle\").",
                    ));
                }
            }
        }
        lines.push(dim("Enter confirms these atoms; typing edits the text again."));
    } else {
        lines.push(dim("Type a goal and press Enter to parse it into PDDL atoms,"));
        lines.push(dim("or press Ctrl-P (or Enter on an empty field) for the problem's own goal."));
    }
    frame.render_widget(
        Paragraph::new(lines).wrap(Wrap { trim: false }).block(block("Parsed goal")),
        parsed,
    );

    let using_line = match &g.confirmed {
        Some(GoalChoice::ProblemGoal) | None => Line::from(vec![
            Span::raw("The next run uses ").fg(Color::Gray),
            Span::raw("the problem's own goal").bold(),
        ]),
        Some(GoalChoice::Atoms { atoms, .. }) => Line::from(vec![
            Span::raw("The next run uses ").fg(Color::Gray),
            Span::raw(atoms.join(" ")).bold().fg(Color::Green),
        ]),
    };
    frame.render_widget(
        Paragraph::new(vec![using_line, dim("r runs it.")])
            .wrap(Wrap { trim: false })
            .block(block("Run")),
        using,
    );
}
