//! Property tests: every request and response variant survives encode → frame → decode.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::device::foot::FootReply;
use bsproxy_proto::device::imu::ImuReply;
use bsproxy_proto::device::rcb3::{Rcb3Reply, SERVOS as RCB3_SERVOS};
use bsproxy_proto::*;
use proptest::collection::vec;
use proptest::prelude::*;

fn ascii(max: usize) -> impl Strategy<Value = AsciiZ> {
    proptest::string::string_regex(&format!("[ -~]{{0,{max}}}"))
        .unwrap()
        .prop_map(|s| AsciiZ::new("t", &s).unwrap())
}

fn dev_name() -> impl Strategy<Value = AsciiZ> {
    proptest::string::string_regex("/[ -~]{0,200}")
        .unwrap()
        .prop_map(|s| AsciiZ::new("n", &s).unwrap())
}

fn addr() -> impl Strategy<Value = I2cAddr> {
    (I2cAddr::MIN..=I2cAddr::MAX).prop_map(|a| I2cAddr::new(a).unwrap())
}

fn rlen() -> impl Strategy<Value = ReadLen> {
    (0..=ReadLen::MAX).prop_map(|n| ReadLen::new(n).unwrap())
}

fn orientation() -> impl Strategy<Value = Orientation> {
    (0..=Orientation::MAX).prop_map(|o| Orientation::new(o).unwrap())
}

fn dev_type() -> impl Strategy<Value = DevType> {
    proptest::sample::select(DevType::ALL.to_vec())
}

fn line_settings() -> impl Strategy<Value = LineSettings> {
    (
        1u32..=4_000_000,
        proptest::sample::select(vec![
            DataBits::Five,
            DataBits::Six,
            DataBits::Seven,
            DataBits::Eight,
        ]),
        proptest::sample::select(vec![Parity::None, Parity::Even, Parity::Odd]),
        proptest::sample::select(vec![StopBits::One, StopBits::Two]),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            |(baud, data_bits, parity, stop_bits, xonxoff, rtscts)| LineSettings {
                baud,
                data_bits,
                parity,
                stop_bits,
                xonxoff,
                rtscts,
            },
        )
}

fn rcb3_command() -> impl Strategy<Value = Rcb3Cmd> {
    prop_oneof![
        Just(Rcb3Cmd::Version),
        Just(Rcb3Cmd::Positions),
        Just(Rcb3Cmd::Stop),
        Just(Rcb3Cmd::KeepAlive),
        (0..=PlayIndex::MAX).prop_map(|i| Rcb3Cmd::Play(PlayIndex::new(i).unwrap())),
        (
            0..=ServoId::MAX,
            ServoPos::MIN..=ServoPos::MAX,
            ServoSpeed::MIN..=ServoSpeed::MAX
        )
            .prop_map(|(s, p, v)| Rcb3Cmd::MoveServo {
                servo: ServoId::new(s).unwrap(),
                pos: ServoPos::new(p).unwrap(),
                speed: ServoSpeed::new(v).unwrap(),
            }),
    ]
}

/// A device command valid for the device type it comes with.
fn device_command() -> impl Strategy<Value = (DevType, DeviceCommand)> {
    let foot = proptest::sample::select(FootCmd::ALL.to_vec())
        .prop_map(|cmd| (DevType::Foot, DeviceCommand::Foot(cmd)));
    let imu = prop_oneof![
        Just(ImuCmd::GetIds),
        Just(ImuCmd::Raw),
        Just(ImuCmd::Calibrated),
        proptest::option::of(orientation()).prop_map(ImuCmd::Calibrate),
        orientation().prop_map(ImuCmd::SetOrientation),
    ]
    .prop_map(|cmd| (DevType::Imu, DeviceCommand::Imu(cmd)));
    let ids = proptest::sample::select(vec![
        (DevType::Hand, DeviceCommand::Hand(IdsOnlyCmd::GetIds)),
        (DevType::Compass, DeviceCommand::Compass(IdsOnlyCmd::GetIds)),
    ]);
    let rcb3 = rcb3_command().prop_map(|c| (DevType::Rcb3, DeviceCommand::Rcb3(c)));
    prop_oneof![foot, imu, ids, rcb3]
}

/// A request with the device type of the handle it names (if any).
fn request() -> impl Strategy<Value = (Request, Option<DevType>)> {
    let handle = any::<u8>().prop_map(Handle);
    let i2c_type = proptest::sample::select(vec![
        DevType::GenericI2c,
        DevType::Foot,
        DevType::Imu,
        DevType::Hand,
        DevType::Compass,
    ]);
    // The address byte exists only on generic I2C handles.
    fn with_addr() -> impl Strategy<Value = (DevType, Option<I2cAddr>)> {
        (dev_type(), addr()).prop_map(|(dev, a)| (dev, (dev == DevType::GenericI2c).then_some(a)))
    }
    prop_oneof![
        (0u8..=6).prop_map(|l| (
            Request::Log {
                level: LogLevel::new(l).unwrap()
            },
            None
        )),
        Just((Request::Version, None)),
        Just((Request::ProxyInfo, None)),
        vec(any::<u8>(), 0..=252).prop_map(|data| (Request::Loopback { data }, None)),
        (dev_type(), addr(), dev_name()).prop_map(|(dev_type, a, name)| (
            Request::DevOpen {
                dev_type,
                addr: dev_type.has_open_address().then_some(a),
                name
            },
            None
        )),
        handle
            .clone()
            .prop_map(|handle| (Request::DevClose { handle }, None)),
        (handle.clone(), with_addr(), rlen()).prop_map(|(handle, (dev, addr), rlen)| (
            Request::DevRead { handle, addr, rlen },
            Some(dev)
        )),
        (handle.clone(), with_addr(), vec(any::<u8>(), 0..=200)).prop_map(
            |(handle, (dev, addr), data)| (Request::DevWrite { handle, addr, data }, Some(dev))
        ),
        (
            handle.clone(),
            with_addr(),
            rlen(),
            vec(any::<u8>(), 0..=200)
        )
            .prop_map(|(handle, (dev, addr), rlen, data)| (
                Request::DevTrans {
                    handle,
                    addr,
                    rlen,
                    data
                },
                Some(dev)
            )),
        (
            handle.clone(),
            proptest::sample::select(vec![DevType::GenericSerial, DevType::Rcb3]),
            line_settings()
        )
            .prop_map(|(handle, dev, settings)| (
                Request::DevIoctl { handle, settings },
                Some(dev)
            )),
        (handle.clone(), i2c_type)
            .prop_map(|(handle, dev)| (Request::DevScan { handle }, Some(dev))),
        (handle, device_command())
            .prop_map(|(handle, (dev, command))| (Request::DevCmd { handle, command }, Some(dev))),
    ]
}

/// A pass reply with the kind its request expects.
fn reply() -> impl Strategy<Value = (ReplyKind, Reply)> {
    let ids =
        (any::<u16>(), any::<u8>()).prop_map(|(dev_id, version)| DeviceIds { dev_id, version });
    let command = |c: DeviceCommand, r: CommandReply| (ReplyKind::Command(c), Reply::Command(r));
    let plain = prop_oneof![
        (0u8..=6).prop_map(|l| Reply::Log(LogLevel::new(l).unwrap())),
        ascii(200).prop_map(Reply::Version),
        vec(any::<u8>(), 0..=252).prop_map(Reply::Loopback),
        vec(dev_type(), 0..=7).prop_map(Reply::ProxyInfo),
        any::<u8>().prop_map(|h| Reply::Opened(Handle(h))),
        any::<u8>().prop_map(|h| Reply::Closed(Handle(h))),
        vec(any::<u8>(), 0..=252).prop_map(Reply::Read),
        any::<u8>().prop_map(Reply::Written),
        vec(any::<u8>(), 0..=252).prop_map(Reply::Trans),
        Just(Reply::Ioctl),
        vec(addr(), 0..=112).prop_map(Reply::Scan),
    ]
    .prop_map(|r| {
        let kind = match &r {
            Reply::Log(_) => ReplyKind::Log,
            Reply::Version(_) => ReplyKind::Version,
            Reply::Loopback(_) => ReplyKind::Loopback,
            Reply::ProxyInfo(_) => ReplyKind::ProxyInfo,
            Reply::Opened(_) => ReplyKind::Opened,
            Reply::Closed(_) => ReplyKind::Closed,
            Reply::Read(_) => ReplyKind::Read,
            Reply::Written(_) => ReplyKind::Written,
            Reply::Trans(_) => ReplyKind::Trans,
            Reply::Ioctl => ReplyKind::Ioctl,
            Reply::Scan(_) => ReplyKind::Scan,
            Reply::Command(_) => unreachable!("only plain replies here"),
        };
        (kind, r)
    });
    prop_oneof![
        plain,
        ids.clone().prop_map(move |i| command(
            DeviceCommand::Foot(FootCmd::GetIds),
            CommandReply::Foot(FootReply::Ids(i))
        )),
        ids.prop_map(move |i| command(
            DeviceCommand::Compass(IdsOnlyCmd::GetIds),
            CommandReply::Compass(i)
        )),
        Just(command(
            DeviceCommand::Imu(ImuCmd::Calibrate(None)),
            CommandReply::Imu(ImuReply::Done)
        )),
        proptest::array::uniform8(0u16..=255).prop_map(move |v| command(
            DeviceCommand::Foot(FootCmd::Raw),
            CommandReply::Foot(FootReply::Readings(v))
        )),
        proptest::array::uniform3(any::<u8>()).prop_map(move |v| command(
            DeviceCommand::Imu(ImuCmd::Calibrated),
            CommandReply::Imu(ImuReply::Readings(v))
        )),
        ascii(64).prop_map(move |t| command(
            DeviceCommand::Rcb3(Rcb3Cmd::Version),
            CommandReply::Rcb3(Rcb3Reply::Version(t))
        )),
        any::<bool>().prop_map(move |held| command(
            DeviceCommand::Rcb3(Rcb3Cmd::KeepAlive),
            CommandReply::Rcb3(Rcb3Reply::Lease(held))
        )),
        vec(1u16..=32767, RCB3_SERVOS).prop_map(move |v| {
            let mut positions = [0u16; RCB3_SERVOS];
            positions.copy_from_slice(&v);
            command(
                DeviceCommand::Rcb3(Rcb3Cmd::Positions),
                CommandReply::Rcb3(Rcb3Reply::Positions(positions)),
            )
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn every_request_round_trips((request, dev) in request(), tid in any::<u8>()) {
        let mut bytes = Vec::new();
        request.encode(Tid(tid), &mut bytes).unwrap();
        prop_assert!(bytes.len() <= limits::MAX_MESSAGE);
        let frame = decode_request_frame(&bytes).unwrap().unwrap();
        prop_assert_eq!(frame.wire_len(), bytes.len());
        prop_assert_eq!(frame.tid, Tid(tid));
        let decoded = Request::decode(&frame, |_| dev).unwrap();
        prop_assert_eq!(decoded, request);
    }

    #[test]
    fn every_pass_response_round_trips((kind, reply) in reply(), tid in any::<u8>()) {
        let response = Response::pass(Tid(tid), reply.clone());
        let mut bytes = Vec::new();
        response.encode(&mut bytes).unwrap();
        prop_assert!(bytes.len() <= limits::MAX_MESSAGE);
        let frame = decode_response_frame(&bytes).unwrap().unwrap();
        prop_assert_eq!(frame.wire_len(), bytes.len());
        let decoded = Response::decode(&frame, kind).unwrap();
        prop_assert_eq!(decoded, response);
    }

    #[test]
    fn every_fail_response_round_trips(text in ".{0,400}", tid in any::<u8>(), msg in proptest::sample::select(MsgId::ALL.to_vec())) {
        let response = Response::fail(msg, Tid(tid), &text);
        let mut bytes = Vec::new();
        response.encode(&mut bytes).unwrap();
        prop_assert!(bytes.len() <= limits::MAX_MESSAGE);
        let frame = decode_response_frame(&bytes).unwrap().unwrap();
        let decoded = Response::decode(&frame, ReplyKind::Ioctl).unwrap();
        prop_assert_eq!(decoded, response);
    }
}
