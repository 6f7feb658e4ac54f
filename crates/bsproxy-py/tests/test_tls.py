"""Over TLS with client certificates from `bsproxy-cli cert`: the certificate's name decides
the role, a plain client on the TLS port is told what it is, and certificate directories that
are not a client's are refused before connecting."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Tuple

import pytest

import bsproxy
from conftest import WAIT, DaemonStarter, binary


def certificates(root: Path) -> Tuple[Path, Path, Path]:
    cli = binary("bsproxy-cli")
    robot, alice, bob = root / "robot", root / "alice", root / "bob"
    subprocess.run([cli, "cert", "init", str(robot)], check=True, capture_output=True)
    for name, out in (("alice", alice), ("bob", bob)):
        subprocess.run(
            [cli, "cert", "client", str(robot), name, "--out", str(out)],
            check=True,
            capture_output=True,
        )
    return robot, alice, bob


def test_certificates_decide_who_controls(start_daemon: DaemonStarter, tmp_path: Path) -> None:
    robot, alice, bob = certificates(tmp_path)
    d = start_daemon(
        "--sim", "--sim-timing", "instant",
        "--tls-listen", "127.0.0.1:0", "--tls-dir", str(robot), "--tls-control", "alice",
    )
    assert d.tls_address is not None
    with bsproxy.connect(d.tls_address, tls_dir=alice, timeout=WAIT) as controller:
        assert controller.version().name == "bsproxy"
        controller.rcb3("/dev/ttyUSB0").move_servo(3, 5.0)
    # The scheme says TLS as well as tls_dir does; a path-like tls_dir is taken.
    with bsproxy.connect(f"bsproxy+tls://{d.tls_address}", tls_dir=str(bob)) as observer:
        with pytest.raises(bsproxy.ForbiddenError):
            observer.rcb3("/dev/ttyUSB0").move_servo(3, 5.0)
        assert len(observer.foot("/dev/i2c-0", 0x10).raw()) == 8


def test_tls_mistakes_say_what_they_are(start_daemon: DaemonStarter, tmp_path: Path) -> None:
    robot, alice, _ = certificates(tmp_path)
    d = start_daemon("--sim", "--tls-listen", "127.0.0.1:0", "--tls-dir", str(robot))
    assert d.tls_address is not None
    with pytest.raises(bsproxy.ProtocolError, match="TLS listener"):
        bsproxy.connect(d.tls_address, timeout=WAIT).version()
    # The server's directory is not a client's.
    with pytest.raises(ValueError, match="tls_dir"):
        bsproxy.connect(d.tls_address, tls_dir=robot)
    # Certificates of another robot's CA: the server is not the one they trust.
    _, stranger, _ = certificates(tmp_path / "other")
    with pytest.raises(bsproxy.ConnectError, match="TLS"):
        bsproxy.connect(d.tls_address, tls_dir=stranger, timeout=WAIT).version()
