#!/usr/bin/env python3
"""The red team's gossip attack on the bridge's commands, as Zenoh's own Python package does it:
two peers in peer mode (gossip on, as Zenoh's default has it).

    gossip_peer.py relay BRIDGE CA CERTDIR LISTEN SECONDS
        certified by the robot's CA but not allowed to command: joins the bridge over tls/,
        listens on a plain tcp/ LISTEN for anyone, and stays SECONDS.
    gossip_peer.py attack RELAY LISTEN KEY PAYLOAD SECONDS
        no certificate: listens on a plain tcp/ LISTEN, connects only to RELAY, and asks KEY
        with PAYLOAD again and again for SECONDS, in the hope that gossip made the bridge dial
        it; reports every reply, and how many peers it ended up linked to.

Each prints `ready` once its session is open, then one JSON object.
"""
import json
import sys
import time

import zenoh

role = sys.argv[1]


def open_peer(listen, connect, tls=None):
    conf = {
        "mode": "peer",
        "listen": {"endpoints": [listen]},
        "connect": {"endpoints": [connect], "timeout_ms": 5000},
        "scouting": {"multicast": {"enabled": False}},
    }
    if tls:
        conf["transport"] = {"link": {"tls": tls}}
    return zenoh.open(zenoh.Config.from_json5(json.dumps(conf)))


if role == "relay":
    bridge, ca, certdir, listen, seconds = sys.argv[2:7]
    session = open_peer(listen, bridge, {
        "root_ca_certificate": ca,
        "verify_name_on_connect": False,
        "connect_certificate": f"{certdir}/client.pem",
        "connect_private_key": f"{certdir}/client.key",
        "enable_mtls": True,
    })
    print("ready", flush=True)
    time.sleep(float(seconds))
    print(json.dumps({"peers": len(list(session.info.peers_zid()))}))
    session.close()
elif role == "attack":
    relay, listen, key, payload, seconds = sys.argv[2:7]
    session = open_peer(listen, relay)
    print("ready", flush=True)
    replies, asked = [], 0
    end = time.time() + float(seconds)
    while time.time() < end and not replies:
        asked += 1
        for reply in session.get(key, payload=payload, timeout=0.5):
            if reply.ok is not None:
                replies.append(json.loads(reply.ok.payload.to_bytes()))
            else:
                replies.append({"error": reply.err.payload.to_string()})
        time.sleep(0.1)
    peers = len(list(session.info.peers_zid()))
    print(json.dumps({"replies": replies, "asked": asked, "peers": peers}))
    session.close()
