"""An outside Foxglove viewer (the `websockets` package, the ws-protocol v1) for the bridge's
tests: `viewer.py URL SECONDS [--hostile] [--stalled N]`. It takes serverInfo and the advertised
channels, subscribes to every one, decodes the binary message frames for SECONDS and prints one
JSON report: the channels with their schemas, and per topic the message count and whether the
timestamps increased. Beside it, `--hostile` sends what a broken or malicious viewer would
(garbage, an unknown op, a subscription to a channel that does not exist, an oversized
message) and reports the status answers; `--stalled N` opens N viewers that subscribe to
everything and never read."""

import asyncio
import json
import os
import ssl
import struct
import sys
import time

import websockets

# The SDK's current release negotiates the ws-protocol v1 messages under the name
# foxglove.sdk.v1 (and refuses a client offering only the older foxglove.websocket.v1); the
# Foxglove app offers both.
PROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
# wss:// against the robot's CA (BSPROXY_CA, the ca.pem `bsproxy-cli cert init` wrote).
TLS = ssl.create_default_context(cafile=os.environ["BSPROXY_CA"]) if os.environ.get("BSPROXY_CA") else None
MESSAGE_DATA = 0x01


async def stalled(url, n):
    held = []
    for _ in range(n):
        ws = await websockets.connect(
            url, subprotocols=PROTOCOLS, max_queue=1, max_size=None, close_timeout=0.5
        )
        server_info = json.loads(await ws.recv())
        advertise = json.loads(await ws.recv())
        subs = [{"id": i, "channelId": c["id"]} for i, c in enumerate(advertise["channels"])]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        held.append(ws)  # and never read again
    return held


async def hostile(url):
    answers = []
    async with websockets.connect(url, subprotocols=PROTOCOLS, max_size=None, ssl=TLS if url.startswith('wss') else None) as ws:
        await ws.recv()
        await ws.recv()
        for bad in [
            "this is not JSON",
            json.dumps({"op": "teleport", "to": "mars"}),
            json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99999}]}),
            json.dumps({"op": "subscribe"}),
            b"\x07garbage binary",
            "x" * (2 * 1024 * 1024),
        ]:
            try:
                await ws.send(bad)
            except websockets.ConnectionClosed:
                answers.append("closed")
                break
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            try:
                msg = await asyncio.wait_for(ws.recv(), deadline - time.monotonic())
            except (asyncio.TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(msg, str):
                op = json.loads(msg).get("op")
                if op == "status":
                    answers.append(json.loads(msg))
    return answers


async def main():
    url, seconds = sys.argv[1], float(sys.argv[2])
    n_stalled = int(sys.argv[sys.argv.index("--stalled") + 1]) if "--stalled" in sys.argv else 0
    held = await stalled(url, n_stalled) if n_stalled else []
    hostile_answers = await hostile(url) if "--hostile" in sys.argv else None
    async with websockets.connect(url, subprotocols=PROTOCOLS, max_size=None, ssl=TLS if url.startswith('wss') else None) as ws:
        server_info = json.loads(await ws.recv())
        advertise = json.loads(await ws.recv())
        assert server_info["op"] == "serverInfo", server_info
        assert advertise["op"] == "advertise", advertise
        channels = {c["id"]: c for c in advertise["channels"]}
        subs = [{"id": i, "channelId": cid} for i, cid in enumerate(channels)]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        by_sub = {s["id"]: channels[s["channelId"]]["topic"] for s in subs}
        counts, last, increasing, sample = {}, {}, {}, {}
        start = time.monotonic()
        first_at = None
        while time.monotonic() - start < seconds:
            try:
                msg = await asyncio.wait_for(ws.recv(), seconds)
            except asyncio.TimeoutError:
                break
            if not isinstance(msg, bytes) or msg[0] != MESSAGE_DATA:
                continue
            sub, stamp = struct.unpack_from("<IQ", msg, 1)
            topic = by_sub[sub]
            # The 3D scene's channels are protobuf (scene.py reads them); the rest JSON.
            json_channel = [c for c in channels.values() if c["topic"] == topic][0]["encoding"] == "json"
            payload = json.loads(msg[13:]) if json_channel else len(msg) - 13
            if first_at is None:
                first_at = time.monotonic()
            counts[topic] = counts.get(topic, 0) + 1
            increasing[topic] = increasing.get(topic, True) and stamp > last.get(topic, 0)
            last[topic] = stamp
            sample[topic] = payload
        took = time.monotonic() - (first_at or start)
    for ws in held:
        await ws.close()
    print(json.dumps({
        "server": server_info.get("name"),
        "subprotocol": ws.subprotocol,
        "channels": [
            {"topic": c["topic"], "encoding": c["encoding"], "schemaName": c["schemaName"],
             "schemaEncoding": c.get("schemaEncoding"),
             "schema": json.loads(c["schema"]) if c.get("schemaEncoding") == "jsonschema" else None}
            for c in channels.values()
        ],
        "counts": counts,
        "increasing": increasing,
        "sample": sample,
        "seconds": took,
        "hostile": hostile_answers,
    }))


asyncio.run(main())
