//! Shared, reference-counted resources (protocol.md §5) and their release.

use std::time::Duration;

use bsproxy_e2e::{foot, hex, Server};
use bsproxy_proto::*;
use bsproxy_server::settings::values::Millis;

/// Whether this process can take the tty exclusively: only once the server has closed it.
fn tty_is_free(server: &Server, name: &str) -> bool {
    let path = server.robot.tty_path(name).unwrap();
    serialport::new(path.to_string_lossy(), 9600)
        .open_native()
        .is_ok()
}

async fn eventually_free(server: &Server, name: &str) -> bool {
    for _ in 0..100 {
        if tty_is_free(server, name) {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    false
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_clients_share_one_bus_under_its_two_names() {
    let server = Server::start().await;
    let mut a = server.connect().await;
    let mut b = server.connect().await;
    let ha = a.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    let hb = b.open(DevType::GenericI2c, None, "/dev/i2c/0").await;
    assert_eq!(
        (ha, hb),
        (Handle(0), Handle(0)),
        "handles are per connection"
    );
    let eeprom = Some(I2cAddr::new(0x50).unwrap());
    a.pass(&Request::DevWrite {
        handle: ha,
        addr: eeprom,
        data: vec![0x80, 0xde, 0xad],
    })
    .await;
    let read = Request::DevTrans {
        handle: hb,
        addr: eeprom,
        rlen: ReadLen::new(2).unwrap(),
        data: vec![0x80],
    };
    assert_eq!(b.pass(&read).await, Reply::Trans(vec![0xde, 0xad]));
    // Both feet, from two clients, concurrently.
    let fa = a.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    let fb = b.open(DevType::Foot, Some(0x11), "/dev/i2c/0").await;
    let raw = |h| foot(h, FootCmd::Raw);
    let (qa, qb) = (raw(fa), raw(fb));
    let (ra, rb) = tokio::join!(a.pass(&qa), b.pass(&qb));
    assert!(matches!(ra, Reply::Command(_)) && matches!(rb, Reply::Command(_)));
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tty_is_shared_then_released_when_the_last_handle_closes() {
    let server = Server::start().await;
    let mut a = server.connect().await;
    let mut b = server.connect().await;
    let ha = a.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    let hb = b.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    assert!(
        !tty_is_free(&server, "/dev/ttyS0"),
        "the server holds the tty"
    );
    a.pass(&Request::DevClose { handle: ha }).await;
    // b's handle still reaches the open tty: the loopback plug echoes through it.
    let echo = Request::DevTrans {
        handle: hb,
        addr: None,
        rlen: ReadLen::new(1).unwrap(),
        data: b"x".to_vec(),
    };
    assert_eq!(b.pass(&echo).await, Reply::Trans(b"x".to_vec()));
    assert!(!tty_is_free(&server, "/dev/ttyS0"), "b still holds it");
    b.pass(&Request::DevClose { handle: hb }).await;
    assert!(
        eventually_free(&server, "/dev/ttyS0").await,
        "closed with the last handle"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn disconnect_releases_every_handle() {
    let server = Server::start().await;
    let mut a = server.connect().await;
    a.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    a.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    assert!(!tty_is_free(&server, "/dev/ttyUSB0"), "held while open");
    assert!(!tty_is_free(&server, "/dev/ttyS0"), "held while open");
    drop(a);
    assert!(eventually_free(&server, "/dev/ttyUSB0").await);
    assert!(eventually_free(&server, "/dev/ttyS0").await);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn disconnect_mid_request_releases_handles() {
    let server = Server::start().await;
    let mut a = server.connect().await;
    let h = a.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    assert!(!tty_is_free(&server, "/dev/ttyS0"), "held while open");
    // A read that waits out the serial timeout, and the client gone before the answer.
    a.send_raw(&[0x72, 0x01, 0x02, h.0, 0x20]).await;
    drop(a);
    assert!(eventually_free(&server, "/dev/ttyS0").await);
    // The server is fine: a new client opens the same tty.
    let mut b = server.connect().await;
    b.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pipelined_writes_and_a_close_of_the_same_handle() {
    // The original server deadlocked on this. Here the requests are served in order: the
    // writes pass, the close passes, and what follows the close fails as not open.
    let server = Server::start().await;
    let mut c = server.connect().await;
    let h = c.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    let mut burst = Vec::new();
    for tid in 0..20u8 {
        burst.extend_from_slice(&[0x77, tid, 0x03, h.0, b'o', b'k']);
    }
    burst.extend_from_slice(&[0x63, 20, 0x01, h.0]);
    burst.extend_from_slice(&[0x77, 21, 0x02, h.0, b'x']);
    c.send_raw(&burst).await;
    for tid in 0..20u8 {
        assert_eq!(c.recv_frame().await, vec![0x77, tid, b'P', 1, 2]);
    }
    assert_eq!(c.recv_frame().await, hex("63 14 50 01 00"));
    let late = c.recv_frame().await;
    assert_eq!(&late[..3], &[0x77, 21, b'F']);
    assert_eq!(&late[4..], b"handle 0 is not open\0");
    server.stop().await;
}

/// A bus serves its clients in turn: one that pipelines eight reads gets no more of it than
/// one with a single read waiting, whose answer comes after the first of the eight, not the
/// last. (Each transfer is stalled 60 ms, so the order is plain from the answers' arrival.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bus_serves_its_clients_in_turn() {
    use bsproxy_sim::{Fault, FaultTarget};
    use std::time::Instant;
    let server = Server::start_with(|c| c.device_timeout_ms = Millis::new(10000)).await;
    let mut greedy = server.connect().await;
    let mut polite = server.connect().await;
    let g = greedy.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    let p = polite.open(DevType::Foot, Some(0x11), "/dev/i2c-0").await;
    let bus = server.robot.bus();
    bus.inject(FaultTarget::Bus, Fault::Stall(Duration::from_millis(60)));
    let mut batch = Vec::new();
    for tid in 0..8 {
        foot(g, FootCmd::Raw).encode(Tid(tid), &mut batch).unwrap();
    }
    greedy.send_raw(&batch).await;
    let held = bus.clone();
    assert!(tokio::task::spawn_blocking(move || {
        held.wait_for(Duration::from_secs(10), |p| p.stalled == 1)
    })
    .await
    .unwrap());
    let mut one = Vec::new();
    foot(p, FootCmd::Raw).encode(Tid(0), &mut one).unwrap();
    polite.send_raw(&one).await;
    let greedy_times = tokio::spawn(async move {
        let mut at = Vec::new();
        for _ in 0..8 {
            greedy.recv_frame().await;
            at.push(Instant::now());
        }
        at
    });
    polite.recv_frame().await;
    let polite_at = Instant::now();
    let greedy_at = greedy_times.await.unwrap();
    assert!(
        polite_at < greedy_at[2],
        "the single read waited behind the pipeline: answered after {} of its 8",
        greedy_at.iter().filter(|t| **t < polite_at).count()
    );
    server.stop().await;
}
