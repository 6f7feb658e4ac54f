"""Plots a recorded run: both feet's total pressure and the IMU's three axes over time, from an
MCAP file `bsproxy-foxglove --record` wrote, as an SVG (no plotting library: the `mcap`
package reads the file, the drawing is a few lines of SVG).

    python3 crates/bsproxy-foxglove/plot.py run.mcap docs/run.svg
"""

import json
import sys

from mcap.reader import make_reader

WIDTH, HEIGHT, MARGIN = 900, 520, 60
PANEL = (HEIGHT - 3 * MARGIN) / 2
COLOURS = {"left": "#1f77b4", "right": "#d62728", "x": "#2ca02c", "y": "#9467bd", "z": "#ff7f0e"}


def series(path):
    feet, imu = {}, {"x": [], "y": [], "z": []}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            t = message.log_time / 1e9
            topic = channel.topic
            if topic.endswith("/status") or channel.message_encoding != "json":
                continue
            body = json.loads(message.data)
            if topic.startswith("/foot/"):
                feet.setdefault(topic.split("/")[2], []).append((t, body["total"]))
            elif topic.startswith("/imu/"):
                for axis in "xyz":
                    imu[axis].append((t, body[axis]))
    return feet, imu


def polyline(points, t0, t1, lo, hi, top, colour):
    def xy(t, v):
        x = MARGIN + (t - t0) / (t1 - t0) * (WIDTH - 2 * MARGIN)
        y = top + PANEL - (v - lo) / (hi - lo) * PANEL
        return f"{x:.1f},{y:.1f}"

    pts = " ".join(xy(t, v) for t, v in points)
    return f'<polyline fill="none" stroke="{colour}" stroke-width="1.2" points="{pts}"/>'


def ticks(t0, t1, top):
    """A tick and its label each whole second (every fifth past 30 s), under a panel."""
    span = t1 - t0
    step = 1 if span <= 30 else 5
    out = []
    for s in range(0, int(span) + 1, step):
        x = MARGIN + s / span * (WIDTH - 2 * MARGIN)
        bottom = top + PANEL
        out.append(f'<line x1="{x:.1f}" y1="{bottom}" x2="{x:.1f}" y2="{bottom + 4}" stroke="#999"/>')
        out.append(f'<text x="{x:.1f}" y="{bottom + 14}" font-size="10" text-anchor="middle">{s} s</text>')
    return out


def panel(title, lines, t0, t1, top, unit):
    values = [v for pts in lines.values() for _, v in pts]
    lo, hi = min(values), max(values)
    if hi == lo:
        hi = lo + 1
    out = [
        f'<rect x="{MARGIN}" y="{top}" width="{WIDTH - 2 * MARGIN}" height="{PANEL}" fill="none" stroke="#999"/>',
        f'<text x="{MARGIN}" y="{top - 8}" font-size="14">{title}</text>',
        f'<text x="{MARGIN - 6}" y="{top + 10}" font-size="11" text-anchor="end">{hi:.4g}</text>',
        f'<text x="{MARGIN - 6}" y="{top + PANEL}" font-size="11" text-anchor="end">{lo:.4g}</text>',
        f'<text x="{WIDTH - MARGIN}" y="{top - 8}" font-size="11" text-anchor="end">{unit}</text>',
    ]
    out += ticks(t0, t1, top)
    for i, (name, pts) in enumerate(sorted(lines.items())):
        out.append(polyline(pts, t0, t1, lo, hi, top, COLOURS.get(name, "#000")))
        out.append(
            f'<text x="{MARGIN + 10 + 70 * i}" y="{top + PANEL + 30}" font-size="12" '
            f'fill="{COLOURS.get(name, "#000")}">{name}</text>'
        )
    return out


def main():
    path, out = sys.argv[1], sys.argv[2]
    feet, imu = series(path)
    times = [t for pts in list(feet.values()) + list(imu.values()) for t, _ in pts]
    t0, t1 = min(times), max(times)
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" font-family="sans-serif">',
           '<rect width="100%" height="100%" fill="white"/>']
    svg += panel("Foot pressure, total of 8 sensors", feet, t0, t1, MARGIN, "counts")
    svg += panel("IMU acceleration", imu, t0, t1, 2 * MARGIN + PANEL, "g")
    svg.append(f'<text x="{WIDTH / 2}" y="{HEIGHT - 12}" font-size="12" text-anchor="middle">'
               f'{t1 - t0:.1f} s of {path.split("/")[-1]}</text>')
    svg.append("</svg>")
    with open(out, "w") as f:
        f.write("\n".join(svg) + "\n")


main()
