"""The examples a user runs first, run as a user runs them, against the simulated robot."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import List

from conftest import Daemon, DaemonStarter

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(*args: str) -> List[str]:
    done = subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout.splitlines()


def test_feet_and_imu(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim")
    lines = run(str(EXAMPLES / "feet_and_imu.py"), d.address, "--count", "10")
    assert len(lines) == 10 and all(l.startswith("left ") and " g" in l for l in lines)


def test_move_servo(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim")
    lines = run(str(EXAMPLES / "move_servo.py"), d.address, "--servo", "3", "--degrees", "20")
    # 20 deg is raw 66.7 steps from centre: the board goes to the nearest, +20.1 deg.
    assert lines[-1].startswith("servo 3 is at +20."), lines


def test_aio_controller(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim")
    lines = run(str(EXAMPLES / "aio_controller.py"), d.address, "--ticks", "30")
    assert lines[-1].startswith("30 ticks"), lines


def test_the_readmes_example(daemon: Daemon) -> None:
    readme = (Path(__file__).resolve().parents[3] / "README.md").read_text()
    section = readme[readme.index("## Python") :]
    code = section[section.index("```python") + len("```python") : section.index("```\n", section.index("```python") + 9)]
    code = code.replace("127.0.0.1:9195", daemon.address)
    lines = run("-c", code)
    assert lines[-1] == "9 -10.0 130.0", lines
