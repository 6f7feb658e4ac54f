//! A connection's life as other tasks see it: a failsafe lease asks whether it has ended; the
//! slot table asks whether it is doing anything useful and evicts it when a client needs its
//! slot; the audit trail names it by its peer, role and certificate. The connection's own task
//! keeps it up to date.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::time::Instant;
use tokio_util::sync::{CancellationToken, WaitForCancellationFuture};

use crate::peer::role::Role;

/// What the connection has done so far.
#[derive(Debug)]
struct Progress {
    /// Whole frames (good or bad) it has sent.
    frames: u64,
    /// When the partial frame now buffered began.
    partial_since: Option<Instant>,
}

/// How long a connection may be half-way through a frame before it can be evicted: far longer
/// than a real client takes to send one (one write), far shorter than a trickle.
pub const EVICT_TRICKLING: Duration = Duration::from_millis(500);
/// How long a connection that has sent nothing at all keeps its slot against a newcomer: long
/// enough for a person at an interactive tool, or a controller loading its model.
pub const EVICT_SILENT: Duration = Duration::from_secs(30);

/// How a connection is of no use, and since when.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unproductive {
    /// Half-way through a frame: real clients send a request in one write.
    Trickling(Duration),
    /// Connected without a byte: an interactive tool, or a controller loading its model.
    Silent(Duration),
}

/// One connection, from accept to close.
#[derive(Debug)]
pub struct ConnLife {
    id: u64,
    peer: SocketAddr,
    role: Role,
    cert: Option<String>,
    since: Instant,
    progress: Mutex<Progress>,
    ended: CancellationToken,
    evicted: CancellationToken,
}

impl ConnLife {
    /// A connection from `peer` in `role` (over TLS, with the certificate `cert` names),
    /// starting now.
    pub fn new(peer: SocketAddr, role: Role, cert: Option<String>) -> Arc<ConnLife> {
        static NEXT: AtomicU64 = AtomicU64::new(1);
        Arc::new(ConnLife {
            id: NEXT.fetch_add(1, Ordering::Relaxed),
            peer,
            role,
            cert,
            since: Instant::now(),
            progress: Mutex::new(Progress {
                frames: 0,
                partial_since: None,
            }),
            ended: CancellationToken::new(),
            evicted: CancellationToken::new(),
        })
    }

    fn progress(&self) -> MutexGuard<'_, Progress> {
        self.progress.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The connection's number, unique in this daemon.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Who is connected.
    pub fn peer(&self) -> SocketAddr {
        self.peer
    }

    /// What the client may do.
    pub fn role(&self) -> Role {
        self.role
    }

    /// The client certificate over TLS (`CN=… sha256:…`), `None` on the plain listener.
    pub fn cert(&self) -> Option<&str> {
        self.cert.as_deref()
    }

    /// The first bytes of a frame arrived at `at`; the rest has not.
    pub fn partial_began(&self, at: Instant) {
        self.progress().partial_since = Some(at);
    }

    /// The bytes of a bad frame are all skipped.
    pub fn partial_cleared(&self) {
        self.progress().partial_since = None;
    }

    /// A whole frame was taken off the stream (a bad one too: it is answered).
    pub fn frame_taken(&self) {
        let mut progress = self.progress();
        progress.frames += 1;
        progress.partial_since = None;
    }

    /// How the connection has been of no use as of `now`, and for how long: half-way through
    /// a frame since its first byte, or connected without sending one. `None` for a client
    /// that has sent whole frames (as every real client does, in one write), idle or not.
    pub fn unproductive(&self, now: Instant) -> Option<Unproductive> {
        let progress = self.progress();
        match (progress.partial_since, progress.frames) {
            (Some(since), _) => Some(Unproductive::Trickling(
                now.saturating_duration_since(since),
            )),
            (None, 0) => Some(Unproductive::Silent(
                now.saturating_duration_since(self.since),
            )),
            (None, _) => None,
        }
    }

    /// Asks the connection to close, to make room for another.
    pub fn evict(&self) {
        self.evicted.cancel();
    }

    /// Resolves once the connection is evicted.
    pub fn evicted(&self) -> WaitForCancellationFuture<'_> {
        self.evicted.cancelled()
    }

    /// The connection has ended.
    pub fn end(&self) {
        self.ended.cancel();
    }

    /// Resolves once the connection has ended.
    pub fn ended(&self) -> WaitForCancellationFuture<'_> {
        self.ended.cancelled()
    }
}
