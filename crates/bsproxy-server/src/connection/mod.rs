//! One client's connection: a [`FrameReader`] takes frames off the stream and the [`Session`]
//! prepares each in arrival order. Requests for different resources (a bus, a tty) run at the
//! same time, up to [`MAX_IN_FLIGHT`] of them; requests for one resource keep their order; the
//! responses go out in the order the requests came \[compat\], each in a single write. The
//! reader stops reading while the limit is reached. A bad frame is answered (protocol.md §3.3) and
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

use crate::observe::logging::{self, FRAMES_TARGET};
use crate::peer::life::ConnLife;
use crate::session::{Session, Shared, Step};
use crate::settings::values::Secs;
use reader::{FrameReader, Incoming};

pub mod reader;

pub use crate::session::MAX_IN_FLIGHT;

/// How long a connection the server closes keeps reading (and discarding) what the peer
/// still sends, so that the peer receives the last answers and the reason.
pub const CLOSE_LINGER: Duration = Duration::from_secs(1);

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
    /// Cut off for the refused requests it kept sending.
    CutOff,
    /// The socket failed otherwise.
    Error,
}

impl Ending {
    /// Whether the server chose to end it (for the connection's own doing, or another's),
    /// rather than the peer, the link or the daemon's end.
    pub fn is_the_server_s(self) -> bool {
        matches!(
            self,
            Ending::StalledFrame | Ending::Idle | Ending::Evicted | Ending::CutOff
        )
    }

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
            Ending::CutOff => "cut off: it kept sending refused requests",
            Ending::Error => "the connection failed",
        })
    }
}

/// The write half, and the answers under way in request order.
struct Out<W> {
    half: W,
    buf: BytesMut,
    timeout: Duration,
    peer: SocketAddr,
    /// Answers under way, in request order: the first is written as soon as it is ready.
    answers: FuturesOrdered<Answer>,
}

impl<W: AsyncWrite + Unpin> Out<W> {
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

    /// Answers everything under way, in order, then sends `last` (an open's answer, a
    /// closing `'e'` frame) if there is one.
    async fn drain_then(&mut self, last: Option<&Response>) -> Result<(), Ending> {
        while let Some(response) = self.answers.next().await {
            self.send(&response).await?;
        }
        match last {
            Some(response) => self.send(response).await,
            None => Ok(()),
        }
    }
}

/// Serves a connection until it ends: requests from `reader`, responses to `half` (the two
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
        config.frame_timeout.get(),
        config.idle_timeout.map(Secs::get),
        Arc::clone(&life),
    );
    let mut out = Out {
        half,
        buf: BytesMut::with_capacity(MAX_MESSAGE),
        timeout: config.write_timeout.get(),
        peer,
        answers: FuturesOrdered::new(),
    };
    let abandon = shared.abandon.clone();
    let mut session = Session::new(Arc::clone(&shared), Arc::clone(&life));
    let ending = loop {
        tokio::select! {
            // Answers first: a full pipeline drains before more is read.
            biased;
            _ = abandon.cancelled() => break Ending::Shutdown,
            _ = life.evicted() => {
                let text = format!(
                    "{} for another client: this connection sent no whole request in time \
                     (half a request for {} ms, or nothing for {} s)",
                    bsproxy_proto::fail::EVICTED,
                    crate::peer::life::EVICT_TRICKLING.as_millis(),
                    crate::peer::life::EVICT_SILENT.as_secs()
                );
                let _ = out.send(&Response::error_frame(&text)).await;
                break Ending::Evicted;
            }
            Some(response) = out.answers.next(), if !out.answers.is_empty() => {
                if let Err(ending) = out.send(&response).await {
                    break ending;
                }
                continue;
            }
            _ = shutdown.cancelled(), if out.answers.is_empty() => break Ending::Shutdown,
            incoming = frames.next(), if out.answers.len() < MAX_IN_FLIGHT && !shutdown.is_cancelled() => {
                let sent = match incoming {
                    Ok(Incoming::Frame(frame)) => match session.prepare(&frame.get()) {
                        // Nothing ahead of it: out at once.
                        Step::Now(response) if out.answers.is_empty() => out.send(&response).await,
                        Step::Now(response) => {
                            out.answers.push_back(Box::pin(async move { response }));
                            Ok(())
                        }
                        Step::Later(answer) => {
                            out.answers.push_back(answer);
                            Ok(())
                        }
                        Step::Open(open) => {
                            // The new handle changes how later frames decode: finish what came
                            // before, then open.
                            match out.drain_then(None).await {
                                Ok(()) => {
                                    let response = session.open_now(open).await;
                                    out.send(&response).await
                                }
                                Err(ending) => Err(ending),
                            }
                        }
                    },
                    Ok(Incoming::Bad(e)) => {
                        tracing::debug!(peer = %peer, error = %e, "bad frame");
                        let response = e.response();
                        out.answers.push_back(Box::pin(async move { response }));
                        Ok(())
                    }
                    Ok(Incoming::Stalled) => {
                        let text = format!(
                            "{}request incomplete after {} s",
                            bsproxy_proto::fail::CUT_OFF,
                            frames.frame_timeout().as_secs_f64()
                        );
                        let _ = out.drain_then(Some(&Response::error_frame(&text))).await;
                        break Ending::StalledFrame;
                    }
                    Err(ending) => {
                        // Whatever is under way is still answered, then the connection ends.
                        let _ = out.drain_then(None).await;
                        break ending;
                    }
                };
                if let Err(ending) = sent {
                    break ending;
                }
                if let Some(text) = session.cut_off() {
                    let _ = out.drain_then(Some(&Response::error_frame(&text))).await;
                    break Ending::CutOff;
                }
            }
        }
    };
    let _ = out.half.shutdown().await;
    if ending.is_the_server_s() {
        frames.discard_until_closed(CLOSE_LINGER).await;
    }
    ending
}
