//! No side door exhausts the daemon (issue 26): 1,100 half-sent requests to the metrics
//! endpoint from 8 addresses, at a descriptor limit of a few hundred, beside a controller that
//! keeps connecting anew and is served every time, and a scraper that still gets its page.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use bsproxy_e2e::{Conn, Daemon};
use bsproxy_proto::Request;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_util::sync::CancellationToken;

/// The daemon's descriptor limit: under the 1,100 of the flood, above what its settings need.
const LIMIT: u64 = 300;
/// Half-sent requests at once.
const FLOOD: usize = 1_100;
/// Addresses they come from: fewer than the endpoint's 16 places, so that a scraper from an
/// address of its own takes the place of a busier address's (with more addresses than places,
/// stalled requests can keep a scraper waiting: the protocol's clients, never).
const ADDRESSES: usize = 8;

/// A request head never finished, again whenever the daemon lets go.
async fn half_sender(
    addr: SocketAddr,
    from: IpAddr,
    stop: CancellationToken,
    up: Arc<AtomicUsize>,
) {
    let mut counted = false;
    while !stop.is_cancelled() {
        let Some(mut stream) = bsproxy_e2e::try_connect_from(addr, from).await else {
            continue;
        };
        if stream.write_all(b"GET /metr").await.is_err() {
            continue;
        }
        if !counted {
            up.fetch_add(1, Ordering::Relaxed);
            counted = true;
        }
        let mut buf = [0u8; 256];
        tokio::select! {
            _ = stop.cancelled() => return,
            _ = async { while matches!(stream.read(&mut buf).await, Ok(n) if n > 0) {} } => {}
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_metrics_flood_at_a_low_descriptor_limit_never_keeps_a_controller_out() {
    let d = Daemon::start_with_descriptors(LIMIT, &["--metrics-listen", "127.0.0.1:0"]);
    let metrics = d.metrics_addr();
    let stop = CancellationToken::new();
    let up = Arc::new(AtomicUsize::new(0));
    for n in 0..FLOOD {
        let from = IpAddr::V4(Ipv4Addr::new(
            127,
            0,
            5,
            u8::try_from(n % ADDRESSES + 1).unwrap(),
        ));
        tokio::spawn(half_sender(metrics, from, stop.clone(), Arc::clone(&up)));
    }
    while up.load(Ordering::Relaxed) < FLOOD {
        tokio::task::yield_now().await;
    }
    // A new connection each time, each needing a descriptor of the daemon's.
    let mut every = tokio::time::interval(Duration::from_millis(100));
    for round in 0..30 {
        every.tick().await;
        let connect = tokio::time::timeout(bsproxy_e2e::ANSWER_WAIT, Conn::connect(d.addr));
        let mut c = connect
            .await
            .unwrap_or_else(|_| panic!("round {round}: no connection"));
        let answered = tokio::time::timeout(bsproxy_e2e::ANSWER_WAIT, c.pass(&Request::Version));
        assert!(answered.await.is_ok(), "round {round}: not served");
    }
    // A scraper from an address of its own gets its page during the flood.
    let page = tokio::task::spawn_blocking(move || {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(metrics).unwrap();
        s.set_read_timeout(Some(bsproxy_e2e::ANSWER_WAIT)).unwrap();
        s.write_all(b"GET /metrics HTTP/1.1\r\n\r\n").unwrap();
        let mut page = String::new();
        let _ = s.read_to_string(&mut page);
        page
    });
    let page = page.await.unwrap();
    assert!(page.starts_with("HTTP/1.1 200 OK"), "{page:.200}");
    stop.cancel();
    let lines = d.lines_until_quiet(Duration::from_millis(500));
    assert!(
        !lines
            .iter()
            .any(|l| l.contains("accept failed") || l.contains("descriptor limit")),
        "{lines:#?}"
    );
}
