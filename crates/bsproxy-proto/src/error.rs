//! The typed errors of the protocol layer. Each is `Copy + Eq`, and its `Display` is the text a
//! fail response carries: what was wrong, and what is allowed.

use crate::ids::MsgId;
use crate::values::{Handle, RangeError, Tid};
use crate::wire::list_bytes;

/// Why a frame could not be taken off the stream. Each case knows how many bytes to skip, from
/// the start of the frame, so the reader stays in sync (protocol.md §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// The msg id is not in the table of protocol.md §3: the request is undecipherable.
    #[error("message id 0x{id:02x} is not a known message")]
    UnknownMessage {
        /// The byte that named no message.
        id: u8,
        /// The tid the peer sent.
        tid: Tid,
        /// Header plus declared body.
        skip: usize,
    },
    /// The declared body is longer than a message may be.
    #[error("{msg} body of {blen} bytes exceeds {max}")]
    BodyTooLong {
        /// The message.
        msg: MsgId,
        /// The tid the peer sent.
        tid: Tid,
        /// The declared body length.
        blen: u8,
        /// The most allowed.
        max: usize,
        /// Header plus declared body.
        skip: usize,
    },
    /// A response whose `pf` byte is neither `'P'` nor `'F'`.
    #[error("response pass/fail byte 0x{byte:02x} is neither 'P' nor 'F'")]
    BadPassFail {
        /// The byte received.
        byte: u8,
        /// Header plus declared body.
        skip: usize,
    },
}

impl FrameError {
    /// How many bytes, from the start of the frame, belong to the bad frame.
    pub fn skip(&self) -> usize {
        match *self {
            FrameError::UnknownMessage { skip, .. }
            | FrameError::BodyTooLong { skip, .. }
            | FrameError::BadPassFail { skip, .. } => skip,
        }
    }
}

/// Why a body could not be decoded (protocol.md §3.1, §3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The body ends before a field.
    #[error("body ends before the {field} field")]
    Truncated {
        /// The field that is missing.
        field: &'static str,
    },
    /// A zstr without its terminator.
    #[error("{field} has no NUL terminator")]
    MissingNul {
        /// The field.
        field: &'static str,
    },
    /// Bytes after the last field.
    #[error("{count} unexpected byte(s) after the last field")]
    Trailing {
        /// How many bytes are left over.
        count: usize,
    },
    /// A number outside its range.
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// A length over its limit.
    #[error("{field} {len} exceeds {max}")]
    TooLong {
        /// What is too long.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The most allowed.
        max: usize,
    },
    /// A text with a byte that is not printable ASCII.
    #[error("{field} contains byte 0x{byte:02x}, which is not printable ASCII")]
    NotAscii {
        /// The field.
        field: &'static str,
        /// The offending byte.
        byte: u8,
    },
    /// A text that must not be empty.
    #[error("{field} is empty")]
    Empty {
        /// The field.
        field: &'static str,
    },
    /// The `none` device type or an unknown one.
    #[error(
        "device type 0x{byte:02x} is not supported (allowed: {})",
        Bytes(allowed)
    )]
    UnknownDeviceType {
        /// The byte received.
        byte: u8,
        /// The device types' bytes, in spec order.
        allowed: &'static [u8],
    },
    /// A request for a handle that is not open on this connection.
    #[error("handle {0} is not open")]
    HandleNotOpen(Handle),
    /// A device command id that the device type does not define.
    #[error(
        "command 0x{cmd:02x} is not defined for {dev} (allowed: {})",
        Allowed(allowed)
    )]
    UnknownCommand {
        /// The device type of the handle, by name.
        dev: &'static str,
        /// The command byte.
        cmd: u8,
        /// The command bytes the type defines, in spec order.
        allowed: &'static [u8],
    },
    /// A device type whose command set was never defined (hand, compass; protocol.md §7.3).
    #[error("the command set of {dev} is not defined; only 'i' (get ids) is")]
    UndefinedCommandSet {
        /// The device type, by name.
        dev: &'static str,
    },
    /// A message that the handle's device type does not take.
    #[error("{msg} is not supported on {dev} handles")]
    NotSupported {
        /// The message.
        msg: MsgId,
        /// The device type, by name.
        dev: &'static str,
    },
    /// An ioctl body that is neither of the two layouts.
    #[error(
        "ioctl body is {len} bytes; expected 8 or 9 (u16 baud rate), 10 or 11 (u32 baud rate)"
    )]
    IoctlLength {
        /// The body length received.
        len: usize,
    },
    /// A parity that is not N, E or O.
    #[error("parity 0x{byte:02x} is not one of 'N', 'E', 'O'")]
    BadParity {
        /// The byte received.
        byte: u8,
    },
    /// A flag that must be 0 or 1.
    #[error("{field} {value} is not 0 or 1")]
    BadFlag {
        /// The field.
        field: &'static str,
        /// The value received.
        value: u8,
    },
    /// A message that only a server sends (the `'e'` error message).
    #[error("{msg} is not a request")]
    NotARequest {
        /// The message.
        msg: MsgId,
    },
}

/// Why a value could not be encoded: it would not fit the limits of protocol.md §2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// The body would exceed what a message may carry.
    #[error("{msg} body of {len} bytes exceeds {max}")]
    BodyTooLong {
        /// The message.
        msg: MsgId,
        /// The body length it would have.
        len: usize,
        /// The most allowed.
        max: usize,
    },
}

/// Shows a list of allowed command bytes in an error text.
struct Allowed(&'static [u8]);

/// Bytes allowed: a range when they follow each other, as the device types do in protocol.md §5.
struct Bytes(&'static [u8]);

impl std::fmt::Display for Bytes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let bytes = self.0;
        let consecutive = bytes
            .windows(2)
            .all(|w| matches!(w, [a, b] if a.wrapping_add(1) == *b));
        match (bytes.first(), bytes.last()) {
            (Some(first), Some(last)) if consecutive => write!(f, "0x{first:02x}..0x{last:02x}"),
            _ => list_bytes(bytes, f),
        }
    }
}

impl std::fmt::Display for Allowed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        list_bytes(self.0, f)
    }
}
