//! The server: [`run`] takes bound listeners, a configuration, the devices and a shutdown
//! token, accepts on every listener and hands each connection to the admission part's
//! [`Door`], which runs one task per connection admitted. On shutdown it stops accepting, lets
//! each connection finish the request it is serving, runs the failsafes of the leases it
//! drops, then closes every device.

use std::sync::Arc;
use std::time::Duration;

use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use crate::admission::Door;
use crate::devices::DeviceSource;
use crate::session::Shared;
use crate::settings::{Applies, Config};

/// How long shutdown waits for the requests in service (well under a unit's 15 s stop timeout).
const SHUTDOWN_GRACE: Duration = Duration::from_secs(5);
/// How long shutdown waits for device threads to close their devices.
const DEVICE_CLOSE_WAIT: Duration = Duration::from_secs(3);
/// Accept-error backoff bounds.
const BACKOFF_START: Duration = Duration::from_millis(10);
const BACKOFF_MAX: Duration = Duration::from_secs(1);

/// Descriptors the robot's devices may take: its buses and ttys, with room to spare.
const DEVICE_DESCRIPTORS: u64 = 64;
/// Descriptors the daemon takes for itself: listeners, the log, the runtime's, stdio.
const OWN_DESCRIPTORS: u64 = 64;

/// The most descriptors the daemon may hold at once with `config`: a socket per client slot,
/// per TLS handshake, per refusal under way and per metrics connection, the devices', its own,
/// and the reserve kept for the protocol's clients. Everything that holds one is bounded, so
/// below this limit no peer can make an accept fail.
pub fn descriptors_needed(config: &Config) -> u64 {
    #[cfg(feature = "tls")]
    let handshakes = if config.tls_listen.is_empty() {
        0
    } else {
        crate::admission::handshakes::IN_FLIGHT
    };
    #[cfg(not(feature = "tls"))]
    let handshakes = 0;
    let metrics = if config.metrics_listen.is_some() {
        crate::observe::metrics_http::CONNECTIONS
    } else {
        0
    };
    let sockets = config.max_clients + handshakes + crate::admission::REFUSALS_IN_FLIGHT + metrics;
    u64::try_from(sockets).unwrap_or(u64::MAX)
        + DEVICE_DESCRIPTORS
        + OWN_DESCRIPTORS
        + crate::descriptors::RESERVE
}

/// Why the server could not run.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// No listener was given.
    #[error("no listener to serve on")]
    NoListener,
}

/// Serves the plain protocol on `listeners`, with the devices of `devices`, until `shutdown`
/// is cancelled.
pub async fn run(
    listeners: Vec<TcpListener>,
    config: Config,
    devices: DeviceSource,
    shutdown: CancellationToken,
) -> Result<(), ServerError> {
    let listeners = listeners.into_iter().map(Listener::from).collect();
    run_with_reloads(
        listeners,
        Arc::new(Shared::new(config, devices)),
        shutdown,
        None,
    )
    .await
}

/// [`run`] with the state the daemon made at its start (its failsafes run, say), taking new
/// settings from `reloads` (SIGHUP) for the connections that come after.
pub async fn run_with_reloads(
    listeners: Vec<Listener>,
    shared: Arc<Shared>,
    shutdown: CancellationToken,
    reloads: Option<tokio::sync::mpsc::Receiver<Config>>,
) -> Result<(), ServerError> {
    if listeners.is_empty() {
        return Err(ServerError::NoListener);
    }
    let tracker = TaskTracker::new();
    let door = Arc::new(Door::new(
        Arc::clone(&shared),
        tracker.clone(),
        shutdown.clone(),
    ));
    for listener in listeners {
        let accept = Accept {
            listener,
            door: Arc::clone(&door),
            shutdown: shutdown.clone(),
        };
        tracker.spawn(accept.run());
    }
    if let Some(reloads) = reloads {
        tokio::spawn(apply_reloads(
            reloads,
            Arc::clone(&shared),
            shutdown.clone(),
        ));
    }
    shutdown.cancelled().await;
    tracker.close();
    finish(tracker, shared).await;
    Ok(())
}

/// Puts each reloaded configuration in force until `shutdown`, but one whose failsafe could
/// not stop its board: that one is refused whole, the settings in force staying.
async fn apply_reloads(
    mut reloads: tokio::sync::mpsc::Receiver<Config>,
    shared: Arc<Shared>,
    shutdown: CancellationToken,
) {
    loop {
        let new = tokio::select! {
            _ = shutdown.cancelled() => return,
            new = reloads.recv() => new,
        };
        let Some(new) = new else { return };
        let unusable = new.unusable_failsafes(&shared.devices);
        if !unusable.is_empty() {
            tracing::error!(
                "reload refused, the settings in force stay: {}",
                unusable.into_values().collect::<Vec<_>>().join("; ")
            );
            continue;
        }
        report_reload(&shared.reload(new));
    }
}

/// A stopping daemon's last steps: the requests in service finish (a connection stuck past
/// the grace is left behind), each failsafe whose controller just went runs its action, and
/// the devices close.
async fn finish(tracker: TaskTracker, shared: Arc<Shared>) {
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
}

/// Says what a reload changed: for new connections, or only at a restart.
fn report_reload(changed: &[(String, Applies)]) {
    let keys = |applies: Applies| {
        changed
            .iter()
            .filter(|(_, a)| *a == applies)
            .map(|(k, _)| k.as_str())
            .collect::<Vec<_>>()
    };
    let (now, later) = (keys(Applies::Reload), keys(Applies::Restart));
    if now.is_empty() && later.is_empty() {
        tracing::info!("settings reloaded: nothing changed");
    }
    if !now.is_empty() {
        tracing::info!("settings reloaded for new connections: {}", now.join(", "));
    }
    if !later.is_empty() {
        tracing::warn!("{} change only at a restart", later.join(", "));
    }
}

/// A bound listener, and how its clients speak.
pub enum Listener {
    /// The 2007 protocol in the clear; the role comes from the peer's address.
    Plain(TcpListener),
    /// The same inside TLS, every client with a certificate from the CA; the role comes from
    /// the certificate.
    #[cfg(feature = "tls")]
    Tls(TcpListener, tokio_rustls::TlsAcceptor),
}

impl std::fmt::Debug for Listener {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Listener::Plain(l) => write!(f, "Plain({:?})", l.local_addr()),
            #[cfg(feature = "tls")]
            Listener::Tls(l, _) => write!(f, "Tls({:?})", l.local_addr()),
        }
    }
}

impl From<TcpListener> for Listener {
    fn from(listener: TcpListener) -> Listener {
        Listener::Plain(listener)
    }
}

impl Listener {
    fn socket(&self) -> &TcpListener {
        match self {
            Listener::Plain(l) => l,
            #[cfg(feature = "tls")]
            Listener::Tls(l, _) => l,
        }
    }
}

struct Accept {
    listener: Listener,
    door: Arc<Door>,
    shutdown: CancellationToken,
}

impl Accept {
    async fn run(self) {
        let mut backoff = BACKOFF_START;
        loop {
            let accepted = tokio::select! {
                _ = self.shutdown.cancelled() => return,
                accepted = self.listener.socket().accept() => accepted,
            };
            match accepted {
                Ok((stream, peer)) => {
                    backoff = BACKOFF_START;
                    match &self.listener {
                        Listener::Plain(_) => self.door.admit_plain(stream, peer),
                        #[cfg(feature = "tls")]
                        Listener::Tls(_, acceptor) => {
                            self.door.admit_tls(acceptor.clone(), stream, peer);
                            // The handshake just spawned reads its ClientHello before the next
                            // accept: under a flood of stalled handshakes from its address,
                            // that is what keeps its place.
                            tokio::task::yield_now().await;
                        }
                    }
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
