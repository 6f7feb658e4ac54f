#!/usr/bin/env python3
"""An outside ROS 2 node for the bridge's robot model, written from rmw_zenoh's published
format with Zenoh's own Python package (and its zenoh.ext advanced subscriber, the one
rmw_zenoh's transient-local subscriptions are), rosbags for the type hashes and CDR, and the
URDF read as XML. It is the ROS 2 system's router on ENDPOINT: it prints `ready`, waits for
the bridge's robot_description publisher to be in the graph, then, a late subscriber, asks
for the transient-local topics (robot_description, /tf_static) and listens to /tf and
joint_states. Each /tf is checked against the URDF: every joint's child frame at the joint's
origin, turned about its axis by the angle the joint_states message of the same stamp gives.
Prints one JSON report with `failures`, each a sentence.

    ros2_model.py ENDPOINT DOMAIN NAMESPACE URDF
"""
import json
import math
import struct
import sys
import threading
import time
import xml.etree.ElementTree as ET

import xxhash
import zenoh
import zenoh.ext
from rosbags.typesys import Stores, get_typestore

endpoint, domain, namespace, urdf_path = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
store = get_typestore(Stores.ROS2_JAZZY)
failures = []
STRING, TF, JOINTS = "std_msgs/msg/String", "tf2_msgs/msg/TFMessage", "sensor_msgs/msg/JointState"


def dds_name(ros_type):
    package, kind, name = ros_type.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def key(topic, ros_type):
    return f"{domain}/{topic.strip('/')}/{dds_name(ros_type)}/{store.hash_rihs01(ros_type)}"


DESCRIPTION = namespace.rstrip("/") + "/robot_description"
# The URDF's movable joints: child link -> (joint, origin, axis).
joints = {}
for j in ET.parse(urdf_path).getroot().iter("joint"):
    if j.get("type") == "revolute":
        xyz = [float(v) for v in j.find("origin").get("xyz").split()]
        axis = [float(v) for v in j.find("axis").get("xyz").split()]
        joints[j.find("child").get("link")] = (j.get("name"), xyz, axis)

conf = zenoh.Config.from_json5(json.dumps({
    "mode": "router",
    "listen": {"endpoints": [endpoint]},
    "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    "timestamping": {"enabled": {"router": True, "peer": True, "client": True}},
}))
lock = threading.Lock()
got = {"description": [], "static": [], "tf": [], "joints": []}


def keep(name):
    def callback(sample):
        attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
        with lock:
            got[name].append((sample.payload.to_bytes(), attachment))
    return callback


def tokens(session):
    return [str(r.ok.key_expr) for r in session.liveliness().get(f"@ros2_lv/{domain}/**", timeout=2.0)
            if r.ok is not None]


def token_of(all_tokens, topic):
    mangled = topic.replace("/", "%")
    return next((t for t in all_tokens if t.split("/")[5:6] == ["MP"] and t.split("/")[9] == mangled), None)


with zenoh.open(conf) as session:
    print("ready", flush=True)
    until = time.time() + 60
    graph = []
    while time.time() < until and token_of(graph, DESCRIPTION) is None:
        graph = tokens(session)
    # Late: the description was put when the bridge started, before anyone listened.
    time.sleep(1.0)
    history = zenoh.ext.HistoryConfig(detect_late_publishers=True, max_samples=1)
    late = [
        zenoh.ext.declare_advanced_subscriber(session, key(DESCRIPTION, STRING), keep("description"),
                                              history=history, subscriber_detection=True),
        zenoh.ext.declare_advanced_subscriber(session, key("/tf_static", TF), keep("static"),
                                              history=history, subscriber_detection=True),
    ]
    live = [session.declare_subscriber(key("/tf", TF), keep("tf")),
            session.declare_subscriber(key(namespace.rstrip("/") + "/joint_states", JOINTS), keep("joints"))]
    until = time.time() + 20
    while time.time() < until and not (got["description"] and got["static"] and len(got["tf"]) >= 50):
        time.sleep(0.05)
    graph = tokens(session)
    with lock:
        got = {k: list(v) for k, v in got.items()}

report = {"counts": {k: len(v) for k, v in got.items()}}
qos = {}
for topic, ros_type, name in [(DESCRIPTION, STRING, "description"), ("/tf_static", TF, "static"), ("/tf", TF, "tf")]:
    token = token_of(graph, topic)
    if token is None:
        failures.append(f"{topic}: no publisher token")
        continue
    parts = token.split("/")
    qos[topic] = parts[12]
    if parts[10] != dds_name(ros_type) or parts[11] != store.hash_rihs01(ros_type):
        failures.append(f"{topic}: token type {parts[10]} {parts[11]}")
    gid = xxhash.xxh3_128_digest(token.encode())[::-1]
    for payload, attachment in got[name][:50]:
        if attachment is None or len(attachment) != 33 or attachment[17:] != gid:
            failures.append(f"{topic}: attachment {attachment!r} is not 33 bytes ending in the GID of {token}")
            break
report["qos"] = qos


def decoded(name, ros_type):
    out = []
    for payload, _ in got[name]:
        try:
            out.append(store.deserialize_cdr(payload, ros_type))
        except Exception as e:  # what rosbags cannot read is the failure to report
            failures.append(f"{name}: rosbags cannot decode it: {e!r}")
            break
    return out


def frames(message):
    return [{"parent": t.header.frame_id, "child": t.child_frame_id,
             "translation": [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z],
             "rotation": [t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                          t.transform.rotation.w]} for t in message.transforms]


descriptions = decoded("description", STRING)
report["description"] = descriptions[0].data if descriptions else None
statics = decoded("static", TF)
report["static"] = frames(statics[0]) if statics else None
angles_at = {}
for m in decoded("joints", JOINTS):
    angles_at[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = dict(zip(m.name, m.position))
checked, worst = 0, 0.0
for m in decoded("tf", TF):
    stamps = {t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in m.transforms}
    angles = angles_at.get(next(iter(stamps))) if len(stamps) == 1 else None
    if angles is None:
        continue
    for f in frames(m):
        joint = joints.get(f["child"])
        if joint is None:
            failures.append(f"/tf: {f['child']} is no movable joint's child in the URDF")
            continue
        name, origin, axis = joint
        half = angles[name] / 2
        want = [a * math.sin(half) for a in axis] + [math.cos(half)]
        worst = max(worst, max(abs(a - b) for a, b in zip(f["translation"] + f["rotation"], origin + want)))
    checked += 1
report["tf_checked"] = checked
report["tf_worst"] = worst
report["tf_children"] = sorted(f["child"] for f in frames(decoded("tf", TF)[0])) if got["tf"] else []
report["failures"] = failures
print(json.dumps(report))
