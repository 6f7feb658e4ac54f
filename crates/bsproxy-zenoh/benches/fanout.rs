//! `cargo bench -p bsproxy-zenoh --bench fanout`: one bridge process sampling both feet, the
//! IMU and the RCB-3 at 100 Hz in front of `bsproxy --sim`, ten subscribers (each its own
//! session, on 127.0.0.1, multicast off). Over a window they all listen through: the samples
//! each subscriber got of each stream and how many fewer than the best of them (lost), the
//! bus operations the daemon counted, and the bridge's CPU time per sample published.
//! `FANOUT_SECONDS` sets the window (default 10); `BSPROXY_BIN` the daemon. `FANOUT_ROS2=1`
//! publishes the four streams as ROS 2 topics too (`[ros2]`), and every subscriber takes
//! those as well: the cost of the second publication of each reading.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bsproxy_e2e::Daemon;

#[path = "../tests/common/mod.rs"]
mod common;

/// CPU time of a process so far (user + system), from /proc.
fn cpu(pid: u32) -> Duration {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // Fields after the command's closing parenthesis; utime and stime are the 12th and 13th.
    let rest = stat.rsplit_once(')').unwrap().1;
    let fields: Vec<u64> = rest
        .split_whitespace()
        .filter_map(|f| f.parse().ok())
        .collect();
    // SAFETY: sysconf with a valid name only reads.
    let ticks = u64::try_from(unsafe { libc::sysconf(libc::_SC_CLK_TCK) })
        .unwrap_or(100)
        .max(1);
    Duration::from_millis((fields[10] + fields[11]) * 1000 / ticks)
}

fn bus_ops(daemon: &Daemon) -> f64 {
    bsproxy_e2e::metric(
        &daemon.metrics_page(),
        "bsproxy_device_operations_total{resource=\"/dev/i2c-0\"}",
    )
    .unwrap_or(0.0)
}

fn main() {
    let seconds: u64 = std::env::var("FANOUT_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let daemon = Daemon::start(&["--metrics-listen", "127.0.0.1:0"]);
    let endpoint = common::free_endpoint();
    let ros2 = std::env::var("FANOUT_ROS2").is_ok_and(|v| v == "1");
    let mut config = common::robot_streams("bench", daemon.addr, &endpoint);
    if ros2 {
        config += "[ros2]\nnamespace = \"/bench\"\n";
        for (stream, topic) in [
            ("foot/left/raw", "foot/left"),
            ("foot/right/raw", "foot/right"),
            ("imu/body/calibrated", "imu"),
            ("rcb3/body/positions", "joint_states"),
        ] {
            config += &format!("[[ros2.topic]]\nstream = \"{stream}\"\nname = \"{topic}\"\n");
        }
    }
    let file = std::env::temp_dir().join(format!("bsproxy-fanout-{}.toml", std::process::id()));
    std::fs::write(&file, config).unwrap();
    let mut bridge = std::process::Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
        .arg("--config")
        .arg(&file)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let counting = Arc::new(AtomicBool::new(false));
    let counts: Arc<Mutex<Vec<BTreeMap<String, u64>>>> =
        Arc::new(Mutex::new(vec![BTreeMap::new(); 10]));
    let (cpu_used, ops, samples) = runtime.block_on(async {
        let mut sessions = Vec::new();
        for i in 0..10 {
            let session = common::session(&endpoint).await;
            let keys: &[&str] = if ros2 {
                &["bsproxy/bench/*/*/*", "0/bench/**"]
            } else {
                &["bsproxy/bench/*/*/*"]
            };
            for key in keys {
                let sub = session.declare_subscriber(*key).await.unwrap();
                let (counting, counts) = (Arc::clone(&counting), Arc::clone(&counts));
                tokio::spawn(async move {
                    while let Ok(s) = sub.recv_async().await {
                        if counting.load(Ordering::Acquire) {
                            // A ROS 2 topic by its name, not its 120-character key.
                            let key = s.key_expr().as_str();
                            let name = match key.strip_prefix("0/") {
                                Some(rest) => {
                                    let topic: Vec<&str> =
                                        rest.split('/').take_while(|p| !p.contains("::")).collect();
                                    format!("ros2 /{}", topic.join("/"))
                                }
                                None => key.to_string(),
                            };
                            *counts.lock().unwrap()[i].entry(name).or_default() += 1;
                        }
                    }
                });
            }
            sessions.push(session);
        }
        // Settle: every stream flowing to every subscriber.
        tokio::time::sleep(Duration::from_secs(2)).await;
        let (cpu0, ops0) = (cpu(bridge.id()), bus_ops(&daemon));
        counting.store(true, Ordering::Release);
        tokio::time::sleep(Duration::from_secs(seconds)).await;
        counting.store(false, Ordering::Release);
        let (cpu1, ops1) = (cpu(bridge.id()), bus_ops(&daemon));
        let samples: u64 = counts
            .lock()
            .unwrap()
            .iter()
            .map(|c| c.values().copied().max().unwrap_or(0))
            .max()
            .unwrap_or(0);
        drop(sessions);
        (cpu1 - cpu0, ops1 - ops0, samples)
    });
    let _ = bridge.kill();
    let _ = bridge.wait();
    let _ = std::fs::remove_file(&file);
    let counts = counts.lock().unwrap();
    let keys: Vec<String> = counts
        .iter()
        .flat_map(|c| c.keys().cloned())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    println!("fan-out: 4 streams at 100 Hz, 10 subscribers, {seconds} s window");
    println!(
        "{:<36} {:>9} {:>9} {:>9}",
        "stream", "min/sub", "max/sub", "rate Hz"
    );
    let mut published = 0;
    let mut readings = 0;
    for key in &keys {
        let got: Vec<u64> = counts
            .iter()
            .map(|c| c.get(key).copied().unwrap_or(0))
            .collect();
        let (min, max) = (*got.iter().min().unwrap(), *got.iter().max().unwrap());
        published += max;
        if !key.starts_with("ros2 ") {
            readings += max;
        }
        println!(
            "{key:<36} {min:>9} {max:>9} {:>9.1}",
            max as f64 / seconds as f64
        );
    }
    let lost: u64 = keys
        .iter()
        .map(|k| {
            let got: Vec<u64> = counts
                .iter()
                .map(|c| c.get(k).copied().unwrap_or(0))
                .collect();
            let max = *got.iter().max().unwrap();
            got.iter().map(|g| max - g).sum::<u64>()
        })
        .sum();
    println!(
        "samples delivered: {} (10 × {published}); behind the best subscriber: {lost}",
        published * 10
    );
    println!(
        "bus operations on /dev/i2c-0 in the window: {ops} (the three I2C streams published {})",
        readings
            - counts
                .iter()
                .filter_map(|c| c.get("bsproxy/bench/rcb3/body/positions"))
                .max()
                .copied()
                .unwrap_or(0)
    );
    println!(
        "bridge CPU: {:.0} ms in {seconds} s, {:.1} us per sample published, {:.1} us per reading ({samples} max per stream)",
        cpu_used.as_secs_f64() * 1000.0,
        cpu_used.as_secs_f64() * 1e6 / published.max(1) as f64,
        cpu_used.as_secs_f64() * 1e6 / readings.max(1) as f64
    );
}
