"""Type stubs of ``bsproxy._native``, the Rust client compiled for Python (held to the
compiled module by ``tests/test_stub.py``)."""

import os
from types import TracebackType
from typing import Any, Iterator, List, Optional, Tuple, Type, TypeVar, Union, final

_T = TypeVar("_T")
Bus = Union[str, int]
Data = Union[bytes, bytearray]

KHR2_JOINTS: Tuple[Joint, ...]
"""The KHR-2HV's 17 joints in channel order, as its RCB-3 is wired (channels 4, 8, 9, 15 and
21..23 carry no servo)."""

def sampled_types() -> List[str]:
    """The keys of the device types with readings (``"foot"``, ``"imu"``, ``"rcb3"``), which
    ``client.sampled`` opens."""

def joint(name: str) -> Joint:
    """The joint of a name, readable (``"left knee"``) or ROS's (``"left_knee"``); ValueError
    for any other."""

def connect(
    address: str = "127.0.0.1",
    *,
    tls_dir: Union[str, os.PathLike[str], None] = None,
    server_name: Optional[str] = None,
    reconnect: bool = False,
    timeout: Optional[float] = None,
) -> Client:
    """Connects to a bsproxy daemon."""

def _connect_async(
    port: _Port,
    id: int,
    address: str = "127.0.0.1",
    *,
    tls_dir: Union[str, os.PathLike[str], None] = None,
    server_name: Optional[str] = None,
    reconnect: bool = False,
    timeout: Optional[float] = None,
) -> None: ...

@final
class _Port:
    """An event loop's completion port: calls started on it finish through ``drain``."""
    def __init__(self, wake: int) -> None: ...
    def drain(self) -> List[Tuple[int, bool, Any]]: ...
    def cancel(self, call: int) -> None: ...

@final
class Client:
    """A connection to a bsproxy daemon."""
    def version(self) -> Version:
        """The server's version."""
    def _version_async(self, port: _Port, id: int) -> None: ...
    def info(self) -> Tuple[str, ...]:
        """The device types the server supports, by name."""
    def _info_async(self, port: _Port, id: int) -> None: ...
    def ping(self, size: Optional[int] = None) -> float:
        """Echoes ``size`` bytes; the round trip in seconds."""
    def _ping_async(self, port: _Port, id: int, size: Optional[int] = None) -> None: ...
    def loopback(self, data: Data) -> bytes:
        """Echoes ``data`` through the server."""
    def _loopback_async(self, port: _Port, id: int, data: Data) -> None: ...
    def set_log_level(self, level: Union[int, str]) -> int:
        """Sets the server's diagnostics level."""
    def _set_log_level_async(self, port: _Port, id: int, level: Union[int, str]) -> None: ...
    def foot(self, bus: Bus, address: int) -> Foot:
        """Opens the BrainPack foot at ``address`` on ``bus``."""
    def _foot_async(self, port: _Port, id: int, bus: Bus, address: int) -> None: ...
    def sampled(self, device: str, path: Bus, address: Optional[int] = None) -> Sampled:
        """Opens ``path`` as a ``device`` with readings, by its key."""
    def _sampled_async(
        self, port: _Port, id: int, device: str, path: Bus, address: Optional[int] = None
    ) -> None: ...
    def imu(self, bus: Bus, address: int) -> Imu:
        """Opens the BrainPack accelerometer."""
    def _imu_async(self, port: _Port, id: int, bus: Bus, address: int) -> None: ...
    def hand(self, bus: Bus, address: int) -> Hand:
        """Opens the BrainPack hand."""
    def _hand_async(self, port: _Port, id: int, bus: Bus, address: int) -> None: ...
    def compass(self, bus: Bus, address: int) -> Compass:
        """Opens the BrainPack compass."""
    def _compass_async(self, port: _Port, id: int, bus: Bus, address: int) -> None: ...
    def rcb3(self, tty: str) -> Rcb3:
        """Opens the RCB-3 on ``tty``."""
    def _rcb3_async(self, port: _Port, id: int, tty: str) -> None: ...
    def i2c(self, bus: Bus) -> I2cBus:
        """Opens the whole I2C bus ``bus``."""
    def _i2c_async(self, port: _Port, id: int, bus: Bus) -> None: ...
    def serial(self, tty: str) -> SerialPort:
        """Opens serial port ``tty``."""
    def _serial_async(self, port: _Port, id: int, tty: str) -> None: ...
    def close(self) -> None:
        """Closes the connection and its devices."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def state(self) -> str:
        """``"connected"``, ``"reconnecting"`` or ``"closed"``."""
    @property
    def address(self) -> str:
        """The server's address, ``host:port``."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...

@final
class Foot:
    """A BrainPack foot-pressure sensor, opened with ``client.foot(bus, address)``."""
    def raw(self) -> Pressures:
        """The eight pressures as the sensors read them."""
    def _raw_async(self, port: _Port, id: int) -> None: ...
    def calibrated(self) -> Pressures:
        """The eight pressures less the zero mark ``calibrate`` set."""
    def _calibrated_async(self, port: _Port, id: int) -> None: ...
    def ids(self) -> DeviceIds:
        """The device id and firmware version."""
    def _ids_async(self, port: _Port, id: int) -> None: ...
    def calibrate(self) -> None:
        """Makes the current pressures the zero mark of calibrated readings."""
    def _calibrate_async(self, port: _Port, id: int) -> None: ...
    def close(self) -> None:
        """Closes the device; later calls raise ValueError."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...

@final
class Imu:
    """The BrainPack accelerometer, opened with ``client.imu(bus, address)``."""
    def raw(self) -> Acceleration:
        """The acceleration as the sensor reads it."""
    def _raw_async(self, port: _Port, id: int) -> None: ...
    def calibrated(self) -> Acceleration:
        """The acceleration less the offsets ``calibrate`` measured."""
    def _calibrated_async(self, port: _Port, id: int) -> None: ...
    def ids(self) -> DeviceIds:
        """The device id and firmware version."""
    def _ids_async(self, port: _Port, id: int) -> None: ...
    def set_orientation(self, orientation: int) -> None:
        """Says which axis points down (0 = +z, flat .. 5 = -y)."""
    def _set_orientation_async(self, port: _Port, id: int, orientation: int) -> None: ...
    def calibrate(self, orientation: Optional[int] = None) -> None:
        """Measures the offsets at rest."""
    def _calibrate_async(self, port: _Port, id: int, orientation: Optional[int] = None) -> None: ...
    def close(self) -> None:
        """Closes the device; later calls raise ValueError."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...

@final
class Hand:
    """A BrainPack hand, opened with ``client.hand(bus, address)``."""
    def ids(self) -> DeviceIds:
        """The device id and firmware version."""
    def _ids_async(self, port: _Port, id: int) -> None: ...
    def transfer(self, data: Data, length: int) -> bytes:
        """Writes ``data``, then reads ``length`` bytes."""
    def _transfer_async(self, port: _Port, id: int, data: Data, length: int) -> None: ...
    def close(self) -> None:
        """Closes the device; later calls raise ValueError."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...

@final
class Compass:
    """A BrainPack compass, opened with ``client.compass(bus, address)``."""
    def ids(self) -> DeviceIds:
        """The device id and firmware version."""
    def _ids_async(self, port: _Port, id: int) -> None: ...
    def transfer(self, data: Data, length: int) -> bytes:
        """Writes ``data``, then reads ``length`` bytes."""
    def _transfer_async(self, port: _Port, id: int, data: Data, length: int) -> None: ...
    def close(self) -> None:
        """Closes the device; later calls raise ValueError."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...

@final
class Rcb3:
    """An RCB-3 servo controller, opened with ``client.rcb3(tty)``."""
    def version(self) -> str:
        """The board's firmware version text."""
    def _version_async(self, port: _Port, id: int) -> None: ...
    def positions(self) -> Tuple[float, ...]:
        """The 24 servos' positions in degrees, in port order."""
    def _positions_async(self, port: _Port, id: int) -> None: ...
    def move_servo(self, servo: Union[int, str], degrees: float, speed: Optional[int] = None) -> None:
        """Moves ``servo`` (a channel 0..23 or a joint's name) to ``degrees`` inside its limits."""
    def _move_servo_async(self, port: _Port, id: int, servo: Union[int, str], degrees: float, speed: Optional[int] = None) -> None: ...
    def play(self, motion: int) -> None:
        """Plays motion or scenario ``motion`` (0..84)."""
    def _play_async(self, port: _Port, id: int, motion: int) -> None: ...
    def stop(self) -> None:
        """Stops what the board is playing."""
    def _stop_async(self, port: _Port, id: int) -> None: ...
    def keep_alive(self) -> bool:
        """Renews the failsafe lease; whether a failsafe guards the board."""
    def _keep_alive_async(self, port: _Port, id: int) -> None: ...
    def close(self) -> None:
        """Closes the device; later calls raise ValueError."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...
    def limits(self) -> Tuple[ServoLimit, ...]:
        """Every servo's limits as this library checks them."""

@final
class I2cBus:
    """A whole I2C bus, opened with ``client.i2c(bus)``."""
    def read(self, address: int, length: int) -> bytes:
        """Reads ``length`` bytes from ``address``."""
    def _read_async(self, port: _Port, id: int, address: int, length: int) -> None: ...
    def write(self, address: int, data: Data) -> int:
        """Writes ``data`` to ``address``; the bytes written."""
    def _write_async(self, port: _Port, id: int, address: int, data: Data) -> None: ...
    def transfer(self, address: int, data: Data, length: int) -> bytes:
        """Writes, then reads, in one transaction."""
    def _transfer_async(self, port: _Port, id: int, address: int, data: Data, length: int) -> None: ...
    def scan(self) -> Tuple[int, ...]:
        """The addresses 0x08..0x77 that acknowledge."""
    def _scan_async(self, port: _Port, id: int) -> None: ...
    def close(self) -> None:
        """Closes the device; later calls raise ValueError."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...

@final
class Sampled:
    """Any device type with readings, opened with ``client.sampled(device, path, address)``."""
    @property
    def device(self) -> str:
        """The type's key (``"foot"``)."""
    @property
    def reads(self) -> List[str]:
        """What it can read."""
    def read(self, read: str) -> List[int]:
        """One reading: its values as the device gives them."""
    def _read_async(self, port: _Port, id: int, read: str) -> None: ...
    def close(self) -> None:
        """Closes the device; later calls raise ValueError."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...

@final
class SerialPort:
    """A raw serial port, opened with ``client.serial(tty)``."""
    def read(self, length: int) -> bytes:
        """Reads up to ``length`` bytes."""
    def _read_async(self, port: _Port, id: int, length: int) -> None: ...
    def write(self, data: Data) -> int:
        """Writes ``data``; the bytes written."""
    def _write_async(self, port: _Port, id: int, data: Data) -> None: ...
    def transaction(self, data: Data, length: int) -> bytes:
        """Writes, then reads up to ``length`` bytes."""
    def _transaction_async(self, port: _Port, id: int, data: Data, length: int) -> None: ...
    def configure(self, baud: int, data_bits: Optional[int] = None, parity: str = "N", stop_bits: Optional[int] = None, xonxoff: bool = False, rtscts: bool = False) -> None:
        """Sets the line."""
    def _configure_async(self, port: _Port, id: int, baud: int, data_bits: Optional[int] = None, parity: str = "N", stop_bits: Optional[int] = None, xonxoff: bool = False, rtscts: bool = False) -> None: ...
    def close(self) -> None:
        """Closes the device; later calls raise ValueError."""
    def _close_async(self, port: _Port, id: int) -> None: ...
    @property
    def closed(self) -> bool:
        """Whether the device has been closed."""
    def __enter__(self: _T) -> _T: ...
    def __exit__(
        self,
        kind: Optional[Type[BaseException]],
        value: Optional[BaseException],
        traceback: Optional[TracebackType],
    ) -> None: ...

@final
class Pressures:
    """Eight foot pressures, 0..255: six on the sole, then the left and right toe."""
    @property
    def values(self) -> Tuple[int, ...]: ...
    @property
    def sole(self) -> Tuple[int, ...]: ...
    @property
    def toes(self) -> Tuple[int, ...]: ...
    @property
    def total(self) -> int: ...
    @property
    def calibrated(self) -> bool: ...
    def __len__(self) -> int: ...
    def __getitem__(self, index: int) -> int: ...
    def __iter__(self) -> Iterator[int]: ...

@final
class Acceleration:
    """x, y, z in g, and the raw bytes they come from."""
    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def z(self) -> float: ...
    @property
    def raw(self) -> Tuple[int, int, int]: ...
    @property
    def calibrated(self) -> bool: ...

@final
class DeviceIds:
    """A BrainPack device's id, the type it names, and its firmware version."""
    @property
    def device_id(self) -> int: ...
    @property
    def kind(self) -> Optional[str]: ...
    @property
    def version(self) -> int: ...

@final
class Version:
    """The server's version reply, split into its fields."""
    @property
    def text(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def version(self) -> str: ...
    @property
    def build_date(self) -> str: ...
    @property
    def build_time(self) -> str: ...

@final
class Joint:
    """One joint of the KHR-2HV: the channel that drives it, its names, the axis it turns about
    (x forward, y left, z up) and ``direction``, +1 or -1: the joint's angle over the servo's."""
    @property
    def servo(self) -> int: ...
    @property
    def name(self) -> str: ...
    @property
    def ros_name(self) -> str: ...
    @property
    def axis(self) -> str: ...
    @property
    def direction(self) -> int: ...

@final
class ServoLimit:
    """One servo's limits in the servo's degrees, and the KHR-2 joint on it (None where a KHR-2
    has no servo)."""
    @property
    def servo(self) -> int: ...
    @property
    def joint(self) -> Optional[str]: ...
    @property
    def ros_name(self) -> Optional[str]: ...
    @property
    def minimum(self) -> float: ...
    @property
    def maximum(self) -> float: ...
