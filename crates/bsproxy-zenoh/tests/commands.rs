//! Commands over Zenoh: a move, a play, a stop and a keep-alive forwarded to bsproxy, answered
//! with the outcome; the servo limits and the failsafe are bsproxy's (a commander that vanishes
//! mid-move is stopped as a TCP controller is); with commands off there is nobody to answer.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::time::{Duration, Instant};

use bsproxy_client::proto::device::servo_limits::degrees_to_raw;
use bsproxy_e2e::{Daemon, Scratch};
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
    bridge_with(daemon, endpoint, enabled, "")
}

/// A bridge configuration with `streams` (TOML `[[stream]]` tables) besides the commands.
fn bridge_with(daemon: &Daemon, endpoint: &str, enabled: bool, streams: &str) -> BridgeConfig {
    BridgeConfig::parse(&format!(
        "robot = \"t3\"\nbsproxy = \"{}\"\n{streams}[zenoh]\nlisten = [\"{endpoint}\"]\nmulticast-scouting = false\n[commands]\nenabled = {enabled}\nrcb3 = \"/dev/ttyUSB0\"\n",
        daemon.addr
    ))
    .unwrap()
}

/// Servo 3's position, read by a client of the daemon's own.
async fn servo_3(board: &bsproxy_client::Rcb3) -> u16 {
    board.positions().await.unwrap()[3]
}

/// When servo 3 first showed the position it then held for 300 ms, and that position.
async fn settled(board: &bsproxy_client::Rcb3) -> (Instant, u16) {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut since = (Instant::now(), servo_3(board).await);
    loop {
        let now = Instant::now();
        let p = servo_3(board).await;
        if p != since.1 {
            since = (now, p);
        } else if now.duration_since(since.0) >= Duration::from_millis(300) {
            return since;
        }
        assert!(now < deadline, "servo 3 never held still");
    }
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

    // The daemon saw the move: servo 3 went to +20 degrees, then the play moved the robot.
    let client = bsproxy_client::Client::connect(daemon.addr).await.unwrap();
    let board = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
        .await
        .unwrap();
    let moved = ask(&s, "bsproxy/t3/rcb3/move", r#"{"servo":3,"degrees":21.0}"#).await;
    assert_eq!(
        moved,
        vec![serde_json::json!({"ok": true})],
        "the speed defaults"
    );
    assert_eq!(settled(&board).await.1, degrees_to_raw(21.0).unwrap().get());
    // A keep-alive says whether the bridge holds a lease: there is no failsafe here.
    let kept = ask(&s, "bsproxy/t3/rcb3/keepalive", "").await;
    assert_eq!(kept, vec![serde_json::json!({"ok": true, "lease": false})]);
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
    // The robot is there (its liveliness token, declared once any commands are), and still
    // nobody takes a stop.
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

/// The daemon with a failsafe on the RCB-3 (stop after `LEASE` without a move or a
/// keep-alive), on the robot's timing.
const LEASE: Duration = Duration::from_millis(500);

fn with_failsafe(scratch: &Scratch) -> Daemon {
    let config = scratch.file(
        "bsproxy.toml",
        &format!(
            "failsafe = {{ \"/dev/ttyUSB0\" = {{ timeout-ms = {}, action = \"stop\" }} }}\n",
            LEASE.as_millis()
        ),
    );
    Daemon::start(&["--config", config.to_str().unwrap()])
}

/// The bridge also samples the RCB-3's positions at 50 Hz: its polling keeps no lease.
const POSITIONS: &str = "[[stream]]\ndevice = \"rcb3\"\nname = \"body\"\npath = \"/dev/ttyUSB0\"\nread = \"positions\"\nrate-hz = 50\n";

const SLOW: &str = r#"{"servo":3,"degrees":90.0,"speed":10}"#;

/// The daemon with its failsafe, the bridge with commands and the positions stream, and the
/// board as a client of the daemon's own sees it.
struct Commanded {
    _scratch: Scratch,
    _daemon: Daemon,
    endpoint: String,
    stop: CancellationToken,
    run: tokio::task::JoinHandle<Result<(), bsproxy_zenoh::BridgeError>>,
    _client: bsproxy_client::Client,
    board: bsproxy_client::Rcb3,
}

impl Commanded {
    async fn start(tag: &str) -> Commanded {
        let scratch = Scratch::new(tag);
        let daemon = with_failsafe(&scratch);
        let endpoint = common::free_endpoint();
        let stop = CancellationToken::new();
        let run = tokio::spawn(bsproxy_zenoh::run(
            bridge_with(&daemon, &endpoint, true, POSITIONS),
            stop.clone(),
        ));
        let client = bsproxy_client::Client::connect(daemon.addr).await.unwrap();
        let board = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
            .await
            .unwrap();
        Commanded {
            _scratch: scratch,
            _daemon: daemon,
            endpoint,
            stop,
            run,
            _client: client,
            board,
        }
    }

    async fn stop(self) {
        self.stop.cancel();
        self.run.await.unwrap().unwrap();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_commander_that_vanishes_mid_move_is_stopped_within_the_timeout() {
    let robot = Commanded::start("zenoh-vanish").await;
    let board = &robot.board;
    let home = servo_3(board).await;
    let commander = common::session(&robot.endpoint).await;
    let moved = until_served(&commander, "bsproxy/t3/rcb3/move", SLOW).await;
    let commanded = Instant::now();
    assert_eq!(moved, serde_json::json!({"ok": true}));
    let deadline = Instant::now() + Duration::from_secs(10);
    while servo_3(board).await == home {
        assert!(Instant::now() < deadline, "the servo never moved");
    }
    // The commander's session closes mid-move.
    commander.close().await.unwrap();
    let gone = Instant::now();
    let (at, pos) = settled(board).await;
    assert!(
        pos < degrees_to_raw(90.0).unwrap().get(),
        "it ran to its target"
    );
    assert!(
        at <= gone + LEASE + Duration::from_millis(100),
        "stopped {:?} after the commander went",
        at.duration_since(gone)
    );
    assert!(
        at + Duration::from_millis(100) >= commanded + LEASE,
        "stopped early, {:?} after the move",
        at.duration_since(commanded)
    );
    robot.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_commander_that_keeps_the_lease_alive_keeps_control() {
    let robot = Commanded::start("zenoh-keepalive").await;
    let commander = common::session(&robot.endpoint).await;
    until_served(&commander, "bsproxy/t3/rcb3/move", SLOW).await;
    let target = degrees_to_raw(90.0).unwrap().get();
    let deadline = Instant::now() + Duration::from_secs(10);
    while servo_3(&robot.board).await != target {
        let kept = ask(&commander, "bsproxy/t3/rcb3/keepalive", "").await;
        assert_eq!(kept, vec![serde_json::json!({"ok": true, "lease": true})]);
        assert!(Instant::now() < deadline, "stopped although kept alive");
    }
    robot.stop().await;
}
