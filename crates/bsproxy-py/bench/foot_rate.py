"""Foot reads a second from Python: the blocking API, the asyncio API (1 and 4 devices), and
a minimal pure-Python socket client sending the same frames (what a 2007-style user writes),
against the same daemon in the same run; and how long Ctrl-C takes to interrupt a blocking
call. Results go to BENCHMARKS.md by hand.

    python foot_rate.py [--daemon target/release/bsproxy] [--seconds 3] [--rounds 3]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import random
import re
import signal
import socket
import statistics
import struct
import subprocess
import threading
import time
from pathlib import Path
from typing import Callable, Dict, List, Tuple

import bsproxy
from bsproxy import aio

ROOT = Path(__file__).resolve().parents[3]
DEV_OPEN, DEV_CMD, FOOT_TYPE, RAW = 0x6F, 0x21, 0x02, ord("r")
PASS = ord("P")


def start(daemon: str, *args: str) -> Tuple["subprocess.Popen[str]", str]:
    proc = subprocess.Popen(
        [daemon, "--listen", "127.0.0.1:0", "--sim", *args],
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    for line in proc.stderr:
        found = re.search(r"listening on (127\.0\.0\.1:\d+)", line)
        if found:
            threading.Thread(target=lambda: [None for _ in proc.stderr], daemon=True).start()  # type: ignore[union-attr]
            return proc, found.group(1)
    raise SystemExit("the daemon did not start")


class PurePython:
    """The frames by hand over a socket, as the 2007 clients did."""

    def __init__(self, address: str) -> None:
        host, port = address.rsplit(":", 1)
        self.sock = socket.create_connection((host, int(port)))
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.tid = 0

    def _call(self, msg: int, body: bytes) -> bytes:
        self.tid = (self.tid + 1) & 0xFF
        self.sock.sendall(bytes([msg, self.tid, len(body)]) + body)
        header = self._exactly(4)
        rmsg, rtid, pf, blen = header
        reply = self._exactly(blen)
        if (rmsg, rtid, pf) != (msg, self.tid, PASS):
            raise RuntimeError(f"refused or out of order: {header!r} {reply!r}")
        return reply

    def _exactly(self, n: int) -> bytes:
        buf = bytearray()
        while len(buf) < n:
            chunk = self.sock.recv(n - len(buf))
            if not chunk:
                raise ConnectionError("closed")
            buf += chunk
        return bytes(buf)

    def open_foot(self, address: int) -> int:
        return self._call(DEV_OPEN, bytes([FOOT_TYPE, address]) + b"/dev/i2c-0\0")[0]

    def raw(self, handle: int) -> Tuple[int, ...]:
        return struct.unpack(">8H", self._call(DEV_CMD, bytes([handle, RAW])))


def rate(read: Callable[[], object], seconds: float) -> float:
    n, end = 0, time.perf_counter() + seconds
    while time.perf_counter() < end:
        read()
        n += 1
    return n / seconds


def aio_rate(address: str, devices: int, seconds: float) -> float:
    async def main() -> float:
        robot = await aio.connect(address)
        feet = [await robot.foot("/dev/i2c-0", 0x10 + (i % 2)) for i in range(devices)]
        n, end = 0, time.perf_counter() + seconds
        while time.perf_counter() < end:
            await asyncio.gather(*(f.raw() for f in feet))
            n += 1
        await robot.close()
        return n * devices / seconds

    return asyncio.run(main())


def gather_vs_slowest(address: str, rounds: int) -> Tuple[float, float]:
    """A tick of both feet, the IMU and the joints gathered, against the slowest alone."""

    async def main() -> Tuple[float, float]:
        robot = await aio.connect(address)
        left, right = await robot.foot("/dev/i2c-0", 0x10), await robot.foot("/dev/i2c-0", 0x11)
        imu, rcb3 = await robot.imu("/dev/i2c-0", 0x71), await robot.rcb3("/dev/ttyUSB0")
        calls = [left.raw, right.raw, imu.raw, rcb3.positions]

        async def timed(make: Callable[[], object]) -> float:
            t = time.perf_counter()
            await make()  # type: ignore[misc]
            return time.perf_counter() - t

        alone = [statistics.median([await timed(c) for _ in range(rounds)]) for c in calls]
        together = []
        for _ in range(rounds):
            t = time.perf_counter()
            await asyncio.gather(*(c() for c in calls))
            together.append(time.perf_counter() - t)
        await robot.close()
        return statistics.median(together), max(alone)

    return asyncio.run(main())


def ctrl_c_latency(address: str, proc: "subprocess.Popen[str]", tries: int) -> List[float]:
    signal.signal(signal.SIGINT, signal.default_int_handler)
    robot = bsproxy.connect(address, timeout=30)
    took = []
    proc.send_signal(signal.SIGSTOP)
    try:
        for _ in range(tries):
            sent: List[float] = []

            def ctrl_c() -> None:
                sent.append(time.perf_counter())
                os.kill(os.getpid(), signal.SIGINT)

            # At a random moment, so the signal does not line up with the 50 ms checks.
            threading.Timer(0.2 + random.uniform(0, 0.1), ctrl_c).start()
            try:
                robot.version()
            except KeyboardInterrupt:
                took.append(time.perf_counter() - sent[0])
    finally:
        proc.send_signal(signal.SIGCONT)
    return took


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--daemon", default=str(ROOT / "target" / "release" / "bsproxy"))
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    results: Dict[str, List[float]] = {}
    proc, address = start(args.daemon, "--sim-timing", "instant")
    try:
        pure = PurePython(address)
        handle = pure.open_foot(0x10)
        robot = bsproxy.connect(address)
        foot = robot.foot("/dev/i2c-0", 0x10)
        assert tuple(foot.raw()) and pure.raw(handle)
        for _ in range(args.rounds):  # interleaved, so drift hits both alike
            results.setdefault("pure Python, blocking", []).append(rate(lambda: pure.raw(handle), args.seconds))
            results.setdefault("bsproxy, blocking", []).append(rate(foot.raw, args.seconds))
            results.setdefault("bsproxy.aio, 1 device", []).append(aio_rate(address, 1, args.seconds))
            results.setdefault("bsproxy.aio, 4 devices", []).append(aio_rate(address, 4, args.seconds))
        latency = ctrl_c_latency(address, proc, 10)
    finally:
        proc.terminate()
        proc.wait()
    print(f"instant timing, {args.rounds} rounds of {args.seconds} s (median, min..max reads/s):")
    for name, rates in results.items():
        print(f"  {name:26s} {statistics.median(rates):9.0f}  ({min(rates):.0f}..{max(rates):.0f})")
    ratio = statistics.median(results["bsproxy, blocking"]) / statistics.median(results["pure Python, blocking"])
    print(f"  blocking API / pure Python: {ratio:.2f}")
    print(f"  Ctrl-C to KeyboardInterrupt: median {statistics.median(latency) * 1000:.0f} ms, max {max(latency) * 1000:.0f} ms")
    proc, address = start(args.daemon)
    try:
        together, slowest = gather_vs_slowest(address, 50)
    finally:
        proc.terminate()
        proc.wait()
    print(f"robot timing: gather of 2 feet + IMU + positions {together * 1000:.2f} ms, "
          f"slowest alone {slowest * 1000:.2f} ms, ratio {together / slowest:.2f}")


if __name__ == "__main__":
    main()
