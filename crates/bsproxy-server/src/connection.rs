//! One client's connection: a [`FrameReader`] takes frames off the stream, the [`Session`]
//! answers each, strictly in order, and each response goes out in a single write. A bad frame
//! is answered (SPEC §3.3) and skipped; a partial frame that stalls, a peer that does not read
//! its responses, or (optionally) an idle peer is cut off.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::limits::MAX_MESSAGE;
use bsproxy_proto::Response;
use bytes::BytesMut;
use tokio::io::{AsyncRead, AsyncWrite, AsyncWriteExt};
use tokio_util::sync::CancellationToken;

use crate::logging::{self, FRAMES_TARGET};
use crate::reader::{FrameReader, Incoming};
use crate::session::{Session, Shared};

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
    /// The peer reset the connection or went away mid-write: how clients often leave.
    PeerReset,
    /// The socket failed otherwise.
    Error,
}

impl Ending {
    /// The ending an I/O error means.
    pub fn of(e: &std::io::Error) -> Ending {
        use std::io::ErrorKind;
        match e.kind() {
            ErrorKind::ConnectionReset
            | ErrorKind::ConnectionAborted
            | ErrorKind::BrokenPipe
            | ErrorKind::UnexpectedEof => Ending::PeerReset,
            _ => Ending::Error,
        }
    }
}

impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Ending::PeerClosed => "the client closed the connection",
            Ending::Shutdown => "the server is shutting down",
            Ending::StalledFrame => "a request stalled half-sent",
            Ending::Idle => "idle past the idle timeout",
            Ending::NotReading => "the client did not read its responses",
            Ending::PeerReset => "the client reset the connection",
            Ending::Error => "the connection failed",
        })
    }
}

struct Writer<W> {
    half: W,
    buf: BytesMut,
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
            let fallback = Response::fail(response.msg, response.tid, &e.to_string());
            let _ = fallback.encode(&mut self.buf);
        }
        if logging::frames_enabled() {
            tracing::trace!(target: FRAMES_TARGET, peer = %self.peer, "tx {}", logging::hex(&self.buf));
        }
        match tokio::time::timeout(self.timeout, self.half.write_all(&self.buf)).await {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(Ending::of(&e)),
            Err(_) => Err(Ending::NotReading),
        }
    }
}

/// Serves a connection until it ends: requests from `reader`, responses to `writer` (the two
/// halves of a TCP stream, or of an in-memory pipe under the fuzzer).
pub async fn serve<R, W>(
    reader: R,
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
    let mut frames = FrameReader::new(reader, config.frame_timeout, config.idle_timeout);
    let mut writer = Writer {
        half,
        buf: BytesMut::with_capacity(MAX_MESSAGE),
        timeout: config.write_timeout,
        peer,
    };
    let mut session = Session::new(Arc::clone(&shared), peer);
    let ending = loop {
        let incoming = tokio::select! {
            _ = shutdown.cancelled() => break Ending::Shutdown,
            incoming = frames.next() => incoming,
        };
        let response = match incoming {
            Ok(Incoming::Frame(frame)) => session.answer(&frame.get()).await,
            Ok(Incoming::Bad(e)) => {
                tracing::debug!(peer = %peer, error = %e, "bad frame");
                e.response()
            }
            Ok(Incoming::Stalled) => {
                let text = format!(
                    "request incomplete after {} s; closing the connection",
                    frames.frame_timeout().as_secs_f64()
                );
                let _ = writer.send(&Response::error_frame(&text)).await;
                break Ending::StalledFrame;
            }
            Err(ending) => break ending,
        };
        if let Err(ending) = writer.send(&response).await {
            break ending;
        }
        // A request in service finishes; the next is not read once shutdown has begun.
        if shutdown.is_cancelled() {
            break Ending::Shutdown;
        }
    };
    let _ = writer.half.shutdown().await;
    ending
}
