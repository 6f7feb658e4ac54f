//! Replay against recordings made by an MCAP writer that is not ours (the `mcap` crate's): the
//! readings in force at each moment, once and looping; and hostile files (a length that claims
//! more than the file, a recording cut short, a servo past its travel), each refused with the
//! record named, or read to its last whole record, never an abort.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use bsproxy_sim::replay::{scan, Replay, ReplayError};

const MS: u64 = 1_000_000;

/// A recording: each `(topic, addr, log time in ms, JSON message)` on its channel, in chunks
/// of `chunk` bytes.
fn recording(messages: &[(&str, Option<&str>, u64, serde_json::Value)], chunk: u64) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    {
        let options = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(chunk));
        let mut writer = options.create(&mut out).unwrap();
        let mut channels = BTreeMap::new();
        for (n, (topic, addr, at, value)) in messages.iter().enumerate() {
            let metadata: BTreeMap<String, String> = addr
                .map(|a| BTreeMap::from([("addr".to_string(), a.to_string())]))
                .unwrap_or_default();
            let id = *channels
                .entry(*topic)
                .or_insert_with(|| writer.add_channel(0, topic, "json", &metadata).unwrap());
            let header = mcap::records::MessageHeader {
                channel_id: id,
                sequence: n as u32,
                log_time: 1_000 * MS + at * MS,
                publish_time: 1_000 * MS + at * MS,
            };
            writer
                .write_to_known_channel(&header, value.to_string().as_bytes())
                .unwrap();
        }
        writer.finish().unwrap();
    }
    out.into_inner()
}

fn foot(pressure: u16) -> serde_json::Value {
    serde_json::json!({ "pressures": vec![pressure; 8], "total": 8 * pressure, "rtt_us": 1 })
}

fn joints(servo_3: f64) -> serde_json::Value {
    let mut position = vec![0.0; 24];
    position[3] = servo_3;
    serde_json::json!({ "name": vec!["x"; 24], "position": position, "rtt_us": 1 })
}

struct TempFile(PathBuf);

impl TempFile {
    fn new(tag: &str, bytes: &[u8]) -> TempFile {
        let path =
            std::env::temp_dir().join(format!("bsproxy-replay-{tag}-{}.mcap", std::process::id()));
        std::fs::write(&path, bytes).unwrap();
        TempFile(path)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[test]
fn each_reading_is_in_force_until_the_next_once_and_looping() {
    let messages = [
        ("/foot/left/raw", Some("0x10"), 0, foot(1)),
        ("/rcb3/body/positions", None, 0, joints(0.0)),
        ("/foot/left/raw", Some("0x10"), 10, foot(2)),
        (
            "/foot/left/raw/status",
            None,
            15,
            serde_json::json!({ "ok": true }),
        ),
        ("/foot/left/raw", Some("0x10"), 20, foot(3)),
        ("/rcb3/body/positions", None, 20, joints(30.0)),
    ];
    // Small chunks: the replay crosses from one to the next.
    let file = TempFile::new("pace", &recording(&messages, 64));
    let start = Instant::now();
    let at = |ms: u64| start + Duration::from_millis(ms);
    let once = Replay::load(&file.0, false, start).unwrap();
    assert_eq!(once.duration(), Duration::from_millis(20));
    assert_eq!(once.foot(0x10, at(0)), Some([1; 8]));
    assert_eq!(once.foot(0x10, at(9)), Some([1; 8]));
    assert_eq!(once.foot(0x10, at(10)), Some([2; 8]));
    // An earlier moment asked later (another device's thread) changes nothing.
    assert_eq!(once.foot(0x10, at(5)), Some([2; 8]));
    assert_eq!(once.joints(at(19)).map(|p| p[3]), Some(16384));
    assert_eq!(once.joints(at(25)).map(|p| p[3]), Some(16484));
    assert_eq!(once.foot(0x10, at(500)), Some([3; 8]));
    assert_eq!(once.foot(0x11, at(500)), None);
    assert_eq!(once.imu(0x71, at(500)), None);

    let looping = Replay::load(&file.0, true, start).unwrap();
    assert_eq!(looping.foot(0x10, at(15)), Some([2; 8]));
    // The second lap starts again with the first readings.
    assert_eq!(looping.foot(0x10, at(25)), Some([1; 8]));
    assert_eq!(looping.foot(0x10, at(31)), Some([2; 8]));
    assert_eq!(looping.joints(at(45)).map(|p| p[3]), Some(16384));
}

/// Where the first channel record's topic length is: after the magic, the header record, and
/// the chunk's own fields.
fn topic_length_at(bytes: &[u8]) -> usize {
    let topic = b"/foot/left/raw";
    let found = bytes.windows(topic.len()).position(|w| w == topic).unwrap();
    found - 4
}

#[test]
fn a_length_that_claims_4_gib_is_refused_with_its_record_named() {
    let mut bytes = recording(&[("/foot/left/raw", None, 0, foot(1))], 1 << 20);
    let at = topic_length_at(&bytes);
    bytes[at..at + 4].copy_from_slice(&0xffff_fff0u32.to_le_bytes());
    let err = scan(Cursor::new(bytes), "bad.mcap").unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ReplayError::Mcap { .. }), "{text}");
    assert!(
        text.contains("(opcode 0x04): the topic declares 4294967280 bytes"),
        "{text}"
    );
}

#[test]
fn a_servo_past_its_travel_refuses_the_file_with_the_message_named() {
    let bytes = recording(
        &[
            ("/rcb3/body/positions", None, 0, joints(0.0)),
            ("/rcb3/body/positions", None, 10, joints(4899.9)),
        ],
        1 << 20,
    );
    let text = scan(Cursor::new(bytes), "far.mcap")
        .unwrap_err()
        .to_string();
    assert!(
        text.starts_with("far.mcap: the message at byte ")
            && text.ends_with(
                "on /rcb3/body/positions: servo 3 at +4899.9 deg is outside the servos' travel ±135 deg"
            ),
        "{text}"
    );
}

#[test]
fn a_recording_cut_short_replays_to_its_last_whole_chunk() {
    let messages: Vec<_> = (0..200)
        .map(|n| ("/foot/left/raw", Some("0x10"), n, foot(n as u16)))
        .collect();
    let mut bytes = recording(&messages, 512);
    let whole = bytes.len();
    bytes.truncate(whole * 2 / 3);
    let summary = scan(Cursor::new(bytes.clone()), "cut.mcap").unwrap();
    assert!(summary.samples > 50 && summary.samples < 200, "{summary:?}");
    // Cut anywhere, it is read or refused, never a panic.
    for len in (0..whole).step_by(97) {
        let _ = scan(
            Cursor::new(bytes.get(..len.min(bytes.len())).unwrap().to_vec()),
            "x",
        );
    }
}
