//! `bsproxy-zenoh robots` finds a running bridge's robot and its streams through their
//! liveliness tokens, over an explicit endpoint with multicast off.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::time::Duration;

use bsproxy_e2e::Daemon;
use bsproxy_zenoh::config::BridgeConfig;
use tokio_util::sync::CancellationToken;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn robots_lists_the_robot_and_its_streams() {
    let daemon = Daemon::start(&["--sim-timing", "instant"]);
    let endpoint = common::free_endpoint();
    let config = BridgeConfig::parse(&format!(
        "robot = \"t5\"\nbsproxy = \"{}\"\n[zenoh]\nlisten = [\"{endpoint}\"]\nmulticast-scouting = false\n\
         [[stream]]\ndevice = \"imu\"\nname = \"body\"\npath = \"/dev/i2c-0\"\naddr = 0x71\nread = \"raw\"\nrate-hz = 10\n",
        daemon.addr
    ))
    .unwrap();
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));
    let expected = serde_json::json!({ "t5": ["bsproxy/t5/imu/body/raw"] });
    common::wait_listening(&endpoint).await;
    let mut last = String::new();
    // The bridge's tokens are declared a moment after it starts: ask until they are there.
    for _ in 0..20 {
        let out = tokio::task::spawn_blocking({
            let endpoint = endpoint.clone();
            move || {
                std::process::Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
                    .args(["robots", "--no-multicast", "--json", "--connect", &endpoint])
                    .output()
                    .unwrap()
            }
        })
        .await
        .unwrap();
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{said}");
        // A listing: Zenoh's INFO lines stay out of it, on a terminal too.
        assert!(!said.contains("INFO"), "{said}");
        last = String::from_utf8_lossy(&out.stdout).into_owned();
        if serde_json::from_str::<serde_json::Value>(&last).ok() == Some(expected.clone()) {
            stop.cancel();
            run.await.unwrap().unwrap();
            return;
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    panic!("robots said {last}");
}
