"""Moves one joint's servo inside its limits, waits until it is there, and reads it back.

    python move_servo.py 127.0.0.1:9195 --joint left_elbow --degrees 20
"""

from __future__ import annotations

import argparse
import sys
import time

import bsproxy

ARRIVED_WITHIN_DEG = 0.5
WAIT_S = 5.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("address", nargs="?", default="127.0.0.1")
    parser.add_argument("--joint", default="left_elbow", help="a joint's name, or a channel 0..23")
    parser.add_argument("--degrees", type=float, default=20.0)
    parser.add_argument("--speed", type=int, default=60)
    args = parser.parse_args()
    servo = int(args.joint) if args.joint.isdigit() else bsproxy.joint(args.joint).servo
    with bsproxy.connect(args.address) as robot:
        rcb3 = robot.rcb3("/dev/ttyUSB0")
        limit = rcb3.limits()[servo]
        print(f"servo {limit.servo} ({limit.joint}) may go {limit.minimum:+.1f}..{limit.maximum:+.1f} deg")
        try:
            rcb3.move_servo(servo, args.degrees, args.speed)
        except bsproxy.OutsideLimitsError as e:
            print(f"refused: {e}", file=sys.stderr)
            return 1
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            # Keeping the failsafe's lease while waiting, where one guards the board.
            rcb3.keep_alive()
            at = rcb3.positions()[servo]
            if abs(at - args.degrees) < ARRIVED_WITHIN_DEG:
                print(f"servo {servo} ({limit.joint}) is at {at:+.1f} deg")
                return 0
            time.sleep(0.02)
        print(f"servo {servo} did not arrive: at {rcb3.positions()[servo]:+.1f} deg", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
