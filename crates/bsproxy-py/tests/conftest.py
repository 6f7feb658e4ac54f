"""Fixtures: the real daemon (``bsproxy --sim``) on a port the OS picks, learnt from the line
it writes when it listens, and a client connected to it.

The daemon is ``$BSPROXY_BIN`` or the workspace's ``target/debug/bsproxy``; ``cargo build``
makes it. ``cargo test --workspace`` runs this suite (``tests/e2e/python_package.rs``). Every wait here has a deadline.
"""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Callable, Iterator, List, Optional, Protocol

import pytest

import bsproxy

ROOT = Path(__file__).resolve().parents[3]
WAIT = 10.0
"""How long any wait for the daemon may take."""


def binary(name: str) -> str:
    """A workspace binary: ``$BSPROXY_BIN`` for the daemon and ``$BSPROXY_SIM_BIN`` for the
    simulator (the Rust suite sets both), else ``target/debug/NAME``."""
    given = {"bsproxy": "BSPROXY_BIN", "bsproxy-sim": "BSPROXY_SIM_BIN"}.get(name)
    if given and os.environ.get(given):
        return os.environ[given]
    path = ROOT / "target" / "debug" / name
    if not path.exists():
        pytest.fail(f"{path} is missing: run `cargo build --workspace` first")
    return str(path)


class Daemon:
    """A running ``bsproxy``, its address, and its log lines as they come."""

    def __init__(self, *args: str, listen: str = "127.0.0.1:0") -> None:
        self.args = list(args)
        self.proc = subprocess.Popen(
            [binary("bsproxy"), "--listen", listen, *args],
            stderr=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            text=True,
        )
        self.lines: "queue.Queue[str]" = queue.Queue()
        self.tls_address: Optional[str] = None
        self.address = self._listening()
        threading.Thread(target=self._drain, daemon=True).start()

    def _listening(self) -> str:
        said: List[str] = []
        deadline = time.monotonic() + WAIT
        assert self.proc.stderr is not None
        while time.monotonic() < deadline:
            line = self.proc.stderr.readline()
            if not line:
                pytest.fail(f"the daemon exited, saying: {''.join(said)}")
            said.append(line)
            found = re.search(r"listening on (\S+?)[,;]?\s", line + " ")
            if found:
                tls = re.search(r"TLS on (\S+?)[,;]?\s", line + " ")
                self.tls_address = tls.group(1).rstrip(",;") if tls else None
                return found.group(1).rstrip(",;")
        pytest.fail("the daemon did not say where it listens")

    def _drain(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.put(line)

    def wait_for_line(self, text: str) -> str:
        """The first log line containing ``text``, waiting up to WAIT."""
        deadline = time.monotonic() + WAIT
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                pytest.fail(f"the daemon never logged {text!r}")
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                continue
            if text in line:
                return line

    def pause(self) -> None:
        """Stops the daemon answering (SIGSTOP): connections stay, nothing comes back."""
        stop(self.proc)

    def resume(self) -> None:
        self.proc.send_signal(signal.SIGCONT)

    def kill(self) -> None:
        """Kills the daemon at once (SIGKILL), as a crash would."""
        self.proc.kill()
        self.proc.wait(timeout=WAIT)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.resume()
            self.proc.terminate()
            try:
                self.proc.wait(timeout=WAIT)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=WAIT)


class DaemonStarter(Protocol):
    def __call__(self, *args: str, listen: str = "127.0.0.1:0") -> Daemon: ...


def stop(proc: "subprocess.Popen[str]") -> None:
    """SIGSTOPs ``proc`` and waits until every thread of it has stopped: the signal is only
    pending when kill(2) returns, and a loaded machine may let it answer one more request."""
    proc.send_signal(signal.SIGSTOP)
    tasks = Path(f"/proc/{proc.pid}/task")
    eventually(
        lambda: all(
            (t / "stat").read_text().rsplit(")", 1)[1].split()[0] == "T"
            for t in tasks.iterdir()
        ),
        f"process {proc.pid} stopped",
    )


@pytest.fixture
def start_daemon() -> Iterator[DaemonStarter]:
    """Starts daemons with the arguments a test gives; stops them all at its end."""
    started: List[Daemon] = []

    def start(*args: str, listen: str = "127.0.0.1:0") -> Daemon:
        d = Daemon(*args, listen=listen)
        started.append(d)
        return d

    yield start
    for d in started:
        d.stop()


@pytest.fixture
def daemon(start_daemon: DaemonStarter) -> Daemon:
    """The simulated robot, answering at once."""
    return start_daemon("--sim", "--sim-timing", "instant")


@pytest.fixture
def robot(daemon: Daemon) -> Iterator[bsproxy.Client]:
    """A blocking client of ``daemon``."""
    with bsproxy.connect(daemon.address, timeout=WAIT) as client:
        yield client


def eventually(check: Callable[[], bool], what: str, deadline: float = WAIT) -> None:
    """Calls ``check`` until it returns true, up to ``deadline`` seconds."""
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        if check():
            return
        time.sleep(0.02)
    pytest.fail(f"{what}: not within {deadline} s")


def free_port() -> int:
    """A port nothing listens on (bound, read back, closed)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])

