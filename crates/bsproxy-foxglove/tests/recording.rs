//! Recordings, read by Python's `mcap` package: every channel and schema, counts within 10 % of
//! rate × duration, increasing log times, a clean file on SIGINT and SIGTERM, a file a SIGKILL
//! cut short readable up to its last chunk, and rotation by duration.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::time::Duration;

use bsproxy_e2e::Daemon;
use common::{python, report, Bridge, RATES};
use serde_json::Value;

fn check(read: &Value, cut: bool) {
    let channels = read["channels"].as_array().unwrap();
    let topics: Vec<&str> = channels
        .iter()
        .filter_map(|c| c["topic"].as_str())
        .collect();
    for (topic, rate) in RATES {
        assert!(topics.contains(&topic), "{topic} not in {topics:?}");
        let n = read["counts"][topic].as_f64().unwrap_or(0.0);
        let span =
            (read["last"][topic].as_f64().unwrap() - read["first"][topic].as_f64().unwrap()) / 1e9;
        let expected = rate * span + 1.0;
        if !cut {
            assert!(
                (n - expected).abs() <= expected * 0.1,
                "{topic}: {n} messages over {span:.2} s, expected {expected:.0} ± 10 %"
            );
        }
        assert!(n > 0.0, "{topic}: nothing");
        assert_eq!(
            read["increasing"][topic], true,
            "{topic}: log times went back"
        );
    }
    let foot = channels
        .iter()
        .find(|c| c["topic"] == "/foot/right/calibrated")
        .unwrap();
    assert_eq!(foot["schema"]["name"], "bsproxy.FootPressures");
    assert_eq!(foot["schema"]["encoding"], "jsonschema");
    assert_eq!(foot["schema"]["data"]["type"], "object");
}

fn record_for(daemon: &Daemon, file: &std::path::Path, extra: &[&str], run: Duration) -> Bridge {
    let mut args = vec!["--no-server", "--record", file.to_str().unwrap()];
    args.extend_from_slice(extra);
    let bridge = Bridge::start(daemon, &args);
    bridge.wait_for("sampling stream=rcb3");
    std::thread::sleep(run);
    bridge
}

#[test]
fn sigint_and_sigterm_close_a_clean_file() {
    let Some(py) = python(&["mcap"]) else { return };
    let daemon = Daemon::start(&[]);
    let dir = tempdir();
    for (signal, name) in [(libc::SIGINT, "int.mcap"), (libc::SIGTERM, "term.mcap")] {
        let file = dir.join(name);
        let bridge = record_for(&daemon, &file, &[], Duration::from_secs(3));
        assert!(bridge.signal(signal).success());
        let read = report(&py, "reader.py", &[file.to_str().unwrap()]);
        assert_eq!(read["complete"], true, "no summary in {name}");
        check(&read, false);
    }
}

#[test]
fn a_file_a_crash_cut_short_reads_up_to_its_last_chunk() {
    let Some(py) = python(&["mcap"]) else { return };
    let daemon = Daemon::start(&[]);
    let file = tempdir().join("cut.mcap");
    let bridge = record_for(&daemon, &file, &[], Duration::from_secs(3));
    assert!(!bridge.signal(libc::SIGKILL).success());
    let read = report(&py, "reader.py", &[file.to_str().unwrap(), "--cut"]);
    check(&read, true);
    // Chunks of 16 KiB: all but well under a second of the three is there.
    let n = read["counts"]["/foot/left/calibrated"].as_u64().unwrap();
    assert!(n > 150, "only {n} of about 300 foot readings survived");
}

#[test]
fn rotation_by_duration_starts_numbered_files() {
    let Some(py) = python(&["mcap"]) else { return };
    let daemon = Daemon::start(&[]);
    let dir = tempdir();
    let file = dir.join("run.mcap");
    let bridge = record_for(
        &daemon,
        &file,
        &["--rotate-seconds", "1"],
        Duration::from_millis(3500),
    );
    assert!(bridge.signal(libc::SIGINT).success());
    let mut total = 0;
    let mut files = 0;
    for n in 1.. {
        let part = dir.join(format!("run-{n:04}.mcap"));
        if !part.exists() {
            break;
        }
        let read = report(&py, "reader.py", &[part.to_str().unwrap()]);
        assert_eq!(read["complete"], true, "{}", part.display());
        total += read["counts"]["/foot/left/calibrated"]
            .as_u64()
            .unwrap_or(0);
        // Each file draws the robot by itself: its URDF and its body are in it.
        for topic in ["/robot_description", "/robot/body"] {
            assert!(
                read["counts"][topic].as_u64().unwrap_or(0) >= 1,
                "{}: no {topic}",
                part.display()
            );
        }
        files += 1;
    }
    assert!(files >= 3, "{files} files in 3.5 s at one a second");
    assert!(total > 300, "{total} foot readings over the files");
}

fn tempdir() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "bsproxy-foxglove-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
