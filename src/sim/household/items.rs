//! Items: picked from surfaces and out of volumes, placed on surfaces and into volumes (the
//! base stepping in where the arm does not reach inside), set down and picked back up around a
//! step that needs the fingers.

use super::*;

/// The lowest grasp height above an item's base (m), where the item is tall enough.
pub(super) const GRIP_CLEARANCE: f64 = 0.035;

/// The lowest grasp height above an item's base (m) when the item stands inside a volume.
pub(super) const VOLUME_GRIP_CLEARANCE: f64 = 0.05;

/// Picks the step's item (or clips the opener onto the tool mount).
pub(super) fn pick(cx: &Cx<'_>) -> Result<Compiled, String> {
    let Cx { kind, step, world, p, .. } = *cx;
    let item_of = || cx.item();
    let mut out = Compiled::default();
    let (obj, item) = item_of().ok_or_else(|| format!("no argument of {step} is an item"))?;
    if world.attached.is_some() && kind == SkillKind::PickItem {
        return Err("the fingers already hold something".into());
    }
    let c = world.cube_pose(&item).ok_or("item has no body")?.translation.vector;
    let picked = stepping_in(world, &c, |b| {
        tilting(world, &c, |tilt| pick_from(world, kind, &obj, &item, b, p, tilt))
    })?;
    out.segments.extend(picked.segments);
    out.notes.extend(picked.notes);
    Ok(out)
}

/// Puts the held item on a free place of the step's surface or volume: the first free place
/// (in the surface's or volume's order) the arm reaches. A randomised grasp shifts the held
/// item in the hand, and with it the hand pose a place asks for: the bowl taken out of the
/// microwave missed the counter's first slot by 5 mm of the arm's reach.
pub(super) fn place(cx: &Cx<'_>) -> Result<Compiled, String> {
    let Cx { kind, step, world, p, spec, b, .. } = *cx;
    let item_of = || cx.item();
    let mut out = Compiled::default();
    let (obj, item) = item_of().ok_or_else(|| format!("no argument of {step} is an item"))?;
    let (floor, slots) = place_slots(kind, step, spec, b)?;
    let free: Vec<[f64; 2]> =
        slots.iter().copied().filter(|s| free_slot(world, &item, &[*s]).is_some()).collect();
    if free.is_empty() {
        return Err("no free place to put it".into());
    }
    let mut errors = Vec::new();
    for slot in &free {
        match place_at(world, &item, floor, *slot, p) {
            Ok(placed) => {
                out.segments.extend(placed.segments);
                out.notes.extend(placed.notes);
                out.notes.extend(errors.iter().map(|e| format!("not reached: {e}")));
                out.notes.push(format!("{obj} put at ({:.2}, {:.2})", slot[0], slot[1]));
                return Ok(out);
            }
            Err(e) => errors.push(format!("({:.2}, {:.2}): {e}", slot[0], slot[1])),
        }
    }
    Err(match errors.len() {
        1 => errors.remove(0).split_once(": ").map(|(_, e)| e.to_string()).unwrap_or_default(),
        n => format!("none of the {n} free places is reached: {}", errors.join("; ")),
    })
}

/// Picks `item` (the step's object `obj`) from the base standing at `base`: the hand in front
/// of it (pitched down by `tilt`, [`tilted`]), in (through the opening of a volume,
/// [`into_volume`]), the fingers closed, lifted, back out, into the carry pose; or, for the
/// tool mount, clipped on and back.
pub(super) fn pick_from(
    world: &SimWorld,
    kind: SkillKind,
    obj: &str,
    item: &str,
    base: [f64; 3],
    p: &SkillParams,
    tilt: f64,
) -> Result<Compiled, String> {
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let base_at = crate::sim::kitchen::base_iso(base, spec.base.mount_height);
    let local = |pose: &Isometry3<f64>| base_at.inverse() * pose;
    let q0 = world.robot.arm_target();
    let carry = spec.carry_at(&base);
    let mut out = Compiled::default();
    let it = spec.item(item).ok_or("unknown item")?;
    let c = world.cube_pose(item).ok_or("item has no body")?.translation.vector;
    let dir = facing(world);
    // Halfway up (at most 6 cm), but at least 3.5 cm above the item's base where the item
    // is tall enough: the hand's body reaches 3 cm below the fingertips' centre, and a
    // horizontal grasp lower than that drags it over the surface (the 5 cm plate).
    let bottom = c.z - it.height / 2.0;
    let grip_z =
        (bottom + (it.height * 0.5).min(0.06)).max(bottom + GRIP_CLEARANCE.min(it.height - 0.012));
    // Inside a volume the hand's body passes over the front edge of the volume's floor, on
    // which the item stands: 1.5 cm higher again, below the item's top by 2 cm (at 3.5 cm
    // above the floor the soup bowl's grasp left the hand 5 mm over the microwave's floor,
    // and the hand caught on its front edge).
    let grip_z = if in_a_volume(world, &c) {
        grip_z.max((bottom + VOLUME_GRIP_CLEARANCE).min(bottom + it.height - 0.02))
    } else {
        grip_z
    };
    let at = Vector3::new(c.x, c.y, grip_z);
    let rot = tilted(&dir, tilt);
    let grasp = Isometry3::from_parts(Translation3::from(at), rot);
    // The pre-grasp 5 cm further out than the standoff, so the joint move there keeps
    // the fingers clear of a shelf's or cupboard's front edge.
    let pre =
        Isometry3::from_parts(Translation3::from(at - dir * (STANDOFF + it.radius + 0.05)), rot);
    let q_pre = ik(&local(&pre), &q0, "pre-grasp")?;
    out.segments.push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
    let (staging, note, q_pre) = into_volume(world, &base_at, &at, &pre, &q0, &q_pre, p)?;
    out.segments.extend(staging);
    out.notes.extend(note);
    let (inward, q_g) = line(&q_pre, &local(&grasp), APPROACH, "to the item")?;
    out.segments.push(inward);
    let lift_by = 0.03;
    let lifted = Isometry3::from_parts(Translation3::from(at + Vector3::z() * lift_by), rot);
    // Back out 0.2 m, and from inside a volume until the item is 3 cm clear of its opening
    // (from the microwave, 0.2 m left the bowl's back in the doorway and the move to the
    // carry pose swept it into the microwave's top).
    let mut by = STANDOFF + 0.1;
    while by < 0.6 && in_a_volume_by(world, &(c - dir * by), it.radius + 0.03) {
        by += 0.01;
    }
    let by_far = back_to_carry(spec, &base_at, &carry, &at, &dir).filter(|f| *f > by);
    let back =
        Isometry3::from_parts(Translation3::from(at + Vector3::z() * lift_by - dir * by), rot);
    if kind == SkillKind::MountTool {
        out.segments.push(Segment::Dwell { duration: 0.3 });
        out.segments.push(Segment::MountTool { item: item.to_string() });
        let (retreat, q_b) = line(&q_g, &local(&back), RETREAT, "back")?;
        out.segments.push(retreat);
        out.segments.push(joint_move(&q_b, &carry, p.joint_speed_fraction, "carry pose"));
        out.notes.push(format!("{obj} clipped onto the tool mount"));
        return Ok(out);
    }
    out.segments.push(Segment::Gripper { position: p.finger_closed, duration: p.gripper_time });
    out.segments.push(Segment::Attach { cube: item.to_string() });
    let (up, q_up) = line(&q_g, &local(&lifted), TOUCH, "lift")?;
    out.segments.push(up);
    let short = Isometry3::from_parts(
        Translation3::from(at + Vector3::z() * lift_by - dir * (STANDOFF + 0.1)),
        rot,
    );
    // Where the arm does not reach back that far with the hand level (an item near the
    // front edge, close to the base), 12 or 6 cm: the item is lifted clear of the surface.
    let nearer = |by: f64| {
        Isometry3::from_parts(Translation3::from(at + Vector3::z() * lift_by - dir * by), rot)
    };
    let far = by_far.and_then(|f| line(&q_up, &local(&nearer(f)), RETREAT, "back out").ok());
    let (retreat, q_b) = far
        .map(Ok)
        .unwrap_or_else(|| line(&q_up, &local(&back), RETREAT, "back out"))
        .or_else(|_| line(&q_up, &local(&short), RETREAT, "back out"))
        .or_else(|e| {
            if in_a_volume(world, &c) {
                return Err(e);
            }
            line(&q_up, &local(&nearer(0.12)), RETREAT, "back out")
                .or_else(|_| line(&q_up, &local(&nearer(0.06)), RETREAT, "back out"))
                .map_err(|_| e)
        })?;
    out.segments.push(retreat);
    out.segments.push(joint_move(&q_b, &carry, p.joint_speed_fraction, "carry pose"));
    Ok(out)
}

/// How far back (m, along the base's heading `dir`) a hand at `at` backs out so that it
/// stands no further ahead of the base than in the carry pose `carry`, where that pose is a
/// station's tucked one: from there the joint move into it does not swing the hand round
/// (from the counter's end beside the oven, backed out 0.2 m, the move swung the hand through
/// the oven's closed door and it fell open). None for the base's own carry pose.
fn back_to_carry(
    spec: &KitchenSpec,
    base: &Isometry3<f64>,
    carry: &kinematics::JointVector,
    at: &Vector3<f64>,
    dir: &Vector3<f64>,
) -> Option<f64> {
    if *carry == spec.base.carry {
        return None;
    }
    let ahead = (at - base.translation.vector).dot(dir);
    Some(ahead - kinematics::tcp_pose(carry).translation.vector.x)
}

/// Puts the held `item` down at `slot` (x, y) on a floor at height `floor` ([`place_from`]
/// the base's pose, or stepped in toward a volume's opening, [`stepping_in`]).
pub(super) fn place_at(
    world: &SimWorld,
    item: &str,
    floor: f64,
    slot: [f64; 2],
    p: &SkillParams,
) -> Result<Compiled, String> {
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let it = spec.item(item).ok_or("unknown item")?;
    let centre = Vector3::new(slot[0], slot[1], floor + it.height / 2.0);
    stepping_in(world, &centre, |b| {
        tilting(world, &centre, |tilt| place_from(world, b, item, floor, slot, p, tilt))
    })
}

/// Puts the held `item` down at `slot` (x, y) on a floor at height `floor` from the base
/// standing at `base`: in from the base's side (the hand pitched down by `tilt`, [`tilted`]),
/// down, open, back out, into the carry pose.
pub(super) fn place_from(
    world: &SimWorld,
    base: [f64; 3],
    item: &str,
    floor: f64,
    slot: [f64; 2],
    p: &SkillParams,
    tilt: f64,
) -> Result<Compiled, String> {
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let it = spec.item(item).ok_or("unknown item")?;
    let carry = spec.carry_at(&base);
    let base = crate::sim::kitchen::base_iso(base, spec.base.mount_height);
    let local = |pose: &Isometry3<f64>| base.inverse() * pose;
    let q0 = world.robot.arm_target();
    let mut out = Compiled::default();
    let dir = facing(world);
    let rot = tilted(&dir, tilt);
    // Where the held item sits off the TCP once the hand is turned to `rot`: the attach is
    // rigid in the hand's frame (held in the carry pose, hand down, the bowl is 2.3 cm below
    // the TCP; put down with the hand level, 2.3 cm ahead of it).
    let tcp = world.tcp_pose();
    let offset = world
        .cube_pose(item)
        .filter(|_| world.attached.is_some())
        .map(|cp| rot * (tcp.rotation.inverse() * (cp.translation.vector - tcp.translation.vector)))
        .unwrap_or_else(Vector3::zeros);
    // Tilted with the hand, the item's lower edge comes down by its tilt.
    let tipped = it.height / 2.0 * (tilt.cos() - 1.0) + it.radius * tilt.sin();
    let centre = Vector3::new(slot[0], slot[1], floor + it.height / 2.0 + 0.005 + tipped);
    let at = centre - offset;
    let above = at + Vector3::z() * 0.03;
    let pre = Isometry3::from_parts(Translation3::from(above - dir * 0.15), rot);
    let q_pre = ik(&local(&pre), &q0, "approach")?;
    let (staging, note, q_pre) = into_volume(world, &base, &centre, &pre, &q0, &q_pre, p)?;
    out.segments.extend(staging);
    out.notes.extend(note);
    let (inward, q_in) = line(
        &q_pre,
        &local(&Isometry3::from_parts(Translation3::from(above), rot)),
        APPROACH,
        "in",
    )?;
    out.segments.push(inward);
    let (down, q_d) =
        line(&q_in, &local(&Isometry3::from_parts(Translation3::from(at), rot)), TOUCH, "down")?;
    out.segments.push(down);
    out.segments.push(Segment::Release);
    out.segments.push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
    // Back out 0.22 m, from a surface as far as the arm reaches.
    let backs: &[f64] = if in_a_volume(world, &centre) {
        &[STANDOFF + 0.12]
    } else {
        &[STANDOFF + 0.12, 0.12, 0.06]
    };
    let far = back_to_carry(spec, &base, &carry, &at, &dir).filter(|f| *f > backs[0]);
    let mut out_of_way = Err(String::new());
    for by in far.iter().chain(backs) {
        let back = Isometry3::from_parts(Translation3::from(at - dir * *by), rot);
        out_of_way = line(&q_d, &local(&back), RETREAT, "back out");
        if out_of_way.is_ok() {
            break;
        }
    }
    let (retreat, q_b) = out_of_way?;
    out.segments.push(retreat);
    out.segments.push(joint_move(&q_b, &carry, p.joint_speed_fraction, "carry pose"));
    Ok(out)
}

/// The move from the arm's configuration `q0` to the pre-pose `pre` (solved as `q_pre`) of a
/// hand that works at `at`: a joint move, except when `at` is inside one of the scene's volumes
/// (an appliance, the cupboard): then a joint move to 0.25 m in front of the pre-pose and a
/// straight line in, so the hand enters through the opening instead of sweeping through the
/// appliance's walls. Either joint move goes round the fixtures it would sweep
/// ([`clear_joint_move`]). Returns the segments, a note of such a detour and the
/// configuration at the pre-pose.
#[allow(clippy::too_many_arguments)]
pub(super) fn into_volume(
    world: &SimWorld,
    base: &Isometry3<f64>,
    at: &Vector3<f64>,
    pre: &Isometry3<f64>,
    q0: &kinematics::JointVector,
    q_pre: &kinematics::JointVector,
    p: &SkillParams,
) -> Result<(Vec<Segment>, Option<String>, kinematics::JointVector), String> {
    let direct = || {
        let (to, note) =
            clear_joint_move(world, base, &[], q0, q_pre, p.joint_speed_fraction, "pre-pose");
        (to, note, *q_pre)
    };
    if !in_a_volume(world, at) {
        return Ok(direct());
    }
    let local = |pose: &Isometry3<f64>| base.inverse() * pose;
    let stage = Isometry3::from_parts(
        Translation3::from(pre.translation.vector - facing(world) * 0.25),
        pre.rotation,
    );
    let Ok(q_stage) = ik(&local(&stage), q_pre, "in front of the opening") else {
        return Ok(direct());
    };
    let (inward, q_in) = line(&q_stage, &local(pre), APPROACH, "through the opening")?;
    let label = "in front of the opening";
    let (mut segments, note) =
        clear_joint_move(world, base, &[], q0, &q_stage, p.joint_speed_fraction, label);
    segments.push(inward);
    Ok((segments, note, q_in))
}

/// How far the hand pitches down (rad, tried in order) to put an item into a volume or take it
/// out: a level hand 0.27 m above the arm's mount and 0.5-0.8 m out needs joint 6 past its
/// range (the oven's slot, its floor 0.2 m above the mount: IK 7 mm / 0.09 rad short from
/// oven-front and from every step in); pitched down, the wrist bends less.
pub(super) const TILTS: [f64; 3] = [0.0, 0.15, 0.3];

/// The hand looking along `dir` (horizontal, [`looking`]), pitched down by `tilt` about the
/// horizontal axis across it.
pub(super) fn tilted(dir: &Vector3<f64>, tilt: f64) -> UnitQuaternion<f64> {
    let across = Unit::new_normalize(Vector3::new(-dir.y, dir.x, 0.0));
    UnitQuaternion::from_axis_angle(&across, tilt) * looking(dir)
}

/// A pick or a place at `at`, compiled by `build` for a tilt of the hand: level, and where
/// that does not compile and `at` is inside a volume, pitched down by each of [`TILTS`]; the
/// level hand's error when none compiles.
pub(super) fn tilting(
    world: &SimWorld,
    at: &Vector3<f64>,
    build: impl Fn(f64) -> Result<Compiled, String>,
) -> Result<Compiled, String> {
    let level = build(0.0);
    if level.is_ok() || !in_a_volume(world, at) {
        return level;
    }
    TILTS[1..].iter().find_map(|&tilt| build(tilt).ok()).map(Ok).unwrap_or(level)
}

/// Whether `at` is inside one of the scene's volumes (an appliance, the cupboard).
pub(super) fn in_a_volume(world: &SimWorld, at: &Vector3<f64>) -> bool {
    in_a_volume_by(world, at, 0.0)
}

/// Whether `at` is inside one of the scene's volumes grown by `margin` in the plane.
pub(super) fn in_a_volume_by(world: &SimWorld, at: &Vector3<f64>, margin: f64) -> bool {
    world.scene.kitchen.as_ref().is_some_and(|spec| {
        spec.volumes.iter().any(|v| {
            let (c, h) = (vec3(v.center), vec3(v.half_extents));
            (at.x - c.x).abs() <= h.x + margin
                && (at.y - c.y).abs() <= h.y + margin
                && (at.z - c.z).abs() <= h.z
        })
    })
}

/// How far the base steps in along its heading (m, tried in order) for a pick from or a place
/// into a volume that the arm does not reach from where the base stands: the microwave's
/// slot is 2 cm beyond the reach of a level hand from `microwave-front`.
pub(super) const STEP_IN: [f64; 3] = [0.04, 0.08, 0.12];

/// A pick or a place at `at`, compiled by `build` for a base pose: from where the base stands;
/// where that fails (the arm's reach) and `at` is inside a volume, from the first pose
/// [`STEP_IN`] ahead along the base's heading that `build` compiles for, the base stepping in
/// (the arm as it is) before and back onto its pose (the arm in its carry pose) after.
pub(super) fn stepping_in(
    world: &SimWorld,
    at: &Vector3<f64>,
    build: impl Fn([f64; 3]) -> Result<Compiled, String>,
) -> Result<Compiled, String> {
    let Some(spec) = world.scene.kitchen.as_ref() else { return build([0.0; 3]) };
    let base = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
    let here = build(base);
    if here.is_ok() || !in_a_volume(world, at) {
        return here;
    }
    let (c, sn) = (base[2].cos(), base[2].sin());
    for d in STEP_IN {
        let ahead = [base[0] + d * c, base[1] + d * sn, base[2]];
        if let Ok(mut built) = build(ahead) {
            let mut segments = vec![base_move(spec, base, ahead)];
            segments.append(&mut built.segments);
            segments.push(base_move(spec, ahead, base));
            built.segments = segments;
            built.notes.push(format!("the base stepped in {d:.2} m toward the opening"));
            return Ok(built);
        }
    }
    here
}

/// The item a step must set down first: the one in the fingers when the step grasps a handle
/// (an open, or a close that is not a push with the side of the hand: levers, knobs, drawers,
/// bottom-hinged doors, doors already inside their detent). A one-armed robot with the fingers
/// full puts the item down within reach, works the handle and picks the item up again
/// ([`set_down`], [`pick_back`]); with it, the handle's position. None when the fingers are
/// empty or the step does not grasp.
pub fn hands_full(
    kind: SkillKind,
    entry: Option<&ActionEntry>,
    step: &PlanStep,
    world: &SimWorld,
) -> Option<(String, Option<Vector3<f64>>)> {
    let held = world.attached.as_ref()?.cube.clone();
    let (spec, b) = (world.scene.kitchen.as_ref()?, world.binding.as_ref()?);
    let grasps = match kind {
        SkillKind::Open => true,
        SkillKind::Close => {
            let name = fixture_of(kind, entry, step, b).ok()?;
            let f = spec.fixture(&name)?;
            let now = world.fixture_value(&name).unwrap_or(0.0);
            !(now > f.detent && crate::sim::kitchen::leaf(f, now).is_some())
        }
        _ => false,
    };
    let work = work_point(kind, entry, step, world, spec, b);
    grasps.then_some((held, work))
}

/// Sets the held `item` down on a free surface slot (any surface of the scene) within 0.75 m of
/// the base in the plane that the arm reaches: the one farthest in the plane from the handle
/// the step works next (`work`: the hand's approach and the handle's travel stay clear of it),
/// and 0.2 m from every handle.
pub fn set_down(
    world: &SimWorld,
    item: &str,
    work: Option<Vector3<f64>>,
    p: &SkillParams,
) -> Result<Compiled, String> {
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let base = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
    let mut spots: Vec<(f64, f64, [f64; 2], &str)> = free_spots(world, item)
        .into_iter()
        .filter(|(_, slot)| (slot[0] - base[0]).hypot(slot[1] - base[1]) < SET_DOWN_REACH)
        .map(|(s, slot)| {
            let away = work.map(|w| (w.x - slot[0]).hypot(w.y - slot[1])).unwrap_or(0.0);
            (-away, s.height, slot, s.name.as_str())
        })
        .collect();
    spots.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut errors = Vec::new();
    for (_, floor, slot, surface) in spots {
        match place_at(world, item, floor, slot, p) {
            Ok(mut c) => {
                c.notes.push(format!(
                    "fingers full: {item} set down on {surface} at ({:.2}, {:.2})",
                    slot[0], slot[1]
                ));
                return Ok(c);
            }
            Err(e) => errors.push(format!("{surface} ({:.2}, {:.2}): {e}", slot[0], slot[1])),
        }
    }
    Err(format!(
        "the fingers hold {item} and no free surface slot is within reach ({})",
        errors.join("; ")
    ))
}

/// How far from the base (in the plane) [`set_down`] looks for a free slot (m).
const SET_DOWN_REACH: f64 = 0.75;

/// The free surface slots (any surface of the scene) `item` may be set down on: 0.2 m from
/// every handle.
fn free_spots<'a>(
    world: &'a SimWorld,
    item: &str,
) -> Vec<(&'a crate::sim::kitchen::SurfaceSpec, [f64; 2])> {
    let Some(spec) = world.scene.kitchen.as_ref() else { return Vec::new() };
    let handles: Vec<Vector3<f64>> = spec
        .fixtures
        .iter()
        .map(|f| handle_grasp(f, world.fixture_value(&f.name).unwrap_or(0.0)).translation.vector)
        .collect();
    spec.surfaces
        .iter()
        .flat_map(|s| s.slots.iter().map(move |slot| (s, *slot)))
        .filter(|(s, slot)| {
            handles.iter().all(|h| (h - Vector3::new(slot[0], slot[1], s.height)).norm() > 0.2)
        })
        .filter(|(_, slot)| free_slot(world, item, &[*slot]).is_some())
        .collect()
}

/// Where no free slot is within [`set_down`]'s reach of the base: the base's move to the
/// nearest other station of its location from which one is (at the oven: the counter's end
/// beside it), in the carry pose. None where no station of the location has one.
pub fn set_down_station(world: &SimWorld, item: &str, p: &SkillParams) -> Option<Compiled> {
    let base = world.kitchen.as_ref()?.base;
    let spots = free_spots(world, item);
    let d =
        |s: &&crate::sim::kitchen::StationSpec| (s.pose[0] - base[0]).hypot(s.pose[1] - base[1]);
    let to = super::drive::location_stations(world)
        .into_iter()
        .filter(|s| !crate::sim::kitchen::ON_STATION.holds(&base, &s.pose))
        .filter(|s| {
            spots
                .iter()
                .any(|(_, slot)| (slot[0] - s.pose[0]).hypot(slot[1] - s.pose[1]) < SET_DOWN_REACH)
        })
        .min_by(|a, b| d(a).total_cmp(&d(b)))?;
    let dist = d(&to);
    let mut out = super::drive::station_move(world, p, to.pose);
    out.notes.insert(0, format!("to {} ({dist:.2} m) to set {item} down", to.name));
    Some(out)
}

/// The pick of `item` (set down by [`set_down`]) as a step of its own.
fn pick_step(world: &SimWorld, item: &str) -> Result<PlanStep, String> {
    let b = world.binding.as_ref().ok_or("this skill needs the domain's scene binding")?;
    let obj = b
        .items
        .iter()
        .find(|(_, i)| i.as_str() == item)
        .map(|(o, _)| o.clone())
        .ok_or_else(|| format!("{item} is not bound to an object"))?;
    Ok(PlanStep::new("pick-up", [obj]))
}

/// The base's move back to where `item` was set down (the location's station nearest it),
/// before [`pick_back`]; None where the base stands there.
pub fn pick_back_pose(world: &SimWorld, item: &str, p: &SkillParams) -> Option<Compiled> {
    work_pose(SkillKind::PickItem, None, &pick_step(world, item).ok()?, world, p)
}

/// Picks `item` (set down by [`set_down`]) up again.
pub fn pick_back(world: &SimWorld, item: &str, p: &SkillParams) -> Result<Compiled, String> {
    let mut c = compile(SkillKind::PickItem, None, &pick_step(world, item)?, world, p)?;
    c.notes.push(format!("{item} picked up again"));
    Ok(c)
}

/// Where a place/put-in step puts the item: the floor height and the slots of the last
/// argument's volume (put-in) or surface (place).
pub(super) fn place_slots(
    kind: SkillKind,
    step: &PlanStep,
    spec: &KitchenSpec,
    b: &crate::sim::binding::Binding,
) -> Result<(f64, Vec<[f64; 2]>), String> {
    if kind == SkillKind::PutIn {
        let v = step
            .args
            .iter()
            .rev()
            .find_map(|a| b.part(a, "volume"))
            .and_then(|v| spec.volume(v))
            .ok_or_else(|| format!("no argument of {step} has a volume"))?;
        Ok((v.center[2] - v.half_extents[2], v.slots.clone()))
    } else {
        let s = step
            .args
            .iter()
            .rev()
            .find_map(|a| b.surfaces.get(a))
            .and_then(|s| spec.surface(s))
            .ok_or_else(|| format!("no argument of {step} is a location with a surface"))?;
        Ok((s.height, surface_places(s)))
    }
}

/// How far a place continuing a surface's row of slots keeps from the surface's edge (m).
pub(super) const EDGE_MARGIN: f64 = 0.06;

/// Where items go on a surface: its slots, then its row of slots continued at the row's
/// spacing on both ends (the nearer ends first) as far as the surface's extent reaches,
/// [`EDGE_MARGIN`] in from its edges. A table holds more than its named places: with the
/// dining table's three taken by the cup, the plate and the opener, the glass goes 0.15 m
/// beyond the plate, on the same line.
pub(super) fn surface_places(s: &crate::sim::kitchen::SurfaceSpec) -> Vec<[f64; 2]> {
    let mut out = s.slots.clone();
    let (Some(first), true) = (s.slots.first(), s.slots.len() >= 2) else { return out };
    let d = |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    // The row's direction: from the first slot toward the slot farthest from it.
    let far = s.slots.iter().max_by(|a, b| d(first, a).total_cmp(&d(first, b))).unwrap_or(first);
    let len = d(first, far);
    if len < 1e-6 {
        return out;
    }
    let dir = [(far[0] - first[0]) / len, (far[1] - first[1]) / len];
    let along = |p: &[f64; 2]| (p[0] - first[0]) * dir[0] + (p[1] - first[1]) * dir[1];
    // Only a straight row continues.
    if s.slots.iter().any(|p| {
        (along(p) * dir[0] + first[0] - p[0]).hypot(along(p) * dir[1] + first[1] - p[1]) > 0.01
    }) {
        return out;
    }
    let mut spacing = f64::INFINITY;
    for (i, a) in s.slots.iter().enumerate() {
        for b in &s.slots[i + 1..] {
            spacing = spacing.min(d(a, b));
        }
    }
    if spacing < 0.02 {
        return out;
    }
    let (lo, hi) = s.slots.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(along(p)), hi.max(along(p)))
    });
    let [x0, x1, y0, y1] = s.extent;
    let on = |p: &[f64; 2]| {
        p[0] >= x0 + EDGE_MARGIN
            && p[0] <= x1 - EDGE_MARGIN
            && p[1] >= y0 + EDGE_MARGIN
            && p[1] <= y1 - EDGE_MARGIN
    };
    let at = |t: f64| [first[0] + dir[0] * t, first[1] + dir[1] * t];
    for k in 1.. {
        let ends = [at(hi + spacing * k as f64), at(lo - spacing * k as f64)];
        let inside: Vec<[f64; 2]> = ends.into_iter().filter(|p| on(p)).collect();
        if inside.is_empty() {
            break;
        }
        out.extend(inside);
    }
    out
}

/// The first slot with no other item within 8 cm.
pub(super) fn free_slot(world: &SimWorld, item: &str, slots: &[[f64; 2]]) -> Option<[f64; 2]> {
    slots.iter().copied().find(|s| {
        world.cubes.keys().filter(|n| n.as_str() != item).all(|n| {
            world
                .cube_pose(n)
                .map(|p| {
                    let v = p.translation.vector;
                    ((v.x - s[0]).powi(2) + (v.y - s[1]).powi(2)).sqrt() > 0.08
                })
                .unwrap_or(true)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::kitchen::SurfaceSpec;

    /// A straight row of slots continues at its spacing within the surface (the dining
    /// table: two more places, 0.15 m beyond each end); a lone slot does not.
    #[test]
    fn a_row_of_slots_continues_within_its_surface() {
        let b = crate::sim::binding::Binding::for_domain("glass-of-water")
            .unwrap_or_else(|e| panic!("{e}"))
            .unwrap_or_else(|| panic!("no glass-of-water binding"));
        let scene = b.scene().unwrap_or_else(|e| panic!("{e}"));
        let k = scene.kitchen.as_ref().unwrap_or_else(|| panic!("no kitchen"));
        let table = k.surface("dining-table").unwrap_or_else(|| panic!("no dining table"));
        let places = surface_places(table);
        assert_eq!(&places[..table.slots.len()], &table.slots[..]);
        let more = &places[table.slots.len()..];
        assert_eq!(more.len(), 2, "{places:?}");
        for p in more {
            let [x0, x1, y0, y1] = table.extent;
            assert!(p[0] > x0 && p[0] < x1 && p[1] > y0 && p[1] < y1, "{p:?}");
            let nearest = table
                .slots
                .iter()
                .map(|s| (s[0] - p[0]).hypot(s[1] - p[1]))
                .fold(f64::INFINITY, f64::min);
            assert!((nearest - 0.15).abs() < 1e-9, "{p:?}: {nearest}");
        }
        let lone = SurfaceSpec {
            name: "stool".into(),
            height: 0.5,
            extent: [-1.0, 1.0, -1.0, 1.0],
            slots: vec![[0.0, 0.0]],
        };
        assert_eq!(surface_places(&lone), lone.slots);
    }
}
