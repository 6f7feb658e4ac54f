//! The metrics endpoint: `GET /metrics` over plain HTTP/1.1 on `--metrics-listen`, one
//! response per connection. Small on purpose: a scraper's request is a few hundred bytes, and
//! anything else gets a 404 or is dropped, bounded in size and time. At most
//! [`CONNECTIONS`] are served at once ([`PER_ADDRESS`] from one address), a stalled one making
//! room for a newcomer, so this side door never takes the descriptors the protocol's clients
//! need nor keeps a scraper out.

use std::os::fd::AsRawFd;
use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio_util::sync::CancellationToken;

use crate::peer::pending::{Bounds, Pending, Place};

/// The longest request head read.
const MAX_HEAD: usize = 8 * 1024;
/// How long a scraper has to send its request head.
pub const REQUEST_DEADLINE: Duration = Duration::from_secs(2);
/// How long a scraper has to send its request and take the answer.
pub const EXCHANGE: Duration = Duration::from_secs(5);
/// Connections served at once.
pub const CONNECTIONS: usize = 16;
/// Connections served at once from one address.
pub const PER_ADDRESS: usize = 4;
/// How long a connection must have been under way before a newcomer may take its place: a
/// scrape takes milliseconds.
const STALLED_AFTER: Duration = Duration::from_millis(500);

/// Serves the metrics on `listener` until `shutdown`.
pub async fn serve(listener: TcpListener, shutdown: CancellationToken) {
    let pending = Arc::new(Pending::new(Bounds {
        in_flight: CONNECTIONS,
        per_address: PER_ADDRESS,
        stalled_after: STALLED_AFTER,
    }));
    loop {
        let accepted = tokio::select! {
            _ = shutdown.cancelled() => return,
            accepted = listener.accept() => accepted,
        };
        match accepted {
            Ok((stream, peer)) => {
                // Refused (the protocol's clients need the last descriptors more): closed at once.
                if crate::descriptors::in_reserve(stream.as_raw_fd()) {
                    continue;
                }
                let Ok(place) = pending.begin(peer.ip()) else {
                    continue;
                };
                tokio::spawn(async move {
                    tokio::select! {
                        _ = place.dropped.cancelled() => {}
                        _ = tokio::time::timeout(EXCHANGE, answer(stream, &place)) => {}
                    }
                    drop(place);
                });
            }
            Err(e) => {
                tracing::warn!(error = %e, "metrics accept failed");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
}

async fn answer(mut stream: TcpStream, place: &Place) -> std::io::Result<()> {
    let mut head = Vec::with_capacity(512);
    let mut buf = [0u8; 1024];
    let started = tokio::time::Instant::now();
    while !head.windows(4).any(|w| w == b"\r\n\r\n") {
        let read = tokio::time::timeout_at(started + REQUEST_DEADLINE, stream.read(&mut buf));
        let Ok(n) = read.await else {
            return Ok(());
        };
        let n = n?;
        if n == 0 || head.len() + n > MAX_HEAD {
            return Ok(());
        }
        head.extend_from_slice(buf.get(..n).unwrap_or_default());
    }
    place.settle();
    let line = head.split(|b| *b == b'\r').next().unwrap_or_default();
    let (status, kind, body) = if line.starts_with(b"GET /metrics ") || line == b"GET /metrics" {
        (
            "200 OK",
            "text/plain; version=0.0.4; charset=utf-8",
            crate::observe::metrics::get().encode(),
        )
    } else {
        (
            "404 Not Found",
            "text/plain",
            "only /metrics here\n".to_string(),
        )
    };
    let response = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    stream.write_all(response.as_bytes()).await?;
    stream.shutdown().await
}
