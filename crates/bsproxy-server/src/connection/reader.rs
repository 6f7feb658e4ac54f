//! The request side of a connection: a frame reader that owns the buffer, the skip count of a
//! bad frame and the deadlines, and hands out one [`Incoming`] at a time (as mini-redis's
//! `Connection::read_frame` does).

use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::limits::{MAX_MESSAGE, REQUEST_HEADER};
use bsproxy_proto::{decode_request_frame, FrameError, MsgId, RequestFrame, Tid};
use bytes::{Buf, BytesMut};
use tokio::io::{AsyncRead, AsyncReadExt};
use tokio::time::Instant;

use crate::connection::Ending;
use crate::observe::logging::{self, FRAMES_TARGET};
use crate::peer::life::ConnLife;

/// The read buffer: a partial frame (under 256 bytes) plus a full read's worth.
const BUFFER: usize = 2 * MAX_MESSAGE;
/// The most bytes discarded while a closing connection lingers.
pub const LINGER_BYTES: usize = 1 << 20;

/// A whole request frame, taken off the buffer.
#[derive(Debug)]
pub struct Frame {
    msg: MsgId,
    tid: Tid,
    bytes: BytesMut,
}

impl Frame {
    /// The frame, to decode.
    pub fn get(&self) -> RequestFrame<'_> {
        RequestFrame {
            msg: self.msg,
            tid: self.tid,
            body: self.bytes.get(REQUEST_HEADER..).unwrap_or_default(),
        }
    }
}

/// What the stream holds next.
#[derive(Debug)]
pub enum Incoming {
    /// A whole request frame.
    Frame(Frame),
    /// A frame that cannot be served; it is answered, then skipped.
    Bad(FrameError),
    /// A partial frame stalled past the frame timeout.
    Stalled,
}

/// Takes request frames off a stream.
#[derive(Debug)]
pub struct FrameReader<R> {
    stream: R,
    buf: BytesMut,
    /// Bytes of a bad frame still to be discarded as they arrive.
    skip: usize,
    /// When the partial frame now buffered began: it must complete within the frame timeout
    /// of its first byte, however slowly it trickles in.
    partial_since: Option<Instant>,
    frame_timeout: Duration,
    idle_timeout: Option<Duration>,
    /// Told of partial frames and whole ones, for the slot table's evictions.
    life: Arc<ConnLife>,
}

impl<R: AsyncRead + Unpin> FrameReader<R> {
    /// A reader over `stream`.
    pub fn new(
        stream: R,
        frame_timeout: Duration,
        idle_timeout: Option<Duration>,
        life: Arc<ConnLife>,
    ) -> Self {
        FrameReader {
            life,
            stream,
            buf: BytesMut::with_capacity(BUFFER),
            skip: 0,
            partial_since: None,
            frame_timeout,
            idle_timeout,
        }
    }

    /// The frame timeout in force.
    pub fn frame_timeout(&self) -> Duration {
        self.frame_timeout
    }

    /// Reads and discards what the peer still sends, until it closes, `within` has passed or
    /// [`LINGER_BYTES`] are gone: a server that closes with unread bytes resets the
    /// connection, and the peer may lose the answers and the reason sent just before.
    pub async fn discard_until_closed(&mut self, within: Duration) {
        let mut discarded = 0;
        let drain = async {
            while discarded < LINGER_BYTES {
                self.buf.clear();
                match self.stream.read_buf(&mut self.buf).await {
                    Ok(0) | Err(_) => return,
                    Ok(n) => discarded += n,
                }
            }
        };
        let _ = tokio::time::timeout(within, drain).await;
    }

    /// The next frame, or why the stream ended.
    pub async fn next(&mut self) -> Result<Incoming, Ending> {
        loop {
            if self.skip > 0 {
                let n = self.skip.min(self.buf.len());
                self.buf.advance(n);
                self.skip -= n;
                if self.skip == 0 {
                    self.partial_since = None;
                    self.life.partial_cleared();
                }
            }
            if self.skip == 0 {
                match decode_request_frame(&self.buf) {
                    Ok(Some(frame)) => {
                        let (msg, tid, len) = (frame.msg, frame.tid, frame.wire_len());
                        self.partial_since = None;
                        self.life.frame_taken();
                        let bytes = self.buf.split_to(len);
                        if logging::frames_enabled() {
                            tracing::trace!(target: FRAMES_TARGET, "rx {}", logging::hex(&bytes));
                        }
                        return Ok(Incoming::Frame(Frame { msg, tid, bytes }));
                    }
                    Ok(None) => {}
                    Err(e) => {
                        self.skip = e.skip();
                        self.partial_since = None;
                        self.life.frame_taken();
                        return Ok(Incoming::Bad(e));
                    }
                }
            }
            if let Err(ending) = self.fill().await {
                return match ending {
                    Ending::StalledFrame => Ok(Incoming::Stalled),
                    other => Err(other),
                };
            }
        }
    }

    /// Reads more bytes, under the frame or the idle deadline.
    async fn fill(&mut self) -> Result<(), Ending> {
        let partial = !self.buf.is_empty() || self.skip > 0;
        let deadline = if partial {
            let since = match self.partial_since {
                Some(since) => since,
                None => {
                    let now = Instant::now();
                    self.life.partial_began(now);
                    *self.partial_since.insert(now)
                }
            };
            Some(since + self.frame_timeout)
        } else {
            self.partial_since = None;
            self.idle_timeout.map(|idle| Instant::now() + idle)
        };
        self.buf.reserve(BUFFER.saturating_sub(self.buf.len()));
        let read = self.stream.read_buf(&mut self.buf);
        let result = match deadline {
            Some(deadline) => tokio::time::timeout_at(deadline, read).await.ok(),
            None => Some(read.await),
        };
        match result {
            Some(Ok(0)) => Err(Ending::PeerClosed),
            Some(Ok(_)) => Ok(()),
            // A TLS peer that closes its socket without a close_notify, between requests, has
            // closed the connection as a plain one does: most clients leave so.
            Some(Err(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof && !partial => {
                Err(Ending::PeerClosed)
            }
            Some(Err(e)) => Err(Ending::of(&e)),
            None if partial => Err(Ending::StalledFrame),
            None => Err(Ending::Idle),
        }
    }
}
