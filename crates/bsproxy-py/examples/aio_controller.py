"""An asyncio controller loop: each tick reads both feet, the IMU and the joints together on
one connection, then leans the hips against the sideways tilt by the left hip roll and the
right hip roll, inside the servo limits. A tick that overruns its 20 ms is counted and said.

    python aio_controller.py 127.0.0.1:9195 --ticks 100
"""

from __future__ import annotations

import argparse
import asyncio
import time

import bsproxy
from bsproxy import aio

TICK_S = 0.02
GAIN_DEG_PER_G = 20.0
HIP_ROLLS = (bsproxy.joint("left_hip_roll"), bsproxy.joint("right_hip_roll"))
"""The joints the loop moves."""


async def run(address: str, ticks: int) -> None:
    async with await aio.connect(address) as robot:
        left = await robot.foot("/dev/i2c-0", 0x10)
        right = await robot.foot("/dev/i2c-0", 0x11)
        imu = await robot.imu("/dev/i2c-0", 0x71)
        rcb3 = await robot.rcb3("/dev/ttyUSB0")
        limits = rcb3.limits()
        worst, overruns = 0.0, 0
        for tick in range(ticks):
            started = time.monotonic()
            l, r, a, positions = await asyncio.gather(
                left.calibrated(), right.calibrated(), imu.calibrated(), rcb3.positions()
            )
            # The lean is a roll about the robot's forward axis, the same for both hips; each
            # servo is sent it in its own sense (joint.direction), clamped to its limits.
            lean = -GAIN_DEG_PER_G * a.y
            for hip in HIP_ROLLS:
                lo, hi = limits[hip.servo].minimum, limits[hip.servo].maximum
                await rcb3.move_servo(hip.servo, min(hi, max(lo, hip.direction * lean)), 100)
            took = time.monotonic() - started
            worst = max(worst, took)
            if took > TICK_S:
                overruns += 1
                if overruns == 1:
                    print(f"tick {tick} took {took * 1000:.1f} ms, over its {TICK_S * 1000:.0f} ms")
            if tick % 25 == 0:
                hips = "/".join(f"{positions[h.servo]:+.1f}" for h in HIP_ROLLS)
                print(
                    f"tick {tick:4d}  feet {l.total:5d}/{r.total:5d}  tilt {a.y:+.2f} g  "
                    f"hip rolls {hips} deg  {took * 1000:.1f} ms"
                )
            await asyncio.sleep(max(0.0, TICK_S - took))
        late = f"; {overruns} overran {TICK_S * 1000:.0f} ms" if overruns else ""
        print(f"{ticks} ticks, the slowest {worst * 1000:.1f} ms{late}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("address", nargs="?", default="127.0.0.1")
    parser.add_argument("--ticks", type=int, default=500)
    args = parser.parse_args()
    asyncio.run(run(args.address, args.ticks))


if __name__ == "__main__":
    main()
