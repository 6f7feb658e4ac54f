//! The client's errors, by kind, not by text: a connection turned away, a request the server
//! refused (for the client's role, for a servo's limits, because the device failed, or for
//! another reason), a broken link, a peer that broke the protocol, a timeout, and a request
//! that cannot be sent. What the server refused is read from its fail text through proto's one
//! mapping (`bsproxy_proto::fail`), so the kinds here are the server's own; each keeps the
//! server's text.

use std::io;
use std::path::PathBuf;
use std::time::Duration;

use bsproxy_proto::device::i2c::BusFault;
use bsproxy_proto::device::servo_limits::OutOfLimits;
use bsproxy_proto::fail::{FailKind, Rejection};
use bsproxy_proto::{DecodeError, FrameError, MsgId};

use crate::address::{AddressError, TLS_SCHEME};

/// How a device failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeviceFault {
    /// The bus reported a fault: [`BusFault::NoAcknowledge`] (nothing answered), a lost
    /// arbitration, a bus error, an overrun, a bus timeout.
    Bus(BusFault),
    /// The device did not answer within the daemon's deadline.
    Timeout,
}

/// What the peer did that the protocol does not allow.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProtocolError {
    /// A response frame that does not decode.
    #[error("{source}{}", tls_hint(source))]
    Frame {
        /// What is wrong with it.
        source: FrameError,
    },
    /// A response body that does not decode as the answer to the request.
    #[error("{msg} response: {source}")]
    Body {
        /// The message answered.
        msg: MsgId,
        /// What is wrong with it.
        source: DecodeError,
    },
    /// A response out of order, or of the wrong message.
    #[error("{0}")]
    Order(String),
}

/// A plain client on a TLS listener reads a TLS alert (record type 0x15) as a message id.
fn tls_hint(e: &FrameError) -> &'static str {
    match e {
        FrameError::UnknownMessage {
            id: 0x15 | 0x16, ..
        } => {
            " (this looks like a TLS listener: connect with bsproxy+tls://HOST and a client \
             certificate)"
        }
        _ => "",
    }
}

/// What the server (or, for a servo's limits, this library before sending) refused, by kind:
/// the request reached it and the link is fine, so the next request may succeed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RefusalKind {
    /// The client's role forbids the request (an observer's move, say), or the operator's
    /// policy does (a motion not in `allow-play`).
    Forbidden,
    /// A servo was told to go outside its limits: `Some` with this library's own check when it
    /// refused before sending, `None` when the server did.
    OutsideLimits(Option<OutOfLimits>),
    /// The device failed: nothing acknowledged, a bus fault, a device that did not answer.
    Device(DeviceFault),
    /// Anything else (a bad request, a handle not open, the device policy, a device answering
    /// wrong); the text says which.
    Other,
}

/// A refused request: what it was, why by kind, and the words it was refused with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    /// The request's message.
    pub msg: MsgId,
    /// Why.
    pub kind: RefusalKind,
    /// The server's words (or this library's, for its own limit check).
    pub text: String,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            RefusalKind::OutsideLimits(Some(_)) => f.write_str(&self.text),
            RefusalKind::OutsideLimits(None) => write!(f, "server refused the move: {}", self.text),
            _ => write!(f, "server refused {}: {}", self.msg, self.text),
        }
    }
}

/// What went wrong with a request: what the server or its device refused ([`Error::Refused`])
/// apart from what failed on the way there or back (the connection, the link, the protocol, a
/// timeout) and a request that cannot be sent.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// The server (or its device) refused the request; the link is fine.
    #[error("{0}")]
    Refused(Refusal),
    /// The server could not be reached.
    #[error("cannot connect to {addr}: {reason}")]
    Connect {
        /// The address tried.
        addr: String,
        /// The OS's kind of failure (`ConnectionRefused`, `TimedOut`, …).
        kind: io::ErrorKind,
        /// Its reason, in words.
        reason: String,
    },
    /// The server turned the connection away or closed it, saying why (it is full, this
    /// address may not connect, another client needed the slot, …).
    #[error("the server refused the connection: {text}")]
    Rejected {
        /// Why, by kind.
        reason: Rejection,
        /// The server's words.
        text: String,
    },
    /// The connection broke (or the server closed it).
    #[error("connection to the server broke: {text}")]
    Link {
        /// The OS's kind of failure (`UnexpectedEof` for a server that closed it).
        kind: io::ErrorKind,
        /// What happened, in words.
        text: String,
    },
    /// The server sent something the protocol does not allow.
    #[error("protocol violation by the server: {0}")]
    Protocol(#[from] ProtocolError),
    /// No answer within the timeout.
    #[error("no answer to {what} within {} ms", after.as_millis())]
    Timeout {
        /// What was waited for.
        what: &'static str,
        /// How long.
        after: Duration,
    },
    /// The request cannot be sent: an argument is outside what the protocol carries (too
    /// long, out of range).
    #[error("invalid request: {0}")]
    Invalid(String),
    /// The address and certificates given make no way to the daemon.
    #[error(transparent)]
    Setup(#[from] SetupError),
}

impl Error {
    /// The error a fail response to `msg` with `text` is, by the kind its text names.
    pub fn refused(msg: MsgId, text: &str) -> Error {
        let kind = match FailKind::of(text) {
            FailKind::Forbidden => RefusalKind::Forbidden,
            FailKind::OutsideLimits => RefusalKind::OutsideLimits(None),
            FailKind::Bus(fault) => RefusalKind::Device(DeviceFault::Bus(fault)),
            FailKind::DeviceTimeout => RefusalKind::Device(DeviceFault::Timeout),
            FailKind::Other => RefusalKind::Other,
        };
        Error::Refused(Refusal {
            msg,
            kind,
            text: text.to_string(),
        })
    }

    /// The error of an `'e'` frame: the server turned the connection away, saying why.
    pub fn rejected(text: &str) -> Error {
        Error::Rejected {
            reason: Rejection::of(text),
            text: text.to_string(),
        }
    }

    /// A link error from what the OS said.
    pub fn link(e: &io::Error) -> Error {
        Error::Link {
            kind: e.kind(),
            text: e.to_string(),
        }
    }

    /// The link closed: the server closed the connection, or it was closed here.
    pub fn closed(text: &str) -> Error {
        Error::Link {
            kind: io::ErrorKind::UnexpectedEof,
            text: text.to_string(),
        }
    }

    /// The library's own servo-limit check refused a move.
    pub fn outside(limits: OutOfLimits) -> Error {
        Error::Refused(Refusal {
            msg: MsgId::DevCmd,
            text: limits.to_string(),
            kind: RefusalKind::OutsideLimits(Some(limits)),
        })
    }

    /// What was refused, if the server (or the library, for a servo's limits) refused it.
    pub fn refusal(&self) -> Option<&Refusal> {
        match self {
            Error::Refused(r) => Some(r),
            _ => None,
        }
    }

    /// Whether the server (or the library, for a servo's limits) refused the request: the link
    /// is fine and the next request may succeed.
    pub fn is_refusal(&self) -> bool {
        self.refusal().is_some()
    }

    /// How the device failed, if the refusal was its failure.
    pub fn device_fault(&self) -> Option<DeviceFault> {
        match self.refusal()?.kind {
            RefusalKind::Device(fault) => Some(fault),
            _ => None,
        }
    }

    /// Whether the connection is unusable.
    pub fn is_link_failure(&self) -> bool {
        matches!(
            self,
            Error::Link { .. }
                | Error::Protocol(_)
                | Error::Connect { .. }
                | Error::Rejected { .. }
        )
    }

    /// The server's words, for the errors that carry them.
    pub fn server_text(&self) -> Option<&str> {
        match self {
            Error::Rejected { text, .. } => Some(text),
            Error::Refused(Refusal {
                kind: RefusalKind::OutsideLimits(Some(_)),
                ..
            }) => None,
            Error::Refused(r) => Some(&r.text),
            _ => None,
        }
    }
}

/// Why an address and a directory do not make a way to the daemon.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SetupError {
    /// The address is not one.
    #[error(transparent)]
    Address(#[from] AddressError),
    /// A certificate directory for a plain address.
    #[error(
        "{} holds a client certificate, but {address} is a plain address: write \
         {TLS_SCHEME}HOST (port 9196) to use it, or leave the directory out", dir.display()
    )]
    PlainWithCertificate {
        /// The address as written.
        address: String,
        /// The directory.
        dir: PathBuf,
    },
    /// A TLS address with no certificate to show.
    #[error(
        "{TLS_SCHEME}{addr} needs a client certificate, and there is none at {}: give its \
         directory (--tls-dir DIR, tls-dir in a bridge's file, tls_dir= in Python, or \
         BSPROXY_TLS_DIR), or copy the robot's clients/NAME directory (what `bsproxy-cli cert \
         client DIR NAME` made) to ~/.config/bsproxy/tls", default_shown(.default)
    )]
    NoCertificate {
        /// `host:port`.
        addr: String,
        /// Where the default directory would be, if there is a home.
        default: Option<PathBuf>,
    },
    /// The certificate directory's files cannot be used.
    #[error("{0}")]
    Certificate(String),
    /// This build speaks no TLS.
    #[error("{TLS_SCHEME}{0}: this program was built without TLS (the tls feature)")]
    NoTls(String),
}

fn default_shown(dir: &Option<PathBuf>) -> String {
    dir.as_ref().map_or_else(
        || "no default directory (no HOME)".into(),
        |d| d.display().to_string(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fail_text_becomes_its_kind() {
        let nack = RefusalKind::Device(DeviceFault::Bus(BusFault::NoAcknowledge));
        let kinds = [
            (
                "forbidden: a client in the observe role may not send 'stop'",
                RefusalKind::Forbidden,
            ),
            (
                "servo limits: servo 3 to +900.0 deg is outside its limits",
                RefusalKind::OutsideLimits(None),
            ),
            ("no acknowledge from i2c address 0x42", nack.clone()),
            (
                "no acknowledge from i2c address 0x40 on /dev/i2c-0: no BrainPack foot there",
                nack,
            ),
            (
                "timeout: /dev/i2c-0 did not complete within 400 ms (opening /dev/i2c-0)",
                RefusalKind::Device(DeviceFault::Timeout),
            ),
            ("handle 3 is not open", RefusalKind::Other),
        ];
        for (text, kind) in kinds {
            let e = Error::refused(MsgId::DevCmd, text);
            assert_eq!(e.refusal().map(|r| &r.kind), Some(&kind), "{text}");
            assert!(e.is_refusal() && !e.is_link_failure());
            assert_eq!(e.server_text(), Some(text));
        }
        assert_eq!(
            Error::refused(MsgId::DevOpen, "timeout: x (opening /dev/i2c-0)").device_fault(),
            Some(DeviceFault::Timeout)
        );
        assert!(matches!(
            Error::rejected("server is full: 16 clients connected"),
            Error::Rejected {
                reason: Rejection::Full,
                ..
            }
        ));
    }
}
