//! Device core messages and device commands (protocol.md §6, §7) on every simulated device.

use std::time::Duration;

use bsproxy_e2e::{foot, hex, ids_only, imu, rcb3, Server};
use bsproxy_proto::device::foot::FootReply;
use bsproxy_proto::device::imu::ImuReply;
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;

fn addr(a: u8) -> Option<I2cAddr> {
    Some(I2cAddr::new(a).unwrap())
}

fn rlen(n: u8) -> ReadLen {
    ReadLen::new(n).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn generic_i2c_read_write_transaction_on_the_eeprom() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let bus = c.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    let write = Request::DevWrite {
        handle: bus,
        addr: addr(0x50),
        data: vec![0x40, 1, 2, 3, 4, 5],
    };
    assert_eq!(c.pass(&write).await, Reply::Written(6));
    let trans = Request::DevTrans {
        handle: bus,
        addr: addr(0x50),
        rlen: rlen(5),
        data: vec![0x40],
    };
    assert_eq!(c.pass(&trans).await, Reply::Trans(vec![1, 2, 3, 4, 5]));
    // Set the pointer, then a plain read continues from it.
    c.pass(&Request::DevWrite {
        handle: bus,
        addr: addr(0x50),
        data: vec![0x42],
    })
    .await;
    let read = Request::DevRead {
        handle: bus,
        addr: addr(0x50),
        rlen: rlen(3),
    };
    assert_eq!(c.pass(&read).await, Reply::Read(vec![3, 4, 5]));
    // Byte-exact: write 2 bytes to 0x50 via handle 0.
    assert_eq!(
        c.exchange(&hex("77 21 04 00 50 60 aa")).await,
        hex("77 21 50 01 02")
    );
    let absent = Request::DevRead {
        handle: bus,
        addr: addr(0x42),
        rlen: rlen(1),
    };
    assert_eq!(
        c.fail(&absent).await,
        "no acknowledge from i2c address 0x42"
    );
    assert_eq!(
        c.pass(&Request::DevScan { handle: bus }).await,
        Reply::Scan(
            bsproxy_sim::robot::scan_list()
                .into_iter()
                .map(|a| I2cAddr::new(a).unwrap())
                .collect()
        )
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn foot_commands_and_raw_io_at_its_own_address() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let left = c.open(DevType::Foot, Some(0x10), "/dev/i2c/0").await;
    assert_eq!(
        c.pass(&foot(left, FootCmd::GetIds)).await,
        Reply::Command(CommandReply::Foot(FootReply::Ids(DeviceIds {
            dev_id: 0x4246,
            version: 3
        })))
    );
    let Reply::Command(CommandReply::Foot(FootReply::Readings(raw))) =
        c.pass(&foot(left, FootCmd::Raw)).await
    else {
        panic!()
    };
    assert!(
        raw.iter().all(|&v| v <= 255) && raw.iter().any(|&v| v > 20),
        "{raw:?}"
    );
    c.pass(&foot(left, FootCmd::Calibrate)).await;
    let Reply::Command(CommandReply::Foot(FootReply::Readings(cal))) =
        c.pass(&foot(left, FootCmd::Calibrated)).await
    else {
        panic!()
    };
    assert!(
        cal.iter().all(|&v| v <= 10),
        "calibrated right after calibrate: {cal:?}"
    );
    // Raw I/O on a BrainPack handle goes to its own address: the firmware's ids command.
    let trans = Request::DevTrans {
        handle: left,
        addr: None,
        rlen: rlen(3),
        data: b"i".to_vec(),
    };
    assert_eq!(c.pass(&trans).await, Reply::Trans(vec![0x42, 0x46, 3]));
    // Set orientation is an IMU command; no typed request can carry it to a foot.
    let frame = c.exchange(&[0x21, 0x50, 0x03, left.0, b'o', 0x00]).await;
    assert_eq!(&frame[..3], &[0x21, 0x50, b'F']);
    let text = String::from_utf8_lossy(&frame[4..frame.len() - 1]).into_owned();
    assert_eq!(
        text,
        "command 0x6f is not defined for BrainPack foot (allowed: 'i', 'c', 'r', 'd')"
    );
    let ioctl = Request::DevIoctl {
        handle: left,
        settings: LineSettings::RCB3,
    };
    assert_eq!(
        c.fail(&ioctl).await,
        "ioctl is not supported on BrainPack foot handles"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn imu_commands() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Imu, Some(0x71), "/dev/i2c-0").await;
    assert_eq!(
        c.pass(&imu(h, ImuCmd::GetIds)).await,
        Reply::Command(CommandReply::Imu(ImuReply::Ids(DeviceIds {
            dev_id: 0x4249,
            version: 3
        })))
    );
    let Reply::Command(CommandReply::Imu(ImuReply::Readings(flat))) =
        c.pass(&imu(h, ImuCmd::Raw)).await
    else {
        panic!()
    };
    assert!((i32::from(flat[2]) - 192).abs() <= 10, "1 g on z: {flat:?}");
    c.pass(&imu(
        h,
        ImuCmd::SetOrientation(Orientation::new(2).unwrap()),
    ))
    .await;
    let Reply::Command(CommandReply::Imu(ImuReply::Readings(side))) =
        c.pass(&imu(h, ImuCmd::Raw)).await
    else {
        panic!()
    };
    assert!((i32::from(side[0]) - 192).abs() <= 10, "1 g on x: {side:?}");
    // Calibrate with and without the orientation byte [compat].
    assert_eq!(
        c.exchange(&hex("21 30 03 00 63 01")).await,
        hex("21 30 50 00")
    );
    assert_eq!(c.exchange(&hex("21 31 02 00 63")).await, hex("21 31 50 00"));
    let Reply::Command(CommandReply::Imu(ImuReply::Readings(cal))) =
        c.pass(&imu(h, ImuCmd::Calibrated)).await
    else {
        panic!()
    };
    assert!(
        (i32::from(cal[2]) - 64).abs() <= 4,
        "orientation 1: -z down: {cal:?}"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hand_and_compass_answer_ids_only() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let hand = c.open(DevType::Hand, Some(0x21), "/dev/i2c-0").await;
    let compass = c.open(DevType::Compass, Some(0x1e), "/dev/i2c-0").await;
    let ids = ids_only;
    assert!(matches!(
        c.pass(&ids(hand, DevType::Hand)).await,
        Reply::Command(CommandReply::Hand(DeviceIds { dev_id: 0x4248, .. }))
    ));
    assert!(matches!(
        c.pass(&ids(compass, DevType::Compass)).await,
        Reply::Command(CommandReply::Compass(DeviceIds { dev_id: 0x4243, .. }))
    ));
    let answer = c.exchange(&[0x21, 0x40, 0x02, compass.0, b'r']).await;
    assert_eq!(
        &answer[4..],
        b"the command set of BrainPack compass is not defined; only 'i' (get ids) is\0"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rcb3_commands_and_raw_serial_io() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    match c.pass(&rcb3(h, Rcb3Cmd::Version)).await {
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Version(v))) => {
            assert!(v.as_str().starts_with("RCB-3"))
        }
        other => panic!("{other:?}"),
    }
    let positions = |r: Reply| match r {
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(p))) => p,
        other => panic!("{other:?}"),
    };
    let home = positions(c.pass(&rcb3(h, Rcb3Cmd::Positions)).await);
    let target = home[3] + 200;
    let mv = Rcb3Cmd::MoveServo {
        servo: ServoId::new(3).unwrap(),
        pos: ServoPos::new(target).unwrap(),
        speed: ServoSpeed::new(127).unwrap(),
    };
    assert_eq!(
        c.pass(&rcb3(h, mv)).await,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Done))
    );
    // The board's positions report the servo arriving (at its commanded speed).
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while positions(c.pass(&rcb3(h, Rcb3Cmd::Positions)).await)[3] != target {
        assert!(
            std::time::Instant::now() < deadline,
            "servo 3 never arrived"
        );
    }
    let play = Rcb3Cmd::Play(PlayIndex::new(5).unwrap());
    assert_eq!(
        c.pass(&rcb3(h, play)).await,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Done))
    );
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while positions(c.pass(&rcb3(h, Rcb3Cmd::Positions)).await)[1] == home[1] {
        assert!(
            std::time::Instant::now() < deadline,
            "motion 5 raises the arms"
        );
    }
    assert_eq!(
        c.pass(&rcb3(h, Rcb3Cmd::Stop)).await,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Done))
    );
    // Raw serial I/O on the RCB-3's handle: the handshake byte comes back.
    let trans = Request::DevTrans {
        handle: h,
        addr: None,
        rlen: rlen(1),
        data: vec![0x0d],
    };
    assert_eq!(c.pass(&trans).await, Reply::Trans(vec![0x0d]));
    let text = c.fail(&Request::DevScan { handle: h }).await;
    assert_eq!(text, "scan is not supported on RCB-3 controller handles");
    // Raw bytes that are not whole RCB-3 frames never reach the board.
    let garbage = Request::DevWrite {
        handle: h,
        addr: None,
        data: vec![0xfe, 0x01],
    };
    assert_eq!(
        c.fail(&garbage).await,
        "raw bytes on an RCB-3 controller handle are accepted only as whole RCB-3 controller \
         frames: the RCB-3 frame at offset 0 is cut short (2 bytes)"
    );
    assert!(matches!(
        c.pass(&rcb3(h, Rcb3Cmd::Positions)).await,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(_)))
    ));
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn serial_loopback_read_write_transaction_ioctl() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let h = c.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    // Both ioctl baud layouts [decided]: u16 (9-byte body) and u32 (11-byte body).
    assert_eq!(
        c.exchange(&hex("69 01 09 00 25 80 08 4e 01 00 00 00"))
            .await,
        hex("69 01 50 00")
    );
    assert_eq!(
        c.exchange(&hex("69 02 0b 00 00 01 c2 00 08 4e 01 00 00 00"))
            .await,
        hex("69 02 50 00")
    );
    let write = Request::DevWrite {
        handle: h,
        addr: None,
        data: b"hello robot".to_vec(),
    };
    assert_eq!(c.pass(&write).await, Reply::Written(11));
    let read = Request::DevRead {
        handle: h,
        addr: None,
        rlen: rlen(11),
    };
    assert_eq!(c.pass(&read).await, Reply::Read(b"hello robot".to_vec()));
    // A read returns what has arrived when the timeout passes: here nothing.
    assert_eq!(c.pass(&read).await, Reply::Read(vec![]));
    let trans = Request::DevTrans {
        handle: h,
        addr: None,
        rlen: rlen(252),
        data: (0..200).map(|i| i as u8).collect(),
    };
    assert_eq!(
        c.pass(&trans).await,
        Reply::Trans((0..200).map(|i| i as u8).collect())
    );
    server.stop().await;
}
