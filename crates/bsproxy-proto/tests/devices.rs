//! The device-side protocols: BrainPack firmware exchanges (protocol.md §7.4) and RCB-3 frames (§7.5).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::device::brainpack::BrainpackError;
use bsproxy_proto::device::foot::{self, FootReply};
use bsproxy_proto::device::i2c::OnI2c;
use bsproxy_proto::device::imu::ImuReply;
use bsproxy_proto::device::rcb3::{self, LineItem, Rcb3Error, Rcb3Reply};
use bsproxy_proto::device::serial::{Frames, FramesError, OnSerial};
use bsproxy_proto::*;

#[test]
fn brainpack_exchanges() {
    let foot_raw = FootCmd::Raw.exchange();
    assert_eq!((foot_raw.write(), foot_raw.read_len), (&b"r"[..], 16));
    let imu_cal = ImuCmd::Calibrated.exchange();
    assert_eq!((imu_cal.write(), imu_cal.read_len), (&b"d"[..], 3));
    let orient = Orientation::new(4).unwrap();
    let set = ImuCmd::SetOrientation(orient).exchange();
    assert_eq!((set.write(), set.read_len), (&[b'o', 4][..], 0));
    let ids = IdsOnlyCmd::GetIds.exchange();
    assert_eq!((ids.write(), ids.read_len), (&b"i"[..], 3));
}

#[test]
fn brainpack_ids_reply_checks_the_device_id() {
    assert_eq!(
        FootCmd::GetIds.parse(DevType::Foot, &[0x42, 0x46, 3]),
        Ok(FootReply::Ids(DeviceIds {
            dev_id: 0x4246,
            version: 3
        }))
    );
    assert!(matches!(
        ImuCmd::GetIds.parse(DevType::Imu, &[0x42, 0x46, 3]),
        Err(FirmwareError::Brainpack(BrainpackError::WrongDeviceId {
            got: 0x4246,
            ..
        }))
    ));
    assert_eq!(
        ImuCmd::Calibrate(None).parse(DevType::Imu, &[]),
        Ok(ImuReply::Done)
    );
}

#[test]
fn brainpack_foot_reading_over_255_is_corrupt() {
    let mut bytes = foot::encode_readings(&[10; 8]);
    bytes[4] = 0x01;
    assert_eq!(
        FootCmd::Raw.parse(DevType::Foot, &bytes),
        Err(FirmwareError::Brainpack(BrainpackError::FootReadingRange {
            index: 2,
            value: 266,
            max: 255,
        }))
    );
}

#[test]
fn brainpack_firmware_parses_what_the_host_writes() {
    for cmd in FootCmd::ALL {
        assert_eq!(FootCmd::from_written(cmd.exchange().write()), Ok(*cmd));
    }
    for cmd in [
        ImuCmd::GetIds,
        ImuCmd::Raw,
        ImuCmd::Calibrated,
        ImuCmd::Calibrate(None),
        ImuCmd::Calibrate(Some(Orientation::new(1).unwrap())),
        ImuCmd::SetOrientation(Orientation::new(5).unwrap()),
    ] {
        assert_eq!(ImuCmd::from_written(cmd.exchange().write()), Ok(cmd));
    }
    let hand = IdsOnlyCmd::GetIds;
    assert_eq!(IdsOnlyCmd::from_written(hand.exchange().write()), Ok(hand));
    assert_eq!(
        IdsOnlyCmd::from_written(b"r"),
        Err(BrainpackError::UnknownCommand(b'r'))
    );
    assert_eq!(
        ImuCmd::from_written(&[b'o', 9]),
        Err(BrainpackError::BadParameters { cmd: b'o' })
    );
    assert_eq!(
        FootCmd::from_written(b"o"),
        Err(BrainpackError::UnknownCommand(b'o'))
    );
}

#[test]
fn rcb3_exchanges_carry_the_handshake_and_reply_length() {
    let ex = Rcb3Cmd::Positions.exchange();
    assert_eq!(ex.frame(), &[0xf0, 0xf0]);
    assert_eq!(ex.reply_len, rcb3::POSITIONS_REPLY_LEN);
    assert_eq!(ex.handshake.map(|h| h.byte), Some(rcb3::HANDSHAKE));
    assert_eq!(
        Rcb3Cmd::Stop.refusal(&[rcb3::NACK]),
        Some(FirmwareError::Rcb3(Rcb3Error::Nack))
    );
    assert_eq!(Rcb3Cmd::Stop.refusal(&[]), None);
}

fn servo_move() -> Rcb3Cmd {
    Rcb3Cmd::MoveServo {
        servo: ServoId::new(3).unwrap(),
        pos: ServoPos::new(16417).unwrap(),
        speed: ServoSpeed::new(50).unwrap(),
    }
}

#[test]
fn rcb3_command_frames() {
    assert_eq!(
        rcb3::command_frame(Rcb3Cmd::Version).as_bytes(),
        &[0xff, 0xff]
    );
    assert_eq!(
        rcb3::command_frame(Rcb3Cmd::Positions).as_bytes(),
        &[0xf0, 0xf0]
    );
    // Speed goes before position on the line.
    let sum = (0xfeu32 + 1 + 3 + 50 + 0x40 + 0x21) as u8;
    assert_eq!(
        rcb3::command_frame(servo_move()).as_bytes(),
        &[0xfe, 0x01, 3, 50, 0x40, 0x21, sum]
    );
    let play = Rcb3Cmd::Play(PlayIndex::new(7).unwrap());
    assert_eq!(rcb3::command_frame(play).as_bytes(), &[0xf4, 0x01, 7, 0xfc]);
    assert_eq!(
        rcb3::command_frame(Rcb3Cmd::Stop).as_bytes(),
        &[0xf3, 0x01, 0xf4]
    );
}

#[test]
fn rcb3_replies_round_trip_and_checksum_is_checked() {
    let positions: [u16; 24] = std::array::from_fn(|i| 16384 + i as u16 * 10);
    let reply = rcb3::encode_positions_reply(&positions);
    assert_eq!(
        rcb3::parse_reply(Rcb3Cmd::Positions, &reply),
        Ok(Rcb3Reply::Positions(positions))
    );
    let mut bad = reply;
    bad[5] ^= 0x01;
    assert!(matches!(
        rcb3::parse_reply(Rcb3Cmd::Positions, &bad),
        Err(Rcb3Error::Checksum { .. })
    ));
    let version = rcb3::encode_version_reply("RCB-3 Ver.1.0 KHR-2HV");
    assert_eq!(
        rcb3::parse_reply(Rcb3Cmd::Version, &version),
        Ok(Rcb3Reply::Version(
            AsciiZ::new("v", "RCB-3 Ver.1.0 KHR-2HV").unwrap()
        ))
    );
}

#[test]
fn rcb3_ack_nack_and_short() {
    assert_eq!(
        rcb3::parse_reply(Rcb3Cmd::Stop, &[rcb3::ACK]),
        Ok(Rcb3Reply::Done)
    );
    assert_eq!(
        rcb3::parse_reply(Rcb3Cmd::Stop, &[rcb3::NACK]),
        Err(Rcb3Error::Nack)
    );
    assert_eq!(
        rcb3::parse_reply(Rcb3Cmd::Positions, &[0; 10]),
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
    line.extend_from_slice(rcb3::command_frame(Rcb3Cmd::Positions).as_bytes());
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
                cmd: Rcb3Cmd::Positions,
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

#[test]
fn rcb3_raw_bytes_are_read_as_the_commands_their_frames_carry() {
    let frame = |cmd| rcb3::command_frame(cmd).as_bytes().to_vec();
    let mv = servo_move();
    let mut bytes = vec![rcb3::HANDSHAKE];
    bytes.extend(frame(mv));
    bytes.push(rcb3::HANDSHAKE);
    bytes.extend(frame(Rcb3Cmd::Stop));
    bytes.extend(frame(Rcb3Cmd::Positions));
    assert_eq!(
        rcb3::commands_in(&bytes),
        Ok(Frames {
            commands: vec![
                DeviceCommand::Rcb3(mv),
                DeviceCommand::Rcb3(Rcb3Cmd::Stop),
                DeviceCommand::Rcb3(Rcb3Cmd::Positions),
            ],
            // Two echoes, two ACKs, the positions.
            reply_len: 2 + 2 + rcb3::POSITIONS_REPLY_LEN,
            reply_wait_ms: rcb3::LONG_REPLY_TIMEOUT_MS,
        })
    );
    // Handshakes alone carry no command but their echoes; nothing at all is nothing.
    assert_eq!(
        rcb3::commands_in(&[rcb3::HANDSHAKE; 3]),
        Ok(Frames {
            commands: Vec::new(),
            reply_len: 3,
            reply_wait_ms: rcb3::ACK_TIMEOUT_MS,
        })
    );
    assert_eq!(rcb3::commands_in(&[]), Ok(Frames::default()));
    // A frame that asks for no ACK gets none.
    let quiet = [0xf3, 0x00, 0xf3];
    assert_eq!(rcb3::commands_in(&quiet).map(|f| f.reply_len), Ok(0));
    // What the board would drop, wait on, or refuse is refused, where it is.
    let device = "RCB-3";
    let mut garbage = frame(Rcb3Cmd::Stop);
    garbage.push(0x41);
    assert_eq!(
        rcb3::commands_in(&garbage),
        Err(FramesError::Garbage {
            device,
            at: 3,
            byte: 0x41
        })
    );
    let whole = frame(mv);
    assert_eq!(
        rcb3::commands_in(&whole[..6]),
        Err(FramesError::Partial {
            device,
            at: 0,
            got: 6
        })
    );
    let mut bad_sum = frame(mv);
    if let Some(last) = bad_sum.last_mut() {
        *last ^= 1;
    }
    assert_eq!(
        rcb3::commands_in(&bad_sum),
        Err(FramesError::Rejected { device, at: 0 })
    );
    // A keep-alive is the daemon's, not the board's: no frame carries it.
    assert_eq!(
        rcb3::commands_in(b"k"),
        Err(FramesError::Garbage {
            device,
            at: 0,
            byte: b'k'
        })
    );
    assert!(rcb3::command_frame(Rcb3Cmd::KeepAlive)
        .as_bytes()
        .is_empty());
}
