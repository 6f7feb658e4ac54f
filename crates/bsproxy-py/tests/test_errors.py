"""Every exception class provoked for real, as a user meets it: a full server, an address not
allowed, an observer, a move past a limit (the library's and the daemon's), a missing device, a
stalled device, a killed daemon under a plain and a reconnecting client, a daemon that does not
answer, nothing listening, a peer that is not bsproxy, a name the wire cannot carry."""

from __future__ import annotations

import socket
import threading
from pathlib import Path

import pytest

import bsproxy
from conftest import WAIT, DaemonStarter, Daemon, eventually, free_port

BUS = "/dev/i2c-0"


def test_the_classes_mean_what_python_means() -> None:
    assert issubclass(bsproxy.LinkLostError, ConnectionError)
    assert issubclass(bsproxy.RefusedError, ConnectionError)
    assert issubclass(bsproxy.ConnectError, ConnectionError)
    assert issubclass(bsproxy.ForbiddenError, PermissionError)
    assert issubclass(bsproxy.OutsideLimitsError, ValueError)
    assert issubclass(bsproxy.DeviceTimeoutError, TimeoutError)
    assert issubclass(bsproxy.RequestTimeoutError, TimeoutError)
    for name in bsproxy.__all__:
        thing = getattr(bsproxy, name)
        if isinstance(thing, type) and name.endswith("Error"):
            assert issubclass(thing, bsproxy.Error), name
    for cls in (bsproxy.NoAcknowledgeError, bsproxy.BusFaultError, bsproxy.DeviceTimeoutError):
        assert issubclass(cls, bsproxy.DeviceError)


def test_a_full_server_refuses(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim", "--sim-timing", "instant", "--max-clients", "1")
    with bsproxy.connect(d.address) as first:
        first.version()
        second = bsproxy.connect(d.address)
        with pytest.raises(bsproxy.RefusedError) as refused:
            second.version()
        assert refused.value.reason == "full"
        assert refused.value.server_text is not None
        assert refused.value.server_text.startswith("server is full")
        # The first client is untouched.
        assert first.ping() > 0


def test_an_address_not_allowed_is_refused(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim", "--allow-from", "127.0.0.2/32")
    with pytest.raises(bsproxy.RefusedError) as refused:
        bsproxy.connect(d.address).version()
    assert refused.value.reason == "not_allowed"


def test_an_observer_is_forbidden_to_move(start_daemon: DaemonStarter) -> None:
    # Only 127.0.0.2 controls: this client, from 127.0.0.1, observes.
    d = start_daemon("--sim", "--sim-timing", "instant", "--control-from", "127.0.0.2/32")
    with bsproxy.connect(d.address) as observer:
        rcb3 = observer.rcb3("/dev/ttyUSB0")
        before = rcb3.positions()
        with pytest.raises(bsproxy.ForbiddenError) as forbidden:
            rcb3.move_servo(3, 10.0)
        assert forbidden.value.server_text is not None
        assert forbidden.value.server_text.startswith("forbidden: ")
        with pytest.raises(PermissionError):
            rcb3.stop()
        assert rcb3.positions() == before


def test_a_move_past_a_limit_is_refused_before_sending(robot: bsproxy.Client) -> None:
    rcb3 = robot.rcb3("/dev/ttyUSB0")
    before = rcb3.positions()[18]
    # The right knee (channel 18) bends one way, -10..+130 degrees.
    with pytest.raises(bsproxy.OutsideLimitsError) as outside:
        rcb3.move_servo("right_knee", -45.0)
    e = outside.value
    assert (e.servo, e.degrees, e.minimum, e.maximum) == (18, -45.0, -10.0, 130.0)
    assert e.server_text is None
    assert rcb3.positions()[18] == before


def test_the_daemons_own_limits_refuse_too(start_daemon: DaemonStarter, tmp_path: Path) -> None:
    config = tmp_path / "bsproxy.toml"
    config.write_text('servo-limits = { "3" = [-10.0, 10.0] }\n')
    d = start_daemon("--sim", "--sim-timing", "instant", "--config", str(config))
    with bsproxy.connect(d.address) as robot:
        rcb3 = robot.rcb3("/dev/ttyUSB0")
        with pytest.raises(bsproxy.OutsideLimitsError) as outside:
            rcb3.move_servo(3, 45.0)
        assert outside.value.server_text is not None
        assert outside.value.server_text.startswith("servo limits: ")
        assert outside.value.servo is None


def test_a_missing_device_is_no_acknowledge(robot: bsproxy.Client) -> None:
    with pytest.raises(bsproxy.NoAcknowledgeError) as missing:
        robot.foot(BUS, 0x40)
    assert "0x40" in str(missing.value)
    bus = robot.i2c(BUS)
    with pytest.raises(bsproxy.NoAcknowledgeError):
        bus.read(0x40, 1)
    # A refusal leaves the link as it was.
    assert bus.read(0x50, 1) is not None


def test_a_device_of_another_kind_is_a_refused_request(robot: bsproxy.Client) -> None:
    with pytest.raises(bsproxy.RequestRefusedError, match="answers as"):
        robot.foot(BUS, 0x71)
    with pytest.raises(bsproxy.RequestRefusedError):
        robot.foot("/dev/not-allowed", 0x10)


def test_a_killed_daemon_is_a_lost_link(daemon: Daemon) -> None:
    robot = bsproxy.connect(daemon.address)
    foot = robot.foot(BUS, 0x10)
    daemon.kill()
    with pytest.raises(bsproxy.LinkLostError) as lost:
        foot.raw()
    assert isinstance(lost.value, ConnectionError)
    with pytest.raises(bsproxy.LinkLostError):
        robot.version()
    assert robot.state == "closed"


def test_a_reconnecting_client_comes_back_with_its_devices(start_daemon: DaemonStarter) -> None:
    first = start_daemon("--sim", "--sim-timing", "instant")
    robot = bsproxy.connect(first.address, reconnect=True, timeout=WAIT)
    foot = robot.foot(BUS, 0x10)
    assert foot.raw().total > 0
    first.kill()
    with pytest.raises(bsproxy.LinkLostError):
        foot.raw()
    # The same address again: the port the OS gave the first daemon.
    start_daemon("--sim", "--sim-timing", "instant", listen=first.address)
    eventually(lambda: robot.state == "connected", "the client reconnected")
    assert foot.raw().total > 0
    robot.close()


def test_a_daemon_that_does_not_answer_times_out(daemon: Daemon) -> None:
    robot = bsproxy.connect(daemon.address, timeout=0.3)
    daemon.pause()
    try:
        with pytest.raises(bsproxy.RequestTimeoutError) as slow:
            robot.version()
        assert isinstance(slow.value, TimeoutError)
    finally:
        daemon.resume()


def test_nothing_listening_cannot_connect() -> None:
    with pytest.raises(bsproxy.ConnectError, match="cannot connect"):
        bsproxy.connect(f"127.0.0.1:{free_port()}", timeout=2)


def test_a_peer_that_is_not_bsproxy_breaks_the_protocol() -> None:
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        port = server.getsockname()[1]

        def answer_nonsense() -> None:
            conn, _ = server.accept()
            with conn:
                conn.recv(256)
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")
                conn.recv(256)

        threading.Thread(target=answer_nonsense, daemon=True).start()
        robot = bsproxy.connect(f"127.0.0.1:{port}", timeout=WAIT)
        with pytest.raises(bsproxy.ProtocolError):
            robot.version()


def test_a_name_the_wire_cannot_carry_is_invalid(robot: bsproxy.Client) -> None:
    with pytest.raises(bsproxy.InvalidRequestError) as invalid:
        robot.foot("/dev/" + "i" * 300, 0x10)
    assert isinstance(invalid.value, ValueError)


def test_a_stalled_board_is_a_device_timeout(start_daemon: DaemonStarter) -> None:
    import re
    import subprocess

    from conftest import binary, stop

    board = subprocess.Popen(
        [binary("bsproxy-sim"), "rcb3", "--timing", "instant"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert board.stdout is not None
        found = re.search(r"on (/dev/\S+)", board.stdout.readline())
        assert found, "bsproxy-sim did not say its pty"
        tty = found.group(1)
        d = start_daemon("--allow-device", "/dev/pts/*", "--device-timeout-ms", "300")
        with bsproxy.connect(d.address, timeout=WAIT) as robot:
            rcb3 = robot.rcb3(tty)
            assert "RCB-3" in rcb3.version()
            stop(board)  # The board stops answering; the line stays.
            with pytest.raises(bsproxy.DeviceTimeoutError) as stalled:
                rcb3.positions()
            assert isinstance(stalled.value, TimeoutError)
            assert stalled.value.server_text is not None
            # The link is fine: the daemon still answers.
            assert robot.ping() > 0
    finally:
        board.kill()
        board.wait(timeout=WAIT)


def test_injected_bus_faults(start_daemon: DaemonStarter) -> None:
    d = start_daemon(
        "--sim", "--sim-timing", "instant", "--device-timeout-ms", "300",
        "--sim-fault", "0x11=arbitration", "--sim-fault", "0x50=stall",
    )
    with bsproxy.connect(d.address, timeout=WAIT) as robot:
        bus = robot.i2c(BUS)
        with pytest.raises(bsproxy.BusFaultError) as lost:
            bus.read(0x11, 2)
        assert lost.value.fault == "arbitration_lost"
        assert isinstance(lost.value, bsproxy.DeviceError)
        assert len(bus.read(0x10, 2)) == 2
        # A transfer that never ends holds the bus, as a stuck device does.
        with pytest.raises(bsproxy.DeviceTimeoutError):
            bus.read(0x50, 1)
        assert robot.ping() > 0


def test_a_device_stalled_at_open_is_a_device_timeout(start_daemon: DaemonStarter) -> None:
    d = start_daemon(
        "--sim", "--sim-timing", "instant", "--device-timeout-ms", "300",
        "--sim-fault", "0x10=stall",
    )
    with bsproxy.connect(d.address, timeout=WAIT) as robot:
        with pytest.raises(bsproxy.DeviceTimeoutError) as stalled:
            robot.foot(BUS, 0x10)
        assert stalled.value.server_text is not None
        assert stalled.value.server_text.startswith("timeout: ")
