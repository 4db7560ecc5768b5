#!/usr/bin/env python3
"""Checks Cogent's run logs with readers Cogent did not write: rosbags (AnyReader) and the
mcap / mcap-ros2-support packages. Each argument is FILE.mcap or a rosbag2 directory,
optionally followed by `=OUTCOME` (completed or failed) and `:ATTEMPTS` (the least number of
attempts the run must show). Prints {path: {topic: messages}} as JSON; exits 1 on the first
failed check, naming it."""

import json
import struct
import sys
import zlib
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


def png_size(path, topic, data):
    """Width and height of a PNG, from its IHDR, after inflating every IDAT (stdlib zlib) and
    checking the scanlines fill the image (8-bit RGB or RGBA, no interlace)."""
    data = bytes(data)
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        fail(path, f'{topic}: not a PNG')
    pos, width, height, idat, channels = 8, None, None, b'', None
    while pos + 8 <= len(data):
        length, kind = struct.unpack('>I4s', data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        crc = struct.unpack('>I', data[pos + 8 + length:pos + 12 + length])[0]
        if zlib.crc32(kind + body) != crc:
            fail(path, f'{topic}: PNG chunk {kind!r} has a bad CRC')
        if kind == b'IHDR':
            width, height, depth, colour, _, _, interlace = struct.unpack('>IIBBBBB', body)
            channels = {2: 3, 6: 4}.get(colour)
            if depth != 8 or channels is None or interlace != 0:
                fail(path, f'{topic}: PNG depth {depth} colour type {colour} interlace {interlace}')
        elif kind == b'IDAT':
            idat += body
        elif kind == b'IEND':
            break
        pos += 12 + length
    if width is None:
        fail(path, f'{topic}: PNG without IHDR')
    raw = zlib.decompress(idat)
    if len(raw) != height * (1 + width * channels):
        fail(path, f'{topic}: PNG pixels are {len(raw)} bytes, not {height}x{width}x{channels}')
    return width, height


def check_camera(path, topic, decoded, infos, cameras):
    """Checks a camera info (K, P, the principal point) or an image (PNG of its size) and
    tallies the images per camera."""
    name = topic.split('/')[2]
    if topic.endswith('/camera_info'):
        k, p = list(decoded.k), list(decoded.p)
        if len(k) != 9 or len(p) != 12 or k[8] != 1.0 or k[0] <= 0 or k[4] <= 0:
            fail(path, f'{topic}: K {k}')
        if p[:3] != k[:3] or p[4:7] != k[3:6] or p[8:11] != k[6:9]:
            fail(path, f'{topic}: P {p} is not [K | 0] for K {k}')
        if not (0 <= k[2] < decoded.width and 0 <= k[5] < decoded.height):
            fail(path, f'{topic}: principal point outside {decoded.width}x{decoded.height}')
        infos[name] = decoded
        return
    if decoded.format != 'png':
        fail(path, f'{topic}: format {decoded.format!r}')
    w, h = png_size(path, topic, decoded.data)
    cam = cameras.setdefault(name, {'frame': decoded.header.frame_id, 'images': 0,
                                    'width': w, 'height': h, 'stamps': []})
    cam['images'] += 1
    cam['stamps'].append(decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec)
    cam['min_png_bytes'] = min(cam.get('min_png_bytes', len(decoded.data)), len(decoded.data))


def read_with_mcap(path, file):
    """Profile, encodings, QoS, stamps; every message decoded by mcap-ros2-support."""
    counts, frames, urdf, plan, marker_frames = {}, [], None, [], set()
    cameras, infos, pending = {}, {}, {}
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
            if topic.startswith('/camera/'):
                name = topic.split('/')[2]
                key = (name, decoded.header.stamp.sec, decoded.header.stamp.nanosec)
                kind = 'image' if topic.endswith('/image/compressed') else 'info'
                pending.setdefault(key, {})[kind] = (topic, decoded)
            if topic == '/robot_description':
                urdf = decoded.data
            if topic == '/cogent/plan':
                plan.append((decoded.attempt, decoded.phase, decoded.outcome))
    for key in sorted(pending):
        pair = pending[key]
        if set(pair) != {'image', 'info'}:
            fail(path, f'camera {key[0]} at {key[1]}.{key[2]:09}: only {sorted(pair)}')
        (itopic, img), (ctopic, info) = pair['image'], pair['info']
        if img.header.frame_id != info.header.frame_id:
            fail(path, f'{itopic}: frame {img.header.frame_id!r}, camera info '
                       f'{info.header.frame_id!r}')
        check_camera(path, ctopic, info, infos, cameras)
        check_camera(path, itopic, img, infos, cameras)
        cam = cameras[key[0]]
        if (cam['width'], cam['height']) != (info.width, info.height):
            fail(path, f'{itopic}: the PNG is {cam["width"]}x{cam["height"]}, '
                       f'the camera {info.width}x{info.height}')
    for cam in cameras.values():
        st = cam.pop('stamps')
        cam['period_s'] = (st[-1] - st[0]) / 1e9 / max(1, len(st) - 1)
    return counts, frames, urdf, plan, marker_frames, cameras


def read_with_rosbags(path):
    counts = {}
    with AnyReader([Path(path)]) as reader:
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.msgtype == 'sensor_msgs/msg/CompressedImage':
                png_size(path, conn.topic, msg.data)
            if conn.msgtype == 'sensor_msgs/msg/CameraInfo' and \
                    (len(msg.k) != 9 or len(msg.p) != 12 or msg.width == 0):
                fail(path, f'rosbags reads {conn.topic} as K {msg.k} P {msg.p}')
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
        counts, frames, urdf, plan, marker_frames, cameras = read_with_mcap(path, file)
        parents = {c: p for _, p, c in frames}
        for name, cam in cameras.items():
            chain, f = [cam['frame']], cam['frame']
            while f in parents and len(chain) < 32:
                f = parents[f]
                chain.append(f)
            if chain[-1] != 'world':
                fail(path, f'camera {name}: frame {cam["frame"]} does not reach world ({chain})')
            cam['chain'] = chain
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
                        'outcome': plan[-1][2], 'cameras': cameras}
    print(json.dumps(report, indent=1, sort_keys=True))


if __name__ == '__main__':
    main()
