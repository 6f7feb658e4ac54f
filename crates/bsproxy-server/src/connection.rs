//! One client's connection: a [`FrameReader`] takes frames off the stream and the [`Session`]
//! prepares each in arrival order. Requests for different resources (a bus, a tty) run at the
//! same time, up to [`MAX_IN_FLIGHT`] of them; requests for one resource keep their order; the
//! responses go out in the order the requests came \[compat\], each in a single write. The
//! reader stops reading while the limit is reached. A bad frame is answered (SPEC §3.3) and
//! skipped; a partial frame that stalls, a peer that does not read its responses, or
//! (optionally) an idle peer is cut off.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::limits::MAX_MESSAGE;
use bsproxy_proto::Response;
use bytes::BytesMut;
use tokio::io::{AsyncRead, AsyncWrite, AsyncWriteExt};
use tokio_util::sync::CancellationToken;

use futures_util::stream::{FuturesOrdered, StreamExt};

use crate::conn_life::ConnLife;
use crate::logging::{self, FRAMES_TARGET};
use crate::reader::{FrameReader, Incoming};
use crate::session::{Session, Shared, Step};

/// Requests of one connection being served at once.
pub const MAX_IN_FLIGHT: usize = 16;

type Answer = std::pin::Pin<Box<dyn std::future::Future<Output = Response> + Send>>;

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
    /// Closed to make room for another client.
    Evicted,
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
            Ending::Evicted => "evicted to make room for another client",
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
    life: Arc<ConnLife>,
    shared: Arc<Shared>,
    shutdown: CancellationToken,
) -> Ending
where
    R: AsyncRead + Unpin,
    W: AsyncWrite + Unpin,
{
    let config = shared.config();
    let peer = life.peer();
    let mut frames = FrameReader::new(
        reader,
        config.frame_timeout,
        config.idle_timeout,
        Arc::clone(&life),
    );
    let mut writer = Writer {
        half,
        buf: BytesMut::with_capacity(MAX_MESSAGE),
        timeout: config.write_timeout,
        peer,
    };
    let abandon = shared.abandon.clone();
    let mut session = Session::new(Arc::clone(&shared), Arc::clone(&life));
    // Answers under way, in request order: the first is written as soon as it is ready.
    let mut answers: FuturesOrdered<Answer> = FuturesOrdered::new();
    let ending = 'conn: loop {
        tokio::select! {
            // Answers first: a full pipeline drains before more is read.
            biased;
            _ = abandon.cancelled() => break Ending::Shutdown,
            _ = life.evicted() => {
                let text = format!(
                    "closed to make room for another client: no whole request for over {} ms",
                    crate::slots::EVICT_AFTER.as_millis()
                );
                let _ = writer.send(&Response::error_frame(&text)).await;
                break Ending::Evicted;
            }
            Some(response) = answers.next(), if !answers.is_empty() => {
                if let Err(ending) = writer.send(&response).await {
                    break ending;
                }
                continue;
            }
            _ = shutdown.cancelled(), if answers.is_empty() => break Ending::Shutdown,
            incoming = frames.next(), if answers.len() < MAX_IN_FLIGHT && !shutdown.is_cancelled() => {
                match incoming {
                    Ok(Incoming::Frame(frame)) => match session.prepare(&frame.get()) {
                        // Nothing ahead of it: out at once.
                        Step::Done(response) if answers.is_empty() => {
                            if let Err(ending) = writer.send(&response).await {
                                break ending;
                            }
                        }
                        Step::Done(response) => answers.push_back(Box::pin(async move { response })),
                        Step::Later(answer) => answers.push_back(answer),
                        Step::Open(open) => {
                            // The new handle changes how later frames decode: finish what came
                            // before, then open.
                            while let Some(response) = answers.next().await {
                                if let Err(ending) = writer.send(&response).await {
                                    break 'conn ending;
                                }
                            }
                            let response = session.open_now(open).await;
                            if let Err(ending) = writer.send(&response).await {
                                break ending;
                            }
                        }
                    },
                    Ok(Incoming::Bad(e)) => {
                        tracing::debug!(peer = %peer, error = %e, "bad frame");
                        let response = e.response();
                        answers.push_back(Box::pin(async move { response }));
                    }
                    Ok(Incoming::Stalled) => {
                        while let Some(response) = answers.next().await {
                            if let Err(ending) = writer.send(&response).await {
                                break 'conn ending;
                            }
                        }
                        let text = format!(
                            "request incomplete after {} s; closing the connection",
                            frames.frame_timeout().as_secs_f64()
                        );
                        let _ = writer.send(&Response::error_frame(&text)).await;
                        break Ending::StalledFrame;
                    }
                    Err(ending) => {
                        // Whatever is under way is still answered, then the connection ends.
                        while let Some(response) = answers.next().await {
                            if writer.send(&response).await.is_err() {
                                break;
                            }
                        }
                        break ending;
                    }
                }
            }
        }
    };
    let _ = writer.half.shutdown().await;
    ending
}
