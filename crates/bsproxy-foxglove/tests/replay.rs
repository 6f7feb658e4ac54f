//! Replay: a run recorded from `bsproxy --sim` played into another `bsproxy --sim --replay`;
//! what its feet, IMU and joints answer (read by the client library and by `bsproxy-cli`) are
//! the recorded readings, at the recording's pace; a servo a client moves follows the client.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::time::{Duration, Instant};

use bsproxy_client::{blocking, Foot, Imu, Rcb3};
use bsproxy_e2e::Daemon;
use common::Bridge;
use serde_json::Value;

/// A recorded channel: (offset from the recording's start, message).
type Track = Vec<(Duration, Value)>;

fn read(file: &std::path::Path, topic: &str) -> Track {
    let bytes = std::fs::read(file).unwrap();
    let all: Vec<(u64, String, Value)> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| !m.channel.topic.ends_with("/status") && m.channel.message_encoding == "json")
        .map(|m| {
            (
                m.log_time,
                m.channel.topic.clone(),
                serde_json::from_slice(&m.data).unwrap(),
            )
        })
        .collect();
    let first = all.iter().map(|m| m.0).min().unwrap();
    all.into_iter()
        .filter(|m| m.1 == topic)
        .map(|m| (Duration::from_nanos(m.0 - first), m.2))
        .collect()
}

/// Where in `track` `value` (of `field`) was recorded.
fn offsets_of(track: &Track, field: &str, value: &Value) -> Vec<Duration> {
    track
        .iter()
        .filter(|(_, m)| &m[field] == value)
        .map(|(t, _)| *t)
        .collect()
}

#[test]
fn a_replay_answers_the_recorded_readings_at_their_pace() {
    let dir = std::env::temp_dir().join(format!("bsproxy-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.mcap");
    {
        let daemon = Daemon::start(&[]);
        let bridge = Bridge::start(
            &daemon,
            &["--no-server", "--record", file.to_str().unwrap()],
        );
        bridge.wait_for("sampling stream=rcb3");
        let robot = blocking::Client::connect(&daemon.addr.to_string()).unwrap();
        let rcb3 = robot.open(|c| Rcb3::open(c, "/dev/ttyUSB0")).unwrap();
        // Something to see in the joints: a motion played during the recording.
        rcb3.run(|r| r.play(1)).unwrap();
        std::thread::sleep(Duration::from_secs(4));
        assert!(bridge.signal(libc::SIGINT).success());
    }
    let feet = read(&file, "/foot/left/calibrated");
    let imu = read(&file, "/imu/body/calibrated");
    let joints = read(&file, "/rcb3/body/positions");
    assert!(feet.len() > 300 && imu.len() > 300 && joints.len() > 150);

    let replay = Daemon::start(&["--replay", file.to_str().unwrap()]);
    let started = Instant::now();
    let robot = blocking::Client::connect(&replay.addr.to_string()).unwrap();
    let foot = robot.open(|c| Foot::open(c, "/dev/i2c-0", 0x10)).unwrap();
    let accel = robot.open(|c| Imu::open(c, "/dev/i2c-0", 0x71)).unwrap();
    // Each reading is one the recording has, near where the replay's clock is: the noise of
    // the simulated feet makes a value found elsewhere by chance unlikely, and the pace is
    // checked as the offsets found keep up with the time that passed.
    let slack = Duration::from_millis(250);
    let mut matched = 0;
    for _ in 0..20 {
        let at = started.elapsed();
        let pressures = foot.run(|f| f.raw()).unwrap();
        let found = offsets_of(&feet, "pressures", &serde_json::json!(pressures));
        assert!(
            found
                .iter()
                .any(|t| t.abs_diff(at) <= slack + Duration::from_millis(100)),
            "{pressures:?} at {at:?}: recorded at {found:?}"
        );
        let raw = accel.run(|i| i.raw()).unwrap();
        assert!(
            !offsets_of(&imu, "raw", &serde_json::json!(raw)).is_empty(),
            "IMU {raw:?}"
        );
        matched += 1;
        std::thread::sleep(Duration::from_millis(100));
    }
    assert_eq!(matched, 20);
    // bsproxy-cli reads the same.
    let out = bsproxy_e2e::certs::cli(&[
        "--server",
        &replay.addr.to_string(),
        "--json",
        "foot",
        "raw",
    ]);
    let cli: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        !offsets_of(&feet, "pressures", &cli["values"]).is_empty(),
        "{cli}"
    );
    // The joints follow the recording, until a client moves one.
    let rcb3 = robot.open(|c| Rcb3::open(c, "/dev/ttyUSB0")).unwrap();
    let recorded_frames: Vec<Vec<f64>> = joints
        .iter()
        .map(|(_, m)| {
            m["position"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        })
        .collect();
    let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 0.2);
    let now = rcb3.run(|r| r.positions_degrees()).unwrap();
    assert!(recorded_frames.iter().any(|f| near(f, &now)), "{now:?}");
    rcb3.run(|r| r.move_servo_degrees(3, 20.0, 127)).unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let now = rcb3.run(|r| r.positions_degrees()).unwrap();
        if (now[3] - 20.0).abs() < 0.5 {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "servo 3 did not follow the client: {now:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
