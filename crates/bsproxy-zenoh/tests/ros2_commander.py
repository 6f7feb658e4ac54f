#!/usr/bin/env python3
"""An outside ROS 2 commander for the bridge's [ros2.commands], written from rmw_zenoh's
published format (shared/research/ros2-commands-rmw-zenoh.md), not from the bridge's code:
Zenoh's own Python package, rosbags for the type hashes and the CDR. It does what `ros2 topic
pub` and `ros2 service call` do: a node token and a publisher token (`MP`) per command topic,
samples on the exact data key with the 33-byte attachment (sequence from 1, stamp, GID =
XXH3-128 of the token), and service calls as one get with the attachment, target
ALL_COMPLETE, after waiting for the service's `SS` token as `ros2 service call` does.

    ros2_commander.py ENDPOINT DOMAIN NAMESPACE [CA CERTDIR]

It reads one JSON step a line on stdin and answers each with one JSON line:
    {"op": "command", "names": [...], "positions": [...], "velocities": [...]}
    {"op": "trajectory", "names": [...], "points": [[[positions...], seconds], ...]}
    {"op": "call", "service": "stop" | "play/motion_1"}
    {"op": "raw", "topic": "joint_command", "payload": "hex", "attachment": true|false}
    {"op": "drop"}      # the publishers' tokens undeclared: the node ended
"""
import json
import struct
import sys
import time

import numpy as np
import xxhash
import zenoh
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

endpoint, domain, namespace = sys.argv[1], int(sys.argv[2]), sys.argv[3].rstrip("/")
store = get_typestore(Stores.ROS2_JAZZY)
# rosbags' stores have no std_srvs: the response as its .srv file defines it.
store.register(get_types_from_msg("bool success\nstring message", "std_srvs/msg/Trigger_Response"))
TRIGGER_HASH = "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f"
TYPES = {"joint_command": "sensor_msgs/msg/JointState", "joint_trajectory": "trajectory_msgs/msg/JointTrajectory"}

link = {}
if len(sys.argv) > 5:
    ca, certdir = sys.argv[4], sys.argv[5]
    link = {"tls": {"root_ca_certificate": ca, "verify_name_on_connect": False,
                    "connect_certificate": f"{certdir}/client.pem",
                    "connect_private_key": f"{certdir}/client.key", "enable_mtls": True}}
conf = zenoh.Config.from_json5(json.dumps({
    "mode": "client",
    "connect": {"endpoints": [endpoint], "timeout_ms": 5000},
    "scouting": {"multicast": {"enabled": False}},
    "transport": {"link": link},
}))


def dds(ros_type):
    package, kind, name = ros_type.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def key(topic, ros_type, hash_=None):
    return f"{domain}/{namespace.strip('/')}/{topic}/{dds(ros_type)}/{hash_ or store.hash_rihs01(ros_type)}"


def say(obj):
    print(json.dumps(obj), flush=True)


session = zenoh.open(conf)
zid = str(session.zid())
node = "_ros2cli_commander"
mangled_ns = namespace.replace("/", "%") or "%"
node_token = session.liveliness().declare_token(f"@ros2_lv/{domain}/{zid}/0/0/NN/%/{mangled_ns}/{node}")
publishers = {}
for entity, (topic, ros_type) in enumerate(TYPES.items(), start=1):
    mangled = f"{namespace}/{topic}".replace("/", "%")
    token = (f"@ros2_lv/{domain}/{zid}/0/{entity}/MP/%/{mangled_ns}/{node}/{mangled}/{dds(ros_type)}/"
             f"{store.hash_rihs01(ros_type)}/1:2:1,10:,:,:,,")
    publishers[topic] = {"token": token, "live": session.liveliness().declare_token(token),
                         "gid": xxhash.xxh3_128_digest(token.encode())[::-1], "seq": 0,
                         "pub": session.declare_publisher(key(topic, ros_type))}


def graph():
    return [str(r.ok.key_expr) for r in session.liveliness().get(f"@ros2_lv/{domain}/**", timeout=2.0)
            if r.ok is not None]


def wait_for(kind, name, seconds=20):
    """As `ros2 topic pub` waits for a matching subscription, `ros2 service call` for the service."""
    mangled = f"{namespace}/{name}".replace("/", "%")
    until = time.time() + seconds
    while time.time() < until:
        if any(t.split("/")[5:6] == [kind] and t.split("/")[9:10] == [mangled] for t in graph()):
            return True
        time.sleep(0.1)
    return False


def attachment(seq, gid):
    return struct.pack("<qqB", seq, time.time_ns(), 16) + gid


def publish(topic, payload, with_attachment=True):
    p = publishers[topic]
    p["seq"] += 1
    payload = bytes(payload)
    if with_attachment:
        p["pub"].put(payload, attachment=attachment(p["seq"], p["gid"]))
    else:
        p["pub"].put(payload)


def header():
    stamp = store.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
    return store.types["std_msgs/msg/Header"](stamp=stamp, frame_id="")


def floats(values):
    return np.array(values, dtype=np.float64)


def joint_state(names, positions, velocities):
    m = store.types["sensor_msgs/msg/JointState"](
        header=header(), name=names, position=floats(positions), velocity=floats(velocities),
        effort=floats([]))
    return store.serialize_cdr(m, "sensor_msgs/msg/JointState")


def trajectory(names, points):
    point = store.types["trajectory_msgs/msg/JointTrajectoryPoint"]
    duration = store.types["builtin_interfaces/msg/Duration"]
    pts = [point(positions=floats(p), velocities=floats([]), accelerations=floats([]), effort=floats([]),
                 time_from_start=duration(sec=int(t), nanosec=int(round((t % 1) * 1e9))))
           for p, t in points]
    m = store.types["trajectory_msgs/msg/JointTrajectory"](header=header(), joint_names=names, points=pts)
    return store.serialize_cdr(m, "trajectory_msgs/msg/JointTrajectory")


client_gid = xxhash.xxh3_128_digest(f"{zid}/client".encode())[::-1]
calls = 0


def call(service):
    global calls
    if not wait_for("SS", service):
        return {"error": f"no SS token for {service}"}
    calls += 1
    replies = []
    for reply in session.get(key(service, "std_srvs/srv/Trigger", TRIGGER_HASH),
                             payload=bytes([0, 1, 0, 0, 0]), attachment=attachment(calls, client_gid),
                             target=zenoh.QueryTarget.ALL_COMPLETE, timeout=10.0):
        if reply.ok is None:
            replies.append({"error": reply.err.payload.to_string()})
            continue
        a = reply.ok.attachment.to_bytes() if reply.ok.attachment is not None else b""
        response = store.deserialize_cdr(reply.ok.payload.to_bytes(), "std_srvs/msg/Trigger_Response")
        seq = struct.unpack_from("<q", a)[0] if len(a) == 33 else None
        replies.append({"success": bool(response.success), "message": response.message,
                        "seq": seq, "sent_seq": calls, "gid_paired": a[17:] == client_gid})
    return {"replies": replies}


say({"ready": all(wait_for("MS", topic) for topic in TYPES)})
for line in sys.stdin:
    step = json.loads(line)
    op = step["op"]
    if op == "command":
        publish("joint_command", joint_state(step["names"], step["positions"], step.get("velocities", [])))
        say({"sent": op})
    elif op == "trajectory":
        publish("joint_trajectory", trajectory(step["names"], step["points"]))
        say({"sent": op})
    elif op == "raw":
        publish(step["topic"], bytes.fromhex(step["payload"]), step.get("attachment", True))
        say({"sent": op})
    elif op == "call":
        say(call(step["service"]))
    elif op == "drop":
        for p in publishers.values():
            p["live"].undeclare()
        say({"dropped": True})
session.close()
