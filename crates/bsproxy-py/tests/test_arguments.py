"""Bad arguments raise TypeError or ValueError naming the argument, and nothing reaches the
wire: a counting relay between the client and the daemon sees not one byte. No input, however
odd, raises anything else (a Rust panic would surface as pyo3's PanicException)."""

from __future__ import annotations

import itertools
import socket
import threading
from typing import Any, Callable, Iterator, List, Tuple

import pytest

import bsproxy
from conftest import WAIT, Daemon


class Relay:
    """Forwards one client's connection to the daemon, counting the bytes the client sends."""

    def __init__(self, upstream: str) -> None:
        host, port = upstream.rsplit(":", 1)
        self.upstream = (host, int(port))
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(1)
        self.address = "127.0.0.1:%d" % self.listener.getsockname()[1]
        self.sent = 0
        self.lock = threading.Lock()
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        client, _ = self.listener.accept()
        server = socket.create_connection(self.upstream, timeout=WAIT)
        threading.Thread(target=self._pump, args=(client, server, True), daemon=True).start()
        self._pump(server, client, False)

    def _pump(self, src: socket.socket, dst: socket.socket, counted: bool) -> None:
        while True:
            try:
                data = src.recv(4096)
            except OSError:
                return
            if not data:
                return
            if counted:
                with self.lock:
                    self.sent += len(data)
            try:
                dst.sendall(data)
            except OSError:
                return

    def count(self) -> int:
        with self.lock:
            return self.sent


@pytest.fixture
def relayed(daemon: Daemon) -> Iterator[Tuple[bsproxy.Client, Relay]]:
    relay = Relay(daemon.address)
    with bsproxy.connect(relay.address, timeout=WAIT) as client:
        yield client, relay


BAD: List[Tuple[str, Callable[[Any], Any], type, str]] = []
"""(what, call given the opened devices, the exception, words it must hold)."""


def devices(robot: bsproxy.Client) -> dict:
    return {
        "robot": robot,
        "foot": robot.foot("/dev/i2c-0", 0x10),
        "imu": robot.imu("/dev/i2c-0", 0x71),
        "rcb3": robot.rcb3("/dev/ttyUSB0"),
        "bus": robot.i2c("/dev/i2c-0"),
        "port": robot.serial("/dev/ttyS0"),
    }


CASES = [
    ("servo past 23", lambda d: d["rcb3"].move_servo(24, 0.0), ValueError, "servo must be 0..23, not 24"),
    ("negative servo", lambda d: d["rcb3"].move_servo(-1, 0.0), ValueError, "servo"),
    ("huge servo", lambda d: d["rcb3"].move_servo(10**30, 0.0), ValueError, "servo"),
    ("servo as a number in a str", lambda d: d["rcb3"].move_servo("3", 0.0), ValueError, 'no servo "3" on a KHR-2'),
    ("servo as a name it is not", lambda d: d["rcb3"].move_servo("left_leg", 0.0), ValueError, "or a joint's name"),
    ("servo as bytes", lambda d: d["rcb3"].move_servo(b"left_knee", 0.0), TypeError, "servo must be a channel (an int) or a joint's name (a str), not bytes"),
    ("servo as float", lambda d: d["rcb3"].move_servo(3.0, 0.0), TypeError, "servo"),
    ("NaN degrees", lambda d: d["rcb3"].move_servo(3, float("nan")), ValueError, "degrees must be a finite number"),
    ("infinite degrees", lambda d: d["rcb3"].move_servo(3, float("inf")), ValueError, "degrees"),
    ("degrees as str", lambda d: d["rcb3"].move_servo(3, "10"), TypeError, "degrees must be a number"),
    ("speed 0", lambda d: d["rcb3"].move_servo(3, 0.0, 0), ValueError, "speed must be 1..127"),
    ("speed 128", lambda d: d["rcb3"].move_servo(3, 0.0, speed=128), ValueError, "speed"),
    ("motion 85", lambda d: d["rcb3"].play(85), ValueError, "motion must be 0..84"),
    ("address past 0x77", lambda d: d["bus"].read(0x78, 1), ValueError, "address must be 0x03..0x77, not 120"),
    ("address 0", lambda d: d["robot"].foot("/dev/i2c-0", 0), ValueError, "address"),
    ("address as str", lambda d: d["bus"].read("0x10", 1), TypeError, "address must be an int"),
    ("length past 252", lambda d: d["bus"].read(0x50, 253), ValueError, "length must be 0..252"),
    ("negative length", lambda d: d["port"].read(-1), ValueError, "length"),
    ("253 bytes to echo", lambda d: d["robot"].loopback(bytes(253)), ValueError, "data must be at most 252 bytes"),
    ("252 bytes to an I2C write", lambda d: d["bus"].write(0x50, bytes(252)), ValueError, "at most 251"),
    ("251 bytes to a transfer", lambda d: d["bus"].transfer(0x50, bytes(251), 1), ValueError, "at most 250"),
    ("253 bytes to a serial write", lambda d: d["port"].write(bytes(253)), ValueError, "at most 252"),
    ("str as data", lambda d: d["port"].write("hello"), TypeError, "data must be bytes or bytearray, not str"),
    ("list as data", lambda d: d["bus"].write(0x50, [1, 2]), TypeError, "data"),
    ("orientation 6", lambda d: d["imu"].set_orientation(6), ValueError, "orientation must be 0..5"),
    ("calibrate orientation -1", lambda d: d["imu"].calibrate(-1), ValueError, "orientation"),
    ("level 7", lambda d: d["robot"].set_log_level(7), ValueError, "level must be 0..6"),
    ("level name", lambda d: d["robot"].set_log_level("loud"), ValueError, "level must be 0..6 or off"),
    ("baud 0", lambda d: d["port"].configure(0), ValueError, "baud must be 1.."),
    ("data bits 9", lambda d: d["port"].configure(9600, data_bits=9), ValueError, "data_bits must be 5..8"),
    ("parity X", lambda d: d["port"].configure(9600, parity="X"), ValueError, "parity must be 'N', 'E' or 'O'"),
    ("stop bits 3", lambda d: d["port"].configure(9600, stop_bits=3), ValueError, "stop_bits must be 1..2"),
    ("bus as bytes", lambda d: d["robot"].foot(b"/dev/i2c-0", 0x10), TypeError, "bus must be"),
    ("bus not ASCII", lambda d: d["robot"].i2c("/dev/i2c-\u00e9"), ValueError, "bus must be a non-empty ASCII path"),
    ("empty tty", lambda d: d["robot"].rcb3(""), ValueError, "tty must be a non-empty ASCII path"),
    ("tty with NUL", lambda d: d["robot"].serial("/dev/tty\0S0"), ValueError, "tty"),
    ("size past 252", lambda d: d["robot"].ping(300), ValueError, "length must be 0..252"),
]


@pytest.mark.parametrize("what,call,kind,words", CASES, ids=[c[0] for c in CASES])
def test_bad_arguments_are_refused_before_sending(
    relayed: Tuple[bsproxy.Client, Relay], what: str, call: Callable[[Any], Any], kind: type, words: str
) -> None:
    robot, relay = relayed
    opened = devices(robot)
    before = relay.count()
    with pytest.raises(kind) as refused:
        call(opened)
    assert words in str(refused.value), str(refused.value)
    assert relay.count() == before, "bytes were sent"
    # The connection is as it was.
    assert robot.loopback(b"ok") == b"ok"


def test_bad_connect_arguments() -> None:
    with pytest.raises(ValueError, match="not a bsproxy address"):
        bsproxy.connect("https://robot.local")
    with pytest.raises(ValueError, match="timeout must be positive seconds"):
        bsproxy.connect("127.0.0.1", timeout=0)
    with pytest.raises(TypeError, match="timeout must be a number of seconds"):
        bsproxy.connect("127.0.0.1", timeout="5")
    with pytest.raises(ValueError, match=r"127.0.0.1 is a plain address: write bsproxy\+tls://HOST"):
        bsproxy.connect("bsproxy://127.0.0.1", tls_dir="/nonexistent")
    with pytest.raises(ValueError, match="tls_dir /nonexistent"):
        bsproxy.connect("127.0.0.1", tls_dir="/nonexistent")


ODD = [None, True, -1, 0, 2**64, -(2**70), 1.5, float("nan"), "", "x" * 1000, b"", b"\xff" * 300,
       bytearray(3), [], {}, object(), "\udcff"]


def test_no_input_raises_anything_but_the_documented_errors(robot: bsproxy.Client) -> None:
    opened = devices(robot)
    calls = [
        (opened["rcb3"].move_servo, 3), (opened["rcb3"].play, 1), (opened["imu"].set_orientation, 1),
        (opened["imu"].calibrate, 1), (opened["bus"].read, 2), (opened["bus"].write, 2),
        (opened["bus"].transfer, 3), (opened["port"].read, 1), (opened["port"].write, 1),
        (opened["port"].transaction, 2), (opened["port"].configure, 1), (robot.loopback, 1),
        (robot.set_log_level, 1), (robot.ping, 1), (robot.foot, 2), (robot.i2c, 1), (robot.rcb3, 1),
    ]
    tried = 0
    for method, arity in calls:
        for values in itertools.product(ODD, repeat=arity) if arity <= 2 else zip(ODD, ODD, ODD):
            tried += 1
            try:
                method(*values)
            except (TypeError, ValueError, bsproxy.Error):
                pass
            except BaseException as e:  # a PanicException is a BaseException
                pytest.fail(f"{method.__name__}{values!r} raised {type(e).__name__}: {e}")
    assert tried > 1000
    assert robot.ping() > 0
