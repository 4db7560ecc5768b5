//! The base: drives between stations with the arm's reach checked at the goal, and the
//! move onto the work pose a manipulation step needs, passing in front of open door leaves.

use super::*;

/// Drives the base to the station of the step's last location argument, the arm in its carry
/// pose, and checks the arm's reach of the station's targets before it drives.
pub(super) fn drive(cx: &Cx<'_>) -> Result<Compiled, String> {
    let Cx { step, world, p, spec, b, q0, carry, .. } = *cx;
    let mut out = Compiled::default();
    let (loc, station) = step
        .args
        .iter()
        .rev()
        .find_map(|a| b.stations.get(a).and_then(|s| s.first()).map(|s| (a.clone(), s.clone())))
        .ok_or_else(|| format!("no argument of {step} is a location with a station"))?;
    let st = spec.station(&station).ok_or("unknown station")?;
    let from = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
    let d = ((st.pose[0] - from[0]).powi(2) + (st.pose[1] - from[1]).powi(2)).sqrt();
    let yaw = crate::sim::kitchen::angle_diff(st.pose[2], from[2]).abs();
    let (held, arrive) = drive_carry(spec, carry, st.pose);
    out.segments.push(joint_move(&q0, &held, p.joint_speed_fraction, "carry pose"));
    // Along a row of stations (the same heading), back, across and in where the carried hand
    // would pass through a door (the drive from counter-front to oven-front pulled the oven's
    // closed door open by its handle).
    let back = if yaw < 0.1 { leaf_clearance(world, spec, &held, from, st.pose) } else { 0.0 };
    if back > 0.0 {
        out.segments.extend(backed_off(spec, from, st.pose, back));
        out.notes.push(format!("backed off {back:.2} m to pass a door"));
    } else {
        out.segments.push(base_move(spec, from, st.pose));
    }
    if arrive != held {
        out.segments.push(joint_move(&held, &arrive, p.joint_speed_fraction, "carry pose"));
    }
    // The arm's reach from the station, checked now (before driving).
    let at = crate::sim::kitchen::base_iso(st.pose, spec.base.mount_height);
    for r in &st.reach {
        let target = reach_target(spec, world, r, &st.pose)
            .ok_or_else(|| format!("station {station}: {r} has no position"))?;
        reach_ik(&(at.inverse() * target), &arrive, &format!("reach {r} from {loc}"))?;
    }
    out.notes.push(format!(
        "drive to {loc} ({:.2} m, {:.0}°); reach checked: {}",
        d,
        yaw.to_degrees(),
        if st.reach.is_empty() { "-".to_string() } else { st.reach.join(", ") }
    ));
    Ok(out)
}

/// The drive's reach check of a station's targets (pre-grasp-like poses): IK with restarts
/// within 2 cm and 0.2 rad, the slack the skills' own approaches take up when they run.
pub(super) fn reach_ik(
    target: &Isometry3<f64>,
    seed: &kinematics::JointVector,
    what: &str,
) -> Result<kinematics::JointVector, String> {
    let opts =
        kinematics::IkOptions { pos_tol: 2e-2, rot_tol: 2e-1, ..kinematics::IkOptions::default() };
    kinematics::solve_ik(target, seed, &opts).map(|s| s.q).map_err(|e| format!("{what}: {e}"))
}

/// The point (world) a manipulation step works at: the handle, the item, the free slot, the
/// spout. None for skills that do not reach (drive, wait, the bottle opener).
pub(super) fn work_point(
    kind: SkillKind,
    entry: Option<&ActionEntry>,
    step: &PlanStep,
    world: &SimWorld,
    spec: &KitchenSpec,
    b: &crate::sim::binding::Binding,
) -> Option<Vector3<f64>> {
    let item = || step.args.iter().find_map(|a| b.items.get(a).cloned());
    match kind {
        SkillKind::Open | SkillKind::Close | SkillKind::Press => {
            let name = fixture_of(kind, entry, step, b).ok()?;
            let f = spec.fixture(&name)?;
            let now = world.fixture_value(&name).unwrap_or(0.0);
            // A hinged door pushed shut is swept to where it closes ([`push_shut`] steps
            // aside from that station and back onto it): the fridge's handle opened wide is
            // nearer counter-front, from where no push reaches the door's far face.
            let pushed = kind == SkillKind::Close
                && now > f.detent
                && crate::sim::kitchen::leaf(f, now).is_some();
            Some(handle_grasp(f, if pushed { 0.0 } else { now }).translation.vector)
        }
        SkillKind::PickItem | SkillKind::MountTool => {
            world.cube_pose(&item()?).map(|p| p.translation.vector)
        }
        SkillKind::PlaceItem | SkillKind::PutIn => {
            let (floor, slots) = place_slots(kind, step, spec, b).ok()?;
            let slot = free_slot(world, &item()?, &slots)?;
            Some(Vector3::new(slot[0], slot[1], floor))
        }
        SkillKind::Fill => {
            let tap = step.args.iter().find_map(|a| b.part(a, "tap")).and_then(|t| spec.tap(t))?;
            Some(vec3(tap.spout))
        }
        _ => None,
    }
}

/// The base's move onto its work pose before a manipulation step, in the carry pose: the
/// location's station (a binding may list several for one location) nearest, in the plane, to
/// where the step works. The base is at a location when it is within 0.3 m and 0.3 rad of one
/// of its stations (a start off the station, `--randomize`, is corrected here). None when the
/// base already stands there (5 cm, 0.1 rad), is at no location, or the step does not reach.
pub fn work_pose(
    kind: SkillKind,
    entry: Option<&ActionEntry>,
    step: &PlanStep,
    world: &SimWorld,
    p: &SkillParams,
) -> Option<Compiled> {
    let (spec, b, state) =
        (world.scene.kitchen.as_ref()?, world.binding.as_ref()?, world.kitchen.as_ref()?);
    use crate::sim::kitchen::{AT_LOCATION, ON_STATION};
    // At the location: within 0.3 m and 0.3 rad of one of its work poses. Where a station
    // serves several locations (the bench's counter-front: `counter` and `microwave`), the
    // location the step names is the one it works at.
    let at_loc = |loc: &String, sts: &Vec<String>| {
        let sts: Vec<_> = sts.iter().filter_map(|s| spec.station(s)).collect();
        sts.iter().any(|s| AT_LOCATION.holds(&state.base, &s.pose)).then_some((loc.clone(), sts))
    };
    let (loc, stations) = step
        .args
        .iter()
        .rev()
        .find_map(|a| b.stations.get_key_value(a).and_then(|(l, s)| at_loc(l, s)))
        .or_else(|| b.stations.iter().find_map(|(l, s)| at_loc(l, s)))?;
    let here = |s: &crate::sim::kitchen::StationSpec| ON_STATION.holds(&state.base, &s.pose);
    let at = work_point(kind, entry, step, world, spec, b)?;
    let dist = |s: &&crate::sim::kitchen::StationSpec| (s.pose[0] - at.x).hypot(s.pose[1] - at.y);
    let best = stations.iter().min_by(|a, c| dist(a).total_cmp(&dist(c)))?;
    // On the station's tolerance, a base standing nearer an open door's leaf than the station
    // moves onto the station for a pick or put: 4-5 cm toward the open cupboard door, the
    // joint moves between the carry pose and the glass's pre-grasp swung the hand and the
    // glass into the door's lower corner (pushed to its stop, then swung shut).
    let fetch = matches!(kind, SkillKind::PickItem | SkillKind::PlaceItem | SkillKind::PutIn);
    let (near, there) =
        (open_leaf_clearance(world, spec, state.base), open_leaf_clearance(world, spec, best.pose));
    let crowded = fetch && near < LEAF_NEAR && there > near + 0.01;
    if here(best) && !crowded {
        return None;
    }
    let d = (best.pose[0] - state.base[0]).hypot(best.pose[1] - state.base[1]);
    let mut out = station_move(world, p, best.pose);
    out.notes.insert(0, format!("at {loc}: to the work pose {} ({d:.2} m)", best.name));
    Some(out)
}

/// The base's move from where it stands to `to` within a location, in the carry pose
/// ([`drive_carry`]): back, across and in where the carried hand and what it holds would pass
/// through an open door's leaf.
pub(super) fn station_move(world: &SimWorld, p: &SkillParams, to: [f64; 3]) -> Compiled {
    let Some(spec) = world.scene.kitchen.as_ref() else { return Compiled::default() };
    let from = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
    let q0 = world.robot.arm_target();
    let (held, arrive) = drive_carry(spec, spec.carry_at(&from), to);
    let mut segments = vec![joint_move(&q0, &held, p.joint_speed_fraction, "carry pose")];
    let mut notes = Vec::new();
    let back = leaf_clearance(world, spec, &held, from, to);
    if back > 0.0 {
        segments.extend(backed_off(spec, from, to, back));
        notes.push(format!("backed off {back:.2} m to pass a door"));
    } else {
        segments.push(base_move(spec, from, to));
    }
    if arrive != held {
        segments.push(joint_move(&held, &arrive, p.joint_speed_fraction, "carry pose"));
    }
    Compiled { segments, notes }
}

/// The stations of the location the base is at (within [`AT_LOCATION`] of one of them).
pub(super) fn location_stations(world: &SimWorld) -> Vec<&crate::sim::kitchen::StationSpec> {
    let (Some(spec), Some(b), Some(state)) =
        (world.scene.kitchen.as_ref(), world.binding.as_ref(), world.kitchen.as_ref())
    else {
        return Vec::new();
    };
    b.stations
        .values()
        .map(|sts| sts.iter().filter_map(|s| spec.station(s)).collect::<Vec<_>>())
        .find(|sts| {
            sts.iter().any(|s| crate::sim::kitchen::AT_LOCATION.holds(&state.base, &s.pose))
        })
        .unwrap_or_default()
}

/// The arm's pose on a drive to `to` from a station whose carry pose is `leaving`, and its
/// pose on arrival ([`KitchenSpec::carry_at`]): a station's own carry pose (the hand tucked
/// nearer the base) is held for the whole drive, into it and out of it, so the hand never
/// stands where that station's fixtures are; the base's own is taken on arrival elsewhere.
pub(super) fn drive_carry(
    spec: &KitchenSpec,
    leaving: kinematics::JointVector,
    to: [f64; 3],
) -> (kinematics::JointVector, kinematics::JointVector) {
    let arrive = spec.carry_at(&to);
    (if arrive != spec.base.carry { arrive } else { leaving }, arrive)
}

/// How far the base must back off (along its heading) for a sideways move from `from` to
/// `to` with the arm in its carry pose to pass in front of every door's leaf: an open leaf's
/// points within the sweep of the hand (what it holds included, 0.15 m either side of the
/// path) must stay 0.15 m ahead of the carried hand, a closed door's outer face and handle
/// [`CLOSED_CLEAR`] ahead of it. 0 when no leaf is in the way.
pub(super) fn leaf_clearance(
    world: &SimWorld,
    spec: &KitchenSpec,
    carry: &kinematics::JointVector,
    from: [f64; 3],
    to: [f64; 3],
) -> f64 {
    const MARGIN: f64 = 0.15;
    let carried = kinematics::tcp_pose(carry).translation.vector;
    let (ahead, hand_z) = (carried.x, spec.base.mount_height + carried.z);
    let h = Vector3::new(from[2].cos(), from[2].sin(), 0.0);
    let side = Vector3::new(-h.y, h.x, 0.0);
    let p0 = Vector3::new(from[0], from[1], 0.0);
    let s = Vector3::new(to[0], to[1], 0.0) - p0;
    let (lat, fwd) = (s.dot(&side), s.dot(&h));
    let (s0, s1) = (0.0f64.min(lat), 0.0f64.max(lat));
    // How far the base has come forward (along its heading) while the hand passes the
    // sideways offset `l`, what it holds included: the straight move goes forward in step
    // with its sideways progress (fridge-front stands 0.29 m behind microwave-front, and the
    // bowl carried between them rubbed the closed fridge's face near its hinge and dragged
    // the door open to 0.07 rad, outside its seal).
    let forward_at = |l: f64| {
        if lat.abs() < 1e-6 {
            return fwd.max(0.0);
        }
        let at = |x: f64| (x / lat).clamp(0.0, 1.0) * fwd;
        at(l - MARGIN).max(at(l + MARGIN)).max(0.0)
    };
    let mut back: f64 = 0.0;
    for f in &spec.fixtures {
        let value = world.fixture_value(&f.name).unwrap_or(0.0);
        let closed = value <= f.detent.max(0.05);
        let bar = f.handle_half.iter().copied().fold(f64::INFINITY, f64::min);
        let Some(leaf) = crate::sim::kitchen::leaf(f, value) else {
            // A closed door hinged along its foot (the oven's): its handle bar, where it is
            // within 0.15 m of the carried hand's height.
            let g = handle_grasp(f, value);
            let outer = g.translation.vector - g.rotation * Vector3::z() * bar;
            if closed && crate::sim::kitchen::bar_handle(f) && (outer.z - hand_z).abs() < MARGIN {
                let q = outer - p0;
                let (a, l) = (q.dot(&h), q.dot(&side));
                if l > s0 - MARGIN && l < s1 + MARGIN && a > 0.0 {
                    back = back.max(ahead + CLOSED_CLEAR + forward_at(l) - a);
                }
            }
            continue;
        };
        let mut points: Vec<Vector3<f64>> = Vec::new();
        let margin = if !closed {
            for k in 0..=20 {
                let r = leaf.radius * k as f64 / 20.0;
                points.extend([0.0, leaf.face].map(|t| leaf.point(r, t, 0.0)));
            }
            MARGIN
        } else {
            // A closed door: its outer face and its handle bar. The hand carried at
            // counter-front stands past the closed fridge's front (0.46 m ahead of the base,
            // the door's face 0.26 m), so the move along the counter to fridge-front took the
            // door's edge from behind and swung it open (1.33 rad).
            for k in 0..=20 {
                points.push(leaf.point(leaf.radius * k as f64 / 20.0, leaf.face, 0.0));
            }
            let (s, t, _) = leaf.coords(&handle_grasp(f, value).translation.vector);
            points.push(leaf.point(s, t + bar, 0.0));
            CLOSED_CLEAR
        };
        for point in points {
            let q = point - p0;
            let (a, l) = (q.dot(&h), q.dot(&side));
            if l > s0 - MARGIN && l < s1 + MARGIN && a > 0.0 {
                back = back.max(ahead + margin + forward_at(l) - a);
            }
        }
    }
    back
}

/// How near (m) the carried hand may stand to an open door's leaf before a pick or put moves
/// the base onto its station ([`work_pose`]).
pub(super) const LEAF_NEAR: f64 = 0.12;

/// The clearance (m) between the hand carried from the base at `base` (its box as a ball of
/// the hand's half width, 0.1 m) and the nearest open door's leaf (its slab); infinite where
/// no door with a vertical hinge stands open.
pub(super) fn open_leaf_clearance(world: &SimWorld, spec: &KitchenSpec, base: [f64; 3]) -> f64 {
    let mount = crate::sim::kitchen::base_iso(base, spec.base.mount_height);
    let hand =
        mount * kinematics::hand_pose(&spec.carry_at(&base)) * Translation3::new(0.0, 0.0, 0.028);
    let p = hand.translation.vector;
    let mut clear = f64::INFINITY;
    for f in &spec.fixtures {
        let value = world.fixture_value(&f.name).unwrap_or(0.0);
        if value <= f.detent.max(0.05) {
            continue;
        }
        let Some(leaf) = crate::sim::kitchen::leaf(f, value) else { continue };
        let (s, t, w) = leaf.coords(&p);
        let axis = leaf.axis.normalize();
        let (wc, wh) = (vec3(f.panel_center).dot(&axis), vec3(f.panel_half).dot(&axis.abs()));
        let out = |x: f64, lo: f64, hi: f64| (lo - x).max(x - hi).max(0.0);
        let d = Vector3::new(
            out(s, 0.0, leaf.radius),
            out(t, 0.0, leaf.face),
            out(w, wc - wh, wc + wh),
        )
        .norm();
        clear = clear.min(d - 0.1);
    }
    clear
}

/// The base's way from `from` to `to` backed off by `back` (m): straight back along the
/// heading at `from`, across to `back` behind `to` along the heading at `to`, straight in.
pub(super) fn backed_off(
    spec: &KitchenSpec,
    from: [f64; 3],
    to: [f64; 3],
    back: f64,
) -> [Segment; 3] {
    let off = |b: [f64; 3]| [b[0] - back * b[2].cos(), b[1] - back * b[2].sin(), b[2]];
    let (a, z) = (off(from), off(to));
    [base_move(spec, from, a), base_move(spec, a, z), base_move(spec, z, to)]
}

/// How far ahead of the carried hand (m) a closed door's face and handle stay on a sideways
/// move of the base ([`leaf_clearance`]): the carried hand's centre passes 3.7 cm in front of
/// the closed microwave's handle on the way from counter-front to microwave-front, as it did.
pub(super) const CLOSED_CLEAR: f64 = 0.03;

/// A straight base move within the base's speed, yaw rate and accelerations (at least 0.5 s).
pub(super) fn base_move(spec: &KitchenSpec, from: [f64; 3], to: [f64; 3]) -> Segment {
    let d = ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2)).sqrt();
    let yaw = crate::sim::kitchen::angle_diff(to[2], from[2]);
    let axes = [
        Axis { distance: d, speed: spec.base.speed, accel: spec.base.accel },
        Axis { distance: yaw, speed: spec.base.yaw_rate, accel: spec.base.yaw_accel },
    ];
    Segment::Base { from, to, timing: Scaling::fastest(&axes, 0.5) }
}

/// A pre-grasp-like pose for a reach check.
pub(super) fn reach_target(
    spec: &KitchenSpec,
    world: &SimWorld,
    name: &str,
    station: &[f64; 3],
) -> Option<Isometry3<f64>> {
    let dir = Vector3::new(station[2].cos(), station[2].sin(), 0.0);
    let rot: UnitQuaternion<f64> = looking(&dir);
    if let Some(f) = spec.fixture(name) {
        let g = handle_grasp(f, world.fixture_value(name).unwrap_or(0.0));
        return Some(g);
    }
    let p = if let Some(it) = spec.item(name) {
        let c = world.cube_pose(name)?.translation.vector;
        Vector3::new(c.x, c.y, c.z - it.height / 2.0 + (it.height * 0.5).min(0.06))
    } else if let Some(s) = spec.surface(name) {
        let slot = s.slots.first()?;
        Vector3::new(slot[0], slot[1], s.height + 0.06)
    } else if let Some(v) = spec.volume(name) {
        let slot = v.slots.first()?;
        Vector3::new(slot[0], slot[1], v.center[2] - v.half_extents[2] + 0.05)
    } else {
        return None;
    };
    Some(Isometry3::from_parts(Translation3::from(p - dir * 0.05), rot))
}
