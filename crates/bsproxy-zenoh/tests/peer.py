#!/usr/bin/env python3
"""An outside Zenoh peer, written against Zenoh's own Python package, for the access tests: it
connects as a client over TLS with the certificate in CERTDIR (or with none: `-`), prints
`ready` once connected (and subscribed, for watch), does one thing, and prints what happened
as one JSON object.

    peer.py ENDPOINT CA CERTDIR command KEY PAYLOAD   # the replies to one query
    peer.py ENDPOINT CA CERTDIR forge ROBOT SECONDS   # puts forged samples, hijacks queryables
    peer.py ENDPOINT CA CERTDIR watch ROBOT SECONDS   # counts the samples it receives
"""
import json
import sys
import time

import zenoh

endpoint, ca, certdir, action = sys.argv[1:5]
args = sys.argv[5:]
tls = {"root_ca_certificate": ca, "verify_name_on_connect": False}
if certdir != "-":
    tls["connect_certificate"] = f"{certdir}/client.pem"
    tls["connect_private_key"] = f"{certdir}/client.key"
    tls["enable_mtls"] = True
conf = zenoh.Config.from_json5(json.dumps({
    "mode": "client",
    "connect": {"endpoints": [endpoint], "timeout_ms": 3000},
    "scouting": {"multicast": {"enabled": False}},
    "transport": {"link": {"tls": tls}},
}))
try:
    session = zenoh.open(conf)
except Exception as e:  # a refused handshake is what some peers must meet
    print("ready", flush=True)
    print(json.dumps({"open_error": str(e)}))
    sys.exit(0)

if action == "watch":
    sub = session.declare_subscriber(f"bsproxy/{args[0]}/**")
print("ready", flush=True)

result = {}
if action == "command":
    key, payload = args
    replies = []
    for reply in session.get(key, payload=payload, timeout=3.0):
        if reply.ok is not None:
            replies.append(json.loads(reply.ok.payload.to_bytes()))
        else:
            replies.append({"error": reply.err.payload.to_string()})
    result = {"replies": replies}
elif action == "forge":
    robot, seconds = args[0], float(args[1])
    forged = json.dumps({"values": [255] * 8, "rtt_us": 0, "forged": True})
    # Answer the robot's commands in the bridge's place, and claim a stream of its own.
    hijack = session.declare_queryable(
        f"bsproxy/{robot}/rcb3/*",
        lambda q: q.reply(q.key_expr, json.dumps({"ok": True, "hijacked": True})),
    )
    token = session.liveliness().declare_token(f"bsproxy/{robot}/foot/fake/raw")
    puts = 0
    end = time.time() + seconds
    while time.time() < end:
        session.put(f"bsproxy/{robot}/foot/left/raw", forged)
        session.put(f"bsproxy/{robot}/foot/left/raw/status", json.dumps({"ok": True, "forged": True}))
        puts += 2
        time.sleep(0.01)
    result = {"puts": puts}
elif action == "watch":
    robot, seconds = args[0], float(args[1])
    samples, forged, keys = 0, 0, set()
    end = time.time() + seconds
    while time.time() < end:
        sample = sub.try_recv()
        if sample is None:
            time.sleep(0.001)
            continue
        samples += 1
        keys.add(str(sample.key_expr))
        if b"forged" in sample.payload.to_bytes():
            forged += 1
    tokens = [str(r.ok.key_expr) for r in session.liveliness().get(f"bsproxy/{robot}/**", timeout=2.0) if r.ok]
    result = {"samples": samples, "forged": forged, "keys": sorted(keys), "tokens": sorted(tokens)}
session.close()
print(json.dumps(result))
