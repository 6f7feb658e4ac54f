//! `--sim-control`: faults switched while the real daemon runs, on a loopback line protocol,
//! each seen by a client as it would meet it on the robot (a NACK, a pulled cable, a byte
//! lost or garbled on the serial line, a board that stopped answering) and gone when cleared; a bad line gets an error, and the control is refused off loopback or without
//! `--sim`.

use std::io::{BufRead, BufReader, Write};
use std::time::Duration;

use bsproxy_client::{blocking, Foot, Rcb3};
use bsproxy_e2e::Daemon;

/// The control's address, from the daemon's banner.
fn control_of(daemon: &Daemon) -> String {
    let at = daemon
        .banner
        .split("sim control on ")
        .nth(1)
        .unwrap_or_else(|| panic!("no sim control in {:?}", daemon.banner));
    at.split([' ', ';']).next().unwrap_or_default().to_string()
}

/// A connection to the control: a line sent, its answer.
struct Control(BufReader<std::net::TcpStream>);

impl Control {
    fn connect(addr: &str) -> Control {
        let stream = std::net::TcpStream::connect(addr).unwrap_or_else(|e| panic!("{addr}: {e}"));
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap_or_else(|e| panic!("{e}"));
        Control(BufReader::new(stream))
    }

    fn say(&mut self, line: &str) -> String {
        let stream = self.0.get_mut();
        stream
            .write_all(format!("{line}\n").as_bytes())
            .unwrap_or_else(|e| panic!("{e}"));
        let mut answer = String::new();
        self.0
            .read_line(&mut answer)
            .unwrap_or_else(|e| panic!("{e}"));
        answer.trim().to_string()
    }
}

#[test]
fn faults_switch_on_and_off_while_the_daemon_runs() {
    let daemon = Daemon::start(&["--sim-control", "127.0.0.1:0"]);
    let mut control = Control::connect(&control_of(&daemon));
    let robot =
        blocking::Client::connect(&daemon.addr.to_string()).unwrap_or_else(|e| panic!("{e}"));
    let foot = robot
        .open(|c| Foot::open(c, "/dev/i2c-0", 0x10))
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(foot.run(|f| f.raw()).is_ok());

    assert_eq!(control.say("fault 0x10=nack"), "ok 0x10=nack");
    let refused = foot.run(|f| f.raw()).expect_err("a NACKing foot answered");
    assert!(refused.device_fault().is_some(), "{refused}");
    assert_eq!(control.say("clear all"), "ok all clear");
    assert!(foot.run(|f| f.raw()).is_ok(), "the foot did not come back");

    // The RCB-3's cable pulled, then put back: a client reopens it and is answered.
    assert_eq!(control.say("unplug /dev/ttyUSB0"), "ok unplug /dev/ttyUSB0");
    let board = robot.open(|c| Rcb3::open(c, "/dev/ttyUSB0"));
    assert!(board.is_err() || board.is_ok_and(|b| b.run(|r| r.positions()).is_err()));
    assert_eq!(control.say("replug /dev/ttyUSB0"), "ok replug /dev/ttyUSB0");
    let board = robot
        .open(|c| Rcb3::open(c, "/dev/ttyUSB0"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(board.run(|r| r.positions()).is_ok());

    // A bad line: each fault a failed request that says what went wrong, the board back once
    // the line is clean.
    for (fault, said_as) in [
        ("drop", "sent 48 of 49 reply bytes"),
        ("corrupt", "checksum"),
        ("mute", "did not echo the handshake"),
    ] {
        assert_eq!(
            control.say(&format!("line /dev/ttyUSB0={fault}")),
            format!("ok /dev/ttyUSB0={fault}")
        );
        let failed = board
            .run(|r| r.positions())
            .expect_err("positions over a bad line");
        assert!(failed.to_string().contains(said_as), "{fault}: {failed}");
        assert_eq!(
            control.say("line /dev/ttyUSB0=clean"),
            "ok /dev/ttyUSB0=clean"
        );
        assert!(board.run(|r| r.positions()).is_ok(), "after {fault}");
    }

    for bad in [
        "line /dev/ttyUSB0=melt",
        "line /dev/ttyUSB9=drop",
        "line /dev/ttyUSB0",
        "fault 0x10=melt",
        "clear 0x200",
        "teleport",
        "fault",
        "unplug /dev/null",
    ] {
        assert!(control.say(bad).starts_with("error"), "{bad}");
    }
    let long = "x".repeat(300);
    assert!(control.say(&long).starts_with("error: a line over"));
}

#[test]
fn the_control_is_refused_off_loopback_and_without_sim() {
    let off = std::process::Command::new(bsproxy_e2e::daemon_path())
        .args([
            "--sim",
            "--listen",
            "127.0.0.1:0",
            "--sim-control",
            "0.0.0.0:0",
        ])
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let said = String::from_utf8_lossy(&off.stderr);
    assert!(
        !off.status.success() && said.contains("only a loopback address"),
        "{said}"
    );
    let real = std::process::Command::new(bsproxy_e2e::daemon_path())
        .args(["--listen", "127.0.0.1:0", "--sim-control", "127.0.0.1:0"])
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let said = String::from_utf8_lossy(&real.stderr);
    assert!(
        !real.status.success() && said.contains("needs --sim"),
        "{said}"
    );
}

/// A device the server refused to reopen after a reconnect (a fault of that moment) comes back
/// once the fault has gone: the client opens it again on the next request instead of failing
/// it for as long as the new connection lasts.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_device_refused_at_a_reopen_comes_back_when_its_fault_clears() {
    use bsproxy_client::{Client, ConnectionState};
    let first = Daemon::start(&[]);
    let addr = first.addr;
    let client = Client::connect_with(addr, bsproxy_e2e::reconnecting_quickly())
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let foot = Foot::open(&client, "/dev/i2c-0", 0x10)
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let mut states = client.watch_state();
    drop(first);
    // Back with the foot not answering: the reopen after the reconnect is refused.
    let again = Daemon::start_on(
        &addr.to_string(),
        &["--sim-fault", "0x10=nack", "--sim-control", "127.0.0.1:0"],
    );
    tokio::time::timeout(
        Duration::from_secs(10),
        states.wait_for(|s| *s == ConnectionState::Connected),
    )
    .await
    .unwrap_or_else(|_| panic!("not reconnected"))
    .unwrap_or_else(|e| panic!("{e}"));
    let refused = foot.raw().await.expect_err("a NACKing foot answered");
    assert!(refused.is_refusal(), "{refused}");

    let mut control = Control::connect(&control_of(&again));
    assert_eq!(control.say("clear 0x10"), "ok 0x10 clear");
    // The request that finds the device refused opens it again first, and is answered as
    // the device is now: every one from here is served.
    let mut answers = Vec::new();
    for _ in 0..5 {
        answers.push(foot.raw().await.map_err(|e| e.to_string()));
    }
    assert!(
        answers.iter().all(Result::is_ok),
        "the foot stayed refused after its fault cleared: {answers:?}"
    );
}
