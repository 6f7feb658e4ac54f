//! Our own door in front of the Foxglove SDK's WebSocket server, which does not bound what a
//! viewer may do (its accept loop ends at the first `EMFILE`, a connection that never sends
//! its upgrade is kept for ever, and a 15 MiB message is buffered whole). The SDK's server
//! listens on loopback behind it; viewers reach it only through here:
//!
//! - the accept loop survives `EMFILE`/`ENFILE` (a descriptor held in reserve is let go to
//!   accept and close the newcomer) and serves again once descriptors free;
//! - a connection must complete its upgrade (and TLS, for `wss://`) within
//!   [`HANDSHAKE_DEADLINE`], and at most [`WAITING`] wait at once: a newcomer past that takes
//!   the place of the one waiting longest, as a real viewer sends its request at once;
//! - the request is checked ([`request`]: a WebSocket upgrade, a subprotocol the server
//!   speaks, an allowed `Origin`), viewers are capped (`max-viewers`), and each refusal is an
//!   HTTP answer that says why; a plain GET of `/khr2hv.urdf` is answered with the robot's
//!   URDF, for the 3D panel's URDF layer;
//! - what a viewer sends goes through [`frames`]: a message past [`MESSAGE_CAP`] closes it
//!   before a byte of it is held. What the server sends is copied as it comes.

pub mod frames;
mod quiet;
pub mod request;
pub mod tls;

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncWrite, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;
use tokio_rustls::TlsAcceptor;
use tokio_util::sync::CancellationToken;

pub use request::{Origins, Refusal};

/// How long a connection has for its TLS handshake and upgrade request.
pub const HANDSHAKE_DEADLINE: Duration = Duration::from_secs(5);
/// Connections waiting for their upgrade at once.
pub const WAITING: usize = 64;
/// The longest message a viewer may send: a subscription to every channel is a few KiB.
pub const MESSAGE_CAP: usize = 64 << 10;
/// How long an accept waits after running out of descriptors.
const OUT_OF_DESCRIPTORS_PAUSE: Duration = Duration::from_millis(50);

/// Who may come in, and how many.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Policy {
    /// Viewers connected at once.
    pub max_viewers: usize,
    /// The origins of browser pages allowed.
    pub origins: Origins,
}

/// The connections waiting for their upgrade, oldest first.
#[derive(Debug, Default)]
struct Waiting {
    queue: Mutex<VecDeque<(u64, CancellationToken)>>,
    next: std::sync::atomic::AtomicU64,
}

/// A connection's place among those waiting; given back when dropped.
struct Place<'a> {
    waiting: &'a Waiting,
    id: u64,
    dropped: CancellationToken,
}

impl Waiting {
    /// A place for a newcomer, taking the oldest's past [`WAITING`].
    fn enter(&self) -> Place<'_> {
        let id = self.next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dropped = CancellationToken::new();
        let mut queue = self.queue.lock().unwrap_or_else(PoisonError::into_inner);
        if queue.len() >= WAITING {
            if let Some((_, oldest)) = queue.pop_front() {
                oldest.cancel();
            }
        }
        queue.push_back((id, dropped.clone()));
        Place {
            waiting: self,
            id,
            dropped,
        }
    }
}

impl Drop for Place<'_> {
    fn drop(&mut self) {
        let mut queue = self
            .waiting
            .queue
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        queue.retain(|(id, _)| *id != self.id);
    }
}

/// The door's state, shared by its connections.
struct Door {
    inner: SocketAddr,
    policy: Policy,
    tls: Option<TlsAcceptor>,
    viewers: Arc<Semaphore>,
    waiting: Waiting,
    quiet: quiet::Quiet,
    urdf: String,
    stop: CancellationToken,
}

/// Serves viewers on `listener` into the SDK's server at `inner` until `stop`.
pub async fn serve(
    listener: TcpListener,
    inner: SocketAddr,
    policy: Policy,
    tls: Option<TlsAcceptor>,
    stop: CancellationToken,
) {
    let door = Arc::new(Door {
        inner,
        viewers: Arc::new(Semaphore::new(policy.max_viewers)),
        policy,
        tls,
        waiting: Waiting::default(),
        quiet: quiet::Quiet::default(),
        urdf: bsproxy_client::proto::khr2::urdf::urdf(),
        stop: stop.clone(),
    });
    let mut reserve = spare();
    loop {
        let accepted = tokio::select! {
            () = stop.cancelled() => return,
            accepted = listener.accept() => accepted,
        };
        match accepted {
            Ok((stream, peer)) => {
                let door = Arc::clone(&door);
                tokio::spawn(async move { door.admit(stream, peer).await });
                // The connection just spawned reads its request before the next accept.
                tokio::task::yield_now().await;
            }
            Err(e) if out_of_descriptors(&e) => {
                // Let the reserve go, take the newcomer off the queue and close it, take the
                // reserve back: the listener keeps its backlog moving, and serves again as
                // soon as descriptors free.
                drop(reserve.take());
                if let Ok((stream, _)) = listener.accept().await {
                    drop(stream);
                }
                reserve = spare();
                if let Some(more) = door.quiet.may_say("descriptors") {
                    tracing::warn!("out of file descriptors: a viewer was turned away{more}");
                }
                tokio::time::sleep(OUT_OF_DESCRIPTORS_PAUSE).await;
            }
            Err(e) => {
                tracing::warn!("accept failed: {e}");
                tokio::time::sleep(OUT_OF_DESCRIPTORS_PAUSE).await;
            }
        }
    }
}

/// A descriptor held for the moment the process runs out.
fn spare() -> Option<std::fs::File> {
    std::fs::File::open("/dev/null").ok()
}

fn out_of_descriptors(e: &std::io::Error) -> bool {
    matches!(e.raw_os_error(), Some(libc::EMFILE | libc::ENFILE))
}

impl Door {
    async fn admit(self: Arc<Self>, stream: TcpStream, peer: SocketAddr) {
        let _ = stream.set_nodelay(true);
        let place = self.waiting.enter();
        match self.tls.clone() {
            Some(acceptor) => {
                let handshake = tokio::time::timeout(HANDSHAKE_DEADLINE, acceptor.accept(stream));
                let tls = tokio::select! {
                    () = place.dropped.cancelled() => return,
                    tls = handshake => tls,
                };
                match tls {
                    Ok(Ok(tls)) => self.upgrade(tls, peer, place).await,
                    Ok(Err(e)) => tracing::debug!(%peer, "TLS handshake failed: {e}"),
                    Err(_) => tracing::debug!(%peer, "no TLS handshake in time"),
                }
            }
            None => self.upgrade(stream, peer, place).await,
        }
    }

    /// The upgrade request, checked, then the viewer served.
    async fn upgrade<S>(&self, mut stream: S, peer: SocketAddr, place: Place<'_>)
    where
        S: AsyncRead + AsyncWrite + Unpin,
    {
        let read = tokio::time::timeout(HANDSHAKE_DEADLINE, request::read(&mut stream));
        let request = tokio::select! {
            () = place.dropped.cancelled() => return,
            read = read => read,
        };
        drop(place);
        let request = match request {
            Ok(Ok(Some(request))) => request,
            Ok(Ok(None)) => return,
            Ok(Err(refusal)) => return self.refuse(&mut stream, peer, &refusal).await,
            Err(_) => return tracing::debug!(%peer, "no upgrade request in time"),
        };
        if !self.policy.origins.allow(request.origin.as_deref()) {
            let origin = request.origin.unwrap_or_default();
            return self
                .refuse(&mut stream, peer, &Refusal::Origin(origin))
                .await;
        }
        if request.wants == request::Wants::Urdf {
            let answer = request::urdf_response(&self.urdf, request.origin.as_deref());
            let sent = stream.write_all(answer.as_bytes());
            let _ = tokio::time::timeout(HANDSHAKE_DEADLINE, sent).await;
            let _ = stream.shutdown().await;
            return;
        }
        let Ok(_viewer) = Arc::clone(&self.viewers).try_acquire_owned() else {
            let full = Refusal::Full(self.policy.max_viewers);
            return self.refuse(&mut stream, peer, &full).await;
        };
        if let Err(e) = self.pass(stream, request).await {
            tracing::info!(%peer, "viewer closed: {e}");
        }
    }

    /// Answers a refused request with why, and closes it.
    async fn refuse(
        &self,
        stream: &mut (impl AsyncWrite + Unpin),
        peer: SocketAddr,
        refusal: &Refusal,
    ) {
        if let Some(more) = self.quiet.may_say(refusal.kind()) {
            tracing::info!(%peer, "viewer refused: {refusal}{more}");
        }
        let response = refusal.response();
        let answer = stream.write_all(response.as_bytes());
        let _ = tokio::time::timeout(HANDSHAKE_DEADLINE, answer).await;
        let _ = stream.shutdown().await;
    }

    /// Passes a viewer's traffic to the server and back until either side ends.
    async fn pass<S>(&self, stream: S, request: request::Request) -> Result<(), frames::FrameError>
    where
        S: AsyncRead + AsyncWrite + Unpin,
    {
        let mut server = TcpStream::connect(self.inner).await?;
        let _ = server.set_nodelay(true);
        server.write_all(&request.head).await?;
        let (mut from_server, mut to_server) = server.split();
        let (mut from_viewer, mut to_viewer) = tokio::io::split(stream);
        let up = frames::pass(&mut from_viewer, &mut to_server, request.after, MESSAGE_CAP);
        let down = tokio::io::copy(&mut from_server, &mut to_viewer);
        tokio::select! {
            () = self.stop.cancelled() => Ok(()),
            up = up => up,
            down = down => down.map(|_| ()).map_err(Into::into),
        }
    }
}
