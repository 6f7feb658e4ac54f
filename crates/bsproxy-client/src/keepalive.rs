//! TCP keepalive on the client's connection, so a server that vanished (power cut, cable
//! pulled) is noticed in about 25 s instead of never.

use std::time::Duration;

use socket2::{SockRef, TcpKeepalive};
use tokio::net::TcpStream;

/// Quiet time before the first probe.
const IDLE: Duration = Duration::from_secs(10);
/// Time between probes.
const INTERVAL: Duration = Duration::from_secs(5);
/// Probes unanswered before the link counts as dead.
const RETRIES: u32 = 3;

/// Turns keepalive on; a socket that refuses keeps working without it.
pub(crate) fn enable(stream: &TcpStream) {
    let keepalive = TcpKeepalive::new()
        .with_time(IDLE)
        .with_interval(INTERVAL)
        .with_retries(RETRIES);
    if let Err(e) = SockRef::from(stream).set_tcp_keepalive(&keepalive) {
        tracing::debug!(error = %e, "cannot turn TCP keepalive on");
    }
}
