//! The server: [`run`] takes bound listeners, a configuration and a shutdown token, accepts on
//! every listener, keeps the client limit, and runs one task per connection. On shutdown it
//! stops accepting, lets each connection finish the request it is serving, then closes every
//! device.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::Response;
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use crate::config::Config;
use crate::conn_life::ConnLife;
use crate::connection;
use crate::logging::AUDIT_TARGET;
use crate::role::Role;
use crate::session::Shared;
use crate::slots::{Full, NoSlot, Slot, Slots};

/// How long a turned-away client gets to take its error frame.
const REFUSAL_WRITE: Duration = Duration::from_secs(1);
/// Clients being turned away, or waiting for an eviction, at once; past this they are just
/// closed.
const REFUSALS_IN_FLIGHT: usize = 64;
/// How long shutdown waits for the requests in service (well under a unit's 15 s stop timeout).
const SHUTDOWN_GRACE: Duration = Duration::from_secs(5);
/// How long shutdown waits for device threads to close their devices.
const DEVICE_CLOSE_WAIT: Duration = Duration::from_secs(3);
/// Accept-error backoff bounds.
const BACKOFF_START: Duration = Duration::from_millis(10);
const BACKOFF_MAX: Duration = Duration::from_secs(1);

/// Why the server could not run.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// No listener was given.
    #[error("no listener to serve on")]
    NoListener,
}

/// Serves on `listeners` until `shutdown` is cancelled.
pub async fn run(
    listeners: Vec<TcpListener>,
    config: Config,
    shutdown: CancellationToken,
) -> Result<(), ServerError> {
    run_with_reloads(listeners, config, shutdown, None).await
}

/// [`run`], taking new settings from `reloads` (SIGHUP) for the connections that come after.
pub async fn run_with_reloads(
    listeners: Vec<TcpListener>,
    config: Config,
    shutdown: CancellationToken,
    reloads: Option<tokio::sync::mpsc::Receiver<Config>>,
) -> Result<(), ServerError> {
    if listeners.is_empty() {
        return Err(ServerError::NoListener);
    }
    let shared = Arc::new(Shared::new(config));
    let slots = Arc::new(Slots::default());
    let refusals = Arc::new(Semaphore::new(REFUSALS_IN_FLIGHT));
    let tracker = TaskTracker::new();
    let door = Arc::new(Door {
        shared: Arc::clone(&shared),
        slots,
        refusals,
        tracker: tracker.clone(),
        shutdown: shutdown.clone(),
    });
    for listener in listeners {
        let accept = Accept {
            listener,
            door: Arc::clone(&door),
            shutdown: shutdown.clone(),
        };
        tracker.spawn(accept.run());
    }
    if let Some(mut reloads) = reloads {
        let shared = Arc::clone(&shared);
        let shutdown = shutdown.clone();
        tokio::spawn(async move {
            loop {
                let new = tokio::select! {
                    _ = shutdown.cancelled() => return,
                    new = reloads.recv() => new,
                };
                let Some(new) = new else { return };
                let changed = shared.reload(new);
                if changed.is_empty() {
                    tracing::info!("settings reloaded: nothing changed");
                } else {
                    tracing::info!(
                        "settings reloaded for new connections: {}",
                        changed.join(", ")
                    );
                }
            }
        });
    }
    shutdown.cancelled().await;
    tracker.close();
    // Requests in service finish; a connection stuck past the grace is left behind.
    if tokio::time::timeout(SHUTDOWN_GRACE, tracker.wait())
        .await
        .is_err()
    {
        tracing::warn!(
            "connections still busy after {} s; dropping what they wait for",
            SHUTDOWN_GRACE.as_secs()
        );
        shared.abandon.cancel();
        let _ = tokio::time::timeout(DEVICE_CLOSE_WAIT, tracker.wait()).await;
    }
    // Each failsafe whose controller just went runs its action before the devices close.
    shared.tasks.close();
    if tokio::time::timeout(DEVICE_CLOSE_WAIT, shared.tasks.wait())
        .await
        .is_err()
    {
        tracing::warn!("a failsafe action did not finish in time");
    }
    tracing::info!("all connections closed; closing devices");
    let closed = tokio::task::spawn_blocking(move || shared.registry.join_all(DEVICE_CLOSE_WAIT))
        .await
        .unwrap_or(false);
    if !closed {
        tracing::warn!("a device did not close in time (stalled); exiting anyway");
    }
    Ok(())
}

struct Accept {
    listener: TcpListener,
    door: Arc<Door>,
    shutdown: CancellationToken,
}

/// What admits a connection: the access list, the slots, the refusals.
struct Door {
    shared: Arc<Shared>,
    slots: Arc<Slots>,
    /// Connections waiting for an eviction, or being told why they are refused.
    refusals: Arc<Semaphore>,
    tracker: TaskTracker,
    shutdown: CancellationToken,
}

impl Accept {
    async fn run(self) {
        let mut backoff = BACKOFF_START;
        loop {
            let accepted = tokio::select! {
                _ = self.shutdown.cancelled() => return,
                accepted = self.listener.accept() => accepted,
            };
            match accepted {
                Ok((stream, peer)) => {
                    backoff = BACKOFF_START;
                    self.door.admit(stream, peer);
                }
                Err(e) => {
                    // Out of file descriptors and the like: wait, then try again.
                    tracing::warn!(error = %e, "accept failed; retrying in {} ms", backoff.as_millis());
                    tokio::select! {
                        _ = self.shutdown.cancelled() => return,
                        _ = tokio::time::sleep(backoff) => {}
                    }
                    backoff = (backoff * 2).min(BACKOFF_MAX);
                }
            }
        }
    }
}

impl Door {
    fn admit(self: &Arc<Self>, stream: TcpStream, peer: SocketAddr) {
        let config = self.shared.config();
        if !config.allow_from.permits(peer.ip()) {
            tracing::info!(target: AUDIT_TARGET, %peer, "refused: not in --allow-from");
            let text = format!(
                "this address ({}) may not connect (--allow-from)",
                peer.ip()
            );
            self.turn_away(stream, text);
            return;
        }
        let role = config.control_from.role(peer.ip());
        match self.take_slot(peer, role) {
            Ok((life, slot)) => self.serve(stream, life, slot),
            Err(NoSlot {
                retry_in: Some(wait),
                ..
            }) => {
                // A connection of no use is about to be evictable: wait for it rather than
                // turn a controller away in the instant before.
                let Ok(permit) = Arc::clone(&self.refusals).try_acquire_owned() else {
                    return;
                };
                let door = Arc::clone(self);
                self.tracker.spawn(async move {
                    tokio::select! {
                        _ = door.shutdown.cancelled() => return,
                        _ = tokio::time::sleep(wait) => {}
                    }
                    match door.take_slot(peer, role) {
                        Ok((life, slot)) => door.serve(stream, life, slot),
                        Err(no) => door.refuse(stream, peer, role, &no.full).await,
                    }
                    drop(permit);
                });
            }
            Err(no) => {
                let Ok(permit) = Arc::clone(&self.refusals).try_acquire_owned() else {
                    return;
                };
                let door = Arc::clone(self);
                self.tracker.spawn(async move {
                    door.refuse(stream, peer, role, &no.full).await;
                    drop(permit);
                });
            }
        }
    }

    /// A slot for a new connection, evicting what must go (logged).
    fn take_slot(&self, peer: SocketAddr, role: Role) -> Result<(Arc<ConnLife>, Slot), NoSlot> {
        let life = ConnLife::new(peer, role);
        let (slot, evictions) = self.slots.admit(&life, self.shared.config().limits())?;
        for evicted in evictions {
            tracing::info!(
                target: AUDIT_TARGET,
                peer = %evicted.victim.peer(),
                for_peer = %peer,
                "evicting: no whole request for {} ms",
                evicted.unproductive.as_millis()
            );
        }
        Ok((life, slot))
    }

    fn serve(&self, stream: TcpStream, life: Arc<ConnLife>, slot: Slot) {
        let shared = Arc::clone(&self.shared);
        let shutdown = self.shutdown.clone();
        self.tracker.spawn(async move {
            let (peer, role) = (life.peer(), life.role());
            tracing::info!(target: AUDIT_TARGET, %peer, %role, "connected");
            // Responses are small and latency matters: no Nagle delay.
            let _ = stream.set_nodelay(true);
            keepalive(&stream);
            let (reader, writer) = stream.into_split();
            let ending = connection::serve(reader, writer, life, shared, shutdown).await;
            tracing::info!(target: AUDIT_TARGET, %peer, "disconnected: {ending}");
            drop(slot);
        });
    }

    async fn refuse(&self, stream: TcpStream, peer: SocketAddr, role: Role, full: &Full) {
        tracing::info!(target: AUDIT_TARGET, %peer, %role, "refused: {full}");
        refuse(stream, &full.to_string()).await;
    }

    /// Answers a connection that will not be served with an `'e'` frame saying why (SPEC §1),
    /// then closes it; past a few at once they are just closed.
    fn turn_away(&self, stream: TcpStream, text: String) {
        let Ok(permit) = Arc::clone(&self.refusals).try_acquire_owned() else {
            return;
        };
        self.tracker.spawn(async move {
            refuse(stream, &text).await;
            drop(permit);
        });
    }
}

/// Sends the `'e'` frame and closes.
async fn refuse(mut stream: TcpStream, text: &str) {
    let mut buf = Vec::new();
    if Response::error_frame(text).encode(&mut buf).is_ok() {
        let _ = tokio::time::timeout(REFUSAL_WRITE, stream.write_all(&buf)).await;
    }
    let _ = stream.shutdown().await;
}

/// TCP keepalive, so a client that vanished (power cut, cable pulled) gives its slot back in
/// about 25 s instead of never.
fn keepalive(stream: &TcpStream) {
    let probe = socket2::TcpKeepalive::new()
        .with_time(Duration::from_secs(10))
        .with_interval(Duration::from_secs(5))
        .with_retries(3);
    if let Err(e) = socket2::SockRef::from(stream).set_tcp_keepalive(&probe) {
        tracing::debug!(error = %e, "cannot turn TCP keepalive on");
    }
}
