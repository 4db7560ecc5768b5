//! Fixtures worked by their handles: doors, drawers and levers opened and closed along the
//! joint's path (differential IK at every sample, the base following where the arm alone does
//! not reach), buttons pressed, hinged doors pushed shut with the side of the hand.

use super::*;

/// How far the closed fingertips reach beyond the TCP along the approach (m): the finger
/// pads' boxes end 0.1139 m out on the hand's z axis, the TCP is at 0.1034 m.
pub(super) const FINGERTIP: f64 = 0.0105;

/// How far above a button's centre the fingertips press it (m): the upright hand's lower end
/// (0.1 m below the TCP) then clears a counter top 0.1 m below the button, and the closed
/// fingertips (±12 mm) stay on the microwave's 30 mm button.
pub(super) const PRESS_RAISE: f64 = 0.008;

/// The station within 0.3 m of the base `from` (the nearest), where the base stands off its
/// pose by more than 5 mm or 0.01 rad; None where it stands on it or near no station.
pub(super) fn onto_station(spec: &KitchenSpec, from: [f64; 3]) -> Option<[f64; 3]> {
    let d = |s: &[f64; 3]| (s[0] - from[0]).hypot(s[1] - from[1]);
    let st = spec.stations.iter().map(|s| s.pose).min_by(|a, b| d(a).total_cmp(&d(b)))?;
    let yaw = crate::sim::kitchen::angle_diff(st[2], from[2]).abs();
    (d(&st) < 0.3 && (d(&st) > 0.005 || yaw > 0.01)).then_some(st)
}

/// Opens, closes or presses the step's fixture.
pub(super) fn operate(cx: &Cx<'_>) -> Result<Compiled, String> {
    let Cx { kind, entry, step, world, p, spec, b, q0, carry, .. } = *cx;
    let mut out = Compiled::default();
    let fixture = fixture_of(kind, entry, step, b)?;
    let f = spec.fixture(&fixture).ok_or_else(|| format!("no fixture {fixture}"))?;
    let now = world.fixture_value(&fixture).unwrap_or(0.0);
    let goal = match kind {
        SkillKind::Open => f.open_value,
        SkillKind::Close => 0.0,
        _ => f.open_value,
    };
    let mut lift_failed = None;
    if kind == SkillKind::Close && now > f.detent {
        if let Some(leaf) = crate::sim::kitchen::leaf(f, now) {
            return push_shut(&fixture, f, &leaf, now, world, spec, p);
        }
        if crate::sim::kitchen::bar_handle(f) && vec3(f.axis).z.abs() < 0.1 {
            // Hinged along its foot: lifted shut where the fingertips reach its face, else
            // the handle is followed (below).
            match lift_shut(&fixture, f, now, world, spec, p) {
                Ok(lifted) => return Ok(lifted),
                Err(e) => lift_failed = Some(e),
            }
        }
    }
    let bar = crate::sim::kitchen::bar_handle(f);
    let turn = if bar { 0.4 } else { 1.0 };
    let hand_at = |v: f64| crate::sim::kitchen::follow_pose(f, now, v, turn);
    let grasp = handle_grasp(f, now);
    let approach = grasp.rotation * Vector3::z();
    let raise = if kind == SkillKind::Press { PRESS_RAISE } else { 0.0 };
    let pre = Isometry3::from_parts(
        Translation3::from(grasp.translation.vector - approach * STANDOFF + Vector3::z() * raise),
        grasp.rotation,
    );
    if kind == SkillKind::Press {
        // From the station's own pose: the approach clears the door's handle bar beside the
        // panel by a few centimetres, and from a base standing 2-4 cm nearer the microwave
        // (within the work pose's tolerance) the hand caught the bar on its way and pulled
        // the door 0.1 rad open: the press went in, but started nothing.
        let from = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
        let onto = onto_station(spec, from);
        let at = onto.map(|s| crate::sim::kitchen::base_iso(s, spec.base.mount_height));
        let at = at.unwrap_or(cx.base);
        let local = |pose: &Isometry3<f64>| at.inverse() * pose;
        if let Some(s) = onto {
            out.segments.push(base_move(spec, from, s));
            out.notes.push("onto the station's pose to press".into());
        }
        let to = out.segments.len() + 1;
        let mid = crate::sim::kitchen::follow_pose(f, now, (now + goal) / 2.0, turn);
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
            if let Ok((inward, q_l)) = line(&q_far, &local(&pre), APPROACH, "to the button") {
                out.segments[to] = joint_move(&q0, &q_far, p.joint_speed_fraction, "to the button");
                out.segments.push(inward);
                q_in = q_l;
            }
        }
        let (push, q_push) = line(&q_in, &local(&pushed), TOUCH, "press")?;
        out.segments.push(push);
        out.segments.push(Segment::Dwell { duration: 0.3 });
        let (back, q_back) = line(&q_push, &local(&pre), APPROACH, "release")?;
        out.segments.push(back);
        out.segments.push(joint_move(&q_back, &carry, p.joint_speed_fraction, "carry pose"));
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
    let iso = |b: [f64; 3]| crate::sim::kitchen::base_iso(b, spec.base.mount_height);
    let bar_axis = bar.then(|| vec3(f.axis));
    let mut tried: Vec<String> = lift_failed.into_iter().collect();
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
    out.segments.push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
    let local0 = |pose: &Isometry3<f64>| iso(b0).inverse() * pose;
    // In on the approach axis from 8 cm further out, as at a button: a joint move straight to
    // the pre-pose turned the wrist over 10 cm from the fridge's closed door and caught its
    // bar (a base turned 5° by the seed; the door pulled 0.4 rad open, the grasp missed).
    // The line is solved outward from the pre-pose and run backward, so it ends on it.
    let far = Isometry3::from_parts(
        Translation3::from(pre.translation.vector - approach * 0.08),
        pre.rotation,
    );
    // Only where the arm moves as a line 8 cm long needs (a wrist turned over on the way
    // out is no approach).
    let near = |q: &kinematics::JointVector| q.iter().zip(&q_pre).all(|(a, b)| (a - b).abs() < 0.5);
    match line(&q_pre, &local0(&far), APPROACH, "to the handle") {
        Ok((Segment::Arm { mut samples, dt, label }, q_far)) if near(&q_far) => {
            samples.reverse();
            let (to, note) = clear_joint_move(
                world,
                &iso(b0),
                &[],
                &q0,
                &q_far,
                p.joint_speed_fraction,
                "before the handle",
            );
            out.segments.extend(to);
            out.notes.extend(note);
            out.segments.push(Segment::Arm { samples, dt, label });
        }
        _ => {
            let (to, note) = clear_joint_move(
                world,
                &iso(b0),
                &[],
                &q0,
                &q_pre,
                p.joint_speed_fraction,
                "to the handle",
            );
            out.segments.extend(to);
            out.notes.extend(note);
        }
    }
    let (inward, q_g) = line(&q_pre, &local0(&grasp), APPROACH, "onto the handle")?;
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
        let near =
            |fine: &kinematics::JointVector| fine.iter().zip(&q).all(|(a, b)| (a - b).abs() < 0.05);
        if let (Some(fine), Some(last)) = (refine_end(&end, &q).filter(near), samples.last_mut()) {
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
        out.segments.push(Segment::Arm { samples, dt: SAMPLE_DT, label: "follow the joint" });
    }
    let local = |pose: &Isometry3<f64>| iso(b1).inverse() * pose;
    let goal = reached;
    // The fold into the carry pose from `q` with the base at `at`, round the fixture where it
    // now stands ([`clear_joint_move`]).
    let fold = |out: &mut Compiled, at: [f64; 3], q: &kinematics::JointVector| {
        let set = [(fixture.as_str(), goal)];
        let label = "carry pose";
        let (segments, note) =
            clear_joint_move(world, &iso(at), &set, q, &carry, p.joint_speed_fraction, label);
        out.segments.extend(segments);
        out.notes.extend(note);
    };
    out.segments.push(Segment::Dwell { duration: 0.2 });
    out.segments.push(Segment::ReleaseFixture);
    out.segments.push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
    // Where the hand ended (the hand may have turned on a bar).
    let end = iso(b1) * kinematics::tcp_pose(&q);
    let out_dir = end.rotation * Vector3::z();
    if let Some(leaf) = crate::sim::kitchen::leaf(f, goal) {
        // A door opened wide leaves the hand on its far face. The base steps back and
        // toward the hinge (the open fingers slide straight off the bar); from there
        // the hand goes round the door's free edge to the side the arm folds to, the
        // arm folds, and the base steps back onto its station.
        // The first step aside of [`OPEN_ASIDE`] from which the arm reaches round the edge.
        let mut tried = Vec::new();
        let mut found = None;
        for (back, sideways) in OPEN_ASIDE {
            let aside = side_step_by(b1, &leaf.hinge, back, sideways, false);
            let base2 = crate::sim::kitchen::base_iso(aside, spec.base.mount_height);
            let local2 = |pose: &Isometry3<f64>| base2.inverse() * pose;
            let hand = base2 * kinematics::tcp_pose(&q);
            let carry_at = base2 * kinematics::tcp_pose(&carry);
            let to = carry_at.translation.vector;
            match round_the_edge(&leaf, &q, &hand, &to, hand.rotation, &local2) {
                Ok(way) => {
                    found = Some((aside, way));
                    break;
                }
                Err(e) => tried.push(format!("(aside {back:.2} back, {sideways:.2} over) {e}")),
            }
        }
        let (aside, (segs, q_r)) = found.ok_or_else(|| tried.join("; "))?;
        out.segments.push(base_move(spec, b1, aside));
        out.segments.extend(segs);
        fold(&mut out, aside, &q_r);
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
        off = line(&q, &local(&back), RETREAT, "off the handle").map(|l| (l, back));
        if off.is_ok() {
            break;
        }
    }
    let ((retreat, q_back), back) = match off {
        Ok(found) => found,
        Err(_) if !moves && f.joint == JointKind::Prismatic => {
            // A drawer pulled out toward the base leaves the hand too near it for the arm
            // to back off along the approach: the base steps back instead (the arm as it
            // is, the open fingers slide off the handle), the arm folds, the base returns.
            let (c, sn) = (station[2].cos(), station[2].sin());
            let behind = [station[0] - STANDOFF * c, station[1] - STANDOFF * sn, station[2]];
            out.segments.push(base_move(spec, station, behind));
            fold(&mut out, behind, &q);
            out.segments.push(base_move(spec, behind, station));
            out.notes.push(format!(
                "{fixture}: {now:.2} → {goal:.2} m; the base stepped back off the handle"
            ));
            return Ok(out);
        }
        Err(e) => return Err(e),
    };
    out.segments.push(retreat);
    // Then straight back toward the base, clear of the fixture's travel (as far as
    // the arm reaches of 25 cm).
    let mut q_clear = q_back;
    for by in [0.25, 0.15, 0.08] {
        let clear = Isometry3::from_parts(
            Translation3::from(back.translation.vector - facing(world) * by),
            back.rotation,
        );
        if let Ok((away, q_c)) = line(&q_back, &local(&clear), RETREAT, "clear of the fixture") {
            out.segments.push(away);
            q_clear = q_c;
            break;
        }
    }
    fold(&mut out, b1, &q_clear);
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
    Ok(out)
}

/// Differential IK (damped least squares, continued from `seed`, no restarts) for a hand that
/// may turn freely about `axis` (mount frame): a bar handle turns in the fingers about the
/// bar. The position and the other two rotations are met to [`follow_ik`]'s tolerances (the
/// near-miss of [`follow_ik_near`] taken where it converges no closer), and the hand's turn
/// about the axis away from `face` (the hand square to the door's face) stays within
/// `max_turn`.
pub(super) fn follow_ik_about(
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

/// How far the hand may turn about a bar handle away from square to the door's face (rad):
/// the finger pads stay on the bar and the hand's body off the face.
pub(super) const BAR_TURN: f64 = 1.2;

/// How a handle's path is followed, tried in order: the share of the handle's travel (in the
/// plane) the base follows, and whether the arm's branch is found from the path's middle
/// (else from the grasp forward). The arm alone first, then base and arm together.
pub(super) const HANDLE_FOLLOW: [(f64, bool); 5] =
    [(0.0, false), (0.0, true), (0.5, true), (0.8, true), (1.0, true)];

/// The arm's configurations along a handle's path from `now` to `goal` (every 10 ms, min-jerk
/// timed) with the base at `base_at(v)` for joint value `v` (differential IK, no restarts
/// mid-path), from the grasp forward or from the path's middle both ways (`middle_out`, several
/// seeds of the arm's branch; the hand free to turn about a bar handle's axis `free_about`,
/// the grasp then as the path's first sample holds the bar). An opening whose path leaves the
/// reach past 60% of the way stops there. Returns the value reached, the pre-grasp
/// configuration, the grasp (world) and the samples with their joint values.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(super) fn follow_handle(
    kind: SkillKind,
    fixture: &str,
    f: &crate::sim::kitchen::FixtureSpec,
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
    let iso = |b: [f64; 3]| crate::sim::kitchen::base_iso(b, spec.base.mount_height);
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
        let (_, mut q) = line(&q_pre, &local_at(now, grasp), APPROACH, "onto the handle")?;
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

/// How far the hand's centre line keeps from a door leaf's faces and its free edge while it
/// goes round it (m): half the hand's 0.2 m width and a margin.
pub(super) const LEAF_CLEAR: f64 = 0.13;

/// The waypoints (world) that take the hand from `from` to `to` round the free edge of a
/// door `leaf` when `to` is on the leaf's other side: out beyond the edge on this side, then
/// beyond the edge on the other side. Empty when both are on the same side, or the straight
/// way already passes beyond the edge.
pub(super) fn edge_waypoints(
    leaf: &crate::sim::kitchen::Leaf,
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
pub(super) fn round_the_edge(
    leaf: &crate::sim::kitchen::Leaf,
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
        let (seg, q_n) = line(&q, &local(&target), RETREAT, label)?;
        segs.push(seg);
        q = q_n;
    }
    Ok((segs, q))
}

/// Where the base steps to after pulling a door open, tried in order until the hand reaches
/// round the door's free edge ([`side_step_by`]: back and toward the hinge, m). The others
/// stand straight back or farther back, for an arm that ended the pull on another branch (a
/// base turned 0.09 rad left the fridge's way round out of reach by 2.5 cm from the first).
pub(super) const OPEN_ASIDE: [(f64, f64); 4] = [(0.25, 0.2), (0.25, 0.0), (0.35, 0.1), (0.4, 0.3)];

/// Where the base steps to make room beside a door: `back` m back from `station` and
/// `sideways` m toward the door's hinge, and as far again as the hinge is beside the station
/// when `past` (the base then stands on the wide-open door's outer side).
pub(super) fn side_step_by(
    station: [f64; 3],
    hinge: &Vector3<f64>,
    back: f64,
    sideways: f64,
    past: bool,
) -> [f64; 3] {
    let (c, sn) = (station[2].cos(), station[2].sin());
    let right = Vector3::new(sn, -c, 0.0);
    let to_hinge = Vector3::new(hinge.x - station[0], hinge.y - station[1], 0.0);
    let lateral = to_hinge.dot(&right);
    let side = if lateral >= 0.0 { 1.0 } else { -1.0 };
    let by = sideways + if past { lateral.abs() } else { 0.0 };
    [
        station[0] - back * c + by * side * right.x,
        station[1] - back * sn + by * side * right.y,
        station[2],
    ]
}

/// Where a door is pushed shut from, tried in order: the base's step from the station at the
/// push's start (back, toward the hinge, m; and whether past the hinge, see [`side_step_by`]),
/// and where along the leaf the hand pushes (share of the free edge's radius).
pub(super) const PUSH_FROM: [(f64, f64, bool, f64); 7] = [
    (0.25, 0.2, false, 0.6),
    (0.25, 0.35, false, 0.6),
    (0.25, 0.2, false, 0.75),
    (0.3, 0.15, true, 0.6),
    (0.3, 0.05, true, 0.6),
    (0.3, 0.15, true, 0.75),
    (0.4, 0.25, true, 0.6),
];

/// Closes a hinged door by pushing its outer face with the side of the hand, whatever the
/// fingers hold: the base steps aside, the hand goes round the free edge to the door's far
/// face and sweeps the arc back to just inside the seal's detent (which pulls the door shut)
/// while the base steps back onto its station; then it backs off and folds. The door moves
/// only by the hand's contact. Where one arm branch does not cover the sweep, it is done in
/// strokes, the hand set back on the face in between; where no stroke plan is reachable from
/// the first step aside, the others of [`PUSH_FROM`] are tried.
pub(super) fn push_shut(
    fixture: &str,
    f: &crate::sim::kitchen::FixtureSpec,
    leaf: &crate::sim::kitchen::Leaf,
    now: f64,
    world: &SimWorld,
    spec: &KitchenSpec,
    p: &SkillParams,
) -> Result<Compiled, String> {
    let mut out = Compiled::default();
    let q0 = world.robot.arm_target();
    let station = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
    let carry = spec.carry_at(&station);
    let iso = |b: [f64; 3]| crate::sim::kitchen::base_iso(b, spec.base.mount_height);
    let end = (f.detent * 0.4).max(0.0);
    // The base's progress from the side step back onto the station follows the door's.
    let base_for = |aside: [f64; 3], v: f64| {
        let s = ((now - v) / (now - end).max(1e-9)).clamp(0.0, 1.0);
        [
            aside[0] + (station[0] - aside[0]) * s,
            aside[1] + (station[1] - aside[1]) * s,
            aside[2] + crate::sim::kitchen::angle_diff(station[2], aside[2]) * s,
        ]
    };
    // Where the hand pushes: a share of the way to the free edge (clear of the handle bar),
    // the side of the hand (half its 0.2 m width) on the face, at the handle's height; the
    // side stays parallel to the face. The hand is symmetric under a half turn about its
    // approach axis, so either roll will do. Along the face is `u` without its share along
    // `n`: the leaf's `u` points at the panel's centre, which stands off the hinge's line (the
    // fridge's by 2 cm over 0.225 m), so along `u` the hand stood 2.4 cm out from the face
    // and left the door outside its seal.
    let bar_centre = handle_grasp(f, now).translation.vector;
    let (_, _, w) = leaf.coords(&bar_centre);
    let contact = leaf.face + 0.1 - 0.004;
    let axis = Unit::new_normalize(leaf.axis);
    let along = (leaf.u - leaf.n * leaf.u.dot(&leaf.n)).normalize();
    // The hand's body (from the TCP back to the flange) ends short of the handle bar by
    // 1.5 cm: lying over the bar (proud of the face by 1-3 cm), the hand's side held the door
    // short of its seal, and moving off the face it dragged the bar and the door open again.
    let bar_at = (bar_centre - leaf.hinge).dot(&along);
    let bar_half = f.handle_half.iter().copied().fold(f64::INFINITY, f64::min);
    let r_clear = bar_at - bar_half - kinematics::TCP_OFFSET - 0.015;
    let pose_at = |r: f64, v: f64, t: f64, roll: f64| {
        let turn = UnitQuaternion::from_axis_angle(&axis, v - now);
        let (u, n) = (turn * along, turn * leaf.n);
        let at = leaf.hinge + u * r + n * t + leaf.axis * w;
        let rot = looking(&(-u)) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
        Isometry3::from_parts(Translation3::from(at), rot)
    };
    // One stroke from `v0` to `v1`, whole-body, with IK against the moving base at every
    // sample: the arm's branch is chosen for the stroke's middle and followed from there both
    // ways, for the first roll and seed that cover it.
    let stroke = |aside: [f64; 3],
                  r: f64,
                  v0: f64,
                  v1: f64|
     -> Result<(Vec<kinematics::JointVector>, f64), String> {
        let t = (1.875 * (v0 - v1).abs() / 0.6).max(0.5);
        let n = (t / SAMPLE_DT).ceil() as usize;
        let v_k = |k: usize| v0 + (v1 - v0) * min_jerk(k as f64 / n as f64);
        let k_mid = n / 2;
        let mut last = String::new();
        for roll in [0.0, std::f64::consts::PI] {
            let target = |k: usize| {
                iso(base_for(aside, v_k(k))).inverse() * pose_at(r, v_k(k), contact, roll)
            };
            for j1 in [0.0, -0.8, 0.8] {
                let mut seed = carry;
                seed[0] += j1;
                let Ok(mid) = ik(&target(k_mid), &seed, "middle of the push") else { continue };
                let follow = |k: usize, from: &kinematics::JointVector| {
                    follow_ik(&target(k), from, &format!("push {fixture} at {:.2}", v_k(k)))
                };
                match middle_out(mid, n, follow) {
                    Ok(samples) => return Ok((samples, roll)),
                    Err(e) => last = e,
                }
            }
        }
        Err(last)
    };
    let mut found = None;
    let mut errors = Vec::new();
    'from: for (back, sideways, past, share) in PUSH_FROM {
        let aside = side_step_by(station, &leaf.hinge, back, sideways, past);
        let r = (leaf.radius * share).min(r_clear);
        for count in 1..=4 {
            let cuts: Vec<f64> =
                (0..=count).map(|i| now + (end - now) * i as f64 / count as f64).collect();
            match cuts
                .windows(2)
                .map(|c| stroke(aside, r, c[0], c[1]).map(|s| (c[0], c[1], s)))
                .collect::<Result<Vec<_>, _>>()
            {
                Ok(v) => {
                    found = Some((aside, r, v));
                    break 'from;
                }
                Err(e) => {
                    if !e.is_empty() {
                        errors.push(e);
                    }
                }
            }
        }
    }
    let (aside, r, parts) =
        found.ok_or_else(|| format!("{fixture}: no reachable push ({})", errors.join("; ")))?;
    out.segments.push(joint_move(&q0, &carry, p.joint_speed_fraction, "carry pose"));
    out.segments.push(base_move(spec, station, aside));
    let mut q = carry;
    let mut roll_end = 0.0;
    for (i, (v0, v1, (samples, roll))) in parts.iter().enumerate() {
        let n = samples.len() - 1;
        let bases: Vec<[f64; 3]> = (0..=n)
            .map(|k| base_for(aside, v0 + (v1 - v0) * min_jerk(k as f64 / n as f64)))
            .collect();
        let b0 = iso(bases[0]);
        let set_back = pose_at(r, *v0, contact + 0.05, *roll);
        // 5 cm off the face: where the exact IK misses (the fridge's by 0.1 mm), the near-miss
        // of a path's sample continued from the stroke's first.
        let q_back = ik(&(b0.inverse() * set_back), &samples[0], "to the door's far face")
            .or_else(|e| {
                follow_ik_near(&(b0.inverse() * set_back), &samples[0], "").map_err(|_| e)
            })?;
        if i == 0 {
            let carry_at = b0 * kinematics::tcp_pose(&carry);
            let mut q_prev = carry;
            for p_w in
                edge_waypoints(leaf, &carry_at.translation.vector, &set_back.translation.vector)
            {
                let target = b0.inverse()
                    * Isometry3::from_parts(Translation3::from(p_w), set_back.rotation);
                // A waypoint in free space, LEAF_CLEAR off the edge: within 5 cm / 0.15 rad
                // will do where the near-miss does not (the bench's fridge on seed 11, 4.3 cm
                // out of reach).
                let q_w = ik(&target, &q_back, "round the door's edge")
                    .or_else(|e| follow_ik_near(&target, &q_back, "").map_err(|_| e))
                    .or_else(|e| {
                        let loose = kinematics::IkOptions {
                            pos_tol: 0.05,
                            rot_tol: 0.15,
                            ..kinematics::IkOptions::default()
                        };
                        kinematics::solve_ik(&target, &q_back, &loose).map(|s| s.q).map_err(|_| e)
                    })?;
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
            let off = b0.inverse() * pose_at(r, *v0, contact + 0.08, roll_end);
            let (away, q_off) = line(&q, &off, TOUCH, "off the door")?;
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
    // Off the face along its normal.
    let (away, q_off) =
        off_the_face(&q, |by| iso(station).inverse() * pose_at(r, end, contact + by, roll_end))?;
    out.segments.push(away);
    out.segments.push(joint_move(&q_off, &carry, p.joint_speed_fraction, "carry pose"));
    out.notes.push(format!(
        "{fixture}: {now:.2} → {end:.2} rad pushed by the side of the hand in {} stroke(s) from \
         ({:.2}, {:.2}), then the seal",
        parts.len(),
        aside[0],
        aside[1]
    ));
    Ok(out)
}

/// A door hinged along its foot, in its own frame (from the hinge: `s` up the panel, `t` out
/// along the outer normal, `l` along the hinge): the panel's slab and the handle's bar.
struct DoorSlab {
    radius: f64,
    face: f64,
    half: f64,
    /// The bar's centre (s, t, l).
    bar: (f64, f64, f64),
    bar_half: f64,
    bar_radius: f64,
}

impl DoorSlab {
    /// Whether the arm at `q` (the base at `base`) keeps clear of the door with its frame at
    /// (`u`, `n`): points along the links from the mount to the hand's frame (not the
    /// fingers, which touch it) stay [`LINK_CLEAR`] off the slab and the bar. An IK branch
    /// whose forearm comes down through the open door (the elbow high beyond its free edge)
    /// is refused.
    fn clear_of(
        &self,
        q: &kinematics::JointVector,
        base: &Isometry3<f64>,
        hinge: &Vector3<f64>,
        axis: &Vector3<f64>,
        u: &Vector3<f64>,
        n: &Vector3<f64>,
    ) -> bool {
        let frames = kinematics::link_frames(q);
        let mut chain = vec![Vector3::zeros()];
        chain.extend([0, 2, 3, 4, 6].map(|i| frames[i].translation.vector));
        chain.push(kinematics::hand_pose(q).translation.vector);
        let m = LINK_CLEAR;
        let (bs, bt, bl) = self.bar;
        chain.windows(2).all(|w| {
            (0..=6).all(|k| {
                let p = base * nalgebra::Point3::from(w[0] + (w[1] - w[0]) * (k as f64 / 6.0));
                let rel = p.coords - hinge;
                let (s, t, l) = (rel.dot(u), rel.dot(n), rel.dot(axis));
                let in_slab = s > -m
                    && s < self.radius + m
                    && t > -m
                    && t < self.face + m
                    && l.abs() < self.half + m;
                let on_bar = (s - bs).hypot(t - bt) < self.bar_radius + m
                    && (l - bl).abs() < self.bar_half + m;
                !in_slab && !on_bar
            })
        })
    }
}

/// How far (m) the arm's links keep off a door they do not push: about a link's radius.
pub(super) const LINK_CLEAR: f64 = 0.05;

/// The bases (m back from the station along its heading) a door hinged along its foot is
/// lifted shut from, tried in order; the base comes back onto its station as the door rises.
pub(super) const LIFT_FROM: [f64; 4] = [0.3, 0.4, 0.2, 0.5];

/// Where on a door hinged along its foot the closed fingertips lift it, as shares of the
/// door's height: below the handle bar, so the hand's body (along the approach, behind the
/// fingertips) stays clear of the bar while the door lies open; as far out as that first, as
/// the wrist carries the door's weight (12 N·m at joints 5-7: the oven's 5 kg door lifted at
/// 0.55 of its height held the wrist back, and the lift stalled at 1.09 rad).
pub(super) const LIFT_AT: [f64; 3] = [0.7, 0.55, 0.4];

/// Closes a door hinged along its foot (the oven's) by lifting its outer face with the closed
/// fingertips: the hand pitched halfway between the open door's and the closed door's face
/// normals, so one orientation pushes along the whole arc, the fingers spread along the hinge
/// (both tips on the face). The base stands back at the start (the open door's face lies
/// close to it) and comes back onto its station as the door rises, to just inside the seal's
/// detent, which holds it shut. No grasp: the door moves only by the fingertips' contact.
pub(super) fn lift_shut(
    fixture: &str,
    f: &crate::sim::kitchen::FixtureSpec,
    now: f64,
    world: &SimWorld,
    spec: &KitchenSpec,
    p: &SkillParams,
) -> Result<Compiled, String> {
    let axis = vec3(f.axis).normalize();
    let flat = |v: Vector3<f64>| v - axis * v.dot(&axis);
    let (c, h) = (vec3(f.panel_center), vec3(f.panel_half));
    let u0 = flat(c);
    let n0 = flat(vec3(f.approach));
    if u0.norm() < 1e-6 || n0.norm() < 1e-6 {
        return Err(format!("{fixture}: no door face to lift"));
    }
    let (u0, n0) = (u0.normalize(), n0.normalize());
    // The panel's extent from the hinge and its outer face's offset (along the outward normal).
    let (mut radius, mut face) = (0.0f64, 0.0f64);
    for corner in [-1.0, 1.0].iter().flat_map(|&sx| {
        [-1.0, 1.0].into_iter().flat_map(move |sy| {
            [-1.0, 1.0].into_iter().map(move |sz| Vector3::new(sx * h.x, sy * h.y, sz * h.z))
        })
    }) {
        radius = radius.max((c + corner).dot(&u0));
        face = face.max((c + corner).dot(&n0));
    }
    let w = vec3(f.handle).dot(&axis);
    let hinge = vec3(f.origin);
    let q0 = world.robot.arm_target();
    // From the station's own pose: the lift's reach is planned for the station, and a base
    // a few centimetres off it (within the work pose's tolerance) left a seed with no lift.
    let from = world.kitchen.as_ref().map(|k| k.base).unwrap_or(spec.base.start);
    let station = onto_station(spec, from).unwrap_or(from);
    let carry = spec.carry_at(&station);
    let iso = |b: [f64; 3]| crate::sim::kitchen::base_iso(b, spec.base.mount_height);
    // Pressed past closed (the fingertips 6 mm into the seal at 0.28 m up the door): a lift
    // ending on the seal's edge left the door 0.09 rad open, outside the detent, and it fell
    // back open when the hand let go.
    let end = -f.detent * 0.4;
    let turn = |v: f64| UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), v);
    // What the arm keeps off: the panel's slab and the handle's bar (in the door's frame).
    let door = DoorSlab {
        radius,
        face,
        half: h.dot(&axis.abs()),
        bar: (vec3(f.handle).dot(&u0), vec3(f.handle).dot(&n0), w),
        bar_half: f.handle_half.iter().copied().fold(0.0, f64::max),
        bar_radius: f.handle_half.iter().copied().fold(f64::INFINITY, f64::min),
    };
    let clear = |q: &kinematics::JointVector, b: [f64; 3], v: f64| {
        door.clear_of(q, &iso(b), &hinge, &axis, &(turn(v) * u0), &(turn(v) * n0))
    };
    // One approach for the whole arc: into the face at the arc's middle.
    let d = turn((now + end) / 2.0) * -n0;
    let rot = |flip: bool| {
        let y = if flip { -axis } else { axis };
        let x = y.cross(&d);
        UnitQuaternion::from_matrix(&nalgebra::Matrix3::from_columns(&[x, y, d]))
    };
    // The TCP with the fingertips `gap` short of the face (negative: pressed into it).
    let tcp_at = |r: f64, v: f64, gap: f64, flip: bool| {
        let on_face = hinge + turn(v) * (u0 * r + n0 * face) + axis * w;
        Isometry3::from_parts(Translation3::from(on_face - d * (FINGERTIP + gap)), rot(flip))
    };
    let t = (1.875 * (now - end).abs() / 0.5).max(0.5);
    let n = (t / SAMPLE_DT).ceil() as usize;
    let v_k = |k: usize| now + (end - now) * min_jerk(k as f64 / n as f64);
    let base_for = |back: f64, v: f64| {
        let s = ((now - v) / (now - end).max(1e-9)).clamp(0.0, 1.0);
        let b = back * (1.0 - s);
        [station[0] - b * station[2].cos(), station[1] - b * station[2].sin(), station[2]]
    };
    let mut errors = Vec::new();
    let mut found = None;
    'plan: for back in LIFT_FROM {
        for share in LIFT_AT {
            let r = radius * share;
            for flip in [false, true] {
                let target = |k: usize| {
                    iso(base_for(back, v_k(k))).inverse() * tcp_at(r, v_k(k), -0.004, flip)
                };
                for j1 in [0.0, -0.6, 0.6] {
                    let mut seed = spec.base.carry;
                    seed[0] += j1;
                    let k_mid = n / 2;
                    let Ok(mid) = ik(&target(k_mid), &seed, "middle of the lift") else {
                        continue;
                    };
                    // The near-miss where the exact IK misses by millimetres: the fingertips
                    // press the face 4 mm in, and the door gives.
                    let follow = |k: usize, from: &kinematics::JointVector| {
                        follow_ik_near(
                            &target(k),
                            from,
                            &format!("lift {fixture} at {:.2}", v_k(k)),
                        )
                    };
                    let samples = match middle_out(mid, n, follow) {
                        Ok(samples) => samples,
                        Err(e) => {
                            errors.push(format!("(back {back:.1}, at {share:.2}) {e}"));
                            continue;
                        }
                    };
                    if !(0..=n)
                        .step_by(5)
                        .all(|k| clear(&samples[k], base_for(back, v_k(k)), v_k(k)))
                    {
                        errors.push(format!(
                            "(back {back:.1}, at {share:.2}) the arm through the door"
                        ));
                        continue;
                    }
                    // In front of the door's free edge and below it, then up under the
                    // face (6 cm back along the approach): the carried hand stands above
                    // the open door, and a joint move straight under it went through it.
                    let b0 = iso(base_for(back, now));
                    let front = Isometry3::from_parts(
                        Translation3::from(
                            hinge + turn(now) * (u0 * (radius + 0.12) + n0 * (face + 0.08)),
                        ),
                        rot(flip),
                    );
                    let Ok(q_front) = ik(&(b0.inverse() * front), &samples[0], "before the door")
                    else {
                        errors.push(format!("(back {back:.1}) before the door: no IK"));
                        continue;
                    };
                    let aside = base_for(back, now);
                    let via = |a: &kinematics::JointVector, b: &kinematics::JointVector| {
                        (0..=12).all(|i| {
                            let x = i as f64 / 12.0;
                            let q: kinematics::JointVector =
                                std::array::from_fn(|j| a[j] + (b[j] - a[j]) * x);
                            clear(&q, aside, now)
                        })
                    };
                    if !via(&carry, &q_front) {
                        errors.push(format!("(back {back:.1}) before the door: through the door"));
                        continue;
                    }
                    let under = b0.inverse() * tcp_at(r, now, 0.06, flip);
                    let Ok((up, q_under)) = line(&q_front, &under, APPROACH, "under the door")
                    else {
                        errors.push(format!("(back {back:.1}, at {share:.2}) under the door"));
                        continue;
                    };
                    let Ok((onto, _)) = line(&q_under, &target(0), TOUCH, "onto the door") else {
                        errors.push(format!("(back {back:.1}, at {share:.2}) onto the door"));
                        continue;
                    };
                    if let Segment::Arm { samples: up_samples, .. } = &up {
                        if !up_samples.iter().step_by(5).all(|q| clear(q, aside, now)) {
                            errors.push(format!(
                                "(back {back:.1}, at {share:.2}) up through the door"
                            ));
                            continue;
                        }
                    }
                    found = Some((back, r, flip, samples, q_front, up, onto));
                    break 'plan;
                }
            }
        }
    }
    let Some((back, r, flip, samples, q_front, up, onto)) = found else {
        errors.dedup();
        return Err(format!("{fixture}: no reachable lift ({})", errors.join("; ")));
    };
    let mut out = Compiled::default();
    let aside = base_for(back, now);
    out.segments.push(joint_move(&q0, &carry, p.joint_speed_fraction, "carry pose"));
    out.segments.push(base_move(spec, from, aside));
    out.segments.push(Segment::Gripper { position: 0.0, duration: p.gripper_time });
    out.segments.push(joint_move(&carry, &q_front, p.joint_speed_fraction, "before the door"));
    out.segments.push(up);
    out.segments.push(onto);
    let bases: Vec<[f64; 3]> = (0..=n).map(|k| base_for(back, v_k(k))).collect();
    let q = samples[n];
    out.segments.push(Segment::Reach {
        bases,
        samples,
        dt: SAMPLE_DT,
        label: "lift the door shut",
    });
    out.segments.push(Segment::Dwell { duration: 0.3 });
    // Off the face along the approach.
    let (away, q_off) = off_the_face(&q, |by| iso(station).inverse() * tcp_at(r, end, by, flip))?;
    out.segments.push(away);
    out.segments.push(joint_move(&q_off, &carry, p.joint_speed_fraction, "carry pose"));
    out.segments.push(Segment::Gripper { position: p.finger_open, duration: p.gripper_time });
    out.notes.push(format!(
        "{fixture}: {now:.2} → {end:.2} rad lifted by the fingertips {r:.2} m up the door, the \
         base {back:.1} m back at the start, then the seal"
    ));
    Ok(out)
}

/// A path's samples `0..=n` by differential IK from `mid`, the solution for sample `n / 2`,
/// followed both ways (`follow(k, from)` solves sample `k` continued from its neighbour's
/// configuration); the first sample that fails ends it with that error.
fn middle_out(
    mid: kinematics::JointVector,
    n: usize,
    follow: impl Fn(usize, &kinematics::JointVector) -> Result<kinematics::JointVector, String>,
) -> Result<Vec<kinematics::JointVector>, String> {
    let k_mid = n / 2;
    let mut samples = vec![mid; n + 1];
    let order = (0..k_mid).rev().map(|k| (k, k + 1)).chain((k_mid + 1..=n).map(|k| (k, k - 1)));
    for (k, from) in order {
        samples[k] = follow(k, &samples[from])?;
    }
    Ok(samples)
}

/// The straight move off a door's face to the pose `off_at(by)` by `by` out, as far as the arm
/// reaches of 10 cm (then 6, then 3).
fn off_the_face(
    q: &kinematics::JointVector,
    off_at: impl Fn(f64) -> Isometry3<f64>,
) -> Result<(Segment, kinematics::JointVector), String> {
    let mut err = String::new();
    for by in [0.1, 0.06, 0.03] {
        match line(q, &off_at(by), APPROACH, "off the door") {
            Ok(found) => return Ok(found),
            Err(e) => err = e,
        }
    }
    Err(err)
}
