"""An asyncio controller loop: each tick reads both feet, the IMU and the joints together on
one connection, then leans the hips against the sideways tilt, inside the servo limits.

    python aio_controller.py 127.0.0.1:9195 --ticks 100
"""

from __future__ import annotations

import argparse
import asyncio
import time

from bsproxy import aio

TICK_S = 0.02
GAIN_DEG_PER_G = 20.0
HIP_ROLLS = (7, 13)
"""The left and the right hip roll servos."""


async def run(address: str, ticks: int) -> None:
    async with await aio.connect(address) as robot:
        left = await robot.foot("/dev/i2c-0", 0x10)
        right = await robot.foot("/dev/i2c-0", 0x11)
        imu = await robot.imu("/dev/i2c-0", 0x71)
        rcb3 = await robot.rcb3("/dev/ttyUSB0")
        limits = rcb3.limits()
        worst = 0.0
        for tick in range(ticks):
            started = time.monotonic()
            l, r, a, joints = await asyncio.gather(
                left.calibrated(), right.calibrated(), imu.calibrated(), rcb3.positions()
            )
            lean = -GAIN_DEG_PER_G * a.y
            for servo in HIP_ROLLS:
                lo, hi = limits[servo].minimum, limits[servo].maximum
                await rcb3.move_servo(servo, min(hi, max(lo, lean)), 100)
            took = time.monotonic() - started
            worst = max(worst, took)
            if tick % 25 == 0:
                print(
                    f"tick {tick:4d}  feet {l.total:5d}/{r.total:5d}  tilt {a.y:+.2f} g  "
                    f"hips {joints[HIP_ROLLS[0]]:+.1f}/{joints[HIP_ROLLS[1]]:+.1f} deg  "
                    f"{took * 1000:.1f} ms"
                )
            await asyncio.sleep(max(0.0, TICK_S - took))
        print(f"{ticks} ticks, the slowest {worst * 1000:.1f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("address", nargs="?", default="127.0.0.1")
    parser.add_argument("--ticks", type=int, default=500)
    args = parser.parse_args()
    asyncio.run(run(args.address, args.ticks))


if __name__ == "__main__":
    main()
