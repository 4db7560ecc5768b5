//! The kitchen from pixels: labelled pixels → world points (depth, intrinsics, the camera's
//! pose) → fixture values and item places → the binding's rules → atoms.
//!
//! - A revolute fixture whose panel reaches away from its hinge (a door, the oven's
//!   bottom-hinged door) is read by fitting the panel's plane: its points are flattened across
//!   the hinge axis (static map knowledge, like the intrinsics), the principal direction of
//!   the flattened points between 10 % and 80 % of the leaf's reach (the free edge's face and
//!   the handle bar near it lie across the plane; refitted on the points within 3 cm of the
//!   first fit) is the panel's direction, and its signed angle about the axis from the closed
//!   panel's direction (the panel box's longest axis across the hinge) is the door's angle.
//! - A lever (panel on the axis, handle away from it) is read from the handle's points: the
//!   median angle about the axis from the closed handle's direction. A knob (handle on the
//!   axis) from the principal direction of its points in front of the panel, folded into the
//!   half turn starting just below closed.
//! - A prismatic fixture (a drawer, a button) is read from its front face: the 98th percentile
//!   of its points along the axis, less the closed panel's extent that way.
//! - An item is its colour's points: its centre is their median, moved half a radius away from
//!   the camera (the visible half of a cylinder lies toward it); its bottom the median height
//!   less half the item's height. It rests on a surface or a volume's floor when its centre is
//!   over it and its bottom within [`REST_TOLERANCE`] (or 30 % of its height) of it; an item
//!   that rests nowhere is held. A capped bottle's cap is judged
//!   only when the bottle shows at least [`CAP_READABLE_POINTS`] points (a cap is a few pixels
//!   from across the room): cap points above its top half mean the cap is on.
//! - The base's station comes from the base's odometry (its drive, like the camera's pose),
//!   not from the image; without odometry `base-at` is unknown.
//!
//! What the image cannot tell is reported as unknown, never as false: a part with fewer than
//! [`MIN_POINTS`] points (hidden behind a closed door, out of view), a cap too small to judge,
//! and rules no image shows (a running cycle, heat, water).

use super::model::{ItemModel, KitchenModel};
use crate::sim::binding::{FactRule, RuleKind};
use crate::sim::kitchen::{inside, FixtureSpec, JointKind};
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use std::collections::BTreeSet;

/// Fewest labelled pixels that make a fixture or an item seen (the truth's
/// `sim::seen_truth::MIN_VISIBLE_PIXELS` counts the same for a part to be visible)...
pub const MIN_POINTS: usize = 20;
/// ...of which this many must have most of their neighbours agree (the rest are blends).
pub const MIN_SOLID_POINTS: usize = 8;
/// Points a lever or a knob must show before its angle is read (a handle a few pixels across
/// gives no direction).
pub const MIN_HANDLE_POINTS: usize = 60;

/// A frame's kitchen pixels as world points, by the model's fixture, item and cap index:
/// the points of pixels whose neighbours agree, and the counts of every labelled pixel.
pub struct Labelled {
    pub fixtures: Vec<Vec<Point3<f64>>>,
    pub items: Vec<Vec<Point3<f64>>>,
    pub caps: Vec<Vec<Point3<f64>>>,
    pub raw_fixtures: Vec<usize>,
    pub raw_items: Vec<usize>,
}
/// Points a capped bottle must show before its cap is judged.
pub const CAP_READABLE_POINTS: usize = 220;
/// Slack of "its bottom is on that support" (m).
pub const REST_TOLERANCE: f64 = 0.05;

/// A fixture as measured.
#[derive(Clone, Debug, Serialize)]
pub struct FixtureSeen {
    pub name: String,
    /// Joint value (rad or m).
    pub value: f64,
    pub points: usize,
}

/// An item as measured.
#[derive(Clone, Debug, Serialize)]
pub struct ItemSeen {
    pub name: String,
    pub centre: [f64; 3],
    pub bottom: f64,
    /// The support it rests on (a surface or a volume), if any.
    pub rests_on: Option<String>,
    /// The volume its centre is inside, if any.
    pub inside: Option<String>,
    /// Whether its cap is on (capped bottles that show enough of themselves).
    pub cap_on: Option<bool>,
    pub points: usize,
}

/// An atom pattern the image cannot tell: `predicate` over any arguments, or only atoms
/// mentioning `object`.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct Unknown {
    pub predicate: String,
    pub object: Option<String>,
    pub why: String,
}

impl Unknown {
    /// Whether `atom` matches.
    pub fn covers(&self, atom: &str) -> bool {
        let words: Vec<String> = atom
            .trim()
            .trim_start_matches('(')
            .trim_end_matches(')')
            .split_whitespace()
            .map(|w| w.to_lowercase())
            .collect();
        words.first().map(|p| p == &self.predicate.to_lowercase()).unwrap_or(false)
            && self
                .object
                .as_ref()
                .map(|o| words.iter().skip(1).any(|w| w == &o.to_lowercase()))
                .unwrap_or(true)
    }
}

/// Everything a kitchen image told.
#[derive(Clone, Debug, Default, Serialize)]
pub struct KitchenSeen {
    pub facts: Vec<String>,
    pub fixtures: Vec<FixtureSeen>,
    pub items: Vec<ItemSeen>,
    pub unknown: Vec<Unknown>,
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[(((v.len() - 1) as f64) * q).round() as usize]
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Principal direction of 2-D points about their mean: the angle of the major axis.
fn principal_angle(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (x, y) in pts {
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
        sxy += (x - mx) * (y - my);
    }
    Some(0.5 * (2.0 * sxy).atan2(sxx - syy))
}

/// Whether a revolute fixture is a door (its panel reaches away from the hinge).
fn is_door(f: &FixtureSpec) -> bool {
    let a = v3(f.axis).normalize();
    let c = v3(f.panel_center);
    (c - a * c.dot(&a)).norm() > 0.05
}

/// The joint value of `f` from its points (world), if they tell it.
pub fn fixture_value(f: &FixtureSpec, pts: &[Point3<f64>]) -> Option<f64> {
    let o = v3(f.origin);
    let a = v3(f.axis).normalize();
    let flat = |v: Vector3<f64>| v - a * v.dot(&a);
    match f.joint {
        JointKind::Prismatic => {
            let mut along: Vec<f64> = pts.iter().map(|p| (p.coords - o).dot(&a)).collect();
            let half: f64 = (0..3).map(|k| f.panel_half[k] * a[k].abs()).sum();
            Some(percentile(&mut along, 0.98) - v3(f.panel_center).dot(&a) - half)
        }
        JointKind::Revolute => {
            let u0 = flat(v3(f.panel_center));
            let h0 = flat(v3(f.handle));
            if is_door(f) {
                // A door: the panel's plane. Closed, it runs along the panel box's longest
                // axis across the hinge, toward the panel.
                let hh = v3(f.panel_half);
                let e1 = [Vector3::x(), Vector3::y(), Vector3::z()]
                    .into_iter()
                    .zip([hh.x, hh.y, hh.z])
                    .filter(|(v, _)| flat(*v).norm() > 0.5)
                    .max_by(|x, y| x.1.total_cmp(&y.1))
                    .map(|(v, _)| flat(v).normalize())?;
                let e1 = if e1.dot(&u0) < 0.0 { -e1 } else { e1 };
                let e2 = a.cross(&e1);
                // The leaf's reach from the hinge; its free edge and the handle near it lie
                // across the panel's plane, so only the inner 10-80 % of the reach is fitted.
                let (c, h) = (v3(f.panel_center), v3(f.panel_half));
                let mut reach: f64 = 0.0;
                for k in 0..8 {
                    let sgn = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
                    let corner = c + Vector3::new(sgn(1) * h.x, sgn(2) * h.y, sgn(4) * h.z);
                    reach = reach.max(flat(corner).norm());
                }
                let q: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|p| flat(p.coords - o))
                    .filter(|r| r.norm() > 0.1 * reach && r.norm() < 0.8 * reach)
                    .map(|r| (r.dot(&e1), r.dot(&e2)))
                    .collect();
                let mut phi = principal_angle(&q)?;
                for _ in 0..2 {
                    let n = q.len() as f64;
                    let (mx, my) = q.iter().fold((0.0, 0.0), |s, p| (s.0 + p.0, s.1 + p.1));
                    let (mx, my) = (mx / n, my / n);
                    let (c, s) = (phi.cos(), phi.sin());
                    let inliers: Vec<(f64, f64)> = q
                        .iter()
                        .copied()
                        .filter(|(x, y)| (-(x - mx) * s + (y - my) * c).abs() < 0.03)
                        .collect();
                    phi = principal_angle(&inliers).unwrap_or(phi);
                }
                // The panel reaches from the hinge toward its points.
                let (mx, my) = q.iter().fold((0.0, 0.0), |s, p| (s.0 + p.0, s.1 + p.1));
                if mx * phi.cos() + my * phi.sin() < 0.0 {
                    phi += std::f64::consts::PI;
                }
                Some(crate::sim::kitchen::angle_diff(phi, 0.0))
            } else if h0.norm() > 0.05 {
                // A lever: the handle's angle about the axis.
                let e1 = h0.normalize();
                let e2 = a.cross(&e1);
                let mut angles: Vec<f64> = pts
                    .iter()
                    .map(|p| flat(p.coords - o))
                    .filter(|r| r.norm() > 0.6 * h0.norm())
                    .map(|r| r.dot(&e2).atan2(r.dot(&e1)))
                    .collect();
                (angles.len() >= 3).then(|| percentile(&mut angles, 0.5))
            } else {
                // A knob: the handle's long direction, in front of the panel.
                let front: f64 = v3(f.panel_center).dot(&a)
                    + (0..3).map(|k| f.panel_half[k] * a[k].abs()).sum::<f64>();
                let hh = v3(f.handle_half);
                let long = flat(Vector3::new(hh.x, 0.0, 0.0))
                    .norm()
                    .max(flat(Vector3::new(0.0, hh.y, 0.0)).norm())
                    .max(flat(Vector3::new(0.0, 0.0, hh.z)).norm());
                let e1 = [Vector3::x(), Vector3::y(), Vector3::z()]
                    .into_iter()
                    .map(flat)
                    .zip([hh.x, hh.y, hh.z])
                    .find(|(v, h)| v.norm() > 0.5 && (*h - long).abs() < 1e-9)
                    .map(|(v, _)| v.normalize())?;
                let e2 = a.cross(&e1);
                let q: Vec<(f64, f64)> = pts
                    .iter()
                    .filter(|p| (p.coords - o).dot(&a) > front + 0.004)
                    .map(|p| {
                        let r = flat(p.coords - o);
                        (r.dot(&e1), r.dot(&e2))
                    })
                    .collect();
                let phi = principal_angle(&q)?;
                let start = f.range[0] - 0.3;
                let mut v = phi;
                while v < start {
                    v += std::f64::consts::PI;
                }
                while v >= start + std::f64::consts::PI {
                    v -= std::f64::consts::PI;
                }
                Some(v)
            }
        }
    }
}

/// An item's place from its points; `eye` is the camera's optical centre.
fn item_place(it: &ItemModel, pts: &[Point3<f64>], eye: &Vector3<f64>) -> (Vector3<f64>, f64) {
    let mut xs: Vec<f64> = pts.iter().map(|p| p.x).collect();
    let mut ys: Vec<f64> = pts.iter().map(|p| p.y).collect();
    let mut zs: Vec<f64> = pts.iter().map(|p| p.z).collect();
    let (x, y, z) = (percentile(&mut xs, 0.5), percentile(&mut ys, 0.5), percentile(&mut zs, 0.5));
    let top = percentile(&mut zs, 0.95);
    let away = Vector3::new(x - eye.x, y - eye.y, 0.0);
    let shift = if away.norm() > 1e-6 { away.normalize() * 0.5 * it.radius } else { away };
    // The median point is the middle of what shows; with the lower part hidden behind another
    // item it lies too high, while the top (which the overview camera looks down on) does not,
    // so the lower of the two estimates is the base.
    let bottom = (z - it.height / 2.0).min(top - it.height);
    (Vector3::new(x + shift.x, y + shift.y, bottom + it.height / 2.0), bottom)
}

/// Reads a kitchen's facts off labelled world points; `eye` is the camera's optical centre,
/// `odometry` the base's `(x, y, yaw)` if its drive reports it.
pub fn read(
    model: &KitchenModel,
    px: &Labelled,
    eye: &Vector3<f64>,
    odometry: Option<[f64; 3]>,
) -> KitchenSeen {
    let b = &model.binding;
    let mut out = KitchenSeen::default();
    let seen = |raw: Option<&usize>, solid: usize| {
        raw.copied().unwrap_or(0) >= MIN_POINTS && solid >= MIN_SOLID_POINTS
    };
    for (i, ((f, _), pts)) in model.fixtures.iter().zip(&px.fixtures).enumerate() {
        if !seen(px.raw_fixtures.get(i), pts.len()) {
            continue;
        }
        if f.joint == JointKind::Revolute && !is_door(f) && pts.len() < MIN_HANDLE_POINTS {
            continue;
        }
        if let Some(value) = fixture_value(f, pts) {
            out.fixtures.push(FixtureSeen { name: f.name.clone(), value, points: pts.len() });
        }
    }
    for (i, ((it, pts), cap)) in model.items.iter().zip(&px.items).zip(&px.caps).enumerate() {
        if !seen(px.raw_items.get(i), pts.len()) {
            continue;
        }
        let (c, bottom) = item_place(it, pts, eye);
        let tol = REST_TOLERANCE.max(0.3 * it.height);
        let mut rests_on = None;
        for s in &model.surfaces {
            let e = s.extent;
            if c.x >= e[0]
                && c.x <= e[1]
                && c.y >= e[2]
                && c.y <= e[3]
                && (bottom - s.height).abs() <= tol
            {
                rests_on = Some(s.name.clone());
            }
        }
        let mut within = None;
        for v in &model.volumes {
            if inside(v, &c) {
                within = Some(v.name.clone());
                let floor = v.center[2] - v.half_extents[2];
                if (bottom - floor).abs() <= tol {
                    rests_on = Some(v.name.clone());
                }
            }
        }
        let cap_on = (it.cap.is_some() && pts.len() >= CAP_READABLE_POINTS).then(|| {
            let top = bottom + it.height;
            cap.iter()
                .filter(|p| {
                    let d = ((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt();
                    d < it.radius + 0.03 && p.z > top - it.height / 2.0 && p.z < top + 0.08
                })
                .count()
                >= 2
        });
        out.items.push(ItemSeen {
            name: it.name.clone(),
            centre: [c.x, c.y, c.z],
            bottom,
            rests_on,
            inside: within,
            cap_on,
            points: pts.len(),
        });
    }
    let seen_item = |name: &str| out.items.iter().find(|i| i.name == name);
    let value = |name: &str| out.fixtures.iter().find(|f| f.name == name).map(|f| f.value);
    let robot = b.robot.clone().unwrap_or_default();
    let mut facts = BTreeSet::new();
    let mut unknown = BTreeSet::new();
    let unknown_of = |rule: &FactRule, object: Option<&str>, why: &str| Unknown {
        predicate: rule.predicate.clone(),
        object: object.map(|o| o.to_string()),
        why: why.to_string(),
    };
    let held = |i: &ItemSeen| i.rests_on.is_none();
    for rule in &b.facts {
        let p = &rule.predicate;
        if !rule.rule.from_pixels() {
            unknown.insert(unknown_of(rule, None, "no image shows it"));
            continue;
        }
        match rule.rule {
            RuleKind::BaseAt => {
                let Some(base) = odometry else {
                    unknown.insert(unknown_of(rule, None, "no odometry"));
                    continue;
                };
                for (loc, sts) in &b.stations {
                    let here = sts
                        .iter()
                        .filter_map(|st| model.stations.iter().find(|s| &s.name == st))
                        .any(|s| crate::sim::kitchen::AT_LOCATION.holds(&base, &s.pose));
                    if here {
                        facts.insert(format!("({p} {robot} {loc})"));
                    }
                }
            }
            RuleKind::HandEmpty => {
                let holding_any =
                    b.items.values().any(|item| seen_item(item).map(held).unwrap_or(false));
                if !holding_any {
                    facts.insert(if robot.is_empty() {
                        format!("({p})")
                    } else {
                        format!("({p} {robot})")
                    });
                }
            }
            RuleKind::Holding | RuleKind::OnSurface | RuleKind::Inside | RuleKind::CapOff => {
                for (obj, item) in &b.items {
                    let Some(i) = seen_item(item) else {
                        unknown.insert(unknown_of(rule, Some(obj), "not in the image"));
                        continue;
                    };
                    match rule.rule {
                        RuleKind::Holding if held(i) => {
                            facts.insert(format!("({p} {robot} {obj})"));
                        }
                        RuleKind::OnSurface if !held(i) => {
                            for (loc, surf) in &b.surfaces {
                                if i.rests_on.as_deref() == Some(surf.as_str()) {
                                    facts.insert(format!("({p} {obj} {loc})"));
                                }
                            }
                        }
                        RuleKind::Inside => {
                            if let Some(v) = &rule.volume {
                                if i.inside.as_deref() == Some(v.as_str()) {
                                    facts.insert(format!("({p} {obj})"));
                                }
                            } else {
                                for (container, parts) in &b.parts {
                                    if parts.get("volume").map(|v| Some(v.as_str()))
                                        == Some(i.inside.as_deref())
                                    {
                                        facts.insert(format!("({p} {obj} {container})"));
                                    }
                                }
                            }
                        }
                        RuleKind::CapOff => {
                            let capped =
                                model.items.iter().any(|m| &m.name == item && m.cap.is_some());
                            match i.cap_on {
                                Some(false) => {
                                    facts.insert(format!("({p} {obj})"));
                                }
                                None if capped => {
                                    unknown.insert(unknown_of(
                                        rule,
                                        Some(obj),
                                        "the cap is too small to tell at this distance",
                                    ));
                                }
                                _ => {}
                            }
                        }
                        _ => {}
                    }
                }
            }
            RuleKind::Above | RuleKind::Below => {
                let test = |v: f64| match rule.rule {
                    RuleKind::Above => v > rule.threshold,
                    _ => v < rule.threshold,
                };
                let mut targets: Vec<(Option<String>, String)> = Vec::new();
                if let Some(f) = &rule.fixture {
                    targets.push((None, f.clone()));
                } else if let Some(role) = &rule.part {
                    for (obj, parts) in &b.parts {
                        if let Some(f) = parts.get(role) {
                            targets.push((Some(obj.clone()), f.clone()));
                        }
                    }
                }
                for (obj, f) in targets {
                    match value(&f) {
                        Some(v) if test(v) => {
                            facts.insert(match &obj {
                                Some(o) => format!("({p} {o})"),
                                None => format!("({p})"),
                            });
                        }
                        Some(_) => {}
                        None => {
                            let mut u = unknown_of(rule, obj.as_deref(), "");
                            u.why = format!("{f} is not in the image");
                            unknown.insert(u);
                        }
                    }
                }
            }
            RuleKind::Running | RuleKind::Heated | RuleKind::Full => {}
        }
    }
    out.facts = facts.into_iter().collect();
    out.unknown = unknown.into_iter().collect();
    out
}
