//! The serial side every serial device type shares: the rules of a line (what it opens at,
//! whether clients may change it, how raw bytes written on it are read), the generic RS-232
//! type's, and the shape of a device command carried over a tty (an optional handshake, a
//! frame, a reply of known length within a time).

use crate::device::{DeviceCommand, FirmwareError};
use crate::line::{DataBits, LineSettings, Parity, StopBits};

/// Reads raw bytes written on a handle as the device's frames: each whole frame is the command
/// it carries, so it can be checked as that command's DevCmd would be, and the device's answer
/// to them is known, so it can be waited for with the write.
pub type FrameReader = fn(&[u8]) -> Result<Frames, FramesError>;

/// What raw bytes carry, as the device's protocol reads them.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Frames {
    /// The commands of the whole frames, in order.
    pub commands: Vec<DeviceCommand>,
    /// How many bytes the device answers them with.
    pub reply_len: usize,
    /// How long those answers may take, in milliseconds.
    pub reply_wait_ms: u64,
}

/// What a serial type's line is: the settings a tty opens at for it, whether a client may
/// change them, and how raw bytes written on it are taken.
#[derive(Debug, Clone, Copy)]
pub struct LineRule {
    /// The settings a tty opens at for this type.
    pub opens_at: LineSettings,
    /// Whether an ioctl may change them (one that repeats them is always fine).
    pub settable: bool,
    /// `None`: raw bytes are the client's to send. `Some`: raw bytes must be whole frames of
    /// the device's protocol, each read as its command.
    pub frames: Option<FrameReader>,
}

/// A generic RS-232 port: 9600 8N1 until a client sets it, and any bytes.
pub const RAW_PORT: LineRule = LineRule {
    opens_at: GENERIC_DEFAULT,
    settable: true,
    frames: None,
};

/// Why raw bytes are not whole frames of a device's protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FramesError {
    /// A byte that starts no frame.
    #[error("byte 0x{byte:02x} at offset {at} starts no {device} frame")]
    Garbage {
        /// The device's name.
        device: &'static str,
        /// Where, from the first byte written.
        at: usize,
        /// The byte.
        byte: u8,
    },
    /// The last frame stops short.
    #[error("the {device} frame at offset {at} is cut short ({got} bytes)")]
    Partial {
        /// The device's name.
        device: &'static str,
        /// Where it starts.
        at: usize,
        /// How many of its bytes were written.
        got: usize,
    },
    /// A whole frame the device would refuse: a bad checksum or a value out of range.
    #[error("the {device} frame at offset {at} has a bad checksum or a value out of range")]
    Rejected {
        /// The device's name.
        device: &'static str,
        /// Where it starts.
        at: usize,
    },
}

/// The line a generic RS-232 port opens with until a client sets it: 9600 8N1 \[decided\].
pub const GENERIC_DEFAULT: LineSettings = LineSettings {
    baud: 9600,
    data_bits: DataBits::Eight,
    parity: Parity::None,
    stop_bits: StopBits::One,
    xonxoff: false,
    rtscts: false,
};

/// The longest command frame of an exchange.
pub const MAX_FRAME: usize = 8;

/// A byte the host writes before a command and the device echoes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Handshake {
    /// The byte.
    pub byte: u8,
    /// How long the echo may take, in milliseconds.
    pub wait_ms: u64,
    /// Tries before giving up: a device holding a partial frame swallows the first byte.
    pub tries: usize,
}

/// One device command over a tty: stale input cleared, the handshake, the frame, then
/// `reply_len` bytes read within `reply_wait_ms`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SerialExchange {
    /// The device's name in error texts.
    pub device: &'static str,
    /// The handshake before the frame, if the device has one.
    pub handshake: Option<Handshake>,
    frame: [u8; MAX_FRAME],
    frame_len: usize,
    /// Bytes the reply has.
    pub reply_len: usize,
    /// How long the reply may take, in milliseconds.
    pub reply_wait_ms: u64,
}

impl SerialExchange {
    /// An exchange sending `frame` (at most [`MAX_FRAME`] bytes; more are dropped).
    pub fn new(
        device: &'static str,
        handshake: Option<Handshake>,
        frame: &[u8],
        reply_len: usize,
        reply_wait_ms: u64,
    ) -> SerialExchange {
        let mut bytes = [0u8; MAX_FRAME];
        for (slot, &b) in bytes.iter_mut().zip(frame) {
            *slot = b;
        }
        SerialExchange {
            device,
            handshake,
            frame: bytes,
            frame_len: frame.len().min(MAX_FRAME),
            reply_len,
            reply_wait_ms,
        }
    }

    /// The command frame.
    pub fn frame(&self) -> &[u8] {
        self.frame.get(..self.frame_len).unwrap_or_default()
    }
}

/// A device command that runs as one exchange over the handle's tty (host side).
pub trait OnSerial {
    /// What a pass carries.
    type Reply;
    /// The exchange that carries the command.
    fn exchange(&self) -> SerialExchange;
    /// Parses a whole reply.
    fn parse(&self, reply: &[u8]) -> Result<Self::Reply, FirmwareError>;
    /// What a reply that stopped short means, if more than silence (a lone NACK, say).
    fn refusal(&self, partial: &[u8]) -> Option<FirmwareError>;
}
