//! The RCB-3 firmware and the loopback plug over real ptys, driven from the host side through
//! the `serialport` crate exactly as a host program opens `/dev/ttyUSB0`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::io::{Read, Write};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use bsproxy_proto::device::rcb3;
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::{PlayIndex, Rcb3Cmd, ServoId, ServoPos, ServoSpeed};
use bsproxy_sim::serial::{LoopbackPlug, Rcb3Firmware, RCB3_VERSION_TEXT};
use bsproxy_sim::{PtyDevice, SimRobot};
use serialport::{SerialPort, TTYPort};

/// Polls `check` until it gives a value, for at most 10 s: the board's own report is the
/// event (a servo moves at its commanded speed; no fixed sleep is long enough everywhere).
fn until<T>(mut check: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(value) = check() {
            return value;
        }
        assert!(Instant::now() < deadline, "the board never got there");
    }
}

fn open(dev: &PtyDevice) -> TTYPort {
    serialport::new(dev.path().to_string_lossy(), 115_200)
        .timeout(Duration::from_millis(500))
        .open_native()
        .unwrap()
}

fn rcb3_device() -> PtyDevice {
    PtyDevice::spawn(
        Arc::new(Mutex::new(Rcb3Firmware::new(Instant::now()))),
        false,
    )
    .unwrap()
}

fn read_exact(port: &mut TTYPort, n: usize) -> Vec<u8> {
    let mut buf = vec![0u8; n];
    port.read_exact(&mut buf).unwrap();
    buf
}

fn handshake(port: &mut TTYPort) {
    port.write_all(&[rcb3::HANDSHAKE]).unwrap();
    assert_eq!(read_exact(port, 1), vec![rcb3::HANDSHAKE]);
}

/// Asks for the positions until the board answers the whole exchange right (its echo, then a
/// reply with a good checksum): the event that it has dropped whatever partial frame it held
/// and answered what it was sent before. What it said meanwhile is passed over.
fn resynced(port: &mut TTYPort) {
    until(|| {
        port.clear(serialport::ClearBuffer::Input).unwrap();
        port.write_all(&[rcb3::HANDSHAKE]).unwrap();
        let mut echo = [0u8; 1];
        if port.read_exact(&mut echo).is_err() || echo[0] != rcb3::HANDSHAKE {
            return None;
        }
        port.write_all(rcb3::command_frame(Rcb3Cmd::Positions).as_bytes())
            .unwrap();
        let mut reply = vec![0u8; rcb3::reply_len(Rcb3Cmd::Positions)];
        port.read_exact(&mut reply).ok()?;
        rcb3::parse_reply(Rcb3Cmd::Positions, &reply).ok()
    });
}

fn send(port: &mut TTYPort, cmd: Rcb3Cmd) -> Result<Rcb3Reply, rcb3::Rcb3Error> {
    handshake(port);
    port.write_all(rcb3::command_frame(cmd).as_bytes()).unwrap();
    let reply = read_exact(port, rcb3::reply_len(cmd));
    rcb3::parse_reply(cmd, &reply)
}

fn positions(port: &mut TTYPort) -> [u16; 24] {
    match send(port, Rcb3Cmd::Positions).unwrap() {
        Rcb3Reply::Positions(p) => p,
        other => panic!("{other:?}"),
    }
}

#[test]
fn version_is_64_ascii_bytes_with_checksum() {
    let dev = rcb3_device();
    let mut port = open(&dev);
    handshake(&mut port);
    port.write_all(&[0xff, 0xff]).unwrap();
    let reply = read_exact(&mut port, 65);
    assert!(reply[..64].iter().all(u8::is_ascii));
    assert_eq!(reply[64], rcb3::checksum(&reply[..64]));
    match rcb3::parse_reply(Rcb3Cmd::Version, &reply).unwrap() {
        Rcb3Reply::Version(v) => assert_eq!(v.as_str(), RCB3_VERSION_TEXT),
        other => panic!("{other:?}"),
    }
}

#[test]
fn positions_start_at_home_and_move_toward_a_target() {
    let dev = rcb3_device();
    let mut port = open(&dev);
    let home = positions(&mut port);
    assert!(home.iter().all(|&p| (1..=32767).contains(&p)));
    // Byte-exact move frame: FE opt port speed posH posL sum.
    handshake(&mut port);
    let frame = [0xfe, 0x01, 0x00, 20, 0x41, 0x00];
    port.write_all(&frame).unwrap();
    port.write_all(&[rcb3::checksum(&frame)]).unwrap();
    assert_eq!(read_exact(&mut port, 1), vec![rcb3::ACK]);
    let moving = until(|| Some(positions(&mut port)[0]).filter(|&p| p != home[0]));
    assert!(
        moving > home[0] && moving < 0x4100,
        "part way at speed 20: {moving}"
    );
    let fast = Rcb3Cmd::MoveServo {
        servo: ServoId::new(0).unwrap(),
        pos: ServoPos::new(0x4100).unwrap(),
        speed: ServoSpeed::new(127).unwrap(),
    };
    assert_eq!(send(&mut port, fast), Ok(Rcb3Reply::Done));
    // 256 raw at 2000 raw/s (90 degrees in 0.15 s) takes about an eighth of a second.
    until(|| (positions(&mut port)[0] == 0x4100).then_some(()));
    // Past its travel (135 degrees, 450 raw either side of centre) a servo stops at its stop.
    let past = Rcb3Cmd::MoveServo {
        servo: ServoId::new(0).unwrap(),
        pos: ServoPos::new(0x4400).unwrap(),
        speed: ServoSpeed::new(127).unwrap(),
    };
    assert_eq!(send(&mut port, past), Ok(Rcb3Reply::Done));
    until(|| (positions(&mut port)[0] == 16384 + 450).then_some(()));
}

#[test]
fn play_changes_positions_and_stop_freezes_them() {
    let dev = rcb3_device();
    let mut port = open(&dev);
    let home = positions(&mut port);
    let wave = Rcb3Cmd::Play(PlayIndex::new(2).unwrap());
    assert_eq!(send(&mut port, wave), Ok(Rcb3Reply::Done));
    until(|| (positions(&mut port) != home).then_some(()));
    assert_eq!(send(&mut port, Rcb3Cmd::Stop), Ok(Rcb3Reply::Done));
    let stopped = positions(&mut port);
    // Standing still is seen over a window: a playing motion would move within it.
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(
        positions(&mut port),
        stopped,
        "stop holds every servo where it is"
    );
}

#[test]
fn every_motion_index_is_accepted() {
    let dev = rcb3_device();
    let mut port = open(&dev);
    for i in 0..=84 {
        let play = Rcb3Cmd::Play(PlayIndex::new(i).unwrap());
        assert_eq!(send(&mut port, play), Ok(Rcb3Reply::Done), "motion {i}");
    }
}

#[test]
fn bad_checksum_gets_nack() {
    let dev = rcb3_device();
    let mut port = open(&dev);
    handshake(&mut port);
    port.write_all(&[0xf3, 0x01, 0x00]).unwrap();
    assert_eq!(read_exact(&mut port, 1), vec![rcb3::NACK]);
    handshake(&mut port);
    port.write_all(&[0xf0, 0x00]).unwrap();
    assert_eq!(
        read_exact(&mut port, 1),
        vec![rcb3::NACK],
        "a bad query is refused too"
    );
}

#[test]
fn recovers_after_garbage_and_a_partial_frame() {
    let dev = rcb3_device();
    let mut port = open(&dev);
    // Garbage, then the start of a move that never finishes.
    port.write_all(&[0x00, 0x42, 0x99, 0xfe, 0x01, 0x03])
        .unwrap();
    resynced(&mut port);
    let p = positions(&mut port);
    assert!(p.iter().all(|&v| v > 0));
    assert_eq!(send(&mut port, Rcb3Cmd::Stop), Ok(Rcb3Reply::Done));
}

#[test]
fn survives_random_bytes() {
    let dev = rcb3_device();
    let mut port = open(&dev);
    let mut x: u32 = 12345;
    let noise: Vec<u8> = (0..4096)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as u8
        })
        .collect();
    port.write_all(&noise).unwrap();
    resynced(&mut port);
    positions(&mut port);
}

#[test]
fn loopback_plug_echoes_every_byte() {
    let dev = PtyDevice::spawn(Arc::new(Mutex::new(LoopbackPlug)), false).unwrap();
    let mut port = open(&dev);
    let data: Vec<u8> = (0..=255u8).collect();
    port.write_all(&data).unwrap();
    assert_eq!(read_exact(&mut port, 256), data);
}

#[test]
fn unplugged_tty_hangs_up_and_replug_keeps_the_board_state() {
    let robot = SimRobot::start(false).unwrap();
    let path = robot.tty_path("/dev/ttyUSB0").unwrap();
    let mut port = serialport::new(path.to_string_lossy(), 115_200)
        .timeout(Duration::from_millis(300))
        .open_native()
        .unwrap();
    let target = Rcb3Cmd::MoveServo {
        servo: ServoId::new(5).unwrap(),
        pos: ServoPos::new(16700).unwrap(),
        speed: ServoSpeed::new(127).unwrap(),
    };
    assert_eq!(send(&mut port, target), Ok(Rcb3Reply::Done));
    assert!(robot.unplug("/dev/ttyUSB0"));
    assert!(robot.tty_path("/dev/ttyUSB0").is_none());
    let mut buf = [0u8; 1];
    let gone = port
        .write_all(&[rcb3::HANDSHAKE])
        .and_then(|_| port.read(&mut buf));
    // A hang-up is end of file or an I/O error, never a read that merely timed out.
    match gone {
        Ok(0) => {}
        Err(e) if e.kind() != std::io::ErrorKind::TimedOut => {}
        other => panic!("a hung-up tty must say so: {other:?}"),
    }
    let new_path = robot.replug("/dev/ttyUSB0").unwrap().unwrap();
    let mut port = serialport::new(new_path.to_string_lossy(), 115_200)
        .timeout(Duration::from_millis(500))
        .open_native()
        .unwrap();
    // The board kept its target across the replug: servo 5 gets there.
    let deadline = Instant::now() + Duration::from_secs(5);
    while positions(&mut port)[5] != 16700 {
        assert!(
            Instant::now() < deadline,
            "servo 5 never reached its target"
        );
    }
}
