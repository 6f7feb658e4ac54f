//! What a stream can read from each device type, as the `devices!` list generates it: the
//! keys files and topics name types by, each type's reads and their commands, and the typed
//! reading decoded from a read's answer.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::device::brainpack::DeviceIds;
use bsproxy_proto::device::sample::Read;
use bsproxy_proto::device::{Effect, Reading};
use bsproxy_proto::*;

#[test]
fn every_type_has_one_key_and_is_found_by_it() {
    let keys: Vec<_> = DevType::ALL.iter().map(|t| t.key()).collect();
    assert_eq!(
        keys,
        ["i2c", "foot", "imu", "hand", "compass", "serial", "rcb3"]
    );
    for &t in DevType::ALL {
        assert_eq!(DevType::from_key(t.key()), Some(t));
    }
    assert_eq!(DevType::from_key("gyro"), None);
    for &r in Read::ALL {
        assert_eq!(Read::from_key(r.key()), Some(r));
    }
}

#[test]
fn the_sampled_types_and_what_each_reads() {
    let sampled: Vec<_> = DevType::sampled().collect();
    assert_eq!(sampled, [DevType::Foot, DevType::Imu, DevType::Rcb3]);
    assert_eq!(DevType::Foot.reads(), [Read::Raw, Read::Calibrated]);
    assert_eq!(DevType::Imu.reads(), [Read::Raw, Read::Calibrated]);
    assert_eq!(DevType::Rcb3.reads(), [Read::Positions]);
    assert_eq!(
        DevType::Foot.read_command(Read::Calibrated),
        Some(DeviceCommand::Foot(FootCmd::Calibrated))
    );
    assert_eq!(
        DevType::Imu.read_command(Read::Raw),
        Some(DeviceCommand::Imu(ImuCmd::Raw))
    );
    for &t in DevType::ALL {
        for &read in Read::ALL {
            let command = t.read_command(read);
            if t.reads().contains(&read) {
                let command = command.unwrap();
                // A read's command is one of the type's, and only reads: an observer may sample.
                assert_eq!(command.dev_type(), t, "{t} {read}");
                assert_eq!(command.effect(), Effect::Reads, "{t} {read}");
            } else {
                assert_eq!(command, None, "{t} {read}");
            }
        }
    }
}

#[test]
fn a_reads_answer_decodes_to_its_typed_reading() {
    let raw = DeviceCommand::Foot(FootCmd::Raw);
    let body: Vec<u8> = (1..=8u16).flat_map(u16::to_be_bytes).collect();
    assert_eq!(
        Reading::decode(&raw, &body).unwrap(),
        Some(Reading::Foot([1, 2, 3, 4, 5, 6, 7, 8]))
    );
    let imu = DeviceCommand::Imu(ImuCmd::Calibrated);
    assert_eq!(
        Reading::decode(&imu, &[128, 192, 64]).unwrap(),
        Some(Reading::Imu([128, 192, 64]))
    );
    let positions = DeviceCommand::Rcb3(Rcb3Cmd::Positions);
    let body: Vec<u8> = [16384u16; 24]
        .iter()
        .flat_map(|p| p.to_be_bytes())
        .collect();
    let reading = Reading::decode(&positions, &body).unwrap().unwrap();
    assert_eq!(reading, Reading::Rcb3([16384; 24]));
    assert_eq!(reading.dev_type(), DevType::Rcb3);
    assert_eq!(reading.numbers(), vec![16384; 24]);
    assert_eq!(Reading::Imu([128, 192, 64]).numbers(), [128, 192, 64]);
    // Short or long, an answer is an error, not a reading padded or cut.
    assert!(Reading::decode(&raw, &[0; 15]).is_err());
    assert!(Reading::decode(&imu, &[0; 4]).is_err());
    // An answer that is not a reading holds none.
    let ids = DeviceCommand::Foot(FootCmd::GetIds);
    assert_eq!(Reading::decode(&ids, &[0x42, 0x46, 3]).unwrap(), None);
    assert_eq!(
        Reading::from_reply(CommandReply::Hand(DeviceIds {
            dev_id: 0x4248,
            version: 1
        })),
        None
    );
}
