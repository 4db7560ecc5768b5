//! The pixel reader: labelled pixels → points in table coordinates → platforms, cubes, the
//! side facing up, black dots → atoms.
//!
//! - A platform is the set of its colour's points; its top is the upper band of their heights,
//!   its extent the 1st-99th percentile of that band in x and y.
//! - A cube is its body colour's points plus the side-colour and dot points nearest to them;
//!   its top face is the band within [`BAND`] of the highest of those points; the centre is the
//!   band's mean; the side up is the side colour that dominates the band.
//! - A dot belongs to the cube nearest to it; its face is the plane through the dot facing
//!   away from the cube's centre, and its side is the side colour dominating that face.
//! - `(on-platform c p)`: the cube's centre lies over `p`'s measured extent (within the
//!   position tolerance) and its bottom (top − edge) on `p`'s top (within the height
//!   tolerance); `(holding c)`: the cube's bottom is above every surface by more than
//!   [`LIFTED`]; `(cube-side-up c s)`; `(dot-on c s)` when the mapping names `dot_on`.

use super::model::SceneModel;
use super::segment::{Palette, Role};
use super::VisionError;
use crate::sim::camera::{CameraView, RgbdFrame};
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// Half-height of the band that counts as a top surface (m).
const BAND: f64 = 0.006;
/// Height above every surface at which a cube counts as lifted (m).
const LIFTED: f64 = 0.015;
/// Fewest points that make a platform, a cube, a dot.
const MIN_PLATFORM_POINTS: usize = 150;
const MIN_CUBE_POINTS: usize = 40;
const MIN_DOT_POINTS: usize = 6;
/// Share of a cube's top band a side colour needs to count as the side up.
const MIN_SIDE_SHARE: f64 = 0.08;

/// A platform as measured.
#[derive(Clone, Debug, Serialize)]
pub struct PlatformSeen {
    pub name: String,
    pub top: f64,
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub points: usize,
}

/// A cube as measured.
#[derive(Clone, Debug, Serialize)]
pub struct CubeSeen {
    pub name: String,
    pub centre: [f64; 3],
    pub side_up: Option<String>,
    /// Sides on which a black dot was seen.
    pub dots: Vec<String>,
    pub points: usize,
}

/// Everything read off one frame.
#[derive(Clone, Debug, Serialize)]
pub struct Perceived {
    pub camera: String,
    /// Sorted atoms.
    pub facts: Vec<String>,
    pub platforms: Vec<PlatformSeen>,
    pub cubes: Vec<CubeSeen>,
    /// Height of the table top, if seen.
    pub table_top: Option<f64>,
    /// A kitchen's fixtures, items and what the image cannot tell.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kitchen: Option<super::kitchen::KitchenSeen>,
}

impl Perceived {
    /// Whether the image can tell `atom` true or false (a kitchen's unknowns cannot).
    pub fn knows(&self, atom: &str) -> bool {
        self.kitchen.as_ref().map(|k| !k.unknown.iter().any(|u| u.covers(atom))).unwrap_or(true)
    }
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i.min(v.len() - 1)]
}

/// Upper band of a point set: the points within `BAND` of the robust top, and that top.
fn top_band(points: &[Point3<f64>]) -> (f64, Vec<Point3<f64>>) {
    let mut z: Vec<f64> = points.iter().map(|p| p.z).collect();
    let high = percentile(&mut z, 0.97);
    let near: Vec<f64> = z.iter().copied().filter(|&h| (h - high).abs() <= 2.0 * BAND).collect();
    let mut near = near;
    let top = percentile(&mut near, 0.5);
    let band = points.iter().copied().filter(|p| (p.z - top).abs() <= BAND).collect();
    (top, band)
}

/// A pixel without a label.
const NO_LABEL: u8 = u8::MAX;
/// Of a kitchen item pixel's 8 neighbours, how many must carry its label.
const MIN_AGREEING: usize = 5;

fn neighbours_agreeing(labels: &[u8], w: usize, h: usize, u: usize, v: usize) -> usize {
    let l = labels[v * w + u];
    let mut n = 0;
    for dv in [-1i64, 0, 1] {
        for du in [-1i64, 0, 1] {
            let (x, y) = (u as i64 + du, v as i64 + dv);
            if (du, dv) != (0, 0)
                && x >= 0
                && y >= 0
                && (x as usize) < w
                && (y as usize) < h
                && labels[y as usize * w + x as usize] == l
            {
                n += 1;
            }
        }
    }
    n
}

/// Reads atoms off one RGB-D frame.
pub fn perceive(
    frame: &RgbdFrame,
    camera: &CameraView,
    model: &SceneModel,
) -> Result<Perceived, VisionError> {
    perceive_with_odometry(frame, camera, model, None)
}

/// Reads atoms off one RGB-D frame; a kitchen's base station comes from `odometry` (the
/// base's `(x, y, yaw)` as its drive reports it), unknown without.
pub fn perceive_with_odometry(
    frame: &RgbdFrame,
    camera: &CameraView,
    model: &SceneModel,
    odometry: Option<[f64; 3]>,
) -> Result<Perceived, VisionError> {
    let intr = &camera.intrinsics;
    if frame.width() != intr.width || frame.height() != intr.height {
        return Err(VisionError::SizeMismatch {
            image_w: frame.width(),
            image_h: frame.height(),
            cam_w: intr.width,
            cam_h: intr.height,
        });
    }
    let expected = (intr.width * intr.height) as usize;
    if frame.depth.len() != expected {
        return Err(VisionError::DepthSize { got: frame.depth.len(), expected });
    }
    let palette = Palette::new(model);
    // Points by role.
    let mut table = Vec::new();
    let mut platforms: Vec<Vec<Point3<f64>>> = vec![Vec::new(); model.platforms.len()];
    let mut bodies: Vec<Vec<Point3<f64>>> = vec![Vec::new(); model.cubes.len()];
    let mut loose: Vec<(Point3<f64>, Option<String>)> = Vec::new();
    let (nf, ni) =
        model.kitchen.as_ref().map(|k| (k.fixtures.len(), k.items.len())).unwrap_or((0, 0));
    let mut fixtures: Vec<Vec<Point3<f64>>> = vec![Vec::new(); nf];
    let mut items: Vec<Vec<Point3<f64>>> = vec![Vec::new(); ni];
    let mut caps: Vec<Vec<Point3<f64>>> = vec![Vec::new(); ni];
    let (mut raw_fixtures, mut raw_items) = (vec![0usize; nf], vec![0usize; ni]);
    let (w, h) = (intr.width as usize, intr.height as usize);
    let labels: Vec<u8> = frame
        .rgb
        .pixels()
        .zip(&frame.depth)
        .map(|(px, &d)| {
            if d > 0.0 && d.is_finite() {
                palette.classify(px.0).unwrap_or(NO_LABEL)
            } else {
                NO_LABEL
            }
        })
        .collect();
    for v in 0..h {
        for u in 0..w {
            let label = labels[v * w + u];
            if label == NO_LABEL {
                continue;
            }
            // A kitchen part's pixel needs most of its neighbours to agree: a blur mixes the
            // colours along every edge (a blue door beside grey furniture blends into the
            // glass's light blue), in lines one or two pixels wide.
            match palette.role(label) {
                Some(Role::Item(i)) => raw_items[*i] += 1,
                Some(Role::Fixture(i)) => raw_fixtures[*i] += 1,
                _ => {}
            }
            if matches!(palette.role(label), Some(Role::Item(_) | Role::Fixture(_)))
                && neighbours_agreeing(&labels, w, h, u, v) < MIN_AGREEING
            {
                continue;
            }
            let d = frame.depth[v * w + u];
            let p = camera.pose * intr.back_project(u as f64, v as f64, d as f64);
            match palette.role(label) {
                Some(Role::Table) => table.push(p),
                Some(Role::Platform(i)) => platforms[*i].push(p),
                Some(Role::Cube(i)) => bodies[*i].push(p),
                Some(Role::Side(s)) => loose.push((p, Some(s.clone()))),
                Some(Role::Dot) => loose.push((p, None)),
                Some(Role::Fixture(i)) => fixtures[*i].push(p),
                Some(Role::Item(i)) => items[*i].push(p),
                Some(Role::Cap(i)) => caps[*i].push(p),
                Some(Role::Robot) | None => {}
            }
        }
    }
    if let Some(k) = &model.kitchen {
        let eye = camera.pose.translation.vector;
        let seen = super::kitchen::read(
            k,
            &super::kitchen::Labelled { fixtures, items, caps, raw_fixtures, raw_items },
            &eye,
            odometry,
        );
        return Ok(Perceived {
            camera: camera.name.clone(),
            facts: seen.facts.clone(),
            platforms: Vec::new(),
            cubes: Vec::new(),
            table_top: None,
            kitchen: Some(seen),
        });
    }

    let table_top = (table.len() >= MIN_PLATFORM_POINTS).then(|| top_band(&table).0);
    let mut seen_platforms = Vec::new();
    for ((name, _), pts) in model.platforms.iter().zip(&platforms) {
        if pts.len() < MIN_PLATFORM_POINTS {
            continue;
        }
        let (top, band) = top_band(pts);
        let mut xs: Vec<f64> = band.iter().map(|p| p.x).collect();
        let mut ys: Vec<f64> = band.iter().map(|p| p.y).collect();
        let min = [percentile(&mut xs, 0.01), percentile(&mut ys, 0.01)];
        let max = [percentile(&mut xs, 0.99), percentile(&mut ys, 0.99)];
        seen_platforms.push(PlatformSeen { name: name.clone(), top, min, max, points: pts.len() });
    }

    // Rough centres of the cubes from their body colour, then side and dot points to the
    // nearest cube within reach.
    let rough: Vec<Option<Point3<f64>>> = bodies
        .iter()
        .map(|b| {
            (b.len() >= MIN_CUBE_POINTS).then(|| {
                let mut xs: Vec<f64> = b.iter().map(|p| p.x).collect();
                let mut ys: Vec<f64> = b.iter().map(|p| p.y).collect();
                let mut zs: Vec<f64> = b.iter().map(|p| p.z).collect();
                Point3::new(
                    percentile(&mut xs, 0.5),
                    percentile(&mut ys, 0.5),
                    percentile(&mut zs, 0.5),
                )
            })
        })
        .collect();
    let mut extra: Vec<Vec<(Point3<f64>, Option<String>)>> = vec![Vec::new(); model.cubes.len()];
    for (p, label) in loose {
        let mut best: Option<(f64, usize)> = None;
        for (i, c) in rough.iter().enumerate() {
            let Some(c) = c else { continue };
            let d = (p - c).norm();
            if d < 1.2 * model.cubes[i].size && best.map(|b| d < b.0).unwrap_or(true) {
                best = Some((d, i));
            }
        }
        if let Some((_, i)) = best {
            extra[i].push((p, label));
        }
    }

    let spec = &model.perception;
    let mut facts = BTreeSet::new();
    let mut seen_cubes = Vec::new();
    for (i, cube) in model.cubes.iter().enumerate() {
        if rough[i].is_none() {
            continue;
        }
        let mut all: Vec<(Point3<f64>, Option<&str>)> =
            bodies[i].iter().map(|p| (*p, None)).collect();
        all.extend(extra[i].iter().filter(|(_, l)| l.is_some()).map(|(p, l)| (*p, l.as_deref())));
        let pts: Vec<Point3<f64>> = all.iter().map(|(p, _)| *p).collect();
        let (top, _) = top_band(&pts);
        let band: Vec<&(Point3<f64>, Option<&str>)> =
            all.iter().filter(|(p, _)| (p.z - top).abs() <= BAND).collect();
        if band.is_empty() {
            continue;
        }
        let n = band.len() as f64;
        let cx = band.iter().map(|(p, _)| p.x).sum::<f64>() / n;
        let cy = band.iter().map(|(p, _)| p.y).sum::<f64>() / n;
        let half = cube.size / 2.0;
        let centre = Point3::new(cx, cy, top - half);
        let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
        for (_, l) in &band {
            if let Some(s) = l {
                *counts.entry(s).or_default() += 1;
            }
        }
        let side_up = counts
            .iter()
            .max_by_key(|(_, c)| **c)
            .filter(|(s, c)| **c as f64 >= MIN_SIDE_SHARE * n && cube.sides.contains_key(**s))
            .map(|(s, _)| s.to_string());

        // Dots: the dot points of this cube, grouped by the face they lie on.
        let dot_pts: Vec<Point3<f64>> =
            extra[i].iter().filter(|(_, l)| l.is_none()).map(|(p, _)| *p).collect();
        let mut dots = Vec::new();
        if dot_pts.len() >= MIN_DOT_POINTS {
            let m =
                dot_pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / dot_pts.len() as f64;
            let off = m - centre.coords;
            if off.norm() > 0.3 * half {
                let normal = off.normalize();
                let mut face: BTreeMap<&str, usize> = BTreeMap::new();
                for (p, l) in &all {
                    let Some(s) = l else { continue };
                    let r = p.coords - m;
                    if r.dot(&normal).abs() < 0.3 * half && r.norm() < 0.9 * half {
                        *face.entry(s).or_default() += 1;
                    }
                }
                if let Some((s, _)) =
                    face.iter().max_by_key(|(_, c)| **c).filter(|(_, c)| **c >= MIN_DOT_POINTS)
                {
                    dots.push(s.to_string());
                }
            }
        }

        let bottom = top - cube.size;
        let mut on_any = false;
        for p in &seen_platforms {
            let tol = spec.position_tolerance;
            if cx >= p.min[0] - tol
                && cx <= p.max[0] + tol
                && cy >= p.min[1] - tol
                && cy <= p.max[1] + tol
                && (bottom - p.top).abs() <= spec.height_tolerance
            {
                on_any = true;
                if !spec.on_platform.is_empty() {
                    facts.insert(format!("({} {} {})", spec.on_platform, cube.name, p.name));
                }
            }
        }
        let highest_surface =
            seen_platforms.iter().map(|p| p.top).chain(table_top).fold(f64::NEG_INFINITY, f64::max);
        let lifted = !on_any && highest_surface.is_finite() && bottom > highest_surface + LIFTED;
        if lifted && !spec.holding.is_empty() {
            facts.insert(format!("({} {})", spec.holding, cube.name));
        }
        if let (Some(s), false) = (&side_up, spec.side_up.is_empty()) {
            facts.insert(format!("({} {} {})", spec.side_up, cube.name, s));
        }
        if !spec.dot_on.is_empty() {
            for s in &dots {
                facts.insert(format!("({} {} {})", spec.dot_on, cube.name, s));
            }
        }
        seen_cubes.push(CubeSeen {
            name: cube.name.clone(),
            centre: [centre.x, centre.y, centre.z],
            side_up,
            dots,
            points: pts.len(),
        });
    }
    if !spec.hand_empty.is_empty()
        && !facts.iter().any(|f| f.starts_with(&format!("({} ", spec.holding)))
    {
        facts.insert(format!("({})", spec.hand_empty));
    }
    Ok(Perceived {
        camera: camera.name.clone(),
        facts: facts.into_iter().collect(),
        platforms: seen_platforms,
        cubes: seen_cubes,
        table_top,
        kitchen: None,
    })
}

/// Reads a frame after adding camera noise if asked; returns what was seen and the time the
/// reading took (ms, noise excluded).
pub fn read_frame(
    frame: &RgbdFrame,
    camera: &CameraView,
    model: &SceneModel,
    noise: Option<(super::CameraNoise, u64)>,
) -> Result<(Perceived, f64), VisionError> {
    read_frame_with_odometry(frame, camera, model, noise, None)
}

/// [`read_frame`] with the base's odometry (kitchens).
pub fn read_frame_with_odometry(
    frame: &RgbdFrame,
    camera: &CameraView,
    model: &SceneModel,
    noise: Option<(super::CameraNoise, u64)>,
    odometry: Option<[f64; 3]>,
) -> Result<(Perceived, f64), VisionError> {
    let noisy;
    let frame = match noise {
        Some((n, seed)) => {
            noisy = super::add_noise(frame, &n, seed);
            &noisy
        }
        None => frame,
    };
    let t0 = std::time::Instant::now();
    let p = perceive_with_odometry(frame, camera, model, odometry)?;
    Ok((p, t0.elapsed().as_secs_f64() * 1e3))
}
