//! One client's connection: bytes in, frames out, strictly in order. Requests are decoded as
//! they complete and served one at a time; each response goes out in a single write. A bad
//! frame is answered and skipped by its declared length, so the stream stays in sync; a partial
//! frame that stalls, a peer that does not read its responses, or (optionally) an idle peer is
//! cut off.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncWrite};
use tokio::time::Instant;

use bsproxy_proto::limits::MAX_MESSAGE;
use bsproxy_proto::{decode_request_frame, FrameError, Request, Response};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_util::sync::CancellationToken;

use crate::dispatch::{Session, Shared};
use crate::logging::{self, FRAMES_TARGET};

/// The read buffer: a partial frame (under 256 bytes) plus a full read's worth.
const BUFFER: usize = 2 * MAX_MESSAGE;

/// Why a connection ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// The peer closed it.
    PeerClosed,
    /// The server is shutting down.
    Shutdown,
    /// A partial frame stalled.
    StalledFrame,
    /// No request within the idle timeout.
    Idle,
    /// The peer did not read its responses.
    NotReading,
    /// The socket failed.
    Error,
}

struct Writer<W> {
    half: W,
    buf: Vec<u8>,
    timeout: Duration,
    peer: SocketAddr,
}

impl<W: AsyncWrite + Unpin> Writer<W> {
    /// Sends one response in one write.
    async fn send(&mut self, response: &Response) -> Result<(), Ending> {
        self.buf.clear();
        if let Err(e) = response.encode(&mut self.buf) {
            // Only a reply over 252 bytes can fail, and none is built; answer with the reason.
            tracing::error!(peer = %self.peer, error = %e, "response does not fit");
            self.buf.clear();
            let fallback = Response::fail(response.msg, response.tid, &e.to_string());
            let _ = fallback.encode(&mut self.buf);
        }
        if logging::frames_enabled() {
            tracing::trace!(target: FRAMES_TARGET, peer = %self.peer, "tx {}", logging::hex(&self.buf));
        }
        match tokio::time::timeout(self.timeout, self.half.write_all(&self.buf)).await {
            Ok(Ok(())) => Ok(()),
            Ok(Err(_)) => Err(Ending::Error),
            Err(_) => Err(Ending::NotReading),
        }
    }
}

/// Serves a connection until it ends: requests from `reader`, responses to `writer` (the two
/// halves of a TCP stream, or of an in-memory pipe under the fuzzer).
pub async fn serve<R, W>(
    mut reader: R,
    half: W,
    peer: SocketAddr,
    shared: Arc<Shared>,
    shutdown: CancellationToken,
) -> Ending
where
    R: AsyncRead + Unpin,
    W: AsyncWrite + Unpin,
{
    let config = &shared.config;
    let frame_timeout = config.frame_timeout;
    let idle_timeout = config.idle_timeout;
    // A partial frame must complete within the frame timeout of its first byte, however
    // slowly it trickles in.
    let mut partial_since: Option<Instant> = None;
    let mut writer = Writer {
        half,
        buf: Vec::with_capacity(MAX_MESSAGE),
        timeout: config.write_timeout,
        peer,
    };
    let mut session = Session::new(Arc::clone(&shared), peer);
    let mut buf = [0u8; BUFFER];
    let mut len = 0usize;
    // Bytes of a bad frame still to be discarded as they arrive.
    let mut skip = 0usize;
    let ending = 'conn: loop {
        // Serve every whole frame already buffered.
        let mut start = 0usize;
        // Whether a frame was finished: the next partial frame gets a fresh deadline.
        let mut progressed = false;
        loop {
            if skip > 0 {
                let n = skip.min(len - start);
                start += n;
                skip -= n;
                if skip > 0 {
                    break;
                }
                progressed = true;
            }
            let pending = buf.get(start..len).unwrap_or_default();
            match decode_request_frame(pending) {
                Ok(Some(frame)) => {
                    progressed = true;
                    let used = frame.wire_len();
                    if logging::frames_enabled() {
                        let raw = pending.get(..used).unwrap_or_default();
                        tracing::trace!(target: FRAMES_TARGET, peer = %peer, "rx {}", logging::hex(raw));
                    }
                    let (msg, tid) = (frame.msg, frame.tid);
                    let decoded = Request::decode(&frame, |h| session.dev_type(h));
                    start += used;
                    let response = match decoded {
                        Ok(request) => session.serve(msg, tid, request).await,
                        Err(e) => {
                            tracing::debug!(peer = %peer, %msg, error = %e, "malformed request");
                            Response::fail(msg, tid, &e.to_string())
                        }
                    };
                    if let Err(ending) = writer.send(&response).await {
                        break 'conn ending;
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    tracing::debug!(peer = %peer, error = %e, "bad frame");
                    let response = match e {
                        FrameError::BodyTooLong { msg, tid, .. } => {
                            Response::fail(msg, tid, &e.to_string())
                        }
                        FrameError::UnknownMessage { .. } | FrameError::BadPassFail { .. } => {
                            Response::error_frame(&e.to_string())
                        }
                    };
                    skip = e.skip();
                    if let Err(ending) = writer.send(&response).await {
                        break 'conn ending;
                    }
                }
            }
        }
        buf.copy_within(start..len, 0);
        len -= start;

        if shutdown.is_cancelled() {
            break Ending::Shutdown;
        }
        let partial = len > 0 || skip > 0;
        if progressed {
            partial_since = None;
        }
        let deadline = if partial {
            let since = *partial_since.get_or_insert_with(Instant::now);
            Some(since + frame_timeout)
        } else {
            partial_since = None;
            idle_timeout.map(|idle| Instant::now() + idle)
        };
        let Some(space) = buf.get_mut(len..) else {
            break Ending::Error;
        };
        let read = async {
            match deadline {
                Some(deadline) => tokio::time::timeout_at(deadline, reader.read(space))
                    .await
                    .ok(),
                None => Some(reader.read(space).await),
            }
        };
        tokio::select! {
            _ = shutdown.cancelled() => break Ending::Shutdown,
            result = read => match result {
                Some(Ok(0)) => break Ending::PeerClosed,
                Some(Ok(n)) => len += n,
                Some(Err(_)) => break Ending::Error,
                None if partial => {
                    let text = format!(
                        "request incomplete after {} s; closing the connection",
                        frame_timeout.as_secs_f64()
                    );
                    let _ = writer.send(&Response::error_frame(&text)).await;
                    break Ending::StalledFrame;
                }
                None => break Ending::Idle,
            },
        }
    };
    let _ = writer.half.shutdown().await;
    ending
}
