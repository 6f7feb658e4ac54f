"""The examples a user runs first, run as a user runs them, against the simulated robot; an
example that moves servos moves exactly the joints its text names."""

from __future__ import annotations

import ast
import subprocess
import sys
import threading
from pathlib import Path
from typing import Callable, List, Set, Tuple, TypeVar

import bsproxy
from conftest import Daemon, DaemonStarter

T = TypeVar("T")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(*args: str) -> List[str]:
    done = subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout.splitlines()


def joints_named(text: str) -> Set[int]:
    """The channels of the joints ``text`` names by their readable names."""
    text = text.lower()
    return {j.servo for j in bsproxy.KHR2_JOINTS if j.name in text}


def docstring(example: str) -> str:
    return ast.get_docstring(ast.parse((EXAMPLES / example).read_text())) or ""


def moved_while(address: str, work: Callable[[], T]) -> Tuple[T, Set[int]]:
    """Runs ``work`` while another client watches the servos; the channels that left where they
    stood by more than a degree."""
    moved: Set[int] = set()
    done = threading.Event()
    with bsproxy.connect(address) as watcher:
        rcb3 = watcher.rcb3("/dev/ttyUSB0")
        start = rcb3.positions()

        def watch() -> None:
            while not done.is_set():
                for n, (a, b) in enumerate(zip(start, rcb3.positions())):
                    if abs(a - b) > 1.0:
                        moved.add(n)

        thread = threading.Thread(target=watch)
        thread.start()
        try:
            out = work()
        finally:
            done.set()
            thread.join(timeout=10)
    return out, moved


def test_feet_and_imu(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim")
    lines = run(str(EXAMPLES / "feet_and_imu.py"), d.address, "--count", "10")
    assert len(lines) == 10 and all(l.startswith("left ") and " g" in l for l in lines)


def test_move_servo(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim")
    # 20 deg is raw 66.7 steps from centre: the board goes to the nearest, +20.1 deg. The right
    # knee stands bent at +20.1, so it is sent further.
    for joint, degrees, at in (("left_elbow", "20", "+20.1"), ("right_knee", "45", "+45.0")):
        args = (str(EXAMPLES / "move_servo.py"), d.address, "--joint", joint, "--degrees", degrees)
        lines, moved = moved_while(d.address, lambda: run(*args))
        servo = bsproxy.joint(joint)
        assert lines[-1] == f"servo {servo.servo} ({servo.name}) is at {at} deg", lines
        assert moved == {servo.servo}, (joint, moved)


def test_aio_controller(start_daemon: DaemonStarter) -> None:
    d = start_daemon("--sim")
    args = (str(EXAMPLES / "aio_controller.py"), d.address, "--ticks", "30")
    lines, moved = moved_while(d.address, lambda: run(*args))
    assert lines[-1].startswith("30 ticks"), lines
    named = joints_named(docstring("aio_controller.py"))
    assert named == {bsproxy.joint("left hip roll").servo, bsproxy.joint("right hip roll").servo}
    assert moved == named, moved


def test_the_readmes_example(daemon: Daemon) -> None:
    readme = (Path(__file__).resolve().parents[3] / "README.md").read_text()
    section = readme[readme.index("## Python") :]
    code = section[section.index("```python") + len("```python") : section.index("```\n", section.index("```python") + 9)]
    code = code.replace("127.0.0.1:9195", daemon.address)
    lines = run("-c", code)
    assert lines[-1] == "18 -10.0 130.0", lines
