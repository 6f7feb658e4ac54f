//! Stalled TLS handshakes (issue 26's attack: connections that send the first bytes of a
//! ClientHello, `16 03 01`, and reconnect whenever dropped) beside a certified client, who
//! gets in every time, whether the flood comes from one address, sixteen, or enough to take
//! every place; and (issue 36) at least 9 times in 10 when the flood comes from the client's
//! own address, as behind NAT or on a shared host.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use bsproxy_e2e::certs::Certs;
use bsproxy_e2e::{metric, Daemon};
use bsproxy_server::admission::handshakes::{DEADLINE, IN_FLIGHT, PER_ADDRESS};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_util::sync::CancellationToken;

/// The first bytes of a TLS record: a handshake, TLS 1.0's record version.
const CLIENT_HELLO_START: [u8; 3] = [0x16, 0x03, 0x01];

/// How often the certified client comes back during the attack.
const CLIENT_EVERY: Duration = Duration::from_millis(250);

/// One stalled handshake, again and again: connect, send the start of a ClientHello, wait for
/// the server to let go, reconnect.
async fn staller(addr: SocketAddr, from: IpAddr, stop: CancellationToken, held: Arc<AtomicUsize>) {
    let mut counted = false;
    while !stop.is_cancelled() {
        let Some(mut stream) = bsproxy_e2e::try_connect_from(addr, from).await else {
            continue;
        };
        if stream.write_all(&CLIENT_HELLO_START).await.is_err() {
            continue;
        }
        if !counted {
            held.fetch_add(1, Ordering::Relaxed);
            counted = true;
        }
        let mut buf = [0u8; 64];
        tokio::select! {
            _ = stop.cancelled() => return,
            _ = async { while matches!(stream.read(&mut buf).await, Ok(n) if n > 0) {} } => {}
        }
    }
}

fn attacker(n: usize) -> IpAddr {
    let n = u8::try_from(n).unwrap();
    IpAddr::V4(Ipv4Addr::new(127, 0, 1, n + 1))
}

/// The certified client's address, which `Certs::connect` connects from.
const CLIENT: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

/// Where the stallers come from.
#[derive(Clone, Copy)]
enum Flood {
    /// `per_address` from each of `addresses` addresses, none the client's.
    Apart {
        addresses: usize,
        per_address: usize,
    },
    /// This many from the client's own address.
    Shared(usize),
}

/// The stallers of `flood`, and the certified client connecting every [`CLIENT_EVERY`] until
/// the first stalled handshakes have met their deadline; at least `served` of its connections
/// (a fraction) must be served.
async fn attack(tag: &str, flood: Flood, served: f64) {
    let certs = Certs::new(tag, &["alice"]);
    let d = Daemon::start(&[
        "--tls-listen",
        "127.0.0.1:0",
        "--tls-dir",
        certs.dir(),
        "--metrics-listen",
        "127.0.0.1:0",
    ]);
    let tls = d.tls_addr();
    let stop = CancellationToken::new();
    let held = Arc::new(AtomicUsize::new(0));
    let stallers = match flood {
        Flood::Apart {
            addresses,
            per_address,
        } => addresses * per_address,
        Flood::Shared(n) => n,
    };
    for n in 0..stallers {
        let from = match flood {
            Flood::Apart { addresses, .. } => attacker(n % addresses),
            Flood::Shared(_) => CLIENT,
        };
        tokio::spawn(staller(tls, from, stop.clone(), Arc::clone(&held)));
    }
    // Every staller has connected and sent its bytes once before the client comes.
    while held.load(Ordering::Relaxed) < stallers {
        tokio::task::yield_now().await;
    }

    // The first stallers held on past the deadline (or were dropped for others) once the
    // client has kept coming for longer than it.
    let rounds = (DEADLINE + Duration::from_secs(1)).as_millis() / CLIENT_EVERY.as_millis();
    let mut every = tokio::time::interval(CLIENT_EVERY);
    let mut failures = Vec::new();
    for round in 0..rounds {
        every.tick().await;
        let alice = tokio::time::timeout(bsproxy_e2e::ANSWER_WAIT, certs.connect(tls, "alice"));
        let version = match alice.await {
            Ok(Ok(alice)) => tokio::time::timeout(bsproxy_e2e::ANSWER_WAIT, alice.version())
                .await
                .map_err(|_| "no version in time".to_string())
                .and_then(|v| v.map_err(|e| e.to_string())),
            Ok(Err(e)) => Err(e.to_string()),
            Err(_) => Err("no connection in time".into()),
        };
        match version {
            Ok(v) if v.text.contains("bsproxy") => {}
            other => failures.push(format!("round {round}: {other:?}")),
        }
    }
    stop.cancel();
    let rate = 1.0 - failures.len() as f64 / rounds as f64;
    eprintln!("{tag}: served {:.0} % of {rounds}", rate * 100.0);
    assert!(
        rate >= served,
        "served {:.0} % of {rounds}, fewer than {:.0} %: {failures:?}",
        rate * 100.0,
        served * 100.0
    );
    // The flood was real: handshakes were refused or dropped by the hundred.
    let refused = metric(
        &d.metrics_page(),
        "bsproxy_connections_refused_total{reason=\"tls_handshake\"}",
    )
    .unwrap_or(0.0);
    assert!(refused >= stallers as f64, "{refused} refused");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn eighty_stalled_handshakes_from_one_address_never_keep_a_certified_client_out() {
    let flood = Flood::Apart {
        addresses: 1,
        per_address: 80,
    };
    attack("hs-one", flood, 1.0).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn eighty_stalled_handshakes_from_sixteen_addresses_never_keep_a_certified_client_out() {
    let flood = Flood::Apart {
        addresses: 16,
        per_address: 5,
    };
    attack("hs-sixteen", flood, 1.0).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stalled_handshakes_taking_every_place_never_keep_a_certified_client_out() {
    // Enough addresses, each with its whole share and more, to take every place.
    let flood = Flood::Apart {
        addresses: IN_FLIGHT / PER_ADDRESS + 8,
        per_address: PER_ADDRESS + 1,
    };
    attack("hs-every", flood, 1.0).await;
}

/// The red team's case: the flood from the client's own address (behind NAT, a shared host).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn eighty_stalled_handshakes_from_the_clients_own_address_keep_it_out_rarely() {
    attack("hs-shared", Flood::Shared(80), 0.9).await;
}
