"""bsproxy for asyncio: the names of :mod:`bsproxy`, awaitable.

::

    import asyncio
    from bsproxy import aio

    async def main() -> None:
        async with await aio.connect("robot.local") as robot:
            left = await robot.foot("/dev/i2c-0", 0x10)
            right = await robot.foot("/dev/i2c-0", 0x11)
            imu = await robot.imu("/dev/i2c-0", 0x71)
            rcb3 = await robot.rcb3("/dev/ttyUSB0")
            # In flight together on the one connection, as the Rust client's join! is.
            l, r, a, joints = await asyncio.gather(
                left.calibrated(), right.calibrated(), imu.calibrated(), rcb3.positions()
            )

    asyncio.run(main())

The calls run on the Rust client's runtime, off the event loop; cancelling a task drops its
call. Readings and errors are those of :mod:`bsproxy`.
"""

from __future__ import annotations

import os
from types import TracebackType
from typing import Awaitable, Generic, Optional, Protocol, Tuple, Type, TypeVar, Union

from . import _native
from ._native import Acceleration, DeviceIds, Pressures, ServoLimit, Version

Bus = Union[str, int]
Path = Union[str, "os.PathLike[str]"]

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
]


async def connect(
    address: str = "127.0.0.1",
    *,
    tls_dir: Optional[Path] = None,
    server_name: Optional[str] = None,
    reconnect: bool = False,
    timeout: Optional[float] = None,
) -> Client:
    """Connects to a bsproxy daemon; the arguments are :func:`bsproxy.connect`'s."""
    native = await _native._connect_async(
        address,
        tls_dir=None if tls_dir is None else os.fspath(tls_dir),
        server_name=server_name,
        reconnect=reconnect,
        timeout=timeout,
    )
    return Client(native)


class _Native(Protocol):
    """What every native device has."""

    @property
    def closed(self) -> bool: ...

    def _close_async(self) -> Awaitable[None]: ...


N = TypeVar("N", bound=_Native)
D = TypeVar("D", bound="_Device[_Native]")


class _Device(Generic[N]):
    """What every device has: closing, and ``async with``."""

    __slots__ = ("_native",)

    def __init__(self, native: N) -> None:
        self._native = native

    async def close(self) -> None:
        """Closes the device: the server frees its handle; closing twice does nothing."""
        await self._native._close_async()

    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
        return self._native.closed

    async def __aenter__(self: D) -> D:
        return self

    async def __aexit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None:
        await self.close()

    def __repr__(self) -> str:
        return repr(self._native)


class Foot(_Device[_native.Foot]):
    """A BrainPack foot-pressure sensor."""

    __slots__ = ()

    async def raw(self) -> Pressures:
        """The eight pressures as the sensors read them."""
        return await self._native._raw_async()

    async def calibrated(self) -> Pressures:
        """The eight pressures less the zero mark ``calibrate`` set."""
        return await self._native._calibrated_async()

    async def ids(self) -> DeviceIds:
        """The device id and firmware version."""
        return await self._native._ids_async()

    async def calibrate(self) -> None:
        """Makes the current pressures the zero mark of calibrated readings."""
        await self._native._calibrate_async()


class Imu(_Device[_native.Imu]):
    """The BrainPack accelerometer."""

    __slots__ = ()

    async def raw(self) -> Acceleration:
        """The acceleration as the sensor reads it."""
        return await self._native._raw_async()

    async def calibrated(self) -> Acceleration:
        """The acceleration less the offsets ``calibrate`` measured."""
        return await self._native._calibrated_async()

    async def ids(self) -> DeviceIds:
        """The device id and firmware version."""
        return await self._native._ids_async()

    async def set_orientation(self, orientation: int) -> None:
        """Says which axis points down (0 = +z, flat .. 5 = -y)."""
        await self._native._set_orientation_async(orientation)

    async def calibrate(self, orientation: Optional[int] = None) -> None:
        """Measures the offsets at rest, in the given orientation or the one set."""
        await self._native._calibrate_async(orientation)


class Hand(_Device[_native.Hand]):
    """A BrainPack hand."""

    __slots__ = ()

    async def ids(self) -> DeviceIds:
        """The device id and firmware version."""
        return await self._native._ids_async()

    async def transfer(self, data: bytes, length: int) -> bytes:
        """Writes ``data`` to the device, then reads ``length`` bytes."""
        return await self._native._transfer_async(data, length)


class Compass(_Device[_native.Compass]):
    """A BrainPack compass."""

    __slots__ = ()

    async def ids(self) -> DeviceIds:
        """The device id and firmware version."""
        return await self._native._ids_async()

    async def transfer(self, data: bytes, length: int) -> bytes:
        """Writes ``data`` to the device, then reads ``length`` bytes."""
        return await self._native._transfer_async(data, length)


class Rcb3(_Device[_native.Rcb3]):
    """An RCB-3 servo controller."""

    __slots__ = ()

    async def version(self) -> str:
        """The board's firmware version text."""
        return await self._native._version_async()

    async def positions(self) -> Tuple[float, ...]:
        """The 24 servos' positions, in degrees from centre, in port order."""
        return await self._native._positions_async()

    async def move_servo(
        self, servo: int, degrees: float, speed: Optional[int] = None
    ) -> None:
        """Moves ``servo`` to ``degrees`` at ``speed`` (1..127, default 60), inside its
        limits (else OutsideLimitsError, and nothing is sent)."""
        await self._native._move_servo_async(servo, degrees, speed)

    async def play(self, motion: int) -> None:
        """Plays motion or scenario ``motion`` (0..84) from the board's memory."""
        await self._native._play_async(motion)

    async def stop(self) -> None:
        """Stops what the board is playing."""
        await self._native._stop_async()

    async def keep_alive(self) -> bool:
        """Renews this client's failsafe lease; returns whether a failsafe guards the board."""
        return await self._native._keep_alive_async()

    def limits(self) -> Tuple[ServoLimit, ...]:
        """Every servo's limits as this library checks them (no call to the daemon)."""
        return self._native.limits()


class I2cBus(_Device[_native.I2cBus]):
    """A whole I2C bus, addressed per call."""

    __slots__ = ()

    async def read(self, address: int, length: int) -> bytes:
        """Reads ``length`` bytes from the device at ``address``."""
        return await self._native._read_async(address, length)

    async def write(self, address: int, data: bytes) -> int:
        """Writes ``data`` to the device at ``address``; returns the bytes written."""
        return await self._native._write_async(address, data)

    async def transfer(self, address: int, data: bytes, length: int) -> bytes:
        """Writes ``data``, then reads ``length`` bytes, in one transaction."""
        return await self._native._transfer_async(address, data, length)

    async def scan(self) -> Tuple[int, ...]:
        """The addresses 0x08..0x77 that acknowledge, ascending."""
        return await self._native._scan_async()


class SerialPort(_Device[_native.SerialPort]):
    """A raw serial port."""

    __slots__ = ()

    async def read(self, length: int) -> bytes:
        """Reads up to ``length`` bytes."""
        return await self._native._read_async(length)

    async def write(self, data: bytes) -> int:
        """Writes ``data``; returns the bytes written."""
        return await self._native._write_async(data)

    async def transaction(self, data: bytes, length: int) -> bytes:
        """Writes ``data``, then reads up to ``length`` bytes of the answer."""
        return await self._native._transaction_async(data, length)

    async def configure(
        self,
        baud: int,
        data_bits: Optional[int] = None,
        parity: str = "N",
        stop_bits: Optional[int] = None,
        xonxoff: bool = False,
        rtscts: bool = False,
    ) -> None:
        """Sets the line (8 data bits, no parity, 1 stop bit unless given)."""
        await self._native._configure_async(
            baud, data_bits, parity, stop_bits, xonxoff, rtscts
        )


class Client:
    """A connection to a bsproxy daemon, from :func:`connect`; ``async with`` closes it."""

    __slots__ = ("_native",)

    def __init__(self, native: _native.Client) -> None:
        self._native = native

    async def version(self) -> Version:
        """The server's version."""
        return await self._native._version_async()

    async def info(self) -> Tuple[str, ...]:
        """The device types the server supports, by name."""
        return await self._native._info_async()

    async def ping(self, size: Optional[int] = None) -> float:
        """Echoes ``size`` bytes (default 32) through the server; the round trip in seconds."""
        return await self._native._ping_async(size)

    async def loopback(self, data: bytes) -> bytes:
        """Echoes ``data`` through the server."""
        return await self._native._loopback_async(data)

    async def set_log_level(self, level: Union[int, str]) -> int:
        """Sets the server's diagnostics level; returns the level now in force."""
        return await self._native._set_log_level_async(level)

    async def foot(self, bus: Bus, address: int) -> Foot:
        """Opens the BrainPack foot at ``address`` on ``bus``."""
        return Foot(await self._native._foot_async(bus, address))

    async def imu(self, bus: Bus, address: int) -> Imu:
        """Opens the BrainPack accelerometer at ``address`` on ``bus``."""
        return Imu(await self._native._imu_async(bus, address))

    async def hand(self, bus: Bus, address: int) -> Hand:
        """Opens the BrainPack hand at ``address`` on ``bus``."""
        return Hand(await self._native._hand_async(bus, address))

    async def compass(self, bus: Bus, address: int) -> Compass:
        """Opens the BrainPack compass at ``address`` on ``bus``."""
        return Compass(await self._native._compass_async(bus, address))

    async def rcb3(self, tty: str) -> Rcb3:
        """Opens the RCB-3 on serial port ``tty``."""
        return Rcb3(await self._native._rcb3_async(tty))

    async def i2c(self, bus: Bus) -> I2cBus:
        """Opens the whole I2C bus ``bus`` for raw I/O."""
        return I2cBus(await self._native._i2c_async(bus))

    async def serial(self, tty: str) -> SerialPort:
        """Opens serial port ``tty`` for raw I/O."""
        return SerialPort(await self._native._serial_async(tty))

    async def close(self) -> None:
        """Closes the connection and its devices; later calls raise LinkLostError."""
        await self._native._close_async()

    @property
    def state(self) -> str:
        """``"connected"``, ``"reconnecting"`` or ``"closed"``."""
        return self._native.state

    @property
    def address(self) -> str:
        """The server's address, ``host:port``."""
        return self._native.address

    async def __aenter__(self) -> Client:
        return self

    async def __aexit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None:
        await self.close()

    def __repr__(self) -> str:
        return repr(self._native)
