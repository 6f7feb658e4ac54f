//! Admission: what happens between accept and serving. `--allow-from` first; on the TLS
//! listener the handshake (a client certificate from the CA, bounded in time and number); the
//! client's role (by address, or by certificate); then a slot, evicting a connection of no use
//! if every slot is taken. A refused client gets an `'e'` frame saying why.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::Response;
use tokio::io::{AsyncRead, AsyncWrite, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::Semaphore;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

#[cfg(feature = "tls")]
pub mod handshakes;
pub mod slots;
#[cfg(feature = "tls")]
pub mod tls;

use crate::connection;
use crate::observe::audit;
use crate::observe::metrics::{self, Refusal};
use crate::peer::life::ConnLife;
#[cfg(feature = "tls")]
use crate::peer::pending::Pending;
use crate::peer::role::Role;
use crate::session::Shared;
use crate::settings::Config;
use slots::{Full, NoSlot, Slot, Slots};

/// The acceptor of the TLS listeners the configuration asks for, its certificate, key and
/// client CA read and parsed: none without `tls-listen`, else what stops it (a missing file, a
/// bad certificate). A start binds with it; `--check` asks it the same question.
#[cfg(feature = "tls")]
pub fn tls_acceptor(config: &Config) -> Result<Option<tokio_rustls::TlsAcceptor>, String> {
    let Some(files) = config.tls_files().map_err(|e| e.to_string())? else {
        return Ok(None);
    };
    tls::acceptor(&files).map(Some).map_err(|e| e.to_string())
}

/// Without the `tls` feature, a TLS listener asked for is an error, not a silent omission.
#[cfg(not(feature = "tls"))]
pub fn tls_acceptor(config: &Config) -> Result<Option<std::convert::Infallible>, String> {
    if config.tls_listen.is_empty() {
        return Ok(None);
    }
    Err(
        "tls-listen is set, but this bsproxy was built without TLS: build it with \
         `cargo build --release -p bsproxy-server --features tls`"
            .into(),
    )
}

/// How long a turned-away client gets to take its error frame.
const REFUSAL_WRITE: Duration = Duration::from_secs(1);
/// Clients being turned away, or waiting for an eviction, at once; past this they are just
/// closed.
pub const REFUSALS_IN_FLIGHT: usize = 64;

/// A client's byte stream, TCP or TLS over TCP, and its two halves to serve it by.
trait Stream: AsyncWrite + Send + Unpin + 'static {
    type Reader: AsyncRead + Send + Unpin + 'static;
    type Writer: AsyncWrite + Send + Unpin + 'static;
    fn halves(self) -> (Self::Reader, Self::Writer);
}

impl Stream for TcpStream {
    type Reader = tokio::net::tcp::OwnedReadHalf;
    type Writer = tokio::net::tcp::OwnedWriteHalf;
    fn halves(self) -> (Self::Reader, Self::Writer) {
        self.into_split()
    }
}

#[cfg(feature = "tls")]
impl Stream for tokio_rustls::server::TlsStream<TcpStream> {
    type Reader = tokio::io::ReadHalf<Self>;
    type Writer = tokio::io::WriteHalf<Self>;
    fn halves(self) -> (Self::Reader, Self::Writer) {
        tokio::io::split(self)
    }
}

/// What admits a connection: the access list, the roles, the slots, the refusals.
#[derive(Debug)]
pub struct Door {
    shared: Arc<Shared>,
    slots: Arc<Slots>,
    /// Connections waiting for an eviction, or being told why they are refused.
    refusals: Arc<Semaphore>,
    #[cfg(feature = "tls")]
    handshakes: Arc<Pending>,
    tracker: TaskTracker,
    shutdown: CancellationToken,
}

impl Door {
    /// The door of a server: its tasks are tracked by `tracker`.
    pub fn new(shared: Arc<Shared>, tracker: TaskTracker, shutdown: CancellationToken) -> Door {
        Door {
            shared,
            slots: Arc::new(Slots::default()),
            refusals: Arc::new(Semaphore::new(REFUSALS_IN_FLIGHT)),
            #[cfg(feature = "tls")]
            handshakes: Arc::new(handshakes::pending()),
            tracker,
            shutdown,
        }
    }

    /// The stream, if `peer` may connect at all; if not, it is told so and closed.
    fn allowed(&self, config: &Config, stream: TcpStream, peer: SocketAddr) -> Option<TcpStream> {
        if config.allow_from.permits(peer.ip()) {
            return Some(stream);
        }
        audit::refused(peer, &"not in --allow-from");
        metrics::get().refused(Refusal::AllowFrom);
        let text = format!(
            "{} ({}) may not connect (--allow-from)",
            bsproxy_proto::fail::NOT_ALLOWED,
            peer.ip()
        );
        self.turn_away(stream, text);
        None
    }

    /// A client of the plain listener: its role by its address.
    pub fn admit_plain(self: &Arc<Self>, stream: TcpStream, peer: SocketAddr) {
        // One snapshot for both decisions, so a reload between them cannot split them.
        let config = self.shared.config();
        let Some(stream) = self.allowed(&config, stream, peer) else {
            return;
        };
        tune(&stream);
        let role = config.control_from.role(peer.ip());
        self.admit(stream, peer, role, None);
    }

    /// A client of the TLS listener: the handshake, then its role by its certificate.
    #[cfg(feature = "tls")]
    pub fn admit_tls(
        self: &Arc<Self>,
        acceptor: tokio_rustls::TlsAcceptor,
        stream: TcpStream,
        peer: SocketAddr,
    ) {
        let Some(stream) = self.allowed(&self.shared.config(), stream, peer) else {
            return;
        };
        let place = match self.handshakes.begin(peer.ip()) {
            Ok(place) => place,
            Err(busy) => {
                audit::refused(peer, &format_args!("TLS handshakes: {busy}"));
                metrics::get().refused(Refusal::TlsHandshake);
                return;
            }
        };
        tune(&stream);
        let door = Arc::clone(self);
        self.tracker.spawn(async move {
            let handshake = handshakes::run(acceptor, stream, &place);
            let tls = tokio::select! {
                _ = door.shutdown.cancelled() => return,
                _ = place.dropped.cancelled() => {
                    audit::refused(peer, &"TLS handshake stalled; dropped for a newcomer");
                    metrics::get().refused(Refusal::TlsHandshake);
                    return;
                }
                done = handshake => done,
            };
            drop(place);
            let tls = match tls {
                Ok(tls) => tls,
                Err(e) => {
                    audit::refused(peer, &format_args!("TLS handshake {e}"));
                    metrics::get().refused(Refusal::TlsHandshake);
                    return;
                }
            };
            // The verifier let no client without a certificate from the CA through.
            let Some(who) = tls::identity(tls.get_ref().1) else {
                audit::refused(peer, &"no client certificate");
                return;
            };
            let role = door.shared.config().tls_control.role(&who);
            door.admit(tls, peer, role, Some(who.to_string()));
        });
    }

    /// A slot for a client, now or once a connection of no use has been so long enough to
    /// be evicted; else the refusal.
    fn admit(
        self: &Arc<Self>,
        stream: impl Stream,
        peer: SocketAddr,
        role: Role,
        cert: Option<String>,
    ) {
        match self.take_slot(peer, role, &cert) {
            Ok((life, slot)) => self.serve(stream, life, slot),
            Err(no) => {
                let Ok(permit) = Arc::clone(&self.refusals).try_acquire_owned() else {
                    return;
                };
                let door = Arc::clone(self);
                self.tracker.spawn(async move {
                    let mut no = no;
                    // Only a trickler about to be evictable is worth the wait.
                    if let Some(wait) = no
                        .retry_in
                        .filter(|w| *w <= crate::peer::life::EVICT_TRICKLING)
                    {
                        // A connection of no use is about to be evictable: wait for it rather
                        // than turn a client away in the instant before.
                        tokio::select! {
                            _ = door.shutdown.cancelled() => return,
                            _ = tokio::time::sleep(wait) => {}
                        }
                        match door.take_slot(peer, role, &cert) {
                            Ok((life, slot)) => {
                                drop(permit);
                                door.serve(stream, life, slot);
                                return;
                            }
                            Err(again) => no = again,
                        }
                    }
                    audit::refused(peer, &format_args!("{role}: {}", no.full));
                    metrics::get().refused(match no.full {
                        Full::Clients { .. } => Refusal::Full,
                        Full::Observers { .. } => Refusal::Observers,
                        Full::Address { .. } => Refusal::PerAddress,
                    });
                    refuse(stream, &no.full).await;
                    drop(permit);
                });
            }
        }
    }

    /// A slot for a new connection, evicting what must go (logged).
    fn take_slot(
        &self,
        peer: SocketAddr,
        role: Role,
        cert: &Option<String>,
    ) -> Result<(Arc<ConnLife>, Slot), NoSlot> {
        let life = ConnLife::new(peer, role, cert.clone());
        let (slot, evictions) = self
            .slots
            .admit(&life, slots::Limits::of(&self.shared.config()))?;
        for evicted in evictions {
            metrics::get().evicted();
            audit::evicting(&evicted.victim, peer, evicted.unproductive);
        }
        Ok((life, slot))
    }

    fn serve(&self, stream: impl Stream, life: Arc<ConnLife>, slot: Slot) {
        let shared = Arc::clone(&self.shared);
        let shutdown = self.shutdown.clone();
        self.tracker.spawn(async move {
            let counted = metrics::get().connected();
            audit::connected(&life);
            let (reader, writer) = stream.halves();
            let ending =
                connection::serve(reader, writer, Arc::clone(&life), shared, shutdown).await;
            audit::disconnected(&life, &ending);
            drop((slot, counted));
        });
    }

    /// Answers a connection that will not be served with an `'e'` frame saying why (protocol.md §1),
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
async fn refuse(mut stream: impl Stream, text: &(impl std::fmt::Display + ?Sized)) {
    let mut buf = Vec::new();
    if Response::error_frame(&text.to_string())
        .encode(&mut buf)
        .is_ok()
    {
        let _ = tokio::time::timeout(REFUSAL_WRITE, stream.write_all(&buf)).await;
    }
    let _ = stream.shutdown().await;
}

/// No Nagle delay (responses are small and latency matters), and TCP keepalive, so a client
/// that vanished (power cut, cable pulled) gives its slot back in about 25 s instead of never.
fn tune(stream: &TcpStream) {
    let _ = stream.set_nodelay(true);
    let probe = socket2::TcpKeepalive::new()
        .with_time(Duration::from_secs(10))
        .with_interval(Duration::from_secs(5))
        .with_retries(3);
    if let Err(e) = socket2::SockRef::from(stream).set_tcp_keepalive(&probe) {
        tracing::debug!(error = %e, "cannot turn TCP keepalive on");
    }
}
