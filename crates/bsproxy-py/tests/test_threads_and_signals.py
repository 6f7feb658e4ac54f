"""A client shared between threads, the GIL released while calls wait, and Ctrl-C
interrupting a blocking call."""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

import bsproxy
from conftest import WAIT, Daemon

BUS = "/dev/i2c-0"


def test_threads_share_one_client(robot: bsproxy.Client) -> None:
    feet = [robot.foot(BUS, 0x10), robot.foot(BUS, 0x11)]
    imu = robot.imu(BUS, 0x71)
    rcb3 = robot.rcb3("/dev/ttyUSB0")

    def work(i: int) -> int:
        done = 0
        for _ in range(50):
            assert len(feet[i % 2].raw()) == 8
            assert abs(imu.raw().z - 1.0) < 0.25
            assert len(rcb3.positions()) == 24
            assert robot.loopback(bytes([i])) == bytes([i])
            done += 1
        return done

    with ThreadPoolExecutor(8) as pool:
        assert sum(pool.map(work, range(8))) == 400


def test_the_gil_is_released_while_a_call_waits(daemon: Daemon) -> None:
    robot = bsproxy.connect(daemon.address, timeout=WAIT)
    daemon.pause()
    counted = 0
    answers = []
    waiting = threading.Thread(target=lambda: answers.append(robot.version()))
    try:
        waiting.start()
        # Pure-Python work runs while the other thread waits on the daemon.
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            counted += 1
        assert counted > 1000
    finally:
        daemon.resume()
        waiting.join(WAIT)
    assert not waiting.is_alive() and answers[0].name == "bsproxy"


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(), reason="signals")
def test_ctrl_c_interrupts_a_blocking_call(daemon: Daemon) -> None:
    # Python installs its Ctrl-C handler only where SIGINT is not ignored (a background job's
    # is): a terminal's user has it.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    robot = bsproxy.connect(daemon.address, timeout=30)
    daemon.pause()
    sent = []

    def ctrl_c() -> None:
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.3, ctrl_c)
    try:
        timer.start()
        started = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            robot.version()
        interrupted = time.monotonic()
    finally:
        timer.cancel()
        daemon.resume()
        signal.signal(signal.SIGINT, previous)
    # Interrupted, not timed out: a 30 s call ended a moment after Ctrl-C (the bound itself,
    # 100 ms, is measured by the benchmark, not asserted on this shared machine).
    assert sent and interrupted - started < 10
    # The call was abandoned cleanly: the client works.
    assert robot.version().name == "bsproxy"

