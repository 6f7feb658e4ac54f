#!/usr/bin/env python3
"""An outside ROS 2 subscriber for the bridge's [ros2] topics, written from rmw_zenoh's
published format (not from the bridge's code) with Zenoh's own Python package, `rosbags` for
the type hashes and the CDR decoding (its Jazzy and Kilted typestores) and `xxhash` for the
GIDs. It is the ROS 2 system's router: it listens on ENDPOINT, subscribes on each topic's
exact data key (no wildcard, as rmw_zenoh does) and on the bridge's own JSON stream of the
same readings, prints `ready`, and once the bridge has published for SECONDS reads the
domain's graph and checks everything field by field. It prints one JSON object: what it saw,
and `failures`, each a sentence.

    ros2_node.py ENDPOINT SECONDS SPEC_JSON

SPEC_JSON: {"domain": 0, "namespace": "/khr2", "node": "bsproxy",
            "topics": [{"topic": "/khr2/imu", "type": "sensor_msgs/msg/Imu",
                        "json": "bsproxy/khr2/imu/body/calibrated", "frame_id": "imu_link",
                        "depth": 10}, ...]}
"""
import json
import math
import struct
import sys
import threading
import time

import xxhash
import zenoh
from rosbags.typesys import Stores, get_typestore

endpoint, seconds, spec = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
domain = spec["domain"]
jazzy = get_typestore(Stores.ROS2_JAZZY)
kilted = get_typestore(Stores.ROS2_KILTED)
failures = []

# The RCB-3's positions (docs/protocol.md): 16384 is the centre, 300 counts are 90 degrees.
CENTRE, PER_90 = 16384, 300
STANDARD_GRAVITY = 9.80665
# The KHR-2HV's joints by RCB-3 channel, as the Webots model wires and turns them (its RCB-3
# simulator's channel_indices and each joint's axis, shared/research/robot-model-3d.md §1.2; the
# legs' ports agree with RoadNarrows' 2007 Fusion code, §1.4): a JointState names them as a URDF
# with axes +x, +y, +z does, so a joint whose Webots axis points the other way reads minus its
# servo's angle. Channels 4, 8, 9, 15 and 21..23 carry no servo and are not in the message.
KHR2 = {
    0: ("head_yaw", -1), 1: ("left_shoulder_pitch", -1), 2: ("left_shoulder_roll", 1),
    3: ("left_elbow", 1), 5: ("right_shoulder_pitch", 1), 6: ("right_shoulder_roll", 1),
    7: ("right_elbow", 1), 10: ("left_hip_roll", -1), 11: ("left_hip_pitch", -1),
    12: ("left_knee", -1), 13: ("left_ankle_pitch", 1), 14: ("left_ankle_roll", -1),
    16: ("right_hip_roll", -1), 17: ("right_hip_pitch", 1), 18: ("right_knee", 1),
    19: ("right_ankle_pitch", -1), 20: ("right_ankle_roll", -1),
}


def fail(text):
    failures.append(text)


def dds_name(ros_type):
    package, kind, name = ros_type.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def type_hash(ros_type):
    ours = jazzy.hash_rihs01(ros_type)
    if kilted.hash_rihs01(ros_type) != ours:
        fail(f"{ros_type}: Jazzy's and Kilted's hashes differ")
    return ours


def data_key(topic):
    return f"{domain}/{topic['topic'].strip('/')}/{dds_name(topic['type'])}/{type_hash(topic['type'])}"


conf = zenoh.Config.from_json5(json.dumps({
    "mode": "router",
    "listen": {"endpoints": [endpoint]},
    "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    "timestamping": {"enabled": {"router": True, "peer": True, "client": True}},
}))
lock = threading.Lock()
ros = {t["topic"]: [] for t in spec["topics"]}
plain = {t["json"]: {} for t in spec["topics"]}


def on_ros(topic):
    def callback(sample):
        attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
        with lock:
            ros[topic].append((sample.payload.to_bytes(), attachment, str(sample.key_expr)))
    return callback


def on_json(sample):
    body = json.loads(sample.payload.to_bytes())
    with lock:
        plain[str(sample.key_expr)][sample.timestamp.get_time_as_ntp64().as_nanos()] = body["values"]


with zenoh.open(conf) as session:
    subscribers = [session.declare_subscriber(data_key(t), on_ros(t["topic"])) for t in spec["topics"]]
    subscribers += [session.declare_subscriber(t["json"], on_json) for t in spec["topics"]]
    print("ready", flush=True)
    # Wait for the bridge's first sample on every topic, then SECONDS of them.
    until = time.time() + 60
    while time.time() < until and not all(ros.values()):
        time.sleep(0.01)
    time.sleep(seconds)
    tokens = [str(r.ok.key_expr) for r in session.liveliness().get(f"@ros2_lv/{domain}/**", timeout=3.0)
              if r.ok is not None]
    with lock:
        ros = {k: list(v) for k, v in ros.items()}
        plain = {k: dict(v) for k, v in plain.items()}

# The graph: one node token, one publisher token per topic, every field as rmw_zenoh reads it.
report = {"tokens": tokens, "messages": {k: len(v) for k, v in ros.items()}}
mangled_ns = spec["namespace"].replace("/", "%")
nodes = [t.split("/") for t in tokens if t.split("/")[5:6] == ["NN"]]
publishers = {}
for t in tokens:
    parts = t.split("/")
    if any(p == "" for p in parts):
        fail(f"token {t}: an empty part (rmw_zenoh refuses it)")
    if parts[0] != "@ros2_lv" or parts[1] != str(domain):
        fail(f"token {t}: not in @ros2_lv/{domain}")
    if parts[5:6] == ["MP"]:
        if len(parts) != 13:
            fail(f"token {t}: {len(parts)} parts, not 13")
            continue
        publishers[parts[9].replace("%", "/")] = (t, parts)
if len(nodes) != 1:
    fail(f"{len(nodes)} node tokens, not 1: {tokens}")
else:
    node = nodes[0]
    want = ["@ros2_lv", str(domain), node[2], node[3], node[3], "NN", "%", mangled_ns, spec["node"]]
    if node != want:
        fail(f"node token {'/'.join(node)}, not {'/'.join(want)}")
    zid = node[2]
    if not zid or any(c not in "0123456789abcdef" for c in zid):
        fail(f"node token: zid {zid} is not a Zenoh id")
entity_ids = set()
for topic in spec["topics"]:
    name = topic["topic"]
    if name not in publishers:
        fail(f"{name}: no publisher token among {tokens}")
        continue
    token, parts = publishers[name]
    if nodes and (parts[2] != nodes[0][2] or parts[3] != nodes[0][3]):
        fail(f"{name}: its token's zid/node id are not the node's")
    entity_ids.add(parts[4])
    if parts[6:9] != ["%", mangled_ns, spec["node"]]:
        fail(f"{name}: enclave, namespace, node are {parts[6:9]}")
    if parts[10] != dds_name(topic["type"]) or parts[11] != type_hash(topic["type"]):
        fail(f"{name}: type {parts[10]} hash {parts[11]}, not {topic['type']}'s")
    qos = parts[12].split(":")
    want_qos = ["1", "2", f"1,{topic['depth']}", ",", ",", ",,"]
    if qos != want_qos:
        fail(f"{name}: QoS {parts[12]}, not reliable, volatile, keep-last {topic['depth']} ({':'.join(want_qos)})")
    gid = xxhash.xxh3_128_digest(token.encode())[::-1]

    # Every sample: the attachment, the payload decoded by rosbags, the values the JSON stream
    # carried for the reading with the same stamp.
    sequences = []
    now = time.time_ns()
    for payload, attachment, key in ros[name]:
        if attachment is None or len(attachment) != 33:
            fail(f"{name}: attachment {attachment!r} is not 33 bytes")
            break
        seq, stamp = struct.unpack_from("<qq", attachment)
        sequences.append(seq)
        if attachment[16] != 16 or attachment[17:] != gid:
            fail(f"{name}: attachment GID {attachment[16:].hex()} is not 10 + XXH3-128 of {token}")
            break
        if abs(now - stamp) > 60e9:
            fail(f"{name}: attachment stamp {stamp} is not near now ({now})")
            break
        try:
            message = jazzy.deserialize_cdr(payload, topic["type"])
        except Exception as e:  # a payload rosbags cannot read is the failure to report
            fail(f"{name}: rosbags cannot decode {payload[:24].hex()}…: {e!r}")
            break
        if jazzy.serialize_cdr(message, topic["type"]) != payload:
            fail(f"{name}: the payload is not what rosbags writes for what it decodes")
            break
        values = plain[topic["json"]].get(stamp)
        if values is None:
            fail(f"{name}: seq {seq}: no JSON sample stamped {stamp}")
            break
        if topic["type"] == "std_msgs/msg/UInt16MultiArray":
            got = [int(v) for v in message.data]
            if got != values:
                fail(f"{name}: data {got}, the JSON stream {values}")
                break
            continue
        header = message.header
        if header.stamp.sec * 10**9 + header.stamp.nanosec != stamp:
            fail(f"{name}: header stamp {header.stamp} is not the attachment's {stamp}")
            break
        if header.frame_id != topic["frame_id"]:
            fail(f"{name}: frame_id {header.frame_id!r}, not {topic['frame_id']!r}")
            break
        if topic["type"] == "sensor_msgs/msg/Imu":
            a = message.linear_acceleration
            want = [(v - 128) / 64 * STANDARD_GRAVITY for v in values]
            if not all(math.isclose(g, w, abs_tol=1e-12) for g, w in zip([a.x, a.y, a.z], want)):
                fail(f"{name}: acceleration {[a.x, a.y, a.z]} m/s², the JSON stream {values} counts = {want}")
                break
            if message.orientation_covariance[0] != -1 or message.angular_velocity_covariance[0] != -1:
                fail(f"{name}: orientation and angular velocity are not marked unknown (covariance[0] = -1)")
                break
        else:
            want = [sign * math.radians((values[ch] - CENTRE) * 90 / PER_90) for ch, (_, sign) in KHR2.items()]
            if list(message.name) != [name for name, _ in KHR2.values()]:
                fail(f"{name}: joint names {list(message.name)}")
                break
            if not all(math.isclose(g, w, abs_tol=1e-12) for g, w in zip(message.position, want)) \
                    or len(message.position) != len(want):
                fail(f"{name}: positions {list(message.position)} rad, the JSON stream {values}")
                break
    if sequences[:1] != [1] or sequences != list(range(1, len(sequences) + 1)):
        fail(f"{name}: sequence numbers {sequences[:5]}…{sequences[-3:]} do not run from 1 without a gap")
if len(entity_ids) != len(spec["topics"]) or (nodes and nodes[0][3] in entity_ids):
    fail(f"entity ids {sorted(entity_ids)} are not distinct from each other and the node's")
report["failures"] = failures
print(json.dumps(report))
