#!/usr/bin/env python3
"""Subscribes to a bsproxy-zenoh robot with Zenoh's own Python package (pip install
eclipse-zenoh) and reports each stream: samples, rate by the samples' own timestamps, and
whether the timestamps increase.

    python3 subscribe.py tcp/127.0.0.1:7447 khr2 5      # endpoint, robot, seconds
"""
import json
import sys
import time

import zenoh

endpoint, robot, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
conf = zenoh.Config.from_json5(json.dumps({
    "mode": "client",
    "connect": {"endpoints": [endpoint]},
    "scouting": {"multicast": {"enabled": False}},
}))
stamps = {}
with zenoh.open(conf) as session:
    # The five lines a user needs: open, subscribe, read samples.
    sub = session.declare_subscriber(f"bsproxy/{robot}/*/*/*")
    end = time.time() + seconds
    while time.time() < end:
        sample = sub.try_recv()
        if sample is None:
            time.sleep(0.001)
            continue
        t = sample.timestamp.get_time_as_ntp64().as_secs_f64()
        stamps.setdefault(str(sample.key_expr), []).append(t)
report = {}
for key, ts in stamps.items():
    rate = (len(ts) - 1) / (ts[-1] - ts[0]) if len(ts) > 1 and ts[-1] > ts[0] else 0.0
    report[key] = {
        "samples": len(ts),
        "rate_hz": round(rate, 1),
        "increasing": all(b > a for a, b in zip(ts, ts[1:])),
    }
print(json.dumps(report, sort_keys=True))
