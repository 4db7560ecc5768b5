//! Deterministic scene perturbation, one seeded generator (ChaCha8) for every scene, so the
//! same seed gives the same scene on every machine:
//! - [`perturb_scene`] (`cogent sim --randomize SEED`): small perturbations within the bounds
//!   the scene's data states (`[kitchen.randomize]`): the base start, the item positions and
//!   yaws, the closed fixtures' start values inside their detent. The task stays the same.
//! - [`randomize`] (`cogent perceive --randomize SEED`): each cube is put on a platform at a
//!   random place inside it, with a random named side up and a random yaw, at rest: a new
//!   world for perception to read.

use super::scene::{face_key_normal, Scene};
use super::world::{from_iso, SimWorld};
use super::SimError;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest yaw of a perturbed cube from the scene's axes (degrees).
pub const MAX_YAW_DEG: f64 = 40.0;
/// Smallest distance between two cube centres on one platform (m), beyond their size.
pub const MIN_GAP: f64 = 0.03;
/// Distance a cube keeps from a platform's edge (m).
pub const EDGE_MARGIN: f64 = 0.008;

/// `scene` perturbed by `seed` within the bounds its data states (`[kitchen.randomize]`): the
/// base start (±`base_xy`, ±`base_yaw`), each item's position and yaw (±`item_xy`,
/// ±`item_yaw`), each fixture's start value in `[0, fixture_closed]` (closed, inside its
/// detent). A scene without a kitchen is returned unchanged: a tabletop's cube slots are data.
pub fn perturb_scene(scene: &Scene, seed: u64) -> Scene {
    let mut s = scene.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut sym = |r: f64| if r > 0.0 { rng.gen_range(-r..=r) } else { 0.0 };
    if let Some(k) = &mut s.kitchen {
        let b = k.randomize.clone();
        k.base.start[0] += sym(b.base_xy);
        k.base.start[1] += sym(b.base_xy);
        k.base.start[2] += sym(b.base_yaw);
        for it in &mut k.items {
            it.position[0] += sym(b.item_xy);
            it.position[1] += sym(b.item_xy);
            let yaw = sym(b.item_yaw);
            s.item_yaw.insert(it.name.clone(), yaw);
        }
        for f in &k.fixtures {
            let v = (sym(1.0) * 0.5 + 0.5) * b.fixture_closed;
            // A spring-returned button rests out (started pressed, it would start its
            // appliance before the run).
            if f.spring > 0.0 {
                continue;
            }
            s.fixture_start.insert(f.name.clone(), v.clamp(0.0, f.range[1]));
        }
    }
    s
}

/// `scene` rearranged for perception from `seed` (`perceive --randomize`, `bench perception`
/// on a kitchen): [`perturb_scene`] first, then on a stream of its own the base at a random
/// station of `binding` (or where it was), each fixture closed (inside its detent, 45 %), open
/// (75-100 % of its `open_value`, 40 %) or, for revolute ones, ajar (0.15-0.35 rad, 15 %),
/// and each item either where it was or at a random slot of a random surface or volume, ±2 cm,
/// at least 10 cm from the items already placed (50 %). Buttons on a spring stay released.
/// Values sit away from the bindings' thresholds (0.05 and 0.5 rad for doors, 0.1 and 1.0 for
/// knobs), so a fact is decided by the scene, not by a hair's breadth.
pub fn perception_scene(scene: &Scene, binding: &super::Binding, seed: u64) -> Scene {
    let mut s = perturb_scene(scene, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(0x7065_7263);
    let Some(k) = &mut s.kitchen else { return s };
    let stations: Vec<[f64; 3]> = binding
        .stations
        .values()
        .flatten()
        .filter_map(|n| k.station(n).map(|st| st.pose))
        .collect();
    if !stations.is_empty() && rng.gen_bool(0.7) {
        k.base.start = stations[rng.gen_range(0..stations.len())];
    }
    for f in &k.fixtures {
        let u: f64 = rng.gen_range(0.0..1.0);
        let v = if f.spring > 0.0 || u < 0.45 {
            continue;
        } else if u < 0.85 || f.joint != super::kitchen::JointKind::Revolute {
            f.open_value * rng.gen_range(0.75..=1.0)
        } else {
            rng.gen_range(0.15..=0.35)
        };
        s.fixture_start.insert(f.name.clone(), v.clamp(0.0, f.range[1]));
    }
    let mut places: Vec<[f64; 3]> = Vec::new();
    for sv in &k.surfaces {
        places.extend(sv.slots.iter().map(|sl| [sl[0], sl[1], sv.height]));
    }
    for v in &k.volumes {
        places.extend(v.slots.iter().map(|sl| [sl[0], sl[1], v.center[2] - v.half_extents[2]]));
    }
    let mut placed: Vec<[f64; 3]> = Vec::new();
    let mut order: Vec<usize> = (0..k.items.len()).collect();
    // The items that stay go first, so a moved one keeps clear of them.
    let moves: Vec<bool> = order.iter().map(|_| rng.gen_bool(0.5)).collect();
    order.sort_by_key(|&i| moves[i]);
    for i in order {
        let it = &mut k.items[i];
        if moves[i] && !places.is_empty() {
            let p = places[rng.gen_range(0..places.len())];
            let q = [p[0] + rng.gen_range(-0.02..=0.02), p[1] + rng.gen_range(-0.02..=0.02), p[2]];
            let clear = placed
                .iter()
                .all(|o| ((o[0] - q[0]).powi(2) + (o[1] - q[1]).powi(2)).sqrt() >= 0.1);
            if clear {
                it.position = q;
            }
        }
        placed.push(it.position);
    }
    s
}

/// Largest shortfall of an open fixture's start from its `open_value`, as a fraction of it
/// ([`perturb_open`]): an open door starts between 85% and 100% of its open angle.
pub const OPEN_SPREAD: f64 = 0.15;

/// Starts `fixture` of `scene` open, at its `open_value` less up to [`OPEN_SPREAD`] of it,
/// drawn from `seed` (the same generator as [`perturb_scene`], on its own stream). A scene
/// without that fixture is left unchanged.
pub fn perturb_open(scene: &mut Scene, fixture: &str, seed: u64) {
    let Some(f) = scene.kitchen.as_ref().and_then(|k| k.fixture(fixture)) else { return };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1 + fixture.bytes().map(u64::from).sum::<u64>());
    let v = f.open_value * (1.0 - OPEN_SPREAD * rng.gen_range(0.0..=1.0));
    let v = v.clamp(0.0, f.range[1]);
    scene.fixture_start.insert(fixture.to_string(), v);
}

/// Where [`randomize`] put a cube.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Placement {
    pub cube: String,
    pub platform: String,
    pub position: [f64; 3],
    pub side_up: Option<String>,
    pub yaw_deg: f64,
}

/// Moves every cube of `world` to a random resting pose from `seed`.
pub fn randomize(world: &mut SimWorld, seed: u64) -> Result<Vec<Placement>, SimError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let bad = |message: String| SimError::Data { what: "randomize".into(), message };
    if world.scene.platforms.is_empty() {
        return Err(bad("the scene has no platform to put cubes on".into()));
    }
    if world.attached.is_some() {
        world.detach();
    }
    let mut placed: Vec<Placement> = Vec::new();
    for cube in world.scene.cubes.clone() {
        let half = cube.size / 2.0;
        let keys: Vec<&String> = cube.sides.keys().collect();
        let mut chosen = None;
        for _ in 0..200 {
            let p = &world.scene.platforms[rng.gen_range(0..world.scene.platforms.len())];
            // Half-diagonal of the cube's footprint at the worst yaw keeps it on the top.
            let reach = half * std::f64::consts::SQRT_2 + EDGE_MARGIN;
            let (rx, ry) = (p.half_extents[0] - reach, p.half_extents[1] - reach);
            if rx < 0.0 || ry < 0.0 {
                continue;
            }
            let x = p.center[0] + rng.gen_range(-rx..=rx);
            let y = p.center[1] + rng.gen_range(-ry..=ry);
            let clear = placed.iter().all(|q| {
                let other = world.scene.cube(&q.cube).map(|c| c.size).unwrap_or(cube.size);
                let d = ((q.position[0] - x).powi(2) + (q.position[1] - y).powi(2)).sqrt();
                d >= (cube.size + other) * std::f64::consts::FRAC_1_SQRT_2 + MIN_GAP
            });
            if clear {
                chosen = Some((p.name.clone(), [x, y, p.top() + half]));
                break;
            }
        }
        let Some((platform, position)) = chosen else {
            return Err(bad(format!("no free place for {} after 200 tries", cube.name)));
        };
        let key = if keys.is_empty() {
            "+z".to_string()
        } else {
            keys[rng.gen_range(0..keys.len())].clone()
        };
        let n = face_key_normal(&key).unwrap_or([0.0, 0.0, 1.0]);
        let n = Vector3::new(n[0], n[1], n[2]);
        let up = UnitQuaternion::rotation_between(&n, &Vector3::z()).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        });
        let yaw_deg = rng.gen_range(-MAX_YAW_DEG..=MAX_YAW_DEG);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()) * up;
        let pose =
            Isometry3::from_parts(Translation3::new(position[0], position[1], position[2]), rot);
        let body = world
            .cubes
            .get(&cube.name)
            .map(|c| c.body)
            .ok_or_else(|| bad(format!("no body for {}", cube.name)))?;
        let b = world
            .physics
            .bodies
            .get_mut(body)
            .ok_or_else(|| bad(format!("no body for {}", cube.name)))?;
        b.set_position(from_iso(&pose), true);
        b.set_linvel(rapier3d::prelude::Vector::ZERO, true);
        b.set_angvel(rapier3d::prelude::Vector::ZERO, true);
        placed.push(Placement {
            cube: cube.name.clone(),
            platform,
            position,
            side_up: cube.sides.get(&key).cloned(),
            yaw_deg,
        });
    }
    Ok(placed)
}
