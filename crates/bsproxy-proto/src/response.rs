//! Typed responses: a pass with its reply, or a fail with its text (SPEC §3.1), plus the `'e'`
//! frame for undecipherable input (SPEC §3.3).

use crate::command::{CommandReply, CommandReplyKind};
use crate::cursor::Cursor;
use crate::error::{DecodeError, EncodeError};
use crate::frame::ResponseFrame;
use crate::ids::{DevType, MsgId, PassFail};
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
    /// [`Reply::Command`].
    Command(CommandReplyKind),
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
    /// The shape of this reply.
    pub fn kind(&self) -> ReplyKind {
        match self {
            Reply::Log(_) => ReplyKind::Log,
            Reply::Version(_) => ReplyKind::Version,
            Reply::Loopback(_) => ReplyKind::Loopback,
            Reply::ProxyInfo(_) => ReplyKind::ProxyInfo,
            Reply::Opened(_) => ReplyKind::Opened,
            Reply::Closed(_) => ReplyKind::Closed,
            Reply::Read(_) => ReplyKind::Read,
            Reply::Written(_) => ReplyKind::Written,
            Reply::Trans(_) => ReplyKind::Trans,
            Reply::Ioctl => ReplyKind::Ioctl,
            Reply::Scan(_) => ReplyKind::Scan,
            Reply::Command(reply) => ReplyKind::Command(reply.kind()),
        }
    }

    fn encode_body(&self, out: &mut Vec<u8>) {
        match self {
            Reply::Log(level) => out.push(level.get()),
            Reply::Version(text) => text.write_to(out),
            Reply::Loopback(data) | Reply::Read(data) | Reply::Trans(data) => {
                out.extend_from_slice(data)
            }
            Reply::ProxyInfo(types) => out.extend(types.iter().map(|t| t.byte())),
            Reply::Opened(handle) | Reply::Closed(handle) => out.push(handle.0),
            Reply::Written(count) => out.push(*count),
            Reply::Ioctl => {}
            Reply::Scan(addrs) => {
                // A scan probes 112 addresses, so the count always fits; saturating keeps a
                // hand-built oversized list from wrapping.
                out.push(u8::try_from(addrs.len()).unwrap_or(u8::MAX));
                out.extend(addrs.iter().map(|a| a.get()));
            }
            Reply::Command(reply) => reply.encode(out),
        }
    }

    /// Decodes a pass body of the given kind.
    pub fn decode(kind: ReplyKind, body: &[u8]) -> Result<Reply, DecodeError> {
        let mut cur = Cursor::new(body);
        let reply = match kind {
            ReplyKind::Log => Reply::Log(LogLevel::new(cur.u8("log level")?)?),
            ReplyKind::Version => {
                Reply::Version(AsciiZ::from_bytes("version", cur.zstr("version")?)?)
            }
            ReplyKind::Loopback => Reply::Loopback(cur.rest().to_vec()),
            ReplyKind::ProxyInfo => Reply::ProxyInfo(
                cur.rest()
                    .iter()
                    .map(|&byte| {
                        DevType::from_byte(byte).ok_or(DecodeError::UnknownDeviceType { byte })
                    })
                    .collect::<Result<_, _>>()?,
            ),
            ReplyKind::Opened => Reply::Opened(Handle(cur.u8("handle")?)),
            ReplyKind::Closed => Reply::Closed(Handle(cur.u8("handle")?)),
            ReplyKind::Read => Reply::Read(cur.rest().to_vec()),
            ReplyKind::Written => Reply::Written(cur.u8("write length")?),
            ReplyKind::Trans => Reply::Trans(cur.rest().to_vec()),
            ReplyKind::Ioctl => Reply::Ioctl,
            ReplyKind::Scan => {
                let count = cur.u8("address count")?;
                let addrs = (0..count)
                    .map(|_| I2cAddr::new(cur.u8("address")?))
                    .collect::<Result<_, _>>()?;
                Reply::Scan(addrs)
            }
            ReplyKind::Command(kind) => Reply::Command(CommandReply::decode(&mut cur, kind)?),
        };
        cur.finish()?;
        Ok(reply)
    }
}

impl Response {
    /// A pass response to a request with this tid.
    pub fn pass(tid: Tid, reply: Reply) -> Response {
        Response {
            msg: reply.kind().msg_id(),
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

    /// The `'e'`, tid 0 answer to undecipherable input (SPEC §3.3) or to a connection that
    /// cannot be served (SPEC §1).
    pub fn error_frame(text: &str) -> Response {
        Response::fail(MsgId::Error, Tid(0), text)
    }

    /// Whether this is a pass.
    pub fn is_pass(&self) -> bool {
        matches!(self.outcome, Outcome::Pass(_))
    }

    /// Appends the whole frame to `out`. Fails only when a reply's data exceeds 252 bytes.
    pub fn encode(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        let start = out.len();
        let pf = match self.outcome {
            Outcome::Pass(_) => PassFail::Pass,
            Outcome::Fail(_) => PassFail::Fail,
        };
        out.extend_from_slice(&[self.msg.byte(), self.tid.0, pf.byte(), 0]);
        match &self.outcome {
            Outcome::Pass(reply) => reply.encode_body(out),
            Outcome::Fail(text) => {
                // A text that did not come through `fail` may be long: cut it here too.
                let text = if text.wire_len() > MAX_RESPONSE_BODY {
                    AsciiZ::lossy(text.as_str(), MAX_FAIL_TEXT)
                } else {
                    text.clone()
                };
                text.write_to(out);
            }
        }
        let len = out.len() - start - RESPONSE_HEADER;
        match u8::try_from(len) {
            Ok(blen) if len <= MAX_RESPONSE_BODY => {
                if let Some(slot) = out.get_mut(start + 3) {
                    *slot = blen;
                }
                Ok(())
            }
            _ => {
                out.truncate(start);
                Err(EncodeError::BodyTooLong {
                    msg: self.msg,
                    len,
                    max: MAX_RESPONSE_BODY,
                })
            }
        }
    }

    /// Decodes a frame; `expect` is the shape a pass body of this message has.
    pub fn decode(frame: &ResponseFrame<'_>, expect: ReplyKind) -> Result<Response, DecodeError> {
        let outcome = match frame.pf {
            PassFail::Pass => Outcome::Pass(Reply::decode(expect, frame.body)?),
            PassFail::Fail => {
                let mut cur = Cursor::new(frame.body);
                let text = AsciiZ::from_bytes("error text", cur.zstr("error text")?)?;
                cur.finish()?;
                Outcome::Fail(text)
            }
        };
        Ok(Response {
            msg: frame.msg,
            tid: frame.tid,
            outcome,
        })
    }
}
