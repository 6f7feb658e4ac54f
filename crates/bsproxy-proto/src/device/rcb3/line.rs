//! Frames taken off an RCB-3's line: one item at a time (a handshake, a command, garbage), so
//! the board resynchronises after garbage and the server reads a client's raw bytes as the
//! commands they carry, each checked as its DevCmd would be.

use crate::device::serial::{Frames, FramesError};
use crate::device::DeviceCommand;
use crate::values::{PlayIndex, ServoId, ServoPos, ServoSpeed};

use super::host::{checksum, reply_len, reply_timeout_ms};
use super::{Rcb3Cmd, Rcb3CmdId, ACK_TIMEOUT_MS, DEVICE, HANDSHAKE, OPT_ACK};

/// Device side: what the board took off the line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineItem {
    /// The handshake byte, to be echoed.
    Handshake,
    /// A whole, valid command; `ack` says whether the host asked for an ACK.
    Command {
        /// The command.
        cmd: Rcb3Cmd,
        /// Whether to answer ACK.
        ack: bool,
    },
    /// A whole frame with a bad checksum or a value out of range.
    Rejected {
        /// Whether to answer NACK: the host waits for a reply (a query, or the option byte
        /// asked for an ACK), so a NACK tells it at once instead of letting it time out.
        nack: bool,
    },
    /// A byte that starts no frame: dropped.
    Garbage,
}

/// Device side: takes one item from the start of `buf`. `Some((item, used))` when an item is
/// whole; `None` when a frame has begun and more bytes are needed.
pub fn take_line_item(buf: &[u8]) -> Option<(LineItem, usize)> {
    let &first = buf.first()?;
    if first == HANDSHAKE {
        return Some((LineItem::Handshake, 1));
    }
    let Some(id) = Rcb3CmdId::from_byte(first) else {
        return Some((LineItem::Garbage, 1));
    };
    let len = match id {
        Rcb3CmdId::Version | Rcb3CmdId::Positions => 2,
        Rcb3CmdId::MoveServo => 7,
        Rcb3CmdId::Play => 4,
        Rcb3CmdId::Stop => 3,
        // The keep-alive is the daemon's, not the board's: on the line it is a stray byte.
        Rcb3CmdId::KeepAlive => return Some((LineItem::Garbage, 1)),
    };
    let frame = buf.get(..len)?;
    let (&sum, body) = frame.split_last()?;
    let ack = body.get(1).is_some_and(|opt| opt & OPT_ACK != 0)
        && !matches!(id, Rcb3CmdId::Version | Rcb3CmdId::Positions);
    let nack = ack || matches!(id, Rcb3CmdId::Version | Rcb3CmdId::Positions);
    if checksum(body) != sum {
        return Some((LineItem::Rejected { nack }, len));
    }
    let cmd = match (id, body) {
        (Rcb3CmdId::Version, _) => Some(Rcb3Cmd::Version),
        (Rcb3CmdId::Positions, _) => Some(Rcb3Cmd::Positions),
        (Rcb3CmdId::MoveServo, &[_, _, servo, speed, hi, lo]) => {
            match (
                ServoId::new(servo),
                ServoPos::new(u16::from_be_bytes([hi, lo])),
                ServoSpeed::new(speed),
            ) {
                (Ok(servo), Ok(pos), Ok(speed)) => Some(Rcb3Cmd::MoveServo { servo, pos, speed }),
                _ => None,
            }
        }
        (Rcb3CmdId::Play, &[_, _, index]) => PlayIndex::new(index).ok().map(Rcb3Cmd::Play),
        (Rcb3CmdId::Stop, _) => Some(Rcb3Cmd::Stop),
        _ => None,
    };
    Some(match cmd {
        Some(cmd) => (LineItem::Command { cmd, ack }, len),
        None => (LineItem::Rejected { nack }, len),
    })
}

/// Host side: raw bytes a client writes on an RCB-3's line, read as the commands they carry,
/// with the board's answer to them (a handshake's echo, a query's reply, an ACK where the frame
/// asks for one). Handshake bytes carry no command and are allowed; anything else must be a
/// whole, valid frame: garbage, a frame cut short, or one the board would refuse is an error
/// that says where.
pub fn commands_in(bytes: &[u8]) -> Result<Frames, FramesError> {
    let mut frames = Frames::default();
    let mut at = 0;
    while let Some(rest) = bytes.get(at..).filter(|rest| !rest.is_empty()) {
        let Some((item, used)) = take_line_item(rest) else {
            return Err(FramesError::Partial {
                device: DEVICE,
                at,
                got: rest.len(),
            });
        };
        match item {
            LineItem::Handshake => {
                frames.reply_len += 1;
                frames.reply_wait_ms = frames.reply_wait_ms.max(ACK_TIMEOUT_MS);
            }
            LineItem::Command { cmd, ack } => {
                if ack || reply_len(cmd) > 1 {
                    frames.reply_len += reply_len(cmd);
                    frames.reply_wait_ms = frames.reply_wait_ms.max(reply_timeout_ms(cmd));
                }
                frames.commands.push(DeviceCommand::Rcb3(cmd));
            }
            LineItem::Garbage => {
                return Err(FramesError::Garbage {
                    device: DEVICE,
                    at,
                    byte: rest.first().copied().unwrap_or_default(),
                })
            }
            LineItem::Rejected { .. } => return Err(FramesError::Rejected { device: DEVICE, at }),
        }
        at += used;
    }
    Ok(frames)
}
