//! 10,000 connect/disconnect cycles, many opening and closing devices, leak nothing: file
//! descriptors and threads return to where they were. This test is alone in its binary so the
//! counts are its own.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::time::Duration;

use bsproxy_e2e::{Conn, Server};
use bsproxy_proto::{DevType, Request};

fn fds() -> usize {
    std::fs::read_dir("/proc/self/fd").unwrap().count()
}

fn threads() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("Threads:"))
        .unwrap()
        .trim()
        .parse()
        .unwrap()
}

/// Device threads (named `device <name>`) alive now.
fn device_threads() -> usize {
    std::fs::read_dir("/proc/self/task")
        .unwrap()
        .filter_map(Result::ok)
        .filter(|t| {
            std::fs::read_to_string(t.path().join("comm")).is_ok_and(|c| c.starts_with("device "))
        })
        .count()
}

/// Waits until every device thread has ended (each closes its resource as it goes).
async fn devices_closed() -> bool {
    for _ in 0..200 {
        if device_threads() == 0 {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    false
}

const CYCLES: usize = 10_000;
const WORKERS: usize = 8;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ten_thousand_connect_disconnect_cycles_leak_nothing() {
    // Eight workers on one address, each reconnecting before the server has seen its last
    // connection end: more than the default per-address limit at moments.
    let server = Server::start_with(|c| {
        c.max_clients = 64;
        c.max_per_address = 64;
    })
    .await;
    // Warm up: every kind of resource opened once, so lazily created pools exist already.
    {
        let mut c = server.connect().await;
        c.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
        c.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    }
    // The baseline is taken once the warm-up's devices have closed, not after a guess.
    assert!(devices_closed().await, "the warm-up's device threads end");
    let (fds_before, threads_before) = (fds(), threads());
    let mut workers = Vec::new();
    for w in 0..WORKERS {
        let addr = server.addr;
        workers.push(tokio::spawn(async move {
            for i in 0..CYCLES / WORKERS {
                let mut c = Conn::connect(addr).await;
                match i % 4 {
                    // Open a tty and go, without closing it.
                    0 => {
                        c.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
                    }
                    // Open a foot, read it, close it properly.
                    1 => {
                        let h = c.open(DevType::Foot, Some(0x11), "/dev/i2c/0").await;
                        c.pass(&Request::DevClose { handle: h }).await;
                    }
                    // Leave in the middle of a request.
                    2 if w % 2 == 0 => c.send_raw(&[0x76, 0x00]).await,
                    _ => {
                        c.pass(&Request::Version).await;
                    }
                }
            }
        }));
    }
    for w in workers {
        w.await.unwrap();
    }
    // Connections end and device threads close asynchronously: wait for the last device
    // thread to end, then every count is back exactly where it was.
    assert!(devices_closed().await, "device threads end");
    let mut settled = false;
    for _ in 0..100 {
        if fds() == fds_before && threads() == threads_before {
            settled = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(
        settled,
        "fds {fds_before} -> {}, threads {threads_before} -> {}",
        fds(),
        threads()
    );
    // And the server still works.
    let mut c = server.connect().await;
    c.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    server.stop().await;
}
