//! An independent subscriber: `examples/subscribe.py`, written against Zenoh's own Python
//! package, receives every configured stream at its rate with increasing timestamps.
//! Skipped, loudly, where `eclipse-zenoh` is not installed (failed under CI).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use bsproxy_e2e::Daemon;
use bsproxy_zenoh::config::BridgeConfig;
use tokio_util::sync::CancellationToken;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn zenohs_python_package_sees_every_stream_at_its_rate() {
    let Some(python) = bsproxy_e2e::python::with(&["zenoh"]) else {
        return;
    };
    let daemon = Daemon::start(&[]);
    let endpoint = common::free_endpoint();
    // The example configuration, on a port of the kernel's choosing.
    let example = include_str!("../bsproxy-zenoh.toml")
        .replace("127.0.0.1:9195", &daemon.addr.to_string())
        .replace("tcp/127.0.0.1:7447", &endpoint);
    let config = BridgeConfig::parse(&example).unwrap();
    let rates: Vec<(String, f64)> = config
        .streams
        .iter()
        .map(|s| (s.key(&config.robot), s.spec.rate_hz))
        .collect();
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));
    common::wait_listening(&endpoint).await;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/subscribe.py");
    let out = tokio::task::spawn_blocking(move || {
        std::process::Command::new("timeout")
            .arg("60")
            .arg(python)
            .args([script, &endpoint, "khr2", "4"])
            .output()
            .unwrap()
    })
    .await
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (key, rate) in rates {
        let stream = &report[&key];
        assert_eq!(stream["increasing"], true, "{key}: {stream}");
        let got = stream["rate_hz"].as_f64().unwrap_or(0.0);
        assert!(
            (rate * 0.9..=rate * 1.1).contains(&got),
            "{key} at {got} Hz, not {rate} ±10 %"
        );
    }
    stop.cancel();
    run.await.unwrap().unwrap();
}
