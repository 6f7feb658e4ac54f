//! The metrics endpoint: `GET /metrics` over plain HTTP/1.1 on `--metrics-listen`, one
//! response per connection, in the format the scraper's `Accept` asks for (`exposition.rs`),
//! and a page at `/` that links it. Small on purpose: a scraper's request is a few hundred bytes, and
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

use crate::observe::exposition;
use crate::peer::pending::{Bounds, Pending, Place};

/// The page at `/`, as exporters have one: where the metrics are.
const INDEX: &str = "<html><head><title>bsproxy</title></head><body><h1>bsproxy</h1>\
                     <p><a href=\"/metrics\">Metrics</a></p></body></html>\n";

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
        opening_per_address: PER_ADDRESS,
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
                // The exchange just spawned reads its request before the next accept: what
                // keeps its place against stalled ones from its address.
                tokio::task::yield_now().await;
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
    let text = String::from_utf8_lossy(&head);
    let mut lines = text.split("\r\n");
    let line = lines.next().unwrap_or_default();
    let accept = lines.find_map(|h| {
        let (name, value) = h.split_once(':')?;
        name.trim()
            .eq_ignore_ascii_case("accept")
            .then(|| value.trim())
    });
    let path = line
        .strip_prefix("GET ")
        .map(|rest| rest.split(' ').next().unwrap_or_default());
    let (status, kind, body) = match path {
        Some("/metrics") => {
            let format = exposition::negotiate(accept);
            (
                "200 OK",
                format.content_type(),
                format.render(crate::observe::metrics::get().encode()),
            )
        }
        Some("/") => ("200 OK", "text/html; charset=utf-8", INDEX.to_string()),
        _ => (
            "404 Not Found",
            "text/plain; charset=utf-8",
            "only /metrics here\n".to_string(),
        ),
    };
    let response = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    stream.write_all(response.as_bytes()).await?;
    stream.shutdown().await
}
