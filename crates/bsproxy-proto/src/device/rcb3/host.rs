//! The host's side of the RCB-3's line (what the server does): a command as its frame, the
//! handshake's echo checked, a reply checked (its length, its checksum, an ACK or a NACK).

use crate::device::serial::{Handshake, OnSerial, SerialExchange};
use crate::device::FirmwareError;
use crate::text::AsciiZ;

use super::{
    Rcb3Cmd, Rcb3Reply, ACK, ACK_TIMEOUT_MS, DEVICE, HANDSHAKE, HANDSHAKE_TRIES,
    LONG_REPLY_TIMEOUT_MS, MAX_FRAME_LEN, NACK, OPT_ACK, POSITIONS_REPLY_LEN, SERVOS,
    VERSION_REPLY_LEN, VERSION_TEXT_LEN,
};

impl OnSerial for Rcb3Cmd {
    type Reply = Rcb3Reply;

    fn exchange(&self) -> SerialExchange {
        let handshake = Handshake {
            byte: HANDSHAKE,
            wait_ms: ACK_TIMEOUT_MS,
            tries: HANDSHAKE_TRIES,
        };
        let frame = command_frame(*self);
        SerialExchange::new(
            DEVICE,
            // Nothing to send, nothing to announce.
            (!frame.as_bytes().is_empty()).then_some(handshake),
            frame.as_bytes(),
            reply_len(*self),
            reply_timeout_ms(*self),
        )
    }

    fn parse(&self, reply: &[u8]) -> Result<Rcb3Reply, FirmwareError> {
        Ok(parse_reply(*self, reply)?)
    }

    fn refusal(&self, partial: &[u8]) -> Option<FirmwareError> {
        // A lone NACK answers a query whose frame the board rejected.
        (partial == [NACK]).then_some(FirmwareError::Rcb3(Rcb3Error::Nack))
    }
}

/// The sum of `bytes` mod 256.
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0u8, |sum, &b| sum.wrapping_add(b))
}

/// Why an RCB-3 exchange failed: each is a distinct fail text (protocol.md §7.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Rcb3Error {
    /// The reply's checksum does not match its bytes.
    #[error("RCB-3 reply checksum mismatch: computed 0x{computed:02x}, received 0x{received:02x}")]
    Checksum {
        /// Sum of the received bytes.
        computed: u8,
        /// Checksum byte received.
        received: u8,
    },
    /// The board answered NACK.
    #[error("RCB-3 answered NACK (it rejected the frame)")]
    Nack,
    /// The board answered something other than ACK/NACK, or a bad handshake echo.
    #[error("RCB-3 answered 0x{got:02x} where 0x{expected:02x} was expected")]
    Unexpected {
        /// What was expected.
        expected: u8,
        /// What arrived.
        got: u8,
    },
    /// The reply was too short.
    #[error("RCB-3 reply is {got} bytes, expected {expected}")]
    Short {
        /// Bytes expected.
        expected: usize,
        /// Bytes received.
        got: usize,
    },
    /// The version text has a byte that is not ASCII.
    #[error("RCB-3 version text has non-ASCII byte 0x{0:02x}")]
    VersionText(u8),
}

/// A command frame ready to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandFrame {
    bytes: [u8; MAX_FRAME_LEN],
    len: usize,
}

impl CommandFrame {
    fn empty() -> CommandFrame {
        CommandFrame {
            bytes: [0; MAX_FRAME_LEN],
            len: 0,
        }
    }

    fn new(body: &[u8]) -> CommandFrame {
        let mut bytes = [0u8; MAX_FRAME_LEN];
        let len = body.len() + 1;
        for (slot, &b) in bytes.iter_mut().zip(body) {
            *slot = b;
        }
        if let Some(slot) = bytes.get_mut(body.len()) {
            *slot = checksum(body);
        }
        CommandFrame { bytes, len }
    }

    /// The bytes on the line.
    pub fn as_bytes(&self) -> &[u8] {
        self.bytes.get(..self.len).unwrap_or_default()
    }
}

/// The frame for a command; commands without a data reply ask for an ACK.
pub fn command_frame(cmd: Rcb3Cmd) -> CommandFrame {
    let id = cmd.id().byte();
    match cmd {
        Rcb3Cmd::Version | Rcb3Cmd::Positions => CommandFrame::new(&[id]),
        Rcb3Cmd::MoveServo { servo, pos, speed } => {
            let [hi, lo] = pos.get().to_be_bytes();
            // The line order is speed before position, unlike the TCP order.
            CommandFrame::new(&[id, OPT_ACK, servo.get(), speed.get(), hi, lo])
        }
        Rcb3Cmd::Play(index) => CommandFrame::new(&[id, OPT_ACK, index.get()]),
        Rcb3Cmd::Stop => CommandFrame::new(&[id, OPT_ACK]),
        // The daemon's own: nothing goes on the line.
        Rcb3Cmd::KeepAlive => CommandFrame::empty(),
    }
}

/// How many bytes the board sends back for a command.
pub fn reply_len(cmd: Rcb3Cmd) -> usize {
    match cmd {
        Rcb3Cmd::Version => VERSION_REPLY_LEN,
        Rcb3Cmd::Positions => POSITIONS_REPLY_LEN,
        Rcb3Cmd::MoveServo { .. } | Rcb3Cmd::Play(_) | Rcb3Cmd::Stop => 1,
        Rcb3Cmd::KeepAlive => 0,
    }
}

/// How long a host allows for the reply to a command, in milliseconds.
pub fn reply_timeout_ms(cmd: Rcb3Cmd) -> u64 {
    match reply_len(cmd) {
        0 => 0,
        1 => ACK_TIMEOUT_MS,
        _ => LONG_REPLY_TIMEOUT_MS,
    }
}

/// Checks the echo of the handshake byte.
pub fn check_handshake(echo: u8) -> Result<(), Rcb3Error> {
    if echo == HANDSHAKE {
        Ok(())
    } else {
        Err(Rcb3Error::Unexpected {
            expected: HANDSHAKE,
            got: echo,
        })
    }
}

/// Parses the board's reply to `cmd`.
pub fn parse_reply(cmd: Rcb3Cmd, bytes: &[u8]) -> Result<Rcb3Reply, Rcb3Error> {
    let expected = reply_len(cmd);
    if bytes.len() < expected {
        return Err(Rcb3Error::Short {
            expected,
            got: bytes.len(),
        });
    }
    match cmd {
        Rcb3Cmd::Version => {
            let (text, _) = checked(bytes, VERSION_TEXT_LEN)?;
            if let Some(&bad) = text.iter().find(|b| !b.is_ascii()) {
                return Err(Rcb3Error::VersionText(bad));
            }
            let trimmed: &[u8] = trim_padding(text);
            let version = AsciiZ::lossy(
                &trimmed.iter().map(|&b| char::from(b)).collect::<String>(),
                VERSION_TEXT_LEN,
            );
            Ok(Rcb3Reply::Version(version))
        }
        Rcb3Cmd::Positions => {
            let (data, _) = checked(bytes, SERVOS * 2)?;
            let mut positions = [0u16; SERVOS];
            for (pos, pair) in positions.iter_mut().zip(data.chunks_exact(2)) {
                if let [hi, lo] = *pair {
                    *pos = u16::from_be_bytes([hi, lo]);
                }
            }
            Ok(Rcb3Reply::Positions(positions))
        }
        // Nothing went to the board; the daemon answers it.
        Rcb3Cmd::KeepAlive => Ok(Rcb3Reply::Lease(false)),
        Rcb3Cmd::MoveServo { .. } | Rcb3Cmd::Play(_) | Rcb3Cmd::Stop => {
            match bytes.first().copied() {
                Some(ACK) => Ok(Rcb3Reply::Done),
                Some(NACK) => Err(Rcb3Error::Nack),
                Some(got) => Err(Rcb3Error::Unexpected { expected: ACK, got }),
                None => Err(Rcb3Error::Short { expected, got: 0 }),
            }
        }
    }
}

/// Splits `data_len` data bytes from their checksum byte and verifies it.
fn checked(bytes: &[u8], data_len: usize) -> Result<(&[u8], u8), Rcb3Error> {
    let short = Rcb3Error::Short {
        expected: data_len + 1,
        got: bytes.len(),
    };
    let data = bytes.get(..data_len).ok_or(short)?;
    let received = *bytes.get(data_len).ok_or(short)?;
    let computed = checksum(data);
    if computed == received {
        Ok((data, received))
    } else {
        Err(Rcb3Error::Checksum { computed, received })
    }
}

fn trim_padding(text: &[u8]) -> &[u8] {
    let end = text
        .iter()
        .rposition(|&b| b != 0 && b != b' ')
        .map_or(0, |i| i + 1);
    text.get(..end).unwrap_or_default()
}
