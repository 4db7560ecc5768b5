//! Skills of the household domains in the kitchen scene: base drives with a reach check,
//! opening and closing fixtures by their handles along the joint's path (differential IK at
//! every 10 ms sample), pressing buttons, picking items from surfaces and out of appliances
//! and placing them on surfaces and into appliances, the opener on the tool mount, filling at
//! the tap, waiting for appliances. Tabletop skills are passed on to [`super::skills`].
//!
//! Arguments are resolved through the domain's binding: the last argument bound to a
//! station is the drive's goal, the first bound to an item is the item, the first with the
//! entry's part (`door` by default) is the fixture, the last bound to a surface or a volume
//! is where a held item goes.

use super::kinematics::{self, looking};
use super::kitchen::{handle_grasp, vec3, JointKind, KitchenSpec};
use super::skills::{
    ik, joint_move, min_jerk, ActionEntry, Compiled, Segment, SkillKind, SkillParams, SAMPLE_DT,
};
use super::world::SimWorld;
use crate::validate::PlanStep;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// How far in front of a handle or an item the hand waits before moving in (m).
const STANDOFF: f64 = 0.10;
/// How far the closed fingertips reach beyond the TCP along the approach (m): the finger
/// pads' boxes end 0.1139 m out on the hand's z axis, the TCP is at 0.1034 m.
const FINGERTIP: f64 = 0.0105;

/// How far above a button's centre the fingertips press it (m): the upright hand's lower end
/// (0.1 m below the TCP) then clears a counter top 0.1 m below the button, and the closed
/// fingertips (±12 mm) stay on the microwave's 30 mm button.
const PRESS_RAISE: f64 = 0.008;

/// The drive's reach check of a station's targets (pre-grasp-like poses): IK with restarts
/// within 2 cm and 0.2 rad, the slack the skills' own approaches take up when they run.
fn reach_ik(
    target: &Isometry3<f64>,
    seed: &kinematics::JointVector,
    what: &str,
) -> Result<kinematics::JointVector, String> {
    let opts =
        kinematics::IkOptions { pos_tol: 2e-2, rot_tol: 2e-1, ..kinematics::IkOptions::default() };
    kinematics::solve_ik(target, seed, &opts).map(|s| s.q).map_err(|e| format!("{what}: {e}"))
}

/// Differential IK along a path: continue from the last configuration, no random restarts
/// (a restart could jump to another arm configuration mid-path), millimetre tolerance.
fn follow_ik(
    target: &Isometry3<f64>,
    seed: &kinematics::JointVector,
    what: &str,
) -> Result<kinematics::JointVector, String> {
    let opts = kinematics::IkOptions {
        pos_tol: 6e-3,
        rot_tol: 4e-2,
        max_iters: 600,
        restarts: 0,
        ..kinematics::IkOptions::default()
    };
    kinematics::solve_ik(target, seed, &opts).map(|s| s.q).map_err(|e| format!("{what}: {e}"))
}

/// [`follow_ik`], and where it does not converge (a target a few millimetres past the arm's
/// reach), the nearest configuration within 2 cm and 0.1 rad, still continued from `seed`:
/// what straight-line moves and followed handles accept (the grasp's spring and the
/// fingers' opening take up the rest).
fn follow_ik_near(
    target: &Isometry3<f64>,
    seed: &kinematics::JointVector,
    what: &str,
) -> Result<kinematics::JointVector, String> {
    follow_ik(target, seed, what).or_else(|e| {
        let opts = kinematics::IkOptions {
            pos_tol: 2e-2,
            rot_tol: 1e-1,
            max_iters: 600,
            restarts: 0,
            ..kinematics::IkOptions::default()
        };
        kinematics::solve_ik(target, seed, &opts).map(|s| s.q).map_err(|_| e)
    })
}

/// Differential IK (damped least squares, continued from `seed`, no restarts) for a hand that
/// may turn freely about `axis` (mount frame): a bar handle turns in the fingers about the
/// bar. The position and the other two rotations are met to [`follow_ik`]'s tolerances (the
/// near-miss of [`follow_ik_near`] taken where it converges no closer), and the hand's turn
/// about the axis away from `face` (the hand square to the door's face) stays within
/// `max_turn`.
fn follow_ik_about(
    target: &Isometry3<f64>,
    axis: &Vector3<f64>,
    face: &UnitQuaternion<f64>,
    max_turn: f64,
    seed: &kinematics::JointVector,
    what: &str,
) -> Result<kinematics::JointVector, String> {
    use nalgebra::{Matrix6, Matrix6x1};
    let a = axis.normalize();
    let drop_axis = nalgebra::Matrix3::identity() - a * a.transpose();
    let mut q = *seed;
    let mut best = (f64::INFINITY, f64::INFINITY, q);
    for _ in 0..600 {
        let now = kinematics::tcp_pose(&q);
        let dp = target.translation.vector - now.translation.vector;
        let dr_full = (target.rotation * now.rotation.inverse()).scaled_axis();
        let dr = drop_axis * dr_full;
        let (pe, re) = (dp.norm(), dr.norm());
        if pe < best.0 && re < 1e-1 || pe + re < best.0 + best.1 {
            best = (pe, re, q);
        }
        let turned = (face * now.rotation.inverse()).scaled_axis().dot(&a).abs();
        if pe < 6e-3 && re < 4e-2 {
            if turned > max_turn {
                return Err(format!("{what}: the hand turns {turned:.2} rad on the bar"));
            }
            return Ok(q);
        }
        let mut j = kinematics::jacobian(&q);
        let ang = drop_axis * j.fixed_view::<3, 7>(3, 0);
        j.fixed_view_mut::<3, 7>(3, 0).copy_from(&ang);
        let err = Matrix6x1::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
        let jjt: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * 0.0025;
        let Some(inv) = jjt.try_inverse() else { break };
        let dq = j.transpose() * (inv * err);
        let largest = dq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = if largest > 0.2 { 0.2 / largest } else { 1.0 };
        for i in 0..7 {
            q[i] += dq[i] * scale;
        }
        kinematics::clamp_to_limits(&mut q);
    }
    let (pe, re, q) = best;
    let turned = (face * kinematics::tcp_pose(&q).rotation.inverse()).scaled_axis().dot(&a).abs();
    if pe < 2e-2 && re < 1e-1 && turned <= max_turn {
        return Ok(q);
    }
    Err(format!(
        "{what}: no IK about the bar (position error {pe:.4} m, orientation error {re:.4} rad)"
    ))
}

/// The lowest grasp height above an item's base (m), where the item is tall enough.
const GRIP_CLEARANCE: f64 = 0.035;

/// A straight-line TCP move (min-jerk timed) solved by differential IK at every sample.
fn line(
    seed: &kinematics::JointVector,
    to: &Isometry3<f64>,
    speed: f64,
    label: &'static str,
) -> Result<(Segment, kinematics::JointVector), String> {
    // Every sample to a millimetre where the arm reaches it, else [`follow_ik_near`]: with
    // only follow_ik's 6 mm the hand went along in 6 mm stair-steps up to 6 mm off the line,
    // and the open fingers (5 mm either side of the soup bowl) ran into the item.
    let mut samples = super::skills::line_samples(seed, to, speed, |pose, q| {
        refine_end(pose, q).ok_or(()).or_else(|_| follow_ik_near(pose, q, label))
    })?;
    let mut q = samples.last().copied().unwrap_or(*seed);
    // The end of the line to a millimetre where the arm reaches it (grasps, presses).
    if let (Some(end), Some(last)) = (refine_end(to, &q), samples.last_mut()) {
        q = end;
        *last = q;
    }
    Ok((Segment::Arm { samples, dt: SAMPLE_DT, label }, q))
}

/// `to` to a millimetre and 10 mrad, continued from `q`, where the arm reaches it: a path's
/// samples stop within [`follow_ik`]'s tolerance, 6 mm behind the target (at the tap lever's
/// 0.12 m that is 0.05 rad, its closed threshold).
fn refine_end(to: &Isometry3<f64>, q: &kinematics::JointVector) -> Option<kinematics::JointVector> {
    let fine = kinematics::IkOptions {
        pos_tol: 1e-3,
        rot_tol: 1e-2,
        max_iters: 300,
        restarts: 0,
        ..kinematics::IkOptions::default()
    };
    kinematics::solve_ik(to, q, &fine).ok().map(|s| s.q)
}

/// Compiles a step (household or tabletop skill).
pub fn compile(
    kind: SkillKind,
    entry: Option<&ActionEntry>,
    step: &PlanStep,
    world: &SimWorld,
    p: &SkillParams,
) -> Result<Compiled, String> {
    if matches!(
        kind,
        SkillKind::Pick
            | SkillKind::Place
            | SkillKind::Rotate
            | SkillKind::Inspect
            | SkillKind::Perceive
    ) {
        return super::skills::compile(kind, step, world, p);
    }
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let b = world.binding.as_ref().ok_or("this skill needs the domain's scene binding")?;
    let base = world.base_pose();
    let q0 = world.robot.arm_target();
    let carry = spec.base.carry;
    let mut out = Compiled::default();
    // World pose → arm IK in the mount frame.
    let local = |pose: &Isometry3<f64>| base.inverse() * pose;
    let item_of = || step.args.iter().find_map(|a| b.items.get(a).map(|i| (a.clone(), i.clone())));
    match kind {
        SkillKind::Drive => {
            let (loc, station) = step
                .args
                .iter()
                .rev()
                .find_map(|a| {
                    b.stations.get(a).and_then(|s| s.first()).map(|s| (a.clone(), s.clone()))
                })
                .ok_or_else(|| format!("no argument of {step} is a location with a station"))?;
            let st = spec.station(&station).ok_or("unknown station")?;
            let from = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
            let d = ((st.pose[0] - from[0]).powi(2) + (st.pose[1] - from[1]).powi(2)).sqrt();
            let yaw = super::kitchen::angle_diff(st.pose[2], from[2]).abs();
            let t = (1.875 * d / spec.base.speed).max(1.875 * yaw / spec.base.yaw_rate).max(0.5);
            out.segments.push(joint_move(&q0, &carry, p.joint_speed_fraction, "carry pose"));
            out.segments.push(Segment::Base { from, to: st.pose, duration: t });
            // The arm's reach from the station, checked now (before driving).
            let at = super::kitchen::base_iso(st.pose, spec.base.mount_height);
            for r in &st.reach {
                let target = reach_target(spec, world, r, &st.pose)
                    .ok_or_else(|| format!("station {station}: {r} has no position"))?;
                reach_ik(&(at.inverse() * target), &carry, &format!("reach {r} from {loc}"))?;
            }
            out.notes.push(format!(
                "drive to {loc} ({:.2} m, {:.0}°); reach checked: {}",
                d,
                yaw.to_degrees(),
                if st.reach.is_empty() { "-".to_string() } else { st.reach.join(", ") }
            ));
        }
        SkillKind::Open | SkillKind::Close | SkillKind::Press => {
            let fixture = fixture_of(kind, entry, step, b)?;
            let f = spec.fixture(&fixture).ok_or_else(|| format!("no fixture {fixture}"))?;
            let now = world.fixture_value(&fixture).unwrap_or(0.0);
            let goal = match kind {
                SkillKind::Open => f.open_value,
                SkillKind::Close => 0.0,
                _ => f.open_value,
            };
            if kind == SkillKind::Close && now > f.detent {
                if let Some(leaf) = super::kitchen::leaf(f, now) {
                    return push_shut(&fixture, f, &leaf, now, world, spec, p);
                }
            }
            let bar = super::kitchen::bar_handle(f);
            let turn = if bar { 0.4 } else { 1.0 };
            let hand_at = |v: f64| super::kitchen::follow_pose(f, now, v, turn);
            let grasp = handle_grasp(f, now);
            let approach = grasp.rotation * Vector3::z();
            let raise = if kind == SkillKind::Press { PRESS_RAISE } else { 0.0 };
            let pre = Isometry3::from_parts(
                Translation3::from(
                    grasp.translation.vector - approach * STANDOFF + Vector3::z() * raise,
                ),
                grasp.rotation,
            );
            if kind == SkillKind::Press {
                let mid = super::kitchen::follow_pose(f, now, (now + goal) / 2.0, turn);
                let seed = ik(&local(&mid), &q0, "middle of the path").unwrap_or(q0);
                let q_pre = ik(&local(&pre), &seed, "handle approach")?;
                // Push the button in past its travel with closed fingers, then back off.
                out.segments.push(Segment::Gripper { position: 0.0, duration: p.gripper_time });
                out.segments.push(joint_move(&q0, &q_pre, p.joint_speed_fraction, "to the handle"));
                // The closed fingertips (FINGERTIP beyond the TCP) push the button's face (half
                // its depth before its centre) in by its whole travel and 1 mm (the contact's
                // give): past the appliance's threshold, against its stop.
                let half = f.handle_half.iter().copied().fold(f64::INFINITY, f64::min);
                let depth = -half + f.range[1] + 0.001 - FINGERTIP;
                let pushed = Isometry3::from_parts(
                    Translation3::from(
                        grasp.translation.vector + approach * depth + Vector3::z() * PRESS_RAISE,
                    ),
                    grasp.rotation,
                );
                // In on the button's axis from 8 cm further out: a joint move straight to the
                // pre-pose swept the upright hand past the door's handle bar beside the panel
                // and pulled the door out of its seal (0.085 rad: the press started nothing).
                let far = Isometry3::from_parts(
                    Translation3::from(pre.translation.vector - approach * 0.08),
                    pre.rotation,
                );
                let mut q_in = q_pre;
                if let Ok(q_far) = ik(&local(&far), &q_pre, "in front of the button") {
                    if let Ok((inward, q_l)) = line(&q_far, &local(&pre), 0.1, "to the button") {
                        out.segments[1] =
                            joint_move(&q0, &q_far, p.joint_speed_fraction, "to the button");
                        out.segments.push(inward);
                        q_in = q_l;
                    }
                }
                let (push, q_push) = line(&q_in, &local(&pushed), 0.05, "press")?;
                out.segments.push(push);
                out.segments.push(Segment::Dwell { duration: 0.3 });
                let (back, q_back) = line(&q_push, &local(&pre), 0.1, "release")?;
                out.segments.push(back);
                out.segments.push(joint_move(
                    &q_back,
                    &carry,
                    p.joint_speed_fraction,
                    "carry pose",
                ));
                out.notes.push(format!("pressed {fixture}"));
                return Ok(out);
            }
            // The handle's path, followed by the arm from where the base stands; where the arm
            // alone does not reach it (the oven's handle comes down toward the base as its
            // door opens), base and arm together, the base following a share of the handle's
            // travel in the plane (from the closed handle), back onto its station at the end.
            let station = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
            // A bar handle turns in the fingers: where the hand turning by 0.4 of the door's
            // turn does not reach, the hand may turn about the bar as the arm can (the oven's
            // handle passes the shoulder's height, where the arm reaches a level hand only
            // 0.7 m out or more, a hand pitched up by 0.6 rad from 0.4 m).
            let closed = handle_grasp(f, 0.0).translation.vector;
            let base_at = |share: f64, v: f64| {
                let d = handle_grasp(f, v).translation.vector - closed;
                [station[0] + share * d.x, station[1] + share * d.y, station[2]]
            };
            let iso = |b: [f64; 3]| super::kitchen::base_iso(b, spec.base.mount_height);
            let bar_axis = bar.then(|| vec3(f.axis));
            let mut tried = Vec::new();
            let mut plan = None;
            for (share, middle_out) in HANDLE_FOLLOW {
                match follow_handle(
                    kind,
                    &fixture,
                    f,
                    now,
                    goal,
                    &|v| base_at(share, v),
                    &hand_at,
                    &pre,
                    &grasp,
                    &q0,
                    spec,
                    middle_out.then_some(bar_axis).flatten(),
                    middle_out,
                ) {
                    Ok(found) => {
                        plan = Some((share, found));
                        break;
                    }
                    Err(e) => tried.push(format!("(base {share:.1}) {e}")),
                }
            }
            let (share, (reached, q_pre, grasp, path)) = plan.ok_or_else(|| tried.join("; "))?;
            let b0 = base_at(share, now);
            let b1 = base_at(share, reached);
            let moves = share > 0.0;
            if moves {
                out.segments.push(base_move(spec, station, b0));
            }
            out.segments
                .push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
            out.segments.push(joint_move(&q0, &q_pre, p.joint_speed_fraction, "to the handle"));
            let local0 = |pose: &Isometry3<f64>| iso(b0).inverse() * pose;
            let (inward, q_g) = line(&q_pre, &local0(&grasp), 0.1, "onto the handle")?;
            out.segments.push(inward);
            out.segments.push(Segment::Gripper { position: 0.0, duration: p.gripper_time });
            out.segments.push(Segment::GraspFixture { fixture: fixture.clone() });
            let mut q = path.last().map(|s| s.1).unwrap_or(q_g);
            let mut samples: Vec<kinematics::JointVector> = path.iter().map(|s| s.1).collect();
            if let Some(first) = samples.first_mut() {
                *first = q_g;
            }
            if kind == SkillKind::Close && !moves && reached == goal {
                // The path's end to a millimetre: a closed fixture ends closed, not 6 mm short.
                let end = iso(b1).inverse() * hand_at(goal);
                // Only as a last nudge: a hand turned about a bar is left as it is.
                let near = |fine: &kinematics::JointVector| {
                    fine.iter().zip(&q).all(|(a, b)| (a - b).abs() < 0.05)
                };
                if let (Some(fine), Some(last)) =
                    (refine_end(&end, &q).filter(near), samples.last_mut())
                {
                    q = fine;
                    *last = q;
                }
            }
            if moves {
                let bases = path.iter().map(|s| base_at(share, s.0)).collect();
                out.segments.push(Segment::Reach {
                    bases,
                    samples,
                    dt: SAMPLE_DT,
                    label: "follow the joint",
                });
            } else {
                out.segments.push(Segment::Arm {
                    samples,
                    dt: SAMPLE_DT,
                    label: "follow the joint",
                });
            }
            let local = |pose: &Isometry3<f64>| iso(b1).inverse() * pose;
            let goal = reached;
            out.segments.push(Segment::Dwell { duration: 0.2 });
            out.segments.push(Segment::ReleaseFixture);
            out.segments
                .push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
            // Where the hand ended (the hand may have turned on a bar).
            let end = iso(b1) * kinematics::tcp_pose(&q);
            let out_dir = end.rotation * Vector3::z();
            if let Some(leaf) = super::kitchen::leaf(f, goal) {
                // A door opened wide leaves the hand on its far face. The base steps back and
                // toward the hinge (the open fingers slide straight off the bar); from there
                // the hand goes round the door's free edge to the side the arm folds to, the
                // arm folds, and the base steps back onto its station.
                let aside = side_step(b1, &leaf.hinge);
                let base2 = super::kitchen::base_iso(aside, spec.base.mount_height);
                let local2 = |pose: &Isometry3<f64>| base2.inverse() * pose;
                out.segments.push(base_move(spec, b1, aside));
                let hand = base2 * kinematics::tcp_pose(&q);
                let carry_at = base2 * kinematics::tcp_pose(&carry);
                let (segs, q_r) = round_the_edge(
                    &leaf,
                    &q,
                    &hand,
                    &carry_at.translation.vector,
                    hand.rotation,
                    &local2,
                )?;
                out.segments.extend(segs);
                out.segments.push(joint_move(&q_r, &carry, p.joint_speed_fraction, "carry pose"));
                out.segments.push(base_move(spec, aside, station));
                out.notes.push(format!(
                    "{fixture}: {now:.2} → {goal:.2} rad; the hand went round the door's edge"
                ));
                return Ok(out);
            }
            // Back out along the hand's own approach axis, so the open fingers slide off the bar.
            let mut off = Err(String::new());
            for by in [STANDOFF, 0.06, 0.03] {
                let back = Isometry3::from_parts(
                    Translation3::from(end.translation.vector - out_dir * by),
                    end.rotation,
                );
                off = line(&q, &local(&back), 0.1, "off the handle").map(|l| (l, back));
                if off.is_ok() {
                    break;
                }
            }
            let ((retreat, q_back), back) = off?;
            out.segments.push(retreat);
            // Then straight back toward the base, clear of the fixture's travel (as far as
            // the arm reaches of 25 cm).
            let mut q_clear = q_back;
            for by in [0.25, 0.15, 0.08] {
                let clear = Isometry3::from_parts(
                    Translation3::from(back.translation.vector - facing(world) * by),
                    back.rotation,
                );
                if let Ok((away, q_c)) = line(&q_back, &local(&clear), 0.15, "clear of the fixture")
                {
                    out.segments.push(away);
                    q_clear = q_c;
                    break;
                }
            }
            out.segments.push(joint_move(&q_clear, &carry, p.joint_speed_fraction, "carry pose"));
            if moves {
                out.segments.push(base_move(spec, b1, station));
            }
            out.notes.push(format!(
                "{fixture}: {:.2} → {:.2} {}{}",
                now,
                goal,
                if f.joint == JointKind::Revolute { "rad" } else { "m" },
                if moves {
                    format!(", the base following {share:.1} of the handle's travel")
                } else {
                    String::new()
                }
            ));
        }
        SkillKind::PickItem | SkillKind::MountTool => {
            let (obj, item) =
                item_of().ok_or_else(|| format!("no argument of {step} is an item"))?;
            if world.attached.is_some() && kind == SkillKind::PickItem {
                return Err("the fingers already hold something".into());
            }
            let c = world.cube_pose(&item).ok_or("item has no body")?.translation.vector;
            let picked = stepping_in(world, &c, |b| pick_from(world, kind, &obj, &item, b, p))?;
            out.segments.extend(picked.segments);
            out.notes.extend(picked.notes);
        }
        SkillKind::PlaceItem | SkillKind::PutIn => {
            let (obj, item) =
                item_of().ok_or_else(|| format!("no argument of {step} is an item"))?;
            let (floor, slots) = place_slots(kind, step, spec, b)?;
            let slot = free_slot(world, &item, &slots).ok_or("no free place to put it")?;
            let placed = place_at(world, &item, floor, slot, p)?;
            out.segments.extend(placed.segments);
            out.notes.push(format!("{obj} put at ({:.2}, {:.2})", slot[0], slot[1]));
        }
        SkillKind::OpenBottle => {
            let (obj, item) =
                item_of().ok_or_else(|| format!("no argument of {step} is an item"))?;
            let tool = world.kitchen.as_ref().and_then(|k| k.tool.clone());
            if tool.is_none() {
                return Err("no opener on the tool mount".into());
            }
            if world.attached.as_ref().map(|a| a.cube.as_str()) != Some(item.as_str()) {
                return Err(format!("{obj} is not in the fingers"));
            }
            // Tilt the wrist so the mounted opener's head meets the cap, lever, come back.
            let mut tilted = carry;
            tilted[6] = (carry[6] - 0.8).max(kinematics::Q_MIN[6]);
            out.segments.push(joint_move(&q0, &tilted, p.joint_speed_fraction, "opener to cap"));
            out.segments.push(Segment::Dwell { duration: 0.5 });
            out.segments.push(Segment::Uncap { item: item.clone() });
            out.segments.push(joint_move(&tilted, &carry, p.joint_speed_fraction, "carry pose"));
            out.notes.push(format!("{obj}: cap levered off"));
        }
        SkillKind::Fill => {
            let (obj, item) =
                item_of().ok_or_else(|| format!("no argument of {step} is an item"))?;
            let tap = step
                .args
                .iter()
                .find_map(|a| b.part(a, "tap"))
                .and_then(|t| spec.tap(t))
                .ok_or_else(|| format!("no argument of {step} is a tap"))?;
            let it = spec.item(&item).ok_or("unknown item")?;
            if world.attached.as_ref().map(|a| a.cube.as_str()) != Some(item.as_str()) {
                return Err(format!("{obj} is not in the fingers"));
            }
            let offset = world
                .cube_pose(&item)
                .map(|cp| cp.translation.vector - world.tcp_pose().translation.vector)
                .unwrap_or_else(Vector3::zeros);
            let spout = vec3(tap.spout);
            let centre = Vector3::new(spout.x, spout.y, spout.z - 0.04 - it.height / 2.0);
            let rot = world.tcp_pose().rotation;
            let under = Isometry3::from_parts(Translation3::from(centre - offset), rot);
            let q_u = ik(&local(&under), &q0, "under the spout")?;
            out.segments.push(joint_move(&q0, &q_u, p.joint_speed_fraction, "under the spout"));
            let need = it.capacity_l.unwrap_or(0.0) / tap.flow_lps.max(1e-6);
            out.segments.push(Segment::Dwell { duration: need + 0.5 });
            out.segments.push(joint_move(&q_u, &carry, p.joint_speed_fraction, "carry pose"));
            out.notes.push(format!("{obj} under {} for {:.1} s", tap.name, need + 0.5));
        }
        SkillKind::Wait => {
            let max = entry.and_then(|e| e.duration()).unwrap_or(30.0);
            let cycled = |a: &str| {
                spec.appliance(a).map(|x| x.kind == super::kitchen::ApplianceKind::Microwave)
            };
            match step
                .args
                .iter()
                .find_map(|a| b.part(a, "appliance"))
                .filter(|a| cycled(a) == Some(true))
            {
                Some(a) => {
                    out.segments.push(Segment::WaitAppliance { appliance: a.to_string(), max })
                }
                None => out.segments.push(Segment::Dwell { duration: max }),
            }
        }
        _ => return Err(format!("{kind:?} is not a household skill")),
    }
    Ok(out)
}

/// How far the hand may turn about a bar handle away from square to the door's face (rad):
/// the finger pads stay on the bar and the hand's body off the face.
const BAR_TURN: f64 = 1.2;

/// How a handle's path is followed, tried in order: the share of the handle's travel (in the
/// plane) the base follows, and whether the arm's branch is found from the path's middle
/// (else from the grasp forward). The arm alone first, then base and arm together.
const HANDLE_FOLLOW: [(f64, bool); 5] =
    [(0.0, false), (0.0, true), (0.5, true), (0.8, true), (1.0, true)];

/// The arm's configurations along a handle's path from `now` to `goal` (every 10 ms, min-jerk
/// timed) with the base at `base_at(v)` for joint value `v` (differential IK, no restarts
/// mid-path), from the grasp forward or from the path's middle both ways (`middle_out`, several
/// seeds of the arm's branch; the hand free to turn about a bar handle's axis `free_about`,
/// the grasp then as the path's first sample holds the bar). An opening whose path leaves the
/// reach past 60% of the way stops there. Returns the value reached, the pre-grasp
/// configuration, the grasp (world) and the samples with their joint values.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn follow_handle(
    kind: SkillKind,
    fixture: &str,
    f: &super::kitchen::FixtureSpec,
    now: f64,
    goal: f64,
    base_at: &dyn Fn(f64) -> [f64; 3],
    hand_at: &dyn Fn(f64) -> Isometry3<f64>,
    pre: &Isometry3<f64>,
    grasp: &Isometry3<f64>,
    q0: &kinematics::JointVector,
    spec: &KitchenSpec,
    free_about: Option<Vector3<f64>>,
    middle_out: bool,
) -> Result<
    (f64, kinematics::JointVector, Isometry3<f64>, Vec<(f64, kinematics::JointVector)>),
    String,
> {
    let iso = |b: [f64; 3]| super::kitchen::base_iso(b, spec.base.mount_height);
    let local_at = |v: f64, pose: &Isometry3<f64>| iso(base_at(v)).inverse() * pose;
    let span = (goal - now).abs();
    let speed = match f.joint {
        JointKind::Revolute => 0.6,
        JointKind::Prismatic => 0.15,
    };
    let t = (1.875 * span / speed).max(0.5);
    let n = (t / SAMPLE_DT).ceil() as usize;
    let v_k = |k: usize| now + (goal - now) * min_jerk(k as f64 / n as f64);
    let follow = |k: usize, q: &kinematics::JointVector| {
        let v = v_k(k);
        let what = format!("follow {fixture} at {v:.2}");
        match free_about {
            Some(a) => {
                let a = iso(base_at(v)).rotation.inverse() * a;
                let face = local_at(v, &handle_grasp(f, v)).rotation;
                follow_ik_about(&local_at(v, &hand_at(v)), &a, &face, BAR_TURN, q, &what)
            }
            None => follow_ik_near(&local_at(v, &hand_at(v)), q, &what),
        }
    };
    // Opening: past 60% of the way the arm may stop where its reach ends (the door stays
    // there, opened); short of it, the step fails.
    let may_stop = |k: usize| kind == SkillKind::Open && (v_k(k) - now).abs() >= 0.6 * span;
    if !middle_out {
        // From the grasp forward, the approach seeded by a solution for the path's middle.
        let mid = v_k(n / 2);
        let seed = ik(&local_at(mid, &hand_at(mid)), q0, "middle of the path").unwrap_or(*q0);
        let q_pre = ik(&local_at(now, pre), &seed, "handle approach")?;
        // From where the straight line onto the handle ends (refined to a millimetre).
        let (_, mut q) = line(&q_pre, &local_at(now, grasp), 0.1, "onto the handle")?;
        let mut path = vec![(now, q)];
        for k in 1..=n {
            match follow(k, &q) {
                Ok(next) => q = next,
                Err(_) if may_stop(k) => break,
                Err(e) => return Err(e),
            }
            path.push((v_k(k), q));
        }
        return Ok((path.last().map(|s| s.0).unwrap_or(now), q_pre, *grasp, path));
    }
    // The arm's branch: from a solution for the middle of the path (seeded from the arm's
    // configuration, then from the carry pose turned at the shoulder), followed both ways;
    // the first branch that covers the path from the grasp (to 60% of an opening) is taken.
    let mut last = String::from("no branch");
    let mut seeds = vec![*q0];
    for j1 in [0.0, -0.6, 0.6] {
        let mut s = spec.base.carry;
        s[0] += j1;
        seeds.push(s);
    }
    let k_mid = n / 2;
    for seed in seeds {
        let target = local_at(v_k(k_mid), &hand_at(v_k(k_mid)));
        let seed = ik(&target, &seed, "middle of the path").unwrap_or(seed);
        let Ok(mid) = follow(k_mid, &seed) else {
            continue;
        };
        let mut samples = vec![mid; n + 1];
        let mut ok = true;
        for k in (0..k_mid).rev() {
            match follow(k, &samples[k + 1]) {
                Ok(q) => samples[k] = q,
                Err(e) => {
                    last = e;
                    ok = false;
                    break;
                }
            }
        }
        if !ok {
            continue;
        }
        let mut end = n;
        for k in k_mid + 1..=n {
            match follow(k, &samples[k - 1]) {
                Ok(q) => samples[k] = q,
                Err(_) if may_stop(k - 1) => {
                    end = k - 1;
                    break;
                }
                Err(e) => {
                    last = e;
                    ok = false;
                    break;
                }
            }
        }
        if !ok || (end < n && !may_stop(end)) {
            continue;
        }
        // The grasp as the path's first sample holds the bar, approached along its own axis.
        let grasp = iso(base_at(now)) * kinematics::tcp_pose(&samples[0]);
        let approach = grasp.rotation * Vector3::z();
        let Some(q_pre) = [STANDOFF, 0.06].iter().find_map(|by| {
            let pre = Isometry3::from_parts(
                Translation3::from(grasp.translation.vector - approach * *by),
                grasp.rotation,
            );
            follow_ik_near(&local_at(now, &pre), &samples[0], "handle approach").ok()
        }) else {
            last = "handle approach: no IK from the path's branch".into();
            continue;
        };
        let path = (0..=end).map(|k| (v_k(k), samples[k])).collect();
        return Ok((v_k(end), q_pre, grasp, path));
    }
    Err(last)
}

/// Picks `item` (the step's object `obj`) from the base standing at `base`: the hand in front
/// of it, in (through the opening of a volume, [`into_volume`]), the fingers closed, lifted,
/// back out, into the carry pose; or, for the tool mount, clipped on and back.
fn pick_from(
    world: &SimWorld,
    kind: SkillKind,
    obj: &str,
    item: &str,
    base: [f64; 3],
    p: &SkillParams,
) -> Result<Compiled, String> {
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let base_at = super::kitchen::base_iso(base, spec.base.mount_height);
    let local = |pose: &Isometry3<f64>| base_at.inverse() * pose;
    let q0 = world.robot.arm_target();
    let carry = spec.base.carry;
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
    let at = Vector3::new(c.x, c.y, grip_z);
    let rot = looking(&dir);
    let grasp = Isometry3::from_parts(Translation3::from(at), rot);
    // The pre-grasp 5 cm further out than the standoff, so the joint move there keeps
    // the fingers clear of a shelf's or cupboard's front edge.
    let pre =
        Isometry3::from_parts(Translation3::from(at - dir * (STANDOFF + it.radius + 0.05)), rot);
    let q_pre = ik(&local(&pre), &q0, "pre-grasp")?;
    out.segments.push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
    let (staging, q_pre) = into_volume(world, &base_at, &at, &pre, &q0, &q_pre, p)?;
    out.segments.extend(staging);
    let (inward, q_g) = line(&q_pre, &local(&grasp), 0.1, "to the item")?;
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
    let back =
        Isometry3::from_parts(Translation3::from(at + Vector3::z() * lift_by - dir * by), rot);
    if kind == SkillKind::MountTool {
        out.segments.push(Segment::Dwell { duration: 0.3 });
        out.segments.push(Segment::MountTool { item: item.to_string() });
        let (retreat, q_b) = line(&q_g, &local(&back), 0.1, "back")?;
        out.segments.push(retreat);
        out.segments.push(joint_move(&q_b, &carry, p.joint_speed_fraction, "carry pose"));
        out.notes.push(format!("{obj} clipped onto the tool mount"));
        return Ok(out);
    }
    out.segments.push(Segment::Gripper { position: p.finger_closed, duration: p.gripper_time });
    out.segments.push(Segment::Attach { cube: item.to_string() });
    let (up, q_up) = line(&q_g, &local(&lifted), 0.05, "lift")?;
    out.segments.push(up);
    let short = Isometry3::from_parts(
        Translation3::from(at + Vector3::z() * lift_by - dir * (STANDOFF + 0.1)),
        rot,
    );
    let (retreat, q_b) = line(&q_up, &local(&back), 0.1, "back out")
        .or_else(|_| line(&q_up, &local(&short), 0.1, "back out"))?;
    out.segments.push(retreat);
    out.segments.push(joint_move(&q_b, &carry, p.joint_speed_fraction, "carry pose"));
    Ok(out)
}

/// Puts the held `item` down at `slot` (x, y) on a floor at height `floor` ([`place_from`]
/// the base's pose, or stepped in toward a volume's opening, [`stepping_in`]).
fn place_at(
    world: &SimWorld,
    item: &str,
    floor: f64,
    slot: [f64; 2],
    p: &SkillParams,
) -> Result<Compiled, String> {
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let it = spec.item(item).ok_or("unknown item")?;
    let centre = Vector3::new(slot[0], slot[1], floor + it.height / 2.0);
    stepping_in(world, &centre, |b| place_from(world, b, item, floor, slot, p))
}

/// Puts the held `item` down at `slot` (x, y) on a floor at height `floor` from the base
/// standing at `base`: in from the base's side, down, open, back out, into the carry pose.
fn place_from(
    world: &SimWorld,
    base: [f64; 3],
    item: &str,
    floor: f64,
    slot: [f64; 2],
    p: &SkillParams,
) -> Result<Compiled, String> {
    let spec = world.scene.kitchen.as_ref().ok_or("this skill needs a kitchen scene")?;
    let it = spec.item(item).ok_or("unknown item")?;
    let base = super::kitchen::base_iso(base, spec.base.mount_height);
    let local = |pose: &Isometry3<f64>| base.inverse() * pose;
    let q0 = world.robot.arm_target();
    let carry = spec.base.carry;
    let mut out = Compiled::default();
    let dir = facing(world);
    let rot = looking(&dir);
    // Where the held item sits off the TCP once the hand is turned to `rot`: the attach is
    // rigid in the hand's frame (held in the carry pose, hand down, the bowl is 2.3 cm below
    // the TCP; put down with the hand level, 2.3 cm ahead of it).
    let tcp = world.tcp_pose();
    let offset = world
        .cube_pose(item)
        .filter(|_| world.attached.is_some())
        .map(|cp| rot * (tcp.rotation.inverse() * (cp.translation.vector - tcp.translation.vector)))
        .unwrap_or_else(Vector3::zeros);
    let centre = Vector3::new(slot[0], slot[1], floor + it.height / 2.0 + 0.005);
    let at = centre - offset;
    let above = at + Vector3::z() * 0.03;
    let pre = Isometry3::from_parts(Translation3::from(above - dir * 0.15), rot);
    let q_pre = ik(&local(&pre), &q0, "approach")?;
    let (staging, q_pre) = into_volume(world, &base, &centre, &pre, &q0, &q_pre, p)?;
    out.segments.extend(staging);
    let (inward, q_in) =
        line(&q_pre, &local(&Isometry3::from_parts(Translation3::from(above), rot)), 0.1, "in")?;
    out.segments.push(inward);
    let (down, q_d) =
        line(&q_in, &local(&Isometry3::from_parts(Translation3::from(at), rot)), 0.05, "down")?;
    out.segments.push(down);
    out.segments.push(Segment::Release);
    out.segments.push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
    // Back out 0.22 m, from a surface as far as the arm reaches.
    let backs: &[f64] = if in_a_volume(world, &centre) {
        &[STANDOFF + 0.12]
    } else {
        &[STANDOFF + 0.12, 0.12, 0.06]
    };
    let mut out_of_way = Err(String::new());
    for by in backs {
        let back = Isometry3::from_parts(Translation3::from(at - dir * *by), rot);
        out_of_way = line(&q_d, &local(&back), 0.1, "back out");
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
/// appliance's walls. Returns the segments and the configuration at the pre-pose.
#[allow(clippy::too_many_arguments)]
fn into_volume(
    world: &SimWorld,
    base: &Isometry3<f64>,
    at: &Vector3<f64>,
    pre: &Isometry3<f64>,
    q0: &kinematics::JointVector,
    q_pre: &kinematics::JointVector,
    p: &SkillParams,
) -> Result<(Vec<Segment>, kinematics::JointVector), String> {
    let direct = || (vec![joint_move(q0, q_pre, p.joint_speed_fraction, "pre-pose")], *q_pre);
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
    let (inward, q_in) = line(&q_stage, &local(pre), 0.1, "through the opening")?;
    Ok((
        vec![joint_move(q0, &q_stage, p.joint_speed_fraction, "in front of the opening"), inward],
        q_in,
    ))
}

/// Whether `at` is inside one of the scene's volumes (an appliance, the cupboard).
fn in_a_volume(world: &SimWorld, at: &Vector3<f64>) -> bool {
    in_a_volume_by(world, at, 0.0)
}

/// Whether `at` is inside one of the scene's volumes grown by `margin` in the plane.
fn in_a_volume_by(world: &SimWorld, at: &Vector3<f64>, margin: f64) -> bool {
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
const STEP_IN: [f64; 3] = [0.04, 0.08, 0.12];

/// A pick or a place at `at`, compiled by `build` for a base pose: from where the base stands;
/// where that fails (the arm's reach) and `at` is inside a volume, from the first pose
/// [`STEP_IN`] ahead along the base's heading that `build` compiles for, the base stepping in
/// (the arm as it is) before and back onto its pose (the arm in its carry pose) after.
fn stepping_in(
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
            !(now > f.detent && super::kitchen::leaf(f, now).is_some())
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
    let handles: Vec<Vector3<f64>> = spec
        .fixtures
        .iter()
        .map(|f| handle_grasp(f, world.fixture_value(&f.name).unwrap_or(0.0)).translation.vector)
        .collect();
    let mut spots: Vec<(f64, f64, [f64; 2], &str)> = spec
        .surfaces
        .iter()
        .flat_map(|s| s.slots.iter().map(move |slot| (s, *slot)))
        .filter(|(s, slot)| {
            handles.iter().all(|h| (h - Vector3::new(slot[0], slot[1], s.height)).norm() > 0.2)
                && (slot[0] - base[0]).hypot(slot[1] - base[1]) < 0.75
        })
        .filter(|(_, slot)| free_slot(world, item, &[*slot]).is_some())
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

/// Picks `item` (set down by [`set_down`]) up again.
pub fn pick_back(world: &SimWorld, item: &str, p: &SkillParams) -> Result<Compiled, String> {
    let b = world.binding.as_ref().ok_or("this skill needs the domain's scene binding")?;
    let obj = b
        .items
        .iter()
        .find(|(_, i)| i.as_str() == item)
        .map(|(o, _)| o.clone())
        .ok_or_else(|| format!("{item} is not bound to an object"))?;
    let mut c = compile(SkillKind::PickItem, None, &PlanStep::new("pick-up", [obj]), world, p)?;
    c.notes.push(format!("{item} picked up again"));
    Ok(c)
}

/// The fixture an open/close/press step works on: the entry's `fixture`, or the first argument
/// with the entry's part (`door` by default, `button` for a press).
fn fixture_of(
    kind: SkillKind,
    entry: Option<&ActionEntry>,
    step: &PlanStep,
    b: &super::binding::Binding,
) -> Result<String, String> {
    if let Some(f) = entry.and_then(|e| e.fixture()) {
        return Ok(f.to_string());
    }
    let role = entry.and_then(|e| e.part()).unwrap_or(match kind {
        SkillKind::Press => "button",
        _ => "door",
    });
    step.args
        .iter()
        .find_map(|a| b.part(a, role).map(str::to_string))
        .ok_or_else(|| format!("no argument of {step} has a {role}"))
}

/// Where a place/put-in step puts the item: the floor height and the slots of the last
/// argument's volume (put-in) or surface (place).
fn place_slots(
    kind: SkillKind,
    step: &PlanStep,
    spec: &KitchenSpec,
    b: &super::binding::Binding,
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
const EDGE_MARGIN: f64 = 0.06;

/// Where items go on a surface: its slots, then its row of slots continued at the row's
/// spacing on both ends (the nearer ends first) as far as the surface's extent reaches,
/// [`EDGE_MARGIN`] in from its edges. A table holds more than its named places: with the
/// dining table's three taken by the cup, the plate and the opener, the glass goes 0.15 m
/// beyond the plate, on the same line.
fn surface_places(s: &super::kitchen::SurfaceSpec) -> Vec<[f64; 2]> {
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

/// The point (world) a manipulation step works at: the handle, the item, the free slot, the
/// spout. None for skills that do not reach (drive, wait, the bottle opener).
fn work_point(
    kind: SkillKind,
    entry: Option<&ActionEntry>,
    step: &PlanStep,
    world: &SimWorld,
    spec: &KitchenSpec,
    b: &super::binding::Binding,
) -> Option<Vector3<f64>> {
    let item = || step.args.iter().find_map(|a| b.items.get(a).cloned());
    match kind {
        SkillKind::Open | SkillKind::Close | SkillKind::Press => {
            let name = fixture_of(kind, entry, step, b).ok()?;
            let f = spec.fixture(&name)?;
            Some(handle_grasp(f, world.fixture_value(&name).unwrap_or(0.0)).translation.vector)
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
    use super::kitchen::{AT_LOCATION, ON_STATION};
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
    let here = |s: &super::kitchen::StationSpec| ON_STATION.holds(&state.base, &s.pose);
    let at = work_point(kind, entry, step, world, spec, b)?;
    let dist = |s: &&super::kitchen::StationSpec| (s.pose[0] - at.x).hypot(s.pose[1] - at.y);
    let best = stations.iter().min_by(|a, c| dist(a).total_cmp(&dist(c)))?;
    if here(best) {
        return None;
    }
    let from = state.base;
    let d = (best.pose[0] - from[0]).hypot(best.pose[1] - from[1]);
    let yaw = super::kitchen::angle_diff(best.pose[2], from[2]).abs();
    let t = (1.875 * d / spec.base.speed).max(1.875 * yaw / spec.base.yaw_rate).max(0.5);
    let q0 = world.robot.arm_target();
    let mut segments =
        vec![joint_move(&q0, &spec.base.carry, p.joint_speed_fraction, "carry pose")];
    let mut notes = vec![format!("at {loc}: to the work pose {} ({d:.2} m)", best.name)];
    let back = leaf_clearance(world, spec, from, best.pose);
    if back > 0.0 {
        // Back, across, in: the carried hand and what it holds pass in front of an open
        // door's leaf instead of through it.
        let (c, sn) = (from[2].cos(), from[2].sin());
        let off = |b: [f64; 3]| [b[0] - back * c, b[1] - back * sn, b[2]];
        let (a, z) = (off(from), off(best.pose));
        segments.extend([
            base_move(spec, from, a),
            base_move(spec, a, z),
            base_move(spec, z, best.pose),
        ]);
        notes.push(format!("backed off {back:.2} m to pass an open door"));
    } else {
        segments.push(Segment::Base { from, to: best.pose, duration: t });
    }
    Some(Compiled { segments, notes })
}

/// How far the base must back off (along its heading) for a sideways move from `from` to
/// `to` with the arm in its carry pose to pass in front of every open door's leaf: the leaf's
/// points within the sweep of the hand (what it holds included, 0.15 m either side of the
/// path) must stay 0.15 m ahead of the carried hand. 0 when no leaf is in the way.
fn leaf_clearance(world: &SimWorld, spec: &KitchenSpec, from: [f64; 3], to: [f64; 3]) -> f64 {
    const MARGIN: f64 = 0.15;
    let ahead = kinematics::tcp_pose(&spec.base.carry).translation.vector.x;
    let h = Vector3::new(from[2].cos(), from[2].sin(), 0.0);
    let side = Vector3::new(-h.y, h.x, 0.0);
    let p0 = Vector3::new(from[0], from[1], 0.0);
    let (s0, s1) = {
        let s = Vector3::new(to[0], to[1], 0.0) - p0;
        (0.0f64.min(s.dot(&side)), 0.0f64.max(s.dot(&side)))
    };
    let mut back: f64 = 0.0;
    for f in &spec.fixtures {
        let value = world.fixture_value(&f.name).unwrap_or(0.0);
        if value <= f.detent.max(0.05) {
            continue;
        }
        let Some(leaf) = super::kitchen::leaf(f, value) else { continue };
        for k in 0..=20 {
            let r = leaf.radius * k as f64 / 20.0;
            for t in [0.0, leaf.face] {
                let q = leaf.hinge + leaf.u * r + leaf.n * t - p0;
                let (a, l) = (q.dot(&h), q.dot(&side));
                if l > s0 - MARGIN && l < s1 + MARGIN && a > 0.0 {
                    back = back.max(ahead + MARGIN - a);
                }
            }
        }
    }
    back
}

/// How far the hand's centre line keeps from a door leaf's faces and its free edge while it
/// goes round it (m): half the hand's 0.2 m width and a margin.
const LEAF_CLEAR: f64 = 0.13;

/// The waypoints (world) that take the hand from `from` to `to` round the free edge of a
/// door `leaf` when `to` is on the leaf's other side: out beyond the edge on this side, then
/// beyond the edge on the other side. Empty when both are on the same side, or the straight
/// way already passes beyond the edge.
fn edge_waypoints(
    leaf: &super::kitchen::Leaf,
    from: &Vector3<f64>,
    to: &Vector3<f64>,
) -> Vec<Vector3<f64>> {
    let mid = leaf.face / 2.0;
    let (s0, t0, w0) = leaf.coords(from);
    let (s1, t1, _) = leaf.coords(to);
    let edge = leaf.radius + LEAF_CLEAR;
    let crossing = if (t0 - mid) * (t1 - mid) < 0.0 {
        Some(s0 + (s1 - s0) * (mid - t0) / (t1 - t0))
    } else {
        None
    };
    match crossing {
        Some(s) if s > -LEAF_CLEAR && s < edge => {}
        _ => return Vec::new(),
    }
    // Off the far face keep at least the clearance. On the near side, leaving, go just clear
    // of the leaf (the arm's reach is short close to the base); arriving, stay as far out as
    // the goal is, so the last leg (a joint move) does not sweep back across the leaf.
    let far = |t: f64| t.max(leaf.face + LEAF_CLEAR);
    let a = leaf.point(edge.max(s0), if t0 > mid { far(t0) } else { -LEAF_CLEAR }, w0);
    let b = leaf.point(edge, if t1 > mid { far(t1) } else { t1.min(-LEAF_CLEAR) }, w0);
    vec![a, b]
}

/// Cartesian moves through [`edge_waypoints`] from the hand at `pose` (configuration `q`),
/// turning the hand to `rot`.
fn round_the_edge(
    leaf: &super::kitchen::Leaf,
    q: &kinematics::JointVector,
    pose: &Isometry3<f64>,
    to: &Vector3<f64>,
    rot: UnitQuaternion<f64>,
    local: &dyn Fn(&Isometry3<f64>) -> Isometry3<f64>,
) -> Result<(Vec<Segment>, kinematics::JointVector), String> {
    let mut segs = Vec::new();
    let mut q = *q;
    let points = edge_waypoints(leaf, &pose.translation.vector, to);
    for (p, label) in points.into_iter().zip(["out past the door's edge", "round the door's edge"])
    {
        let target = Isometry3::from_parts(Translation3::from(p), rot);
        let (seg, q_n) = line(&q, &local(&target), 0.15, label)?;
        segs.push(seg);
        q = q_n;
    }
    Ok((segs, q))
}

/// Where the base steps to make room beside a door: 0.25 m back from `station` and 0.2 m
/// sideways toward the door's hinge.
fn side_step(station: [f64; 3], hinge: &Vector3<f64>) -> [f64; 3] {
    let (c, sn) = (station[2].cos(), station[2].sin());
    let right = Vector3::new(sn, -c, 0.0);
    let to_hinge = Vector3::new(hinge.x - station[0], hinge.y - station[1], 0.0);
    let side = if to_hinge.dot(&right) >= 0.0 { 1.0 } else { -1.0 };
    [
        station[0] - 0.25 * c + 0.2 * side * right.x,
        station[1] - 0.25 * sn + 0.2 * side * right.y,
        station[2],
    ]
}

/// A base move (min-jerk, at the base's speed).
fn base_move(spec: &KitchenSpec, from: [f64; 3], to: [f64; 3]) -> Segment {
    let d = ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2)).sqrt();
    let yaw = super::kitchen::angle_diff(to[2], from[2]).abs();
    let t = (1.875 * d / spec.base.speed).max(1.875 * yaw / spec.base.yaw_rate).max(0.5);
    Segment::Base { from, to, duration: t }
}

/// Closes a hinged door by pushing its outer face with the side of the hand, whatever the
/// fingers hold: the base steps aside, the hand goes round the free edge to the door's far
/// face and sweeps the arc back to just inside the seal's detent (which pulls the door shut)
/// while the base steps back onto its station; then it backs off and folds. The door moves
/// only by the hand's contact. Where one arm branch does not cover the sweep, it is done in
/// strokes, the hand set back on the face in between.
fn push_shut(
    fixture: &str,
    f: &super::kitchen::FixtureSpec,
    leaf: &super::kitchen::Leaf,
    now: f64,
    world: &SimWorld,
    spec: &KitchenSpec,
    p: &SkillParams,
) -> Result<Compiled, String> {
    let mut out = Compiled::default();
    let q0 = world.robot.arm_target();
    let carry = spec.base.carry;
    let station = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
    let aside = side_step(station, &leaf.hinge);
    out.segments.push(joint_move(&q0, &carry, p.joint_speed_fraction, "carry pose"));
    out.segments.push(base_move(spec, station, aside));
    let iso = |b: [f64; 3]| super::kitchen::base_iso(b, spec.base.mount_height);
    let end = (f.detent * 0.4).max(0.0);
    // The base's progress from the side step back onto the station follows the door's.
    let base_for = |v: f64| {
        let s = ((now - v) / (now - end).max(1e-9)).clamp(0.0, 1.0);
        [
            aside[0] + (station[0] - aside[0]) * s,
            aside[1] + (station[1] - aside[1]) * s,
            aside[2] + super::kitchen::angle_diff(station[2], aside[2]) * s,
        ]
    };
    // Where the hand pushes: 60 % of the way to the free edge (clear of the handle bar), the
    // side of the hand (half its 0.2 m width) on the face, at the handle's height; the side
    // stays parallel to the face. The hand is symmetric under a half turn about its approach
    // axis, so either roll will do.
    let (_, _, w) = leaf.coords(&handle_grasp(f, now).translation.vector);
    let r = leaf.radius * 0.6;
    let contact = leaf.face + 0.1 - 0.004;
    let axis = Unit::new_normalize(leaf.axis);
    let pose_at = |v: f64, t: f64, roll: f64| {
        let turn = UnitQuaternion::from_axis_angle(&axis, v - now);
        let (u, n) = (turn * leaf.u, turn * leaf.n);
        let at = leaf.hinge + u * r + n * t + leaf.axis * w;
        let rot = looking(&(-u)) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
        Isometry3::from_parts(Translation3::from(at), rot)
    };
    // One stroke from `v0` to `v1`, whole-body, with IK against the moving base at every
    // sample: the arm's branch is chosen for the stroke's middle and followed from there both
    // ways, for the first roll and seed that cover it.
    let stroke = |v0: f64, v1: f64| -> Result<(Vec<kinematics::JointVector>, f64), String> {
        let t = (1.875 * (v0 - v1).abs() / 0.6).max(0.5);
        let n = (t / SAMPLE_DT).ceil() as usize;
        let v_k = |k: usize| v0 + (v1 - v0) * min_jerk(k as f64 / n as f64);
        let k_mid = n / 2;
        let mut last = String::new();
        for roll in [0.0, std::f64::consts::PI] {
            let target =
                |k: usize| iso(base_for(v_k(k))).inverse() * pose_at(v_k(k), contact, roll);
            for j1 in [0.0, -0.8, 0.8] {
                let mut seed = carry;
                seed[0] += j1;
                let Ok(mid) = ik(&target(k_mid), &seed, "middle of the push") else { continue };
                let mut samples = vec![mid; n + 1];
                let order =
                    (0..k_mid).rev().map(|k| (k, k + 1)).chain((k_mid + 1..=n).map(|k| (k, k - 1)));
                let mut ok = true;
                for (k, from) in order {
                    match follow_ik(
                        &target(k),
                        &samples[from],
                        &format!("push {fixture} at {:.2}", v_k(k)),
                    ) {
                        Ok(q) => samples[k] = q,
                        Err(e) => {
                            last = e;
                            ok = false;
                            break;
                        }
                    }
                }
                if ok {
                    return Ok((samples, roll));
                }
            }
        }
        Err(last)
    };
    let mut parts = None;
    let mut errors = Vec::new();
    for count in 1..=4 {
        let cuts: Vec<f64> =
            (0..=count).map(|i| now + (end - now) * i as f64 / count as f64).collect();
        match cuts
            .windows(2)
            .map(|c| stroke(c[0], c[1]).map(|s| (c[0], c[1], s)))
            .collect::<Result<Vec<_>, _>>()
        {
            Ok(v) => {
                parts = Some(v);
                break;
            }
            Err(e) => errors.push(e),
        }
    }
    let parts =
        parts.ok_or_else(|| format!("{fixture}: no reachable push ({})", errors.join("; ")))?;
    let mut q = carry;
    let mut roll_end = 0.0;
    for (i, (v0, v1, (samples, roll))) in parts.iter().enumerate() {
        let n = samples.len() - 1;
        let bases: Vec<[f64; 3]> =
            (0..=n).map(|k| base_for(v0 + (v1 - v0) * min_jerk(k as f64 / n as f64))).collect();
        let b0 = iso(bases[0]);
        let set_back = pose_at(*v0, contact + 0.05, *roll);
        let q_back = ik(&(b0.inverse() * set_back), &samples[0], "to the door's far face")?;
        if i == 0 {
            let carry_at = b0 * kinematics::tcp_pose(&carry);
            let mut q_prev = carry;
            for p_w in
                edge_waypoints(leaf, &carry_at.translation.vector, &set_back.translation.vector)
            {
                let target = Isometry3::from_parts(Translation3::from(p_w), set_back.rotation);
                let q_w = ik(&(b0.inverse() * target), &q_back, "round the door's edge")?;
                out.segments.push(joint_move(
                    &q_prev,
                    &q_w,
                    p.joint_speed_fraction,
                    "round the door's edge",
                ));
                q_prev = q_w;
            }
            out.segments.push(joint_move(
                &q_prev,
                &q_back,
                p.joint_speed_fraction,
                "to the door's far face",
            ));
        } else {
            // Off the face (straight out along its normal), into the next stroke's branch,
            // back onto the face.
            let off = b0.inverse() * pose_at(*v0, contact + 0.08, roll_end);
            let (away, q_off) = line(&q, &off, 0.05, "off the door")?;
            out.segments.push(away);
            out.segments.push(joint_move(
                &q_off,
                &q_back,
                p.joint_speed_fraction,
                "set the hand again",
            ));
        }
        out.segments.push(joint_move(&q_back, &samples[0], 0.2, "onto the door"));
        q = samples[n];
        roll_end = *roll;
        out.segments.push(Segment::Reach {
            bases,
            samples: samples.clone(),
            dt: SAMPLE_DT,
            label: "push the door shut",
        });
    }
    out.segments.push(Segment::Dwell { duration: 0.3 });
    // Off the face along its normal, as far as the arm reaches of 10 cm.
    let mut off_err = String::new();
    let mut q_off = None;
    for by in [0.1, 0.06, 0.03] {
        let off = iso(station).inverse() * pose_at(end, contact + by, roll_end);
        match line(&q, &off, 0.1, "off the door") {
            Ok((seg, q_o)) => {
                out.segments.push(seg);
                q_off = Some(q_o);
                break;
            }
            Err(e) => off_err = e,
        }
    }
    let q_off = q_off.ok_or(off_err)?;
    out.segments.push(joint_move(&q_off, &carry, p.joint_speed_fraction, "carry pose"));
    out.notes.push(format!(
        "{fixture}: {now:.2} → {end:.2} rad pushed by the side of the hand in {} stroke(s), then the seal",
        parts.len()
    ));
    Ok(out)
}

/// The horizontal direction the base faces.
fn facing(world: &SimWorld) -> Vector3<f64> {
    let yaw = world.kitchen.as_ref().map(|k| k.base[2]).unwrap_or(0.0);
    Vector3::new(yaw.cos(), yaw.sin(), 0.0)
}

/// The first slot with no other item within 8 cm.
fn free_slot(world: &SimWorld, item: &str, slots: &[[f64; 2]]) -> Option<[f64; 2]> {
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

/// A pre-grasp-like pose for a reach check.
fn reach_target(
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
