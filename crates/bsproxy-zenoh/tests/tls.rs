//! The bridge reaches bsproxy over TLS with a client certificate, as a laptop would.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use bsproxy_e2e::{cli_path, Daemon};
use bsproxy_zenoh::config::BridgeConfig;
use tokio_util::sync::CancellationToken;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_bridge_samples_through_the_tls_listener() {
    let dir = std::env::temp_dir().join(format!("bsproxy-zenoh-tls-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let robot = dir.join("robot");
    for args in [
        vec!["cert", "init", robot.to_str().unwrap()],
        vec!["cert", "client", robot.to_str().unwrap(), "bridge"],
    ] {
        let out = std::process::Command::new(cli_path())
            .args(&args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let daemon = Daemon::start(&[
        "--tls-listen",
        "127.0.0.1:0",
        "--tls-dir",
        robot.to_str().unwrap(),
    ]);
    let endpoint = common::free_endpoint();
    let config = BridgeConfig::parse(&format!(
        "robot = \"t6\"\nbsproxy = \"bsproxy+tls://{}\"\ntls-dir = \"{}\"\n[zenoh]\nlisten = [\"{endpoint}\"]\nmulticast-scouting = false\n\
         [[stream]]\ndevice = \"imu\"\nname = \"body\"\npath = \"/dev/i2c-0\"\naddr = 0x71\nread = \"raw\"\nrate-hz = 20\n",
        daemon.tls_addr(),
        robot.join("clients/bridge").display()
    ))
    .unwrap();
    let stop = CancellationToken::new();
    let mut run = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));
    let session = common::session(&endpoint).await;
    let sub = session
        .declare_subscriber("bsproxy/t6/imu/body/raw")
        .await
        .unwrap();
    // A bridge that stopped (it could not reach bsproxy) says why instead of a bare timeout.
    let sample = tokio::select! {
        ended = &mut run => panic!("the bridge ended: {ended:?}"),
        sample = tokio::time::timeout(Duration::from_secs(10), sub.recv_async()) => {
            sample.expect("a sample over TLS within 10 s").unwrap()
        }
    };
    let v: serde_json::Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
    assert_eq!(v["values"].as_array().map(Vec::len), Some(3), "{v}");
    assert!(daemon
        .wait_for_line("connected over TLS")
        .is_some_and(|l| l.contains("CN=bridge")));
    stop.cancel();
    run.await.unwrap().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
