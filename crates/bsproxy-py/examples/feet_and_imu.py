"""Reads both feet and the IMU at 50 Hz and prints them, until Ctrl-C (or --count readings).

    python feet_and_imu.py 127.0.0.1:9195
"""

from __future__ import annotations

import argparse
import time

import bsproxy

RATE_HZ = 50.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("address", nargs="?", default="127.0.0.1")
    parser.add_argument("--count", type=int, default=0, help="stop after this many (0: never)")
    args = parser.parse_args()
    period = 1.0 / RATE_HZ
    with bsproxy.connect(args.address) as robot:
        left = robot.foot("/dev/i2c-0", 0x10)
        right = robot.foot("/dev/i2c-0", 0x11)
        imu = robot.imu("/dev/i2c-0", 0x71)
        taken = 0
        next_at = time.monotonic()
        try:
            while args.count == 0 or taken < args.count:
                l, r, a = left.calibrated(), right.calibrated(), imu.calibrated()
                print(
                    f"left {l.total:5d}  right {r.total:5d}  "
                    f"imu x {a.x:+.2f} y {a.y:+.2f} z {a.z:+.2f} g"
                )
                taken += 1
                next_at += period
                time.sleep(max(0.0, next_at - time.monotonic()))
        except KeyboardInterrupt:
            pass


if __name__ == "__main__":
    main()
