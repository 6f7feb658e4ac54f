//! The TLS handshakes under way: at most [`PER_ADDRESS`] from one address and [`IN_FLIGHT`] in
//! all, each done within [`DEADLINE`]; past the bounds, a newcomer takes a place as
//! [`Pending`] has it: a handshake whose ClientHello has not come whole makes room at once for
//! a newcomer of its address (a real client sends it with its first packet), one stalled later
//! after [`STALLED_AFTER`] (a real one finishes in milliseconds).

use std::time::Duration;

#[cfg(feature = "tls")]
use crate::peer::pending::Place;
use crate::peer::pending::{Bounds, Pending};

/// Handshakes under way at once.
pub const IN_FLIGHT: usize = 128;
/// Handshakes past their ClientHello from one address (an IPv6 peer's /64).
pub const PER_ADDRESS: usize = 4;
/// Handshakes waiting for their ClientHello from one address: past them, a newcomer takes
/// the place of the oldest, so a client sharing the address with stalled handshakes has its
/// ClientHello read before this many newcomers come.
pub const OPENING_PER_ADDRESS: usize = 32;
/// How long a handshake may take: a slow link's round trips with room to spare.
pub const DEADLINE: Duration = Duration::from_secs(10);
/// How long a handshake must have been under way before a newcomer may take its place.
pub const STALLED_AFTER: Duration = Duration::from_secs(1);

/// The handshakes under way, none yet.
pub fn pending() -> Pending {
    Pending::new(Bounds {
        in_flight: IN_FLIGHT,
        per_address: PER_ADDRESS,
        opening_per_address: OPENING_PER_ADDRESS,
        stalled_after: STALLED_AFTER,
    })
}

/// Why a handshake did not give a TLS stream.
#[cfg(feature = "tls")]
#[derive(Debug, thiserror::Error)]
pub enum HandshakeError {
    /// The peer broke it off or sent what TLS is not.
    #[error("failed: {0}")]
    Failed(#[from] std::io::Error),
    /// It took longer than [`DEADLINE`].
    #[error("not done in {} s", DEADLINE.as_secs())]
    Late,
    /// Its address has its handshakes past the ClientHello under way, none stalled.
    #[error("refused: {0}")]
    Busy(crate::peer::pending::Busy),
}

/// The server's side of a handshake on `stream`, within [`DEADLINE`]: the ClientHello first,
/// which moves `place` past its opening, then the rest.
#[cfg(feature = "tls")]
pub async fn run(
    acceptor: tokio_rustls::TlsAcceptor,
    stream: tokio::net::TcpStream,
    place: &Place,
) -> Result<tokio_rustls::server::TlsStream<tokio::net::TcpStream>, HandshakeError> {
    let deadline = tokio::time::Instant::now() + DEADLINE;
    let hello = tokio_rustls::LazyConfigAcceptor::new(rustls::server::Acceptor::default(), stream);
    let start = tokio::time::timeout_at(deadline, hello)
        .await
        .map_err(|_| HandshakeError::Late)??;
    place.progress().map_err(HandshakeError::Busy)?;
    let config = std::sync::Arc::clone(acceptor.config());
    tokio::time::timeout_at(deadline, start.into_stream(config))
        .await
        .map_err(|_| HandshakeError::Late)?
        .map_err(HandshakeError::Failed)
}
