"""The Foxglove bridge under viewers, for BENCHMARKS.md: `bsproxy --sim` (release, the
robot's timing), `bsproxy-foxglove` (release) serving one live viewer that reads everything
and one stalled viewer that subscribes and never reads, for SECONDS; every INTERVAL the
bridge's resident memory, and at the end its CPU time per message the live viewer received.

    python crates/bsproxy-foxglove/bench/viewers.py [SECONDS] [INTERVAL]
"""

import asyncio
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import websockets

ROOT = Path(__file__).resolve().parents[3]
PROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
TICK = os.sysconf("SC_CLK_TCK")


def start(cmd, pattern):
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    for line in proc.stderr:
        found = re.search(pattern, line)
        if found:
            threading.Thread(target=lambda: [None for _ in proc.stderr], daemon=True).start()
            return proc, found.group(1)
    raise SystemExit(f"{cmd[0]} did not start")


def rss_kib(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def cpu_s(pid):
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


async def subscribe(ws):
    await ws.recv()
    advertise = json.loads(await ws.recv())
    subs = [{"id": i, "channelId": c["id"]} for i, c in enumerate(advertise["channels"])]
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))


async def run(url, seconds, interval, pid):
    stalled = await websockets.connect(url, subprotocols=PROTOCOLS, max_queue=1, close_timeout=0.5)
    await subscribe(stalled)
    received = 0
    samples = []
    async with websockets.connect(url, subprotocols=PROTOCOLS, max_size=None) as live:
        await subscribe(live)
        cpu0, t0 = cpu_s(pid), time.monotonic()
        next_at = t0
        while time.monotonic() - t0 < seconds:
            if time.monotonic() >= next_at:
                samples.append((round(time.monotonic() - t0), rss_kib(pid)))
                next_at += interval
            msg = await asyncio.wait_for(live.recv(), 5)
            if isinstance(msg, bytes):
                received += 1
        took = time.monotonic() - t0
        cpu = cpu_s(pid) - cpu0
    samples.append((round(took), rss_kib(pid)))
    await stalled.close()
    return received, took, cpu, samples


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 600
    interval = float(sys.argv[2]) if len(sys.argv) > 2 else 60
    daemon, addr = start([str(ROOT / "target/release/bsproxy"), "--sim", "--listen", "127.0.0.1:0"],
                         r"listening on (127\.0\.0\.1:\d+)")
    bridge, ws = start([str(ROOT / "target/release/bsproxy-foxglove"), "--bsproxy", addr,
                        "--listen", "127.0.0.1:0"], r"(ws://\S+?);?$")
    try:
        received, took, cpu, samples = asyncio.run(run(ws, seconds, interval, bridge.pid))
    finally:
        bridge.terminate()
        daemon.terminate()
    print(f"{received} messages to the live viewer in {took:.0f} s ({received / took:.0f}/s), "
          f"beside a stalled viewer")
    print(f"bridge CPU {cpu:.2f} s: {cpu / received * 1e6:.0f} us per message")
    print("bridge RSS (s, KiB): " + ", ".join(f"{t}: {k}" for t, k in samples))


main()
