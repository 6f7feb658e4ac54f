//! The serial side every serial device type shares: the generic RS-232 type's default line,
//! and the shape of a device command carried over a tty (an optional handshake, a frame, a
//! reply of known length within a time).

use crate::device::FirmwareError;
use crate::line::{DataBits, LineSettings, Parity, StopBits};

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
