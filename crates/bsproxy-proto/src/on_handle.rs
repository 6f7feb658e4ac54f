//! The requests of an open handle, by the handle's class: on an I2C handle with the address
//! resolved (the one a generic handle's request names, a BrainPack handle's own), on a serial
//! handle with its line's requests. The server decodes what it acts on through these, so a
//! request is typed by the handle it names; [`Request::decode`](crate::Request::decode) reads
//! the same fields through the same code. Each says what it would change, for the roles.

use crate::cursor::Cursor;
use crate::device::i2c::I2cAt;
use crate::device::{
    DevKind, DeviceCommand, Effect, I2cCommand, I2cType, SerialCommand, SerialType,
};
use crate::error::DecodeError;
use crate::frame::RequestFrame;
use crate::ids::MsgId;
use crate::line::LineSettings;
use crate::values::{Handle, I2cAddr, ReadLen};

/// A request on an I2C handle; `A` is its address (resolved for the server).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum I2cRequest<A = I2cAddr> {
    /// Raw read.
    Read {
        /// The device.
        addr: A,
        /// How many bytes.
        rlen: ReadLen,
    },
    /// Raw write.
    Write {
        /// The device.
        addr: A,
        /// The bytes.
        data: Vec<u8>,
    },
    /// Raw write-then-read, one transaction with a repeated start.
    Trans {
        /// The device.
        addr: A,
        /// How many bytes to read.
        rlen: ReadLen,
        /// The bytes to write.
        data: Vec<u8>,
    },
    /// Scan the bus.
    Scan,
    /// A device command.
    Command {
        /// The device: the handle's own (only the BrainPack types have commands).
        addr: A,
        /// The command.
        command: I2cCommand,
    },
}

/// A request on a serial handle.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum SerialRequest {
    /// Raw read.
    Read {
        /// How many bytes at most.
        rlen: ReadLen,
    },
    /// Raw write.
    Write {
        /// The bytes.
        data: Vec<u8>,
    },
    /// Raw write-then-read, with no other client's I/O between.
    Trans {
        /// How many bytes at most to read.
        rlen: ReadLen,
        /// The bytes to write.
        data: Vec<u8>,
    },
    /// Set the line.
    Ioctl(LineSettings),
    /// A device command over the line.
    Command(SerialCommand),
}

/// An `rlen` byte; over 252 is refused with the text the spec gives as its example.
pub(crate) fn read_len(cur: &mut Cursor<'_>) -> Result<ReadLen, DecodeError> {
    let byte = cur.u8("rlen")?;
    ReadLen::new(byte).map_err(|_| DecodeError::TooLong {
        field: "read length",
        len: usize::from(byte),
        max: usize::from(ReadLen::MAX),
    })
}

/// The fields after the handle of `msg` on an I2C handle of type `t`, the address taken by
/// `addr` (from the wire, or the handle's own).
pub(crate) fn decode_i2c<A>(
    msg: MsgId,
    cur: &mut Cursor<'_>,
    t: I2cType,
    addr: impl Fn(&mut Cursor<'_>) -> Result<A, DecodeError>,
) -> Result<I2cRequest<A>, DecodeError> {
    Ok(match msg {
        MsgId::DevRead => I2cRequest::Read {
            addr: addr(cur)?,
            rlen: read_len(cur)?,
        },
        MsgId::DevWrite => I2cRequest::Write {
            addr: addr(cur)?,
            data: cur.rest().to_vec(),
        },
        MsgId::DevTrans => I2cRequest::Trans {
            addr: addr(cur)?,
            rlen: read_len(cur)?,
            data: cur.rest().to_vec(),
        },
        MsgId::DevScan => I2cRequest::Scan,
        MsgId::DevCmd => {
            // The command first: only the types at their own address have commands, so no
            // address is read off the wire for one.
            let command = I2cCommand::decode(cur, t)?;
            I2cRequest::Command {
                addr: addr(cur)?,
                command,
            }
        }
        MsgId::DevIoctl => {
            return Err(DecodeError::NotSupported {
                msg,
                dev: t.dev_type().name(),
            })
        }
        MsgId::Log
        | MsgId::Version
        | MsgId::Error
        | MsgId::Loopback
        | MsgId::ProxyInfo
        | MsgId::DevOpen
        | MsgId::DevClose => return Err(DecodeError::NotARequest { msg }),
    })
}

/// The fields after the handle of `msg` on a serial handle of type `t`; `body_len` decides
/// the ioctl's layout.
pub(crate) fn decode_serial(
    msg: MsgId,
    cur: &mut Cursor<'_>,
    t: SerialType,
    body_len: usize,
) -> Result<SerialRequest, DecodeError> {
    Ok(match msg {
        MsgId::DevRead => SerialRequest::Read {
            rlen: read_len(cur)?,
        },
        MsgId::DevWrite => SerialRequest::Write {
            data: cur.rest().to_vec(),
        },
        MsgId::DevTrans => SerialRequest::Trans {
            rlen: read_len(cur)?,
            data: cur.rest().to_vec(),
        },
        MsgId::DevIoctl => SerialRequest::Ioctl(LineSettings::decode(cur, body_len)?),
        MsgId::DevCmd => SerialRequest::Command(SerialCommand::decode(cur, t)?),
        MsgId::DevScan => {
            return Err(DecodeError::NotSupported {
                msg,
                dev: t.dev_type().name(),
            })
        }
        MsgId::Log
        | MsgId::Version
        | MsgId::Error
        | MsgId::Loopback
        | MsgId::ProxyInfo
        | MsgId::DevOpen
        | MsgId::DevClose => return Err(DecodeError::NotARequest { msg }),
    })
}

/// A frame's handle byte, and a cursor at what follows it.
fn after_handle<'a>(frame: &RequestFrame<'a>) -> Result<(Handle, Cursor<'a>), DecodeError> {
    let mut cur = Cursor::new(frame.body);
    let handle = Handle(cur.u8("handle")?);
    Ok((handle, cur))
}

impl I2cRequest {
    /// Decodes a frame naming an open I2C handle of type `t`: `own` is the handle's address
    /// for a BrainPack type (its requests carry none), `None` for a generic bus (each carries
    /// its own).
    pub fn decode(
        frame: &RequestFrame<'_>,
        t: I2cType,
        own: Option<I2cAddr>,
    ) -> Result<I2cRequest, DecodeError> {
        let (_, mut cur) = after_handle(frame)?;
        let request = decode_i2c(frame.msg, &mut cur, t, |cur| match own {
            Some(addr) => Ok(addr),
            None => Ok(I2cAddr::new(cur.u8("i2c address")?)?),
        })?;
        cur.finish()?;
        Ok(request)
    }

    /// What the request would change on the bus, if anything, in words. Every write-then-read
    /// counts as a write: on a BrainPack device the byte written is a command (`c`
    /// calibrates), so a "register pointer" cannot be told from a command.
    pub fn changes(&self) -> Option<String> {
        match self {
            I2cRequest::Write { .. } => Some("write to a device".into()),
            I2cRequest::Trans { data, .. } if !data.is_empty() => {
                Some("run a transaction that writes".into())
            }
            I2cRequest::Command { command, .. } => command_changes(DeviceCommand::from(*command)),
            I2cRequest::Read { .. } | I2cRequest::Trans { .. } | I2cRequest::Scan => None,
        }
    }
}

impl SerialRequest {
    /// Decodes a frame naming an open serial handle of type `t`.
    pub fn decode(frame: &RequestFrame<'_>, t: SerialType) -> Result<SerialRequest, DecodeError> {
        let (_, mut cur) = after_handle(frame)?;
        let request = decode_serial(frame.msg, &mut cur, t, frame.body.len())?;
        cur.finish()?;
        Ok(request)
    }

    /// What the request would change on the line, or take from other clients, if anything,
    /// in words. A read takes the bytes it returns, which another client may be waiting for.
    pub fn changes(&self) -> Option<String> {
        match self {
            SerialRequest::Write { .. } => Some("write to a device".into()),
            SerialRequest::Trans { data, .. } if !data.is_empty() => {
                Some("run a transaction that writes".into())
            }
            SerialRequest::Read { .. } | SerialRequest::Trans { .. } => {
                Some("read a serial line (a read takes the bytes it returns from the line)".into())
            }
            SerialRequest::Ioctl(_) => Some("change a line's settings".into()),
            SerialRequest::Command(cmd) => command_changes(DeviceCommand::from(*cmd)),
        }
    }
}

/// What a device command changes, if anything.
pub(crate) fn command_changes(cmd: DeviceCommand) -> Option<String> {
    match cmd.effect() {
        Effect::Changes => Some(format!("send '{}'", cmd.name())),
        Effect::Reads => None,
    }
}

/// Whether a device type is a raw serial port: a tty whose bytes are the client's to send.
pub fn is_raw_port(dev: crate::device::DevType) -> bool {
    matches!(dev.kind(), DevKind::Serial(t) if t.line().frames.is_none())
}

/// Whether a generic I2C type names its address in each request.
pub(crate) fn names_address(t: I2cType) -> bool {
    t.at() == I2cAt::Bus
}
