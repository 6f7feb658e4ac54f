//! The binary as a user starts it: with no file, flags alone bridge the simulated robot (the
//! example's streams, from `--bsproxy`, on `--listen`); its log has no colour escapes when
//! stderr is not a terminal; a bad flag is an error that names it, and exit status 2.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::process::{Command, Stdio};
use std::time::Duration;

use bsproxy_e2e::Daemon;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flags_alone_bridge_the_robot_and_the_log_is_plain_when_redirected() {
    let daemon = Daemon::start(&[]);
    let endpoint = common::free_endpoint();
    let scratch = bsproxy_e2e::Scratch::new("zenoh-flags");
    let log = scratch.0.join("stderr.log");
    let mut bridge = Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
        .args(["--bsproxy", &daemon.addr.to_string(), "--listen", &endpoint])
        .stderr(std::fs::File::create(&log).unwrap())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let session = common::session(&endpoint).await;
    let imu = session
        .declare_subscriber("bsproxy/khr2/imu/body/calibrated")
        .await
        .unwrap();
    let sample = tokio::time::timeout(Duration::from_secs(20), imu.recv_async()).await;
    // SIGTERM: the bridge stops cleanly.
    terminate(&bridge);
    let status = bridge.wait().unwrap();
    let said = std::fs::read_to_string(&log).unwrap();
    assert!(
        sample.is_ok(),
        "no IMU sample from the flags' bridge: {said}"
    );
    assert!(status.success(), "{status}: {said}");
    assert!(said.contains("bridging"), "{said}");
    assert!(
        !said.contains('\u{1b}'),
        "colour escapes in a redirected log: {said:?}"
    );
}

/// SIGTERM to `child`, through kill(1).
fn terminate(child: &std::process::Child) {
    let done = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(done.success());
}

#[test]
fn a_bad_flag_is_named() {
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, said) = run(&["--mode", "hub", "--bsproxy", "127.0.0.1:9"]);
    assert_eq!(code, Some(2), "{said}");
    assert!(said.contains("mode \"hub\" is not a Zenoh mode"), "{said}");
    let (code, said) = run(&["--bsproxy", "https://robot"]);
    assert_eq!(code, Some(2), "{said}");
    assert!(said.contains("not a bsproxy address"), "{said}");
    // An endpoint without its protocol: what to write, not Zenoh's debug dump.
    for flag in ["--listen", "--connect"] {
        let (code, said) = run(&[flag, "127.0.0.1:7447", "--check"]);
        assert_eq!(code, Some(2), "{said}");
        assert!(
            said.contains("\"127.0.0.1:7447\" is not a Zenoh endpoint: write PROTOCOL/ADDRESS, e.g. tcp/127.0.0.1:7447"),
            "{said}"
        );
        assert!(
            !said.contains(".cargo/registry") && !said.contains("Json5Err"),
            "{said}"
        );
    }
}

#[test]
fn check_validates_as_a_start_would_and_opens_nothing() {
    let out = Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
        .arg("--check")
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("stream bsproxy/khr2/imu/body/calibrated at 100 Hz"),
        "{said}"
    );
    assert!(said.contains("listen [tcp/127.0.0.1:7447]"), "{said}");
    // A certificate directory that is not there fails the check, as it fails a start.
    let scratch = bsproxy_e2e::Scratch::new("zenoh-check");
    let missing = scratch.0.join("no-such-dir");
    let config = scratch.file(
        "tls.toml",
        &format!(
            "robot = \"r\"\nbsproxy = \"127.0.0.1:9\"\n[zenoh]\nlisten = [\"tls/127.0.0.1:7448\"]\n\
             [zenoh.tls]\ndir = \"{}\"\n",
            missing.display()
        ),
    );
    let out = Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
        .arg("--config")
        .arg(&config)
        .arg("--check")
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{said}");
    assert!(
        said.contains("cannot read") && said.contains("no-such-dir"),
        "{said}"
    );
}

/// `robots` (and a bridge) connecting where nothing listens: one plain line naming the endpoint
/// and what to look for, not Zenoh's warnings and its registry's source paths.
#[test]
fn a_connect_that_nothing_answers_is_said_plainly() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let out = Command::new(env!("CARGO_BIN_EXE_bsproxy-zenoh"))
        .args(["robots", "--connect", &endpoint])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert_eq!(
        said.trim(),
        format!(
            "bsproxy-zenoh: nothing answers at {endpoint}: is a bsproxy-zenoh bridge or a Zenoh \
             router listening there?"
        )
    );
}
