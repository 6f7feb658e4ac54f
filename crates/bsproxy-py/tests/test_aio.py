"""The asyncio API: the same calls awaitable, gathered on one client, cancelled, and its
errors the blocking API's."""

from __future__ import annotations

import asyncio

import pytest

import bsproxy
from bsproxy import aio
from conftest import WAIT, Daemon, DaemonStarter

BUS = "/dev/i2c-0"


def test_every_call_awaitable(daemon: Daemon) -> None:
    async def main() -> None:
        async with await aio.connect(daemon.address, timeout=WAIT) as robot:
            assert (await robot.version()).name == "bsproxy"
            assert "BrainPack IMU" in await robot.info()
            assert await robot.ping(16) > 0
            assert await robot.loopback(b"abc") == b"abc"
            assert await robot.set_log_level("error") == 1
            async with await robot.foot(BUS, 0x10) as foot:
                assert (await foot.ids()).device_id == 0x4246
                assert (await foot.raw()).total > 0
                await foot.calibrate()
                assert (await foot.calibrated()).calibrated
            assert foot.closed
            imu = await robot.imu(BUS, 0x71)
            await imu.set_orientation(0)
            await imu.calibrate()
            assert abs((await imu.raw()).z - 1.0) < 0.25
            assert (await imu.calibrated()).calibrated
            async with await robot.sampled("foot", BUS, 0x10) as any_foot:
                assert any_foot.reads == ["raw", "calibrated"]
                assert sum(await any_foot.read("raw")) > 0
            assert (await robot.hand(BUS, 0x20)).closed is False
            assert (await (await robot.compass(BUS, 0x1E)).ids()).kind == "BrainPack compass"
            rcb3 = await robot.rcb3("/dev/ttyUSB0")
            assert "RCB-3" in await rcb3.version()
            await rcb3.move_servo(5, 15.0, 127)
            await rcb3.play(0)
            await rcb3.stop()
            assert await rcb3.keep_alive() is False
            assert len(await rcb3.positions()) == 24 and len(rcb3.limits()) == 24
            bus = await robot.i2c(BUS)
            assert 0x50 in await bus.scan()
            await bus.write(0x50, b"\x20xy")
            assert await bus.transfer(0x50, b"\x20", 2) == b"xy"
            await bus.write(0x50, b"\x20")
            assert await bus.read(0x50, 2) == b"xy"
            port = await robot.serial("/dev/ttyS0")
            await port.configure(115200)
            assert await port.transaction(b"ping", 4) == b"ping"
            assert await port.write(b"") == 0
            assert isinstance(await port.read(0), bytes)
            assert robot.state == "connected"
        assert robot.state == "closed"

    asyncio.run(main())


def test_gather_overlaps_on_one_client(daemon: Daemon) -> None:
    async def main() -> None:
        robot = await aio.connect(daemon.address, timeout=WAIT)
        left, right = await robot.foot(BUS, 0x10), await robot.foot(BUS, 0x11)
        imu, rcb3 = await robot.imu(BUS, 0x71), await robot.rcb3("/dev/ttyUSB0")
        for _ in range(20):
            l, r, a, joints = await asyncio.gather(
                left.calibrated(), right.calibrated(), imu.calibrated(), rcb3.positions()
            )
            assert len(l) == len(r) == 8 and len(joints) == 24 and a.calibrated
        await robot.close()

    asyncio.run(main())


def test_errors_are_the_blocking_apis(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim", "--sim-timing", "instant", "--control-from", "127.0.0.2/32")

    async def main() -> None:
        robot = await aio.connect(d.address)
        rcb3 = await robot.rcb3("/dev/ttyUSB0")
        with pytest.raises(bsproxy.OutsideLimitsError):
            await rcb3.move_servo(3, 900.0)
        with pytest.raises(bsproxy.ForbiddenError):
            await rcb3.move_servo(3, 9.0)
        with pytest.raises(bsproxy.NoAcknowledgeError):
            await robot.foot(BUS, 0x40)
        with pytest.raises(ValueError, match="servo must be 0..23"):
            await rcb3.move_servo(30, 0.0)

    asyncio.run(main())


def test_a_cancelled_call_leaves_the_client_working(daemon: Daemon) -> None:
    async def main() -> None:
        robot = await aio.connect(daemon.address, timeout=WAIT)
        daemon.pause()
        try:
            pending = asyncio.ensure_future(robot.version())
            done, _ = await asyncio.wait({pending}, timeout=0.2)
            assert not done
            pending.cancel()
            with pytest.raises(asyncio.CancelledError):
                await pending
        finally:
            daemon.resume()
        assert (await robot.version()).name == "bsproxy"

    asyncio.run(main())


def test_a_blocking_clients_objects_are_not_awaitable(robot: bsproxy.Client) -> None:
    import os

    from bsproxy import _native

    read, write = os.pipe()
    try:
        with pytest.raises(RuntimeError, match="bsproxy.aio.connect"):
            robot._version_async(_native._Port(write), 0)
    finally:
        os.close(read)


def test_calls_finish_on_the_loops_thread_and_the_process_exits_cleanly(
    start_daemon: DaemonStarter,
) -> None:
    # Nothing on the runtime's threads touches Python: a busy asyncio program that ends at
    # once exits with 0, every time (pyo3-async-runtimes' hand-over crashed some such exits).
    import subprocess
    import sys

    program = (
        "import asyncio, sys\n"
        "from bsproxy import aio\n"
        "async def main():\n"
        "    robot = await aio.connect(sys.argv[1])\n"
        "    feet = [await robot.foot('/dev/i2c-0', a) for a in (0x10, 0x11)]\n"
        "    for _ in range(20):\n"
        "        await asyncio.gather(*(f.raw() for f in feet), robot.ping())\n"
        "    pending = [asyncio.ensure_future(f.raw()) for f in feet]\n"
        "asyncio.run(main())\n"
    )
    d = start_daemon("--sim", "--sim-timing", "instant", "--max-per-address", "16")
    for _ in range(3):
        runs = [
            subprocess.Popen(
                [sys.executable, "-c", program, d.address], stderr=subprocess.PIPE, text=True
            )
            for _ in range(8)
        ]
        ended = [(r.wait(timeout=120), r.stderr.read() if r.stderr else "") for r in runs]
        assert all(code == 0 for code, _ in ended), ended
