//! The device-side protocols: BrainPack firmware exchanges (SPEC §7.4) and RCB-3 frames (§7.5).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::brainpack::{self, BrainpackError};
use bsproxy_proto::command::BrainpackKind;
use bsproxy_proto::rcb3::{self, LineItem, Rcb3Error};
use bsproxy_proto::*;

#[test]
fn brainpack_exchanges() {
    let foot_raw = brainpack::exchange(BrainpackKind::Foot, BrainpackCommand::Raw);
    assert_eq!((foot_raw.write(), foot_raw.read_len), (&b"r"[..], 16));
    let imu_cal = brainpack::exchange(BrainpackKind::Imu, BrainpackCommand::Calibrated);
    assert_eq!((imu_cal.write(), imu_cal.read_len), (&b"d"[..], 3));
    let orient = Orientation::new(4).unwrap();
    let set = brainpack::exchange(BrainpackKind::Imu, BrainpackCommand::SetOrientation(orient));
    assert_eq!((set.write(), set.read_len), (&[b'o', 4][..], 0));
    let ids = brainpack::exchange(BrainpackKind::Compass, BrainpackCommand::GetIds);
    assert_eq!((ids.write(), ids.read_len), (&b"i"[..], 3));
}

#[test]
fn brainpack_ids_reply_checks_the_device_id() {
    let ok = brainpack::parse_reply(
        BrainpackKind::Foot,
        BrainpackCommand::GetIds,
        &[0x42, 0x46, 3],
    );
    assert_eq!(
        ok,
        Ok(CommandReply::Ids(DeviceIds {
            dev_id: 0x4246,
            version: 3
        }))
    );
    let wrong = brainpack::parse_reply(
        BrainpackKind::Imu,
        BrainpackCommand::GetIds,
        &[0x42, 0x46, 3],
    );
    assert!(matches!(
        wrong,
        Err(BrainpackError::WrongDeviceId { got: 0x4246, .. })
    ));
}

#[test]
fn brainpack_foot_reading_over_255_is_corrupt() {
    let mut bytes = brainpack::encode_foot(&[10; 8]);
    bytes[4] = 0x01;
    let err = brainpack::parse_reply(BrainpackKind::Foot, BrainpackCommand::Raw, &bytes);
    assert_eq!(
        err,
        Err(BrainpackError::FootReadingRange {
            index: 2,
            value: 266
        })
    );
}

#[test]
fn brainpack_firmware_parses_what_the_host_writes() {
    for (kind, cmd) in [
        (BrainpackKind::Foot, BrainpackCommand::Raw),
        (BrainpackKind::Foot, BrainpackCommand::Calibrate(None)),
        (
            BrainpackKind::Imu,
            BrainpackCommand::Calibrate(Some(Orientation::new(1).unwrap())),
        ),
        (
            BrainpackKind::Imu,
            BrainpackCommand::SetOrientation(Orientation::new(5).unwrap()),
        ),
        (BrainpackKind::Hand, BrainpackCommand::GetIds),
    ] {
        let ex = brainpack::exchange(kind, cmd);
        assert_eq!(brainpack::parse_written(kind, ex.write()), Ok(cmd));
    }
    assert_eq!(
        brainpack::parse_written(BrainpackKind::Hand, b"r"),
        Err(BrainpackError::UnknownCommand(b'r'))
    );
    assert_eq!(
        brainpack::parse_written(BrainpackKind::Imu, &[b'o', 9]),
        Err(BrainpackError::BadParameters { cmd: b'o' })
    );
}

fn servo_move() -> Rcb3Command {
    Rcb3Command::MoveServo {
        servo: ServoId::new(3).unwrap(),
        pos: ServoPos::new(16417).unwrap(),
        speed: ServoSpeed::new(50).unwrap(),
    }
}

#[test]
fn rcb3_command_frames() {
    assert_eq!(
        rcb3::command_frame(Rcb3Command::Version).as_bytes(),
        &[0xff, 0xff]
    );
    assert_eq!(
        rcb3::command_frame(Rcb3Command::Positions).as_bytes(),
        &[0xf0, 0xf0]
    );
    // Speed goes before position on the line.
    let sum = (0xfeu32 + 1 + 3 + 50 + 0x40 + 0x21) as u8;
    assert_eq!(
        rcb3::command_frame(servo_move()).as_bytes(),
        &[0xfe, 0x01, 3, 50, 0x40, 0x21, sum]
    );
    let play = Rcb3Command::Play(PlayIndex::new(7).unwrap());
    assert_eq!(rcb3::command_frame(play).as_bytes(), &[0xf4, 0x01, 7, 0xfc]);
    assert_eq!(
        rcb3::command_frame(Rcb3Command::Stop).as_bytes(),
        &[0xf3, 0x01, 0xf4]
    );
}

#[test]
fn rcb3_replies_round_trip_and_checksum_is_checked() {
    let positions: [u16; 24] = std::array::from_fn(|i| 16384 + i as u16 * 10);
    let reply = rcb3::encode_positions_reply(&positions);
    assert_eq!(
        rcb3::parse_reply(Rcb3Command::Positions, &reply),
        Ok(CommandReply::Rcb3Positions(positions))
    );
    let mut bad = reply;
    bad[5] ^= 0x01;
    assert!(matches!(
        rcb3::parse_reply(Rcb3Command::Positions, &bad),
        Err(Rcb3Error::Checksum { .. })
    ));
    let version = rcb3::encode_version_reply("RCB-3 Ver.1.0 KHR-2HV");
    assert_eq!(
        rcb3::parse_reply(Rcb3Command::Version, &version),
        Ok(CommandReply::Rcb3Version(
            AsciiZ::new("v", "RCB-3 Ver.1.0 KHR-2HV").unwrap()
        ))
    );
}

#[test]
fn rcb3_ack_nack_and_short() {
    assert_eq!(
        rcb3::parse_reply(Rcb3Command::Stop, &[rcb3::ACK]),
        Ok(CommandReply::Done)
    );
    assert_eq!(
        rcb3::parse_reply(Rcb3Command::Stop, &[rcb3::NACK]),
        Err(Rcb3Error::Nack)
    );
    assert_eq!(
        rcb3::parse_reply(Rcb3Command::Positions, &[0; 10]),
        Err(Rcb3Error::Short {
            expected: 49,
            got: 10
        })
    );
    assert_eq!(rcb3::check_handshake(0x0d), Ok(()));
    assert!(rcb3::check_handshake(0x00).is_err());
}

#[test]
fn rcb3_line_parser_takes_frames_and_resyncs() {
    let mut line = vec![0x0d, 0x00, 0x42];
    line.extend_from_slice(rcb3::command_frame(servo_move()).as_bytes());
    line.extend_from_slice(&[0xf3, 0x01, 0x00]); // bad checksum
    line.extend_from_slice(rcb3::command_frame(Rcb3Command::Positions).as_bytes());
    let mut items = Vec::new();
    let mut rest = &line[..];
    while let Some((item, used)) = rcb3::take_line_item(rest) {
        items.push(item);
        rest = &rest[used..];
    }
    assert!(rest.is_empty());
    assert_eq!(
        items,
        vec![
            LineItem::Handshake,
            LineItem::Garbage,
            LineItem::Garbage,
            LineItem::Command {
                cmd: servo_move(),
                ack: true
            },
            LineItem::Rejected { nack: true },
            LineItem::Command {
                cmd: Rcb3Command::Positions,
                ack: false
            },
        ]
    );
}

#[test]
fn rcb3_line_parser_waits_for_a_partial_frame() {
    assert_eq!(rcb3::take_line_item(&[0xfe, 0x01, 0x03]), None);
}

#[test]
fn rcb3_move_with_out_of_range_servo_is_rejected() {
    let body = [0xfe, 0x01, 30, 50, 0x40, 0x00];
    let mut frame = body.to_vec();
    frame.push(rcb3::checksum(&body));
    assert_eq!(
        rcb3::take_line_item(&frame),
        Some((LineItem::Rejected { nack: true }, 7))
    );
}
