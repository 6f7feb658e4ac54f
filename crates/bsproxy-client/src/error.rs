//! The client's errors: a refusal by the server, a broken link or protocol, a timeout.

use std::time::Duration;

use bsproxy_proto::MsgId;

/// What went wrong with a request.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// The server could not be reached.
    #[error("cannot connect to {addr}: {reason}")]
    Connect {
        /// The address tried.
        addr: String,
        /// The OS's reason.
        reason: String,
    },
    /// The server answered with a fail response; `text` is its reason.
    #[error("server refused {msg}: {text}")]
    Refused {
        /// The request's message.
        msg: MsgId,
        /// The server's reason.
        text: String,
    },
    /// The server turned the connection away, saying why (it is full, or this address may not
    /// connect).
    #[error("the server refused the connection: {0}")]
    Rejected(String),
    /// The connection broke (or was closed by the server).
    #[error("connection to the server broke: {0}")]
    Link(String),
    /// The server sent something the protocol does not allow.
    #[error("protocol violation by the server: {0}")]
    Protocol(String),
    /// No answer within the timeout.
    #[error("no answer to {what} within {} ms", after.as_millis())]
    Timeout {
        /// What was waited for.
        what: &'static str,
        /// How long.
        after: Duration,
    },
    /// The request cannot be sent: it breaks a limit of the protocol (too long, out of range).
    #[error("invalid request: {0}")]
    Invalid(String),
}

impl Error {
    /// Whether the server refused (the link is fine and the next request may succeed).
    pub fn is_refusal(&self) -> bool {
        matches!(self, Error::Refused { .. })
    }

    /// Whether the connection is unusable.
    pub fn is_link_failure(&self) -> bool {
        matches!(
            self,
            Error::Link(_) | Error::Protocol(_) | Error::Connect { .. } | Error::Rejected(_)
        )
    }
}
