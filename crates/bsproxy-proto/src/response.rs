//! Typed responses: a pass with its reply, or a fail with its text (protocol.md §3.1), plus the `'e'`
//! frame for undecipherable input (protocol.md §3.3).

use bytes::BufMut;

use crate::buf::{put_frame, FrameBuf};
use crate::cursor::Cursor;
use crate::device::DevType;
use crate::device::{CommandReply, DeviceCommand};
use crate::error::{DecodeError, EncodeError, FrameError};
use crate::frame::ResponseFrame;
use crate::ids::{MsgId, PassFail};
use crate::limits::{MAX_FAIL_TEXT, MAX_RESPONSE_BODY, RESPONSE_HEADER};
use crate::text::AsciiZ;
use crate::values::{Handle, I2cAddr, LogLevel, Tid};

/// A response frame, typed.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Response {
    /// The echoed message id (`'e'` for undecipherable input).
    pub msg: MsgId,
    /// The echoed tid (0 for undecipherable input).
    pub tid: Tid,
    /// Pass with a reply, or fail with a text.
    pub outcome: Outcome,
}

/// Pass or fail, with what each carries.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// The request was carried out.
    Pass(Reply),
    /// It was not; the text says why.
    Fail(AsciiZ),
}

/// What a pass response carries, per message.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Reply {
    /// The level now in force.
    Log(LogLevel),
    /// Name, version, build date, build time.
    Version(AsciiZ),
    /// The echoed bytes.
    Loopback(Vec<u8>),
    /// The supported device types.
    ProxyInfo(Vec<DevType>),
    /// The new handle.
    Opened(Handle),
    /// The closed handle.
    Closed(Handle),
    /// The bytes read.
    Read(Vec<u8>),
    /// How many bytes were written.
    Written(u8),
    /// The bytes the transaction read.
    Trans(Vec<u8>),
    /// The line settings were applied.
    Ioctl,
    /// The addresses that acknowledged, ascending.
    Scan(Vec<I2cAddr>),
    /// A device command's reply.
    Command(CommandReply),
}

/// The shape of a [`Reply`], known from its request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReplyKind {
    /// [`Reply::Log`].
    Log,
    /// [`Reply::Version`].
    Version,
    /// [`Reply::Loopback`].
    Loopback,
    /// [`Reply::ProxyInfo`].
    ProxyInfo,
    /// [`Reply::Opened`].
    Opened,
    /// [`Reply::Closed`].
    Closed,
    /// [`Reply::Read`].
    Read,
    /// [`Reply::Written`].
    Written,
    /// [`Reply::Trans`].
    Trans,
    /// [`Reply::Ioctl`].
    Ioctl,
    /// [`Reply::Scan`].
    Scan,
    /// [`Reply::Command`], answering this command.
    Command(DeviceCommand),
}

impl ReplyKind {
    /// The message a reply of this kind answers.
    pub fn msg_id(self) -> MsgId {
        match self {
            ReplyKind::Log => MsgId::Log,
            ReplyKind::Version => MsgId::Version,
            ReplyKind::Loopback => MsgId::Loopback,
            ReplyKind::ProxyInfo => MsgId::ProxyInfo,
            ReplyKind::Opened => MsgId::DevOpen,
            ReplyKind::Closed => MsgId::DevClose,
            ReplyKind::Read => MsgId::DevRead,
            ReplyKind::Written => MsgId::DevWrite,
            ReplyKind::Trans => MsgId::DevTrans,
            ReplyKind::Ioctl => MsgId::DevIoctl,
            ReplyKind::Scan => MsgId::DevScan,
            ReplyKind::Command(_) => MsgId::DevCmd,
        }
    }
}

impl Reply {
    /// The message this reply answers.
    pub fn msg_id(&self) -> MsgId {
        match self {
            Reply::Log(_) => MsgId::Log,
            Reply::Version(_) => MsgId::Version,
            Reply::Loopback(_) => MsgId::Loopback,
            Reply::ProxyInfo(_) => MsgId::ProxyInfo,
            Reply::Opened(_) => MsgId::DevOpen,
            Reply::Closed(_) => MsgId::DevClose,
            Reply::Read(_) => MsgId::DevRead,
            Reply::Written(_) => MsgId::DevWrite,
            Reply::Trans(_) => MsgId::DevTrans,
            Reply::Ioctl => MsgId::DevIoctl,
            Reply::Scan(_) => MsgId::DevScan,
            Reply::Command(_) => MsgId::DevCmd,
        }
    }

    fn encode_body(&self, out: &mut impl BufMut) {
        match self {
            Reply::Log(level) => out.put_u8(level.get()),
            Reply::Version(text) => text.put(out),
            Reply::Loopback(data) | Reply::Read(data) | Reply::Trans(data) => out.put_slice(data),
            Reply::ProxyInfo(types) => types.iter().for_each(|t| out.put_u8(t.byte())),
            Reply::Opened(handle) | Reply::Closed(handle) => out.put_u8(handle.0),
            Reply::Written(count) => out.put_u8(*count),
            Reply::Ioctl => {}
            Reply::Scan(addrs) => {
                // A scan probes 112 addresses, so the count always fits; saturating keeps a
                // hand-built oversized list from wrapping.
                out.put_u8(u8::try_from(addrs.len()).unwrap_or(u8::MAX));
                addrs.iter().for_each(|a| out.put_u8(a.get()));
            }
            Reply::Command(reply) => reply.put(out),
        }
    }

    /// Decodes a pass body of the given kind.
    pub fn decode(kind: ReplyKind, body: &[u8]) -> Result<Reply, DecodeError> {
        Ok(match kind {
            ReplyKind::Log => Reply::Log(level_from_body(body)?),
            ReplyKind::Version => Reply::Version(version_from_body(body)?),
            ReplyKind::Loopback => Reply::Loopback(body.to_vec()),
            ReplyKind::ProxyInfo => Reply::ProxyInfo(device_types_from_body(body)?),
            ReplyKind::Opened => Reply::Opened(handle_from_body(body)?),
            ReplyKind::Closed => Reply::Closed(handle_from_body(body)?),
            ReplyKind::Read => Reply::Read(body.to_vec()),
            ReplyKind::Written => Reply::Written(written_from_body(body)?),
            ReplyKind::Trans => Reply::Trans(body.to_vec()),
            ReplyKind::Ioctl => {
                empty_body(body)?;
                Reply::Ioctl
            }
            ReplyKind::Scan => Reply::Scan(scan_from_body(body)?),
            ReplyKind::Command(command) => {
                let mut cur = Cursor::new(body);
                let reply = command.decode_reply(&mut cur)?;
                cur.finish()?;
                Reply::Command(reply)
            }
        })
    }
}

/// Decodes a body with `field`, which must take all of it.
fn whole<T>(
    body: &[u8],
    field: impl FnOnce(&mut Cursor<'_>) -> Result<T, DecodeError>,
) -> Result<T, DecodeError> {
    let mut cur = Cursor::new(body);
    let value = field(&mut cur)?;
    cur.finish()?;
    Ok(value)
}

/// Decodes a Log reply body: the level now in force.
pub fn level_from_body(body: &[u8]) -> Result<LogLevel, DecodeError> {
    whole(body, |cur| Ok(LogLevel::new(cur.u8("log level")?)?))
}

/// Decodes a Version reply body.
pub fn version_from_body(body: &[u8]) -> Result<AsciiZ, DecodeError> {
    whole(body, |cur| {
        AsciiZ::from_bytes("version", cur.zstr("version")?)
    })
}

/// Decodes a ProxyInfo reply body.
pub fn device_types_from_body(body: &[u8]) -> Result<Vec<DevType>, DecodeError> {
    body.iter()
        .map(|&byte| {
            DevType::from_byte(byte).ok_or(DecodeError::UnknownDeviceType {
                byte,
                allowed: DevType::BYTES,
            })
        })
        .collect()
}

/// Decodes an open or close reply body: the handle.
pub fn handle_from_body(body: &[u8]) -> Result<Handle, DecodeError> {
    whole(body, |cur| Ok(Handle(cur.u8("handle")?)))
}

/// Decodes a write reply body: how many bytes were written.
pub fn written_from_body(body: &[u8]) -> Result<u8, DecodeError> {
    whole(body, |cur| cur.u8("write length"))
}

/// Decodes a scan reply body: the addresses that acknowledged.
pub fn scan_from_body(body: &[u8]) -> Result<Vec<I2cAddr>, DecodeError> {
    whole(body, |cur| {
        let count = cur.u8("address count")?;
        (0..count)
            .map(|_| Ok(I2cAddr::new(cur.u8("address")?)?))
            .collect()
    })
}

impl Response {
    /// A pass response to a request with this tid.
    pub fn pass(tid: Tid, reply: Reply) -> Response {
        Response {
            msg: reply.msg_id(),
            tid,
            outcome: Outcome::Pass(reply),
        }
    }

    /// A fail response echoing `msg` and `tid`. The text is made wire-safe: non-ASCII becomes
    /// `?` and a text over 251 bytes is cut.
    pub fn fail(msg: MsgId, tid: Tid, text: &str) -> Response {
        Response {
            msg,
            tid,
            outcome: Outcome::Fail(AsciiZ::lossy(text, MAX_FAIL_TEXT)),
        }
    }

    /// The `'e'`, tid 0 answer to undecipherable input (protocol.md §3.3) or to a connection that
    /// cannot be served (protocol.md §1).
    pub fn error_frame(text: &str) -> Response {
        Response::fail(MsgId::Error, Tid(0), text)
    }

    /// Whether this is a pass.
    pub fn is_pass(&self) -> bool {
        matches!(self.outcome, Outcome::Pass(_))
    }

    /// Appends the whole frame to `out`. Fails only when a reply's data exceeds 252 bytes.
    pub fn encode(&self, out: &mut impl FrameBuf) -> Result<(), EncodeError> {
        let pf = match self.outcome {
            Outcome::Pass(_) => PassFail::Pass,
            Outcome::Fail(_) => PassFail::Fail,
        };
        let header: [u8; RESPONSE_HEADER] = [self.msg.byte(), self.tid.0, pf.byte(), 0];
        put_frame(
            out,
            self.msg,
            &header,
            MAX_RESPONSE_BODY,
            |out| match &self.outcome {
                Outcome::Pass(reply) => reply.encode_body(out),
                // A text that did not come through `fail` may be long: cut it here too.
                Outcome::Fail(text) if text.wire_len() > MAX_RESPONSE_BODY => {
                    AsciiZ::lossy(text.as_str(), MAX_FAIL_TEXT).put(out)
                }
                Outcome::Fail(text) => text.put(out),
            },
        )
    }

    /// Decodes a frame; `expect` is the shape a pass body of this message has.
    pub fn decode(frame: &ResponseFrame<'_>, expect: ReplyKind) -> Result<Response, DecodeError> {
        let outcome = match frame.pf {
            PassFail::Pass => Outcome::Pass(Reply::decode(expect, frame.body)?),
            PassFail::Fail => Outcome::Fail(fail_text(frame.body)?),
        };
        Ok(Response {
            msg: frame.msg,
            tid: frame.tid,
            outcome,
        })
    }
}

impl FrameError {
    /// The server's answer to a bad frame (protocol.md §3.3): a frame whose message is known but too
    /// long gets a fail response echoing its id and tid; an undecipherable one gets the `'e'`
    /// frame with tid 0. Either way the reader then skips [`FrameError::skip`] bytes.
    pub fn response(&self) -> Response {
        match *self {
            FrameError::BodyTooLong { msg, tid, .. } => Response::fail(msg, tid, &self.to_string()),
            FrameError::UnknownMessage { .. } | FrameError::BadPassFail { .. } => {
                Response::error_frame(&self.to_string())
            }
        }
    }
}

/// Decodes a fail body: the zstr error text.
pub fn fail_text(body: &[u8]) -> Result<AsciiZ, DecodeError> {
    whole(body, |cur| {
        AsciiZ::from_bytes("error text", cur.zstr("error text")?)
    })
}

/// Decodes a pass body that must be empty (a command carried out).
pub fn empty_body(body: &[u8]) -> Result<(), DecodeError> {
    Cursor::new(body).finish()
}
