//! The simulated bus through embedded-hal 1.0, as any driver would use it.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::time::{Duration, Instant};

use bsproxy_proto::device::brainpack;
use bsproxy_proto::device::foot::FootReply;
use bsproxy_proto::device::imu::ImuReply;
use bsproxy_proto::device::I2cCommand;
use bsproxy_proto::{CommandReply, FootCmd, IdsOnlyCmd, ImuCmd};
use bsproxy_sim::model::stance::{self, Side};
use bsproxy_sim::robot::{self, addr, brainpack_bus};
use bsproxy_sim::{Fault, FaultTarget, SimBus};
use embedded_hal::i2c::{Error, ErrorKind, I2c, NoAcknowledgeSource};

fn bus() -> SimBus {
    brainpack_bus(Instant::now())
}

/// Runs a command's host-side exchange on the bus, as the server does.
fn command(bus: &mut SimBus, at: u8, cmd: I2cCommand) -> CommandReply {
    let ex = cmd.exchange();
    let mut reply = vec![0u8; ex.read_len];
    if reply.is_empty() {
        bus.write(at, ex.write()).unwrap();
    } else {
        bus.write_read(at, ex.write(), &mut reply).unwrap();
    }
    cmd.parse(&reply).unwrap()
}

fn foot(bus: &mut SimBus, at: u8, cmd: FootCmd) -> [u16; 8] {
    match command(bus, at, I2cCommand::Foot(cmd)) {
        CommandReply::Foot(FootReply::Readings(v)) => v,
        other => panic!("{other:?}"),
    }
}

fn imu(bus: &mut SimBus, cmd: ImuCmd) -> [u8; 3] {
    match command(bus, addr::IMU, I2cCommand::Imu(cmd)) {
        CommandReply::Imu(ImuReply::Readings(v)) => v,
        other => panic!("{other:?}"),
    }
}

#[test]
fn every_brainpack_device_reports_its_id() {
    let mut bus = bus();
    let mut asked = 0;
    for device in robot::I2C_DEVICES {
        let at = device.addr;
        let Some(expected) = device.dev_type.brainpack_id() else {
            continue;
        };
        let ex = brainpack::ids_exchange();
        let mut reply = vec![0u8; ex.read_len];
        bus.write_read(at, ex.write(), &mut reply).unwrap();
        let ids = brainpack::parse_any_ids(&reply).unwrap();
        assert_eq!(ids.dev_id, expected, "{device:?} at 0x{at:02x}");
        asked += 1;
    }
    assert_eq!(asked, 6, "both feet, the IMU, both hands and the compass");
    // Each type's own get ids accepts its id.
    let hand = command(
        &mut bus,
        addr::LEFT_HAND,
        I2cCommand::Hand(IdsOnlyCmd::GetIds),
    );
    assert!(matches!(hand, CommandReply::Hand(_)), "{hand:?}");
}

#[test]
fn feet_read_a_live_load_in_range() {
    let mut bus = bus();
    let first = foot(&mut bus, addr::LEFT_FOOT, FootCmd::Raw);
    assert!(first.iter().all(|&v| v <= 255));
    assert!(
        first.iter().any(|&v| v > 20),
        "a standing robot loads its feet: {first:?}"
    );
    let mut changed = false;
    for _ in 0..20 {
        std::thread::sleep(Duration::from_millis(20));
        changed |= foot(&mut bus, addr::LEFT_FOOT, FootCmd::Raw) != first;
    }
    assert!(changed, "readings must be alive, not constant");
}

#[test]
fn stance_shifts_weight_between_the_feet() {
    let total = |side, secs: f64| -> f64 {
        stance::foot_pressures(side, Duration::from_secs_f64(secs))
            .iter()
            .sum()
    };
    // A quarter period in, the weight is on the left; three quarters in, on the right.
    assert!(total(Side::Left, 1.0) > total(Side::Right, 1.0) + 200.0);
    assert!(total(Side::Right, 3.0) > total(Side::Left, 3.0) + 200.0);
}

#[test]
fn calibrate_zeroes_the_calibrated_readings() {
    let mut bus = bus();
    let before = foot(&mut bus, addr::RIGHT_FOOT, FootCmd::Calibrated);
    assert!(
        before.iter().any(|&v| v > 20),
        "uncalibrated reads the load: {before:?}"
    );
    command(
        &mut bus,
        addr::RIGHT_FOOT,
        I2cCommand::Foot(FootCmd::Calibrate),
    );
    let after = foot(&mut bus, addr::RIGHT_FOOT, FootCmd::Calibrated);
    assert!(
        after.iter().all(|&v| v <= 8),
        "calibrated right after calibrate: {after:?}"
    );
}

#[test]
fn imu_reads_one_g_on_the_axis_the_orientation_says_is_down() {
    let mut bus = bus();
    let near = |v: u8, expected: i32| (i32::from(v) - expected).abs() <= 10;
    let flat = imu(&mut bus, ImuCmd::Raw);
    assert!(
        near(flat[2], 192) && near(flat[0], 128) && near(flat[1], 128),
        "{flat:?}"
    );
    for (o, axis, value) in [
        (1u8, 2usize, 64),
        (2, 0, 192),
        (3, 0, 64),
        (4, 1, 192),
        (5, 1, 64),
    ] {
        let orientation = bsproxy_proto::Orientation::new(o).unwrap();
        command(
            &mut bus,
            addr::IMU,
            I2cCommand::Imu(ImuCmd::SetOrientation(orientation)),
        );
        let raw = imu(&mut bus, ImuCmd::Raw);
        assert!(near(raw[axis], value), "orientation {o}: {raw:?}");
    }
}

#[test]
fn imu_calibrate_with_orientation_levels_the_reading() {
    let mut bus = bus();
    let o = bsproxy_proto::Orientation::new(2).unwrap();
    command(
        &mut bus,
        addr::IMU,
        I2cCommand::Imu(ImuCmd::Calibrate(Some(o))),
    );
    let cal = imu(&mut bus, ImuCmd::Calibrated);
    let near = |v: u8, expected: i32| (i32::from(v) - expected).abs() <= 4;
    assert!(
        near(cal[0], 192) && near(cal[1], 128) && near(cal[2], 128),
        "{cal:?}"
    );
}

#[test]
fn absent_address_is_address_nack() {
    let mut bus = bus();
    let err = bus.read(0x42, &mut [0u8; 1]).unwrap_err();
    assert_eq!(
        err.kind(),
        ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address)
    );
}

#[test]
fn zero_length_write_probes() {
    let mut bus = bus();
    let found: Vec<u8> = (0x08..=0x77u8)
        .filter(|&a| bus.write(a, &[]).is_ok())
        .collect();
    assert_eq!(found, robot::scan_list());
}

#[test]
fn unknown_command_is_a_data_nack() {
    let mut bus = bus();
    let err = bus.write(addr::COMPASS, b"r").unwrap_err();
    assert_eq!(
        err.kind(),
        ErrorKind::NoAcknowledge(NoAcknowledgeSource::Data)
    );
}

#[test]
fn eeprom_through_embedded_hal_write_read() {
    let mut bus = bus();
    bus.write(addr::EEPROM, &[0x10, 1, 2, 3, 4]).unwrap();
    let mut out = [0u8; 6];
    bus.write_read(addr::EEPROM, &[0x0f], &mut out).unwrap();
    assert_eq!(out, [0xff, 1, 2, 3, 4, 0xff]);
    // The pointer auto-increments across transactions and wraps at 256.
    bus.write(addr::EEPROM, &[0xff, 0xaa, 0xbb]).unwrap();
    let mut two = [0u8; 2];
    bus.write_read(addr::EEPROM, &[0xff], &mut two).unwrap();
    assert_eq!(two, [0xaa, 0xbb]);
}

#[test]
fn adjacent_writes_are_one_write() {
    use embedded_hal::i2c::Operation;
    let mut bus = bus();
    bus.transaction(
        addr::EEPROM,
        &mut [Operation::Write(&[0x20]), Operation::Write(&[7, 8])],
    )
    .unwrap();
    let mut out = [0u8; 2];
    bus.write_read(addr::EEPROM, &[0x20], &mut out).unwrap();
    assert_eq!(out, [7, 8]);
}

#[test]
fn transactions_are_atomic_across_threads() {
    let bus = bus();
    let mut threads = Vec::new();
    for t in 0..4u8 {
        let mut bus = bus.clone();
        threads.push(std::thread::spawn(move || {
            let reg = t * 0x20;
            for i in 0..300u16 {
                let value = (i % 200) as u8;
                let mut back = [0u8; 1];
                // Write then read back in one transaction each; another thread's pointer move
                // must never land between the two parts.
                bus.write(addr::EEPROM, &[reg, value]).unwrap();
                bus.write_read(addr::EEPROM, &[reg], &mut back).unwrap();
                assert_eq!(back[0], value);
            }
        }));
    }
    for t in threads {
        t.join().unwrap();
    }
}

#[test]
fn fault_nack_on_one_device() {
    let mut bus = bus();
    bus.inject(FaultTarget::Device(addr::LEFT_FOOT), Fault::Nack);
    assert!(bus.write(addr::LEFT_FOOT, b"i").is_err());
    assert!(
        bus.write(addr::RIGHT_FOOT, b"i").is_ok(),
        "other devices are unaffected"
    );
    bus.clear(FaultTarget::Device(addr::LEFT_FOOT));
    assert!(bus.write(addr::LEFT_FOOT, b"i").is_ok());
}

#[test]
fn fault_nack_on_the_whole_bus() {
    let mut bus = bus();
    bus.inject(FaultTarget::Bus, Fault::Nack);
    assert!(bus.write(addr::IMU, &[]).is_err());
    bus.clear_all();
    assert!(bus.write(addr::IMU, &[]).is_ok());
}

#[test]
fn fault_stall_delays_then_succeeds() {
    let mut bus = bus();
    bus.inject(
        FaultTarget::Device(addr::IMU),
        Fault::Stall(Duration::from_millis(150)),
    );
    let start = Instant::now();
    assert!(bus.write(addr::IMU, b"i").is_ok());
    assert!(start.elapsed() >= Duration::from_millis(150));
}

#[test]
fn fault_stall_forever_ends_when_cleared() {
    let bus = bus();
    bus.inject(FaultTarget::Bus, Fault::Stall(Duration::MAX));
    let mut stalled = bus.clone();
    let before = bus.progress().completed;
    let worker = std::thread::spawn(move || stalled.write(addr::IMU, b"i"));
    assert!(
        bus.wait_for(Duration::from_secs(10), |p| p.stalled == 1),
        "the transfer reaches the stall"
    );
    // A stall for ever: however long we look, it stays held.
    assert!(!bus.wait_for(Duration::from_millis(100), |p| p.completed > before));
    assert!(!worker.is_finished(), "a stalled bus holds the transfer");
    bus.clear(FaultTarget::Bus);
    assert!(worker.join().unwrap().is_ok());
    assert_eq!(bus.progress().completed, before + 1);
    assert_eq!(bus.progress().stalled, 0);
}

#[test]
fn fault_corrupt_next_reply_hits_once() {
    let mut bus = bus();
    bus.inject(
        FaultTarget::Device(addr::LEFT_FOOT),
        Fault::CorruptNextReply,
    );
    let mut ids = [0u8; 3];
    bus.write_read(addr::LEFT_FOOT, b"i", &mut ids).unwrap();
    assert!(I2cCommand::Foot(FootCmd::GetIds).parse(&ids).is_err());
    bus.write_read(addr::LEFT_FOOT, b"i", &mut ids).unwrap();
    assert!(I2cCommand::Foot(FootCmd::GetIds).parse(&ids).is_ok());
}

#[test]
fn fault_vanish_and_come_back() {
    let mut bus = bus();
    bus.inject(FaultTarget::Device(addr::EEPROM), Fault::Vanish);
    let err = bus.write(addr::EEPROM, &[]).unwrap_err();
    assert_eq!(
        err.kind(),
        ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address)
    );
    bus.clear(FaultTarget::Device(addr::EEPROM));
    assert!(bus.write(addr::EEPROM, &[]).is_ok());
}
