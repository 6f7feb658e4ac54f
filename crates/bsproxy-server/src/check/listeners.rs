//! Whether the addresses a start would listen on are free: each bound for an instant and let
//! go. One another program holds would stop a start; one a bsproxy holds (its version reply
//! on a plain address says so) is the running daemon the check runs beside, and only a note.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::Duration;

use bsproxy_proto::limits::RESPONSE_HEADER;
use bsproxy_proto::{decode_response_frame, MsgId, PassFail, Reply, ReplyKind, Request, Tid};

/// How long the running daemon's version reply may take.
const ASK: Duration = Duration::from_secs(1);

/// What an address a start would bind is like now.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Held {
    /// Nobody holds it.
    Free,
    /// A bsproxy answers there: its version.
    ByBsproxy(String),
    /// Something else holds it, or it cannot be bound: why.
    Blocked(String),
}

/// Binds `addr` for an instant; if that fails because the port is taken and `plain`, asks
/// whoever holds it for its version.
pub fn probe(addr: SocketAddr, plain: bool) -> Held {
    match TcpListener::bind(addr) {
        Ok(_) => Held::Free,
        Err(e) if e.kind() == ErrorKind::AddrInUse => match plain.then(|| version_at(addr)) {
            Some(Some(version)) => Held::ByBsproxy(version),
            _ => Held::Blocked("another program listens there (`ss -ltnp` names it)".into()),
        },
        Err(e) => Held::Blocked(format!("cannot be bound: {e}")),
    }
}

/// The version reply of a bsproxy at `addr`, or None if what answers is not one.
fn version_at(addr: SocketAddr) -> Option<String> {
    let mut stream = TcpStream::connect_timeout(&addr, ASK).ok()?;
    stream.set_read_timeout(Some(ASK)).ok()?;
    stream.set_write_timeout(Some(ASK)).ok()?;
    let tid = Tid(1);
    let mut frame = Vec::new();
    Request::Version.encode(tid, &mut frame).ok()?;
    stream.write_all(&frame).ok()?;
    let mut head = [0u8; RESPONSE_HEADER];
    stream.read_exact(&mut head).ok()?;
    let body_len = usize::from(*head.last()?);
    let mut body = vec![0u8; body_len];
    stream.read_exact(&mut body).ok()?;
    let reply = [head.as_slice(), &body].concat();
    let frame = decode_response_frame(&reply).ok()??;
    if frame.msg != MsgId::Version || frame.tid != tid || frame.pf != PassFail::Pass {
        return None;
    }
    match Reply::decode(ReplyKind::Version, frame.body).ok()? {
        Reply::Version(text) if text.as_str().starts_with(crate::version::SERVER_NAME) => {
            Some(text.as_str().to_owned())
        }
        _ => None,
    }
}
