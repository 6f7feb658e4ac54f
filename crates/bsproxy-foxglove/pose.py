"""Draws the KHR-2 in a recorded pose, from the front and from the side, as an SVG: each
link's box where the recording's `/tf` (the bridge's forward kinematics of the URDF) puts it,
the box from its `/robot/body`, and the joints' frames as a stick figure. The figure stands on
its left foot, as the robot would: the sole is put flat on the floor where it stands when
straight. Needs the `mcap` and `protobuf` packages.

    python crates/bsproxy-foxglove/pose.py run.mcap docs/khr2-pose.svg [--at SECONDS]

Without --at it draws the moment the joints are furthest from standing straight."""

import sys

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

WIDTH, HEIGHT, SCALE = 640, 440, 900.0  # pixels, pixels per metre
FLOOR_Y = HEIGHT - 50
BASE_HEIGHT = 0.215  # base_link above the floor standing straight (the model's BASE_HEIGHT)
STANCE = "left_foot_link"
COLOURS = {"left": "#1f77b4", "right": "#d62728", "": "#555555"}
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def decoder(schema):
    files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def rotate(q, v):
    x, y, z, w = q
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (v[0] + w * tx + (y * tz - z * ty),
            v[1] + w * ty + (z * tx - x * tz),
            v[2] + w * tz + (x * ty - y * tx))


def turn(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def then(a, b):
    """Pose b in a's frame, as a pose in a's parent: (position, rotation)."""
    return tuple(p + o for p, o in zip(a[0], rotate(a[1], b[0]))), turn(a[1], b[1])


def inverse(a):
    q = (-a[1][0], -a[1][1], -a[1][2], a[1][3])
    return tuple(-c for c in rotate(q, a[0])), q


def poses(tf, straight=False):
    """Each frame's pose in base_link; `straight`: with every joint at zero."""
    by_child = {t.child_frame_id: t for t in tf.transforms}
    found = {"base_link": ((0.0, 0.0, 0.0), IDENTITY)}

    def pose(frame):
        if frame not in found:
            t = by_child[frame]
            rotation = IDENTITY if straight else (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w)
            local = ((t.translation.x, t.translation.y, t.translation.z), rotation)
            found[frame] = then(pose(t.parent_frame_id), local)
        return found[frame]

    for child in by_child:
        pose(child)
    return found, {c: t.parent_frame_id for c, t in by_child.items()}


def on_the_floor(tf):
    """Every frame's pose on the floor, the stance foot where it stands when straight."""
    now, parents = poses(tf)
    straight, _ = poses(tf, straight=True)
    floor_to_base = ((0.0, 0.0, BASE_HEIGHT), IDENTITY)
    floor_to_stance = then(floor_to_base, straight[STANCE])
    floor_to_base_now = then(floor_to_stance, inverse(now[STANCE]))
    return {f: then(floor_to_base_now, p) for f, p in now.items()}, parents


def bent(tf):
    return sum(1 - abs(t.rotation.w) for t in tf.transforms)


def read(path, at):
    frames, body, tf_class, body_class = [], None, None, None
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=["/tf", "/robot/body"]):
            if channel.topic == "/tf":
                tf_class = tf_class or decoder(schema)
                frames.append((message.log_time / 1e9, tf_class.FromString(message.data)))
            elif body is None:
                body_class = body_class or decoder(schema)
                body = body_class.FromString(message.data)
    if not frames:
        sys.exit(f"{path}: no /tf (a recording of bsproxy-foxglove with the joints' stream)")
    t0 = frames[0][0]
    if at is None:
        when, tf = max(frames, key=lambda f: bent(f[1]))
    else:
        when, tf = min(frames, key=lambda f: abs(f[0] - t0 - at))
    return tf, body, when - t0


def corners(pose, size):
    return [then(pose, ((sx * size.x / 2, sy * size.y / 2, sz * size.z / 2), IDENTITY))[0]
            for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]


def hull(points):
    points = sorted(set(points))
    if len(points) < 3:
        return points
    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower, upper = [], []
    for p in points:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(points):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def side_of(frame):
    return "left" if frame.startswith("left") else "right" if frame.startswith("right") else ""


def view(world, parents, body, front, left, title):
    """One view: from the front (the robot's left on the right) or from its left side."""
    centre = left + 160

    def xy(p):
        across = p[1] if front else p[0]
        return round(centre + across * SCALE, 1), round(FLOOR_Y - p[2] * SCALE, 1)

    out = [f'<text x="{centre}" y="24" font-size="14" text-anchor="middle">{title}</text>',
           f'<line x1="{left + 20}" y1="{FLOOR_Y}" x2="{left + 300}" y2="{FLOOR_Y}" stroke="#999"/>']
    # Far side first, so the near one is drawn over it.
    depth = (lambda e: -world[e.frame_id][0][0]) if front else (lambda e: world[e.frame_id][0][1])
    for entity in sorted(body.entities if body else [], key=depth):
        frame = world[entity.frame_id]
        for shape in list(entity.cubes) + list(entity.cylinders):
            local = ((shape.pose.position.x, shape.pose.position.y, shape.pose.position.z),
                     (shape.pose.orientation.x, shape.pose.orientation.y,
                      shape.pose.orientation.z, shape.pose.orientation.w))
            outline = hull([xy(c) for c in corners(then(frame, local), shape.size)])
            points = " ".join(f"{x},{y}" for x, y in outline)
            out.append(f'<polygon points="{points}" fill="{COLOURS[side_of(entity.frame_id)]}" '
                       f'fill-opacity="0.25" stroke="{COLOURS[side_of(entity.frame_id)]}" stroke-width="1"/>')
    for child, parent in parents.items():
        (x1, y1), (x2, y2) = xy(world[parent][0]), xy(world[child][0])
        out.append(f'<line x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" stroke="#222" stroke-width="2"/>')
        out.append(f'<circle cx="{x2}" cy="{y2}" r="2.5" fill="#222"/>')
    return out


def main():
    src, dst = sys.argv[1], sys.argv[2]
    at = float(sys.argv[sys.argv.index("--at") + 1]) if "--at" in sys.argv else None
    tf, body, when = read(src, at)
    world, parents = on_the_floor(tf)
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" '
           f'font-family="sans-serif">', '<rect width="100%" height="100%" fill="white"/>']
    svg += view(world, parents, body, True, 0, "front (its left in blue)")
    svg += view(world, parents, body, False, 320, "left side (facing right)")
    svg.append(f'<text x="{WIDTH / 2}" y="{HEIGHT - 14}" font-size="12" text-anchor="middle">'
               f'KHR-2HV at {when:.2f} s of {src.split("/")[-1]}, standing on its left foot</text>')
    svg.append("</svg>")
    with open(dst, "w") as f:
        f.write("\n".join(svg) + "\n")


main()
