//! No lockout: peers that hold slots without using them (trickling a request over seconds,
//! from distinct addresses) are evicted when a client needs a slot; observers cannot take the
//! slots kept for controllers; one address cannot take them all.

use std::net::{IpAddr, Ipv4Addr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use bsproxy_e2e::{Conn, Daemon, Server};
use bsproxy_proto::*;
use bsproxy_server::peer::role::ControlFrom;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_util::sync::CancellationToken;

/// The attack of issue 12: a valid 3-byte version request, one byte at a time over 8 s
/// (inside the 10 s frame timeout); reconnecting at once whenever the server lets go.
async fn trickler(
    addr: std::net::SocketAddr,
    from: IpAddr,
    holding: tokio::sync::mpsc::Sender<()>,
    evicted: Arc<AtomicUsize>,
    stop: CancellationToken,
) {
    let mut first = true;
    while !stop.is_cancelled() {
        let mut c = Conn::connect_from(addr, from).await;
        if first {
            // Connected and its first byte sent: the slot is held.
            let _ = c.stream.write_all(&[0x76]).await;
            let _ = holding.send(()).await;
            first = false;
        } else if c.stream.write_all(&[0x76]).await.is_err() {
            continue;
        }
        for byte in [0x01, 0x00] {
            tokio::select! {
                _ = stop.cancelled() => return,
                _ = tokio::time::sleep(Duration::from_millis(2_600)) => {}
            }
            if c.stream.write_all(&[byte]).await.is_err() {
                break;
            }
        }
        let mut head = [0u8; 3];
        let read = tokio::time::timeout(Duration::from_secs(10), c.stream.read_exact(&mut head));
        if let Ok(Ok(_)) = read.await {
            if head[0] == b'e' {
                evicted.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixteen_trickling_peers_never_lock_a_controller_out() {
    // The release defaults: 16 slots, a 10 s frame timeout.
    let d = Daemon::start(&[]);
    let stop = CancellationToken::new();
    let evicted = Arc::new(AtomicUsize::new(0));
    let (holding, mut held) = tokio::sync::mpsc::channel(16);
    let hostile: Vec<_> = (2..18u8)
        .map(|n| {
            tokio::spawn(trickler(
                d.addr,
                IpAddr::V4(Ipv4Addr::new(127, 0, 0, n)),
                holding.clone(),
                Arc::clone(&evicted),
                stop.clone(),
            ))
        })
        .collect();
    for _ in 0..16 {
        held.recv().await.unwrap();
    }
    // Every slot is taken once the daemon has logged the sixteen connections.
    tokio::task::block_in_place(|| {
        for _ in 0..16 {
            assert!(d.wait_for_line("connected").is_some(), "16 connections");
        }
    });
    for attempt in 0..8 {
        let started = Instant::now();
        let mut c = Conn::connect(d.addr).await;
        c.send_raw(&[0x76, attempt, 0x00]).await;
        let mut head = [0u8; 3];
        tokio::time::timeout(Duration::from_secs(1), c.stream.read_exact(&mut head))
            .await
            .unwrap_or_else(|_| panic!("attempt {attempt}: no answer within 1 s"))
            .unwrap();
        assert_eq!(head, [0x76, attempt, b'P'], "attempt {attempt} is served");
        assert!(started.elapsed() < Duration::from_secs(1));
        drop(c);
        tokio::time::sleep(Duration::from_millis(700)).await;
    }
    stop.cancel();
    for h in hostile {
        h.await.unwrap();
    }
    assert!(
        evicted.load(Ordering::Relaxed) >= 1,
        "the tricklers were told why they were closed"
    );
}

/// A server whose only controller is 127.0.0.1, with `max` slots.
async fn server(max: usize, reserved: usize, per_address: usize) -> Server {
    Server::start_with(|c| {
        c.max_clients = max;
        c.reserved_control = reserved;
        c.max_per_address = per_address;
        c.control_from = ControlFrom::new(vec!["127.0.0.1/32".parse().unwrap()]);
    })
    .await
}

fn error_text(frame: &[u8]) -> String {
    assert_eq!(&frame[..3], &[b'e', 0, b'F'], "an error frame");
    String::from_utf8_lossy(&frame[4..frame.len() - 1]).into_owned()
}

fn peer(n: u8) -> IpAddr {
    IpAddr::V4(Ipv4Addr::new(127, 0, 0, n))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn observers_cannot_take_the_slots_kept_for_controllers() {
    let server = server(4, 2, 4).await;
    let mut a = Conn::connect_from(server.addr, peer(2)).await;
    let mut b = Conn::connect_from(server.addr, peer(3)).await;
    a.pass(&Request::Version).await;
    b.pass(&Request::Version).await;
    let mut third = Conn::connect_from(server.addr, peer(4)).await;
    assert_eq!(
        error_text(&third.recv_frame().await),
        "server is full for observers: 2 observers connected; 2 of the 4 slots are kept for \
         control clients (--reserved-control)"
    );
    let mut c = server.connect().await;
    let mut d = server.connect().await;
    c.pass(&Request::Version).await;
    d.pass(&Request::Version).await;
    // All four are busy clients: nobody is evicted for a fifth.
    let mut fifth = server.connect().await;
    assert_eq!(
        error_text(&fifth.recv_frame().await),
        "server is full: 4 clients connected (--max-clients 4)"
    );
    a.pass(&Request::Version).await;
    c.pass(&Request::Version).await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_address_holds_at_most_its_share() {
    let server = server(8, 0, 2).await;
    let mut a = Conn::connect_from(server.addr, peer(5)).await;
    let mut b = Conn::connect_from(server.addr, peer(5)).await;
    a.pass(&Request::Version).await;
    b.pass(&Request::Version).await;
    let mut third = Conn::connect_from(server.addr, peer(5)).await;
    assert_eq!(
        error_text(&third.recv_frame().await),
        "too many connections from 127.0.0.5: 2 already (--max-per-address 2)"
    );
    let mut other = Conn::connect_from(server.addr, peer(6)).await;
    other.pass(&Request::Version).await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_connection_that_never_sends_a_whole_request_makes_room() {
    let server = server(1, 0, 4).await;
    let mut silent = server.connect().await;
    // Half a request, then nothing: the newcomer waits until it has been of no use for the
    // eviction time, then takes its slot.
    silent.send_raw(&[0x76]).await;
    // Until the daemon has read that byte the silent one is only quiet (which keeps a slot
    // for far longer); a newcomer told the server is full comes back.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    loop {
        let mut c = server.connect().await;
        let frame = c.exchange(&bsproxy_e2e::hex("76 00 00")).await;
        if frame[0] == b'v' {
            break;
        }
        assert!(
            error_text(&frame).starts_with("server is full"),
            "{frame:?}"
        );
        assert!(std::time::Instant::now() < deadline, "never made room");
    }
    assert!(error_text(&silent.recv_frame().await).starts_with("closed to make room"));
    assert!(silent.closed().await);
    server.stop().await;
}

/// Issue 26's case: 11 observers and 5 controllers in the 16 slots of the release defaults,
/// one controller connected and silent (a person at a tool, a controller loading its model).
/// An observer newcomer takes the place of a trickling observer, never the silent
/// controller's; nor does a controller newcomer while the controller's grace runs.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn newcomers_never_evict_a_silent_controller() {
    use bsproxy_server::peer::life::EVICT_SILENT;
    let d = Daemon::start(&["--control-from", "127.0.0.1/32"]);
    let observer = |n: u8| IpAddr::V4(Ipv4Addr::new(127, 0, 3, n));
    // Connected first, so accepted before everyone answered below.
    let mut silent = Conn::connect(d.addr).await;
    let mut controllers = Vec::new();
    for _ in 0..4 {
        let mut c = Conn::connect(d.addr).await;
        c.pass(&Request::Version).await;
        controllers.push(c);
    }
    let mut observers = Vec::new();
    for n in 1..=10 {
        let mut o = Conn::connect_from(d.addr, observer(n)).await;
        o.pass(&Request::Version).await;
        observers.push(o);
    }
    let mut trickler = Conn::connect_from(d.addr, observer(11)).await;
    trickler.send_raw(&[0x76]).await;

    // The observer newcomer gets in, in the trickler's place once it is of no use (until the
    // daemon has read its byte it is only quiet, and the newcomer is told the server is full).
    let deadline = Instant::now() + Duration::from_secs(10);
    let newcomer = loop {
        let mut o = Conn::connect_from(d.addr, observer(12)).await;
        let frame = o.exchange(&bsproxy_e2e::hex("76 00 00")).await;
        if frame[0] == b'v' {
            break o;
        }
        assert!(
            error_text(&frame).starts_with("server is full"),
            "{frame:?}"
        );
        assert!(Instant::now() < deadline, "never made room");
    };
    assert!(error_text(&trickler.recv_frame().await).starts_with("closed to make room"));

    // Every slot now holds a client at work but the silent controller: neither an observer
    // nor a controller newcomer takes its place within its grace.
    let mut late = Conn::connect_from(d.addr, observer(13)).await;
    let refusal = error_text(&late.recv_frame().await);
    assert!(refusal.starts_with("server is full:"), "{refusal}");
    let mut sixth = Conn::connect(d.addr).await;
    let refusal = error_text(&sixth.recv_frame().await);
    assert!(refusal.starts_with("server is full:"), "{refusal}");
    assert!(
        Instant::now() < deadline + EVICT_SILENT,
        "the grace ran out first"
    );

    // The silent controller, there all along, speaks and is served.
    silent.pass(&Request::Version).await;
    drop((newcomer, observers, controllers));
}
