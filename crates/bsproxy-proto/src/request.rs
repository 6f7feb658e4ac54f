//! Typed requests (protocol.md §4, §6, §7): decoding from a frame, encoding to the wire, and the shape
//! of the reply each one expects.

use bytes::BufMut;

use crate::buf::{put_frame, FrameBuf};
use crate::cursor::Cursor;
use crate::device::i2c::I2cAt;
use crate::device::DeviceCommand;
use crate::device::{DevKind, DevType};
use crate::error::{DecodeError, EncodeError};
use crate::frame::RequestFrame;
use crate::ids::MsgId;
use crate::limits::{MAX_REQUEST_BODY, MAX_RESPONSE_BODY, REQUEST_HEADER};
use crate::line::LineSettings;
use crate::on_handle::{
    command_changes, decode_i2c, decode_serial, is_raw_port, names_address, I2cRequest,
    SerialRequest,
};
use crate::response::ReplyKind;
use crate::text::AsciiZ;
use crate::values::{Handle, I2cAddr, LogLevel, ReadLen, Tid};

/// The device-name field's name in error texts.
const DEV_NAME: &str = "device name";

/// A request, as the server acts on it.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Request {
    /// Set the diagnostics level (values above 6 arrive clamped).
    Log {
        /// The level asked for.
        level: LogLevel,
    },
    /// The server's version string.
    Version,
    /// Echo these bytes; at most a response body's worth.
    Loopback {
        /// The bytes to echo.
        data: Vec<u8>,
    },
    /// The supported device types.
    ProxyInfo,
    /// Open a device.
    DevOpen {
        /// The type to open.
        dev_type: DevType,
        /// The address: always present for BrainPack types, absent for all others (a generic
        /// I2C open's optional address byte is ignored, protocol.md §6).
        addr: Option<I2cAddr>,
        /// The bus or tty.
        name: AsciiZ,
    },
    /// Close a handle.
    DevClose {
        /// The handle.
        handle: Handle,
    },
    /// Raw read.
    DevRead {
        /// The handle.
        handle: Handle,
        /// The address, for generic I2C handles only.
        addr: Option<I2cAddr>,
        /// How many bytes.
        rlen: ReadLen,
    },
    /// Raw write.
    DevWrite {
        /// The handle.
        handle: Handle,
        /// The address, for generic I2C handles only.
        addr: Option<I2cAddr>,
        /// The bytes.
        data: Vec<u8>,
    },
    /// Raw write-then-read.
    DevTrans {
        /// The handle.
        handle: Handle,
        /// The address, for generic I2C handles only.
        addr: Option<I2cAddr>,
        /// How many bytes to read.
        rlen: ReadLen,
        /// The bytes to write.
        data: Vec<u8>,
    },
    /// Set the line of a serial handle.
    DevIoctl {
        /// The handle.
        handle: Handle,
        /// The settings.
        settings: LineSettings,
    },
    /// Scan an I2C bus.
    DevScan {
        /// The handle.
        handle: Handle,
    },
    /// A device-specific command.
    DevCmd {
        /// The handle.
        handle: Handle,
        /// The command.
        command: DeviceCommand,
    },
}

impl Request {
    /// Decodes a frame's body. `handle_type` says what device type a handle of this connection
    /// has, or `None` if it is not open: the body layout of raw I/O depends on it (protocol.md §6).
    pub fn decode(
        frame: &RequestFrame<'_>,
        handle_type: impl FnOnce(Handle) -> Option<DevType>,
    ) -> Result<Request, DecodeError> {
        let body = frame.body;
        let mut cur = Cursor::new(body);
        let request = match frame.msg {
            MsgId::Log => Request::Log {
                level: LogLevel::clamped(cur.u8("log level")?),
            },
            MsgId::Version => Request::Version,
            MsgId::ProxyInfo => Request::ProxyInfo,
            MsgId::Loopback => {
                let data = cur.rest();
                if data.len() > MAX_RESPONSE_BODY {
                    return Err(DecodeError::TooLong {
                        field: "loopback body",
                        len: data.len(),
                        max: MAX_RESPONSE_BODY,
                    });
                }
                Request::Loopback {
                    data: data.to_vec(),
                }
            }
            MsgId::Error => return Err(DecodeError::NotARequest { msg: frame.msg }),
            MsgId::DevOpen => decode_open(&mut cur)?,
            MsgId::DevClose => Request::DevClose {
                handle: Handle(cur.u8("handle")?),
            },
            MsgId::DevRead
            | MsgId::DevWrite
            | MsgId::DevTrans
            | MsgId::DevIoctl
            | MsgId::DevScan
            | MsgId::DevCmd => {
                let handle = Handle(cur.u8("handle")?);
                let dev = handle_type(handle).ok_or(DecodeError::HandleNotOpen(handle))?;
                decode_device_core(frame.msg, &mut cur, handle, dev, body.len())?
            }
        };
        cur.finish()?;
        Ok(request)
    }

    /// What the request would change (the server, a device, a line) or take from other
    /// clients, if anything, in words; `None` for what only reads. A raw RS-232 port claims its
    /// tty for a protocol, so opening one changes who may use it. What a request on a handle
    /// changes depends on the handle's class: [`I2cRequest::changes`],
    /// [`SerialRequest::changes`] say it for the server, which decodes through them.
    pub fn changes(&self) -> Option<String> {
        match self {
            Request::Log { .. } => Some("set the server's log level".into()),
            Request::DevOpen { dev_type, .. } if is_raw_port(*dev_type) => {
                Some(format!("open a {dev_type} port (it claims its tty)"))
            }
            Request::DevWrite { .. } => Some("write to a device".into()),
            Request::DevTrans { data, .. } if !data.is_empty() => {
                Some("run a transaction that writes".into())
            }
            Request::DevIoctl { .. } => Some("change a line's settings".into()),
            Request::DevCmd { command, .. } => command_changes(*command),
            Request::Version
            | Request::Loopback { .. }
            | Request::ProxyInfo
            | Request::DevOpen { .. }
            | Request::DevClose { .. }
            | Request::DevRead { .. }
            | Request::DevTrans { .. }
            | Request::DevScan { .. } => None,
        }
    }

    /// The message id.
    pub fn msg_id(&self) -> MsgId {
        match self {
            Request::Log { .. } => MsgId::Log,
            Request::Version => MsgId::Version,
            Request::Loopback { .. } => MsgId::Loopback,
            Request::ProxyInfo => MsgId::ProxyInfo,
            Request::DevOpen { .. } => MsgId::DevOpen,
            Request::DevClose { .. } => MsgId::DevClose,
            Request::DevRead { .. } => MsgId::DevRead,
            Request::DevWrite { .. } => MsgId::DevWrite,
            Request::DevTrans { .. } => MsgId::DevTrans,
            Request::DevIoctl { .. } => MsgId::DevIoctl,
            Request::DevScan { .. } => MsgId::DevScan,
            Request::DevCmd { .. } => MsgId::DevCmd,
        }
    }

    /// The handle a device-core request is for.
    pub fn handle(&self) -> Option<Handle> {
        match *self {
            Request::DevClose { handle }
            | Request::DevRead { handle, .. }
            | Request::DevWrite { handle, .. }
            | Request::DevTrans { handle, .. }
            | Request::DevIoctl { handle, .. }
            | Request::DevScan { handle }
            | Request::DevCmd { handle, .. } => Some(handle),
            Request::Log { .. }
            | Request::Version
            | Request::Loopback { .. }
            | Request::ProxyInfo
            | Request::DevOpen { .. } => None,
        }
    }

    /// The same request for another handle (a client whose handle numbers changed when it
    /// reopened its devices); requests that name no handle are unchanged.
    pub fn with_handle(mut self, new: Handle) -> Request {
        match &mut self {
            Request::DevClose { handle }
            | Request::DevRead { handle, .. }
            | Request::DevWrite { handle, .. }
            | Request::DevTrans { handle, .. }
            | Request::DevIoctl { handle, .. }
            | Request::DevScan { handle }
            | Request::DevCmd { handle, .. } => *handle = new,
            Request::Log { .. }
            | Request::Version
            | Request::Loopback { .. }
            | Request::ProxyInfo
            | Request::DevOpen { .. } => {}
        }
        self
    }

    /// What a pass response to this request carries.
    pub fn reply_kind(&self) -> ReplyKind {
        match self {
            Request::Log { .. } => ReplyKind::Log,
            Request::Version => ReplyKind::Version,
            Request::Loopback { .. } => ReplyKind::Loopback,
            Request::ProxyInfo => ReplyKind::ProxyInfo,
            Request::DevOpen { .. } => ReplyKind::Opened,
            Request::DevClose { .. } => ReplyKind::Closed,
            Request::DevRead { .. } => ReplyKind::Read,
            Request::DevWrite { .. } => ReplyKind::Written,
            Request::DevTrans { .. } => ReplyKind::Trans,
            Request::DevIoctl { .. } => ReplyKind::Ioctl,
            Request::DevScan { .. } => ReplyKind::Scan,
            Request::DevCmd { command, .. } => ReplyKind::Command(*command),
        }
    }

    /// Appends the whole frame to `out`. Fails only when the body would not fit in a message
    /// (or, for a loopback, when its echo would not fit in a response, protocol.md §4).
    pub fn encode(&self, tid: Tid, out: &mut impl FrameBuf) -> Result<(), EncodeError> {
        let msg = self.msg_id();
        let max = match self {
            Request::Loopback { .. } => MAX_RESPONSE_BODY,
            _ => MAX_REQUEST_BODY,
        };
        let header: [u8; REQUEST_HEADER] = [msg.byte(), tid.0, 0];
        put_frame(out, msg, &header, max, |out| self.encode_body(out))
    }

    fn encode_body(&self, out: &mut impl BufMut) {
        match self {
            Request::Log { level } => out.put_u8(level.get()),
            Request::Version | Request::ProxyInfo => {}
            Request::Loopback { data } => out.put_slice(data),
            Request::DevOpen {
                dev_type,
                addr,
                name,
            } => {
                out.put_u8(dev_type.byte());
                if let (true, Some(addr)) = (dev_type.has_open_address(), addr) {
                    out.put_u8(addr.get());
                }
                name.put(out);
            }
            Request::DevClose { handle } | Request::DevScan { handle } => out.put_u8(handle.0),
            Request::DevRead { handle, addr, rlen } => {
                out.put_u8(handle.0);
                put_addr(out, *addr);
                out.put_u8(rlen.get());
            }
            Request::DevWrite { handle, addr, data } => {
                out.put_u8(handle.0);
                put_addr(out, *addr);
                out.put_slice(data);
            }
            Request::DevTrans {
                handle,
                addr,
                rlen,
                data,
            } => {
                out.put_u8(handle.0);
                put_addr(out, *addr);
                out.put_u8(rlen.get());
                out.put_slice(data);
            }
            Request::DevIoctl { handle, settings } => {
                out.put_u8(handle.0);
                settings.encode(out);
            }
            Request::DevCmd { handle, command } => {
                out.put_u8(handle.0);
                command.put(out);
            }
        }
    }
}

fn put_addr(out: &mut impl BufMut, addr: Option<I2cAddr>) {
    if let Some(addr) = addr {
        out.put_u8(addr.get());
    }
}

fn decode_open(cur: &mut Cursor<'_>) -> Result<Request, DecodeError> {
    let byte = cur.u8("device type")?;
    let dev_type = DevType::from_byte(byte).ok_or(DecodeError::UnknownDeviceType {
        byte,
        allowed: DevType::BYTES,
    })?;
    let addr = if dev_type.has_open_address() {
        Some(I2cAddr::new(cur.u8("i2c address")?)?)
    } else {
        // Two layouts exist for a generic I2C open [compat]: `type, name` and the older test
        // client's `type, addr, name`. A name starts with '/', so an address byte shows as a
        // non-'/' byte followed by '/'. The address is meaningless for a whole bus: ignored.
        if dev_type.i2c_at() == Some(I2cAt::Bus)
            && cur.peek(0) != Some(b'/')
            && cur.peek(1) == Some(b'/')
        {
            cur.u8("i2c address")?;
        }
        None
    };
    let bytes = cur.zstr(DEV_NAME)?;
    // A name goes into the audit trail: no tab or newline may start a line there.
    if let Some(&byte) = bytes.iter().find(|b| b.is_ascii_control()) {
        return Err(DecodeError::NotAscii {
            field: DEV_NAME,
            byte,
        });
    }
    let name = AsciiZ::from_bytes(DEV_NAME, bytes)?;
    if name.as_str().is_empty() {
        return Err(DecodeError::Empty { field: DEV_NAME });
    }
    Ok(Request::DevOpen {
        dev_type,
        addr,
        name,
    })
}

fn decode_device_core(
    msg: MsgId,
    cur: &mut Cursor<'_>,
    handle: Handle,
    dev: DevType,
    body_len: usize,
) -> Result<Request, DecodeError> {
    Ok(match dev.kind() {
        DevKind::I2c(t) => {
            // Only generic I2C handles name an address per request; BrainPack handles use
            // their own, which is not on the wire.
            let addr = |cur: &mut Cursor<'_>| -> Result<Option<I2cAddr>, DecodeError> {
                if names_address(t) {
                    Ok(Some(I2cAddr::new(cur.u8("i2c address")?)?))
                } else {
                    Ok(None)
                }
            };
            match decode_i2c(msg, cur, t, addr)? {
                I2cRequest::Read { addr, rlen } => Request::DevRead { handle, addr, rlen },
                I2cRequest::Write { addr, data } => Request::DevWrite { handle, addr, data },
                I2cRequest::Trans { addr, rlen, data } => Request::DevTrans {
                    handle,
                    addr,
                    rlen,
                    data,
                },
                I2cRequest::Scan => Request::DevScan { handle },
                I2cRequest::Command { command, .. } => Request::DevCmd {
                    handle,
                    command: command.into(),
                },
            }
        }
        DevKind::Serial(t) => match decode_serial(msg, cur, t, body_len)? {
            SerialRequest::Read { rlen } => Request::DevRead {
                handle,
                addr: None,
                rlen,
            },
            SerialRequest::Write { data } => Request::DevWrite {
                handle,
                addr: None,
                data,
            },
            SerialRequest::Trans { rlen, data } => Request::DevTrans {
                handle,
                addr: None,
                rlen,
                data,
            },
            SerialRequest::Ioctl(settings) => Request::DevIoctl { handle, settings },
            SerialRequest::Command(cmd) => Request::DevCmd {
                handle,
                command: cmd.into(),
            },
        },
    })
}
