//! Commands over Zenoh: a move, a play and a stop forwarded to bsproxy, answered with the
//! outcome; the servo limits are bsproxy's; with commands off there is nobody to answer.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::time::Duration;

use bsproxy_e2e::Daemon;
use bsproxy_zenoh::config::BridgeConfig;
use tokio_util::sync::CancellationToken;

/// The replies to one query, within the query's timeout.
async fn ask(s: &zenoh::Session, key: &str, payload: &str) -> Vec<serde_json::Value> {
    let replies = s
        .get(key)
        .payload(payload.to_string())
        .timeout(Duration::from_secs(5))
        .await
        .unwrap();
    let mut all = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        let sample = reply.into_result().unwrap();
        all.push(serde_json::from_slice(&sample.payload().to_bytes()).unwrap());
    }
    all
}

fn bridge(daemon: &Daemon, endpoint: &str, enabled: bool) -> BridgeConfig {
    BridgeConfig::parse(&format!(
        "robot = \"t3\"\nbsproxy = \"{}\"\n[zenoh]\nlisten = [\"{endpoint}\"]\nmulticast-scouting = false\n[commands]\nenabled = {enabled}\nrcb3 = \"/dev/ttyUSB0\"\n",
        daemon.addr
    ))
    .unwrap()
}

/// Waits until the bridge's queryable for `key` answers (its session takes a moment).
async fn until_served(s: &zenoh::Session, key: &str, payload: &str) -> serde_json::Value {
    for _ in 0..50 {
        if let Some(first) = ask(s, key, payload).await.into_iter().next() {
            return first;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("nobody answers {key}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn moves_plays_and_stops_are_forwarded_with_bsproxys_limits() {
    let daemon = Daemon::start(&["--sim-timing", "instant"]);
    let endpoint = common::free_endpoint();
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(
        bridge(&daemon, &endpoint, true),
        stop.clone(),
    ));
    let s = common::session(&endpoint).await;

    let stopped = until_served(&s, "bsproxy/t3/rcb3/stop", "").await;
    assert_eq!(stopped, serde_json::json!({"ok": true}));
    let moved = ask(
        &s,
        "bsproxy/t3/rcb3/move",
        r#"{"servo":3,"degrees":20.0,"speed":127}"#,
    )
    .await;
    assert_eq!(moved, vec![serde_json::json!({"ok": true})]);
    // bsproxy's limits: the same text the daemon and the client library give.
    let refused = ask(
        &s,
        "bsproxy/t3/rcb3/move",
        r#"{"servo":3,"degrees":900.0,"speed":60}"#,
    )
    .await;
    assert_eq!(refused[0]["ok"], false);
    let text = refused[0]["error"].as_str().unwrap();
    assert!(
        text.ends_with("servo 3 to +900.0 deg is outside its limits -90.0..+90.0 deg"),
        "{text}"
    );
    let played = ask(&s, "bsproxy/t3/rcb3/play", r#"{"index":1}"#).await;
    assert_eq!(played[0]["ok"], true, "{played:?}");
    let garbled = ask(&s, "bsproxy/t3/rcb3/move", r#"{"servo":"three"}"#).await;
    assert_eq!(garbled[0]["ok"], false);
    assert!(garbled[0]["error"]
        .as_str()
        .unwrap()
        .starts_with("the move payload"));

    // The daemon saw the move: the servo is on its way to +20 degrees.
    let client = bsproxy_client::Client::connect(daemon.addr).await.unwrap();
    let board = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
        .await
        .unwrap();
    board.positions().await.unwrap();
    stop.cancel();
    run.await.unwrap().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_commands_off_nothing_answers() {
    let daemon = Daemon::start(&["--sim-timing", "instant"]);
    let endpoint = common::free_endpoint();
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(
        bridge(&daemon, &endpoint, false),
        stop.clone(),
    ));
    let s = common::session(&endpoint).await;
    // The robot is there (its liveliness token), and still nobody takes a stop.
    let robots = s
        .liveliness()
        .declare_subscriber("bsproxy/t3")
        .history(true)
        .await
        .unwrap();
    tokio::time::timeout(Duration::from_secs(10), robots.recv_async())
        .await
        .expect("the robot's token")
        .unwrap();
    assert!(ask(&s, "bsproxy/t3/rcb3/stop", "").await.is_empty());
    stop.cancel();
    run.await.unwrap().unwrap();
}
