//! The live view, with an outside Foxglove viewer (`viewer.py`, the `websockets` package):
//! serverInfo, every channel advertised with its JSON Schema, the binary message frames at each
//! stream's rate with increasing timestamps; and the same beside hostile and stalled viewers.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use bsproxy_e2e::Daemon;
use common::{python, report, report_with, Bridge, RATES};
use serde_json::Value;

fn check_rates(seen: &Value, seconds: f64) {
    for (topic, rate) in RATES {
        let n = seen["counts"][topic].as_f64().unwrap_or(0.0);
        let expected = rate * seconds;
        assert!(
            (n - expected).abs() <= expected * 0.1,
            "{topic}: {n} messages in {seconds:.2} s, expected {expected:.0} ± 10 %"
        );
        assert_eq!(
            seen["increasing"][topic], true,
            "{topic}: timestamps went back"
        );
        assert_eq!(
            seen["counts"][format!("{topic}/status")]
                .as_u64()
                .map(|n| n > 0),
            Some(true)
        );
    }
}

#[test]
fn a_viewer_sees_every_stream_at_its_rate_with_its_schema() {
    let Some(py) = python(&["websockets"]) else {
        return;
    };
    let daemon = Daemon::start(&[]);
    let bridge = Bridge::start(&daemon, &["--listen", "127.0.0.1:0"]);
    let ws = bridge.ws.clone().unwrap();
    let seen = report(&py, "viewer.py", &[&ws, "3"]);
    assert_eq!(seen["server"], "bsproxy");
    assert_eq!(seen["subprotocol"], "foxglove.sdk.v1");
    let channels = seen["channels"].as_array().unwrap();
    // Four streams with their statuses, and the 3D scene's five (tests/robot.rs).
    assert_eq!(channels.len(), 8 + 5, "{channels:?}");
    let foot = channels
        .iter()
        .find(|c| c["topic"] == "/foot/left/calibrated")
        .unwrap();
    assert_eq!(foot["encoding"], "json");
    assert_eq!(foot["schemaEncoding"], "jsonschema");
    assert_eq!(foot["schema"]["properties"]["cop"]["type"][0], "object");
    let joints = &seen["sample"]["/rcb3/body/positions"];
    assert_eq!(joints["name"][0], "head yaw");
    assert_eq!(joints["name"][12], "left knee");
    assert_eq!(joints["name"][15], "unused 15");
    assert_eq!(joints["position"].as_array().unwrap().len(), 24);
    let imu = &seen["sample"]["/imu/body/calibrated"];
    assert!(imu["z"].as_f64().is_some());
    assert_eq!(seen["sample"]["/imu/body/calibrated/status"]["ok"], true);
    check_rates(&seen, seen["seconds"].as_f64().unwrap());
}

#[test]
fn hostile_and_stalled_viewers_slow_nobody() {
    let Some(py) = python(&["websockets"]) else {
        return;
    };
    let daemon = Daemon::start(&[]);
    let bridge = Bridge::start(&daemon, &["--listen", "127.0.0.1:0"]);
    let ws = bridge.ws.clone().unwrap();
    let seen = report(&py, "viewer.py", &[&ws, "3", "--hostile", "--stalled", "3"]);
    // Each bad message was answered (or the connection closed), and the bridge lives on.
    let answers = seen["hostile"].as_array().unwrap();
    assert!(!answers.is_empty(), "no status for any bad message");
    check_rates(&seen, seen["seconds"].as_f64().unwrap());
    let again = report(&py, "viewer.py", &[&ws, "1"]);
    assert!(again["counts"]["/foot/left/calibrated"].as_u64().unwrap() > 50);
}

#[test]
fn over_tls_a_viewer_that_trusts_the_robots_ca_sees_the_streams() {
    let Some(py) = python(&["websockets"]) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("bsproxy-foxglove-tls-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let robot_dir = dir.join("robot");
    bsproxy_e2e::certs::cli(&["cert", "init", robot_dir.to_str().unwrap()]);
    let daemon = Daemon::start(&[]);
    let bridge = Bridge::start(
        &daemon,
        &[
            "--listen",
            "127.0.0.1:0",
            "--server-tls-dir",
            robot_dir.to_str().unwrap(),
        ],
    );
    let ws = bridge.ws.clone().unwrap();
    assert!(ws.starts_with("wss://"), "{ws}");
    let ca = robot_dir.join("ca.pem");
    let seen = report_with(
        &py,
        "viewer.py",
        &[&ws, "1"],
        &[("BSPROXY_CA", ca.to_str().unwrap())],
    );
    assert!(
        seen["counts"]["/foot/left/calibrated"].as_u64().unwrap() > 50,
        "{seen}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bridge started before its daemon (as a service started with the robot may be) waits for
/// it, saying so once, and serves once it is up.
#[test]
fn a_bridge_started_first_waits_for_its_daemon() {
    let Some(py) = python(&["websockets"]) else {
        return;
    };
    let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = free.local_addr().unwrap().to_string();
    drop(free);
    let mut bridge = Bridge::spawn(&addr, &["--listen", "127.0.0.1:0"], None);
    bridge.wait_for("is not up yet");
    let _daemon = Daemon::start_on(&addr, &[]);
    bridge.ready();
    let ws = bridge.ws.clone().unwrap();
    let seen = report(&py, "viewer.py", &[&ws, "1"]);
    assert!(
        seen["counts"]["/foot/left/calibrated"].as_u64().unwrap() > 50,
        "{seen}"
    );
    // Said once, not per stream or per try.
    let said: Vec<String> = bridge.lines.try_iter().collect();
    assert!(
        !said.iter().any(|l| l.contains("is not up yet")),
        "{said:?}"
    );
}
