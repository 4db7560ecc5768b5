//! The opener on the tool mount, filling at the tap, waiting for an appliance.

use super::*;

/// Levers the held bottle's cap off with the opener on the tool mount.
pub(super) fn open_bottle(cx: &Cx<'_>) -> Result<Compiled, String> {
    let Cx { step, world, p, q0, carry, .. } = *cx;
    let item_of = || cx.item();
    let mut out = Compiled::default();
    let (obj, item) = item_of().ok_or_else(|| format!("no argument of {step} is an item"))?;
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
    Ok(out)
}

/// Holds the held vessel under the step's tap until it is full.
pub(super) fn fill(cx: &Cx<'_>) -> Result<Compiled, String> {
    let Cx { step, world, p, spec, b, q0, carry, .. } = *cx;
    let local = |pose: &Isometry3<f64>| cx.base.inverse() * pose;
    let item_of = || cx.item();
    let mut out = Compiled::default();
    let (obj, item) = item_of().ok_or_else(|| format!("no argument of {step} is an item"))?;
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
    Ok(out)
}

/// Waits for the step's appliance to finish its cycle (or the action's duration).
pub(super) fn wait(cx: &Cx<'_>) -> Result<Compiled, String> {
    let Cx { entry, step, spec, b, .. } = *cx;
    let mut out = Compiled::default();
    let max = entry.and_then(|e| e.duration()).unwrap_or(30.0);
    let cycled = |a: &str| {
        spec.appliance(a).map(|x| x.kind == crate::sim::kitchen::ApplianceKind::Microwave)
    };
    match step.args.iter().find_map(|a| b.part(a, "appliance")).filter(|a| cycled(a) == Some(true))
    {
        Some(a) => out.segments.push(Segment::WaitAppliance { appliance: a.to_string(), max }),
        None => out.segments.push(Segment::Dwell { duration: max }),
    }
    Ok(out)
}
