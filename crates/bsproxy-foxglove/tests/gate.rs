//! The Foxglove view under attack (issue 36), as the red team tried it: connections that never
//! send their upgrade until the bridge runs out of descriptors (its listener used to close for
//! good), viewers sending 15 MiB messages (the bridge used to keep 555 MiB), and, beside them,
//! a browser page of another origin and one viewer more than allowed. A real viewer is served
//! once the flood leaves, and every refusal says why.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use bsproxy_e2e::Daemon;
use common::Bridge;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// The address in a `ws://` URL.
fn addr(bridge: &Bridge) -> SocketAddr {
    bridge
        .ws
        .as_deref()
        .and_then(|u| u.strip_prefix("ws://"))
        .and_then(|a| a.parse().ok())
        .unwrap()
}

/// An upgrade request as a viewer sends it, with `origin` if given.
fn upgrade(origin: Option<&str>) -> String {
    let origin = origin.map_or(String::new(), |o| format!("Origin: {o}\r\n"));
    format!(
        "GET / HTTP/1.1\r\nHost: robot\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n{origin}\r\n"
    )
}

/// What a viewer gets: the status line, and the first frame's text (serverInfo) if upgraded.
async fn view(at: SocketAddr, origin: Option<&str>) -> (String, String) {
    let mut stream = TcpStream::connect(at).await.unwrap();
    stream.write_all(upgrade(origin).as_bytes()).await.unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        let read = tokio::time::timeout(Duration::from_secs(10), stream.read(&mut buf));
        match read.await {
            Ok(Ok(n)) if n > 0 => got.extend_from_slice(&buf[..n]),
            _ => break,
        }
        let text = String::from_utf8_lossy(&got).into_owned();
        if text.contains("serverInfo") || (text.contains("\r\n\r\n") && !text.contains(" 101 ")) {
            if !text.contains(" 101 ") {
                // A refusal: its body follows its head.
                let _ =
                    tokio::time::timeout(Duration::from_millis(200), stream.read(&mut buf)).await;
            }
            break;
        }
    }
    let text = String::from_utf8_lossy(&got).into_owned();
    let status = text.lines().next().unwrap_or_default().to_string();
    (status, text)
}

/// 1,100 connections that never send their upgrade against a bridge with `descriptors`; a
/// viewer after they leave, served, and how long after.
async fn silent_flood(descriptors: u64, beside: bool) -> (Bridge, Duration) {
    let daemon = Daemon::start(&[]);
    let bridge = Bridge::start_limited(&daemon, &["--listen", "127.0.0.1:0"], Some(descriptors));
    let at = addr(&bridge);
    let mut silent = Vec::new();
    for _ in 0..1_100 {
        if let Ok(Ok(s)) =
            tokio::time::timeout(Duration::from_secs(1), TcpStream::connect(at)).await
        {
            silent.push(s);
        }
    }
    assert!(silent.len() > 1_000, "{} connected", silent.len());
    if beside {
        // Beside the flood, a viewer still gets in: a newcomer takes a silent one's place.
        let (status, text) = view(at, None).await;
        assert!(
            status.contains(" 101 ") && text.contains("serverInfo"),
            "{status}"
        );
    }
    let left = Instant::now();
    drop(silent);
    let (status, text) = view(at, None).await;
    let served = left.elapsed();
    assert!(
        status.contains(" 101 ") && text.contains("serverInfo"),
        "{status}"
    );
    (bridge, served)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silent_connections_keep_no_viewer_out_and_time_out() {
    let (bridge, served) = silent_flood(256, true).await;
    eprintln!(
        "a viewer served {} ms after 1,100 silent connections left",
        served.as_millis()
    );
    // One that never sends its upgrade is closed after the handshake deadline.
    let mut lingering = TcpStream::connect(addr(&bridge)).await.unwrap();
    let mut buf = [0u8; 16];
    let closed = tokio::time::timeout(Duration::from_secs(15), lingering.read(&mut buf)).await;
    assert!(matches!(closed, Ok(Ok(0)) | Ok(Err(_))), "{closed:?}");
}

/// With fewer descriptors than silent connections wait at once, `accept` fails with EMFILE:
/// the door survives it (the red team's flood closed the SDK's listener for good).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn out_of_descriptors_the_door_serves_again_once_they_free() {
    let (bridge, served) = silent_flood(48, false).await;
    bridge.wait_for("out of file descriptors: a viewer was turned away");
    eprintln!(
        "out of descriptors: a viewer served {} ms after the flood left",
        served.as_millis()
    );
}

/// The bridge's peak resident memory, from the kernel.
fn peak_rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

/// A masked text frame's header declaring `len` bytes, and its mask.
fn text_header(len: u64) -> Vec<u8> {
    let mut header = vec![0x81, 0x80 | 127];
    header.extend(len.to_be_bytes());
    header.extend([7, 7, 7, 7]);
    header
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixteen_viewers_sending_15_mib_messages_are_closed_before_they_are_held() {
    let daemon = Daemon::start(&[]);
    let bridge = Bridge::start(&daemon, &["--listen", "127.0.0.1:0"]);
    let at = addr(&bridge);
    let fifteen_mib = 15u64 << 20;
    let mut floods = Vec::new();
    for _ in 0..16 {
        floods.push(tokio::spawn(async move {
            let mut s = TcpStream::connect(at).await.unwrap();
            s.write_all(upgrade(None).as_bytes()).await.unwrap();
            let mut buf = vec![0u8; 64 << 10];
            // Past the 101 and serverInfo, then the message.
            let _ = s.read(&mut buf).await;
            let _ = s.write_all(&text_header(fifteen_mib)).await;
            let payload = vec![b'x'; 1 << 20];
            let mut sent = 0u64;
            while sent < fifteen_mib {
                if s.write_all(&payload).await.is_err() {
                    break;
                }
                sent += payload.len() as u64;
            }
            // Closed by the bridge: reading ends.
            loop {
                match tokio::time::timeout(Duration::from_secs(10), s.read(&mut buf)).await {
                    Ok(Ok(0)) | Ok(Err(_)) => return (sent, true),
                    Ok(Ok(_)) => {}
                    Err(_) => return (sent, false),
                }
            }
        }));
    }
    for flood in floods {
        let (sent, closed) = flood.await.unwrap();
        assert!(closed, "a 15 MiB sender was not closed ({sent} bytes sent)");
        assert!(sent < fifteen_mib, "all 15 MiB went through");
    }
    let peak = peak_rss_kib(bridge.child.id());
    eprintln!(
        "bridge peak resident {} KiB after 16 floods of 15 MiB",
        peak
    );
    assert!(peak < 50 << 10, "peak resident {peak} KiB");
    let (status, _) = view(at, None).await;
    assert!(status.contains(" 101 "), "{status}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_origin_and_one_viewer_too_many_are_refused_with_why() {
    let daemon = Daemon::start(&[]);
    let bridge = Bridge::start(
        &daemon,
        &[
            "--listen",
            "127.0.0.1:0",
            "--max-viewers",
            "2",
            "--allow-origin",
            "https://robot.example",
        ],
    );
    let at = addr(&bridge);
    let (status, text) = view(at, Some("https://evil.example")).await;
    assert!(status.starts_with("HTTP/1.1 403"), "{status}");
    assert!(
        text.contains("origin https://evil.example is not allowed"),
        "{text}"
    );
    for allowed in [
        "http://localhost:3000",
        "https://app.foxglove.dev",
        "https://robot.example",
    ] {
        let (status, _) = view(at, Some(allowed)).await;
        assert!(status.contains(" 101 "), "{allowed}: {status}");
    }
    // Two held open; the third is told the bridge is full.
    let mut held = Vec::new();
    for _ in 0..2 {
        let mut s = TcpStream::connect(at).await.unwrap();
        s.write_all(upgrade(None).as_bytes()).await.unwrap();
        let mut buf = [0u8; 1024];
        let n = s.read(&mut buf).await.unwrap();
        assert!(String::from_utf8_lossy(&buf[..n]).contains(" 101 "));
        held.push(s);
    }
    let (status, text) = view(at, None).await;
    assert!(status.starts_with("HTTP/1.1 503"), "{status}");
    assert!(
        text.contains("2 viewers are connected already (max-viewers)"),
        "{text}"
    );
    bridge.wait_for("viewer refused: 2 viewers are connected already");
    drop(held);
}
