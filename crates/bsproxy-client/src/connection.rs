//! The connection actor: one task owns the socket, writes requests with fresh tids as callers
//! send them, and matches each response frame to its request (the server answers in order; the
//! tid and message are checked). When the link breaks every waiting caller gets the error.

use std::collections::VecDeque;
use std::sync::{Arc, OnceLock};

use bsproxy_proto::{MsgId, PassFail, Request, Tid};
use futures_util::{SinkExt, StreamExt};
use tokio::net::TcpStream;
use tokio::sync::{mpsc, oneshot};
use tokio_util::codec::{FramedRead, FramedWrite};

use crate::codec::{ClientCodec, RawResponse};
use crate::error::Error;

/// Requests in flight at once: one tid window, so every tid in flight is distinct.
pub(crate) const MAX_IN_FLIGHT: usize = 256;
/// Callers queued before `send` waits.
const QUEUE: usize = 64;

pub(crate) type ReplyTx = oneshot::Sender<Result<RawResponse, Error>>;

pub(crate) struct Command {
    pub(crate) request: Request,
    pub(crate) reply: Option<ReplyTx>,
}

struct Pending {
    tid: Tid,
    msg: MsgId,
    reply: Option<ReplyTx>,
}

/// The sending side, held by every clone of a client.
pub(crate) type Sender = mpsc::Sender<Command>;

/// Why the connection ended, once it has: callers that come later learn the same.
pub(crate) type Ended = Arc<OnceLock<Error>>;

/// Starts the actor on a connected stream.
pub(crate) fn spawn(stream: TcpStream) -> (Sender, Ended) {
    let (tx, rx) = mpsc::channel(QUEUE);
    let ended = Ended::default();
    tokio::spawn(run(stream, rx, Arc::clone(&ended)));
    (tx, ended)
}

async fn run(stream: TcpStream, mut rx: mpsc::Receiver<Command>, ended: Ended) {
    let _ = stream.set_nodelay(true);
    let (reader, writer) = stream.into_split();
    let mut responses = FramedRead::new(reader, ClientCodec);
    let mut requests = FramedWrite::new(writer, ClientCodec);
    let mut pending: VecDeque<Pending> = VecDeque::new();
    let mut next_tid = Tid(0);
    let failure: Error = loop {
        tokio::select! {
            command = rx.recv(), if pending.len() < MAX_IN_FLIGHT => {
                let Some(Command { request, reply }) = command else {
                    // Every client handle is gone: close the connection.
                    break Error::Link("client closed".into());
                };
                let (tid, msg) = (next_tid, request.msg_id());
                match requests.send((tid, request)).await {
                    Ok(()) => {
                        next_tid = tid.next();
                        pending.push_back(Pending { tid, msg, reply });
                    }
                    // Too long to encode: only this caller is told.
                    Err(e @ Error::Invalid(_)) => {
                        if let Some(reply) = reply {
                            let _ = reply.send(Err(e));
                        }
                    }
                    Err(e) => {
                        if let Some(reply) = reply {
                            let _ = reply.send(Err(e.clone()));
                        }
                        break e;
                    }
                }
            }
            frame = responses.next() => {
                let frame = match frame {
                    Some(Ok(frame)) => frame,
                    Some(Err(e)) => break e,
                    None => break Error::Link("the server closed the connection".into()),
                };
                if let Err(e) = deliver(frame, &mut pending) {
                    break e;
                }
            }
        }
    };
    let _ = ended.set(failure.clone());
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

/// Hands a response frame to its caller.
fn deliver(frame: RawResponse, pending: &mut VecDeque<Pending>) -> Result<(), Error> {
    if frame.msg == MsgId::Error {
        // This client sends nothing undecipherable, so an 'e' frame is the server turning the
        // connection away (SPEC §1) and closing it.
        let body = frame.body.strip_suffix(&[0]).unwrap_or(&frame.body);
        return Err(Error::Rejected(String::from_utf8_lossy(body).into_owned()));
    }
    let Some(p) = pending.pop_front() else {
        return Err(Error::Protocol(format!(
            "response tid {} with no request outstanding",
            frame.tid
        )));
    };
    if frame.tid != p.tid || frame.msg != p.msg {
        let e = Error::Protocol(format!(
            "expected the response to {} tid {}, got {} tid {}",
            p.msg, p.tid, frame.msg, frame.tid
        ));
        // The caller whose answer went wrong learns why; the rest get the same.
        if let Some(reply) = p.reply {
            let _ = reply.send(Err(e.clone()));
        }
        return Err(e);
    }
    if let Some(reply) = p.reply {
        // The caller may have timed out; its answer is dropped.
        let _ = reply.send(Ok(frame));
    }
    Ok(())
}

impl RawResponse {
    /// The pass body, or the server's refusal.
    pub(crate) fn pass_body(&self) -> Result<&[u8], Error> {
        match self.pf {
            PassFail::Pass => Ok(&self.body),
            PassFail::Fail => {
                let text = bsproxy_proto::response::fail_text(&self.body)
                    .map_err(|e| Error::Protocol(format!("{} response: {e}", self.msg)))?;
                Err(Error::Refused {
                    msg: self.msg,
                    text: text.as_str().to_string(),
                })
            }
        }
    }
}
