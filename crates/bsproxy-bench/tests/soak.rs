//! The soak of the suite: a minute of `bsproxy-bench soak` with a fixed seed against the
//! daemon the workspace built, every answer checked by the soak's own model; the report must
//! show no wrong answer, every kind of fault injected, restarts and controllers' ends timed,
//! and the Foxglove bridge's recordings, through its restarts, read.
//! (The hour-long run and its figures: BENCHMARKS.md.)

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The suite's seed: every kind of fault among its first eleven (about 20 s), so a slow machine
/// still sees them all in the minute (the order is the seed's, the timing the machine's).
const SEED: &str = "2978";
/// The planted fault's seed: nothing touches the RCB-3's line or the daemon in its first
/// 15 s (the first hang comes later, the link faults are not the RCB-3's), so every
/// controller's end there is the failsafe's to stop.
const QUIET_RCB3_SEED: &str = "135";

/// Runs the soak for `seconds` with `seed` (failsafe on or not); its exit and its report.
fn soak(seconds: u64, seed: &str, failsafe: bool) -> (bool, serde_json::Value) {
    let mut command = Command::new(env!("CARGO_BIN_EXE_bsproxy-bench"));
    command
        .arg("--bsproxy")
        .arg(bsproxy_e2e::daemon_path())
        .args(["soak", "--seconds", &seconds.to_string(), "--seed", seed]);
    if !failsafe {
        command.arg("--no-failsafe");
    }
    let mut child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        stdout.read_to_string(&mut text).map(|_| text)
    });
    let deadline = Instant::now() + Duration::from_secs(seconds + 120);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the soak did not end within two minutes of its time");
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let text = reader.join().unwrap().unwrap();
    let report = serde_json::from_str(&text).unwrap_or_else(|e| panic!("no report ({e}): {text}"));
    (status.success(), report)
}

#[test]
fn a_minute_of_faults_and_every_answer_right() {
    let (passed, report) = soak(60, SEED, true);
    assert_eq!(report["wrong"], serde_json::json!([]), "{report:#}");
    assert!(passed, "{report:#}");
    let faults = report["faults"].as_object().unwrap();
    for kind in [
        "nack",
        "vanish",
        "arbitration",
        "stall",
        "corrupt",
        "unplug",
        "line drop",
        "line corrupt",
        "line mute",
        "daemon restart",
        "controller death",
        "controller silent",
        "link delay",
        "link stall",
        "link cut",
        "watchdog",
    ] {
        assert!(
            faults
                .get(kind)
                .and_then(|n| n.as_u64())
                .is_some_and(|n| n > 0),
            "no {kind} in the minute: {report:#}"
        );
    }
    assert!(report["daemon_restarts"].as_u64().unwrap() > 0);
    // Each hang starved the watchdog, which restarted the daemon.
    assert_eq!(
        report["watchdog_restarts"], report["faults"]["watchdog"],
        "{report:#}"
    );
    assert!(report["failsafe_runs"].as_u64().unwrap() > 0);
    // The Foxglove bridge recorded through its restarts, and its files read.
    let bridge = &report["bridge"];
    assert!(
        bridge["recorded_readings"].as_u64().unwrap() > 0,
        "{report:#}"
    );
    assert!(
        bridge["stopped_and_started"].as_u64().unwrap()
            + bridge["crashed_and_started"].as_u64().unwrap()
            > 0,
        "{report:#}"
    );
    assert!(report["answered"].as_u64().unwrap() > 10_000, "{report:#}");
    assert!(
        report["explained_errors"].as_u64().unwrap() > 0,
        "faults that showed"
    );
}

#[test]
fn the_checker_catches_a_failsafe_that_does_not_run() {
    let (passed, report) = soak(15, QUIET_RCB3_SEED, false);
    assert!(!passed, "{report:#}");
    let wrong = report["wrong"].as_array().unwrap();
    assert!(
        wrong.iter().any(|w| w
            .as_str()
            .is_some_and(|w| w.contains("after its controller"))),
        "{report:#}"
    );
}
