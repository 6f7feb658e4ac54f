"""bsproxy: the robot's BrainPack feet and IMU, its RCB-3 servo controller, and raw I2C and
serial, over the network from a bsproxy daemon.

The blocking API::

    import bsproxy

    with bsproxy.connect("robot.local") as robot:
        left = robot.foot("/dev/i2c-0", 0x10)
        print(left.calibrated().total)
        rcb3 = robot.rcb3("/dev/ttyUSB0")
        rcb3.move_servo("left_elbow", 10.0, speed=60)

The same names awaitable are in :mod:`bsproxy.aio`. Calls release the GIL while they wait and
Ctrl-C interrupts them; a client may be shared between threads. Errors are the classes of this
module, below :class:`Error`; bad arguments raise ``TypeError`` or ``ValueError`` before
anything is sent.

This package is the Rust client library (``bsproxy-client``) compiled as an extension module:
one implementation of the protocol, its reconnecting, its TLS and its servo-limit check.
"""

from ._errors import (
    BusFaultError,
    ConnectError,
    DeviceError,
    DeviceTimeoutError,
    Error,
    ForbiddenError,
    InvalidRequestError,
    LinkLostError,
    NoAcknowledgeError,
    OutsideLimitsError,
    ProtocolError,
    RefusedError,
    RequestRefusedError,
    RequestTimeoutError,
)
from ._native import (
    KHR2_JOINTS,
    Acceleration,
    Client,
    Compass,
    DeviceIds,
    Foot,
    Hand,
    I2cBus,
    Imu,
    Joint,
    Pressures,
    Rcb3,
    Sampled,
    SerialPort,
    ServoLimit,
    Version,
    connect,
    joint,
    sampled_types,
)

__all__ = [
    "connect",
    "Client",
    "Foot",
    "Imu",
    "Hand",
    "Compass",
    "Rcb3",
    "I2cBus",
    "SerialPort",
    "Sampled",
    "sampled_types",
    "Pressures",
    "Acceleration",
    "DeviceIds",
    "Version",
    "ServoLimit",
    "Joint",
    "joint",
    "KHR2_JOINTS",
    "Error",
    "ConnectError",
    "RefusedError",
    "LinkLostError",
    "ForbiddenError",
    "OutsideLimitsError",
    "DeviceError",
    "NoAcknowledgeError",
    "BusFaultError",
    "DeviceTimeoutError",
    "RequestRefusedError",
    "RequestTimeoutError",
    "ProtocolError",
    "InvalidRequestError",
]
