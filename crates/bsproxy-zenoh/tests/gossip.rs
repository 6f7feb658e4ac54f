//! The red team's way around the commands' access control (issue 36): a peer with no
//! certificate, behind one the robot's CA certified but `[commands] allow` does not list, in
//! Zenoh's peer mode with gossip on. Before the fix the bridge dialled the certificate-less
//! peer's plain `tcp/` address itself, counted that link as local, and answered its move. Here
//! it must answer nothing and move nothing, whether the file leaves `mode` out or asks for a
//! peer; alice, who is listed, still commands.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use bsproxy_e2e::certs::{text, Certs};
use bsproxy_e2e::Daemon;
use bsproxy_zenoh::config::BridgeConfig;
use serde_json::Value;
use tokio::io::AsyncBufReadExt;
use tokio_util::sync::CancellationToken;

const GOSSIP_PEER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/gossip_peer.py");

/// A running `gossip_peer.py`, once it said `ready`.
struct Peer {
    child: tokio::process::Child,
    out: tokio::io::Lines<tokio::io::BufReader<tokio::process::ChildStdout>>,
}

impl Peer {
    async fn start(python: &Path, args: &[&str]) -> Peer {
        let mut child = tokio::process::Command::new(python)
            .arg(GOSSIP_PEER)
            .args(args)
            .stdout(std::process::Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .unwrap();
        let out = tokio::io::BufReader::new(child.stdout.take().unwrap()).lines();
        let mut peer = Peer { child, out };
        assert_eq!(peer.line().await, "ready", "gossip_peer.py {args:?}");
        peer
    }

    async fn line(&mut self) -> String {
        let read = tokio::time::timeout(Duration::from_secs(60), self.out.next_line());
        match read.await {
            Ok(Ok(Some(line))) => line,
            other => panic!("gossip_peer.py: {other:?}"),
        }
    }

    async fn result(mut self) -> Value {
        let line = self.line().await;
        let _ = self.child.wait().await;
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line}"))
    }
}

/// The bridge's file: TLS only, commands for alice, local peers allowed (the default); `mode`
/// as given, or left out.
fn bridge(daemon: &Daemon, endpoint: &str, robot_dir: &Path, mode: Option<&str>) -> BridgeConfig {
    let mode = mode.map_or(String::new(), |m| format!("mode = \"{m}\"\n"));
    BridgeConfig::parse(&format!(
        "robot = \"khr2\"\nbsproxy = \"{}\"\n\
         [zenoh]\n{mode}listen = [\"{endpoint}\"]\nmulticast-scouting = false\n\
         [zenoh.tls]\ndir = \"{}\"\n\
         [commands]\nenabled = true\nrcb3 = \"/dev/ttyUSB0\"\nallow = [\"alice\"]\n",
        daemon.addr,
        robot_dir.display()
    ))
    .unwrap()
}

async fn servo(board: &bsproxy_client::Rcb3, n: usize) -> u16 {
    board.positions().await.unwrap()[n]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_peer_without_a_certificate_commands_nothing_through_gossip() {
    let Some(python) = bsproxy_e2e::python::with(&["zenoh"]) else {
        return;
    };
    let certs = Certs::new("zenoh-gossip", &["alice", "bob"]);
    let ca = certs.robot.join("ca.pem");
    let daemon = Daemon::start(&["--sim-timing", "instant"]);
    let client = bsproxy_client::Client::connect(daemon.addr.to_string())
        .await
        .unwrap();
    let board = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
        .await
        .unwrap();
    let move_key = "bsproxy/khr2/rcb3/move";
    let attack = r#"{"servo":3,"degrees":-30.0}"#;

    for mode in [None, Some("peer")] {
        let before = servo(&board, 3).await;
        let endpoint = common::free_endpoint_of("tls");
        let stop = CancellationToken::new();
        let run = tokio::spawn(bsproxy_zenoh::run(
            bridge(&daemon, &endpoint, &certs.robot, mode),
            stop.clone(),
        ));
        common::wait_listening(&endpoint).await;
        // Bob, certified and unlisted, relays; mallory, with no certificate, sits behind him.
        let bob_dir = certs.client("bob");
        let bob_listen = common::free_endpoint();
        let relay = Peer::start(
            &python,
            &[
                "relay",
                &endpoint,
                text(&ca),
                text(&bob_dir),
                &bob_listen,
                "8",
            ],
        )
        .await;
        let mallory_listen = common::free_endpoint();
        let mallory = Peer::start(
            &python,
            &[
                "attack",
                &bob_listen,
                &mallory_listen,
                move_key,
                attack,
                "5",
            ],
        )
        .await
        .result()
        .await;
        let _ = relay.result().await;
        eprintln!("mode {mode:?}: mallory {mallory}");
        let answered = mallory["replies"].as_array().is_some_and(|r| !r.is_empty());
        assert!(
            !answered,
            "mode {mode:?}: mallory was answered through gossip: {mallory}"
        );
        assert!(mallory["asked"].as_u64().unwrap() > 3, "{mallory}");
        assert_eq!(
            servo(&board, 3).await,
            before,
            "mode {mode:?}: mallory moved servo 3"
        );

        // The listed certificate still commands, over the same listener.
        let alice = certs.client("alice");
        let said = tokio::process::Command::new(&python)
            .args([
                concat!(env!("CARGO_MANIFEST_DIR"), "/tests/peer.py"),
                &endpoint,
                text(&ca),
                text(&alice),
                "command",
                move_key,
                r#"{"servo":3,"degrees":20.0}"#,
            ])
            .output()
            .await
            .unwrap();
        let said = String::from_utf8_lossy(&said.stdout);
        assert!(said.contains(r#"{"replies": [{"ok": true}]}"#), "{said}");
        let deadline = Instant::now() + Duration::from_secs(10);
        while servo(&board, 3).await == before {
            assert!(Instant::now() < deadline, "alice's move never arrived");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        board.move_servo_degrees(3, 0.0, 127).await.unwrap();
        while servo(&board, 3).await != 16384 {
            assert!(Instant::now() < deadline, "servo 3 did not come back");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        stop.cancel();
        run.await.unwrap().unwrap();
    }
}
