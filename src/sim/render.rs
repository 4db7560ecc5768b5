//! A software rasteriser: RGB and depth images of the rapier world as a pinhole camera sees it.
//!
//! Every collider becomes triangles in the camera frame (cuboids exactly; cylinders, capsules
//! and balls as 24-sided approximations; compounds by their parts), clipped at the near plane,
//! and filled with a z-buffer with perspective-correct interpolation. Colours come from the
//! scene's [`Appearance`]: a cube's faces show their side colour inside a border of the cube's
//! colour and the black dot as a disc; the robot, the table and named objects have flat
//! colours; a collider can carry its own colour in `user_data` ([`colour_tag`]). Flat faces
//! are lit by one fixed light (shade 0.78-1.0), so colour segmentation stays easy while edges
//! stay visible. No object ids leave this module: the output is what a camera would give.

use super::appearance::{tagged_colour, Appearance, Rgb, DOT_RADIUS, SIDE_SQUARE};
use super::camera::{CameraSpec, CameraView, Mount, RgbdFrame};
use super::world::{to_iso, SimWorld};
use super::SimError;
use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::{Collider, RigidBodyHandle, Shape};
use std::collections::BTreeMap;

/// Segments of round shapes.
const ROUND_SEGMENTS: usize = 24;
/// Latitude bands of spheres.
const SPHERE_BANDS: usize = 8;
/// The fixed light direction (world frame, towards the light).
const LIGHT: [f32; 3] = [0.35, -0.25, 1.0];
const AMBIENT: f32 = 0.78;

#[derive(Clone, Copy, Debug)]
enum Material {
    Flat([f32; 3]),
    /// A cube face: `uv` in [-1, 1]² over the face.
    Face {
        body: [f32; 3],
        side: Option<[f32; 3]>,
        dot: Option<[f32; 3]>,
    },
}

#[derive(Clone, Copy, Debug)]
struct Vertex {
    p: [f32; 3],
    uv: [f32; 2],
}

fn rgbf(c: Rgb) -> [f32; 3] {
    [c[0] as f32, c[1] as f32, c[2] as f32]
}

/// Renders one camera of `world`. The hand camera follows the simulated hand.
pub fn render(world: &SimWorld, spec: &CameraSpec) -> Result<(RgbdFrame, CameraView), SimError> {
    let (frame, view, _) = render_counted(world, spec)?;
    Ok((frame, view))
}

/// Renders one camera and counts, per named kitchen part (item, cap `ITEM-cap`, fixture),
/// the pixels where it is the nearest surface: the truth of what the camera can see
/// (`seen_truth`), never handed to the pixel reader.
pub fn render_counted(
    world: &SimWorld,
    spec: &CameraSpec,
) -> Result<(RgbdFrame, CameraView, BTreeMap<String, usize>), SimError> {
    super::state_guard::check("render");
    let mount = match spec.mount {
        Mount::World => Isometry3::identity(),
        Mount::Hand => to_iso(&world.robot.hand_pose(&world.physics)),
    };
    let pose = mount * spec.pose_in_mount()?;
    let view = CameraView { name: spec.name.clone(), intrinsics: spec.intrinsics(), pose };
    let mut r = Raster::new(spec, &world.scene.appearance);
    let to_cam = pose.inverse();
    let light = Vector3::new(LIGHT[0], LIGHT[1], LIGHT[2]).normalize();
    let painter = Painter::new(world);
    let floor = world.kitchen.as_ref().and_then(|k| k.floor);
    for (handle, collider) in world.physics.colliders.iter() {
        if Some(handle) == floor {
            continue;
        }
        r.current = painter.part(collider);
        // A collider's own pose is synced from its body only at the next step; compose it
        // from the body so a just-moved body renders where it is.
        let iso = match (collider.parent(), collider.position_wrt_parent()) {
            (Some(h), Some(rel)) => match world.physics.bodies.get(h) {
                Some(b) => to_iso(b.position()) * to_iso(rel),
                None => to_iso(collider.position()),
            },
            _ => to_iso(collider.position()),
        };
        let mat = painter.material(collider);
        r.shape(collider.shape(), &iso, &to_cam, mat, &light);
    }
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for id in r.ids.iter().filter(|&&i| i > 0) {
        if let Some(name) = painter.parts.get(*id as usize - 1) {
            *counts.entry(name.clone()).or_default() += 1;
        }
    }
    Ok((r.finish(), view, counts))
}

/// Decides each collider's colours from the scene.
struct Painter<'a> {
    app: &'a Appearance,
    cubes: Vec<(RigidBodyHandle, CubeLook)>,
    robot: Vec<RigidBodyHandle>,
    fixed: Vec<([f64; 3], Rgb)>,
    /// Kitchen bodies (items, caps, fixtures) → index into `parts` and colour.
    named: std::collections::HashMap<RigidBodyHandle, (usize, Rgb)>,
    parts: Vec<String>,
}

#[derive(Clone)]
struct CubeLook {
    body: [f32; 3],
    dot: [f32; 3],
    /// Face key (`+x`, ...) → side colour, and whether the dot is on it.
    faces: BTreeMap<String, ([f32; 3], bool)>,
}

impl<'a> Painter<'a> {
    fn new(world: &'a SimWorld) -> Painter<'a> {
        let app = &world.scene.appearance;
        let mut cubes = Vec::new();
        for spec in &world.scene.cubes {
            let Some(body) = world.cubes.get(&spec.name) else { continue };
            let faces = spec
                .sides
                .iter()
                .filter_map(|(key, side)| {
                    let colour = app.sides.get(side)?;
                    Some((key.clone(), (rgbf(*colour), spec.black_dot.as_deref() == Some(side))))
                })
                .collect();
            cubes.push((
                body.body,
                CubeLook { body: rgbf(app.object(&spec.name)), dot: rgbf(app.dot), faces },
            ));
        }
        let robot = world.robot.links.iter().map(|l| l.body).collect();
        let mut fixed = vec![(world.scene.table.center, app.table)];
        for p in &world.scene.platforms {
            fixed.push((p.center, app.object(&p.name)));
        }
        for f in world.scene.kitchen.iter().flat_map(|k| &k.furniture) {
            fixed.push((f.center, app.object(&f.name)));
        }
        let mut named = std::collections::HashMap::new();
        let mut parts = Vec::new();
        let mut name = |body: RigidBodyHandle, n: String| {
            named.insert(body, (parts.len(), app.object(&n)));
            parts.push(n);
        };
        if let Some(k) = &world.kitchen {
            for (n, f) in &k.fixtures {
                name(f.body, n.clone());
            }
            for (n, (cap, _)) in &k.caps {
                name(*cap, format!("{n}-cap"));
            }
            for (n, cap) in &k.loose_caps {
                name(*cap, format!("{n}-cap"));
            }
            for it in world.scene.kitchen.iter().flat_map(|k| &k.items) {
                if let Some(c) = world.cubes.get(&it.name) {
                    name(c.body, it.name.clone());
                }
            }
        }
        Painter { app, cubes, robot, fixed, named, parts }
    }

    /// 1 + the index of the named part a collider belongs to, 0 for none.
    fn part(&self, c: &Collider) -> u32 {
        c.parent().and_then(|p| self.named.get(&p)).map(|(i, _)| *i as u32 + 1).unwrap_or(0)
    }

    fn material(&self, c: &Collider) -> Look {
        if let Some(rgb) = tagged_colour(c.user_data) {
            return Look::Flat(rgbf(rgb));
        }
        if let Some(parent) = c.parent() {
            if let Some((_, cube)) = self.cubes.iter().find(|(b, _)| *b == parent) {
                return Look::Cube(cube.clone());
            }
            if self.robot.contains(&parent) {
                return Look::Flat(rgbf(self.app.robot));
            }
            if let Some((_, rgb)) = self.named.get(&parent) {
                return Look::Flat(rgbf(*rgb));
            }
            return Look::Flat(rgbf(self.app.other));
        }
        let t = c.position().translation;
        for (centre, rgb) in &self.fixed {
            let d = (t.x as f64 - centre[0]).abs()
                + (t.y as f64 - centre[1]).abs()
                + (t.z as f64 - centre[2]).abs();
            if d < 1e-3 {
                return Look::Flat(rgbf(*rgb));
            }
        }
        Look::Flat(rgbf(self.app.other))
    }
}

enum Look {
    Flat([f32; 3]),
    Cube(CubeLook),
}

struct Raster {
    w: usize,
    h: usize,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    near: f32,
    far: f32,
    colour: Vec<[f32; 3]>,
    depth: Vec<f32>,
    /// Per pixel: the `Painter::part` of the nearest surface.
    ids: Vec<u32>,
    current: u32,
}

impl Raster {
    fn new(spec: &CameraSpec, app: &Appearance) -> Raster {
        let (w, h) = (spec.width as usize, spec.height as usize);
        Raster {
            w,
            h,
            fx: spec.fx as f32,
            fy: spec.fy as f32,
            cx: spec.cx as f32,
            cy: spec.cy as f32,
            near: spec.near as f32,
            far: spec.far as f32,
            colour: vec![rgbf(app.background); w * h],
            depth: vec![f32::INFINITY; w * h],
            ids: vec![0; w * h],
            current: 0,
        }
    }

    fn finish(self) -> RgbdFrame {
        let mut rgb = image::RgbImage::new(self.w as u32, self.h as u32);
        for (px, c) in rgb.pixels_mut().zip(&self.colour) {
            *px = image::Rgb([
                c[0].round().clamp(0.0, 255.0) as u8,
                c[1].round().clamp(0.0, 255.0) as u8,
                c[2].round().clamp(0.0, 255.0) as u8,
            ]);
        }
        let depth = self.depth.iter().map(|&d| if d.is_finite() { d } else { 0.0 }).collect();
        RgbdFrame { rgb, depth }
    }

    /// Draws a shape posed at `iso` (world).
    fn shape(
        &mut self,
        shape: &dyn Shape,
        iso: &Isometry3<f64>,
        to_cam: &Isometry3<f64>,
        look: Look,
        light: &Vector3<f32>,
    ) {
        if let Some(c) = shape.as_cuboid() {
            let h = [c.half_extents.x as f64, c.half_extents.y as f64, c.half_extents.z as f64];
            self.cuboid(h, iso, to_cam, &look, light);
        } else if let Some(c) = shape.as_cylinder() {
            let (r, hh) = (c.radius as f64, c.half_height as f64);
            let mesh = cylinder_mesh(r, Point3::new(0.0, -hh, 0.0), Point3::new(0.0, hh, 0.0));
            self.mesh(&mesh, iso, to_cam, &look, light);
        } else if let Some(c) = shape.as_capsule() {
            let a = Point3::new(c.segment.a.x as f64, c.segment.a.y as f64, c.segment.a.z as f64);
            let b = Point3::new(c.segment.b.x as f64, c.segment.b.y as f64, c.segment.b.z as f64);
            let r = c.radius as f64;
            let mut mesh = cylinder_mesh(r, a, b);
            mesh.extend(sphere_mesh(r, a));
            mesh.extend(sphere_mesh(r, b));
            self.mesh(&mesh, iso, to_cam, &look, light);
        } else if let Some(b) = shape.as_ball() {
            let mesh = sphere_mesh(b.radius as f64, Point3::origin());
            self.mesh(&mesh, iso, to_cam, &look, light);
        } else if let Some(c) = shape.as_compound() {
            for (pose, part) in c.shapes() {
                let sub = *iso * to_iso(pose);
                let part_look = match &look {
                    Look::Flat(c) => Look::Flat(*c),
                    Look::Cube(c) => Look::Cube(c.clone()),
                };
                self.shape(part.as_ref(), &sub, to_cam, part_look, light);
            }
        }
    }

    fn cuboid(
        &mut self,
        h: [f64; 3],
        iso: &Isometry3<f64>,
        to_cam: &Isometry3<f64>,
        look: &Look,
        light: &Vector3<f32>,
    ) {
        let cam = to_cam * iso;
        // The camera's optical centre in the box's frame: outside, back faces can be culled.
        let eye = cam.inverse_transform_point(&Point3::origin());
        let outside = (0..3).any(|i| eye[i].abs() > h[i]);
        for axis in 0..3 {
            for sign in [1.0f64, -1.0] {
                let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
                let mut n = Vector3::zeros();
                n[axis] = sign;
                let key =
                    format!("{}{}", if sign > 0.0 { '+' } else { '-' }, ['x', 'y', 'z'][axis]);
                let mat = match look {
                    Look::Flat(c) => Material::Flat(*c),
                    Look::Cube(cube) => {
                        let (side, dot) = match cube.faces.get(&key) {
                            Some((colour, dot)) => (Some(*colour), *dot),
                            None => (None, false),
                        };
                        Material::Face { body: cube.body, side, dot: dot.then_some(cube.dot) }
                    }
                };
                let corner = |su: f64, sv: f64| {
                    let mut p = Vector3::zeros();
                    p[axis] = sign * h[axis];
                    p[b] = su * h[b];
                    p[c] = sv * h[c];
                    let q = cam * Point3::from(p);
                    Vertex { p: [q.x as f32, q.y as f32, q.z as f32], uv: [su as f32, sv as f32] }
                };
                let quad =
                    [corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)];
                // A face turned away from a camera outside the box is hidden by the box's
                // front faces: skip it (the same image but for a few silhouette pixels, about half the filling).
                let cn = cam.rotation * n;
                let centre = cam * Point3::from(n.component_mul(&Vector3::from(h)));
                if outside && centre.coords.dot(&cn) >= 0.0 {
                    continue;
                }
                let wn = iso.rotation * n;
                let shade = shade_of(&Vector3::new(wn.x as f32, wn.y as f32, wn.z as f32), light);
                self.triangle([quad[0], quad[1], quad[2]], mat, shade);
                self.triangle([quad[0], quad[2], quad[3]], mat, shade);
            }
        }
    }

    fn mesh(
        &mut self,
        tris: &[[Point3<f64>; 3]],
        iso: &Isometry3<f64>,
        to_cam: &Isometry3<f64>,
        look: &Look,
        light: &Vector3<f32>,
    ) {
        let colour = match look {
            Look::Flat(c) => *c,
            Look::Cube(c) => c.body,
        };
        let cam = to_cam * iso;
        for t in tris {
            let w: Vec<Point3<f64>> = t.iter().map(|p| iso * p).collect();
            let n = (w[1] - w[0]).cross(&(w[2] - w[0]));
            let shade = if n.norm() > 1e-12 {
                let n = n.normalize();
                shade_of(&Vector3::new(n.x as f32, n.y as f32, n.z as f32), light)
            } else {
                AMBIENT
            };
            let v = |p: &Point3<f64>| {
                let q = cam * p;
                Vertex { p: [q.x as f32, q.y as f32, q.z as f32], uv: [0.0, 0.0] }
            };
            self.triangle([v(&t[0]), v(&t[1]), v(&t[2])], Material::Flat(colour), shade);
        }
    }

    /// Clips a camera-frame triangle at the near plane and fills it.
    fn triangle(&mut self, t: [Vertex; 3], mat: Material, shade: f32) {
        let near = self.near;
        if t.iter().all(|v| v.p[2] >= near) {
            self.fill(&t, mat, shade);
            return;
        }
        if t.iter().all(|v| v.p[2] < near) {
            return;
        }
        let mut poly: Vec<Vertex> = Vec::with_capacity(4);
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let (ina, inb) = (a.p[2] >= near, b.p[2] >= near);
            if ina {
                poly.push(a);
            }
            if ina != inb {
                let s = (near - a.p[2]) / (b.p[2] - a.p[2]);
                let lerp = |x: f32, y: f32| x + (y - x) * s;
                poly.push(Vertex {
                    p: [lerp(a.p[0], b.p[0]), lerp(a.p[1], b.p[1]), near],
                    uv: [lerp(a.uv[0], b.uv[0]), lerp(a.uv[1], b.uv[1])],
                });
            }
        }
        for i in 1..poly.len().saturating_sub(1) {
            self.fill(&[poly[0], poly[i], poly[i + 1]], mat, shade);
        }
    }

    fn fill(&mut self, t: &[Vertex; 3], mat: Material, shade: f32) {
        let s: Vec<[f32; 3]> = t
            .iter()
            .map(|v| {
                let iz = 1.0 / v.p[2];
                [self.fx * v.p[0] * iz + self.cx, self.fy * v.p[1] * iz + self.cy, iz]
            })
            .collect();
        let area =
            (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[2][0] - s[0][0]) * (s[1][1] - s[0][1]);
        if area.abs() < 1e-9 {
            return;
        }
        let min_x = s.iter().map(|p| p[0]).fold(f32::INFINITY, f32::min).ceil().max(0.0);
        let max_x = s
            .iter()
            .map(|p| p[0])
            .fold(f32::NEG_INFINITY, f32::max)
            .floor()
            .min(self.w as f32 - 1.0);
        let min_y = s.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min).ceil().max(0.0);
        let max_y = s
            .iter()
            .map(|p| p[1])
            .fold(f32::NEG_INFINITY, f32::max)
            .floor()
            .min(self.h as f32 - 1.0);
        if min_x > max_x || min_y > max_y {
            return;
        }
        let inv_area = 1.0 / area;
        let uvz: Vec<[f32; 2]> =
            t.iter().zip(&s).map(|(v, p)| [v.uv[0] * p[2], v.uv[1] * p[2]]).collect();
        let flat = match mat {
            Material::Flat(c) => Some([c[0] * shade, c[1] * shade, c[2] * shade]),
            Material::Face { .. } => None,
        };
        // Edge functions, stepped incrementally along a row.
        let e = |a: &[f32; 3], b: &[f32; 3], x: f32, y: f32| {
            (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
        };
        for y in (min_y as usize)..=(max_y as usize) {
            let yf = y as f32;
            let x0 = min_x;
            let mut w0 = e(&s[1], &s[2], x0, yf) * inv_area;
            let mut w1 = e(&s[2], &s[0], x0, yf) * inv_area;
            let mut w2 = e(&s[0], &s[1], x0, yf) * inv_area;
            let d0 = -(s[2][1] - s[1][1]) * inv_area;
            let d1 = -(s[0][1] - s[2][1]) * inv_area;
            let d2 = -(s[1][1] - s[0][1]) * inv_area;
            let row = y * self.w;
            for x in (min_x as usize)..=(max_x as usize) {
                if w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 {
                    let iz = w0 * s[0][2] + w1 * s[1][2] + w2 * s[2][2];
                    let z = 1.0 / iz;
                    let idx = row + x;
                    if z < self.depth[idx] && z <= self.far {
                        self.depth[idx] = z;
                        self.ids[idx] = self.current;
                        self.colour[idx] = match (flat, mat) {
                            (Some(c), _) => c,
                            (None, Material::Face { body, side, dot }) => {
                                let u = (w0 * uvz[0][0] + w1 * uvz[1][0] + w2 * uvz[2][0]) * z;
                                let v = (w0 * uvz[0][1] + w1 * uvz[1][1] + w2 * uvz[2][1]) * z;
                                let sq = SIDE_SQUARE as f32;
                                let r = DOT_RADIUS as f32;
                                let c = match (side, dot) {
                                    (_, Some(d)) if u * u + v * v < r * r => d,
                                    (Some(sc), _) if u.abs() < sq && v.abs() < sq => sc,
                                    _ => body,
                                };
                                [c[0] * shade, c[1] * shade, c[2] * shade]
                            }
                            (None, Material::Flat(c)) => c,
                        };
                    }
                }
                w0 += d0;
                w1 += d1;
                w2 += d2;
            }
        }
    }
}

fn shade_of(n: &Vector3<f32>, light: &Vector3<f32>) -> f32 {
    AMBIENT + (1.0 - AMBIENT) * n.dot(light).max(0.0)
}

/// Side triangles of a cylinder of radius `r` from `a` to `b`, with caps.
fn cylinder_mesh(r: f64, a: Point3<f64>, b: Point3<f64>) -> Vec<[Point3<f64>; 3]> {
    let axis = b - a;
    let len = axis.norm();
    let dir = if len > 1e-12 { axis / len } else { Vector3::y() };
    let helper = if dir.x.abs() < 0.9 { Vector3::x() } else { Vector3::z() };
    let u = dir.cross(&helper).normalize();
    let v = dir.cross(&u);
    let ring = |i: usize| {
        let t = i as f64 / ROUND_SEGMENTS as f64 * std::f64::consts::TAU;
        (u * t.cos() + v * t.sin()) * r
    };
    let mut out = Vec::with_capacity(ROUND_SEGMENTS * 4);
    for i in 0..ROUND_SEGMENTS {
        let (p, q) = (ring(i), ring(i + 1));
        out.push([a + p, a + q, b + q]);
        out.push([a + p, b + q, b + p]);
        out.push([a, a + q, a + p]);
        out.push([b, b + p, b + q]);
    }
    out
}

/// Triangles of a sphere of radius `r` at `c`.
fn sphere_mesh(r: f64, c: Point3<f64>) -> Vec<[Point3<f64>; 3]> {
    let point = |lat: usize, lon: usize| {
        let th = lat as f64 / SPHERE_BANDS as f64 * std::f64::consts::PI;
        let ph = lon as f64 / ROUND_SEGMENTS as f64 * std::f64::consts::TAU;
        c + Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * r
    };
    let mut out = Vec::with_capacity(SPHERE_BANDS * ROUND_SEGMENTS * 2);
    for lat in 0..SPHERE_BANDS {
        for lon in 0..ROUND_SEGMENTS {
            let (p00, p01) = (point(lat, lon), point(lat, lon + 1));
            let (p10, p11) = (point(lat + 1, lon), point(lat + 1, lon + 1));
            out.push([p00, p10, p11]);
            out.push([p00, p11, p01]);
        }
    }
    out
}
