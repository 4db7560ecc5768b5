#!/usr/bin/env python3
"""Checks Cogent's run logs with readers Cogent did not write: rosbags (AnyReader) and the
mcap / mcap-ros2-support packages. Each argument is FILE.mcap or a rosbag2 directory,
optionally followed by `=OUTCOME` (completed or failed) and `:ATTEMPTS` (the least number of
attempts the run must show). Prints {path: {topic: messages}} as JSON; exits 1 on the first
failed check, naming it."""

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from ruamel.yaml import YAML

LATCHED = {'/robot_description', '/tf_static'}


def fail(path, what):
    print(f'FAIL {path}: {what}', file=sys.stderr)
    sys.exit(1)


def stamp_ns(msg):
    header = getattr(msg, 'header', None)
    if header is None:
        clock = getattr(msg, 'clock', None)
        return None if clock is None else clock.sec * 10**9 + clock.nanosec
    return header.stamp.sec * 10**9 + header.stamp.nanosec


def read_with_mcap(path, file):
    """Profile, encodings, QoS, stamps; every message decoded by mcap-ros2-support."""
    counts, frames, urdf, plan, marker_frames = {}, [], None, [], set()
    with open(file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        if reader.get_header().profile != 'ros2':
            fail(path, f'profile {reader.get_header().profile!r}, not ros2')
        summary = reader.get_summary()
        for ch in summary.channels.values():
            schema = summary.schemas.get(ch.schema_id)
            if ch.message_encoding != 'cdr' or schema is None or schema.encoding != 'ros2msg':
                fail(path, f'{ch.topic}: {ch.message_encoding} / '
                           f'{schema.encoding if schema else None}, not cdr / ros2msg')
            qos_text = ch.metadata.get('offered_qos_profiles')
            if not qos_text:
                fail(path, f'{ch.topic}: no offered_qos_profiles metadata')
            qos = YAML(typ='safe').load(qos_text)
            want = 1 if ch.topic in LATCHED else 2
            if not qos or qos[0].get('durability') != want or qos[0].get('reliability') != 1:
                fail(path, f'{ch.topic}: QoS {qos}, want reliable with durability {want}')
        last_log, last_stamp = {}, {}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            if message.log_time < last_log.get(topic, 0):
                fail(path, f'{topic}: log time goes back')
            last_log[topic] = message.log_time
            st = stamp_ns(decoded)
            if topic in ('/tf', '/tf_static'):
                sts = [t.header.stamp.sec * 10**9 + t.header.stamp.nanosec
                       for t in decoded.transforms]
                st = sts[0] if sts else None
                if len(set(sts)) > 1:
                    fail(path, f'{topic}: one message with several stamps')
                frames += [(topic, t.header.frame_id, t.child_frame_id) for t in decoded.transforms]
            if topic == '/cogent/scene':
                marker_frames |= {m.header.frame_id for m in decoded.markers}
            if topic == '/cogent/scene' and decoded.markers:
                st = decoded.markers[0].header.stamp.sec * 10**9 + decoded.markers[0].header.stamp.nanosec
            if st is not None:
                if st < 1_600_000_000 * 10**9:
                    fail(path, f'{topic}: stamp {st} ns is before 2020 (sim time without an epoch?)')
                if st != message.log_time:
                    fail(path, f'{topic}: stamp {st} differs from log time {message.log_time}')
                if st < last_stamp.get(topic, 0):
                    fail(path, f'{topic}: stamps go back')
                last_stamp[topic] = st
            if topic == '/robot_description':
                urdf = decoded.data
            if topic == '/cogent/plan':
                plan.append((decoded.attempt, decoded.phase, decoded.outcome))
    return counts, frames, urdf, plan, marker_frames


def read_with_rosbags(path):
    counts = {}
    with AnyReader([Path(path)]) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
        for conn in reader.connections:
            qos = conn.ext.offered_qos_profiles
            if not qos:
                fail(path, f'rosbags sees no QoS on {conn.topic}')
    return counts


def check_tree(path, frames, urdf):
    try:
        robot = ET.fromstring(urdf)
    except ET.ParseError as exc:
        fail(path, f'/robot_description is not XML: {exc}')
    if robot.tag != 'robot':
        fail(path, f'/robot_description root is <{robot.tag}>, not <robot>')
    links = {l.get('name') for l in robot.findall('link')}
    joints = [(j.find('parent').get('link'), j.find('child').get('link'))
              for j in robot.findall('joint')]
    if not links or any(p not in links or c not in links for p, c in joints):
        fail(path, 'the URDF has no links, or a joint names a missing link')
    parent = {}
    for topic, p, c in frames:
        if parent.setdefault(c, p) != p:
            fail(path, f'frame {c} has two parents: {parent[c]} and {p} ({topic})')
    for p, c in joints:
        if parent.get(c) != p:
            fail(path, f'URDF joint {p} -> {c} is not on /tf or /tf_static (parent {parent.get(c)})')
    for frame in set(parent) | links:
        seen, f = set(), frame
        while f != 'world':
            if f in seen or f not in parent:
                fail(path, f'frame {frame} does not reach world ({f})')
            seen.add(f)
            f = parent[f]
    return len(links)


def main():
    report = {}
    for arg in sys.argv[1:]:
        spec, _, attempts = arg.partition(':')
        path, _, outcome = spec.partition('=')
        p = Path(path)
        file = p
        if p.is_dir():
            if not (p / 'metadata.yaml').exists():
                fail(path, 'a bag directory without metadata.yaml')
            mcaps = sorted(p.glob('*.mcap'))
            if len(mcaps) != 1:
                fail(path, f'{len(mcaps)} .mcap files in the bag')
            file = mcaps[0]
        counts, frames, urdf, plan, marker_frames = read_with_mcap(path, file)
        known = {'world'} | {c for _, _, c in frames}
        if not marker_frames or marker_frames - known:
            fail(path, f'scene markers in frames not on /tf: {sorted(marker_frames - known)}')
        if read_with_rosbags(path) != counts:
            fail(path, 'rosbags and mcap-ros2-support count different messages')
        if p.is_dir() and read_with_rosbags(str(file)) != counts:
            fail(path, 'rosbags reads the bag and its .mcap differently')
        if urdf is None:
            fail(path, 'no /robot_description')
        links = check_tree(path, frames, urdf)
        if not plan or plan[-1][1] != 'outcome':
            fail(path, f'the last plan event is {plan[-1] if plan else None}, not the outcome')
        if outcome and plan[-1][2] != outcome:
            fail(path, f'outcome {plan[-1][2]!r}, want {outcome!r}')
        n_attempts = len({a for a, phase, _ in plan if phase == 'attempt'})
        if attempts and n_attempts < int(attempts):
            fail(path, f'{n_attempts} attempts, want at least {attempts}')
        report[path] = {'counts': counts, 'urdf_links': links, 'attempts': n_attempts,
                        'outcome': plan[-1][2]}
    print(json.dumps(report, indent=1, sort_keys=True))


if __name__ == '__main__':
    main()
