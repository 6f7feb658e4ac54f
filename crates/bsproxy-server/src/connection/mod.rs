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

    /// Puts a ready answer in line behind those under way.
    fn queue(&mut self, response: Response) {
        self.answers.push_back(Box::pin(async move { response }));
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

/// Why the serving loop stopped: the ending, whether the answers under way go out first, and
/// the frame the connection ends on (a closing `'e'` frame), if any.
struct Stop {
    ending: Ending,
    drain: bool,
    last: Option<Response>,
}

impl Stop {
    /// Stops at once: nothing more goes out.
    fn now(ending: Ending) -> Stop {
        Stop {
            ending,
            drain: false,
            last: None,
        }
    }

    /// Stops once what is under way is answered, then sends `last`.
    fn drained(ending: Ending, last: Option<Response>) -> Stop {
        Stop {
            ending,
            drain: true,
            last,
        }
    }

    /// Sends what the stop owes the peer.
    async fn finish<W: AsyncWrite + Unpin>(&self, out: &mut Out<W>) {
        let _ = match (&self.last, self.drain) {
            (last, true) => out.drain_then(last.as_ref()).await,
            (Some(last), false) => out.send(last).await,
            (None, false) => Ok(()),
        };
    }
}

/// The `'e'` frame of a connection closed for a newcomer.
fn evicted_frame() -> Response {
    Response::error_frame(&format!(
        "{} for another client: this connection sent no whole request in time (half a request \
         for {} ms, or nothing for {} s)",
        bsproxy_proto::fail::EVICTED,
        crate::peer::life::EVICT_TRICKLING.as_millis(),
        crate::peer::life::EVICT_SILENT.as_secs()
    ))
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
        peer: life.peer(),
        answers: FuturesOrdered::new(),
    };
    let mut session = Session::new(Arc::clone(&shared), Arc::clone(&life));
    let stop = serve_until_stopped(&mut frames, &mut out, &mut session, &life, &shutdown).await;
    stop.finish(&mut out).await;
    let _ = out.half.shutdown().await;
    if stop.ending.is_the_server_s() {
        frames.discard_until_closed(CLOSE_LINGER).await;
    }
    stop.ending
}

/// Reads requests and writes answers until something stops the connection.
async fn serve_until_stopped<R, W>(
    frames: &mut FrameReader<R>,
    out: &mut Out<W>,
    session: &mut Session,
    life: &ConnLife,
    shutdown: &CancellationToken,
) -> Stop
where
    R: AsyncRead + Unpin,
    W: AsyncWrite + Unpin,
{
    let abandon = session.abandoned();
    loop {
        tokio::select! {
            // Answers first: a full pipeline drains before more is read.
            biased;
            _ = abandon.cancelled() => return Stop::now(Ending::Shutdown),
            _ = life.evicted() => return Stop {
                ending: Ending::Evicted,
                drain: false,
                last: Some(evicted_frame()),
            },
            Some(response) = out.answers.next(), if !out.answers.is_empty() => {
                if let Err(ending) = out.send(&response).await {
                    return Stop::now(ending);
                }
            }
            _ = shutdown.cancelled(), if out.answers.is_empty() => return Stop::now(Ending::Shutdown),
            incoming = frames.next(), if out.answers.len() < MAX_IN_FLIGHT && !shutdown.is_cancelled() => {
                let timeout = frames.frame_timeout();
                if let Err(stop) = take(incoming, timeout, out, session).await {
                    return stop;
                }
            }
        }
    }
}

/// What came in: a request is prepared and answered in its turn, a bad frame answered, a
/// stalled one or a peer sending only refused requests cut off.
async fn take<W: AsyncWrite + Unpin>(
    incoming: Result<Incoming, Ending>,
    frame_timeout: Duration,
    out: &mut Out<W>,
    session: &mut Session,
) -> Result<(), Stop> {
    match incoming {
        Ok(Incoming::Frame(frame)) => {
            let step = session.prepare(&frame.get());
            answer(step, out, session).await.map_err(Stop::now)?;
        }
        Ok(Incoming::Bad(e)) => {
            tracing::debug!(peer = %out.peer, error = %e, "bad frame");
            out.queue(e.response());
        }
        Ok(Incoming::Stalled) => {
            let text = format!(
                "{}request incomplete after {} s",
                bsproxy_proto::fail::CUT_OFF,
                frame_timeout.as_secs_f64()
            );
            return Err(Stop::drained(
                Ending::StalledFrame,
                Some(Response::error_frame(&text)),
            ));
        }
        // Whatever is under way is still answered, then the connection ends.
        Err(ending) => return Err(Stop::drained(ending, None)),
    }
    match session.cut_off() {
        Some(text) => Err(Stop::drained(
            Ending::CutOff,
            Some(Response::error_frame(&text)),
        )),
        None => Ok(()),
    }
}

/// A prepared request's answer: out at once with nothing ahead of it, else in its turn; an
/// open waits for everything before it (the new handle changes how later frames decode).
async fn answer<W: AsyncWrite + Unpin>(
    step: Step<Response>,
    out: &mut Out<W>,
    session: &mut Session,
) -> Result<(), Ending> {
    match step {
        Step::Now(response) if out.answers.is_empty() => out.send(&response).await,
        Step::Now(response) => {
            out.queue(response);
            Ok(())
        }
        Step::Later(answer) => {
            out.answers.push_back(answer);
            Ok(())
        }
        Step::Open(open) => {
            out.drain_then(None).await?;
            let response = session.open_now(open).await;
            out.send(&response).await
        }
    }
}
