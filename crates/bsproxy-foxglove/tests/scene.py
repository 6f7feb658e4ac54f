"""The robot's 3D scene as an outside reader sees it, for the bridge's tests.

`scene.py mcap FILE URDF JOINTS`: reads a recording with the `mcap` package, decodes the
`foxglove.*` messages with the protobuf descriptors the file carries, and for every `/tf`
message checks the published frames against yourdfpy's forward kinematics of the URDF at the
joint angles of the positions message logged at the same time (JOINTS: a JSON file of
channel, ros_name, direction); prints one JSON report.

`scene.py ws URL SECONDS`: the same messages from the live WebSocket server (ws-protocol v1),
decoded with the descriptors its advertisement carries; prints their schemas and a sample."""

import asyncio
import base64
import json
import math
import struct
import sys

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

SCENE_TOPICS = ["/tf", "/robot/body", "/robot/feet", "/robot/imu"]


def decoder(name, descriptor_set):
    """The message class `name` from a serialized FileDescriptorSet."""
    files = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def matrix(translation, rotation):
    x, y, z, w = rotation.x, rotation.y, rotation.z, rotation.w
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    m[:3, 3] = [translation.x, translation.y, translation.z]
    return m


def published_poses(tf):
    """Every frame's pose in base_link, composed from the published parent-to-child frames."""
    by_child = {t.child_frame_id: t for t in tf.transforms}
    poses = {"base_link": np.eye(4)}

    def pose(frame):
        if frame not in poses:
            t = by_child[frame]
            poses[frame] = pose(t.parent_frame_id) @ matrix(t.translation, t.rotation)
        return poses[frame]

    for child in by_child:
        pose(child)
    return poses


def rotation_error(a, b):
    r = a[:3, :3].T @ b[:3, :3]
    return math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2)))


def from_mcap(path, urdf_path, joints_path):
    from mcap.reader import make_reader
    import yourdfpy

    joints = json.load(open(joints_path))
    robot = yourdfpy.URDF.load(urdf_path, load_meshes=False, build_collision_scene_graph=False)
    schemas, classes, positions, tfs, counts, samples = {}, {}, {}, [], {}, {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            schemas[topic] = {"name": schema.name if schema else None,
                              "encoding": schema.encoding if schema else None,
                              "message_encoding": channel.message_encoding}
            if topic == "/rcb3/body/positions":
                positions[message.log_time] = json.loads(message.data)["position"]
            elif topic in SCENE_TOPICS:
                if topic not in classes:
                    classes[topic] = decoder(schema.name, schema.data)
                decoded = classes[topic].FromString(message.data)
                if topic == "/tf":
                    tfs.append((message.log_time, decoded))
                else:
                    samples[topic] = decoded
            elif topic == "/robot_description":
                samples[topic] = json.loads(message.data)["data"]
    worst_position, worst_rotation, pairs, widest = 0.0, 0.0, 0, 0.0
    for at, tf in tfs:
        degrees = positions.get(at)
        if degrees is None:
            continue
        cfg = {j["ros_name"]: j["direction"] * math.radians(degrees[j["channel"]]) for j in joints}
        widest = max(widest, max(abs(a) for a in cfg.values()))
        robot.update_cfg(cfg)
        published = published_poses(tf)
        for link in robot.link_map:
            fk = robot.get_transform(link, "base_link")
            worst_position = max(worst_position, float(np.linalg.norm(fk[:3, 3] - published[link][:3, 3])))
            worst_rotation = max(worst_rotation, rotation_error(fk, published[link]))
        pairs += 1
    body = samples.get("/robot/body")
    feet = samples.get("/robot/feet")
    imu = samples.get("/robot/imu")
    limits = {j.name: [j.limit.lower, j.limit.upper] for j in robot.robot.joints if j.limit}
    print(json.dumps({
        "valid": bool(robot.validate()),
        "links": sorted(robot.link_map),
        "limits": limits,
        "schemas": schemas,
        "counts": counts,
        "pairs": pairs,
        "widest_joint_rad": widest,
        "worst_position_m": worst_position,
        "worst_rotation_rad": worst_rotation,
        "body_frames": sorted(e.frame_id for e in body.entities) if body else [],
        "feet": [{"frame": e.frame_id, "arrows": len(e.arrows), "spheres": len(e.spheres)}
                 for e in feet.entities] if feet else [],
        "imu_arrow": [{"frame": e.frame_id, "arrows": len(e.arrows)} for e in imu.entities] if imu else [],
        "description": samples.get("/robot_description"),
    }))


async def from_ws(url, seconds):
    import websockets

    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        await ws.recv()
        advertise = json.loads(await ws.recv())
        channels = {c["id"]: c for c in advertise["channels"]}
        subs = [{"id": i, "channelId": cid} for i, cid in enumerate(channels)]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        by_sub = {s["id"]: channels[s["channelId"]] for s in subs}
        classes, samples = {}, {}
        loop = asyncio.get_running_loop()
        end = loop.time() + seconds
        while loop.time() < end and len(samples) < len(SCENE_TOPICS) + 1:
            try:
                msg = await asyncio.wait_for(ws.recv(), end - loop.time())
            except asyncio.TimeoutError:
                break
            if not isinstance(msg, bytes) or msg[0] != 0x01:
                continue
            sub, _stamp = struct.unpack_from("<IQ", msg, 1)
            channel = by_sub[sub]
            topic, payload = channel["topic"], msg[13:]
            if topic in SCENE_TOPICS and channel["encoding"] == "protobuf":
                if topic not in classes:
                    classes[topic] = decoder(channel["schemaName"], base64.b64decode(channel["schema"]))
                decoded = classes[topic].FromString(payload)
                if topic == "/tf":
                    samples[topic] = sorted(t.child_frame_id for t in decoded.transforms)
                else:
                    samples[topic] = sorted(e.frame_id for e in decoded.entities)
            elif topic == "/robot_description":
                samples[topic] = len(json.loads(payload)["data"])
    print(json.dumps({
        "channels": {c["topic"]: {"schemaName": c["schemaName"], "encoding": c["encoding"],
                                  "schemaEncoding": c.get("schemaEncoding")}
                     for c in channels.values()},
        "samples": samples,
    }))


if __name__ == "__main__":
    if sys.argv[1] == "mcap":
        from_mcap(*sys.argv[2:5])
    else:
        asyncio.run(from_ws(sys.argv[2], float(sys.argv[3])))
