//! Issue 38: ROS 2 drives the robot through `[ros2.commands]`. `ros2_commander.py`, an
//! outside commander written from rmw_zenoh's published format (Zenoh's Python package,
//! rosbags), publishes joint commands and trajectories as `ros2 topic pub` does and calls the
//! services as `ros2 service call` does; the servos are read back through the daemon. Then the
//! rules: what is refused moves nothing, the commanding publisher's end lets the failsafe run
//! at once, and peers that may not command (an unlisted certificate, a plain local link when
//! local peers may not) move nothing.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use bsproxy_client::proto::khr2;
use bsproxy_client::{Client, Rcb3};
use bsproxy_e2e::Daemon;
use bsproxy_zenoh::config::BridgeConfig;
use serde_json::{json, Value};
use tokio::io::{AsyncBufReadExt, AsyncWriteExt};
use tokio_util::sync::CancellationToken;

const COMMANDER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/ros2_commander.py");

/// A running `ros2_commander.py`.
struct Commander {
    _child: tokio::process::Child,
    stdin: tokio::process::ChildStdin,
    out: tokio::io::Lines<tokio::io::BufReader<tokio::process::ChildStdout>>,
}

impl Commander {
    /// Starts it on `endpoint` (with `tls`: the CA and a client directory) and reads whether
    /// it found the bridge's subscribers.
    async fn start(python: &Path, endpoint: &str, tls: &[&str]) -> (Commander, Value) {
        common::wait_listening(endpoint).await;
        let mut child = tokio::process::Command::new(python)
            .args([COMMANDER, endpoint, "7", "/khr2"])
            .args(tls)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .unwrap();
        let stdin = child.stdin.take().unwrap();
        let out = tokio::io::BufReader::new(child.stdout.take().unwrap()).lines();
        let mut c = Commander {
            _child: child,
            stdin,
            out,
        };
        let ready = c.answer().await;
        (c, ready)
    }

    async fn answer(&mut self) -> Value {
        let line = tokio::time::timeout(Duration::from_secs(60), self.out.next_line()).await;
        let line = line.unwrap().unwrap().expect("ros2_commander.py ended");
        serde_json::from_str(&line).unwrap()
    }

    async fn step(&mut self, step: Value) -> Value {
        self.stdin
            .write_all(format!("{step}\n").as_bytes())
            .await
            .unwrap();
        self.answer().await
    }
}

/// `[ros2]` with the joint states and its commands; `commands` the section's extra lines.
fn ros2(commands: &str) -> String {
    format!(
        "[ros2]\ndomain-id = 7\nnamespace = \"/khr2\"\n[[ros2.topic]]\nstream = \"rcb3/body/positions\"\n\
         name = \"joint_states\"\n[ros2.commands]\nenabled = true\nmotions = [\"0-2\"]\n{commands}"
    )
}

/// The bridge as the robot's router on `endpoint`, with `extra` (the `[ros2]` part).
async fn bridge(
    daemon: &Daemon,
    endpoint: &str,
    extra: &str,
) -> (CancellationToken, tokio::task::JoinHandle<()>) {
    let text = common::robot_streams("khr2", daemon.addr, endpoint)
        .replace("[zenoh]\n", "[zenoh]\nmode = \"router\"\n")
        + extra;
    let config = BridgeConfig::parse(&text).unwrap();
    let stop = CancellationToken::new();
    let run = tokio::spawn({
        let stop = stop.clone();
        async move { bsproxy_zenoh::run(config, stop).await.unwrap() }
    });
    (stop, run)
}

/// The joint's angle now, through the daemon.
async fn angle(board: &Rcb3, joint: &khr2::Joint) -> f64 {
    let raw = board.positions().await.unwrap();
    joint.radians(raw[usize::from(joint.channel)])
}

/// Waits (bounded) until `joint` is within 0.02 rad of `radians`; whether it got there.
async fn reaches(board: &Rcb3, joint: &khr2::Joint, radians: f64) -> bool {
    let until = Instant::now() + Duration::from_secs(10);
    while Instant::now() < until {
        if (angle(board, joint).await - radians).abs() < 0.02 {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    false
}

async fn status(endpoint: &str) -> Value {
    let session = common::session_as("client", endpoint).await;
    let replies = session
        .get("bsproxy/khr2/ros2/commands/status")
        .timeout(Duration::from_secs(5))
        .await
        .unwrap();
    let reply = replies.recv_async().await.unwrap();
    let bytes = reply.result().unwrap().payload().to_bytes().into_owned();
    serde_json::from_slice(&bytes).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_ros2_node_drives_the_robot_as_rmw_zenoh_would() {
    let Some(python) = bsproxy_e2e::python::with(&["zenoh", "rosbags", "xxhash"]) else {
        return;
    };
    let scratch = bsproxy_e2e::Scratch::new("ros2-commands");
    // A failsafe slower than the test: only the commander's going can make it run in time.
    let file = scratch.file(
        "bsproxy.toml",
        "failsafe = { \"/dev/ttyUSB0\" = { timeout-ms = 60000, action = \"stop\" } }\n",
    );
    let daemon = Daemon::start(&["--config", file.to_str().unwrap()]);
    daemon.wait_for_line("failsafe at start").unwrap();
    let endpoint = common::free_endpoint();
    let (stop, run) = bridge(&daemon, &endpoint, &ros2("")).await;
    let robot = Client::connect(&daemon.addr.to_string()).await.unwrap();
    let board = Rcb3::open(&robot, "/dev/ttyUSB0").await.unwrap();
    let (mut ros, ready) = Commander::start(&python, &endpoint, &[]).await;
    assert_eq!(
        ready,
        json!({ "ready": true }),
        "the MS tokens were not in the graph"
    );

    // A joint command moves the joint it names, by its URDF name, in radians.
    let knee = &khr2::LEFT_KNEE;
    let hip = &khr2::LEFT_HIP_ROLL;
    let step =
        json!({ "op": "command", "names": ["left_knee"], "positions": [0.6], "velocities": [3.0] });
    ros.step(step).await;
    assert!(
        reaches(&board, knee, 0.6).await,
        "the knee is at {}",
        angle(&board, knee).await
    );

    // One joint past its limit, or a name the robot has not: nothing of it moves.
    let before = angle(&board, hip).await;
    let past = json!({ "op": "command", "names": ["left_hip_roll", "left_knee"], "positions": [0.2, -1.0] });
    ros.step(past).await;
    let unknown =
        json!({ "op": "command", "names": ["left_hip_roll", "tail"], "positions": [0.2, 0.1] });
    ros.step(unknown).await;
    // Without rmw_zenoh's attachment, as rmw_zenoh drops it.
    let bare = json!({ "op": "raw", "topic": "joint_command", "payload": "00010000", "attachment": false });
    ros.step(bare).await;
    let counts = status(&endpoint).await;
    assert_eq!(counts["refused"], 3, "{counts}");
    assert_eq!(counts["done"], 1, "{counts}");
    assert!(
        (angle(&board, hip).await - before).abs() < 0.02,
        "the hip moved"
    );

    // The services answer as ros2 service call reads them: success, words, paired by seq.
    let stopped = ros.step(json!({ "op": "call", "service": "stop" })).await;
    assert_eq!(
        stopped["replies"].as_array().map(Vec::len),
        Some(1),
        "{stopped}"
    );
    let reply = &stopped["replies"][0];
    assert_eq!(
        (reply["success"].clone(), reply["message"].clone()),
        (json!(true), json!("stopped"))
    );
    assert_eq!(reply["seq"], reply["sent_seq"], "{reply}");
    assert_eq!(reply["gid_paired"], true, "{reply}");
    let played = ros
        .step(json!({ "op": "call", "service": "play/motion_1" }))
        .await;
    assert_eq!(played["replies"][0]["success"], true, "{played}");
    assert_eq!(played["replies"][0]["message"], "playing motion 1");

    // A trajectory: the knee at 0.3 by 0.5 s and 1.0 by 1.5 s; a new one replaces it.
    tokio::time::sleep(Duration::from_secs(2)).await;
    let t = json!({ "op": "trajectory", "names": ["left_knee"], "points": [[[0.3], 0.5], [[1.0], 1.5]] });
    ros.step(t).await;
    assert!(
        reaches(&board, knee, 1.0).await,
        "the trajectory left the knee at {}",
        angle(&board, knee).await
    );

    // The commander's node ends: its MP token goes, the bridge lets the lease go, and the
    // daemon's failsafe runs now, not a minute later.
    let gone = Instant::now();
    ros.step(json!({ "op": "drop" })).await;
    let line = daemon
        .wait_for_line("failsafe: the controlling client went away")
        .expect("no failsafe when the commanding publisher went away");
    assert!(gone.elapsed() < Duration::from_secs(10), "{line}");
    stop.cancel();
    run.await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_the_listed_certificate_commands() {
    let Some(python) = bsproxy_e2e::python::with(&["zenoh", "rosbags", "xxhash"]) else {
        return;
    };
    let certs = bsproxy_e2e::certs::Certs::new("ros2-commanders", &["alice", "mallory"]);
    let daemon = Daemon::start(&[]);
    let tls = common::free_endpoint_of("tls");
    let local = common::free_endpoint();
    let text = format!(
        "robot = \"khr2\"\nbsproxy = \"{}\"\n\
         [[stream]]\ndevice = \"rcb3\"\nname = \"body\"\npath = \"/dev/ttyUSB0\"\nread = \"positions\"\nrate-hz = 20\n\
         [zenoh]\nmode = \"router\"\nlisten = [\"{tls}\", \"{local}\"]\nmulticast-scouting = false\n\
         [zenoh.tls]\ndir = \"{}\"\n{}",
        daemon.addr,
        certs.robot.display(),
        ros2("allow = [\"alice\"]\nallow-local = false\n")
    );
    let config = BridgeConfig::parse(&text).unwrap();
    let stop = CancellationToken::new();
    let run = tokio::spawn({
        let stop = stop.clone();
        async move { bsproxy_zenoh::run(config, stop).await.unwrap() }
    });
    let robot = Client::connect(&daemon.addr.to_string()).await.unwrap();
    let board = Rcb3::open(&robot, "/dev/ttyUSB0").await.unwrap();
    let knee = &khr2::LEFT_KNEE;
    let start = angle(&board, knee).await;
    let ca = certs.robot.join("ca.pem").display().to_string();
    let move_to =
        |radians: f64| json!({ "op": "command", "names": ["left_knee"], "positions": [radians] });

    // mallory has a certificate of the robot's CA, not listed; a plain local link is no one.
    let mallory_dir = certs.client("mallory").display().to_string();
    let (mut mallory, _) = Commander::start(&python, &tls, &[&ca, &mallory_dir]).await;
    mallory.step(move_to(0.9)).await;
    let called = mallory
        .step(json!({ "op": "call", "service": "stop" }))
        .await;
    let (mut nobody, _) = Commander::start(&python, &local, &[]).await;
    nobody.step(move_to(0.9)).await;
    let alice_dir = certs.client("alice").display().to_string();
    let (mut alice, ready) = Commander::start(&python, &tls, &[&ca, &alice_dir]).await;
    assert_eq!(ready, json!({ "ready": true }));
    assert!(
        (angle(&board, knee).await - start).abs() < 0.02,
        "mallory or a local peer moved the knee"
    );
    assert_ne!(
        called["replies"][0]["success"], true,
        "mallory's stop was carried out: {called}"
    );
    alice.step(move_to(0.4)).await;
    assert!(
        reaches(&board, knee, 0.4).await,
        "alice's command did not move the knee"
    );
    stop.cancel();
    run.await.unwrap();
}
