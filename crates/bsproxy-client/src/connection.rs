//! The connection actor: one task owns the socket, writes requests with fresh tids as callers
//! send them, and matches each response to its request (the server answers in order; the tid
//! is checked). When the link breaks every waiting caller gets the error.

use std::collections::VecDeque;

use bsproxy_proto::limits::MAX_MESSAGE;
use bsproxy_proto::{decode_response_frame, ReplyKind, Request, Response, Tid};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::{mpsc, oneshot};

use crate::error::Error;

/// Requests in flight at once: one tid window, so every tid in flight is distinct.
pub(crate) const MAX_IN_FLIGHT: usize = 256;
/// Callers queued before `send` waits.
const QUEUE: usize = 64;

pub(crate) type ReplyTx = oneshot::Sender<Result<Response, Error>>;

pub(crate) struct Command {
    pub(crate) request: Request,
    pub(crate) reply: Option<ReplyTx>,
}

struct Pending {
    tid: Tid,
    kind: ReplyKind,
    reply: Option<ReplyTx>,
}

/// The sending side, held by every clone of a client.
pub(crate) type Sender = mpsc::Sender<Command>;

/// Starts the actor on a connected stream.
pub(crate) fn spawn(stream: TcpStream) -> Sender {
    let (tx, rx) = mpsc::channel(QUEUE);
    tokio::spawn(run(stream, rx));
    tx
}

async fn run(stream: TcpStream, mut rx: mpsc::Receiver<Command>) {
    let _ = stream.set_nodelay(true);
    let (mut reader, mut writer) = stream.into_split();
    let mut pending: VecDeque<Pending> = VecDeque::new();
    let mut next_tid = Tid(0);
    let mut out = Vec::with_capacity(MAX_MESSAGE);
    let mut buf = vec![0u8; 4 * MAX_MESSAGE];
    let mut len = 0usize;
    let failure: Error = loop {
        tokio::select! {
            command = rx.recv(), if pending.len() < MAX_IN_FLIGHT => {
                let Some(command) = command else {
                    // Every client handle is gone: close the connection.
                    break Error::Link("client closed".into());
                };
                out.clear();
                let tid = next_tid;
                if let Err(e) = command.request.encode(tid, &mut out) {
                    if let Some(reply) = command.reply {
                        let _ = reply.send(Err(Error::Invalid(e.to_string())));
                    }
                    continue;
                }
                next_tid = tid.next();
                if let Err(e) = writer.write_all(&out).await {
                    if let Some(reply) = command.reply {
                        let _ = reply.send(Err(Error::Link(e.to_string())));
                    }
                    break Error::Link(e.to_string());
                }
                pending.push_back(Pending { tid, kind: command.request.reply_kind(), reply: command.reply });
            }
            read = reader.read(buf.get_mut(len..).unwrap_or_default()) => {
                match read {
                    Ok(0) => break Error::Link("the server closed the connection".into()),
                    Ok(n) => len += n,
                    Err(e) => break Error::Link(e.to_string()),
                }
                match deliver(buf.get(..len).unwrap_or_default(), &mut pending) {
                    Ok(used) => {
                        buf.copy_within(used..len, 0);
                        len -= used;
                    }
                    Err(e) => break e,
                }
            }
        }
    };
    for p in pending.drain(..) {
        if let Some(reply) = p.reply {
            let _ = reply.send(Err(failure.clone()));
        }
    }
    // Callers still queued learn the same.
    rx.close();
    while let Some(command) = rx.recv().await {
        if let Some(reply) = command.reply {
            let _ = reply.send(Err(failure.clone()));
        }
    }
}

/// Hands every whole response in `buf` to its caller; returns the bytes used.
fn deliver(buf: &[u8], pending: &mut VecDeque<Pending>) -> Result<usize, Error> {
    let mut used = 0;
    loop {
        let rest = buf.get(used..).unwrap_or_default();
        let frame = match decode_response_frame(rest) {
            Ok(Some(frame)) => frame,
            Ok(None) => return Ok(used),
            Err(e) => return Err(Error::Protocol(e.to_string())),
        };
        used += frame.wire_len();
        if frame.msg == bsproxy_proto::MsgId::Error {
            // The server found our stream undecipherable: nothing after it can be trusted.
            let text = String::from_utf8_lossy(frame.body.strip_suffix(&[0]).unwrap_or(frame.body))
                .into_owned();
            return Err(Error::Protocol(format!(
                "server answered with an error frame: {text}"
            )));
        }
        let Some(p) = pending.pop_front() else {
            return Err(Error::Protocol(format!(
                "response tid {} with no request outstanding",
                frame.tid
            )));
        };
        let checked = if frame.tid != p.tid || frame.msg != p.kind.msg_id() {
            Err(Error::Protocol(format!(
                "expected the response to {} tid {}, got {} tid {}",
                p.kind.msg_id(),
                p.tid,
                frame.msg,
                frame.tid
            )))
        } else {
            Response::decode(&frame, p.kind)
                .map_err(|e| Error::Protocol(format!("{} response: {e}", frame.msg)))
        };
        match checked {
            Ok(response) => {
                if let Some(reply) = p.reply {
                    // The caller may have timed out; its answer is dropped.
                    let _ = reply.send(Ok(response));
                }
            }
            Err(e) => {
                // The caller whose answer went wrong learns why; the rest get the same below.
                if let Some(reply) = p.reply {
                    let _ = reply.send(Err(e.clone()));
                }
                return Err(e);
            }
        }
    }
}
