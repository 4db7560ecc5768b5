//! The cache browser: known plans and known flaws with provenance; inspect and delete.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{List, ListItem, ListState, Paragraph, Wrap};
use ratatui::Frame;

use super::common::{attention_block, block, dim, field, scrolled};
use crate::tui::model::{CacheRow, Model};
use crate::tui::update::short;

pub fn draw(model: &Model, area: Rect, frame: &mut Frame) {
    let c = &model.cache;
    let title = match &c.path {
        Some(p) => format!("Cache — {p}"),
        None => "Cache (disabled)".to_string(),
    };
    if let Some(w) = &c.warning {
        frame.render_widget(
            Paragraph::new(vec![
                Line::from("Running without the cache.".red().bold()),
                Line::from(w.clone()),
                Line::from(""),
                dim("Runs are not looked up in the cache, and approvals are not cached."),
            ])
            .wrap(Wrap { trim: false })
            .block(attention_block(title)),
            area,
        );
        return;
    }
    if let Some(e) = &c.error {
        frame.render_widget(
            Paragraph::new(vec![
                Line::from("The cache could not be read.".red().bold()),
                Line::from(e.clone()),
            ])
            .wrap(Wrap { trim: false })
            .block(block(title)),
            area,
        );
        return;
    }
    if c.rows.is_empty() {
        let msg = if c.loaded {
            "The cache is empty. Approved plans and repairs appear here."
        } else {
            "Reading the cache…"
        };
        frame.render_widget(Paragraph::new(dim(msg)).block(block(title)), area);
        return;
    }
    let (body, confirm) = if c.confirm_delete.is_some() {
        let [a, b] = Layout::vertical([Constraint::Min(3), Constraint::Length(3)]).areas(area);
        (a, Some(b))
    } else {
        (area, None)
    };
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)]).areas(body);
    let items: Vec<ListItem> = c
        .rows
        .iter()
        .map(|r| {
            let kind = if r.table.contains("flaw") { "flaw" } else { "plan" };
            let colour = if kind == "flaw" { Color::Magenta } else { Color::Green };
            let (scene, _) = scene_of(model, r);
            ListItem::new(Line::from(vec![
                Span::raw(format!("{kind:<5}")).fg(colour),
                Span::raw(format!("{scene} ")),
                Span::raw(format!("{} · {}", r.age, r.summary)).fg(Color::Gray),
            ]))
        })
        .collect();
    let mut st = ListState::default().with_selected(Some(c.selected));
    frame.render_stateful_widget(
        List::new(items)
            .block(block(format!("{} ({} entries)", title, c.rows.len())))
            .highlight_style(
                Style::default().bg(Color::Cyan).fg(Color::Black).add_modifier(Modifier::BOLD),
            )
            .highlight_symbol("▶ "),
        left,
        &mut st,
    );
    if let Some(r) = c.rows.get(c.selected) {
        let (scene, goal) = scene_of(model, r);
        let mut lines = vec![
            field("scene", scene),
            field("goal", goal),
            field("approved", format!("{} by {} ({})", r.age, r.approved_by, r.approved_at)),
            field("proposed by", r.proposed_by.clone()),
            field("source", r.source.clone()),
            field("table", r.table.clone()),
            field("signature", r.signature.clone()),
            field("domain fp", r.domain_fp.clone()),
            Line::from(""),
        ];
        lines.extend(r.detail.iter().map(|l| Line::from(l.clone())));
        let b = if c.inspecting {
            block("Entry (PgUp/PgDn scroll, Enter closes)")
                .border_style(Style::default().fg(Color::Cyan))
        } else {
            block("Entry (Enter inspects, d deletes)")
        };
        scrolled(frame, right, b, lines, c.detail_scroll);
    }
    if let (Some(area), Some(i)) = (confirm, c.confirm_delete) {
        let what = c
            .rows
            .get(i)
            .map(|r| format!("{} {}", r.table, short(&r.signature)))
            .unwrap_or_default();
        frame.render_widget(
            Paragraph::new(Line::from(vec![
                Span::raw(format!("Delete {what}?  ")),
                "y".red().bold(),
                Span::raw(" yes, any other key keeps it"),
            ]))
            .block(attention_block("Delete")),
            area,
        );
    }
}

/// The scene and goal an entry belongs to: a problem of the catalogue (its own goal), or a
/// goal typed in this session; else said to be unknown here. Problems of two domains can share
/// a signature (microwave and microwave-flawed): the row's domain decides, and a repaired plan
/// (on a patched domain no scene has) belongs to the scene whose domain's flaw has the same
/// signature.
fn scene_of(model: &Model, row: &CacheRow) -> (String, String) {
    let signature = row.signature.as_str();
    let found = model.scenes.by_signature(signature, Some(&row.domain_fp)).or_else(|| {
        model
            .cache
            .rows
            .iter()
            .filter(|r| r.table == "known_flaws" && r.signature == signature)
            .find_map(|r| model.scenes.by_signature(signature, Some(&r.domain_fp)))
            .or_else(|| model.scenes.by_signature(signature, None))
    });
    if let Some(found) = found {
        return found;
    }
    if let Some((_, scene, goal)) = model.cache.known_goals.iter().find(|(s, ..)| s == signature) {
        return (scene.clone(), goal.clone());
    }
    (
        format!("sig {}", short(signature)),
        "not a scene of this catalogue (a goal typed in another session or elsewhere)".into(),
    )
}
