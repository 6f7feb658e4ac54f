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

The calls run on the Rust client's runtime, off the event loop, and finish through a pipe the
loop watches (nothing on the runtime's threads touches Python); cancelling a task drops its
call. Readings and errors are those of :mod:`bsproxy`.
"""

from __future__ import annotations

import asyncio
import os
import weakref
from types import TracebackType
from typing import Any, Callable, Dict, Generic, Optional, Protocol, Tuple, Type, TypeVar, Union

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
    "Sampled",
]


T = TypeVar("T")


class _LoopPort:
    """One event loop's end of the completion port: a pipe the loop reads, and the futures of
    the calls in flight by number."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        read, write = os.pipe()
        os.set_blocking(read, False)
        os.set_blocking(write, False)
        # The native port owns the write end: a late call never writes to a reused descriptor.
        self.native = _native._Port(write)
        self.read = read
        self.loop = loop
        self.futures: Dict[int, "asyncio.Future[Any]"] = {}
        self.next = 0
        loop.add_reader(read, self._drain)
        weakref.finalize(self, _close_reader, loop, read)

    def _drain(self) -> None:
        try:
            while os.read(self.read, 4096):
                pass
        except BlockingIOError:
            pass
        for call, ok, value in self.native.drain():
            future = self.futures.pop(call, None)
            if future is None or future.done():
                continue
            if ok:
                future.set_result(value)
            else:
                future.set_exception(value)

    def call(self, start: Callable[..., None], *args: Any, **kwargs: Any) -> "asyncio.Future[Any]":
        call, self.next = self.next, self.next + 1
        future = self.loop.create_future()
        # Bad arguments raise here, before anything is registered or sent.
        start(self.native, call, *args, **kwargs)
        self.futures[call] = future
        future.add_done_callback(lambda f: self._done(call, f))
        return future

    def _done(self, call: int, future: "asyncio.Future[Any]") -> None:
        if future.cancelled():
            self.futures.pop(call, None)
            self.native.cancel(call)


def _close_reader(loop: asyncio.AbstractEventLoop, read: int) -> None:
    if not loop.is_closed():
        loop.remove_reader(read)
    os.close(read)


_ports: "weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, _LoopPort]" = weakref.WeakKeyDictionary()


def _call(start: Callable[..., None], *args: Any, **kwargs: Any) -> "asyncio.Future[Any]":
    """Starts a native call on the running loop's port; the future of its outcome."""
    loop = asyncio.get_running_loop()
    port = _ports.get(loop)
    if port is None:
        port = _ports[loop] = _LoopPort(loop)
    return port.call(start, *args, **kwargs)


async def connect(
    address: str = "127.0.0.1",
    *,
    tls_dir: Optional[Path] = None,
    server_name: Optional[str] = None,
    reconnect: bool = False,
    timeout: Optional[float] = None,
) -> Client:
    """Connects to a bsproxy daemon; the arguments are :func:`bsproxy.connect`'s."""
    native: _native.Client = await _call(
        _native._connect_async,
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

    def _close_async(self, port: _native._Port, id: int) -> None: ...


N = TypeVar("N", bound=_Native)
D = TypeVar("D", bound="_Device[_Native]")


class _Device(Generic[N]):
    """What every device has: closing, and ``async with``."""

    __slots__ = ("_native",)

    def __init__(self, native: N) -> None:
        self._native = native

    async def close(self) -> None:
        """Closes the device: the server frees its handle; closing twice does nothing."""
        await _call(self._native._close_async)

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
        value: Pressures = await _call(self._native._raw_async)
        return value

    async def calibrated(self) -> Pressures:
        """The eight pressures less the zero mark ``calibrate`` set."""
        value: Pressures = await _call(self._native._calibrated_async)
        return value

    async def ids(self) -> DeviceIds:
        """The device id and firmware version."""
        value: DeviceIds = await _call(self._native._ids_async)
        return value

    async def calibrate(self) -> None:
        """Makes the current pressures the zero mark of calibrated readings."""
        await _call(self._native._calibrate_async)


class Sampled(_Device[_native.Sampled]):
    """Any device type with readings, by its key (``bsproxy.sampled_types()``)."""

    __slots__ = ()

    @property
    def device(self) -> str:
        """The type's key (``"foot"``)."""
        return self._native.device

    @property
    def reads(self) -> "list[str]":
        """What it can read (``"raw"``, ``"calibrated"``; ``"positions"``)."""
        return self._native.reads

    async def read(self, read: str) -> "list[int]":
        """One reading, ``read`` one of ``reads``: its values as the device gives them."""
        value: "list[int]" = await _call(self._native._read_async, read)
        return value


class Imu(_Device[_native.Imu]):
    """The BrainPack accelerometer."""

    __slots__ = ()

    async def raw(self) -> Acceleration:
        """The acceleration as the sensor reads it."""
        value: Acceleration = await _call(self._native._raw_async)
        return value

    async def calibrated(self) -> Acceleration:
        """The acceleration less the offsets ``calibrate`` measured."""
        value: Acceleration = await _call(self._native._calibrated_async)
        return value

    async def ids(self) -> DeviceIds:
        """The device id and firmware version."""
        value: DeviceIds = await _call(self._native._ids_async)
        return value

    async def set_orientation(self, orientation: int) -> None:
        """Says which axis points down (0 = +z, flat .. 5 = -y)."""
        await _call(self._native._set_orientation_async, orientation)

    async def calibrate(self, orientation: Optional[int] = None) -> None:
        """Measures the offsets at rest, in the given orientation or the one set."""
        await _call(self._native._calibrate_async, orientation)


class Hand(_Device[_native.Hand]):
    """A BrainPack hand."""

    __slots__ = ()

    async def ids(self) -> DeviceIds:
        """The device id and firmware version."""
        value: DeviceIds = await _call(self._native._ids_async)
        return value

    async def transfer(self, data: bytes, length: int) -> bytes:
        """Writes ``data`` to the device, then reads ``length`` bytes."""
        value: bytes = await _call(self._native._transfer_async, data, length)
        return value


class Compass(_Device[_native.Compass]):
    """A BrainPack compass."""

    __slots__ = ()

    async def ids(self) -> DeviceIds:
        """The device id and firmware version."""
        value: DeviceIds = await _call(self._native._ids_async)
        return value

    async def transfer(self, data: bytes, length: int) -> bytes:
        """Writes ``data`` to the device, then reads ``length`` bytes."""
        value: bytes = await _call(self._native._transfer_async, data, length)
        return value


class Rcb3(_Device[_native.Rcb3]):
    """An RCB-3 servo controller."""

    __slots__ = ()

    async def version(self) -> str:
        """The board's firmware version text."""
        value: str = await _call(self._native._version_async)
        return value

    async def positions(self) -> Tuple[float, ...]:
        """The 24 servos' positions, in degrees from centre, in port order."""
        value: Tuple[float, ...] = await _call(self._native._positions_async)
        return value

    async def move_servo(
        self, servo: Union[int, str], degrees: float, speed: Optional[int] = None
    ) -> None:
        """Moves ``servo`` (a channel 0..23 or a joint's name, ``"left_knee"``) to ``degrees``
        at ``speed`` (1..127, default 60), inside its limits (else OutsideLimitsError, and
        nothing is sent)."""
        await _call(self._native._move_servo_async, servo, degrees, speed)

    async def play(self, motion: int) -> None:
        """Plays motion or scenario ``motion`` (0..84) from the board's memory."""
        await _call(self._native._play_async, motion)

    async def stop(self) -> None:
        """Stops what the board is playing."""
        await _call(self._native._stop_async)

    async def keep_alive(self) -> bool:
        """Renews this client's failsafe lease; returns whether a failsafe guards the board."""
        value: bool = await _call(self._native._keep_alive_async)
        return value

    def limits(self) -> Tuple[ServoLimit, ...]:
        """Every servo's limits as this library checks them (no call to the daemon)."""
        return self._native.limits()


class I2cBus(_Device[_native.I2cBus]):
    """A whole I2C bus, addressed per call."""

    __slots__ = ()

    async def read(self, address: int, length: int) -> bytes:
        """Reads ``length`` bytes from the device at ``address``."""
        value: bytes = await _call(self._native._read_async, address, length)
        return value

    async def write(self, address: int, data: bytes) -> int:
        """Writes ``data`` to the device at ``address``; returns the bytes written."""
        value: int = await _call(self._native._write_async, address, data)
        return value

    async def transfer(self, address: int, data: bytes, length: int) -> bytes:
        """Writes ``data``, then reads ``length`` bytes, in one transaction."""
        value: bytes = await _call(self._native._transfer_async, address, data, length)
        return value

    async def scan(self) -> Tuple[int, ...]:
        """The addresses 0x08..0x77 that acknowledge, ascending."""
        value: Tuple[int, ...] = await _call(self._native._scan_async)
        return value


class SerialPort(_Device[_native.SerialPort]):
    """A raw serial port."""

    __slots__ = ()

    async def read(self, length: int) -> bytes:
        """Reads up to ``length`` bytes."""
        value: bytes = await _call(self._native._read_async, length)
        return value

    async def write(self, data: bytes) -> int:
        """Writes ``data``; returns the bytes written."""
        value: int = await _call(self._native._write_async, data)
        return value

    async def transaction(self, data: bytes, length: int) -> bytes:
        """Writes ``data``, then reads up to ``length`` bytes of the answer."""
        value: bytes = await _call(self._native._transaction_async, data, length)
        return value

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
        await _call(self._native._configure_async, 
            baud, data_bits, parity, stop_bits, xonxoff, rtscts
        )


class Client:
    """A connection to a bsproxy daemon, from :func:`connect`; ``async with`` closes it."""

    __slots__ = ("_native",)

    def __init__(self, native: _native.Client) -> None:
        self._native = native

    async def version(self) -> Version:
        """The server's version."""
        value: Version = await _call(self._native._version_async)
        return value

    async def info(self) -> Tuple[str, ...]:
        """The device types the server supports, by name."""
        value: Tuple[str, ...] = await _call(self._native._info_async)
        return value

    async def ping(self, size: Optional[int] = None) -> float:
        """Echoes ``size`` bytes (default 32) through the server; the round trip in seconds."""
        value: float = await _call(self._native._ping_async, size)
        return value

    async def loopback(self, data: bytes) -> bytes:
        """Echoes ``data`` through the server."""
        value: bytes = await _call(self._native._loopback_async, data)
        return value

    async def set_log_level(self, level: Union[int, str]) -> int:
        """Sets the server's diagnostics level; returns the level now in force."""
        value: int = await _call(self._native._set_log_level_async, level)
        return value

    async def foot(self, bus: Bus, address: int) -> Foot:
        """Opens the BrainPack foot at ``address`` on ``bus``."""
        return Foot(await _call(self._native._foot_async, bus, address))

    async def sampled(self, device: str, path: Bus, address: Optional[int] = None) -> Sampled:
        """Opens ``path`` as a ``device`` with readings, by its key (``"foot"``), at
        ``address`` for a type that sits at one on its I2C bus."""
        return Sampled(await _call(self._native._sampled_async, device, path, address))

    async def imu(self, bus: Bus, address: int) -> Imu:
        """Opens the BrainPack accelerometer at ``address`` on ``bus``."""
        return Imu(await _call(self._native._imu_async, bus, address))

    async def hand(self, bus: Bus, address: int) -> Hand:
        """Opens the BrainPack hand at ``address`` on ``bus``."""
        return Hand(await _call(self._native._hand_async, bus, address))

    async def compass(self, bus: Bus, address: int) -> Compass:
        """Opens the BrainPack compass at ``address`` on ``bus``."""
        return Compass(await _call(self._native._compass_async, bus, address))

    async def rcb3(self, tty: str) -> Rcb3:
        """Opens the RCB-3 on serial port ``tty``."""
        return Rcb3(await _call(self._native._rcb3_async, tty))

    async def i2c(self, bus: Bus) -> I2cBus:
        """Opens the whole I2C bus ``bus`` for raw I/O."""
        return I2cBus(await _call(self._native._i2c_async, bus))

    async def serial(self, tty: str) -> SerialPort:
        """Opens serial port ``tty`` for raw I/O."""
        return SerialPort(await _call(self._native._serial_async, tty))

    async def close(self) -> None:
        """Closes the connection and its devices; later calls raise LinkLostError."""
        await _call(self._native._close_async)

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
