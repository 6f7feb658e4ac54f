//! Bad input (protocol.md §3): each gets its answer, the stream stays in sync, and other clients are
//! served throughout.

use std::time::Duration;

use bsproxy_e2e::{foot, hex, Conn, Server};
use bsproxy_proto::*;
use bsproxy_server::settings::values::Secs;

/// Sends `bad`, expects `answer` (pf and text), then checks the stream is still in sync.
async fn answered(c: &mut Conn, bad: &[u8], msg: u8, tid: u8, text: &str) {
    let frame = c.exchange(bad).await;
    assert_eq!(&frame[..3], &[msg, tid, b'F'], "{frame:02x?}");
    let got = std::str::from_utf8(&frame[4..frame.len() - 1]).unwrap();
    assert_eq!(got, text);
    assert_eq!(
        c.exchange(&hex("76 7f 00")).await[..3],
        [0x76, 0x7f, b'P'],
        "in sync"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_requests_get_fail_responses_that_name_the_problem() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    answered(
        &mut c,
        &hex("5a 33 02 01 02"),
        b'e',
        0,
        "message id 0x5a is not a known message",
    )
    .await;
    answered(&mut c, &hex("72 01 01 00"), 0x72, 1, "handle 0 is not open").await;
    let h = c.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    assert_eq!(h, Handle(0));
    answered(
        &mut c,
        &hex("72 02 01 00"),
        0x72,
        2,
        "body ends before the rlen field",
    )
    .await;
    answered(
        &mut c,
        &hex("72 03 02 00 fd"),
        0x72,
        3,
        "read length 253 exceeds 252",
    )
    .await;
    answered(
        &mut c,
        &hex("72 04 03 00 05 05"),
        0x72,
        4,
        "1 unexpected byte(s) after the last field",
    )
    .await;
    answered(
        &mut c,
        &hex("6f 05 04 06 2f 64 65"),
        0x6f,
        5,
        "device name has no NUL terminator",
    )
    .await;
    answered(
        &mut c,
        &hex("72 06 02 09 05"),
        0x72,
        6,
        "handle 9 is not open",
    )
    .await;
    answered(
        &mut c,
        &hex("6c 07 00"),
        0x6c,
        7,
        "body ends before the log level field",
    )
    .await;
    answered(&mut c, &hex("65 08 00"), 0x65, 8, "error is not a request").await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_declared_body_is_skipped_by_its_length() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let mut frame = vec![0x62, 0x11, 0xff];
    frame.extend(std::iter::repeat_n(0x76, 0xff));
    let answer = c.exchange(&frame).await;
    assert_eq!(&answer[..3], &[0x62, 0x11, b'F']);
    assert_eq!(&answer[4..], b"loopback body of 255 bytes exceeds 253\0");
    assert_eq!(c.exchange(&hex("76 12 00")).await[..3], [0x76, 0x12, b'P']);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stalled_partial_frame_is_cut_off_and_others_are_served() {
    let server = Server::start_with(|c| c.frame_timeout = Secs::new(0.3)).await;
    let mut staller = server.connect().await;
    let mut other = server.connect().await;
    staller.send_raw(&hex("62 00 10 68 65")).await;
    // Meanwhile the other client is served.
    for _ in 0..5 {
        other.pass(&Request::Version).await;
    }
    let frame = staller.recv_frame().await;
    assert_eq!(&frame[..3], &[b'e', 0, b'F']);
    assert!(std::str::from_utf8(&frame[4..])
        .unwrap()
        .starts_with("closing the connection: request incomplete after 0.3 s"));
    assert!(staller.closed().await);
    other.pass(&Request::Version).await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stream_of_garbage_never_hurts_other_clients() {
    let server = Server::start().await;
    let mut victim = server.connect().await;
    let h = victim.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut noise = vec![0u8; 64 * 1024];
    for b in &mut noise {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *b = x as u8;
    }
    let addr = server.addr;
    let attacker = tokio::spawn(async move {
        let mut c = Conn::connect(addr).await;
        for chunk in noise.chunks(997) {
            if tokio::io::AsyncWriteExt::write_all(&mut c.stream, chunk)
                .await
                .is_err()
            {
                break;
            }
            // Drain whatever answers come back so the attacker never blocks the server.
            let mut sink = [0u8; 4096];
            let _ = tokio::time::timeout(
                Duration::from_millis(1),
                tokio::io::AsyncReadExt::read(&mut c.stream, &mut sink),
            )
            .await;
        }
    });
    let raw = foot(h, FootCmd::Raw);
    while !attacker.is_finished() {
        victim.pass(&raw).await;
    }
    attacker.await.unwrap();
    victim.pass(&raw).await;
    let mut fresh = server.connect().await;
    fresh.pass(&Request::Version).await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_timeout_disconnects_an_idle_client() {
    let server = Server::start_with(|c| c.idle_timeout = Some(Secs::new(0.2))).await;
    let mut c = server.connect().await;
    c.pass(&Request::Version).await;
    assert!(c.closed().await);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn disallowed_peer_is_refused_at_accept() {
    let server = Server::start_with(|c| {
        c.allow_from =
            bsproxy_server::peer::access::AllowFrom::new(vec!["10.0.0.0/8".parse().unwrap()])
    })
    .await;
    let mut c = server.connect().await;
    // An 'e' frame says why, then the connection closes.
    let frame = c.recv_frame().await;
    assert_eq!(&frame[..3], &[b'e', 0, b'F']);
    assert_eq!(
        &frame[4..],
        b"this address (127.0.0.1) may not connect (--allow-from)\0"
    );
    assert!(c.closed().await, "127.0.0.1 is not in 10.0.0.0/8");
    server.stop().await;
}
