//! Issue 26's Zenoh attack, with Zenoh's own Python package as the outside peers over TLS on
//! 127.0.0.1: the bridge as the robot's router with commands for `alice` only. A peer without
//! a certificate, one with a certificate from another CA and `mallory` (certified by the
//! robot's CA, not allowed to command) get no command answered and move nothing; mallory's
//! forged samples, statuses, queryables and liveliness token reach no subscriber through the
//! bridge; alice's command is answered by the bridge and moves the servo.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bsproxy_e2e::certs::{cli, text, Certs};
use bsproxy_e2e::Daemon;
use bsproxy_zenoh::config::BridgeConfig;
use serde_json::Value;
use tokio_util::sync::CancellationToken;

const PEER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/peer.py");

/// A running `peer.py`.
struct Peer {
    child: tokio::process::Child,
    out: tokio::io::Lines<tokio::io::BufReader<tokio::process::ChildStdout>>,
    args: Vec<String>,
}

impl Peer {
    /// Starts `peer.py` as `cert` (a client directory, or none) and waits until it says it is
    /// ready (connected, or refused).
    async fn ready(
        python: &Path,
        endpoint: &str,
        ca: &Path,
        cert: Option<&Path>,
        args: &[&str],
    ) -> Peer {
        use tokio::io::AsyncBufReadExt;
        let mut child = tokio::process::Command::new(python)
            .args([PEER, endpoint, text(ca), cert.map_or("-", text)])
            .args(args)
            .stdout(std::process::Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .unwrap();
        let out = tokio::io::BufReader::new(child.stdout.take().unwrap()).lines();
        let mut peer = Peer {
            child,
            out,
            args: args.iter().map(ToString::to_string).collect(),
        };
        let first = peer.line().await;
        assert_eq!(first, "ready", "peer.py {:?}", peer.args);
        peer
    }

    async fn line(&mut self) -> String {
        let read = tokio::time::timeout(Duration::from_secs(60), self.out.next_line());
        match read.await {
            Ok(Ok(Some(line))) => line,
            other => panic!("peer.py {:?}: {other:?}", self.args),
        }
    }

    /// What it reports when done.
    async fn result(mut self) -> Value {
        let line = self.line().await;
        let _ = self.child.wait().await;
        serde_json::from_str(&line)
            .unwrap_or_else(|e| panic!("peer.py {:?}: {e}: {line}", self.args))
    }
}

/// One whole run of `peer.py`; its report.
async fn peer(
    python: &Path,
    endpoint: &str,
    ca: &Path,
    cert: Option<&Path>,
    args: &[&str],
) -> Value {
    Peer::ready(python, endpoint, ca, cert, args)
        .await
        .result()
        .await
}

/// Servo `n`'s position, read by a client of the daemon's own.
async fn servo(board: &bsproxy_client::Rcb3, n: usize) -> u16 {
    board.positions().await.unwrap()[n]
}

fn bridge(daemon: &Daemon, endpoint: &str, robot_dir: &Path) -> BridgeConfig {
    BridgeConfig::parse(&format!(
        "robot = \"khr2\"\nbsproxy = \"{}\"\n\
         [[stream]]\ndevice = \"foot\"\nname = \"left\"\npath = \"/dev/i2c-0\"\naddr = 0x10\nread = \"raw\"\nrate-hz = 50\n\
         [zenoh]\nmode = \"router\"\nlisten = [\"{endpoint}\"]\nmulticast-scouting = false\n\
         [zenoh.tls]\ndir = \"{}\"\n\
         [commands]\nenabled = true\nrcb3 = \"/dev/ttyUSB0\"\nallow = [\"alice\"]\nallow-local = false\n",
        daemon.addr,
        robot_dir.display()
    ))
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_certified_and_allowed_peers_command_and_only_the_bridge_publishes() {
    let Some(python) = bsproxy_e2e::python::with(&["zenoh"]) else {
        return;
    };
    let certs = Certs::new("zenoh-access", &["alice", "mallory", "bob"]);
    let other: PathBuf = certs.scratch.0.join("other");
    cli(&["cert", "init", text(&other)]);
    cli(&["cert", "client", text(&other), "eve"]);
    let ca = certs.robot.join("ca.pem");

    let daemon = Daemon::start(&["--sim-timing", "instant"]);
    let client = bsproxy_client::Client::connect(daemon.addr.to_string())
        .await
        .unwrap();
    let board = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
        .await
        .unwrap();
    let (targeted, before) = (5, servo(&board, 5).await);
    let sixth = servo(&board, 6).await;

    let endpoint = common::free_endpoint_of("tls");
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(
        bridge(&daemon, &endpoint, &certs.robot),
        stop.clone(),
    ));
    common::wait_listening(&endpoint).await;
    let attack = r#"{"servo":5,"degrees":30.0}"#;
    let move_key = "bsproxy/khr2/rcb3/move";

    // Bob watches while mallory forges; both are certified by the robot's CA.
    let bob = certs.client("bob");
    let watch = Peer::ready(&python, &endpoint, &ca, Some(&bob), &["watch", "khr2", "4"]).await;
    let mallory_dir = certs.client("mallory");
    let forged = peer(
        &python,
        &endpoint,
        &ca,
        Some(&mallory_dir),
        &["forge", "khr2", "3"],
    )
    .await;
    let watched = watch.result().await;
    eprintln!("forged {forged}\nwatched {watched}");
    assert!(forged["puts"].as_u64().unwrap() > 100, "{forged}");
    assert!(
        watched["samples"].as_u64().unwrap() > 50,
        "bob saw the robot: {watched}"
    );
    assert_eq!(
        watched["forged"], 0,
        "a forged sample got through: {watched}"
    );
    assert!(
        !watched["tokens"].to_string().contains("fake"),
        "a forged token got through: {watched}"
    );

    // Nobody but alice gets a command answered; mallory's queryable answers nobody either.
    let anonymous = peer(
        &python,
        &endpoint,
        &ca,
        None,
        &["command", move_key, attack],
    )
    .await;
    let stranger = peer(
        &python,
        &endpoint,
        &other.join("ca.pem"),
        Some(&other.join("clients/eve")),
        &["command", move_key, attack],
    )
    .await;
    let mallory = peer(
        &python,
        &endpoint,
        &ca,
        Some(&certs.client("mallory")),
        &["command", move_key, attack],
    )
    .await;
    eprintln!("anonymous {anonymous}\neve {stranger}\nmallory {mallory}");
    for (who, said) in [
        ("anonymous", &anonymous),
        ("eve", &stranger),
        ("mallory", &mallory),
    ] {
        let answered = said["replies"].as_array().is_some_and(|r| !r.is_empty());
        assert!(!answered, "{who} was answered: {said}");
    }
    assert!(anonymous.get("open_error").is_some() || anonymous["replies"] == Value::Array(vec![]));
    let alice_dir = certs.client("alice");
    let alice = peer(
        &python,
        &endpoint,
        &ca,
        Some(&alice_dir),
        &["command", move_key, r#"{"servo":6,"degrees":20.0}"#],
    )
    .await;
    assert_eq!(
        alice["replies"],
        serde_json::json!([{"ok": true}]),
        "{alice}"
    );
    // Alice's move arrives; what the others asked never did.
    let deadline = Instant::now() + Duration::from_secs(10);
    while servo(&board, 6).await == sixth {
        assert!(Instant::now() < deadline, "alice's move never arrived");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert_eq!(
        servo(&board, targeted).await,
        before,
        "an attacker moved servo 5"
    );
    stop.cancel();
    run.await.unwrap().unwrap();
}

#[test]
fn a_bridge_with_commands_on_plain_tcp_off_this_machine_refuses_to_start() {
    let scratch = bsproxy_e2e::Scratch::new("zenoh-open-commands");
    let config = scratch.file(
        "open.toml",
        "robot = \"khr2\"\nbsproxy = \"127.0.0.1:9\"\n[zenoh]\nlisten = [\"tcp/0.0.0.0:7447\"]\n\
         [commands]\nenabled = true\nrcb3 = \"/dev/ttyUSB0\"\n",
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{said}");
    assert!(
        said.contains("tcp/0.0.0.0:7447") && said.contains("bsproxy-cli cert init"),
        "{said}"
    );

    // Nor can a flag open what the file keeps on this machine.
    let local = scratch.file(
        "local.toml",
        "robot = \"khr2\"\nbsproxy = \"127.0.0.1:9\"\n[zenoh]\nlisten = [\"tcp/127.0.0.1:7447\"]\n\
         [commands]\nenabled = true\nrcb3 = \"/dev/ttyUSB0\"\n",
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
        .arg("--config")
        .arg(&local)
        .args(["--listen", "tcp/0.0.0.0:7447"])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{said}");
    assert!(said.contains("tcp/0.0.0.0:7447 would let anyone"), "{said}");
}
