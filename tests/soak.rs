//! The soak test (ignored by default; see BENCHMARKS.md): mixed traffic from 64 clients for
//! `BSPROXY_SOAK_MINUTES` (default 2) minutes. No request may fail, and the resident set must
//! stay flat once warmed up.
//!
//! ```sh
//! BSPROXY_SOAK_MINUTES=10 cargo test --release -p bsproxy-e2e --test soak -- --ignored --nocapture
//! ```

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use bsproxy_client::Client;
use bsproxy_e2e::Server;

const CLIENTS: usize = 64;
/// Growth of the resident set allowed between the first sample after warm-up and the end.
const FLAT_BYTES: u64 = 8 * 1024 * 1024;

fn rss_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    kb * 1024
}

async fn client_loop(addr: std::net::SocketAddr, n: usize, until: Instant, done: Arc<AtomicU64>) {
    let client = Client::connect(addr).await.unwrap();
    let foot_addr = if n.is_multiple_of(2) { 0x10 } else { 0x11 };
    let foot = bsproxy_client::Foot::open(&client, "/dev/i2c-0", foot_addr)
        .await
        .unwrap();
    let imu = bsproxy_client::Imu::open(&client, "/dev/i2c/0", 0x71)
        .await
        .unwrap();
    let bus = bsproxy_client::I2cBus::open(&client, "/dev/i2c-0")
        .await
        .unwrap();
    let rcb3 = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
        .await
        .unwrap();
    let serial = bsproxy_client::SerialPort::open(&client, "/dev/ttyS0")
        .await
        .unwrap();
    let mut i = 0u64;
    while Instant::now() < until {
        let payload = format!("client {n} request {i}").into_bytes();
        match i % 8 {
            0..=2 => assert_eq!(client.loopback(&payload).await.unwrap(), payload),
            3 => assert!(foot.raw().await.unwrap().iter().all(|&v| v <= 255)),
            4 => {
                imu.raw().await.unwrap();
            }
            5 => {
                bus.write_read(0x50, &[0x00], 4).await.unwrap();
            }
            6 if n.is_multiple_of(8) => {
                rcb3.positions().await.unwrap();
            }
            7 if n % 16 == 1 => {
                serial.transaction(&payload, payload.len()).await.unwrap();
            }
            _ => {
                client.version().await.unwrap();
            }
        }
        i += 1;
        done.fetch_add(1, Ordering::Relaxed);
    }
}

#[tokio::test(flavor = "multi_thread")]
#[ignore = "runs for minutes; see BENCHMARKS.md"]
async fn soak_mixed_traffic_from_64_clients() {
    let minutes: f64 = std::env::var("BSPROXY_SOAK_MINUTES")
        .ok()
        .and_then(|m| m.parse().ok())
        .unwrap_or(2.0);
    let total = Duration::from_secs_f64(minutes * 60.0);
    let server = Server::start_with(|c| {
        c.max_clients = CLIENTS + 4;
        c.max_per_address = CLIENTS + 4;
    })
    .await;
    let start = Instant::now();
    let until = start + total;
    let done = Arc::new(AtomicU64::new(0));
    let tasks: Vec<_> = (0..CLIENTS)
        .map(|n| tokio::spawn(client_loop(server.addr, n, until, Arc::clone(&done))))
        .collect();
    // Warm-up: a fifth of the run; then sample the resident set.
    tokio::time::sleep(total / 5).await;
    let baseline = rss_bytes();
    let mut peak = baseline;
    while Instant::now() < until {
        tokio::time::sleep(Duration::from_secs(5).min(total / 10)).await;
        peak = peak.max(rss_bytes());
    }
    for t in tasks {
        t.await.expect("a client failed a request");
    }
    let requests = done.load(Ordering::Relaxed);
    println!(
        "soak: {requests} requests in {:.0} s ({:.0}/s) from {CLIENTS} clients, none failed; RSS {} KiB after warm-up, peak {} KiB",
        start.elapsed().as_secs_f64(),
        requests as f64 / start.elapsed().as_secs_f64(),
        baseline / 1024,
        peak / 1024
    );
    assert!(
        peak <= baseline + FLAT_BYTES,
        "memory grew from {baseline} to {peak} bytes"
    );
    server.stop().await;
}
