//! The sim panel's top-down view on a ratatui canvas: the table and the furniture, the
//! platforms and the cubes where the run started, the doors and drawers at their live joint
//! values (green when open), the robot's base with the reach of its arm, and the arm itself
//! from the live joint states (forward kinematics), the hand marked.

use ratatui::layout::Rect;
use ratatui::style::{Color, Stylize};
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::canvas::{Canvas, Circle, Line as CLine, Rectangle};
use ratatui::Frame;

use super::common::block;
use crate::tui::model::SimState;
use crate::tui::topdown::{arm_outline, Rect2, TopDown};

fn rect(r: &Rect2, color: Color) -> Rectangle {
    Rectangle { x: r.x0, y: r.y0, width: r.x1 - r.x0, height: r.y1 - r.y0, color }
}

/// A plan view: world x to the right, world y up.
fn to_screen(x: f64, y: f64) -> (f64, f64) {
    (x, y)
}

pub fn draw(layout: &TopDown, sim: &SimState, area: Rect, frame: &mut Frame) {
    let b = layout.bounds();
    // Keep metres square: a cell is about twice as tall as it is wide.
    let inner_w = f64::from(area.width.saturating_sub(2).max(1));
    let inner_h = f64::from(area.height.saturating_sub(2).max(1)) * 2.0;
    let (sx0, sx1) = (b.x0, b.x1);
    let (sy0, sy1) = (b.y0, b.y1);
    let scale = ((sx1 - sx0) / inner_w).max((sy1 - sy0) / inner_h);
    let (cx, cy) = ((sx0 + sx1) / 2.0, (sy0 + sy1) / 2.0);
    let (hw, hh) = (scale * inner_w / 2.0, scale * inner_h / 2.0);
    let joints: Vec<f64> = sim.joints.iter().map(|j| j.position).collect();
    let arm = arm_outline(&joints, layout.base);
    let held = sim.action.as_deref().unwrap_or("");
    let canvas = Canvas::default()
        .block(block(format!("{} from above", layout.scene)))
        .marker(Marker::Braille)
        .x_bounds([cx - hw, cx + hw])
        .y_bounds([cy - hh, cy + hh])
        .paint(|ctx| {
            let flip = |r: &Rect2| {
                let (a, b) = to_screen(r.x0, r.y0);
                let (c, d) = to_screen(r.x1, r.y1);
                Rect2 { x0: a.min(c), y0: b.min(d), x1: a.max(c), y1: b.max(d) }
            };
            if layout.furniture.is_empty() {
                ctx.draw(&rect(&flip(&layout.table), Color::DarkGray));
            }
            for f in &layout.furniture {
                ctx.draw(&rect(&flip(&f.rect), Color::DarkGray));
            }
            for f in &layout.fixtures {
                let c = f.corners();
                let open = f.open_value.abs() > 0.0 && (f.value / f.open_value) > 0.5;
                let colour = if open { Color::Green } else { Color::Gray };
                // The twelve edges of the panel box (corner index bits: x, y, z).
                for i in 0..8usize {
                    for bit in [1usize, 2, 4] {
                        let j = i | bit;
                        if j == i {
                            continue;
                        }
                        let (Some(a), Some(b)) = (c.get(i), c.get(j)) else { continue };
                        let (x1, y1) = to_screen(a[0], a[1]);
                        let (x2, y2) = to_screen(b[0], b[1]);
                        ctx.draw(&CLine { x1, y1, x2, y2, color: colour });
                    }
                }
            }
            let (bx, by) = to_screen(layout.base[0], layout.base[1]);
            ctx.draw(&Circle { x: bx, y: by, radius: layout.reach, color: Color::Blue });
            ctx.draw(&Circle { x: bx, y: by, radius: 0.06, color: Color::White });
            for p in &layout.platforms {
                let r = flip(&p.rect);
                ctx.draw(&rect(&r, Color::Yellow));
                ctx.print(r.x0, r.y0 - 0.02, Line::from(p.name.clone().yellow()));
            }
            ctx.layer();
            for c in &layout.cubes {
                let r = flip(&c.rect);
                let colour = if held.contains(&c.name) { Color::Magenta } else { Color::Red };
                ctx.draw(&rect(&r, colour));
            }
            if let Some(pts) = &arm {
                for w in pts.windows(2) {
                    let (x1, y1) = to_screen(w[0][0], w[0][1]);
                    let (x2, y2) = to_screen(w[1][0], w[1][1]);
                    ctx.draw(&CLine { x1, y1, x2, y2, color: Color::Cyan });
                }
                if let Some(t) = pts.last() {
                    let (x, y) = to_screen(t[0], t[1]);
                    ctx.draw(&Circle { x, y, radius: 0.02, color: Color::Green });
                }
            }
        });
    frame.render_widget(canvas, area);
}
