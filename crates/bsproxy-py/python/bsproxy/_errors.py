"""The exceptions bsproxy raises, by what went wrong (never by parsing a message).

Every one derives from :class:`Error` and, where Python has a builtin for the same meaning,
from that too: ``except ConnectionError`` catches a lost link, ``except TimeoutError`` a call
that got no answer in time. Each keeps the server's own words in ``server_text`` (``None``
when the error came from this side). Bad arguments are not among them: those raise
``TypeError`` or ``ValueError`` before anything is sent.
"""

from __future__ import annotations

from typing import Optional


class Error(Exception):
    """Base of every bsproxy error."""

    server_text: Optional[str]
    """What the server said, if it said something."""

    def __init__(self, message: str, server_text: Optional[str] = None) -> None:
        super().__init__(message)
        self.server_text = server_text


class ConnectError(Error, ConnectionError):
    """The daemon could not be reached: nothing listening, no route, a name that does not
    resolve, a TLS handshake that failed."""


class RefusedError(Error, ConnectionError):
    """The daemon turned the connection away or closed it, saying why: ``reason`` is
    ``"full"`` (no free slot, or too many from this address), ``"not_allowed"`` (this address
    may not connect), ``"evicted"`` (closed to make room), ``"cut_off"`` (closed for what this
    client did) or ``"other"``."""

    reason: str

    def __init__(
        self, message: str, server_text: Optional[str] = None, reason: str = "other"
    ) -> None:
        super().__init__(message, server_text)
        self.reason = reason


class LinkLostError(Error, ConnectionError):
    """The connection broke or was closed. A reconnecting client raises this while it
    reconnects; the next call after it is back succeeds."""


class ForbiddenError(Error, PermissionError):
    """This client may not do that: its role observes (a move, a write), or the operator's
    policy forbids it (a motion not in ``allow-play``)."""


class OutsideLimitsError(Error, ValueError):
    """A servo was told to go outside its limits, refused by this library before sending
    (then ``servo``, ``degrees``, ``minimum`` and ``maximum`` say what) or by the daemon."""

    servo: Optional[int]
    degrees: Optional[float]
    minimum: Optional[float]
    maximum: Optional[float]

    def __init__(
        self,
        message: str,
        server_text: Optional[str] = None,
        servo: Optional[int] = None,
        degrees: Optional[float] = None,
        minimum: Optional[float] = None,
        maximum: Optional[float] = None,
    ) -> None:
        super().__init__(message, server_text)
        self.servo = servo
        self.degrees = degrees
        self.minimum = minimum
        self.maximum = maximum


class DeviceError(Error):
    """The device failed; the link is fine and the next call may succeed."""


class NoAcknowledgeError(DeviceError):
    """Nothing acknowledged at the address: no device there, or it is unpowered."""


class BusFaultError(DeviceError):
    """The bus reported a fault: ``fault`` is ``"arbitration_lost"``, ``"bus_error"``,
    ``"overrun"`` or ``"bus_timeout"``."""

    fault: str

    def __init__(
        self, message: str, server_text: Optional[str] = None, fault: str = "bus_error"
    ) -> None:
        super().__init__(message, server_text)
        self.fault = fault


class DeviceTimeoutError(DeviceError, TimeoutError):
    """The device did not answer within the daemon's deadline."""


class RequestRefusedError(Error):
    """The daemon refused the request for another reason (a device not in its allowlist, a
    device type it does not know, a device answering wrong); ``server_text`` says which."""


class RequestTimeoutError(Error, TimeoutError):
    """No answer within the client's ``timeout``."""


class ProtocolError(Error):
    """The peer sent what the protocol does not allow (not a bsproxy daemon, or a plain
    client on a TLS port); the connection is closed."""


class InvalidRequestError(Error, ValueError):
    """The request cannot be sent as given (a device name too long for the wire, certificate
    files that cannot be read)."""


__all__ = [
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
