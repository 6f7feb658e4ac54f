//! What the bridge's tests and its fan-out bench share: an endpoint on this machine, the
//! bridge's configuration for the simulated robot's four streams, the wait for the bridge to
//! listen there, and a subscriber session that connects to it (multicast off).

#![allow(dead_code, clippy::unwrap_used)]

use std::time::{Duration, Instant};

/// An endpoint nobody listens on: a port the kernel picked for a socket bound to 127.0.0.1:0,
/// read back and released.
pub fn free_endpoint() -> String {
    free_endpoint_of("tcp")
}

/// [`free_endpoint`] for `protocol` (`tcp`, `tls`).
pub fn free_endpoint_of(protocol: &str) -> String {
    let probe = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    format!(
        "{protocol}/127.0.0.1:{}",
        probe.local_addr().unwrap().port()
    )
}

/// A bridge configuration: `robot` in front of the daemon at `bsproxy`, listening on
/// `endpoint` with multicast off, sampling both feet (raw), the IMU (calibrated) and the
/// RCB-3 positions at 100 Hz.
pub fn robot_streams(robot: &str, bsproxy: std::net::SocketAddr, endpoint: &str) -> String {
    let stream = |device: &str, name: &str, path: &str, addr: &str, read: &str| {
        format!(
            "[[stream]]\ndevice = \"{device}\"\nname = \"{name}\"\npath = \"{path}\"\n{addr}read = \"{read}\"\nrate-hz = 100\n"
        )
    };
    format!(
        "robot = \"{robot}\"\nbsproxy = \"{bsproxy}\"\n[zenoh]\nlisten = [\"{endpoint}\"]\nmulticast-scouting = false\n{}{}{}{}",
        stream("foot", "left", "/dev/i2c-0", "addr = 0x10\n", "raw"),
        stream("foot", "right", "/dev/i2c-0", "addr = 0x11\n", "raw"),
        stream("imu", "body", "/dev/i2c-0", "addr = 0x71\n", "calibrated"),
        stream("rcb3", "body", "/dev/ttyUSB0", "", "positions"),
    )
}

/// Waits (bounded) until something accepts on `endpoint`: the bridge's session is up. A
/// subscriber that connected earlier would retry on Zenoh's backoff, seconds later.
pub async fn wait_listening(endpoint: &str) {
    let addr = endpoint
        .split_once('/')
        .map_or(endpoint, |(_, addr)| addr)
        .to_string();
    let until = Instant::now() + Duration::from_secs(20);
    while tokio::net::TcpStream::connect(&addr).await.is_err() {
        assert!(Instant::now() < until, "nothing listens on {endpoint}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// A peer session connected to `endpoint` only, once the bridge listens there.
pub async fn session(endpoint: &str) -> zenoh::Session {
    session_as("peer", endpoint).await
}

/// A session in `mode` (`peer`, `client`) connected to `endpoint` only, once the bridge
/// listens there.
pub async fn session_as(mode: &str, endpoint: &str) -> zenoh::Session {
    wait_listening(endpoint).await;
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", &format!("\"{mode}\"")).unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
        .unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    zenoh::open(c).await.unwrap()
}
