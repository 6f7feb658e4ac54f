//! The RCB-3 servo controller (protocol.md §7.5): its commands and replies and their DevCmd
//! codec here; the serial protocol for both ends of the line, a file a side:
//! - `host.rs`: what the server does: command frames, the handshake, replies checked.
//! - `line.rs`: frames taken off the line, resynchronising after garbage (the board reads its
//!   commands this way, and the server reads a client's raw bytes as the frames they carry).
//! - `board.rs`: what the board answers (the simulator's firmware).
//!
//! A frame is `cmd, option, params…, sum` with `sum` the byte sum mod 256 of all before it; the
//! version and positions queries carry no option byte. Before every command the host writes
//! [`HANDSHAKE`] and the board echoes it.

mod board;
mod host;
mod line;

pub use board::{encode_positions_reply, encode_version_reply};
pub use host::{
    check_handshake, checksum, command_frame, parse_reply, reply_len, reply_timeout_ms,
    CommandFrame, Rcb3Error,
};
pub use line::{commands_in, take_line_item, LineItem};

use bytes::BufMut;

use crate::cursor::{u16_array, Cursor};
use crate::device::sample::{Read, Samples};
use crate::device::serial::LineRule;
use crate::device::{Commands, DevType, Effect};
use crate::error::DecodeError;
use crate::line::LineSettings;
use crate::text::AsciiZ;
use crate::values::{PlayIndex, ServoId, ServoPos, ServoSpeed};
use crate::wire::wire_enum;

/// Number of servos an RCB-3 drives.
pub const SERVOS: usize = 24;
/// The byte the host sends before every command; the board echoes it.
pub const HANDSHAKE: u8 = 0x0D;
/// Acknowledge.
pub const ACK: u8 = 0x06;
/// Negative acknowledge: the board refused the frame (bad checksum or value).
pub const NACK: u8 = 0x15;
/// Option bit asking for an ACK byte.
pub const OPT_ACK: u8 = 0x01;
/// ASCII bytes of the version text.
pub const VERSION_TEXT_LEN: usize = 64;
/// Bytes of a version reply: text then checksum.
pub const VERSION_REPLY_LEN: usize = VERSION_TEXT_LEN + 1;
/// Bytes of a positions reply: 24 × (high, low) then checksum.
pub const POSITIONS_REPLY_LEN: usize = SERVOS * 2 + 1;
/// The longest command frame (move servo).
pub const MAX_FRAME_LEN: usize = 7;
/// How long the board waits on a partial frame before dropping it \[decided\], in milliseconds.
pub const INTERFRAME_TIMEOUT_MS: u64 = 50;
/// How long a host allows for an ACK, in milliseconds.
pub const ACK_TIMEOUT_MS: u64 = 100;
/// How long a host allows for the 49- and 65-byte replies, in milliseconds.
pub const LONG_REPLY_TIMEOUT_MS: u64 = 400;
/// Tries of the handshake: a board holding a partial frame (garbage a client wrote) swallows
/// the first handshake byte into it; by the time the echo has not come it has dropped that
/// frame after 50 ms of silence, so a second try gets through.
pub const HANDSHAKE_TRIES: usize = 2;
/// The device's name in error texts.
const DEVICE: &str = "RCB-3";

/// The board's line: 115200 8N1 and nothing else, and raw bytes only as whole frames, each
/// read as the command it carries, so that a raw write is checked as its DevCmd would be.
pub const LINE: LineRule = LineRule {
    opens_at: LineSettings::RCB3,
    settable: false,
    frames: Some(commands_in),
};

/// All 24 raw positions.
pub type Positions = [u16; SERVOS];

wire_enum! {
    /// The RCB-3's command ids, in spec order; the same bytes start the serial frames.
    pub enum Rcb3CmdId {
        /// 0xFF: get version.
        Version = 0xFF => "get version",
        /// 0xF0: get servo positions.
        Positions = 0xF0 => "get servo positions",
        /// 0xFE: move one servo.
        MoveServo = 0xFE => "move servo",
        /// 0xF4: play a motion or scenario from EEPROM.
        Play = 0xF4 => "play",
        /// 0xF3: stop all servos.
        Stop = 0xF3 => "stop",
        /// `'k'` 0x6B: keep the failsafe lease (the daemon answers it; the board never sees
        /// it) \[decided\].
        KeepAlive = b'k' => "keep alive",
    }
}

/// An RCB-3 command with its typed arguments (TCP order: servo, position, speed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rcb3Cmd {
    /// The firmware version text.
    Version,
    /// All 24 servo positions.
    Positions,
    /// Move one servo.
    MoveServo {
        /// The servo port.
        servo: ServoId,
        /// The target position.
        pos: ServoPos,
        /// The speed.
        speed: ServoSpeed,
    },
    /// Play a motion or scenario.
    Play(PlayIndex),
    /// Stop all servos.
    Stop,
    /// Renew the failsafe lease this connection holds, without commanding the board: what a
    /// controller that holds a pose sends to say it is alive.
    KeepAlive,
}

/// What a pass response to an RCB-3 command carries.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Rcb3Reply {
    /// The version text.
    Version(AsciiZ),
    /// The 24 raw positions.
    Positions(Positions),
    /// Carried out: nothing to return.
    Done,
    /// A keep-alive's answer: whether this connection holds the failsafe lease (and renewed
    /// it); false where the tty has no failsafe or another client holds it.
    Lease(bool),
}

impl Rcb3Cmd {
    /// The command id byte.
    pub fn id(self) -> Rcb3CmdId {
        match self {
            Rcb3Cmd::Version => Rcb3CmdId::Version,
            Rcb3Cmd::Positions => Rcb3CmdId::Positions,
            Rcb3Cmd::MoveServo { .. } => Rcb3CmdId::MoveServo,
            Rcb3Cmd::Play(_) => Rcb3CmdId::Play,
            Rcb3Cmd::Stop => Rcb3CmdId::Stop,
            Rcb3Cmd::KeepAlive => Rcb3CmdId::KeepAlive,
        }
    }

    /// Whether the command makes the board move (or stop moving): what takes and renews a
    /// failsafe lease, and what the servo limits and the allowed motions govern.
    pub fn moves_the_board(self) -> bool {
        match self {
            Rcb3Cmd::MoveServo { .. } | Rcb3Cmd::Play(_) | Rcb3Cmd::Stop => true,
            Rcb3Cmd::Version | Rcb3Cmd::Positions | Rcb3Cmd::KeepAlive => false,
        }
    }
}

impl std::fmt::Display for Rcb3Cmd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Rcb3Cmd::MoveServo { servo, pos, speed } => write!(
                f,
                "move servo {servo} to {:+.1} deg ({pos}) at speed {speed}",
                crate::values::raw_to_degrees(pos.get())
            ),
            Rcb3Cmd::Play(index) => write!(f, "play {index}"),
            other => f.write_str(other.id().name()),
        }
    }
}

/// Decodes a version reply body.
pub fn version_from_body(body: &[u8]) -> Result<AsciiZ, DecodeError> {
    let mut cur = Cursor::new(body);
    let text = AsciiZ::from_bytes("version", cur.zstr("version")?)?;
    cur.finish()?;
    Ok(text)
}

/// Decodes a keep-alive's reply body: whether the client holds the lease.
pub fn lease_from_body(body: &[u8]) -> Result<bool, DecodeError> {
    let mut cur = Cursor::new(body);
    let held = cur.u8("lease")? != 0;
    cur.finish()?;
    Ok(held)
}

/// Decodes a positions reply body.
pub fn positions_from_body(body: &[u8]) -> Result<Positions, DecodeError> {
    let mut cur = Cursor::new(body);
    let positions = u16_array(&mut cur, "servo position")?;
    cur.finish()?;
    Ok(positions)
}

impl Samples for Rcb3Cmd {
    type Reading = Positions;
    type Reply = Rcb3Reply;
    const READS: &'static [Read] = &[Read::Positions];

    fn command(read: Read) -> Option<Self> {
        match read {
            Read::Positions => Some(Rcb3Cmd::Positions),
            Read::Raw | Read::Calibrated => None,
        }
    }

    fn reading(reply: Rcb3Reply) -> Option<Positions> {
        match reply {
            Rcb3Reply::Positions(p) => Some(p),
            Rcb3Reply::Version(_) | Rcb3Reply::Done | Rcb3Reply::Lease(_) => None,
        }
    }
}

impl Commands for Rcb3Cmd {
    type Reply = Rcb3Reply;

    fn name(&self) -> &'static str {
        self.id().name()
    }

    fn effect(&self) -> Effect {
        match self {
            Rcb3Cmd::MoveServo { .. } | Rcb3Cmd::Play(_) | Rcb3Cmd::Stop => Effect::Changes,
            // A keep-alive renews a lease only its holder has; it changes nothing else.
            Rcb3Cmd::Version | Rcb3Cmd::Positions | Rcb3Cmd::KeepAlive => Effect::Reads,
        }
    }

    fn decode(byte: u8, cur: &mut Cursor<'_>, dev: DevType) -> Result<Self, DecodeError> {
        let id = Rcb3CmdId::from_byte(byte).ok_or(DecodeError::UnknownCommand {
            dev: dev.name(),
            cmd: byte,
            allowed: Rcb3CmdId::BYTES,
        })?;
        Ok(match id {
            Rcb3CmdId::Version => Rcb3Cmd::Version,
            Rcb3CmdId::Positions => Rcb3Cmd::Positions,
            Rcb3CmdId::MoveServo => Rcb3Cmd::MoveServo {
                servo: ServoId::new(cur.u8("servo")?)?,
                pos: ServoPos::new(cur.u16("servo position")?)?,
                speed: ServoSpeed::new(cur.u8("speed")?)?,
            },
            Rcb3CmdId::Play => Rcb3Cmd::Play(PlayIndex::new(cur.u8("play index")?)?),
            Rcb3CmdId::Stop => Rcb3Cmd::Stop,
            Rcb3CmdId::KeepAlive => Rcb3Cmd::KeepAlive,
        })
    }

    fn put(&self, out: &mut impl BufMut) {
        out.put_u8(self.id().byte());
        match *self {
            Rcb3Cmd::MoveServo { servo, pos, speed } => {
                out.put_u8(servo.get());
                out.put_u16(pos.get());
                out.put_u8(speed.get());
            }
            Rcb3Cmd::Play(index) => out.put_u8(index.get()),
            Rcb3Cmd::Version | Rcb3Cmd::Positions | Rcb3Cmd::Stop | Rcb3Cmd::KeepAlive => {}
        }
    }

    fn decode_reply(&self, cur: &mut Cursor<'_>) -> Result<Rcb3Reply, DecodeError> {
        Ok(match self {
            Rcb3Cmd::Version => {
                Rcb3Reply::Version(AsciiZ::from_bytes("version", cur.zstr("version")?)?)
            }
            Rcb3Cmd::Positions => Rcb3Reply::Positions(u16_array(cur, "servo position")?),
            Rcb3Cmd::MoveServo { .. } | Rcb3Cmd::Play(_) | Rcb3Cmd::Stop => Rcb3Reply::Done,
            Rcb3Cmd::KeepAlive => Rcb3Reply::Lease(cur.u8("lease")? != 0),
        })
    }

    fn put_reply(reply: &Rcb3Reply, out: &mut impl BufMut) {
        match reply {
            Rcb3Reply::Version(text) => text.put(out),
            Rcb3Reply::Positions(values) => values.iter().for_each(|&v| out.put_u16(v)),
            Rcb3Reply::Done => {}
            Rcb3Reply::Lease(held) => out.put_u8(u8::from(*held)),
        }
    }
}
