//! Hostile peers: a slowloris, a client that never reads its responses, and the honest
//! pipelining client that must not be mistaken for either.

use std::time::{Duration, Instant};

use bsproxy_e2e::{hex, Conn, Server};
use bsproxy_proto::*;
use bsproxy_server::settings::values::Secs;
use tokio::io::AsyncWriteExt;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slowloris_is_cut_off_however_slowly_it_trickles() {
    let server = Server::start_with(|c| c.frame_timeout = Secs::new(0.5)).await;
    let mut slow = server.connect().await;
    let mut other = server.connect().await;
    let started = Instant::now();
    slow.send_raw(&hex("62 00 40")).await;
    let trickle = tokio::spawn(async move {
        // One byte every 100 ms: each read is well inside the timeout, the frame never is.
        for _ in 0..60 {
            tokio::time::sleep(Duration::from_millis(100)).await;
            if slow.stream.write_all(b"x").await.is_err() {
                break;
            }
        }
        slow
    });
    for _ in 0..5 {
        other.pass(&Request::Version).await;
    }
    let mut slow = trickle.await.unwrap();
    let frame = slow.recv_frame().await;
    assert_eq!(&frame[..3], &[b'e', 0, b'F']);
    assert!(slow.closed().await);
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "cut off after about the frame timeout, not after {:?}",
        started.elapsed()
    );
    other.pass(&Request::Version).await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pipelining_client_whose_frames_straddle_reads_is_not_cut_off() {
    let server = Server::start_with(|c| c.frame_timeout = Secs::new(0.3)).await;
    let mut c = server.connect().await;
    // Frames sent in 5-byte pieces, so a partial frame is almost always pending, for well over
    // the frame timeout: progress must restart the clock.
    let mut stream = Vec::new();
    for tid in 0..=255u8 {
        Request::Loopback { data: vec![tid; 9] }
            .encode(Tid(tid), &mut stream)
            .unwrap();
    }
    let (mut rd, mut wr) = c.stream.split();
    let writer = async {
        for piece in stream.chunks(5) {
            wr.write_all(piece).await.unwrap();
            tokio::time::sleep(Duration::from_millis(4)).await;
        }
    };
    let reader = async {
        use tokio::io::AsyncReadExt;
        let mut got = 0usize;
        let mut frame = [0u8; 13];
        while got < 256 {
            rd.read_exact(&mut frame).await.unwrap();
            assert_eq!(&frame[..4], &[b'b', got as u8, b'P', 9]);
            got += 1;
        }
    };
    tokio::join!(writer, reader);
    c.pass(&Request::Version).await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_never_reads_is_cut_off_and_others_are_served() {
    let server = Server::start_with(|c| c.write_timeout = Secs::new(0.5)).await;
    let mut other = server.connect().await;
    let hog = Conn::connect(server.addr).await;
    let mut frame = vec![0x62, 0x00, 252];
    frame.extend(std::iter::repeat_n(0x55, 252));
    let flood = tokio::spawn(async move {
        let mut hog = hog;
        // Far more than the socket buffers hold; the server stops reading once its writes
        // block, so this write blocks too until the server cuts the connection.
        for _ in 0..1_000_000 {
            if hog.stream.write_all(&frame).await.is_err() {
                return true;
            }
        }
        false
    });
    for _ in 0..20 {
        other.pass(&Request::Version).await;
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let cut = tokio::time::timeout(Duration::from_secs(30), flood)
        .await
        .expect("the hog is cut off in time")
        .unwrap();
    assert!(
        cut,
        "the server closed the connection of the client that never read"
    );
    other.pass(&Request::Version).await;
    server.stop().await;
}
