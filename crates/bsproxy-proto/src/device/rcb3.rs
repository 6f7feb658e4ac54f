//! The RCB-3 servo controller (protocol.md §7.5): its commands and replies, their DevCmd codec, and the
//! serial protocol for both ends of the line: the host builds command frames and checks
//! replies; the device side (the simulator's firmware) takes frames off the line,
//! resynchronising after garbage, and builds replies.
//!
//! A frame is `cmd, option, params…, sum` with `sum` the byte sum mod 256 of all before it; the
//! version and positions queries carry no option byte. Before every command the host writes
//! [`HANDSHAKE`] and the board echoes it.

use bytes::BufMut;

use crate::cursor::{u16_array, Cursor};
use crate::device::serial::{Frames, FramesError, Handshake, LineRule, OnSerial, SerialExchange};
use crate::device::{Commands, DevType, DeviceCommand, Effect, FirmwareError};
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
            dev,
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

/// Device side: the version reply for a text, padded with spaces to 64 bytes.
pub fn encode_version_reply(text: &str) -> [u8; VERSION_REPLY_LEN] {
    let mut out = [b' '; VERSION_REPLY_LEN];
    for (slot, b) in out.iter_mut().zip(text.bytes().take(VERSION_TEXT_LEN)) {
        *slot = if b.is_ascii() { b } else { b'?' };
    }
    let sum = checksum(out.get(..VERSION_TEXT_LEN).unwrap_or_default());
    if let Some(slot) = out.get_mut(VERSION_TEXT_LEN) {
        *slot = sum;
    }
    out
}

/// Device side: the positions reply.
pub fn encode_positions_reply(positions: &[u16; SERVOS]) -> [u8; POSITIONS_REPLY_LEN] {
    let mut out = [0u8; POSITIONS_REPLY_LEN];
    for (pair, pos) in out.chunks_exact_mut(2).zip(positions) {
        pair.copy_from_slice(&pos.to_be_bytes());
    }
    let sum = checksum(out.get(..SERVOS * 2).unwrap_or_default());
    if let Some(slot) = out.last_mut() {
        *slot = sum;
    }
    out
}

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
